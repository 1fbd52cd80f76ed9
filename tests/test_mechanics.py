"""Forces, torques, losses and the eccentricity coupling: energy, physics the thesis reports,
convergence from different starts, overload reporting, gradients through the coupled solve.

Compilations (the suite's main cost) are shared: one single-point coupled solve (every trend and
property below reads the same few points; the CLI uses it too), its forward-mode tangent (the
gradients and their finite differences), and the cheap lossless balance. The batched solve is
checked against single points in tests/test_sweep.py.
"""

from __future__ import annotations

import dataclasses
import io
import json
from contextlib import redirect_stdout

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry, ideal_hydraulics

import gpjax_pump.cli as cli
from gpjax_pump import bearings as jb
from gpjax_pump import coupling as cp
from gpjax_pump import solver as sim
from gpjax_pump import units as u
from gpjax_pump.bench.runin import on_bore
from gpjax_pump.geometry import build as geometry_build
from gpjax_pump.geometry import chambers as ch
from gpjax_pump.hydraulics.model import bushing_micromotion, hydraulics
from gpjax_pump.mechanics import balance as mb
from gpjax_pump.pump.model import anonymous, get_si, set_si, with_bore_profile

GRID = [  # (rpm, bar, degC)
    (1000.0, 150.0, 40.0),
    (2000.0, 150.0, 40.0),
    (3000.0, 150.0, 40.0),
    (2000.0, 50.0, 40.0),
    (2000.0, 250.0, 40.0),
    (2000.0, 150.0, 30.0),
    (2000.0, 150.0, 60.0),
]
I_1000, I_NOM, I_3000, I_50, I_250, I_30C, I_60C = range(len(GRID))


@pytest.fixture(scope="module")
def model(reference_pumps):
    pump = reference_pumps["ref-8.2cc"]
    return sim.build_model(pump, geometry=built_geometry(pump))


def _op(i):
    n, p, t = GRID[i]
    return sim.operating_point(n, p, 0.0, t)


@pytest.fixture(scope="module")
def batch(model):
    # A loop over the jitted single point (on a CPU it is faster than the vmapped batch, whose
    # while loops run every member as long as the slowest).
    runs = [sim.solve(model, sim.operating_point(n, p, 0.0, t)) for n, p, t in GRID]
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *runs)


def _at(res, i):
    return jax.tree_util.tree_map(lambda x: x[i], res)


# --- the pressure surfaces ---------------------------------------------------------------------


def test_uniform_pressure_loads_neither_gear(model):
    """A uniform pressure on a closed outline gives no force and no torque: the pressure
    classes of all chambers together must cover each gear's whole outline exactly once.

    The tip lands are split between the port windows by overlaps smoothed over
    ``chambers.ANGLE_SMOOTH`` (1e-3 rad) at each window edge, so a land straddling an edge may
    lose at most that much arc per edge it touches: a force of p b r_a 1e-3 (0.05 % of the
    loads here). A land arc carries no torque, so the torque must close to rounding."""
    geo = model.geometry
    p = 100.0 * u.BAR
    loads, _ = mb.pressure_loads(
        geo, model.pump.gears.centre_distance, jnp.full((96, 2 * geo.teeth + 2), p)
    )
    b, r_a = float(model.pump.gears.width), float(geo.r_a)
    assert float(jnp.max(jnp.abs(loads[..., :2]))) < 2.0 * p * b * r_a * ch.ANGLE_SMOOTH
    assert float(jnp.max(jnp.abs(loads[..., 2]))) < 1e-9 * p * b * r_a * r_a


@pytest.fixture(scope="module")
def lossless_balance(model):
    mm = bushing_micromotion(model.pump)

    @jax.jit
    def run(hyd, op, p, flow):
        return mb.balance(
            model.pump, model.geometry, hyd, op, p, mm, flow, mb.MechanicsOptions.lossless()
        )

    return run


