"""Pump files: the reference pumps load, overrides work, and broken files are rejected by key."""

import math
import os
import shutil
import string
import tempfile
import tomllib
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gpjax_pump import solver as sim
from gpjax_pump import units as u
from gpjax_pump.edges import UNITS, InputError, Quantity
from gpjax_pump.pump import schema
from gpjax_pump.pump.errors import PumpFileError
from gpjax_pump.pump.loader import (
    PumpFileWarning,
    check_values,
    dump_pump,
    export_pump,
    list_pumps,
    load_pump,
    load_pump_with_warnings,
    parse_override,
    pump_path,
)
from gpjax_pump.pump.model import get_value, to_values
from gpjax_pump.pump.validation import summarize, validate

REF = "ref-8.2cc"
NEW = "ref-8.2cc-new"  # the default pump as machined: circular bores, no profile file


def ref_table(name: str = REF) -> dict:
    return tomllib.loads(pump_path(name).read_text(encoding="utf-8"))


def set_in(table: dict, key: str, value) -> dict:
    *sections, leaf = key.split(".")
    node = table
    for part in sections:
        node = node.setdefault(part, {})
    node[leaf] = value
    return table


def delete_in(table: dict, key: str) -> dict:
    *sections, leaf = key.split(".")
    node = table
    for part in sections:
        node = node[part]
    del node[leaf]
    return table


