"""Bench-file loaders and writers (gpjax_pump.bench): validation messages, SI conversion,
default uncertainties, writer round trips, and a fuzz test that only BenchFileError escapes."""

from __future__ import annotations

import math
import pickle
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpjax_pump.bench import (
    PERFORMANCE_COLUMNS,
    RIPPLE_COLUMNS,
    RIPPLE_OPERATING_POINT_KEYS,
    THESIS_BENCH_UNCERTAINTY,
    BenchFileError,
    PerformanceData,
    RippleData,
    load_performance_csv,
    load_ripple_csv,
    parse_performance_csv,
    parse_ripple_csv,
    write_performance_csv,
    write_ripple_csv,
)
from gpjax_pump.bench.columns import UNIT_HINTS
from gpjax_pump.edges import UNITS, InputError, Quantity

EXAMPLES = Path(__file__).resolve().parent.parent / "calibration" / "examples"

HEADER = "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,torque_Nm"
VALID = (
    "# synthetic: true\n"
    "# seed: 3\n"
    f"{HEADER}\n"
    "1500,0,100,30,12.0,15.5\n"
    "1500,0,200,30,11.6,29.0\n"
    "2500,-0.2,200,60,19.0,30.1\n"
)
# data rows of VALID: row 2 = line 4, row 3 = line 5, row 4 = line 6


def write(tmp_path: Path, text: str, name: str = "bench.csv") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def plain(rows: list[str], header: str = HEADER) -> str:
    return header + "\n" + "\n".join(rows) + "\n"


def rows_ok() -> list[str]:
    return ["1500,0,100,30,12.0,15.5", "1500,0,200,30,11.6,29.0", "2500,-0.2,200,60,19.0,30.1"]


# ---------------------------------------------------------------------------------------------
# Bad performance files: (text, row, column, words that must appear in the message)
# ---------------------------------------------------------------------------------------------

BAD_PERFORMANCE = {
    "missing_column": (
        plain(["1500,0,100,12.0"], "speed_rpm,p_suction_bar,p_delivery_bar,flow_lpm"),
        1, None, ["required column 'T_oil_degC' is missing", "degC"],
    ),
    "unknown_column_suggestion": (
        plain(["1500,0,100,30,12.0,15"], "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,"
              "flow_lpm,torqe_Nm"),
        1, "torqe_Nm", ["unknown column", "did you mean 'torque_Nm'"],
    ),
    "wrong_unit_speed": (
        plain(["25,0,100,30,12.0"], "speed_rps,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm"),
        1, "speed_rps", ["rpm", "'speed_rpm'", "x 60"],
    ),
    "wrong_unit_pressure": (
        plain(["1500,0,1450,30,12.0"],
              "speed_rpm,p_suction_bar,p_delivery_psi,T_oil_degC,flow_lpm"),
        1, "p_delivery_psi", ["bar (gauge)", "'p_delivery_bar'", "psi"],
    ),
    "absolute_pressure": (
        plain(["1500,1,100,30,12.0"],
              "speed_rpm,p_suction_bar_abs,p_delivery_bar,T_oil_degC,flow_lpm"),
        1, "p_suction_bar_abs", ["gauge", "1.01325"],
    ),
    "empty_cell": (
        plain(["1500,0,100,30,12.0,15.5", "1500,0,200,30,,29.0"]),
        3, "flow_lpm", ["empty cell"],
    ),
    "nan": (
        plain(["1500,0,100,30,12.0,NaN"]),
        2, "torque_Nm", ["NaN is not allowed"],
    ),
    "inf": (
        plain(["1500,0,100,inf,12.0,1"]),
        2, "T_oil_degC", ["not a finite number"],
    ),
    "text_in_number": (
        plain(["1500,0,100,30,12.0,15.5", "1500,0,200,thirty,11.6,29.0"]),
        3, "T_oil_degC", ["'thirty' is not a number"],
    ),
    "negative_speed": (
        plain(["1500,0,100,30,12.0,15.5", "-1500,0,200,30,11.6,29.0"]),
        3, "speed_rpm", ["out of range", "(0, 20000] rpm"],
    ),
    "delivery_below_suction": (
        plain(["1500,5,2,30,12.0,15.5"]),
        2, "p_delivery_bar", ["below p_suction_bar", "gauge"],
    ),
    "absurd_temperature": (
        plain(["1500,0,100,30,12.0,15.5", "1500,0,200,30,11.6,29.0", "1500,0,300,450,11.0,40"]),
        4, "T_oil_degC", ["out of range", "[-40, 200] degC"],
    ),
    "absurd_flow": (
        plain(["1500,0,100,30,9000,15.5"]),
        2, "flow_lpm", ["[0, 5000] L/min"],
    ),
    "duplicate_points": (
        plain(["1500,0,100,30,12.0,15.5", "1500,0,200,30,11.6,29.0", "1500,0,100.0004,30,12.1,15"]),
        4, None, ["rows 2 and 4", "same operating point"],
    ),
    "header_only": (HEADER + "\n", 1, None, ["no data rows"]),
    "empty_file": ("", None, None, ["empty"]),
    "comments_only": ("# synthetic: true\n# seed: 1\n", None, None, ["only comment lines"]),
    "duplicate_header_name": (
        plain(["1500,0,100,30,12.0,12.0"],
              "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,flow_lpm"),
        1, "flow_lpm", ["appears twice", "columns 5 and 6"],
    ),
    "repeated_header_row": (
        plain(["1500,0,100,30,12.0,15.5", HEADER, "1500,0,200,30,11.6,29.0"]),
        3, None, ["repeats the header"],
    ),
    "std_zero": (
        plain(["1500,0,100,30,12.0,0.0"],
              "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,flow_lpm_std"),
        2, "flow_lpm_std", ["(0, 100) L/min"],
    ),
    "std_negative": (
        plain(["1500,0,100,30,12.0,-0.3"],
              "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,torque_Nm,torque_Nm_std"),
        2, "torque_Nm_std", ["out of range"],
    ),
    "std_without_value": (
        plain(["1500,0,100,30,12.0,0.3"],
              "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,torque_Nm_std"),
        1, "torque_Nm_std", ["uncertainty of 'torque_Nm'", "not in the file"],
    ),
    "no_measured_column": (
        plain(["1500,0,100,30"], "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC"),
        1, None, ["flow_lpm", "torque_Nm", "at least one"],
    ),
    "cell_count": (
        plain(["1500,0,100,30,12.0,15.5", "1500,0,200,30,11.6"]),
        3, None, ["5 cells", "6 columns"],
    ),
    "comment_after_header": (
        plain(["1500,0,100,30,12.0,15.5", "# late remark", "1500,0,200,30,11.6,29.0"]),
        3, None, ["only before the header"],
    ),
    "tab_separator": (
        "speed_rpm\tp_suction_bar\tp_delivery_bar\tT_oil_degC\tflow_lpm\n1500\t0\t100\t30\t12.0\n",
        1, None, ["tab", "comma-separated"],
    ),
    "decimal_comma_with_thousands_dot": (
        "speed_rpm;p_suction_bar;p_delivery_bar;T_oil_degC;flow_lpm\n1.500;0;100;30;12,0\n",
        2, "speed_rpm", ["'1.500'", "thousands", "';'-separated"],
    ),
    "decimal_comma_mixed": (
        "speed_rpm;p_suction_bar;p_delivery_bar;T_oil_degC;flow_lpm\n1500;0;100;30;1.012,5\n",
        2, "flow_lpm", ["mixes '.' and ','"],
    ),
    "unbalanced_quote": (
        plain(['1500,0,100,30,12.0,"15.5']),
        2, None, ["quotes"],
    ),
    "bad_sensor_error_k": (
        "# sensor_error_k: 0.2\n" + plain(rows_ok()),
        None, "sensor_error_k", ["[1, 10]"],
    ),
    "empty_sample": (
        plain(["1500,0,100,30,12.0,"], "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,"
              "flow_lpm,sample"),
        2, "sample", ["empty cell"],
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD_PERFORMANCE))
def test_bad_performance_file_rejected(tmp_path, case):
    text, row, column, words = BAD_PERFORMANCE[case]
    path = write(tmp_path, text)
    with pytest.raises(BenchFileError) as info:
        load_performance_csv(path)
    err = info.value
    assert isinstance(err, ValueError)
    assert err.path == path
    assert (err.row, err.column) == (row, column), str(err)
    msg = str(err)
    for w in words:
        assert w in msg, (w, msg)
    for line in msg.splitlines():  # every line is complete: names the file first
        assert line.startswith(str(path) + ":"), line
    if row is not None:
        assert f"row {row}" in err.one_line()
    if column is not None:
        assert repr(column) in err.one_line()