@pytest.mark.parametrize("pressure_bar", [50.0, 150.0])
def test_pressure_torque_is_the_virtual_work_of_the_chambers(model, lossless_balance, pressure_bar):
    """The mean pressure torque of both gears (outline loads) equals the work the chambers take,
    mean of sum_i p_i (-dV_i/dphi) (volume tables): two independent constructions."""
    op = sim.operating_point(2000.0, pressure_bar, 0.0, 40.0)
    res = sim.solve_hydraulics(model, op)
    mech = lossless_balance(model.hydraulics, op, res.pitch_pressures, res.flow)
    torque = float(jnp.mean(jnp.sum(mech.pressure_torque_pitch, axis=1)))
    steps = res.pitch_pressures.shape[0]
    alpha = 2.0 * np.pi / model.pump.gears.teeth
    phi = jnp.asarray(alpha * (np.arange(steps) + 1.0) / steps)
    dv = jax.vmap(lambda ph: model.hydraulics.node(ph).dvolume)(phi)
    work = float(jnp.mean(jnp.sum(-res.pitch_pressures * dv, axis=1)))
    assert torque == pytest.approx(work, rel=2e-3)
    # With every loss switched off the shaft torque is the pressure torque.
    assert float(mech.torque) == pytest.approx(torque, rel=1e-12)


def test_lossless_ideal_pump_needs_the_theoretical_torque(model, lossless_balance):
    """No leakage, ideal relief grooves, no friction: M = V_d dp / (2 pi) (Eq. 160)."""
    ideal_hyd, _ = ideal_hydraulics(model.hydraulics)
    ideal = eqx.tree_at(lambda m: m.hydraulics, model, ideal_hyd)
    for pressure_bar in (50.0, 150.0):
        op = sim.operating_point(1000.0, pressure_bar, 0.0, 40.0)
        res = sim.solve_hydraulics(ideal, op)
        assert bool(res.converged)
        mech = lossless_balance(ideal_hyd, op, res.pitch_pressures, res.flow)
        dp = pressure_bar * u.BAR
        expected = float(model.geometry.sealed_displacement) * dp / (2.0 * np.pi)
        assert float(mech.theoretical_torque) == pytest.approx(expected, rel=1e-12)
        assert float(mech.torque) == pytest.approx(expected, rel=5e-3)
        assert float(mech.hydromechanical_efficiency) == pytest.approx(1.0, abs=5e-3)


# --- the coupled steady state ------------------------------------------------------------------


def test_every_grid_point_converges_within_ten_coupling_iterations(batch):
    assert bool(jnp.all(batch.converged)), [cp.RESULT_MESSAGES[int(c)] for c in batch.result]
    assert int(jnp.max(batch.coupling_iterations)) <= 10
    assert float(jnp.max(batch.coupling_change)) <= 1e-8


def test_the_answer_is_the_orbit_at_its_own_eccentricities(model, batch):
    """The coupled loop converges the orbit and the eccentricities together, one pitch per
    iteration; at its answer the hydraulic orbit solved on its own (the globalised Newton of
    the periodic solve, from its own initial guess, the gears held there) must be the same."""
    for i in (I_NOM, I_250):
        r = _at(batch, i)
        mm = cp.micromotion(model.pump, r.eccentricity)
        held = eqx.tree_at(
            lambda m: m.hydraulics, model, hydraulics(model.pump, model.geometry, mm)
        )
        h = sim.solve_hydraulics(held, _op(i))
        assert bool(h.converged)
        assert float(h.flow) == pytest.approx(float(r.flow), rel=1e-6)
        dp = jnp.abs(h.chamber_pressure - r.hydraulic.chamber_pressure)
        assert float(jnp.max(dp)) < 1e-3 * u.BAR


