"""Bad input at the edges is refused as an input error (exit 2) before any work starts."""

import shutil

import numpy as np
import pytest

import gpjax_pump.cli as cli
from gpjax_pump.cli import main
from gpjax_pump.pump.errors import PumpFileError
from gpjax_pump.pump.loader import load_pump, parse_override, pump_path


@pytest.fixture(autouse=True)
def _no_cache(monkeypatch):
    # The persistent cache and the native log level are process-wide JAX settings.
    monkeypatch.setattr(cli, "enable_compilation_cache", lambda: None)
    monkeypatch.setattr(cli, "quiet_native_logs", lambda: None)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


# --- pump files -----------------------------------------------------------------------------


def test_pump_file_with_a_byte_order_mark_loads(tmp_path):
    text = pump_path("ref-8.2cc").read_text(encoding="utf-8")
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    # The default pump is run in: its bore profile goes beside the copy.
    profile = load_pump("ref-8.2cc").housing.bore_profile_file
    shutil.copy(pump_path("ref-8.2cc").parent / profile, tmp_path / profile)
    assert load_pump(path).name == load_pump("ref-8.2cc").name


@pytest.mark.parametrize(
    "text",
    ["x = " + "[" * 5000 + "]" * 5000, "x = " + "{a = " * 500 + "1" + "}" * 500],
)
def test_deeply_nested_pump_file_is_a_pump_file_error(tmp_path, capsys, text):
    path = tmp_path / "deep.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(PumpFileError, match="nested more than"):
        load_pump(path)
    code, _, err = run(capsys, "check", str(path))
    assert code == 2 and "deep.toml" in err and "nested" in err


def test_deeply_nested_override_is_a_pump_file_error():
    with pytest.raises(PumpFileError, match="gears.width_mm"):
        parse_override("gears.width_mm=" + "[" * 5000 + "]" * 5000)


def test_overlong_file_name_is_a_pump_file_error(tmp_path, capsys):
    name = str(tmp_path / ("p" * 5000 + ".toml"))
    with pytest.raises(PumpFileError, match="not a usable file name"):
        load_pump(name)
    code, _, err = run(capsys, "check", name)
    assert code == 2 and "not a usable file name" in err


# --- bench synth ----------------------------------------------------------------------------


def _refuse(message: str):
    def refuse(*args, **kwargs):
        raise AssertionError(message)

    return refuse


@pytest.fixture
def no_solve(monkeypatch):
    """Any solve fails the test: these checks must come before the work."""
    import gpjax_pump.bench.synth as synth

    refuse = _refuse("the model was solved before the input was checked")
    monkeypatch.setattr(synth, "synthesize", refuse)
    monkeypatch.setattr("gpjax_pump.cli.bench.geometry_of", refuse)


def synth_argv(out, *extra):
    return [
        "bench", "synth", "ref-8.2cc", "--speeds-rpm", "1000", "--pressures-bar", "50",
        "--temperatures-c", "50", "--out", str(out), *extra,
    ]  # fmt: skip


def test_negative_seed_is_refused_naming_the_option(tmp_path, capsys, no_solve):
    code, _, err = run(capsys, *synth_argv(tmp_path / "s.csv", "--seed", "-1"))
    assert code == 2 and "--seed -1" in err and ">= 0" in err


# --- negative option values -----------------------------------------------------------------


@pytest.mark.parametrize("value", ["-10,20", "-20:40:10", "-1e1", "-5"])
def test_negative_lists_are_option_values(value):
    from gpjax_pump.cli import build_parser, join_negative_values

    parser = build_parser()
    argv = ["sweep", "ref-8.2cc", "--speeds-rpm", "1000", "--pressures-bar", "50"]
    argv += ["--temperatures-c", value, "--out", "o"]
    args = parser.parse_args(join_negative_values(parser, argv))
    assert args.temperatures_c == value


def test_only_numbers_after_value_options_are_joined():
    from gpjax_pump.cli import build_parser, join_negative_values

    parser = build_parser()
    argv = ["sweep", "x", "--json", "-1", "--speeds-rpm", "-a", "--", "--out", "-2"]
    assert join_negative_values(parser, argv) == argv


@pytest.mark.parametrize("command", ["sweep", "bench"])
def test_negative_speeds_reach_the_range_check(tmp_path, capsys, no_solve, command):
    argv = ["ref-8.2cc", "--speeds-rpm", "-1000,1000", "--pressures-bar", "50"]
    argv += ["--temperatures-c", "-10,20"]
    if command == "sweep":
        argv = ["sweep", *argv, "--out", str(tmp_path / "o")]
    else:
        argv = ["bench", "synth", *argv, "--out", str(tmp_path / "s.csv")]
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert "speed_rpm = -1000" in err and "is outside" in err and "temperature" not in err


# --- bench numbers with a comma -------------------------------------------------------------


def test_comma_that_may_be_a_thousands_separator_is_called_ambiguous(tmp_path):
    from gpjax_pump.bench import BenchFileError, load_performance_csv

    header = "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,torque_Nm"
    path = tmp_path / "b.csv"
    path.write_text(f'{header}\n"1,500",0,100,30,12.0,15.5\n', encoding="utf-8")
    with pytest.raises(BenchFileError) as info:
        load_performance_csv(path)
    text = str(info.value)
    assert "ambiguous" in text and "1500 or 1.5" in text and "decimal point" not in text