def test_row_numbers_follow_spreadsheet_and_lines_count_comments(tmp_path):
    text = "# a: 1\n# b: 2\n" + plain(["1500,0,100,30,12.0,15.5", "1500,0,200,30,11.6,x"])
    with pytest.raises(BenchFileError) as info:
        load_performance_csv(write(tmp_path, text))
    err = info.value
    assert (err.row, err.line, err.column) == (3, 5, "torque_Nm")
    assert "row 3 (line 5), column 'torque_Nm'" in str(err)


def test_several_problems_reported_together_in_file_order(tmp_path):
    text = plain(["-1,0,100,30,12.0,15.5", "1500,0,200,30,abc,29.0", "1500,0,100,300,11,2"])
    with pytest.raises(BenchFileError) as info:
        load_performance_csv(write(tmp_path, text))
    err = info.value
    assert len(err.problems) == 3
    assert [(p.row, p.column) for p in err.problems] == [
        (2, "speed_rpm"),
        (3, "flow_lpm"),
        (4, "T_oil_degC"),
    ]
    assert len(str(err).splitlines()) == 3
    assert (err.row, err.column) == (2, "speed_rpm")


def test_many_problems_are_capped(tmp_path):
    text = plain([f"{1500 + i},0,100,30,nan,1" for i in range(60)])
    with pytest.raises(BenchFileError) as info:
        load_performance_csv(write(tmp_path, text))
    lines = str(info.value).splitlines()
    assert len(lines) == 31 and "30 more problem(s)" in lines[-1]


def test_missing_file_and_bad_encoding(tmp_path):
    with pytest.raises(BenchFileError, match="file not found"):
        load_performance_csv(tmp_path / "nope.csv")
    p = tmp_path / "latin1.csv"
    p.write_bytes(("# T in \xb0C\n" + plain(rows_ok())).encode("latin-1"))
    with pytest.raises(BenchFileError, match="UTF-8") as info:
        load_performance_csv(p)
    assert info.value.line == 1


