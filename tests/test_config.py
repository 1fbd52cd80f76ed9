"""What importing the package configures: float64, one thread for the CPU's LAPACK, and one
CPU device per core."""

import json
import os
import subprocess
import sys

import pytest

# Run in a fresh interpreter: the thread count is set once, at import. The count is read back
# from the library itself, after a JAX LU factorisation has run through it.
_PROBE = """
import ctypes, glob, json, os
import scipy
import gpjax_pump, gpjax_pump._config as cfg
import jax, jax.numpy as jnp, jax.scipy.linalg as jsl
jax.block_until_ready(jsl.lu_factor(jnp.eye(4) + 0.1))
libs = glob.glob(os.path.join(os.path.dirname(scipy.__file__), "..", "scipy.libs", "*openblas*"))
loaded = [line.split()[-1] for line in open("/proc/self/maps") if "scipy_openblas" in line]
counts = [ctypes.CDLL(p).scipy_openblas_get_num_threads() for p in libs]
print(json.dumps({"x64": bool(jax.config.jax_enable_x64), "set": cfg.LAPACK_THREADS,
                  "counts": counts, "loaded": any("scipy.libs" in p for p in loaded)}))
"""


def _probe(**env):
    clean = {
        k: v
        for k, v in os.environ.items()
        if k not in ("OPENBLAS_NUM_THREADS", "GPJAX_PUMP_LAPACK_THREADS")
    }
    out = subprocess.run(
        [sys.executable, "-c", _PROBE], env={**clean, **env}, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_lapack_runs_on_one_thread_unless_the_user_says_otherwise():
    got = _probe()
    if not got["counts"]:
        pytest.skip("this scipy has no bundled OpenBLAS")
    assert got["x64"]
    assert got["loaded"]  # jaxlib calls the library we limited
    assert got["set"] == 1 and got["counts"] == [1]
    chosen = _probe(GPJAX_PUMP_LAPACK_THREADS="2")
    assert chosen["set"] == 2 and chosen["counts"] == [2]
    theirs = _probe(OPENBLAS_NUM_THREADS="2")
    assert theirs["set"] is None and theirs["counts"] == [2]


_DEVICES = """
import json, os
import gpjax_pump, gpjax_pump._config as cfg
import jax
print(json.dumps({"set": cfg.CPU_DEVICES, "devices": len(jax.devices("cpu")),
                  "cores": len(os.sched_getaffinity(0))}))
"""


def _devices(**env):
    keys = ("GPJAX_PUMP_CPU_DEVICES", "JAX_NUM_CPU_DEVICES", "XLA_FLAGS")
    clean = {k: v for k, v in os.environ.items() if k not in keys}
    out = subprocess.run(
        [sys.executable, "-c", _DEVICES],
        env={**clean, "JAX_PLATFORMS": "cpu", **env},
        capture_output=True,
        text=True,
    )
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses os.sched_getaffinity")
def test_one_cpu_device_per_core_unless_the_user_says_otherwise():
    """A map is sharded over JAX's devices, so the library gives JAX one CPU device per core
    it may use; a count the user chose (ours, JAX's or the XLA flag) is left as it is, and a
    count that is not a whole number >= 1 is refused, naming the variable."""
    got = json.loads(_devices().stdout.strip().splitlines()[-1])
    assert got["set"] == got["cores"] == got["devices"]
    got = json.loads(_devices(GPJAX_PUMP_CPU_DEVICES="3").stdout.strip().splitlines()[-1])
    assert got["set"] == 3 and got["devices"] == 3
    flag = "--xla_force_host_platform_device_count=2"
    got = json.loads(_devices(XLA_FLAGS=flag).stdout.strip().splitlines()[-1])
    assert got["set"] is None and got["devices"] == 2
    got = json.loads(_devices(JAX_NUM_CPU_DEVICES="2").stdout.strip().splitlines()[-1])
    assert got["set"] is None and got["devices"] == 2
    bad = _devices(GPJAX_PUMP_CPU_DEVICES="0")
    assert bad.returncode != 0 and "GPJAX_PUMP_CPU_DEVICES = '0'" in bad.stderr