def write(tmp_path: Path, text: str, name: str = "pump.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# --- the reference pumps ------------------------------------------------------------------


def test_named_pumps_are_listed():
    assert set(list_pumps()) >= {"ref-8.2cc", "ref-16cc"}
    for name in list_pumps():
        assert pump_path(name).is_file()


@pytest.mark.parametrize("name", ["ref-8.2cc", "ref-16cc"])
def test_reference_pumps_load(reference_pumps, name):
    pump = reference_pumps[name]
    assert pump.name == name
    assert pump.gears.teeth == 12
    assert float(pump.gears.module) == pytest.approx(2.5e-3)
    assert pump.gears.width.dtype == jnp.float64
    assert validate(pump) == []  # consistent, and no warning


def test_reference_pump_numbers_match_the_design_notes(reference_pumps):
    # reference-pumps.md: r_a ~ 18.62 mm, r_root ~ 12.99 mm, alpha_w ~ 27.9 deg, tip land
    # ~ 0.82 mm, contact ratio ~ 1.27, backlash ~ 0.036-0.04 mm, 8.2 and 16.0 cm^3/rev.
    s8 = summarize(reference_pumps["ref-8.2cc"])
    s16 = summarize(reference_pumps["ref-16cc"])
    assert s8.tip_radius / u.MM == pytest.approx(18.615, abs=0.01)
    assert s8.root_radius / u.MM == pytest.approx(12.99, abs=0.01)
    assert s8.working_pressure_angle / u.DEG == pytest.approx(27.9, abs=0.05)
    assert s8.tip_land / u.MM == pytest.approx(0.82, abs=0.01)
    assert s8.contact_ratio == pytest.approx(1.27, abs=0.01)
    assert 0.03 < s8.backlash / u.MM < 0.045
    assert s8.displacement / u.CC == pytest.approx(8.2, abs=0.05)
    assert s16.displacement / u.CC == pytest.approx(16.0, abs=0.05)


def test_file_path_and_name_give_the_same_pump(reference_pumps):
    from_file = load_pump(pump_path(REF))
    assert to_values(from_file) == to_values(reference_pumps[REF])


def test_values_are_si_inside():
    pump = load_pump(REF)
    assert float(pump.gears.width) == pytest.approx(14.9e-3)
    assert float(pump.housing.delivery_wall_end) == pytest.approx(math.radians(67.0))
    assert float(pump.leakage.tip.closed_below) == pytest.approx(1e-6)
    assert get_value(pump, "gears.width_mm") == pytest.approx(14.9)


# --- overrides ------------------------------------------------------------------------------


def test_overrides_apply():
    with pytest.warns(PumpFileWarning, match="L/D"):  # long bearings with L/D = 0.75
        pump = load_pump(
            REF,
            [
                "gears.width_mm=15",
                "bearings.model=long",  # a bare word for a string key
                'pump.name="my pump"',
                "bearings.finite_length_correction=false",
                "leakage.flank.formulation=2",
                "fluid.air_content=2e-3",
            ],
        )
    assert float(pump.gears.width) == pytest.approx(15e-3)
    assert pump.bearings.model == "long"
    assert pump.name == "my pump"
    assert pump.bearings.finite_length_correction is False
    assert pump.leakage.flank.formulation == 2
    assert float(pump.fluid.air_content) == pytest.approx(2e-3)


def test_override_mapping():
    pump = load_pump(REF, {"gears.width_mm": 20.0, "housing.tip_clearance_mm": 0.05})
    assert float(pump.gears.width) == pytest.approx(20e-3)
    assert float(pump.housing.tip_clearance) == pytest.approx(5e-5)


def test_override_warns_for_long_bearing_below_l_over_d_1():
    with pytest.warns(PumpFileWarning, match="bearings.length_mm"):
        load_pump(REF, ["bearings.model=long"])
    _, found = load_pump_with_warnings(REF, ["bearings.model=short", "bearings.length_mm=20"])
    assert len(found) == 1 and "L/D" in found[0] and found[0].startswith("bearings.length_mm")


def test_parse_override_forms():
    assert parse_override("gears.width_mm = 15") == ("gears.width_mm", 15)
    assert parse_override("pump.name=12") == ("pump.name", "12")  # a string key stays a string
    assert parse_override("bearings.film=2pi") == ("bearings.film", "2pi")
    assert parse_override('bearings.film="pi"') == ("bearings.film", "pi")


@pytest.mark.parametrize(
    "override, key",
    [
        ("gears.width_mm=wide", "gears.width_mm"),  # not a TOML value
        ("gears.width_mm=-3", "gears.width_mm"),  # out of range
        ("gears.teeth=12.0", "gears.teeth"),  # float for an int
        ("gears.widht_mm=15", "gears.widht_mm"),  # unknown, with a suggestion
        ("bearings.model=medium", "bearings.model"),  # not a choice
        ("gears.width_mm", "gears.width_mm"),  # no value
        ("gears.profile_shift=0.9", "gears.profile_shift"),  # pointed tip: physics
        ("gears.width_mm=1\nx=2", "gears.width_mm"),  # one value only
    ],
)
def test_bad_overrides_are_rejected(override, key):
    with pytest.raises(PumpFileError) as info:
        load_pump(REF, [override])
    assert key in info.value.keys
    assert key in str(info.value)


def test_unknown_override_suggests():
    with pytest.raises(PumpFileError, match="did you mean gears.width_mm"):
        load_pump(REF, ["gears.widht_mm=15"])


def test_override_blames_the_key_that_was_changed():
    # The same interference, caused once by the shift and once by the centre distance.
    with pytest.raises(PumpFileError) as by_shift:
        load_pump(REF, ["gears.profile_shift=0.5"])
    with pytest.raises(PumpFileError) as by_distance:
        load_pump(REF, ["gears.centre_distance_mm=31.7"])
    assert by_shift.value.keys[0] == "gears.profile_shift"
    assert by_distance.value.keys[0] == "gears.centre_distance_mm"
    assert "backlash" in str(by_shift.value) and "backlash" in str(by_distance.value)


# --- broken files -----------------------------------------------------------------------------


def _edit(key, value):
    return lambda t: set_in(t, key, value)


def _drop(key):
    return lambda t: delete_in(t, key)


# (id, edit of the parsed reference file, the key the error must name, a phrase it must hold)
BROKEN = [
    ("string-for-number", _edit("gears.width_mm", "wide"), "gears.width_mm", "string"),
    ("float-for-int", _edit("gears.teeth", 12.5), "gears.teeth", "integer"),
    ("bool-for-number", _edit("gears.module_mm", True), "gears.module_mm", "boolean"),
    (
        "list-for-number",
        _edit("ports.suction_diameter_mm", [16.0]),
        "ports.suction_diameter_mm",
        "list",
    ),
    ("table-for-value", _edit("gears.teeth", {"z": 12}), "gears.teeth", "table"),
    ("value-for-section", _edit("leakage", 5), "leakage", "section"),
    (
        "string-for-int-choice",
        _edit("leakage.flank.formulation", "1"),
        "leakage.flank.formulation",
        "string",
    ),
    ("module-zero", _edit("gears.module_mm", 0.0), "gears.module_mm", "range"),
    ("width-in-micrometres", _edit("gears.width_mm", 14900.0), "gears.width_mm", "range"),
    (
        "angle-in-radians-range",
        _edit("gears.pressure_angle_deg", 0.35),
        "gears.pressure_angle_deg",
        "range",
    ),
    ("unknown-key", _edit("gears.widht_mm", 14.9), "gears.widht_mm", "did you mean gears.width_mm"),
    (
        "key-in-wrong-section",
        _edit("gears.tip_clearance_mm", 0.03),
        "gears.tip_clearance_mm",
        "did you mean housing.tip_clearance_mm",
    ),
    ("missing-required", _drop("gears.centre_distance_mm"), "gears.centre_distance_mm", "missing"),
    ("missing-width", _drop("gears.width_mm"), "gears.width_mm", "missing"),
    ("nan", _edit("housing.tip_clearance_mm", math.nan), "housing.tip_clearance_mm", "finite"),
    ("inf", _edit("bearings.length_mm", math.inf), "bearings.length_mm", "finite"),
    (
        "negative-backlash",
        _edit("gears.centre_distance_mm", 31.7),
        "gears.centre_distance_mm",
        "interfere",
    ),
    (
        "tip-hits-root",
        _edit("gears.centre_distance_mm", 31.5),
        "gears.centre_distance_mm",
        "hits the root",
    ),
    ("pointed-tip", _edit("gears.profile_shift", 0.9), "gears.profile_shift", "pointed"),
    (
        "tool-tip-radius",
        _edit("tool.tip_radius_coeff", 0.55),
        "tool.tip_radius_coeff",
        "does not fit",
    ),
    (
        "negative-lateral-gap",
        _edit("lateral_gap.height_mm", -0.01),
        "lateral_gap.height_mm",
        "range",
    ),
    (
        "closed-lateral-gap",
        _edit("lateral_gap.height_mm", 0.0),
        "lateral_gap.height_mm",
        "(0, 0.05]",
    ),
    (
        "negative-bushing-gap",
        _edit("housing.bushing_gap_mm", -0.02),
        "housing.bushing_gap_mm",
        "range",
    ),
    (
        "bore-not-clearing-tip",
        _edit("housing.tip_clearance_mm", 0.0),
        "housing.tip_clearance_mm",
        "range",
    ),
    (
        "negative-bearing-clearance",
        _edit("bearings.radial_clearance_mm", -0.01),
        "bearings.radial_clearance_mm",
        "range",
    ),
    (
        "contact-ratio-below-1",
        _edit("gears.centre_distance_mm", 33.5),
        "gears.centre_distance_mm",
        "contact ratio",
    ),
    (
        "wall-end-in-mesh",
        _edit("housing.suction_wall_end_deg", 20.0),
        "housing.suction_wall_end_deg",
        "inside the mesh",
    ),
    (
        "walls-less-than-a-pitch",
        lambda t: set_in(
            _edit("housing.delivery_wall_end_deg", 170.0)(t), "housing.suction_wall_end_deg", 175.0
        ),
        "housing.suction_wall_end_deg",
        "less than one tooth pitch",
    ),
    ("bearing-model-enum", _edit("bearings.model", "medium"), "bearings.model", "one of"),
    ("film-enum", _edit("bearings.film", "3pi"), "bearings.film", "one of"),
    (
        "flank-formulation-3",
        _edit("leakage.flank.formulation", 3),
        "leakage.flank.formulation",
        "one of 1, 2",
    ),
    ("unknown-oil", _edit("fluid.name", "ISO VG 32"), "fluid.name", "one of"),
    ("poisson-half", _edit("mechanics.poisson_ratio", 0.5), "mechanics.poisson_ratio", "range"),
    (
        "groove-beyond-chord",
        _edit("grooves.suction.distance_mm", 15.0),
        "grooves.suction.distance_mm",
        "never reaches the mesh",
    ),
    (
        "grooves-overlap",
        _edit("grooves.delivery.distance_mm", -3.5),
        "grooves.delivery.distance_mm",
        "(0, 500]",
    ),
    (
        "drain-beyond-root",
        _edit("lateral_gap.drain_inner_radius_mm", 13.5),
        "lateral_gap.drain_inner_radius_mm",
        "root circle",
    ),
    (
        "drain-inside-journal",
        _edit("lateral_gap.drain_inner_radius_mm", 7.0),
        "lateral_gap.drain_inner_radius_mm",
        "journal",
    ),
    (
        "shaft-cuts-teeth",
        _edit("bearings.journal_diameter_mm", 27.0),
        "bearings.journal_diameter_mm",
        "cut the teeth",
    ),
    ("teeth-out-of-range", _edit("gears.teeth", 3), "gears.teeth", "range"),
    ("air-content-percent", _edit("fluid.air_content", 1.0), "fluid.air_content", "range"),
    (
        "numerics-float-for-int",
        _edit("numerics.table_points", 720.0),
        "numerics.table_points",
        "integer",
    ),
]


@pytest.mark.parametrize("case, edit, key, phrase", BROKEN, ids=[c[0] for c in BROKEN])
def test_broken_files_are_rejected(tmp_path, case, edit, key, phrase):
    path = write(tmp_path, tomli_w.dumps(edit(ref_table())))
    with pytest.raises(PumpFileError) as info:
        load_pump(path)
    err = info.value
    assert key in err.keys, str(err)
    lines = [p.line() for p in err.problems if p.key == key]
    line = next((text for text in lines if phrase in text), None)
    assert line is not None, (phrase, lines)
    assert line.startswith(f"{path}: {key}")  # the source and the key open the line
    assert "allowed" in line
    assert all(p.key in p.line() for p in err.problems)  # every line names its key


def test_at_least_twenty_distinct_broken_files():
    assert len({c[0] for c in BROKEN}) >= 20
    assert len({c[2] for c in BROKEN}) >= 20


def test_unknown_section_suggests(tmp_path):
    text = pump_path(REF).read_text(encoding="utf-8").replace("[bearings]", "[bearing]")
    with pytest.raises(PumpFileError) as info:
        load_pump(write(tmp_path, text))
    assert "bearing" in info.value.keys
    assert "did you mean [bearings]" in str(info.value)


def test_several_problems_are_reported_together(tmp_path):
    table = ref_table()
    set_in(table, "gears.width_mm", "wide")
    set_in(table, "bearings.model", "medium")
    delete_in(table, "tool.dedendum_coeff")
    with pytest.raises(PumpFileError) as info:
        load_pump(write(tmp_path, tomli_w.dumps(table)))
    keys = info.value.keys
    assert {"gears.width_mm", "bearings.model", "tool.dedendum_coeff"} <= set(keys)
    lines = str(info.value).splitlines()
    assert len(lines) == len(keys)
    for key, line in zip(keys, lines, strict=True):
        assert key in line


def test_invalid_toml_is_a_pump_file_error(tmp_path):
    with pytest.raises(PumpFileError, match="not valid TOML"):
        load_pump(write(tmp_path, "[gears\nteeth = 12\n"))


def test_missing_file_and_unknown_name(tmp_path):
    with pytest.raises(PumpFileError, match="no such file"):
        load_pump(tmp_path / "absent.toml")
    with pytest.raises(PumpFileError, match="did you mean 'ref-8.2cc'"):
        load_pump("ref-8.2")
    with pytest.raises(PumpFileError, match="not a file"):
        load_pump(tmp_path)


def test_error_attributes(tmp_path):
    path = write(tmp_path, tomli_w.dumps(set_in(ref_table(), "gears.module_mm", 50.0)))
    with pytest.raises(PumpFileError) as info:
        load_pump(path)
    err = info.value
    assert isinstance(err, ValueError)
    assert (err.key, err.value, err.source) == ("gears.module_mm", 50.0, str(path))
    assert err.allowed == schema.field("gears.module_mm").allowed()
    assert len(str(err).splitlines()) == 1


def test_message_style_for_pointed_tip():
    with pytest.raises(PumpFileError) as info:
        load_pump(REF, ["gears.profile_shift=0.9"])
    line = info.value.problems[0].line()
    assert line.startswith("ref-8.2cc: gears.profile_shift = 0.9: the tooth tip is pointed")
    assert "allowed: a value that leaves a positive tip land (here x < 0.8" in line


def test_keys_and_operating_point_limits_are_shared_quantities():
    assert isinstance(PumpFileError("x"), InputError)
    for spec in schema.FIELDS:
        assert isinstance(spec, Quantity) and spec.key == spec.name
        assert spec.unit in UNITS and spec.scale == UNITS[spec.unit].scale
    # A pump file writes a unit as its key does: cm3, not the table's cm^3.
    assert schema.field("volumes.delivery_extra_cm3").allowed() == "a number in [0, 100000] cm3"
    with pytest.raises(PumpFileError) as info:
        sim.check_operating_point(-100.0, 100.0)
    err = info.value
    assert str(err) == "operating point: speed_rpm = -100.0 is outside (0, 20000] rpm"
    assert err.problems[0].allowed == "a number in (0, 20000] rpm"
    assert err.key == "speed_rpm"


def test_check_values_normalises_and_requires():
    values = {spec.key: spec.default for spec in schema.FIELDS if spec.default is not None}
    with pytest.raises(PumpFileError) as info:
        check_values(values)
    required = {spec.key for spec in schema.FIELDS if spec.default is None}
    assert set(info.value.keys) == required


# --- export and dump ------------------------------------------------------------------------


def test_export_writes_an_editable_copy(tmp_path):
    target = tmp_path / "mine.toml"
    export_pump(REF, target)
    # The copy is the reference file, comments and all, but for its name: an edited pump must
    # not report itself as the reference.
    copy = target.read_text(encoding="utf-8").splitlines()
    original = pump_path(REF).read_text(encoding="utf-8").splitlines()
    changed = [(a, b) for a, b in zip(original, copy, strict=True) if a != b]
    assert changed == [(f'name = "{REF}"', 'name = "mine"')]
    want = to_values(load_pump(REF)) | {"pump.name": "mine"}
    assert to_values(load_pump(target)) == want
    with pytest.raises(FileExistsError):
        export_pump(REF, target)
    target.write_text("edited", encoding="utf-8")
    export_pump(REF, target, overwrite=True)
    assert "[gears]" in target.read_text(encoding="utf-8")
    # The default pump is run in: its bore profile goes beside the copy, which names it; no
    # temporary files are left.
    profile = load_pump(REF).housing.bore_profile_file
    assert profile == f"{REF}.bore.csv"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.toml", profile]


def test_export_unknown_name(tmp_path):
    with pytest.raises(PumpFileError):
        export_pump("ref-99cc", tmp_path / "x.toml")
    assert not (tmp_path / "x.toml").exists()


def test_dump_round_trip(tmp_path, reference_pumps):
    for name, pump in reference_pumps.items():
        path = dump_pump(pump, tmp_path / f"{name}.toml", header="round trip")
        again = load_pump(path)
        a, b = to_values(pump), to_values(again)
        assert a.keys() == b.keys()
        for key in a:
            if isinstance(a[key], float):
                assert b[key] == pytest.approx(a[key], rel=1e-14), key
            else:
                assert b[key] == a[key], key
        assert path.read_text(encoding="utf-8").startswith("# Pump file written by")


def test_validate_rejects_non_finite_and_out_of_range_values_built_in_code(reference_pumps):
    pump = reference_pumps[REF]
    nan = eqx.tree_at(lambda p: p.gears.width, pump, jnp.asarray(jnp.nan))
    with pytest.raises(PumpFileError, match="gears.width_mm = nan: not a finite number"):
        validate(nan)
    wide = eqx.tree_at(lambda p: p.housing.tip_clearance, pump, jnp.asarray(-1e-5))
    with pytest.raises(PumpFileError, match="housing.tip_clearance_mm = -0.01: out of range"):
        validate(wide)


def test_dump_refuses_invalid_pump_and_writes_nothing(tmp_path, reference_pumps):
    # The pump as machined: on the run-in one the bore table, then below the longer teeth's
    # tip radius, is refused first.
    pump = reference_pumps[NEW]
    bad = eqx.tree_at(lambda p: p.gears.profile_shift, pump, jnp.asarray(0.9))
    target = tmp_path / "bad.toml"
    with pytest.raises(PumpFileError, match="gears.profile_shift"):
        dump_pump(bad, target)
    assert list(tmp_path.iterdir()) == []
    dump_pump(pump, target)
    with pytest.raises(FileExistsError):
        dump_pump(pump, target)
    dump_pump(pump, target, overwrite=True)


# --- random edits -------------------------------------------------------------------------------

_KEYS = [spec.key for spec in schema.FIELDS]
_BARE = st.text(alphabet=string.ascii_letters + string.digits + "_-", min_size=1, max_size=8)
_RANDOM_KEY = st.one_of(
    st.lists(_BARE, min_size=1, max_size=3).map(".".join),
    st.sampled_from(_KEYS).map(lambda k: k + "x"),
    st.sampled_from(sorted({k.rsplit(".", 1)[0] for k in _KEYS})).flatmap(
        lambda s: _BARE.map(lambda leaf: f"{s}.{leaf}")
    ),
)
_VALUE = st.one_of(
    st.integers(min_value=-(10**6), max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
    st.text(max_size=12),
    st.booleans(),
    st.lists(st.integers(min_value=0, max_value=9), max_size=3),
    st.sampled_from(["short", "long", "pi", "2pi", "ISO VG 46", "pitch-point"]),
)
_EDIT = st.one_of(
    st.tuples(st.just("delete"), st.sampled_from(_KEYS), st.none()),
    st.tuples(st.just("set"), st.sampled_from(_KEYS), _VALUE),
    st.tuples(st.just("scale"), st.sampled_from(_KEYS), st.floats(min_value=0.0, max_value=3.0)),
    st.tuples(st.just("add"), _RANDOM_KEY, _VALUE),
)


def _to_toml(flat: dict) -> str:
    # Dotted bare keys at the top level: TOML nests them; clashes are TOML errors.
    lines = []
    for key, value in flat.items():
        lines.append(f"{key} = {tomli_w.dumps({'v': value})[4:].strip()}")
    return "\n".join(lines) + "\n"


_REF_FLAT = {k: v for k, v in to_values(load_pump(REF)).items()}
# The default pump's bore profile, copied beside each edited file that names it.
_REF_PROFILE = pump_path(REF).parent / _REF_FLAT["housing.bore_profile_file"]


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(edits=st.lists(_EDIT, min_size=1, max_size=3))
def test_random_edits_load_or_raise_pump_file_error(edits):
    flat = dict(_REF_FLAT)
    for op, key, value in edits:
        if op == "delete":
            flat.pop(key, None)
        elif op == "scale":
            if isinstance(flat.get(key), float):
                flat[key] = flat[key] * value
        else:
            flat[key] = value
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "random.toml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(_to_toml(flat))
        shutil.copy(_REF_PROFILE, folder)
        try:
            pump, found = load_pump_with_warnings(path)
        except PumpFileError as err:
            assert str(err)
            # one_line(): a bore-profile problem's ``line`` attribute is its file's line number.
            assert all(p.one_line() for p in err.problems)
        else:
            assert all(isinstance(w, str) for w in found)
            assert pump.gears.teeth >= 6


# --- the README's key table ---------------------------------------------------------------------


def test_readme_key_table_is_generated_from_the_schema():
    import importlib.util

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("gen_key_table", root / "tools/gen_key_table.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    readme = (root / "README.md").read_text(encoding="utf-8")
    assert gen.splice(readme, gen.table()) == readme, "run tools/gen_key_table.py --write README.md"
    for field in schema.FIELDS:
        assert f"`{field.key}`" in readme