def test_unknown_column_does_not_also_claim_the_column_missing(tmp_path):
    text = plain(["25,0,100,30,12.0"], "speed_rps,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm")
    with pytest.raises(BenchFileError) as info:
        load_performance_csv(write(tmp_path, text))
    assert len(info.value.problems) == 1


def test_errors_and_columns_are_the_shared_edge_types():
    with pytest.raises(InputError) as info:
        parse_performance_csv(plain(["-1,0,100,30,nan,1"]), path="x.csv")
    err = info.value
    assert isinstance(err, BenchFileError)
    assert [p.one_line() for p in err.problems] == str(err).splitlines()
    specs = [*PERFORMANCE_COLUMNS.values(), *RIPPLE_COLUMNS.values()]
    specs += list(RIPPLE_OPERATING_POINT_KEYS.values())
    dimensions = {unit.dimension for unit in UNITS.values()}
    for spec in specs:
        assert isinstance(spec, Quantity) and spec.unit in UNITS
        assert spec.kind == "str" or spec.dimension == UNITS[spec.unit].dimension
        np.testing.assert_array_equal(spec.to_si(1.0), 1.0 * spec.scale + spec.offset)
    assert set(UNIT_HINTS) <= dimensions
    # An uncertainty is a difference: no offset, a temperature's spread is the same in K.
    assert PERFORMANCE_COLUMNS["T_oil_degC_std"].to_si(0.5) == 0.5
    assert PERFORMANCE_COLUMNS["T_oil_degC"].to_si(0.0) == pytest.approx(273.15)


def test_error_pickles():
    with pytest.raises(BenchFileError) as info:
        parse_performance_csv(plain(["-1,0,100,30,nan,1"]), path="x.csv")
    e2 = pickle.loads(pickle.dumps(info.value))
    assert str(e2) == str(info.value) and e2.row == info.value.row


# ---------------------------------------------------------------------------------------------
# Valid performance files
# ---------------------------------------------------------------------------------------------


def test_valid_file_with_metadata_and_defaults(tmp_path):
    d = load_performance_csv(write(tmp_path, VALID))
    assert isinstance(d, PerformanceData)
    assert d.n_points() == 3 and d.has_flow() and d.has_torque()
    assert dict(d.metadata) == {"synthetic": "true", "seed": "3"}
    assert d.is_synthetic()
    np.testing.assert_allclose(d.speed, [1500 * math.pi / 30] * 2 + [2500 * math.pi / 30])
    np.testing.assert_allclose(d.p_delivery, [1e7, 2e7, 2e7])
    np.testing.assert_allclose(d.p_suction, [0, 0, -2e4])
    np.testing.assert_allclose(d.T_oil, [303.15, 303.15, 333.15])
    np.testing.assert_allclose(d.flow, np.array([12.0, 11.6, 19.0]) / 60000)
    np.testing.assert_allclose(d.torque, [15.5, 29.0, 30.1])
    assert d.T_delivery is None and d.sample is None
    assert list(d.rows) == [2, 3, 4] and list(d.lines) == [4, 5, 6]
    # every uncertainty defaulted, recorded by name
    assert set(d.uncertainty_defaults_used) == {
        "flow_lpm_std", "torque_Nm_std", "p_delivery_bar_std", "p_suction_bar_std",
        "speed_rpm_std", "T_oil_degC_std",
    }  # fmt: skip
    np.testing.assert_allclose(d.flow_std, 0.75 / 60000)
    np.testing.assert_allclose(d.torque_std, 0.5)
    np.testing.assert_allclose(d.p_delivery_std, 3e5)
    np.testing.assert_allclose(d.p_suction_std, 0.05e5)
    np.testing.assert_allclose(d.speed_std, 2 * math.pi / 30)  # 2 rpm
    np.testing.assert_allclose(d.T_oil_std, [0.21, 0.21, 0.27])
    lines = d.describe_uncertainties()
    assert len(lines) == 6 and all("Table 16" in s for s in lines)
    with pytest.raises(ValueError):
        d.speed[0] = 1.0  # read-only arrays


def test_std_columns_replace_defaults(tmp_path):
    text = plain(
        ["1500,0,100,30,12.0,0.2,15.5,0.1,1.5", "1500,0,200,30,11.6,0.3,29.0,0.2,2.5"],
        "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,flow_lpm_std,torque_Nm,"
        "torque_Nm_std,p_delivery_bar_std",
    )
    d = load_performance_csv(write(tmp_path, text))
    np.testing.assert_allclose(d.flow_std, np.array([0.2, 0.3]) / 60000)
    np.testing.assert_allclose(d.torque_std, [0.1, 0.2])
    np.testing.assert_allclose(d.p_delivery_std, [1.5e5, 2.5e5])
    assert d.uncertainty_defaults_used == ("p_suction_bar_std", "speed_rpm_std", "T_oil_degC_std")


def test_sensor_error_k_divides_defaults_only(tmp_path):
    text = "# sensor_error_k: 2\n" + plain(
        ["1500,0,100,30,12.0,0.2,15.5"],
        "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,flow_lpm_std,torque_Nm",
    )
    d = load_performance_csv(write(tmp_path, text))
    assert d.sensor_error_k == 2.0
    np.testing.assert_allclose(d.flow_std, 0.2 / 60000)  # the file's own: untouched
    np.testing.assert_allclose(d.torque_std, 0.25)
    np.testing.assert_allclose(d.p_delivery_std, 1.5e5)
    assert "sensor_error_k = 2" in d.describe_uncertainties()[0]