def test_energy_shaft_power_covers_the_hydraulic_power(batch):
    a = np.asarray(GRID)
    omega = a[:, 0] * u.RPM
    dp = a[:, 1] * u.BAR
    shaft = np.asarray(batch.torque) * omega
    hydraulic = np.asarray(batch.flow) * dp
    assert np.all(shaft > hydraulic)
    for name in ("volumetric_efficiency", "hydromechanical_efficiency", "overall_efficiency"):
        eta = np.asarray(getattr(batch, name))
        assert np.all((eta > 0.0) & (eta <= 1.0)), name
    np.testing.assert_allclose(
        np.asarray(batch.overall_efficiency),
        np.asarray(batch.volumetric_efficiency) * np.asarray(batch.hydromechanical_efficiency),
        rtol=1e-9,
    )


def test_torque_losses_add_up_to_the_excess_over_theory(batch):
    m = batch.mechanics
    parts = sum(np.asarray(v) for v in m.torque_loss.values())
    np.testing.assert_allclose(
        parts, np.asarray(m.torque - m.theoretical_torque), rtol=1e-9, atol=1e-12
    )
    for key in ("tip", "lateral", "drain", "journal", "mesh"):
        assert np.all(np.asarray(m.torque_loss[key]) > 0.0), key


def test_driven_gear_sits_closer_to_suction(batch):
    """Pressure and contact force add on the driven gear and oppose on the driving gear, so the
    driven gear is pushed further toward suction (-x), as the thesis reports."""
    m = batch.mechanics
    p = np.asarray(m.pressure_force)  # (points, gear, xy)
    c = np.asarray(m.gear_force) - p  # the contact force
    assert np.all(np.sum(p[:, 1] * c[:, 1], axis=-1) > 0.0)  # driven: they add
    assert np.all(np.sum(p[:, 0] * c[:, 0], axis=-1) < 0.0)  # driving: they oppose
    mag = np.linalg.norm(np.asarray(m.gear_force), axis=-1)
    assert np.all(mag[:, 1] > mag[:, 0])
    offset = np.asarray(m.centre_offset)
    assert np.all(offset[:, :, 0] < 0.0)  # both toward suction
    assert np.all(offset[:, 1, 0] < offset[:, 0, 0])
    # Each journal sits where its bearing carries the gear's mean force.
    np.testing.assert_allclose(
        np.asarray(batch.eccentricity), np.asarray(m.bearing_offset), atol=2e-8
    )


def test_trends_the_thesis_reports(batch):
    t = np.asarray(batch.torque)
    assert t[I_50] < t[I_NOM] < t[I_250]  # torque rises with pressure
    assert t[I_1000] < t[I_NOM] < t[I_3000]  # and with speed
    m = batch.mechanics
    visc = sum(np.asarray(m.torque_loss[k]) for k in ("tip", "lateral", "drain", "journal"))
    assert visc[I_30C] > visc[I_NOM] > visc[I_60C]  # viscous losses fall with temperature
    eps = np.asarray(m.eccentricity_ratio)
    assert np.all(eps[I_250] > eps[I_NOM]) and np.all(eps[I_NOM] > eps[I_50])


def test_coupling_converges_to_the_same_state_from_another_start(model, batch):
    for i in (I_50, I_250):
        other = sim.solve(model, _op(i), ecc0=jnp.zeros((2, 2)))  # concentric journals
        ref = _at(batch, i)
        assert bool(other.converged)
        assert int(other.coupling_iterations) <= 10
        np.testing.assert_allclose(
            np.asarray(other.eccentricity), np.asarray(ref.eccentricity), atol=5e-8
        )
        assert float(other.torque) == pytest.approx(float(ref.torque), rel=1e-4)
        assert float(other.flow) == pytest.approx(float(ref.flow), rel=1e-4)


def test_a_bearing_that_cannot_carry_the_load_is_reported(model):
    """A bearing one tenth as long runs out of film: the result says so, eps is not clipped."""
    pump = set_si(model.pump, "bearings.length_mm", 0.1 * get_si(model.pump, "bearings.length_mm"))
    weak = eqx.tree_at(lambda m: m.pump, model, pump)
    res = sim.solve(weak, _op(I_250))
    assert int(res.result) == cp.BEARING_OVERLOADED
    assert not bool(res.converged)
    assert float(jnp.max(res.mechanics.eccentricity_ratio)) > 0.995
    assert "bearing" in cp.RESULT_MESSAGES[int(res.result)]


