"""The LAPACK calls of a vmapped Radau integration must not deadlock jaxlib's CPU worker pool.

jaxlib 0.10's batched LAPACK kernels wait on a worker thread for pieces they hand to the same
pool; two independent ones (the real and the complex factorisation of a step, or a solve and
a factorisation) starting together on a two-thread pool hang the process.
:func:`gpjax_pump.hydraulics.integrate.after` chains them. The probe runs in a fresh
interpreter under a time limit, so a regression fails the test instead of hanging the suite.
(Without the chaining the probe hangs on a 2-core machine; on a host with a larger pool it may
pass anyway, so a regression shows only where the pool is small.)
"""

import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np

from gpjax_pump.hydraulics.integrate import after

_PROBE = """
import jax, jax.numpy as jnp
import gpjax_pump
from gpjax_pump.hydraulics import integrate as ig

n, B = 26, 16

def run(k, method):  # a stiff, mildly nonlinear chain of 26 states, with its monodromy
    A = -jnp.diag(jnp.linspace(1.0, 1e4, n) * k) + 10.0 * (jnp.eye(n, k=1) + jnp.eye(n, k=-1))
    f = lambda t, y: A @ y - 1e-3 * y**3 + jnp.sin(t)
    nodes = ig.step_nodes(lambda t: t, 0.0, 0.01, 40, method)
    y, M, _, _ = ig.integrate(f, nodes, jnp.ones(n), 0.01, 40, 4, True, False,
                              make_node=lambda t: t, tol=1e-6, extra=6, method=method)
    return jnp.concatenate([y[:, None], M], axis=1)

ks = jnp.linspace(1.0, 2.0, B)
worst = 0.0
for method in (ig.RADAU2, ig.RADAU3):
    batched = jax.jit(jax.vmap(lambda k: run(k, method)))(ks)
    one = jax.jit(lambda k: run(k, method))
    single = jnp.stack([one(k) for k in ks])
    worst = max(worst, float(jnp.max(jnp.abs(batched - single)) / jnp.max(jnp.abs(single))))
print(worst)
"""


def test_a_vmapped_pitch_integration_finishes_and_matches_the_single_one():
    try:
        out = subprocess.run(
            [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120
        )
    except subprocess.TimeoutExpired:
        raise AssertionError("the vmapped integration hung (jaxlib's LAPACK pool)") from None
    assert out.returncode == 0, out.stderr
    assert float(out.stdout.strip().splitlines()[-1]) < 1e-12


def test_the_ordering_leaves_the_value_alone_even_after_a_failed_step():
    """``after`` adds an exact zero: a non-finite ``first`` (a step that failed) must not
    reach the state its sub-steps start from."""
    x = jnp.asarray([1.5, -0.0, 3e-300, -7.0])
    run = jax.jit(after)
    for first in (2.0, jnp.nan, jnp.inf, -jnp.inf, jnp.asarray([[jnp.nan, 1.0]])):
        np.testing.assert_array_equal(np.asarray(run(first, x)), np.asarray(x))
    z = x.astype(jnp.complex128)
    np.testing.assert_array_equal(np.asarray(run(jnp.asarray([jnp.nan + 1j]), z)), np.asarray(z))
