"""Physics that must hold over the whole operating range: the mesh friction law, the
displacement basis of the efficiencies, a flow deficit whose parts add up, tip contact with the
housing, and energy and absolute pressure at every point.

One loop over the jitted single-point coupled solve (the program the CLI and
tests/test_mechanics.py use) gives every point below; the references are closed forms, hand
fits of the model's own flows and energy, none of them the code under test.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry

from gpjax_pump import coupling as cp
from gpjax_pump import solver as sim
from gpjax_pump import units as u
from gpjax_pump.fluid import iso_vg46
from gpjax_pump.geometry import gaps
from gpjax_pump.hydraulics.model import hydraulics
from gpjax_pump.mechanics import balance as mb
from gpjax_pump.mechanics import mesh
from gpjax_pump.mechanics.balance import MechanicsOptions
from gpjax_pump.pump import involute
from gpjax_pump.pump.model import get_si, set_si

POINTS = [  # (rpm, bar, degC): the corners of the range, the reviewed points, a 1-bar point
    (3500.0, 50.0, 30.0),
    (3500.0, 1.0, 30.0),
    (1000.0, 250.0, 30.0),
    (2000.0, 150.0, 40.0),
    (5000.0, 320.0, 90.0),
    (300.0, 10.0, 20.0),
    (5000.0, 10.0, 20.0),
    (5000.0, 320.0, 20.0),
]
P_ATM_BAR = u.P_ATM / u.BAR


@pytest.fixture(scope="module")
def model(reference_pumps):
    pump = reference_pumps["ref-8.2cc"]
    return sim.build_model(pump, geometry=built_geometry(pump))


@pytest.fixture(scope="module")
def new_model(reference_pumps):
    """The same pump as machined (circular bores), on Eq. 102's basis (no solve to build)."""
    pump = reference_pumps["ref-8.2cc-new"]
    return sim.build_model(pump, geometry=built_geometry(pump), displacement_basis="eq102")


@pytest.fixture(scope="module")
def results(model):
    return [sim.solve(model, sim.operating_point(n, p, 0.0, t)) for n, p, t in POINTS]


@pytest.fixture(scope="module")
def values(results):
    return [sim.to_engineering(r) for r in results]


# --- 1. mesh friction --------------------------------------------------------------------------


def _friction_grid(mode, rolling):
    """f_m of ref-8.2cc's mesh over 300-5000 rpm x 10-320 bar x 20-90 degC, the contact force
    from the hand estimate of the transmitted torque, half the theoretical torque."""
    m, z, b = 2.5e-3, 12, 14.9e-3
    r_a, cd = 18.62e-3, 31.9e-3
    a_w = float(involute.working_pressure_angle(cd, m, z, math.radians(20.0)))
    r_w, r_b = 0.5 * cd, 0.5 * m * z * math.cos(math.radians(20.0))
    oil = iso_vg46()
    out = []
    for rpm in np.linspace(300.0, 5000.0, 9):
        for bar in np.linspace(10.0, 320.0, 7):
            for t in np.linspace(20.0, 90.0, 5):
                nu = float(oil.kinematic_viscosity(0.0, u.KELVIN + t)) / u.CST
                t1 = 8.2e-6 * bar * u.BAR / (4.0 * math.pi)
                _, info = mesh.mesh_loss_torque(
                    t1,
                    nu,
                    rpm * u.RPM,
                    r_w,
                    r_a,
                    a_w,
                    b,
                    r_b,
                    210e9,
                    0.3,
                    t1 / r_b,
                    mode,
                    None,
                    rolling,
                )
                out.append((float(info.f_m), bool(info.valid), bool(info.friction.denominator_ok)))
    return out


def test_default_mesh_friction_is_physical_over_the_whole_range():
    f = np.array([x[0] for x in _friction_grid("path-average", "profile")])
    assert np.all((f >= 0.02) & (f <= 0.12)), (f.min(), f.max())


