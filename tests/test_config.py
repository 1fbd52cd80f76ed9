"""What importing the package configures: float64, and one thread for the CPU's LAPACK."""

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
