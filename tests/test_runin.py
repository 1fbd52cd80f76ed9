"""The run-in model: each step's bore contains the last, a repeated step changes nothing beyond
its tolerance, a uniformly larger bore is a larger tip clearance, and the command writes a pump
every command accepts. One compiled solve (ref-8.2cc-new, the default pump as machined, on a
bore table) serves every test."""

import json
import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry

import gpjax_pump as gp
import gpjax_pump.cli as cli
from gpjax_pump import units as u
from gpjax_pump.bench.runin import on_bore, run_in, schedule
from gpjax_pump.cli import main
from gpjax_pump.geometry import gaps
from gpjax_pump.pump.bore import BoreProfile
from gpjax_pump.pump.validation import tip_radius_of

REF = "ref-8.2cc-new"  # a new pump: circular bores, worn here


@pytest.fixture(scope="module")
def pump(reference_pumps):
    return reference_pumps[REF]


@pytest.fixture(scope="module")
def geometry(pump):
    return built_geometry(pump)


@pytest.fixture(scope="module")
def two_steps(pump, geometry):
    """100 then 300 bar at the thesis's 2000 rpm and 40 degC."""
    return run_in(pump, schedule(2000.0, [100.0, 300.0]), geometry=geometry, max_passes=4)


def test_each_step_only_removes_material_and_converges(two_steps):
    res = two_steps
    assert res.converged
    bores = [res.initial.radius] + [s.radius for s in res.steps]
    for a, b in zip(bores[:-1], bores[1:], strict=True):
        assert np.all(b >= a)
    np.testing.assert_array_equal(res.final.radius, bores[-1])
    for s in res.steps:
        assert s.changes[-1] <= res.tol and s.passes >= 2 and s.solve_converged
        assert np.all(s.penetration_added >= 0.0)
        # The step's penetration is the first pass's plus what the later passes cut.
        assert np.all(s.penetration_added <= s.first_pass_penetration_added + sum(s.changes[1:]))
    # The union of arcs: where the last step cut, the bore is its tip circle's radius.
    big = float(res.initial.radius[0, 0])
    for g in range(2):
        w = res.gear(g)
        assert 0.0 < w["max_penetration"] < 0.12 * u.MM
        assert 60.0 < math.degrees(w["wear_zone"]) < 100.0 and w["zone_start"] == 0.0
        assert w["max_penetration"] == pytest.approx(float(res.final.radius[g].max()) - big)


def test_a_repeated_last_step_cuts_nothing_beyond_the_tolerance(pump, geometry, two_steps):
    last = two_steps.steps[-1].step
    again = run_in(two_steps.pump, [last], geometry=geometry, max_passes=1)
    assert again.steps[0].solve_converged
    assert float(np.max(again.final.radius - two_steps.final.radius)) <= two_steps.tol
    e_again, e_last = again.steps[0].eccentricity, two_steps.steps[-1].eccentricity
    np.testing.assert_allclose(e_again, e_last, atol=1e-7)


def test_a_bore_10_um_larger_is_a_tip_clearance_10_um_larger(pump, geometry, two_steps):
    """The same solve on a constant bore table r_a + c + 10 um and on circular bores with
    c + 10 um: every result agrees to 1e-9."""
    theta = jnp.asarray(two_steps.initial.theta)
    c = float(pump.housing.tip_clearance)
    wider = gp.load_pump(REF, {"housing.tip_clearance_mm": (c + 10e-6) / u.MM})
    op = gp.operating_point(2000.0, 300.0, 0.0, 40.0)
    # The geometry's bores are built from the pump's clearance: rebuilt for the wider one.
    wide_geo = eqx.tree_at(lambda g: g.bores, geometry, gaps.bores(wider, geometry.r_a))
    circle = gp.build_model(wider, geometry=wide_geo, displacement_basis="eq102")
    big = tip_radius_of(pump) + c + 10e-6
    table = gp.with_bore_profile(
        pump,
        BoreProfile(theta=theta, radius=jnp.full((2, theta.size), big)),
    )
    model = gp.build_model(table, geometry=geometry, displacement_basis="eq102")
    model = on_bore(model, theta, jnp.full((2, theta.size), big))
    a = gp.solve(circle, op)
    b = gp.solve(model, op)
    assert bool(a.converged) and bool(b.converged)
    for x, y in (
        (a.flow, b.flow),
        (a.torque, b.torque),
        (a.hydraulic.leakage["tip"], b.hydraulic.leakage["tip"]),
        (a.mechanics.gear_force, b.mechanics.gear_force),
    ):
        np.testing.assert_allclose(y, x, rtol=1e-9)
    np.testing.assert_allclose(b.eccentricity, a.eccentricity, rtol=1e-9, atol=1e-15)