def test_flow_only(tmp_path):
    text = plain(["1500,0,100,30,12.0", "2000,0,100,30,16.0"],
                 "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm")  # fmt: skip
    d = load_performance_csv(write(tmp_path, text))
    assert d.has_flow() and not d.has_torque()
    assert d.torque is None and d.torque_std is None
    assert "torque_Nm_std" not in d.uncertainty_defaults_used
    assert "flow_lpm_std" in d.uncertainty_defaults_used


def test_torque_only_with_negative_torque_and_samples(tmp_path):
    text = plain(
        ['1500,0,100,30,15.5,"No. 1, left"', "1500,0,100,30,-3.0,No.3"],
        "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,torque_Nm,sample",
    )
    d = load_performance_csv(write(tmp_path, text))  # same point, different samples: allowed
    assert d.has_torque() and not d.has_flow() and d.flow_std is None
    assert d.sample == ("No. 1, left", "No.3")
    np.testing.assert_allclose(d.torque, [15.5, -3.0])


def test_any_column_order_crlf_bom_blank_lines_and_free_comments(tmp_path):
    text = (
        "\ufeff# free remark without a key\r\n# operator: A. N. Other\r\n\r\n"
        "flow_lpm , T_oil_degC,p_delivery_bar,p_suction_bar,speed_rpm,T_delivery_degC\r\n"
        " 12.0, 30 ,100,0,1500,31\r\n\r\n11.0,30,200,0,1500,33\r\n\r\n"
    )
    d = load_performance_csv(write(tmp_path, text))
    assert d.n_points() == 2
    assert d.columns[0] == "flow_lpm"
    assert d.metadata["operator"] == "A. N. Other"
    assert d.comments == ("free remark without a key",)
    np.testing.assert_allclose(d.T_delivery, [304.15, 306.15])
    assert list(d.rows) == [2, 4]  # the blank line is a spreadsheet row too


def test_a_decimal_comma_export_reads_as_the_comma_file_does(tmp_path):
    """A spreadsheet in a decimal-comma locale exports ';'-separated cells with ',' decimals
    (and often CRLF and a byte-order mark): the same numbers, and a note saying how it was read."""
    euro = "\ufeff# operator: A. N. Other\r\n" + "\r\n".join(
        [HEADER.replace(",", ";")] + [r.replace(",", ";").replace(".", ",") for r in rows_ok()]
    )
    d = load_performance_csv(write(tmp_path, euro, "euro.csv"))
    ref = load_performance_csv(write(tmp_path, plain(rows_ok())))
    for name in ("speed", "p_suction", "p_delivery", "T_oil", "flow", "torque", "flow_std"):
        np.testing.assert_array_equal(getattr(d, name), getattr(ref, name))
    assert list(d.rows) == list(ref.rows) and d.metadata["operator"] == "A. N. Other"
    assert any("decimal-comma" in n for n in d.notes) and ref.notes == ()
    text = OP_HEADER + ripple_body(100).replace(",", ";").replace(".", ",")
    r = load_ripple_csv(write(tmp_path, text, "euro_ripple.csv"))
    r_ref = load_ripple_csv(write(tmp_path, OP_HEADER + ripple_body(100), "ripple.csv"))
    np.testing.assert_array_equal(r.p_delivery, r_ref.p_delivery)
    np.testing.assert_array_equal(r.time, r_ref.time)
    assert any("decimal-comma" in n for n in r.notes)


def test_columns_a_bench_adds_are_ignored_with_a_note_but_misspelt_ones_are_errors(tmp_path):
    header = "timestamp," + HEADER + ",operator,channel_7_V"
    rows = [f"2026-12-0{k + 1} 10:00,{r},A. N. Other,{0.5 * k}" for k, r in enumerate(rows_ok())]
    d = load_performance_csv(write(tmp_path, plain(rows, header)))
    ref = load_performance_csv(write(tmp_path, plain(rows_ok()), "ref.csv"))
    assert d.columns == ref.columns
    np.testing.assert_array_equal(d.torque, ref.torque)
    (note,) = d.notes
    assert "ignored 3 column(s)" in note and "'timestamp'" in note and "'channel_7_V'" in note
    assert "timestamp" not in d.to_file_units()
    for wrong, meant in (("torqe_Nm", "torque_Nm"), ("speed_rps", "speed_rpm")):
        text = plain(rows_ok(), HEADER.replace(meant, wrong))
        with pytest.raises(BenchFileError) as e:
            load_performance_csv(write(tmp_path, text, "wrong.csv"))
        assert wrong in str(e.value) and meant in str(e.value)


def test_defaults_table_matches_thesis_table_16():
    got = {k: (v.absolute, v.relative) for k, v in THESIS_BENCH_UNCERTAINTY.items()}
    assert got == {
        "flow_lpm_std": (0.75, 0.0),  # 0.3 % of 250 L/min
        "torque_Nm_std": (0.5, 0.0),  # 0.05 % of 1000 N m
        "p_delivery_bar_std": (3.0, 0.0),  # 0.5 % of 600 bar
        "p_suction_bar_std": (0.05, 0.0),  # 0.5 % of 10 bar
        "speed_rpm_std": (2.0, 0.0),
        "T_oil_degC_std": (0.15, 0.002),  # PT100 class A
    }


