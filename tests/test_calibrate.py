"""Calibration: the loss gradient against finite differences, a noise-free recovery, and the
``bench synth`` / ``calibrate`` commands.

Every model evaluation here uses the same two operating points, one fitted key and the flow
alone, so the batched forward solve (:func:`gpjax_pump.solver.forward`) and the
residual-and-Jacobian function are each traced and compiled once, by the module-scoped
fixtures ``truth_file`` and ``first_evaluation``, and every later test and command loads them
(the persistent test cache keeps them for the next run); a point costs seconds after that.
A finite-difference study over more keys and steps is ``benchmarks/calibration.py
--gradient-check``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _shared import PROGRAMS, built_geometry

import gpjax_pump.cli as cli
import gpjax_pump.cli.bench as cli_bench
import gpjax_pump.cli.calibrate as cli_calibrate
from gpjax_pump import calibration as cal
from gpjax_pump import solver as sim
from gpjax_pump import units as u
from gpjax_pump.bench import load_performance_csv
from gpjax_pump.bench.synth import synthesize, write_synthetic
from gpjax_pump.cli import main
from gpjax_pump.cli.common import UsageError, parse_axis
from gpjax_pump.geometry import build as geometry_build
from gpjax_pump.hydraulics.model import operating_point
from gpjax_pump.pump.errors import PumpFileError
from gpjax_pump.pump.model import get_value, set_si, to_values

KEY = "lateral_gap.height_mm"
SPEEDS = (1500.0, 2500.0)
PRESSURE = 200.0
TEMPERATURE = 40.0
TRUTH_FACTOR = 1.3


def _geometry_key(pump):
    values = to_values(pump)
    return tuple(
        (k, v)
        for k, v in sorted(values.items())
        if cal.is_geometry_key(k) or k.startswith("numerics.")
    )


_GEOMETRY: dict = {}


def geometry_for(pump):
    """One geometry per geometry-relevant values: a lateral-gap change must not rebuild it."""
    key = _geometry_key(pump)
    if key not in _GEOMETRY:
        _GEOMETRY[key] = built_geometry(pump)
    return _GEOMETRY[key]


@pytest.fixture(scope="module")
def pump(reference_pumps):
    return reference_pumps["ref-8.2cc"]


@pytest.fixture(scope="module")
def geometry(pump):
    return geometry_for(pump)


@pytest.fixture(scope="module")
def op():
    """The two operating points, every field an array of two as ``bench synth`` builds them: a
    scalar suction pressure would be another shape, so another program to trace and compile."""
    return operating_point(
        np.asarray(SPEEDS), np.full(2, PRESSURE), np.zeros(2), np.full(2, TEMPERATURE)
    )


@pytest.fixture(scope="module")
def truth_file(pump, geometry, tmp_path_factory):
    """Noise-free synthetic data at 2 points from lateral gap +30 % (the library path); the
    first use of the exported forward program."""
    truth = set_si(pump, KEY, float(pump.lateral_gap.height) * TRUTH_FACTOR)
    res = synthesize(
        truth, SPEEDS, [PRESSURE], [TEMPERATURE], noise="none", seed=0, geometry=geometry,
        overrides=[f"{KEY}={get_value(truth, KEY)!r}"], programs=PROGRAMS,
    )  # fmt: skip
    path = tmp_path_factory.mktemp("truth") / "truth.csv"
    write_synthetic(path, res)
    return path


@pytest.fixture(scope="module")
def truth_data(truth_file):
    return load_performance_csv(truth_file)


@pytest.fixture(scope="module")
def first_evaluation(pump, geometry, truth_data):
    """The flow-only problem in the lateral gap and its evaluation at the pump's value: the
    first use of the residual-and-Jacobian program, which the fits below load again."""
    prob = cal.CalibrationProblem(
        pump, truth_data, [KEY], geometry=geometry, targets=("flow",), programs=PROGRAMS
    )
    u0 = prob.u_of(prob.initial)
    return prob, u0, prob.evaluate(u0)


@pytest.fixture
def no_cli_cache(monkeypatch):
    # The persistent cache is process-wide: main() must not move it off the tests' folder.
    monkeypatch.setattr(cli, "enable_compilation_cache", lambda: None)
    monkeypatch.setattr(geometry_build, "build_geometry", geometry_for)
    # ... and its exported programs are the ones the library tests above loaded or traced.
    for command in (cli_bench, cli_calibrate):
        monkeypatch.setattr(command, "programs_dir", lambda args: PROGRAMS)


# ---------------------------------------------------------------------------------------------
# Pure input checks (no model)
# ---------------------------------------------------------------------------------------------


def test_grid_values_lists_and_ranges():
    assert parse_axis("--x", "1000:3500:500") == [1000, 1500, 2000, 2500, 3000, 3500]
    assert parse_axis("--x", "50:250:50,300") == [50, 100, 150, 200, 250, 300]
    assert parse_axis("--x", "0.1:0.35:0.1") == pytest.approx([0.1, 0.2, 0.3])
    assert parse_axis("--x", "0:0.3:0.1") == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert parse_axis("--x", "30, 60") == [30, 60]
    for bad in ("", "a", "1:2", "3:1:1", "1:2:0", "1,1", "1,,2", "nan", "1:2:3:4"):
        with pytest.raises(UsageError, match="--x"):
            parse_axis("--x", bad)


def test_fit_keys_checked_with_close_matches():
    assert cal.check_fit_keys([KEY, "leakage.flank.cq_max"]) == (KEY, "leakage.flank.cq_max")
    with pytest.raises(PumpFileError) as e:
        cal.check_fit_keys(["lateral_gap.heigth_mm"])
    assert "lateral_gap.heigth_mm" in str(e.value) and KEY in str(e.value)
    with pytest.raises(PumpFileError, match="not a differentiable number"):
        cal.check_fit_keys(["leakage.flank.formulation"])
    with pytest.raises(PumpFileError, match="not a differentiable number"):
        cal.check_fit_keys(["numerics.newton_tol_bar"])
    with pytest.raises(PumpFileError, match="twice"):
        cal.check_fit_keys([KEY, KEY])
    assert "numerics.newton_tol_bar" not in cal.fittable_keys()
    assert cal.is_geometry_key("gears.module_mm") and not cal.is_geometry_key(KEY)


def test_bounds_defaults_clip_and_errors(pump):
    (x0, lo, hi), (c0, clo, chi) = cal.bounds_for(pump, (KEY, "leakage.flank.cq_max"), None)
    assert (lo, hi) == pytest.approx((x0 / 5, x0 * 5))
    assert chi == 1.0 and clo == pytest.approx(c0 / 5)  # cq_max <= 1 in the schema
    assert cal.parse_bounds([f"{KEY}=0.002:0.05"]) == {KEY: (0.002, 0.05)}
    for bad in (f"{KEY}=0.05", f"{KEY}:1:2", f"{KEY}=a:b"):
        with pytest.raises(PumpFileError, match="--bounds"):
            cal.parse_bounds([bad])
    with pytest.raises(PumpFileError, match="outside"):
        cal.bounds_for(pump, (KEY,), {KEY: (0.02, 0.05)})
    with pytest.raises(PumpFileError, match="lo < hi"):
        cal.bounds_for(pump, (KEY,), {KEY: (0.05, 0.002)})
    with pytest.raises(PumpFileError, match="not among the fitted"):
        cal.bounds_for(pump, (KEY,), {"leakage.flank.cq_max": (0.1, 0.9)})


# ---------------------------------------------------------------------------------------------
# The model
# ---------------------------------------------------------------------------------------------


def test_loss_gradient_matches_central_differences(
    pump, geometry, op, truth_data, first_evaluation
):
    """J^T r by forward-mode AD through the batched steady solve, against central differences
    of the cost from the plain forward solve (another code path), in the lateral gap height."""
    data = truth_data
    prob, u0, ev = first_evaluation
    assert ev.converged.all() and ev.jac.shape == (2, 1)
    grad_u = float((ev.jac.T @ ev.r)[0])
    # The same residuals from the forward solve, as the cost's finite differences need.
    h0 = float(pump.lateral_gap.height)

    def cost(h_si):
        flow, _, conv = sim.forward(set_si(pump, KEY, h_si), geometry, op, programs=PROGRAMS)
        assert np.asarray(conv).all()
        r = (np.asarray(flow) - data.flow) / data.flow_std
        return 0.5 * float(r @ r)

    assert cost(h0) == pytest.approx(ev.cost, rel=1e-9)
    step = 1e-2 * h0
    fd = (cost(h0 + step) - cost(h0 - step)) / (2 * step)  # d cost / d h (SI)
    dh_du = prob.dvalues_du(u0)[0] * u.MM  # d h (SI) / d u
    assert grad_u / dh_du == pytest.approx(fd, rel=2e-3)


def test_plain_and_exported_forward_agree(pump, geometry, op, tmp_path):
    """The library default (a plain jit) and the exported program the commands and the tests
    above use give the same flow and torque."""
    plain = sim.forward(pump, geometry, op)
    exported = sim.forward(pump, geometry, op, programs=PROGRAMS or tmp_path)
    for a, b in zip(plain, exported, strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12)
    assert np.asarray(plain[2]).all()


def test_recovers_lateral_gap_from_noise_free_data(pump, geometry, truth_data):
    data = truth_data
    assert data.is_synthetic()
    res = cal.calibrate(
        pump, data, [KEY], geometry=geometry, targets=("flow",), max_steps=15, programs=PROGRAMS
    )
    truth = get_value(pump, KEY) * TRUTH_FACTOR
    assert res.converged, res.reason
    assert res.values[0] == pytest.approx(truth, rel=1e-2)
    assert res.rms_flow_lpm_after < 0.1 * res.rms_flow_lpm_before
    assert res.rms_flow_lpm_after < 1e-3
    assert res.rms_torque_Nm_before is None
    # One parameter: its unscaled 1 sigma is 1 / |d r / d value| (r weighted by the std).
    assert res.jacobian.shape == (2, 1)
    assert res.std_unscaled[0] == pytest.approx(1.0 / np.linalg.norm(res.jacobian[:, 0]))
    d = res.to_dict()
    assert d["parameters"][KEY]["unit"] == "mm" and d["parameters"][KEY]["initial"] == 0.01
    assert d["synthetic_data"] and any("synthetic" in w for w in res.warnings)
    assert d["uncertainty_defaults_used"] == ["p_delivery_bar_std", "p_suction_bar_std",
                                              "speed_rpm_std", "T_oil_degC_std"]  # fmt: skip
    assert len(d["points"]) == 2 and all(p["used"] for p in d["points"])
    assert get_value(res.pump, KEY) == pytest.approx(res.values[0])


# ---------------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------------


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_bench_synth_writes_a_marked_repeatable_file(capsys, tmp_path, no_cli_cache):
    files = []
    for name in ("a.csv", "b.csv"):
        out = tmp_path / name
        code, stdout, err = _run(
            capsys, "bench", "synth", "ref-8.2cc", "--speeds-rpm", "1500:2500:1000",
            "--pressures-bar", f"{PRESSURE:g}", "--temperatures-c", f"{TEMPERATURE:g}",
            "--seed", "7", "--out", str(out), "--json",
        )  # fmt: skip
        assert code == 0, err
        obj = json.loads(stdout)
        assert obj["points"] == 2 and obj["synthetic"] and obj["dropped"] == []
        files.append(out)
    assert files[0].read_bytes() == files[1].read_bytes()
    data = load_performance_csv(files[0])
    assert data.is_synthetic() and data.n_points() == 2
    assert data.metadata["seed"] == "7" and data.metadata["pump"] == "ref-8.2cc"
    assert "Table 16" in data.metadata["noise"]
    assert "flow_lpm_std" in data.columns and "flow_lpm_std" not in data.uncertainty_defaults_used
    assert np.allclose(data.flow_std / u.LPM, 0.75)
    # Bad grids are refused before any work.
    code, _, err = _run(
        capsys, "bench", "synth", "ref-8.2cc", "--speeds-rpm", "0", "--pressures-bar", "100",
        "--temperatures-c", "40", "--out", str(tmp_path / "c.csv"),
    )  # fmt: skip
    assert code == 2 and "speed_rpm" in err and not (tmp_path / "c.csv").exists()
    code, _, err = _run(
        capsys, "bench", "synth", "ref-8.2cc", "--speeds-rpm", "1000:500:100",
        "--pressures-bar", "100", "--temperatures-c", "40", "--out", str(tmp_path / "c.csv"),
    )  # fmt: skip
    assert code == 2 and "--speeds-rpm" in err


def test_calibrate_command_json_and_bad_keys(capsys, tmp_path, truth_file, no_cli_cache):
    for bad, word in (
        ("lateral_gap.heigth_mm", "lateral_gap.height_mm"),
        ("leakage.flank.formulation", "not a differentiable number"),
        ("no.such_key", "not a key of the pump file"),
    ):
        code, out, err = _run(
            capsys, "calibrate", "ref-8.2cc", "--bench", str(truth_file), "--fit", bad, "--json"
        )
        assert code == 2, err
        assert word in err and word in out and json.loads(out)["error"]["problems"]
    code, _, err = _run(
        capsys, "calibrate", "ref-8.2cc", "--bench", str(tmp_path / "missing.csv"), "--fit", KEY
    )
    assert code == 2 and "missing.csv" in err
    # Started at the truth the fit stops at once: one evaluation, the JSON keys are the point.
    truth = 0.01 * TRUTH_FACTOR
    code, out, err = _run(
        capsys, "calibrate", "ref-8.2cc", "--bench", str(truth_file), "--fit", KEY,
        "--set", f"{KEY}={truth!r}", "--targets", "flow", "--out", str(tmp_path / "fit"),
        "--json",
    )  # fmt: skip
    assert code == 0, err
    obj = json.loads(out)
    for k in ("parameters", "rms_flow_lpm_before", "rms_flow_lpm_after", "rms_torque_Nm_before",
              "rms_torque_Nm_after", "converged", "iterations", "seconds", "warnings",
              "correlation", "uncertainty_defaults_used", "pump_file"):  # fmt: skip
        assert k in obj, k
    p = obj["parameters"][KEY]
    assert set(p) >= {"value", "std", "initial", "unit"} and p["value"] == pytest.approx(truth)
    assert obj["rms_torque_Nm_after"] is None and obj["converged"] is True
    from gpjax_pump.pump.loader import load_pump

    assert get_value(load_pump(obj["pump_file"]), KEY) == pytest.approx(p["value"], rel=1e-9)
    assert (tmp_path / "fit" / "calibration-flow.png").stat().st_size > 1000
    assert json.loads((tmp_path / "fit" / "calibration.json").read_text())["parameters"]


# ---------------------------------------------------------------------------------------------
# Experiment design
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("criterion", ["D", "A"])
def test_exchange_design_reaches_the_exhaustive_optimum(criterion):
    """Greedy start and Fedorov exchanges against every subset, on random information sets of
    ten candidates, three keys and two readings a point (log-normal scales, so some points
    dominate): the design found is the best one."""
    import itertools

    from gpjax_pump.calibration.design import _score, exchange_design

    for seed in range(40):
        rng = np.random.default_rng(seed)
        jac = rng.normal(size=(10, 2, 3)) * rng.lognormal(size=(10, 1, 1))
        info = np.einsum("ita,itb->iab", jac, jac)
        budget = int(rng.integers(2, 6))
        got = exchange_design(info, budget, criterion)
        assert len(set(got)) == budget
        none = np.zeros((3, 3))
        best = max(
            _score(info[list(c)].sum(axis=0), criterion, none)
            for c in itertools.combinations(range(10), budget)
        )
        assert _score(info[got].sum(axis=0), criterion, none) >= best - 1e-9 * abs(best)


def test_design_command_sigma_is_the_calibrations_own(capsys, first_evaluation, no_cli_cache):
    """`calibrate --design` on the two calibration points: the whole grid's 1 sigma is the one
    a calibration on those points reports (unscaled: the stated noise taken as right), and a
    design of one point knows the key less well than both."""
    prob, u0, ev = first_evaluation
    unc = cal.parameter_uncertainty(prob, ev, 2)
    code, out, err = _run(
        capsys, "calibrate", "ref-8.2cc", "--design", "--speeds-rpm", "1500:2500:1000",
        "--pressures-bar", f"{PRESSURE:g}", "--temperatures-c", f"{TEMPERATURE:g}",
        "--budget", "1", "--fit", KEY, "--targets", "flow", "--json",
    )  # fmt: skip
    assert code == 0, err
    obj = json.loads(out)
    assert obj["std_reference"][KEY] == pytest.approx(float(unc.std_unscaled[0]), rel=1e-9)
    assert obj["std"][KEY] > obj["std_reference"][KEY]
    (point,) = obj["design"]
    assert set(point) == {"speed_rpm", "p_delivery_bar", "T_oil_degC"}
    assert point["speed_rpm"] in SPEEDS and obj["candidates"] == 2 and obj["criterion"] == "D"
    for argv, word in (
        (["--design", "--speeds-rpm", "1500", "--pressures-bar", "200"], "--temperatures-c"),
        (["--speeds-rpm", "1500", "--bench", "x.csv", "--fit", KEY], "only with --design"),
        (["--design", "--speeds-rpm", "1500", "--pressures-bar", "200", "--temperatures-c",
          "40", "--budget", "2"], "--budget 2"),
    ):  # fmt: skip
        code, _, err = _run(capsys, "calibrate", "ref-8.2cc", *argv)
        assert code == 2 and word in err, err
