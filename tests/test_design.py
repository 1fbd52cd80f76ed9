"""Design optimisation: gradients through the geometry tables and the coupled solve against
central differences, the constraints against closed forms and the generated profile, the
optimiser on a problem with a known minimum, and ``gpjax-pump optimise`` end to end.

One design problem (a groove distance and the lateral gap at one point) is built once per
module; its compiled gradient program serves the finite differences and the command, which
builds a problem of the same shape.
"""

import json
import math

import jax.numpy as jnp
import numpy as np
import pytest

import gpjax_pump  # noqa: F401  (float64)
from gpjax_pump.cli import main
from gpjax_pump.design import DesignProblem, variables_for
from gpjax_pump.design.constraints import undercut_margin
from gpjax_pump.design.optimise import (
    default_constraints,
    optimise,
    parse_constraint,
)
from gpjax_pump.geometry import rack
from gpjax_pump.hydraulics.model import operating_point
from gpjax_pump.pump.errors import PumpFileError
from gpjax_pump.pump.loader import load_pump
from gpjax_pump.pump.model import Gears, Tool

KEYS = ["grooves.delivery.distance_mm", "lateral_gap.height_mm"]
NAMES = ["peak_trapped_pressure", "cavitation", "volumetric_efficiency"]
POINT = "2000/150/40"


@pytest.fixture(scope="module")
def pump():
    return load_pump("ref-8.2cc")


@pytest.fixture(scope="module")
def problem(pump):
    variables = variables_for(pump, KEYS, None)
    op = operating_point(np.array([2000.0]), np.array([150.0]), 0.0, np.array([40.0]))
    return DesignProblem(pump, variables, NAMES, op)


@pytest.fixture(scope="module")
def at_initial(problem):
    x0 = np.array([v.initial for v in problem.variables])
    return x0, problem.evaluate(problem.u_of(x0))


# ---- inputs ----------------------------------------------------------------------------------


def test_bad_variables_and_constraints_are_refused(pump):
    with pytest.raises(PumpFileError, match="gears.teeth"):
        variables_for(pump, ["gears.teeth"], None)
    with pytest.raises(PumpFileError, match="close matches"):
        variables_for(pump, ["grooves.delivery.distanse_mm"], None)
    with pytest.raises(PumpFileError, match="strictly inside"):
        variables_for(pump, KEYS[:1], {KEYS[0]: (3.5, 4.0)})
    with pytest.raises(PumpFileError, match="not among the --vary keys"):
        variables_for(pump, KEYS[:1], {KEYS[1]: (0.1, 0.9)})
    with pytest.raises(PumpFileError, match="unknown name"):
        parse_constraint("contact_ration>=1.1")
    with pytest.raises(PumpFileError, match="not a number"):
        parse_constraint("contact_ratio>=high")
    c = parse_constraint("volumetric_efficiency<=+0.005")
    assert c.relative and c.limit == 0.005 and c.sense == "<="
    assert not parse_constraint("backlash>=0.01").relative


# ---- constraints against independent references --------------------------------------------


def _profile(z, x, rho, ha=1.25):
    gears = Gears(
        teeth=z,
        module=jnp.asarray(2.5e-3),
        pressure_angle=jnp.asarray(math.radians(20.0)),
        profile_shift=jnp.asarray(x),
        width=jnp.asarray(14.9e-3),
        centre_distance=jnp.asarray(31.9e-3),
    )
    tool = Tool(
        addendum_coeff=jnp.asarray(ha), dedendum_coeff=jnp.asarray(1.0),
        tip_radius_coeff=jnp.asarray(rho),
    )  # fmt: skip
    return gears, tool, rack.tooth_profile(gears, tool, 24, throw=False)


@pytest.mark.parametrize("z,rho", [(12, 0.38), (12, 0.1), (17, 0.25)])
def test_undercut_margin_changes_sign_where_the_generated_tooth_undercuts(z, rho):
    # The margin is the textbook limit; the generated profile finds the undercut on its own
    # (the fillet crosses the involute instead of meeting it tangentially).
    for x in np.linspace(-0.4, 0.8, 13):
        gears, tool, prof = _profile(z, float(x), rho)
        margin = float(undercut_margin(gears, tool))
        if abs(margin) > 1e-3:
            assert bool(prof.undercut) == (margin > 0), (z, rho, x, margin)


def test_constraints_of_the_reference_pump(at_initial):
    _, ev = at_initial
    c = ev.report["constraints"]
    assert float(c["groove_sealing"]) < 1e-9  # the shipped grooves seal
    assert abs(float(c["displacement"])) < 1e-12
    assert 1.05 < float(c["contact_ratio"]) < 2.0
    assert float(c["backlash"]) > 0.0
    assert float(c["tip_thickness"]) > 0.2
    # The smooth sealing surrogate is exactly zero when sealed, so it never pushes a sealed
    # design.
    assert ev.constraints_smooth["groove_sealing"] < 1e-9


# ---- gradients ----------------------------------------------------------------------------------