def test_examples_load():
    d = load_performance_csv(EXAMPLES / "format_example.csv")
    assert d.n_points() == 3 and d.is_synthetic()
    assert "not measured" in d.metadata["note"]
    r = load_ripple_csv(EXAMPLES / "ripple_example.csv")
    assert r.n_samples() == 200 and r.is_synthetic()
    assert r.sample_rate_hz == pytest.approx(10_000)
    assert r.operating_point_source == "sidecar"


# ---------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------


def test_writer_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    n = 7
    rows = {
        "sample": ["No.1"] * 4 + ['odd, "quoted"'] * 3,
        "speed_rpm": rng.uniform(500, 3000, n),
        "p_suction_bar": rng.uniform(-0.5, 1, n),
        "p_delivery_bar": rng.uniform(10, 250, n),
        "T_oil_degC": rng.uniform(20, 70, n),
        "flow_lpm": rng.uniform(1, 40, n),
        "flow_lpm_std": rng.uniform(0.1, 1, n),
        "torque_Nm": rng.uniform(-5, 40, n),
    }
    meta = {"synthetic": True, "generator": "test", "seed": 3}
    path = tmp_path / "sub" / "out.csv"
    returned = write_performance_csv(path, rows, meta)
    loaded = load_performance_csv(path)
    assert path.read_text().startswith("# synthetic: true\n# generator: test\n# seed: 3\n")
    assert dict(loaded.metadata) == {"synthetic": "true", "generator": "test", "seed": "3"}
    back = loaded.to_file_units()
    assert set(back) == set(rows)
    for k, v in rows.items():
        if k == "sample":
            assert list(back[k]) == v
        else:
            np.testing.assert_array_equal(back[k], v)  # bit for bit
    for d in (returned, loaded):
        np.testing.assert_array_equal(d.speed, loaded.speed)
    # write the loaded data again: identical file
    path2 = tmp_path / "again.csv"
    write_performance_csv(path2, loaded.to_file_units(), loaded.metadata)
    assert path2.read_text() == path.read_text()
    assert [p.name for p in path.parent.iterdir()] == ["out.csv"]  # no temp files left


def test_writer_refuses_invalid_data_and_keeps_old_file(tmp_path):
    path = tmp_path / "keep.csv"
    path.write_text("old content\n")
    rows = {"speed_rpm": [1500, -1], "p_suction_bar": [0, 0], "p_delivery_bar": [100, 100],
            "T_oil_degC": [30, 30], "flow_lpm": [12, float("nan")]}  # fmt: skip
    with pytest.raises(BenchFileError) as info:
        write_performance_csv(path, rows, {"synthetic": True})
    assert {(p.row, p.column) for p in info.value.problems} == {
        (3, "speed_rpm"),
        (3, "flow_lpm"),
    }
    assert path.read_text() == "old content\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.csv"]
    with pytest.raises(BenchFileError, match="as 'flow_lpm'"):
        write_performance_csv(tmp_path / "x.csv", {**rows, "flow_lmp": [1, 2]})
    with pytest.raises(ValueError, match="single line"):
        write_performance_csv(tmp_path / "x.csv", rows, {"note": "two\nlines"})
    assert not (tmp_path / "x.csv").exists()


def test_ripple_writer_round_trip_both_modes(tmp_path):
    t = np.arange(300) / 20_000.0
    p = 120 + np.sin(2 * np.pi * 500 * t)
    op = {"speed_rpm": 2500.0, "p_suction_bar": 0.1, "p_delivery_bar": 120.0, "T_oil_degC": 45.0}
    a = write_ripple_csv(tmp_path / "a.csv", t, p, {**op, "sample": "No.3"},
                         sensor={"model": "X"}, metadata={"synthetic": True})  # fmt: skip
    b = write_ripple_csv(tmp_path / "b.csv", t, p, op, sidecar=False)
    assert (tmp_path / "a.toml").is_file() and not (tmp_path / "b.toml").exists()
    for r, src in ((a, "sidecar"), (b, "header")):
        r2 = load_ripple_csv(r.path)
        assert r2.operating_point_source == src
        np.testing.assert_array_equal(r2.time, t)
        np.testing.assert_allclose(r2.p_delivery, p * 1e5)
        assert r2.sample_rate_hz == pytest.approx(20_000)
        got = r2.operating_point_file_units()
        for k, v in op.items():
            assert got[k] == pytest.approx(v)
    assert load_ripple_csv(tmp_path / "a.csv").sample == "No.3"
    assert dict(load_ripple_csv(tmp_path / "a.csv").sensor) == {"model": "X"}


# ---------------------------------------------------------------------------------------------
# Ripple files
# ---------------------------------------------------------------------------------------------

OP_HEADER = "# speed_rpm: 2000\n# p_suction_bar: 0\n# p_delivery_bar: 150\n# T_oil_degC: 30\n"
SIDECAR = "speed_rpm = 2000\np_suction_bar = 0.0\np_delivery_bar = 150.0\nT_oil_degC = 30\n"


def ripple_body(n: int = 100, rate: float = 10_000.0, times=None, pressure=None) -> str:
    if times is None:
        times = [i / rate for i in range(n)]
    rows = [f"{t!r},{150 + 2 * math.sin(2 * math.pi * 400 * t):.5f}" for t in times]
    for i, cell in (pressure or {}).items():
        rows[i] = rows[i].split(",")[0] + "," + cell
    return "time_s,p_delivery_bar\n" + "\n".join(rows) + "\n"


