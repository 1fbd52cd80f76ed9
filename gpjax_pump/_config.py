"""The one place where JAX is configured for this library.

Importing :mod:`gpjax_pump` enables 64-bit floats. The chamber pressures span six orders of
magnitude (trapped volumes near 300 bar, suction near 1 bar, gaps of micrometres), and the
periodic Newton solve and the finite-difference gradient checks need double precision. We set
it once here rather than asking every user to remember ``jax_enable_x64``.

On a CPU it also turns off XLA's multi-threaded Eigen kernels (``XLA_FLAGS``
``--xla_cpu_multi_thread_eigen=false``), unless the flag is already set. Our matrices are
26 x 26 and smaller, so the threads gain nothing, and on this 2-core machine a solve hung
once with every XLA thread parked and the Eigen pool wedged (the same failure as
PyAutoLabs/PyAutoFit#1528, which this flag cured there). The flag is read when JAX starts
its CPU backend, so it only takes effect if nothing ran on JAX before this import.

For the same reason it runs the LAPACK that jaxlib calls on the CPU (scipy's OpenBLAS) on one
thread, unless ``GPJAX_PUMP_LAPACK_THREADS`` or ``OPENBLAS_NUM_THREADS`` says otherwise. Each
step of the implicit integrator factorises and solves 26 x 26 systems, the monodromy matrix
with 26 right-hand sides at once; OpenBLAS splits those solves over its threads, and waiting
for them cost more than they gained: the coupled steady state of ref-8.2cc at three operating
points took 1.35 / 1.27 / 1.61 s with two threads and 0.96 / 0.93 / 1.12 s with one (this
machine, one process each, the same answers to the last bit). numpy's own BLAS is a different
library and is left alone.

And it gives JAX one CPU device per core this process may run on (``jax_num_cpu_devices``;
``GPJAX_PUMP_CPU_DEVICES=N`` chooses N), unless ``XLA_FLAGS`` already forces a host device
count or ``JAX_NUM_CPU_DEVICES`` is set. One solve runs on one device, single-threaded (the
flags above), so a map sharded over the devices (:func:`gpjax_pump.maps.sweep`) runs its
points on every core: 12 points of the sweep benchmark's grid (1000/2000/3500 rpm x 50/250
bar x 30/60 C) took 4.0 s on two devices against 8.3 s on one (this 2-core machine otherwise
idle, one process each). Arrays and single
solves stay on the first device, as before. Like the flags, it only takes effect if nothing
ran on JAX before this import.
"""

import ctypes
import os
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

_EIGEN_FLAG = "--xla_cpu_multi_thread_eigen"
if _EIGEN_FLAG not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + f" {_EIGEN_FLAG}=false").strip()


_LAPACK_THREADS = "GPJAX_PUMP_LAPACK_THREADS"
_SET_THREADS = ("scipy_openblas_set_num_threads", "scipy_openblas_set_num_threads64_")


def _limit_lapack_threads() -> int | None:
    """Set the thread count of scipy's OpenBLAS; returns it, or None where it was left alone
    (the user chose through ``OPENBLAS_NUM_THREADS``, or no such library was found)."""
    if _LAPACK_THREADS not in os.environ and "OPENBLAS_NUM_THREADS" in os.environ:
        return None
    threads = int(os.environ.get(_LAPACK_THREADS, "1"))
    try:
        import scipy
        import scipy.linalg.cython_lapack  # noqa: F401  (loads the library jaxlib calls)
    except ImportError:
        return None
    root = Path(scipy.__file__).parent
    found = [*root.parent.glob("scipy.libs/*openblas*"), *root.glob(".dylibs/*openblas*")]
    for path in sorted(found):
        try:
            lib = ctypes.CDLL(str(path))
        except OSError:
            continue
        for name in _SET_THREADS:
            setter = getattr(lib, name, None)
            if setter is not None:
                setter(ctypes.c_int(threads))
                return threads
    return None


LAPACK_THREADS = _limit_lapack_threads()


_CPU_DEVICES = "GPJAX_PUMP_CPU_DEVICES"


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _set_cpu_devices() -> int | None:
    """One JAX CPU device per usable core (or ``GPJAX_PUMP_CPU_DEVICES``); returns the count
    set, or None where it was left alone (the user chose, or JAX had already started)."""
    if "--xla_force_host_platform_device_count" in os.environ.get("XLA_FLAGS", ""):
        return None
    if "JAX_NUM_CPU_DEVICES" in os.environ and _CPU_DEVICES not in os.environ:
        return None
    raw = os.environ.get(_CPU_DEVICES, "").strip()
    if raw:
        try:
            n = int(raw)
        except ValueError:
            n = 0
        if n < 1:
            raise ValueError(
                f"{_CPU_DEVICES} = {raw!r}; allowed: a whole number of CPU devices >= 1"
            )
    else:
        n = _usable_cores()
    try:
        jax.config.update("jax_num_cpu_devices", n)
    except RuntimeError:  # JAX already started its backends: it keeps its devices
        return None
    return n


CPU_DEVICES = _set_cpu_devices()