def test_the_thesis_friction_law_is_flagged_where_it_breaks():
    grid = _friction_grid("pitch-point", "pitch-line")
    f = np.array([x[0] for x in grid])
    # Negative or beyond any measured gear friction at high speed, and never called valid
    # there: the denominator flag catches the pole.
    bad = (f < 0.0) | (f > 0.12)
    assert bad.any()
    assert not any(valid for (fm, valid, _), b in zip(grid, bad, strict=True) if b and fm < 0)


def test_simulated_friction_coefficient_stays_in_range(values):
    for v, point in zip(values, POINTS, strict=True):
        assert 0.02 <= v["mesh_friction_coefficient"] <= 0.12, point
        assert v["mesh_friction_law"].startswith("Drozdov-Gavrikov, sliding velocity path-average")
        assert v["torque_loss_Nm"]["mesh"] > 0.0


def test_mesh_transmits_the_driven_gears_torque(model, results):
    """Lossless, the mesh passes the driven gear's pressure torque, which by the symmetry of
    two identical gears is about half of V dp / (2 pi). (The balance of the solved orbit,
    without its losses: no second compilation of the solve.)"""
    r = results[3]
    op = sim.operating_point(2000.0, 150.0, 0.0, 40.0)
    mm = cp.micromotion(model.pump, r.eccentricity)
    hyd = hydraulics(model.pump, model.geometry, mm)
    m = jax.jit(mb.balance, static_argnums=(7,))(
        model.pump,
        model.geometry,
        hyd,
        op,
        r.hydraulic.pitch_pressures,
        mm,
        r.flow,
        MechanicsOptions.lossless(),
    )
    driven = float(jnp.mean(m.pressure_torque_pitch[:, 1]))
    assert float(m.mesh_transmitted_torque) == pytest.approx(driven, rel=1e-12)
    half = float(model.geometry.sealed_displacement) * 150.0 * u.BAR / (4.0 * math.pi)
    assert driven == pytest.approx(half, rel=0.05)
    # The contact force on the base circle carries it.
    assert float(m.contact_force) * float(model.geometry.r_base) == pytest.approx(driven, rel=1e-9)
    # With the losses, the driven gear's viscous torques pass the mesh as well.
    assert float(r.mechanics.mesh_transmitted_torque) > driven


# --- 2. the displacement basis -----------------------------------------------------------------


def test_derived_displacement_is_the_iso_8426_slope_of_the_models_flows(model):
    assert model.displacement_basis == "derived"
    v, q, ok = sim.derived_displacement(model)
    assert bool(ok)
    n = np.asarray(sim.ISO8426_SPEEDS_RPM) / 60.0
    slope, _ = np.polyfit(n, np.asarray(q), 1)  # a hand fit of the same five flows
    assert float(v) == pytest.approx(slope, rel=1e-10)
    assert float(model.displacement) == pytest.approx(slope, rel=1e-10)
    # Between the classical trapped-pair displacement and Eq. 102's.
    assert float(model.geometry.displacement) < slope < float(model.geometry.sealed_displacement)


def test_efficiencies_use_the_stated_basis(model, results, values):
    v, r = values[3], results[3]
    assert v["displacement_basis"] == "derived"
    assert v["displacement_cc"] == pytest.approx(float(model.displacement) / u.CC, rel=1e-12)
    rev = 2000.0 / 60.0
    assert v["theoretical_flow_lpm"] == pytest.approx(float(model.displacement) * rev / u.LPM)
    assert v["volumetric_efficiency"] == pytest.approx(
        float(r.flow) / (float(model.displacement) * rev), rel=1e-12
    )
    t_th = float(model.displacement) * 150.0 * u.BAR / (2.0 * math.pi)
    assert v["hydromechanical_efficiency"] == pytest.approx(t_th / float(r.torque), rel=1e-12)
    parts = sum(v["torque_loss_Nm"].values())
    assert parts == pytest.approx(v["torque_Nm"] - v["theoretical_torque_Nm"], rel=1e-9)