def test_ripple_valid_header_and_sidecar(tmp_path):
    r = load_ripple_csv(write(tmp_path, "# synthetic: true\n" + OP_HEADER + ripple_body()))
    assert isinstance(r, RippleData)
    assert r.operating_point_source == "header" and r.sidecar_path is None
    assert r.n_samples() == 100 and r.sample_rate_hz == pytest.approx(10_000)
    assert r.duration_s() == pytest.approx(99e-4)
    assert r.speed == pytest.approx(2000 * math.pi / 30)
    assert r.p_delivery_mean == pytest.approx(150e5) and r.T_oil == pytest.approx(303.15)
    assert dict(r.metadata) == {"synthetic": "true"}  # operating-point keys are not metadata
    assert r.p_delivery.min() > 147e5
    write(tmp_path, SIDECAR + '[sensor]\nmodel = "Trafag"\n', "s.toml")
    r = load_ripple_csv(write(tmp_path, ripple_body(), "s.csv"))
    assert r.operating_point_source == "sidecar" and r.sensor["model"] == "Trafag"
    write(tmp_path, SIDECAR, "both.toml")
    r = load_ripple_csv(write(tmp_path, OP_HEADER + ripple_body(), "both.csv"))
    assert r.operating_point_source == "both"


BAD_RIPPLE = {
    # name: (csv text, sidecar text or None, row, column, words)
    "unsorted_time": (
        OP_HEADER + ripple_body(times=[i / 1e4 for i in range(50)] + [0.0049]
                                + [i / 1e4 for i in range(51, 100)]),
        None, 52, "time_s", ["strictly increasing"],
    ),
    "repeated_time": (
        OP_HEADER + ripple_body(times=[i / 1e4 for i in range(50)] + [49 / 1e4]
                                + [i / 1e4 for i in range(51, 100)]),
        None, 52, "time_s", ["strictly increasing"],
    ),
    "irregular_time": (
        OP_HEADER + ripple_body(times=[i / 1e4 for i in range(100) if i != 40]),
        None, 42, "time_s", ["irregular sampling", "found rate 10000 Hz", "0.001"],
    ),
    "jitter": (
        OP_HEADER + ripple_body(times=[i / 1e4 + (0.3e-6 if i == 70 else 0) for i in range(100)]),
        None, 72, "time_s", ["irregular sampling", "relative jitter"],
    ),
    "no_operating_point": (ripple_body(), None, None, None, ["no operating point", ".toml"]),
    "sidecar_disagrees": (
        OP_HEADER + ripple_body(), SIDECAR.replace("2000", "2100"),
        None, "speed_rpm", ["disagrees", "2000", "2100"],
    ),
    "missing_key": (
        OP_HEADER.replace("# T_oil_degC: 30\n", "") + ripple_body(), None,
        None, "T_oil_degC", ["lacks T_oil_degC"],
    ),
    "too_few_samples": (OP_HEADER + ripple_body(n=20), None, 21, None, ["at least 64"]),
    "pressure_out_of_range": (
        OP_HEADER + ripple_body(pressure={50: "1500.0"}),
        None, 52, "p_delivery_bar", ["[-1, 1000] bar"],
    ),
    "nan_pressure": (
        OP_HEADER + ripple_body(pressure={10: "nan"}),
        None, 12, "p_delivery_bar", ["NaN is not allowed"],
    ),
    "wrong_time_unit": (
        OP_HEADER + ripple_body().replace("time_s", "time_ms"),
        None, 1, "time_ms", ["'time_s'", "ms x 0.001 = s"],
    ),
    "sidecar_unknown_key": (
        ripple_body(), SIDECAR + "speed_rps = 33\n", None, "speed_rps", ["'speed_rpm'"],
    ),
    "sidecar_bad_type": (
        ripple_body(), SIDECAR.replace("T_oil_degC = 30", 'T_oil_degC = "warm"'),
        None, "T_oil_degC", ["T_oil_degC = 'warm'", "[-40, 200] degC"],
    ),
    "sidecar_bad_toml": (ripple_body(), "speed_rpm = = 3\n", None, None, ["not valid TOML"]),
    "op_delivery_below_suction": (
        OP_HEADER.replace("# p_suction_bar: 0", "# p_suction_bar: 20").replace(
            "# p_delivery_bar: 150", "# p_delivery_bar: 10") + ripple_body(),
        None, None, "p_delivery_bar", ["below p_suction_bar"],
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD_RIPPLE))
def test_bad_ripple_file_rejected(tmp_path, case):
    text, side, row, column, words = BAD_RIPPLE[case]
    path = write(tmp_path, text, "r.csv")
    if side is not None:
        write(tmp_path, side, "r.toml")
    with pytest.raises(BenchFileError) as info:
        load_ripple_csv(path)
    err = info.value
    assert (err.row, err.column) == (row, column), str(err)
    msg = str(err)
    for w in words:
        assert w in msg, (w, msg)
    for line in msg.splitlines():
        assert line.startswith(str(path)) or line.startswith(str(path.with_suffix(".toml")))


def test_ripple_sidecar_problems_name_the_sidecar(tmp_path):
    path = write(tmp_path, ripple_body(), "r.csv")
    write(tmp_path, SIDECAR + "bogus = 1\n", "r.toml")
    with pytest.raises(BenchFileError) as info:
        load_ripple_csv(path)
    assert info.value.path == tmp_path / "r.toml" and info.value.column == "bogus"


def ripple_around(mean_bar: float, n: int = 100) -> str:
    rows = [f"{i / 1e4!r},{mean_bar + 2 * math.sin(2 * math.pi * 400 * i / 1e4):.5f}"
            for i in range(n)]  # fmt: skip
    return "time_s,p_delivery_bar\n" + "\n".join(rows) + "\n"