# --- single point: the command line and gradients ----------------------------------------------


def test_simulate_command_json(model, monkeypatch, tmp_path):
    monkeypatch.setattr(cli, "enable_compilation_cache", lambda: None)
    monkeypatch.setattr(sim, "build_model", lambda pump, geometry=None, **_: model)
    monkeypatch.setattr(geometry_build, "build_geometry", lambda pump: model.geometry)
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = cli.main(
            [
                "simulate",
                "ref-8.2cc",
                "--speed-rpm",
                "2000",
                "--pressure-bar",
                "150",
                "--json",
                "--plot",
                str(tmp_path / "figs"),
            ]
        )
    assert code == 0
    out = json.loads(buf.getvalue())
    for key in (
        "flow_lpm",
        "suction_flow_lpm",
        "theoretical_flow_lpm",
        "volumetric_efficiency",
        "leakage_lpm",
        "chamber_pressure_max_bar",
        "chamber_pressure_min_bar",
        "flow_ripple_lpm",
        "torque_Nm",
        "theoretical_torque_Nm",
        "hydromechanical_efficiency",
        "overall_efficiency",
        "torque_loss_Nm",
        "gear_force_N",
        "eccentricity_ratio",
        "gear_centre_offset_mm",
        "effective_centre_distance_mm",
        "flank_gap_mm",
        "coupling_iterations",
        "converged",
        "solve_seconds",
        "displacement_basis",
        "displacement_cc",
        "flow_deficit_lpm",
        "flow_deficit_breakdown_lpm",
        "mesh_friction_coefficient",
        "mesh_friction_law",
        "mesh_transmitted_torque_Nm",
        "tip_interference",
        "warnings",
    ):
        assert key in out, key
    assert out["converged"] is True
    assert set(out["leakage_lpm"]) == {"tip", "lateral", "drain", "suction_delivery", "flank"} | {
        "grooves"
    }
    assert set(out["torque_loss_Nm"]) == set(mb.LOSS_PARTS)
    for gear in ("driving", "driven"):
        assert set(out["gear_force_N"][gear]) == {"x", "y", "magnitude"}
        assert set(out["gear_centre_offset_mm"][gear]) == {"x", "y"}
        assert 0.0 < out["eccentricity_ratio"][gear] < 1.0
    # The centre offset includes the bushing gap toward suction.
    g = float(model.pump.housing.bushing_gap) / 1e-3
    assert out["gear_centre_offset_mm"]["driving"]["x"] < -g
    assert 0.9 < out["volumetric_efficiency"] <= 1.0
    assert 0.5 < out["hydromechanical_efficiency"] <= 1.0
    assert out["torque_Nm"] > out["theoretical_torque_Nm"] > 0.0
    assert len(out["files"]) == 5 and len(list((tmp_path / "figs").glob("*.png"))) == 5


EMPIRICAL = ("mechanics.coulomb_torque_Nm", "mechanics.pressure_friction_coeff")
TANGENT_KEYS = (
    "lateral_gap.height_mm",
    "bearings.radial_clearance_mm",
    *EMPIRICAL,
    "housing.tip_clearance_mm",
)
# The eccentricity fixed point, for the finite differences, converged to 1e-4 um (the pump's
# own 0.01 um would be a third of the journals' move under the smallest step below).
FD_COUPLING_TOL = 1e-10  # m


def _converged_tightly(model):
    """The model, its pump anonymous, its eccentricity fixed point converged to
    FD_COUPLING_TOL."""
    options = dataclasses.replace(model.coupling_options, tol=FD_COUPLING_TOL)
    model = dataclasses.replace(model, coupling_options=options)
    return eqx.tree_at(lambda m: m.pump, model, anonymous(model.pump))


