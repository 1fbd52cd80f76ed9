"""The Radau IIA steps (two and three stages) on y' = -k y^3 (closed form 1/sqrt(1 + 2 k t)):
their orders of convergence, and their extra stage corrections.

With the Jacobian frozen at the step's start, the simplified Newton iteration of a step over
which the Jacobian falls by half (the fast component here) converges slowly: four corrections
leave it above the tolerance, which in a pitch sends the step to sub-steps. Above the tolerance
the extra corrections must be exactly the iterations a longer fixed count takes; below a
quarter of it the step must be untouched; in between the two are blended, so that the step is
a continuous function of its inputs (a hard switch would jump by a correction).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from gpjax_pump.hydraulics import integrate as ig
from gpjax_pump.hydraulics import steady as st

K = np.array([20.0, 1.0])
H = 0.018
TOL = 1e-8
EXTRA = 4
Y0 = np.array([1.0, 1.0])


def _rhs(_node, y):
    return -jnp.asarray(K) * y**3


@pytest.fixture(scope="module", params=[3, 2], ids=["3 stages", "2 stages"])
def step(request):
    method = ig.method(request.param)
    nodes = jnp.zeros(method.stages + 1)  # the right-hand side is autonomous

    def one(newton, extra, h):
        y, _, _, res = ig.radau_step(_rhs, nodes, jnp.asarray(Y0), h, newton, extra, TOL, method)
        return y, res

    jitted = jax.jit(one, static_argnums=(0, 1))

    def run(newton, extra, h=H):
        y, res = jitted(newton, extra, h)
        return np.asarray(y), float(res)

    run.stages = method.stages
    return run


def test_four_corrections_miss_the_tolerance(step):
    _, res = step(4, 0)
    assert res >= TOL  # else the extra corrections below would test nothing


def test_above_the_tolerance_the_extra_corrections_are_the_longer_fixed_count(step):
    y_extra, res_extra = step(4, EXTRA)
    y_fixed, res_fixed = step(4 + EXTRA, 0)
    np.testing.assert_array_equal(y_extra, y_fixed)
    assert res_extra == res_fixed < TOL


@pytest.mark.parametrize("stages", [3, 2])
def test_order_of_convergence_against_the_closed_form(stages):
    """Over [0, 0.24] in N equal steps (stage iterations converged to rounding), the error at
    the end against the closed form falls as h^(2s - 1): order 5 for three stages, 3 for two
    (Hairer and Wanner, Solving ODEs II, IV.5)."""
    method = ig.method(stages)
    nodes = jnp.zeros(stages + 1)
    t_end = 0.24
    exact = 1.0 / np.sqrt(1.0 + 2.0 * K * t_end)

    @jax.jit
    def run(n):
        h = t_end / n

        def one(_, y):
            return ig.radau_step(_rhs, nodes, y, h, 12, 0, 0.0, method)[0]

        return jax.lax.fori_loop(0, n, one, jnp.asarray(Y0))

    errors = [np.abs(np.asarray(run(n)) - exact).max() for n in (16, 32, 64)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - method.order) < 0.25), (errors, orders)


def test_converged_step_matches_the_closed_form(step):
    y, _ = step(4, EXTRA)
    exact = 1.0 / np.sqrt(1.0 + 2.0 * K * H)
    # The step's local error is O(h^(2s)): 7e-6 for three stages here, 1.2e-3 for two.
    bound = {3: 2e-5, 2: 2e-3}[step.stages]
    np.testing.assert_allclose(y, exact, rtol=bound)


def test_a_step_converged_well_below_the_tolerance_is_untouched(step):
    h = 1e-3  # the Jacobian barely changes over the step: four corrections converge
    y4, res4 = step(4, 0, h)
    assert res4 < TOL / 4
    y_extra, res_extra = step(4, EXTRA, h)
    np.testing.assert_array_equal(y_extra, y4)
    assert res_extra == res4


def test_the_blend_is_continuous_across_the_tolerance(step):
    """Over step sizes whose four-correction residual rises from below TOL / 4 to above TOL,
    the step's distance from the longer fixed count, (1 - w) (y_4 - y_8), moves in small
    increments: no jump anywhere, where a hard switch would jump by all of it at once."""
    hs = np.linspace(0.003, 0.005, 401)
    res4 = np.array([step(4, 0, h)[1] for h in hs])
    assert res4[0] < TOL / 4 and res4[-1] > TOL  # the grid spans the blend
    d = np.array([step(4, EXTRA, h)[0] - step(4 + EXTRA, 0, h)[0] for h in hs])
    jump = np.abs(np.diff(d, axis=0)).max()
    assert np.abs(d[0]).max() > 0.0 and np.abs(d[-1]).max() == 0.0
    assert jump < 0.05 * np.abs(d).max()


def test_extra_corrections_without_a_tolerance_are_refused():
    with pytest.raises(ValueError, match="tolerance"):
        ig.radau_step(_rhs, jnp.zeros(4), jnp.asarray(Y0), H, 4, EXTRA, 0.0)


@pytest.mark.parametrize("stages", [3, 2])
def test_the_sensitivity_solve_is_the_last_stage_of_the_full_one(stages):
    """A step's sensitivity takes only the last stage of (I - h A (x) J)^{-1} (c (x) B),
    from one solve per factorisation: against the solve of all the stages."""
    method = ig.method(stages)
    rng = np.random.default_rng(stages)
    J = jnp.asarray(rng.normal(size=(6, 6)) * 30.0)
    B = jnp.asarray(rng.normal(size=(6, 4)))
    fac = ig.Factors(J, 0.01, method)
    full = fac.solve(jnp.asarray(method.c)[:, None, None] * B[None])
    np.testing.assert_allclose(fac.last_stage_of_c(B), full[-1], rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("stages", [3, 2])
def test_monodromy_of_a_linear_system_against_the_matrix_exponential(stages):
    """For y' = L y the monodromy over the span is exp(L T) (scipy's expm, independent of the
    integrator), here for a stiff L with an oscillating pair, through an assembled Jacobian."""
    from scipy.linalg import expm

    rng = np.random.default_rng(7)
    q, _ = np.linalg.qr(rng.normal(size=(5, 5)))
    blocks = np.zeros((5, 5))
    blocks[0, 0], blocks[1, 1], blocks[4, 4] = -1.0, -40.0, -2000.0
    blocks[2:4, 2:4] = [[-3.0, 2.0], [-2.0, -3.0]]
    L = q @ blocks @ q.T
    method = ig.method(stages)
    span, steps = 1.0, 60
    nodes = ig.step_nodes(lambda t: t, 0.0, span, steps, method)

    def rhs(_t, y):
        return jnp.asarray(L) @ y

    def jac(_t, y):
        return rhs(_t, y), jnp.asarray(L)

    _, M, _, _ = jax.jit(
        lambda y0: ig.integrate(rhs, nodes, y0, span, steps, 2, True, False, jac=jac, method=method)
    )(jnp.ones(5))
    tol = 1e-9 if stages == 3 else 5e-6  # measured 1.2e-11 and 4.0e-7; the entries reach 0.24
    np.testing.assert_allclose(np.asarray(M), expm(L * span), rtol=0, atol=tol)


def test_newton_step_is_limited_per_component():
    """The orbit's Newton step solves (M - S) ds = -R exactly where every component is within
    +-3 (ln p), and a component beyond is held at the limit without shrinking the others
    (checked against numpy's solve); a singular system falls back to the relaxation step."""
    rng = np.random.default_rng(3)
    z = 4
    S = st.shift_matrix(z)
    M = 0.3 * rng.standard_normal((2 * z + 2, 2 * z + 2))
    full = rng.uniform(-0.5, 0.5, 2 * z + 2)
    full[2] = 9.0  # one volume asks for far more than the others
    R = -(M - S) @ full
    ds = np.asarray(st.newton_step(jnp.asarray(M), jnp.asarray(S), jnp.asarray(R)))
    exact = np.linalg.solve(M - S, -R)
    assert np.allclose(exact, full, atol=1e-12)
    assert ds[2] == pytest.approx(st.NEWTON_STEP_LIMIT)
    others = np.arange(2 * z + 2) != 2
    assert np.allclose(ds[others], exact[others], atol=1e-12)
    # Rank-deficient M - S whose LU solve gives +-inf only (no NaN): not a step of +-3.
    D = np.eye(2 * z + 2)
    D[:2, :2] = [[1.0, 2.0], [2.0, 4.0]]
    R = np.zeros(2 * z + 2)
    R[:2] = [-1.0, -3.0]
    bad = np.asarray(jnp.linalg.solve(jnp.asarray(D), -jnp.asarray(R)))
    assert np.all(np.isinf(bad[:2]))
    ds = np.asarray(st.newton_step(jnp.asarray(S + D), jnp.asarray(S), jnp.asarray(R)))
    np.testing.assert_allclose(ds, S.T @ R)