def test_ripple_record_from_another_operating_point_is_rejected(tmp_path):
    path = write(tmp_path, ripple_around(250.0), "r.csv")
    write(tmp_path, SIDECAR, "r.toml")  # says p_delivery_bar = 150
    with pytest.raises(BenchFileError) as info:
        load_ripple_csv(path)
    err = info.value
    assert (err.path, err.column, err.row) == (path, "p_delivery_bar", None)
    msg = str(err)
    assert msg.startswith(str(path)) and len(err.problems) == 1
    for words in ("mean delivery pressure is 250 bar", "r.toml says p_delivery_bar = 150",
                  "tolerance of 3 bar", "2 %", "[sensor] mean_tolerance_bar"):  # fmt: skip
        assert words in msg, (words, msg)
    # The same with the operating point in the header comments.
    path = write(tmp_path, OP_HEADER + ripple_around(250.0), "h.csv")
    with pytest.raises(BenchFileError, match="header comment says p_delivery_bar: 150"):
        load_ripple_csv(path)


@pytest.mark.parametrize(
    ("stated", "mean", "sensor", "ok"),
    [
        (150.0, 152.9, "", True),  # within the 3 bar floor
        (150.0, 153.2, "", False),
        (150.0, 147.1, "", True),
        (400.0, 407.5, "", True),  # 2 % of 400 bar is 8 bar
        (400.0, 408.5, "", False),
        (150.0, 250.0, "mean_tolerance_bar = 120\n", True),
        (150.0, 155.0, "mean_tolerance_bar = 1\n", False),
        (150.0, 155.0, "range_bar = 600\nerror_percent_fs = 1.0\n", True),  # 6 bar
        (150.0, 155.0, "range_bar = 600\nerror_percent_fs = 0.5\n", False),  # 3 bar
        (150.0, 153.2, 'model = "Trafag"\nrange_bar = 600\n', False),  # no accuracy: default
    ],
)
def test_ripple_mean_tolerance_default_and_sidecar(tmp_path, stated, mean, sensor, ok):
    path = write(tmp_path, ripple_around(mean), "r.csv")
    side = SIDECAR.replace("p_delivery_bar = 150.0", f"p_delivery_bar = {stated!r}")
    write(tmp_path, side + ("[sensor]\n" + sensor if sensor else ""), "r.toml")
    if ok:
        r = load_ripple_csv(path)
        assert r.p_delivery_mean == pytest.approx(stated * 1e5)
        assert r.p_delivery.mean() == pytest.approx(mean * 1e5, rel=1e-3)
    else:
        with pytest.raises(BenchFileError, match="more than the tolerance"):
            load_ripple_csv(path)


@pytest.mark.parametrize(
    ("sensor", "column", "words"),
    [
        ("mean_tolerance_bar = -1\n", "sensor.mean_tolerance_bar", "a number > 0"),
        ('mean_tolerance_bar = "3 bar"\n', "sensor.mean_tolerance_bar", "a number > 0"),
        ("range_bar = 0\nerror_percent_fs = 0.5\n", "sensor.range_bar", "a number > 0"),
        ("error_percent_fs = 0.5\n", "sensor.error_percent_fs", "needs range_bar"),
    ],
)
def test_ripple_sensor_accuracy_must_be_usable(tmp_path, sensor, column, words):
    path = write(tmp_path, ripple_body(), "r.csv")
    write(tmp_path, SIDECAR + "[sensor]\n" + sensor, "r.toml")
    with pytest.raises(BenchFileError) as info:
        load_ripple_csv(path)
    assert info.value.path == tmp_path / "r.toml" and info.value.column == column
    assert words in str(info.value)


def test_ripple_writer_refuses_a_record_off_its_operating_point(tmp_path):
    t = np.arange(200) / 10_000.0
    op = {"speed_rpm": 2000.0, "p_suction_bar": 0.0, "p_delivery_bar": 150.0, "T_oil_degC": 30.0}
    with pytest.raises(BenchFileError, match="mean delivery pressure is 250 bar"):
        write_ripple_csv(tmp_path / "w.csv", t, 250 + np.sin(2 * np.pi * 400 * t), op)
    assert not (tmp_path / "w.csv").exists() and not (tmp_path / "w.toml").exists()


# ---------------------------------------------------------------------------------------------
# bench synth: outputs checked before the solve
# ---------------------------------------------------------------------------------------------


def test_bench_synth_into_an_unwritable_folder_fails_before_the_solve(
    tmp_path, capsys, monkeypatch
):
    import os

    import gpjax_pump.bench.synth as synth
    import gpjax_pump.cli as cli

    def refuse(*args, **kwargs):
        raise AssertionError("the model was solved before the output folder was checked")

    monkeypatch.setattr(cli, "enable_compilation_cache", lambda: None)
    monkeypatch.setattr(cli, "quiet_native_logs", lambda: None)
    monkeypatch.setattr(synth, "synthesize", refuse)
    monkeypatch.setattr("gpjax_pump.cli.bench.geometry_of", refuse)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    if os.access(locked, os.W_OK):
        # Root writes anywhere: let the folder answer as it does to everyone else.
        real = os.access
        monkeypatch.setattr(
            os, "access", lambda p, mode, **kw: Path(p) != locked and real(p, mode, **kw)
        )
    try:
        argv = ["bench", "synth", "ref-8.2cc", "--speeds-rpm", "1000", "--pressures-bar", "50",
                "--temperatures-c", "50", "--out", str(locked / "s.csv")]  # fmt: skip
        code = cli.main(argv)
        err = capsys.readouterr().err
    finally:
        locked.chmod(0o755)
    assert code == 2 and "--out" in err and "writable" in err, err
    assert not (locked / "s.csv").exists()