@pytest.mark.parametrize(
    "cell, phrase",
    [
        ("1,5", "use '.' as decimal point"),
        ("0,500", "use '.' as decimal point"),
        ("1,500", "write 1500 or 1.5"),
        ("1,500,000", "write 1500000"),
        ("1,500.5", "write 1500.5"),
    ],
)
def test_comma_hints_never_suggest_a_wrong_number(cell, phrase):
    from gpjax_pump.bench.table import number

    reason = number(cell)
    assert isinstance(reason, str) and phrase in reason
    if cell.count(",") > 1 or "." in cell:
        assert "decimal" not in reason


# --- delivery below suction -----------------------------------------------------------------


def test_delivery_below_suction_is_refused_naming_both():
    from gpjax_pump import solver as sim

    with pytest.raises(PumpFileError) as info:
        sim.check_operating_point(1000.0, 5.0, 10.0)
    text = str(info.value)
    assert info.value.key == "p_delivery_bar"
    assert "p_delivery_bar = 5 bar is below p_suction_bar = 10 bar" in text
    sim.check_operating_point(1000.0, 10.0, 10.0)  # no load is a valid point
    with pytest.raises(PumpFileError, match="p_delivery_bar = 2 bar is below"):
        sim.check_operating_point(np.array([1000.0, 1000.0]), np.array([20.0, 2.0]), 5.0)


@pytest.mark.parametrize("command", ["simulate", "sweep", "bench"])
def test_delivery_below_suction_exits_2_before_work(tmp_path, capsys, no_solve, command):
    if command == "simulate":
        argv = ["simulate", "ref-8.2cc", "--speed-rpm", "1000", "--pressure-bar", "5"]
    else:
        argv = [*(["sweep"] if command == "sweep" else ["bench", "synth"]), "ref-8.2cc"]
        argv += ["--speeds-rpm", "1000", "--pressures-bar", "20,5", "--temperatures-c", "40"]
        argv += ["--out", str(tmp_path / ("o" if command == "sweep" else "s.csv"))]
    code, _, err = run(capsys, *argv, "--suction-bar", "10")
    assert code == 2 and "p_delivery_bar = 5" in err and "below" in err


# --- bearing clearance ratio ----------------------------------------------------------------


@pytest.mark.parametrize(
    "diameter, clearance, ratio",
    [("1", "1", "C/R = 2"), ("16", "1", "C/R = 0.125"), ("16", "0.0001", "C/R = 1.25e-05")],
)
def test_impossible_bearing_clearance_is_refused(capsys, diameter, clearance, ratio):
    sets = [f"bearings.journal_diameter_mm={diameter}", f"bearings.radial_clearance_mm={clearance}"]
    with pytest.raises(PumpFileError) as info:
        load_pump("ref-8.2cc", sets)
    line = next(p for p in info.value.problems if p.key == "bearings.radial_clearance_mm")
    assert ratio in line.reason and "[0.0001, 0.02]" in line.reason
    code, _, err = run(capsys, "check", "ref-8.2cc", *(a for s in sets for a in ("--set", s)))
    assert code == 2 and "bearings.radial_clearance_mm" in err


@pytest.mark.parametrize("name", ["ref-8.2cc", "ref-16cc"])
def test_reference_bearings_are_inside_the_clearance_band(capsys, name):
    from gpjax_pump.pump.validation import CLEARANCE_RATIO

    b = load_pump(name).bearings
    assert CLEARANCE_RATIO[0] < float(b.radial_clearance) / (0.5 * float(b.journal_diameter))
    assert run(capsys, "check", name)[0] == 0


# --- outputs that exist -----------------------------------------------------------------------


def test_bench_synth_keeps_an_existing_file_without_force(tmp_path, capsys, no_solve):
    out = tmp_path / "measured.csv"
    out.write_text("real measurements\n", encoding="utf-8")
    code, _, err = run(capsys, *synth_argv(out))
    assert code == 2 and str(out) in err and "--force" in err
    assert out.read_text(encoding="utf-8") == "real measurements\n"
    # With --force the check lets it through to the work (refused here by the fixture).
    assert run(capsys, *synth_argv(out, "--force"))[0] == 1


def test_bench_synth_output_folder_is_checked_before_the_solve(tmp_path, capsys, no_solve):
    code, _, err = run(capsys, *synth_argv(tmp_path / "absent" / "s.csv"))
    assert code == 2 and "--out" in err and "does not exist" in err
    code, _, err = run(capsys, *synth_argv(tmp_path))
    assert code == 2 and "is a folder" in err


@pytest.fixture
def no_calibration(monkeypatch):
    import gpjax_pump.calibration as cal

    refuse = _refuse("the calibration ran before the outputs were checked")
    monkeypatch.setattr(cal, "calibrate", refuse)
    monkeypatch.setattr("gpjax_pump.cli.calibrate.geometry_of", refuse)


@pytest.mark.parametrize("name", ["ref-8.2cc-calibrated.toml", "calibration.json"])
def test_calibrate_keeps_earlier_results_without_force(tmp_path, capsys, no_calibration, name):
    from pathlib import Path

    bench = Path(__file__).resolve().parent.parent / "calibration" / "examples"
    bench = bench / "synthetic_8p2cc_lateral_gap_truth.csv"
    (tmp_path / name).write_text("earlier\n", encoding="utf-8")
    argv = ["calibrate", "ref-8.2cc", "--bench", str(bench), "--fit", "lateral_gap.height_mm"]
    argv += ["--out", str(tmp_path)]
    code, _, err = run(capsys, *argv)
    assert code == 2 and str(tmp_path / name) in err and "--force" in err
    assert (tmp_path / name).read_text(encoding="utf-8") == "earlier\n"
    assert run(capsys, *argv, "--force")[0] == 1