def test_a_nominal_displacement_is_the_basis_when_stated(model):
    pump = set_si(model.pump, "pump.nominal_displacement_cc", 8.2 * u.CC)
    nominal = sim.build_model(pump, geometry=model.geometry)
    assert nominal.displacement_basis == "nominal"
    res = sim.solve(nominal, sim.operating_point(2000.0, 150.0, 0.0, 40.0))
    assert float(res.hydraulic.volumetric_efficiency) == pytest.approx(
        float(res.flow) / (8.2 * u.CC * 2000.0 / 60.0), rel=1e-12
    )
    assert sim.to_engineering(res)["displacement_basis"] == "nominal"


def test_efficiencies_in_range_and_energy_at_every_loaded_point(values):
    for v, (n, p, _t) in zip(values, POINTS, strict=True):
        assert v["converged"], (n, p, v["result"])
        if p < 10.0:
            continue  # see the free-flow test below
        assert 0.0 < v["volumetric_efficiency"] <= 1.0, (n, p)
        assert 0.0 < v["hydromechanical_efficiency"] <= 1.0, (n, p)
        assert 0.0 < v["overall_efficiency"] <= 1.0, (n, p)
        shaft = v["torque_Nm"] * n * u.RPM
        assert shaft >= v["flow_lpm"] * u.LPM * p * u.BAR
        assert v["chamber_pressure_min_bar"] + P_ATM_BAR > 0.0, (n, p)


def test_near_free_flow_the_flow_stays_below_the_swept_volume(model, values):
    """Near free flow the ISO 8426 basis, a regression line over 500-2500 rpm at 40 degC, can
    sit a little below the flow per revolution (the model's free-flow delivery per revolution
    falls with speed, so the line has a positive intercept): eta_vol may pass 1 by a fraction
    of a per cent there, as a bench's would. What the tooth spaces sweep bounds the flow."""
    v, (n, _p, _t) = values[1], POINTS[1]
    swept = float(model.geometry.sealed_displacement) * n / 60.0 / u.LPM
    assert v["flow_lpm"] < swept
    assert abs(v["volumetric_efficiency"] - 1.0) < 0.01


# --- 3. the flow deficit -----------------------------------------------------------------------


def test_the_deficit_breakdown_adds_up(values):
    for v, point in zip(values, POINTS, strict=True):
        parts = v["flow_deficit_breakdown_lpm"]
        assert v["flow_deficit_lpm"] == pytest.approx(
            v["theoretical_flow_lpm"] - v["flow_lpm"], rel=1e-12
        )
        assert sum(parts.values()) == pytest.approx(v["flow_deficit_lpm"], rel=0.01, abs=1e-9)
        assert set(parts) == {
            "displacement",
            "compressibility",
            "tip",
            "lateral",
            "drain",
            "suction_delivery",
            "flank",
            "grooves",
            "ports",
        }, point


def test_the_deficit_is_mostly_pressure_driven(values, new_model):
    """Pressure drives leakage: at 3500 rpm the deficit at 50 bar is above the one at 1 bar,
    and the flank and the drain, both pressure-driven, grow with it. In the pump as machined,
    whose tips touch the bore even at 1 bar, it is far above; the run-in bore lets the tips
    leak at 1 bar (0.2 L/min), where the gears are not pushed onto their wear track."""
    new = [
        sim.to_engineering(sim.solve(new_model, sim.operating_point(n, p, 0.0, t)))
        for n, p, t in POINTS[:2]
    ]
    for (hi, lo), margin in (((values[0], values[1]), 0.1), ((new[0], new[1]), 0.3)):
        assert hi["flow_deficit_lpm"] > lo["flow_deficit_lpm"] + margin
        for part in ("flank", "drain"):
            assert hi["flow_deficit_breakdown_lpm"][part] > lo["flow_deficit_breakdown_lpm"][part]


