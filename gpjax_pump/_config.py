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
"""

import os

import jax

jax.config.update("jax_enable_x64", True)

_EIGEN_FLAG = "--xla_cpu_multi_thread_eigen"
if _EIGEN_FLAG not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + f" {_EIGEN_FLAG}=false").strip()