def test_the_command_writes_a_worn_pump_that_check_accepts(tmp_path, capsys, monkeypatch):
    # The persistent cache and the native log level are process-wide: left as the tests set them.
    monkeypatch.setattr(cli, "enable_compilation_cache", lambda: None)
    monkeypatch.setattr(cli, "quiet_native_logs", lambda: None)
    out = tmp_path / "runin"
    argv = ["runin", REF, "--pressures-bar", "300", "--max-passes", "2", "--out", str(out)]
    code = main([*argv, "--json", "--plot"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0 and payload["converged"] is True
    for gear in ("driving", "driven"):
        g = payload["gears"][gear]
        assert 60.0 < g["wear_zone_deg"] < 100.0 and 0.01 < g["max_penetration_mm"] < 0.12
    step = payload["steps"][0]
    assert step["p_delivery_bar"] == 300.0 and step["speed_rpm"] == 2000.0
    assert {"eccentricity_mm", "offset_mm", "penetration_added_mm"} <= set(step["driven"])
    assert sorted(p.name for p in out.iterdir()) == [
        "bore.csv",
        "bore_profile.png",
        "pump.toml",
        "runin.json",
        "steps.csv",
    ]
    assert payload["pump_file"] == str(out / "pump.toml") and payload["seconds"] > 0
    worn = gp.load_pump(out / "pump.toml")
    assert worn.housing.bore_profile_file == "bore.csv"
    assert float(worn.housing.bore_profile.radius.max()) > tip_radius_of(worn) + 0.04 * u.MM
    code = main(["check", str(out / "pump.toml"), "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["valid"] is True
    # Bad input: nothing written, exit 2, the option named.
    code = main(["runin", REF, "--pressures-bar", "100,-5", "--out", str(tmp_path / "x")])
    assert code == 2 and not (tmp_path / "x").exists()
    assert "p_delivery_bar" in capsys.readouterr().err


def test_simulate_solves_the_worn_pump_and_its_tips_stay_inside_the_worn_bore(geometry, two_steps):
    """At the last step's point the worn pump's tips touch their bore but cross it nowhere
    (to the spline's rounding of the union's corners). The model is built on the geometry at
    hand (its tables do not depend on the bore), so the compiled solve is the run-in's."""
    worn = two_steps.pump
    geo = eqx.tree_at(lambda g: g.bores, geometry, gaps.bores(worn, geometry.r_a))
    model = gp.build_model(worn, geometry=geo, displacement_basis="eq102")
    v = gp.to_engineering(gp.simulate(worn, 2000.0, 300.0, temperature_degC=40.0, model=model))
    assert v["converged"]
    # What the last pass may leave (its tolerance), and the spline's rounding of the corners.
    beyond = max(t["depth_um"] for t in v["tip_interference"].values())
    assert beyond < two_steps.tol / u.UM + 0.05


def test_the_default_pump_is_the_thesis_run_in_of_the_new_one(pump, geometry):
    """ref-8.2cc as shipped is ref-8.2cc-new run in with the thesis's schedule (2000 rpm, 100,
    200, 300 bar, 40 degC; experiments/runin_thesis.py --library wrote it): the same bore to
    the solves' placement of the gears (numerics.coupling_tol_um)."""
    res = run_in(pump, gp.thesis_schedule(pump), geometry=geometry)
    assert res.converged
    shipped = gp.load_pump("ref-8.2cc").housing.bore_profile
    np.testing.assert_allclose(shipped.theta, res.final.theta, atol=1e-8)
    tol = float(pump.numerics.coupling_tol)
    np.testing.assert_allclose(shipped.radius, res.final.radius, rtol=0.0, atol=tol)