# --- 5. tip contact ----------------------------------------------------------------------------


def test_tip_interference_of_a_displaced_circle_matches_the_closed_form():
    """A tip circle r_a displaced by d > c in a circular bore of clearance c overlaps by d - c,
    over the arc where r_a^2 + d^2 + 2 r_a d cos(theta) > (r_a + c)^2."""
    r_a, c, d = 18.62e-3, 35e-6, 72e-6
    bore = gaps.CircularBore(jnp.asarray(r_a + c), jnp.asarray(0.5), jnp.asarray(5.5))
    offset = jnp.asarray([d * math.cos(3.0), d * math.sin(3.0)])
    depth, extent = gaps.tip_interference(bore, offset, r_a, samples=20001)
    assert float(depth) == pytest.approx(d - c, rel=1e-6)
    half = math.acos(((r_a + c) ** 2 - r_a**2 - d**2) / (2.0 * r_a * d))
    assert float(extent) == pytest.approx(2.0 * half, abs=math.radians(0.01))


def test_a_tip_inside_its_bore_is_unchanged_by_the_contact_treatment():
    """Away from contact the local gap is the plain bore radius minus the tip's distance."""
    r_a, c = 18.62e-3, 35e-6
    bore = gaps.CircularBore(jnp.asarray(r_a + c), jnp.asarray(0.5), jnp.asarray(5.5))
    offset = jnp.asarray([-20e-6, 5e-6])
    lo, hi = jnp.asarray(2.0), jnp.asarray(2.04)
    g = gaps.tip_gap(bore, offset, lo, hi, r_a, 0.015, 1e-6, 0.2)

    def plain(angle):
        p = offset + r_a * jnp.stack([jnp.cos(angle), jnp.sin(angle)])
        return bore.radius(angle) - jnp.linalg.norm(p)

    # The covered span's end lies half the 1e-3 rad rounding inside the land's end.
    end = lo + (hi - lo) - 0.5e-3
    assert float(g.height) == pytest.approx(0.5 * float(plain(lo) + plain(end)), rel=1e-12)
    depth, extent = gaps.tip_interference(bore, offset, r_a)
    assert float(depth) == 0.0 and float(extent) == 0.0


def test_tip_interference_is_reported_per_gear(values, new_model, reference_pumps):
    for v in values:
        for gear in ("driving", "driven"):
            t = v["tip_interference"][gear]
            assert t["depth_um"] >= 0.0 and 0.0 <= t["extent_deg"] < 360.0
    # 2000 rpm and 150 bar: the gears sit ~72 um toward suction in a 35 um clearance, so both
    # tips of the pump as machined interfere by about the difference; the default pump's
    # bore is worn to them (run in), and they stay within the closing threshold of it.
    new = sim.to_engineering(sim.solve(new_model, sim.operating_point(2000.0, 150.0, 0.0, 40.0)))
    t = new["tip_interference"]
    assert 20.0 < t["driving"]["depth_um"] < 45.0 and 20.0 < t["driven"]["depth_um"] < 45.0
    closed_um = float(reference_pumps["ref-8.2cc"].leakage.tip.closed_below) / u.UM
    t = values[3]["tip_interference"]
    assert max(t["driving"]["depth_um"], t["driven"]["depth_um"]) < closed_um
    assert sim.physics_warnings(values[3], closed_um) == []