# ---------------------------------------------------------------------------------------------
# Fuzz: mutated files either load or raise BenchFileError, nothing else
# ---------------------------------------------------------------------------------------------

FUZZ_BASE = (
    "# synthetic: true\n# sensor_error_k: 1\n"
    "speed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm,flow_lpm_std,torque_Nm,sample\n"
    "1500,0,100,30,12.0,0.3,15.5,No.1\n"
    "1500,0,200,30,11.6,0.3,29.0,No.1\n"
    '2500,-0.2,200,60,19.0,0.4,30.1,"No.3, b"\n'
    "3000,0.5,250,60,22.5,0.4,36.0,No.3\n"
)
FUZZ_CHARS = st.sampled_from(
    list(',"#\n\r ;.-+eE0123456789_:\t\x00\ufeff') + ["nan", "inf", "é", "\u2028", "1e999"]
)
FUZZ_CELLS = st.one_of(
    st.text(max_size=6),
    st.sampled_from(
        [
            "",
            " ",
            "nan",
            "-inf",
            "1e-400",
            "1e400",
            "-0",
            "0",
            "1,5",
            '"x"',
            '"',
            "#",
            "abc",
            "\x00",
            "1_0",
            "NaN",
            "20001",
            "-1",
            "1e3",
        ]
    ),  # fmt: skip
    st.floats().map(repr),
)


def _mutate(text: str, data) -> str:
    lines = text.split("\n")
    for _ in range(data.draw(st.integers(1, 4), label="n_ops")):
        op = data.draw(
            st.sampled_from(
                ["del", "ins", "swap_cells", "cell", "drop_line", "dup_line", "swap_lines"]
            ),
            label="op",
        )
        if not lines:
            lines = [""]
        i = data.draw(st.integers(0, len(lines) - 1), label="line")
        line = lines[i]
        if op == "del" and line:
            k = data.draw(st.integers(0, len(line) - 1))
            lines[i] = line[:k] + line[k + 1 :]
        elif op == "ins":
            k = data.draw(st.integers(0, len(line)))
            lines[i] = line[:k] + data.draw(FUZZ_CHARS) + line[k:]
        elif op in ("swap_cells", "cell"):
            cells = line.split(",")
            a = data.draw(st.integers(0, len(cells) - 1))
            if op == "cell":
                cells[a] = data.draw(FUZZ_CELLS)
            else:
                b = data.draw(st.integers(0, len(cells) - 1))
                cells[a], cells[b] = cells[b], cells[a]
            lines[i] = ",".join(cells)
        elif op == "drop_line":
            del lines[i]
        elif op == "dup_line":
            lines.insert(i, line)
        elif op == "swap_lines":
            j = data.draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines)


def _check_error(err: BenchFileError, path: Path) -> None:
    assert err.problems and str(err)
    for p in err.problems:
        assert p.row is None or (isinstance(p.row, int) and p.row >= 1)
        assert p.column is None or isinstance(p.column, str)


@settings(
    max_examples=200,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data(), raw_byte=st.one_of(st.none(), st.binary(min_size=1, max_size=2)))
def test_fuzz_performance_loader_only_raises_bench_file_error(data, raw_byte):
    text = _mutate(FUZZ_BASE, data)
    blob = text.encode("utf-8")
    if raw_byte is not None:
        k = data.draw(st.integers(0, len(blob)), label="byte_pos")
        blob = blob[:k] + raw_byte + blob[k:]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.csv"
        path.write_bytes(blob)
        try:
            d = load_performance_csv(path)
        except BenchFileError as err:
            _check_error(err, path)
        else:
            assert d.n_points() >= 1
            for a in (d.speed, d.p_suction, d.p_delivery, d.T_oil, d.speed_std, d.T_oil_std):
                assert a.shape == (d.n_points(),) and np.isfinite(a).all()
            assert d.has_flow() or d.has_torque()
            assert np.all(d.p_delivery >= d.p_suction)


RIPPLE_FUZZ_BASE = OP_HEADER + ripple_body(n=70)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), side=st.sampled_from([None, "ok", "bad", "other"]))
def test_fuzz_ripple_loader_only_raises_bench_file_error(data, side):
    text = _mutate(RIPPLE_FUZZ_BASE, data)
    sidecar = {
        None: None,
        "ok": {"speed_rpm": 2000, "p_suction_bar": 0.0, "p_delivery_bar": 150.0, "T_oil_degC": 30},
        "bad": {"speed_rpm": True, "sensor": 3, "metadata": {"a": [1]}, "x": {}},
        "other": {"speed_rpm": 2100.5, "sample": "", "metadata": {"synthetic": False}},
    }[side]
    try:
        r = parse_ripple_csv(text, path="fuzz.csv", sidecar=sidecar)
    except BenchFileError as err:
        _check_error(err, Path("fuzz.csv"))
    else:
        assert r.n_samples() >= 64 and np.all(np.diff(r.time) > 0)
        assert math.isfinite(r.sample_rate_hz) and r.sample_rate_hz > 0