@pytest.fixture(scope="module")
def fd_models(model, reference_pumps):
    """The default pump (run in: its bore a table) and the same pump as machined, its circular
    bore as a constant table on the same grid (the circle to 1e-12, tests/test_bore_profile.py),
    both converged tightly: one model structure, so that one compiled tangent serves both. The
    as-machined model keeps the run-in one's displacement basis (a constant of both the
    derivatives and the differences)."""
    new = reference_pumps["ref-8.2cc-new"]
    assert new.housing.bore_profile is None
    profile = model.pump.housing.bore_profile
    circle = float(model.geometry.r_a) + float(new.housing.tip_clearance)
    circular = on_bore(model, profile.theta, jnp.full_like(profile.radius, circle))
    circular = eqx.tree_at(
        lambda m: m.pump, circular, with_bore_profile(new, circular.pump.housing.bore_profile)
    )
    return {"run-in": _converged_tightly(model), "circular": _converged_tightly(circular)}


@pytest.fixture(scope="module")
def tangent():
    """(torque, eta_vol, result code) at 2000 rpm, 150 bar, 40 degC and their forward-mode
    derivative along ``t`` in TANGENT_KEYS (SI values ``x``), for a model passed in."""
    op = sim.operating_point(2000.0, 150.0, 0.0, 40.0)

    def outputs(model, x):
        pump = model.pump
        for k, v in zip(TANGENT_KEYS, x, strict=True):
            pump = set_si(pump, k, v)
        res = sim.solve(eqx.tree_at(lambda m: m.pump, model, pump), op)
        return jnp.stack([res.torque, res.volumetric_efficiency, res.result.astype(jnp.float64)])

    return eqx.filter_jit(lambda model, x, t: jax.jvp(lambda y: outputs(model, y), (x,), (t,)))


def _x0(model):
    return jnp.asarray([get_si(model.pump, k) for k in TANGENT_KEYS])


def _unit(key):
    return jnp.zeros(len(TANGENT_KEYS)).at[TANGENT_KEYS.index(key)].set(1.0)


@pytest.mark.parametrize(
    ("bore", "which", "rel_step"),
    [
        ("circular", "lateral_gap.height_mm", 0.02),
        ("circular", "bearings.radial_clearance_mm", 0.02),
        ("run-in", "lateral_gap.height_mm", 0.02),
        # On the run-in bore the tips ride within 1.5 um of their wear track over most of the
        # worn arc, where the tip gaps close (leakage.tip.closed_below_um: closed below 0.5 um, open
        # above 1.5 um) and the tip shear meets its floor: torque and eta_vol bend over a
        # journal move of some 0.3 um, 1 % of the bearing clearance. A 2 % step (0.7 um) gives
        # the chord across that bend (29 120 N m/m and 455 /m against the derivatives' 45 929
        # and 893); 0.1 % (0.035 um) gives them to 0.8 % and 1.4 %.
        ("run-in", "bearings.radial_clearance_mm", 0.001),
    ],
)
def test_gradients_through_the_coupled_solve_match_finite_differences(
    fd_models, tangent, bore, which, rel_step
):
    """d(torque)/d(theta) and d(eta_vol)/d(theta) by forward mode (implicit differentiation of
    the eccentricity fixed point and of the periodic orbit) against central differences, on the
    as-machined (circular) bore and on the default pump's run-in bore."""
    model = fd_models[bore]
    x0, t = _x0(model), _unit(which)
    value, d = tangent(model, x0, t)
    step = rel_step * float(x0[TANGENT_KEYS.index(which)])
    plus, _ = tangent(model, x0 + step * t, t)
    minus, _ = tangent(model, x0 - step * t, t)
    assert float(value[2]) == float(plus[2]) == float(minus[2]) == 0.0  # converged
    fd = (np.asarray(plus[:2]) - np.asarray(minus[:2])) / (2.0 * step)
    np.testing.assert_allclose(np.asarray(d[:2]), fd, rtol=2e-2)
    if which == "lateral_gap.height_mm":
        assert float(d[1]) < 0.0  # a wider lateral gap leaks more
    if bore == "run-in" and which == "bearings.radial_clearance_mm":
        # With a bore profile the clearance as machined sets nothing (the table is the bore).
        _, d_tip = tangent(model, x0, _unit("housing.tip_clearance_mm"))
        assert np.all(np.asarray(d_tip) == 0.0)