@pytest.mark.parametrize("name", ["ref-8.2cc-new", "ref-16cc-new"])
def test_more_tip_clearance_less_flow(reference_pumps, name):
    """With the gears where the coupled solve puts them, a wider bore opens the tips that the
    contact closed, and the flow falls. (Solved coupled, the wider bore also moves the gears:
    their pressure forces turn, the centre distance shrinks and the flank leakage with it,
    which outweighs the tips; that is the bearings' answer, not the tip gaps'.) The pumps as
    machined: with a bore profile, as the default pumps have, the clearance sets no bore."""
    pump = reference_pumps[name]
    op = sim.operating_point(2000.0, 150.0, 0.0, 40.0)
    c0 = float(get_si(pump, "housing.tip_clearance_mm"))
    base = sim.build_model(pump, geometry=built_geometry(pump), displacement_basis="eq102")
    held = cp.micromotion(pump, sim.solve(base, op).eccentricity)
    flows = []
    for factor in (1.0, 1.5, 2.0):
        p = set_si(pump, "housing.tip_clearance_mm", factor * c0)
        m = sim.build_model(p, micromotion=held, displacement_basis="eq102")
        res = sim.solve_hydraulics(m, op)
        assert bool(res.converged)
        flows.append(float(res.flow))
    assert flows[0] > flows[1] > flows[2], flows


# --- 6. absolute pressure ----------------------------------------------------------------------


def test_no_absolute_pressure_below_zero(results):
    for r, point in zip(results, POINTS, strict=True):
        p = np.asarray(r.hydraulic.pitch_pressures) + u.P_ATM
        assert np.all(p > 0.0), point


def test_zero_pressure_difference_has_no_efficiency(model):
    res = sim.solve(model, sim.operating_point(1000.0, 0.0, 0.0, 90.0))
    v = sim.to_engineering(res)
    assert v["hydromechanical_efficiency"] is None and v["overall_efficiency"] is None
    assert 0.0 < v["volumetric_efficiency"] < 1.01


@pytest.mark.parametrize("point", [(300.0, 0.0, 20.0), (3000.0, 0.0, 20.0)])
def test_free_flow_on_cold_oil_converges_to_a_fixed_point(model, point):
    """At 0 bar the bearings are almost unloaded and the eccentricity loop's gain reaches -10
    (Anderson mixing alone wandered for 30 iterations here). The answer must be a fixed point:
    the bearings' offsets under the converged orbit's own mean forces are the eccentricities
    it was solved at, and the orbit is closed."""
    res = sim.solve(model, sim.operating_point(*point[:2], 0.0, point[2]))
    assert int(res.result) == 0, point
    np.testing.assert_allclose(
        np.asarray(res.eccentricity), np.asarray(res.mechanics.bearing_offset), atol=5e-8
    )
    assert float(res.hydraulic.solution.residual) <= model.options.tol_bar
    assert int(res.coupling_iterations) <= model.coupling_options.max_iter


def test_a_converged_but_unphysical_state_is_not_called_converged(model, results):
    r = results[3]
    op = sim.operating_point(2000.0, 150.0, 0.0, 40.0)
    assert int(sim.physical_result(r, op, model.geometry)) == 0
    fake = jax.tree_util.tree_map(lambda x: x, r)
    import equinox as eqx

    backwards = eqx.tree_at(lambda x: x.hydraulic.flow, fake, -fake.hydraulic.flow)
    assert int(sim.physical_result(backwards, op, model.geometry)) == sim.NOT_PHYSICAL_FLOW
    cheap = eqx.tree_at(lambda x: x.mechanics.torque, fake, 0.5 * fake.mechanics.torque)
    assert int(sim.physical_result(cheap, op, model.geometry)) == sim.NOT_PHYSICAL_ENERGY


def test_a_lateral_gap_beyond_the_laminar_law_is_refused():
    """At 0.5 mm the laminar law leaked 637 L/min backwards; the range ends where it holds."""
    from gpjax_pump.pump.errors import PumpFileError
    from gpjax_pump.pump.loader import load_pump

    with pytest.raises(PumpFileError) as info:
        load_pump("ref-8.2cc", ["lateral_gap.height_mm=0.5"])
    assert info.value.key == "lateral_gap.height_mm" and "0.05" in str(info.value)
