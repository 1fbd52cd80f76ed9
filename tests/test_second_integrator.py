"""The periodic steady state against integrators that share nothing with ours but the RHS.

From the solved orbit state p0 (our fixed-grid Radau IIA inside Newton shooting), one tooth
pitch is integrated again by scipy's LSODA (adaptive, tight tolerances) on the same jitted
right-hand side in the same log-air-pressure state, and by diffrax's Kvaerno3
(:func:`gpjax_pump.hydraulics.transient.transient`). On the orbit both must end at S p0, pass
through our Radau samples, and give the same delivered flow.

Measured (2000 rpm 150 bar 40 degC; 1000 rpm 50 bar 30 degC): end state within 0.0012 bar of
S p0, samples within 0.040 / 0.043 bar (isolated samples of chambers V_2,12 and V_1,12 whose
stage angles fall on table knots; everywhere else < 0.004 bar), flow within 1e-6.
"""

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry
from scipy.integrate import solve_ivp

from gpjax_pump import units as u
from gpjax_pump.hydraulics import steady as st
from gpjax_pump.hydraulics import transient as tr
from gpjax_pump.solver import build_model, operating_point, solve_hydraulics

POINTS = {
    "2000rpm-150bar-40C": (2000.0, 150.0, 0.0, 40.0),
    "1000rpm-50bar-30C": (1000.0, 50.0, 0.0, 30.0),
}
TOL_BAR = 0.1
TOL_FLOW = 1e-3  # relative


@pytest.fixture(scope="module")
def model(reference_pumps):
    """ref-8.2cc on the memoised geometry of tests/_shared.py."""
    pump = reference_pumps["ref-8.2cc"]
    return build_model(pump, geometry=built_geometry(pump))


@pytest.fixture(scope="module")
def solved(model):
    """{point: (op, HydraulicResult)}, both points through one compilation of ``solve``."""
    out = {}
    for key, args in POINTS.items():
        op = operating_point(*args)
        res = solve_hydraulics(model, op)
        assert bool(res.converged), (key, float(res.solution.residual))
        out[key] = (op, res)
    return out


@pytest.fixture(scope="module")
def lsoda(model, solved):
    """{point: (end state Pa, samples Pa (steps, n), solve_ivp result)} of one LSODA pitch."""
    hyd = model.hydraulics
    z, steps = hyd.teeth, model.options.steps
    alpha = 2.0 * np.pi / z
    w = hyd.oil.vapour_floor
    phis = alpha * (np.arange(steps) + 1.0) / steps
    out = {}
    for key, (op, res) in solved.items():
        s0 = np.asarray(st.to_log(res.solution.p0, w))
        sol = solve_ivp(
            lambda t, s, op=op: np.asarray(tr.rhs_at(t, s, hyd, op)),
            (0.0, alpha),
            s0,
            method="LSODA",
            rtol=1e-9,
            atol=1e-10,  # in ln p: 1e-10 of a pressure, absolute, wherever it is
            jac=lambda t, s, op=op: np.asarray(tr.rhs_jacobian_at(t, s, hyd, op)),
            t_eval=phis,
        )
        assert sol.success, sol.message
        p = np.asarray(st.from_log(jnp.asarray(sol.y.T), w))
        out[key] = (p[-1], p, sol)
    return out


@pytest.mark.parametrize("key", list(POINTS))
def test_lsoda_pitch_is_periodic(model, solved, lsoda, key):
    """(a) LSODA from p0 over one pitch ends at S p0 on every volume."""
    _, res = solved[key]
    S = st.shift_matrix(model.hydraulics.teeth)
    end, _, _ = lsoda[key]
    diff = np.abs(end - S @ np.asarray(res.solution.p0)) / u.BAR
    assert diff.max() < TOL_BAR, (int(diff.argmax()), diff.max())


@pytest.mark.parametrize("key", list(POINTS))
def test_lsoda_matches_radau_samples(model, solved, lsoda, key):
    """(b) every volume's pressure at phi_k = (k + 1) alpha / steps agrees with our samples."""
    _, res = solved[key]
    ours = np.asarray(res.pitch_pressures)
    _, theirs, _ = lsoda[key]
    diff = np.abs(theirs - ours) / u.BAR
    k, v = np.unravel_index(diff.argmax(), diff.shape)
    assert diff.max() < TOL_BAR, f"{diff.max():.4f} bar at sample {k}, volume {v}"


@pytest.mark.parametrize("key", list(POINTS))
def test_lsoda_delivered_flow(model, solved, lsoda, key):
    """(c) the mean delivered flow from LSODA's trajectory agrees with HydraulicResult.flow."""
    op, res = solved[key]
    hyd = model.hydraulics
    z, steps = hyd.teeth, model.options.steps
    phis = 2.0 * np.pi / z * (np.arange(steps) + 1.0) / steps
    _, p, _ = lsoda[key]
    flow = float(jnp.mean(tr.delivered_flow(jnp.asarray(phis), jnp.asarray(p), hyd, op)))
    ours = float(res.flow)
    assert abs(flow - ours) < TOL_FLOW * abs(ours), (flow, ours)


@eqx.filter_jit
def _one_pitch(hyd, op, p0):
    return tr.transient(
        hyd,
        op,
        1.0 / hyd.teeth,
        p0=p0,
        rtol=1e-6,
        solver=diffrax.Kvaerno3(),
        pcoeff=0.3,
        icoeff=0.4,
    )


def test_diffrax_transient_pitch_is_periodic(model, solved):
    """diffrax's Kvaerno3 from the orbit state over one pitch reproduces S p0."""
    hyd = model.hydraulics
    op, res = solved["2000rpm-150bar-40C"]
    p0 = res.solution.p0
    out = _one_pitch(hyd, op, p0)
    assert bool(out.successful), out.result
    assert int(out.num_steps) > 0
    S = st.shift_matrix(hyd.teeth)
    diff = np.abs(np.asarray(out.p[-1]) - S @ np.asarray(p0)) / u.BAR
    assert diff.max() < TOL_BAR, (int(diff.argmax()), diff.max())