def test_bearing_closed_form_through_the_pump_balance(batch, model):
    """The eccentricities the coupled solve reports carry half the gear force in each bearing
    by the short pi-film closed form (Ocvirk), written here independently."""
    b = jb.JournalBearing.from_spec(model.pump.bearings)
    assert b.model == "short" and b.film == "pi"
    m = _at(batch.mechanics, I_NOM)
    mu = float(model.hydraulics.oil.at(40.0 + u.KELVIN).dynamic_viscosity(0.0))
    omega = 2000.0 * u.RPM
    r = float(b.diameter) / 2.0
    length, c = float(b.length), float(b.clearance)
    for gear in range(2):
        e = float(m.eccentricity_ratio[gear])
        w = (
            mu
            * omega
            * r
            * length**3
            / (4.0 * c**2)
            * e
            / (1 - e**2) ** 2
            * np.sqrt(np.pi**2 * (1 - e**2) + 16 * e**2)
        )
        assert w == pytest.approx(0.5 * float(jnp.linalg.norm(m.gear_force[gear])), rel=1e-6)


def test_empirical_friction_adds_its_closed_form_and_nothing_else(model):
    """Wilson's terms T_c + C_f V_d dp / (2 pi) load the shaft only: the torque rises by exactly
    that, every hydraulic and bearing result stays as it was (they are off by default)."""
    op = sim.operating_point(2000.0, 150.0, 0.0, 40.0)
    base = sim.solve(model, op)
    pump = set_si(set_si(model.pump, EMPIRICAL[0], 0.8), EMPIRICAL[1], 0.03)
    more = sim.solve(eqx.tree_at(lambda m: m.pump, model, pump), op)
    v_d = float(model.geometry.sealed_displacement)
    expected = 0.8 + 0.03 * v_d * 150e5 / (2.0 * np.pi)
    assert float(base.mechanics.torque_loss["empirical"]) == 0.0
    assert float(more.mechanics.torque_loss["empirical"]) == pytest.approx(expected, rel=1e-12)
    assert float(more.torque - base.torque) == pytest.approx(expected, rel=1e-9)
    assert float(more.flow) == float(base.flow)
    np.testing.assert_array_equal(np.asarray(more.eccentricity), np.asarray(base.eccentricity))
    assert float(more.hydromechanical_efficiency) < float(base.hydromechanical_efficiency)


def test_empirical_friction_gradients_match_finite_differences(fd_models, tangent):
    """d(torque)/d(T_c) = 1 and d(torque)/d(C_f) = V_d dp / (2 pi) through the coupled solve's
    implicit tangent, against central differences of the solve (the terms are linear in
    their coefficients, so the differences are exact up to rounding), and eta_vol unmoved."""
    model = fd_models["run-in"]
    x0 = _x0(model)
    x0 = x0.at[TANGENT_KEYS.index(EMPIRICAL[0])].set(0.5)
    x0 = x0.at[TANGENT_KEYS.index(EMPIRICAL[1])].set(0.02)
    for key, step in zip(EMPIRICAL, (0.05, 0.002), strict=True):
        t = _unit(key)
        _, d = tangent(model, x0, t)
        plus, _ = tangent(model, x0 + step * t, t)
        minus, _ = tangent(model, x0 - step * t, t)
        fd = (float(plus[0]) - float(minus[0])) / (2.0 * step)
        assert float(d[0]) == pytest.approx(fd, rel=1e-6), key
        assert float(d[1]) == 0.0
    _, d = tangent(model, x0, _unit(EMPIRICAL[0]))
    assert float(d[0]) == pytest.approx(1.0, rel=1e-9)