def test_design_gradient_matches_central_differences(problem, at_initial):
    x0, ev = at_initial
    assert ev.converged
    rows = ["peak_trapped_pressure", "cavitation", "volumetric_efficiency", "flow_lpm", "torque_Nm"]

    def values(e):
        return {**e.objectives, **e.outputs}

    base = values(ev)
    for j, v in enumerate(problem.variables):
        h = 3e-4 * abs(v.initial)  # 1e-3 misses the peak's curvature by 1.5 %
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        fp = values(problem.evaluate(problem.u_of(xp)))
        fm = values(problem.evaluate(problem.u_of(xm)))
        for r in rows:
            fd = (fp[r] - fm[r]) / (2 * h)
            ad = ev.gradient(problem, r)[j]
            scale = abs(base[r]) / abs(v.initial)
            assert abs(ad - fd) <= max(0.01 * abs(fd), 1e-3 * scale), (v.key, r, ad, fd)
    # Not vacuous: the groove moves the peak and the gap moves the flow.
    assert abs(ev.gradient(problem, "peak_trapped_pressure")[0]) > 1e-3
    assert abs(ev.gradient(problem, "flow_lpm")[1]) > 1e-3


# ---- the optimiser --------------------------------------------------------------------------


def test_optimiser_finds_the_bound_where_the_objective_is_monotone(problem, at_initial):
    # A wider lateral gap leaks more (laminar, h^3), so 1 - eta_vol falls toward the gap's
    # lower bound while the groove distance barely moves it. The optimum must take the gap to
    # its bound (within the logistic transform's reach) and lower the objective.
    _, ev = at_initial
    g = ev.gradient(problem, "volumetric_efficiency")
    assert g[1] > 50.0 * abs(g[0])
    res = optimise(problem, {"volumetric_efficiency": 1.0}, default_constraints(), max_iter=6)
    lo = problem.variables[1].lower
    hi = problem.variables[1].upper
    assert res.objective_optimum < res.objective_initial
    assert (res.optimum.x[1] - lo) / (hi - lo) < 0.1
    assert res.history[0]["iteration"] == 0 and len(res.history) >= 2
    assert all(c["met"] for c in res.constraint_table().values())


# ---- the command --------------------------------------------------------------------------


def test_optimise_command_end_to_end(tmp_path, capsys, problem):
    out = tmp_path / "study"
    code = main(
        [
            "optimise",
            "ref-8.2cc",
            "--vary",
            ",".join(KEYS),
            "--objective",
            "peak_trapped_pressure,cavitation:0.5",
            "--constraint",
            "volumetric_efficiency<=+0.005",
            "--points",
            POINT,
            "--max-iter",
            "1",
            "--scan",
            "0",
            "--out",
            str(out),
            "--json",
        ]
    )
    payload = json.loads(capsys.readouterr().out)
    assert code in (0, 1)  # one iteration need not converge; the files are written either way
    for k in ("variables", "objective_initial", "objective_optimum", "constraints", "iterations",
              "converged", "seconds", "pump_file"):  # fmt: skip
        assert k in payload
    assert set(payload["variables"]) == set(KEYS)
    assert payload["objective_optimum"] <= payload["objective_initial"]
    c = payload["constraints"]["volumetric_efficiency<=+0.005"]
    assert set(c) >= {"value", "limit", "active"}
    for name in ("pump.toml", "history.csv", "points.csv", "summary.json", "convergence.png",
                 "trapped_pressure.png"):  # fmt: skip
        assert (out / name).is_file(), name
    # The optimised pump is a pump file that the checks accept.
    assert main(["check", str(out / "pump.toml"), "--json"]) == 0
    capsys.readouterr()
    opt = load_pump(str(out / "pump.toml"))
    for k, v in payload["variables"].items():
        from gpjax_pump.pump.model import get_value

        assert float(get_value(opt, k)) == pytest.approx(v["optimum"], rel=1e-9)


def test_optimise_command_refuses_bad_input_before_any_work(tmp_path, capsys):
    base = ["optimise", "ref-8.2cc", "--out", str(tmp_path / "x"), "--json"]
    cases = [
        (["--vary", "gears.teeth", "--objective", "cavitation", "--points", POINT], "gears.teeth"),
        (["--vary", KEYS[0], "--objective", "noise", "--points", POINT], "unknown objective"),
        (["--vary", KEYS[0], "--objective", "cavitation", "--points", "2000/150"], "triples"),
        (
            [
                "--vary",
                KEYS[0],
                "--objective",
                "cavitation",
                "--points",
                POINT,
                "--constraint",
                "backlash=0",
            ],
            "NAME<=v",
        ),  # fmt: skip
    ]
    for extra, text in cases:
        assert main(base + extra) == 2
        err = json.loads(capsys.readouterr().out)
        assert text in json.dumps(err), (extra, err)
        assert not (tmp_path / "x").exists()


def test_sealing_check_names_the_groove_and_the_angle(pump, problem):
    from gpjax_pump.design import sealing_problems
    from gpjax_pump.geometry.build import build_geometry
    from gpjax_pump.pump.model import set_si
    from gpjax_pump.solver import build_model

    def hyd(p, geo):
        return build_model(p, geometry=geo, displacement_basis="eq102").hydraulics

    assert sealing_problems(hyd(pump, problem.geometry)) == []
    # Both grooves 0.3 mm from the line of centres: a chamber in the mesh reaches both.
    bad = set_si(pump, "grooves.delivery.distance_mm", 0.3e-3)
    bad = set_si(bad, "grooves.suction.distance_mm", 0.3e-3)
    problems = sealing_problems(hyd(bad, build_geometry(bad)))
    assert problems, "grooves 0.6 mm apart must leak through the trapped chamber"
    assert problems[0].startswith("grooves.")
    assert "shaft angle" in problems[0] and "deg" in problems[0]
