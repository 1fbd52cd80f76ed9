"""Bore profiles: the tabulated bore against the circle, the wear cut against its closed form,
the profile file and the CMM loader against files with known answers, and bad files rejected
with their file, row and column. No solve here (the run-in's solves are in test_runin.py)."""

import json
import math
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry

import gpjax_pump as gp
from gpjax_pump import units as u
from gpjax_pump.bench.cmm import cmm_text, load_cmm
from gpjax_pump.bench.runin import RunInStep, read_schedule
from gpjax_pump.cli import main
from gpjax_pump.geometry import gaps, store, wear
from gpjax_pump.pump.bore import BoreProfile, ProfileFileError, bore_profile_text
from gpjax_pump.pump.loader import dump_pump, export_pump, load_pump, pump_path
from gpjax_pump.pump.model import to_values
from gpjax_pump.pump.validation import tip_radius_of, wall_arc

# The pump as machined (circular bores): what these tests wear, tabulate and measure. The
# default ref-8.2cc is the same pump run in (its shipped profile is checked below).
REF = "ref-8.2cc-new"
LIBRARY = pump_path(REF).parent


@pytest.fixture(scope="module")
def pump(reference_pumps):
    return reference_pumps[REF]


@pytest.fixture(scope="module")
def arc(pump):
    return wall_arc(pump)


@pytest.fixture(scope="module")
def r_a(pump):
    return tip_radius_of(pump)


def _grid(arc, step_deg=0.25):
    return np.linspace(0.0, arc, int(math.ceil(math.degrees(arc) / step_deg)) + 1)


def _bores(pump, theta, radius):
    return gaps.bores(gp.with_bore_profile(pump, BoreProfile(theta=theta, radius=radius)), 0.0)


# --- the tabulated bore -------------------------------------------------------------------------


def test_a_pump_without_profile_keeps_its_circular_bores(pump, r_a):
    b1, b2 = gaps.bores(pump, jnp.asarray(r_a))
    assert isinstance(b1, gaps.CircularBore) and isinstance(b2, gaps.CircularBore)
    assert float(b1.radius_) == r_a + float(pump.housing.tip_clearance)


def test_a_constant_table_is_the_circle_in_radius_tip_gap_and_interference(pump, arc, r_a):
    theta = _grid(arc)
    radius = r_a + float(pump.housing.tip_clearance)
    circles = gaps.bores(pump, jnp.asarray(r_a))
    tables = _bores(pump, theta, np.full((2, theta.size), radius))
    angles = jnp.linspace(-7.0, 7.0, 401)
    offsets = jnp.asarray([[-40e-6, 0.0], [-72e-6, 6e-6], [-10e-6, -3e-6]])
    h_tip = 0.022

    @jax.jit
    def gaps_and_contact(bore):
        axes = jnp.linspace(bore.wall_start - 0.1, bore.wall_end + 0.1, 61)

        def one(off, ax):
            return gaps.tip_gap(bore, off, ax - h_tip, ax + h_tip, r_a, 0.015, 1e-6, 0.2)

        tips = jax.vmap(lambda off: jax.vmap(lambda ax: one(off, ax))(axes))(offsets)
        contact = jax.vmap(lambda off: jnp.stack(gaps.tip_interference(bore, off, r_a)))(offsets)
        return tips, contact, bore.radius(angles)

    for circle, table in zip(circles, tables, strict=True):
        a, b = gaps_and_contact(circle), gaps_and_contact(table)
        for x, y in zip(*map(jax.tree_util.tree_leaves, (a, b)), strict=True):
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-30)


def test_the_table_spline_interpolates_smoothly(pump, arc):
    """A natural cubic spline through R + a cos(3 theta): exact at the knots, within
    a h^4 / 384 * 81 between them, and its slope continuous across a knot."""
    theta = _grid(arc, 1.0)
    big, a = 18.65e-3, 20e-6
    (b1, _) = _bores(pump, theta, np.stack([big + a * np.cos(3 * theta)] * 2))
    np.testing.assert_allclose(b1.radius(b1.angle(jnp.asarray(theta))), big + a * np.cos(3 * theta))
    mid = jnp.asarray(0.5 * (theta[20:-20:7] + theta[21:-19:7]))
    h = theta[1] - theta[0]
    err = np.abs(np.asarray(b1.radius(b1.angle(mid))) - (big + a * np.cos(3 * mid)))
    assert err.max() < 81 * a * h**4 / 384 * 1.5
    slope = jax.jit(jax.vmap(jax.grad(lambda t: b1.radius(b1.angle(t)))))
    knot = theta[40]
    left, right = slope(jnp.asarray([knot - 1e-7, knot + 1e-7]))
    assert abs(float(left - right)) < 1e-9
    assert float(left) == pytest.approx(-3 * a * math.sin(3 * knot), rel=1e-3)


# --- the wear cut against its closed form -------------------------------------------------------


@pytest.mark.parametrize("gear", [1, 2])
def test_the_cut_of_a_displaced_tip_circle_matches_the_closed_form(pump, arc, r_a, gear):
    """A tip circle r_a displaced by d > c from the centre of a circular bore of clearance c:
    the penetration is d - c, and the zone edges lie where the tip circle meets the bore,
    cos(alpha - alpha_d) = (R^2 + d^2 - r_a^2) / (2 R d) about the bore centre."""
    c, d = 35e-6, 72e-6
    big = r_a + c
    theta = _grid(arc)
    theta_d = math.radians(110.0)  # in the wall's middle, so the zone has two edges
    alpha_d = float(wear.angles_of(pump, theta_d, gear))
    offset = jnp.asarray([d * math.cos(alpha_d), d * math.sin(alpha_d)])
    offsets = jnp.stack([offset, offset])
    start = np.full((2, theta.size), big)
    worn, rho = wear.cut(pump, jnp.asarray(theta), jnp.asarray(start), offsets, r_a)
    margin = np.asarray(rho[gear - 1]) - big
    extent, first, last, depth = (float(x) for x in wear.wear_zone(jnp.asarray(theta), margin))
    assert abs(depth - (d - c)) < 1e-6 * u.MM
    assert float(np.max(worn[gear - 1]) - big) == pytest.approx(d - c, abs=1e-6 * u.MM)
    half = math.acos((big**2 + d**2 - r_a**2) / (2.0 * big * d))
    assert abs(math.degrees(first - (theta_d - half))) < 0.01
    assert abs(math.degrees(last - (theta_d + half))) < 0.01
    assert abs(math.degrees(extent - 2 * half)) < 0.01
    # Beyond the zone the bore is untouched, inside it the worn bore is the tip circle.
    inside = (theta > first + 1e-3) & (theta < last - 1e-3)
    np.testing.assert_array_equal(np.asarray(worn[gear - 1])[~inside & (margin <= 0)], big)
    np.testing.assert_allclose(
        np.asarray(worn[gear - 1])[inside], np.asarray(rho)[gear - 1][inside]
    )


def test_the_first_order_zone_edges_hold_for_a_small_displacement(pump, arc, r_a):
    """With d << r_a the tip circle's radius is r_a + d cos(theta - theta_d) to O(d^2 / r_a);
    the edges it gives are those of the exact cut within 0.01 deg at d = 5 um."""
    c, d = 3e-6, 5e-6
    theta = _grid(arc, 0.05)
    theta_d = math.radians(110.0)
    alpha_d = float(wear.angles_of(pump, theta_d, 1))
    offset = jnp.asarray([d * math.cos(alpha_d), d * math.sin(alpha_d)])
    rho = wear.reach(offset, r_a, wear.angles_of(pump, jnp.asarray(theta), 1))
    _, first, last, depth = (float(x) for x in wear.wear_zone(jnp.asarray(theta), rho - r_a - c))
    half = math.acos(c / d)  # r_a + d cos(theta - theta_d) = r_a + c
    assert abs(math.degrees(first - (theta_d - half))) < 0.01
    assert abs(math.degrees(last - (theta_d + half))) < 0.01
    assert abs(depth - (d - c)) < 1e-6 * u.MM


# --- the profile file ---------------------------------------------------------------------------


def _pump_with_profile(tmp_path: Path, text: str, name: str = "bore.csv") -> Path:
    (tmp_path / name).write_text(text, encoding="utf-8")
    target = tmp_path / "worn.toml"
    body = pump_path(REF).read_text(encoding="utf-8")
    body = body.replace("[housing]\n", f'[housing]\nbore_profile_file = "{name}"\n', 1)
    target.write_text(body, encoding="utf-8")
    return target


def _profile_text(theta_deg, r1, r2, header="theta_deg,radius_driving_mm,radius_driven_mm"):
    rows = [f"{t:.6f},{a:.7f},{b:.7f}" for t, a, b in zip(theta_deg, r1, r2, strict=True)]
    return "\n".join([header, *rows]) + "\n"


def _worn(pump, arc, r_a, d=(72e-6, 80e-6)):
    """A union of arcs: the reference bore cut by each gear displaced toward suction."""
    theta = _grid(arc)
    big = r_a + float(pump.housing.tip_clearance)
    offsets = jnp.asarray([[-d[0], 3e-6], [-d[1], -2e-6]])
    worn, _ = wear.cut(pump, jnp.asarray(theta), jnp.full((2, theta.size), big), offsets, r_a)
    return BoreProfile(theta=theta, radius=np.asarray(worn))


def test_a_pump_file_names_its_profile_relative_to_itself(tmp_path, pump, arc, r_a):
    profile = _worn(pump, arc, r_a)
    path = _pump_with_profile(tmp_path, bore_profile_text(profile))
    loaded = load_pump(path)
    assert loaded.housing.bore_profile_file == "bore.csv"
    np.testing.assert_allclose(loaded.housing.bore_profile.radius, profile.radius, atol=1e-10)
    np.testing.assert_allclose(loaded.housing.bore_profile.theta, profile.theta, atol=1e-8)
    # A worn bore tabulated over a full turn: only the rows bracketing the arc are kept.
    wide = np.linspace(-60.0, 300.0, 1441)
    r = np.interp(np.radians(wide), profile.theta, profile.radius[0])
    path = _pump_with_profile(tmp_path, _profile_text(wide, r * 1e3, r * 1e3), "wide.csv")
    th = np.degrees(np.asarray(load_pump(path).housing.bore_profile.theta))
    assert th[0] <= 0.0 < th[1] and th[-2] < math.degrees(arc) <= th[-1]
    # dump_pump writes the profile beside the pump file; both read back.
    (tmp_path / "out").mkdir()
    again = load_pump(dump_pump(loaded, tmp_path / "out" / "copy.toml", overwrite=True))
    assert again.housing.bore_profile_file == "copy.bore.csv"
    np.testing.assert_allclose(again.housing.bore_profile.radius, profile.radius, atol=1e-10)


def test_check_accepts_a_pump_with_a_profile(tmp_path, capsys, pump, arc, r_a):
    path = _pump_with_profile(tmp_path, bore_profile_text(_worn(pump, arc, r_a)))
    code = main(["check", str(path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["valid"] is True


def _bad_profiles(arc_deg, r_a_mm):
    t = np.linspace(0.0, arc_deg, 11)
    ok = np.full(11, r_a_mm + 0.035)
    head = "theta_deg,radius_driving_mm,radius_driven_mm"

    def rows(r1=ok, r2=ok, th=t):
        return [f"{a:.6f},{b:.7f},{c:.7f}" for a, b, c in zip(th, r1, r2, strict=True)]

    def text(lines, header=head):
        return "\n".join([header, *lines]) + "\n"

    low = ok.copy()
    low[4] = r_a_mm - 0.002
    high = ok.copy()
    high[6] = r_a_mm + 1.5
    back = t.copy()
    back[5] = back[3]
    short = t * 0.9
    far = t.copy()
    far[-1] = 400.0
    cells = rows()
    cells[3] = cells[3] + ",1.0"
    word = rows()
    word[2] = f"{t[2]:.6f},abc,{ok[2]:.7f}"
    nan = rows()
    nan[7] = f"{t[7]:.6f},{ok[7]:.7f},nan"
    return {
        "unknown column": (text(rows(), "theta_deg,radius_drive_mm,radius_driven_mm"), 1, None),
        "missing column": (
            text([r.rsplit(",", 1)[0] for r in rows()], "theta_deg,radius_driving_mm"),
            1,
            "radius_driven_mm",
        ),
        "not a number": (text(word), 4, "radius_driving_mm"),
        "NaN": (text(nan), 9, "radius_driven_mm"),
        "not increasing": (text(rows(th=back)), 7, "theta_deg"),
        "short of the arc": (text(rows(th=short)), 12, "theta_deg"),
        "beyond a turn": (text(rows(th=far)), 12, "theta_deg"),
        "below the tip radius": (text(rows(r1=low)), 6, "radius_driving_mm"),
        "far above the tip radius": (text(rows(r2=high)), 8, "radius_driven_mm"),
        "extra cell": (text(cells), 5, None),
    }


def test_bad_profile_files_are_refused_naming_file_row_and_column(tmp_path, arc, r_a):
    cases = _bad_profiles(math.degrees(arc), r_a / u.MM)
    assert len(cases) >= 8
    for i, (kind, (text, row, column)) in enumerate(cases.items()):
        folder = tmp_path / f"case{i}"
        folder.mkdir()
        path = _pump_with_profile(folder, text)
        with pytest.raises(ProfileFileError) as info:
            load_pump(path)
        err = info.value
        assert isinstance(err, gp.PumpFileError), kind
        first = err.problems[0]
        assert first.path == folder / "bore.csv", kind
        assert first.row == row, (kind, str(err))
        line = str(err).splitlines()[0]
        assert str(folder / "bore.csv") in line and f"row {row}" in line, (kind, line)
        if column is not None:
            assert first.column == column and f"column {column!r}" in line, (kind, line)
        else:
            assert first.column is not None or "cells" in line, (kind, line)


def test_a_missing_profile_file_is_named(tmp_path, capsys):
    path = _pump_with_profile(tmp_path, "x")
    (tmp_path / "bore.csv").unlink()
    with pytest.raises(ProfileFileError, match="bore.csv: no such file"):
        load_pump(path)
    # A command says so as bad input (exit 2), under --json in one error object.
    code = main(["check", str(path), "--json"])
    problem = json.loads(capsys.readouterr().out)["error"]["problems"][0]
    assert code == 2 and problem["key"] == "housing.bore_profile_file"
    assert "bore.csv: no such file" in problem["message"]


# --- the shipped run-in pumps -------------------------------------------------------------------


@pytest.mark.parametrize("name", ["ref-8.2cc", "ref-16cc"])
def test_the_default_reference_pumps_are_run_in_and_export_with_their_profile(tmp_path, name):
    """The defaults are the as-machined ``-new`` pumps with a run-in bore: every other value is
    the same, the file names its bore and says where it came from."""
    pump = load_pump(name)
    base = load_pump(f"{name}-new")
    assert base.housing.bore_profile is None and base.housing.bore_profile_file == ""
    profile = pump.housing.bore_profile
    assert profile is not None and pump.housing.bore_profile_file == f"{name}.bore.csv"
    assert f"run in from {name}-new" in pump.description
    same = {"pump.name", "pump.description", "housing.bore_profile_file"}
    a, b = to_values(pump), to_values(base)
    assert a.keys() == b.keys() and {k for k in a if a[k] != b[k]} == same
    big = tip_radius_of(base) + float(base.housing.tip_clearance)
    assert float(np.min(profile.radius)) == pytest.approx(big, abs=1e-10)
    assert 0.01 * u.MM < float(np.max(profile.radius)) - big < 0.12 * u.MM
    target = tmp_path / "mine.toml"
    export_pump(name, target)
    assert (tmp_path / pump.housing.bore_profile_file).is_file()
    np.testing.assert_array_equal(load_pump(target).housing.bore_profile.radius, profile.radius)


# --- CMM measurements ---------------------------------------------------------------------------


def test_a_cmm_file_of_a_known_bore_gives_that_bore_back(tmp_path, pump, arc, r_a):
    profile = _worn(pump, arc, r_a)
    path = tmp_path / "cmm.csv"
    path.write_text(cmm_text(pump, profile, step_deg=0.25), encoding="utf-8")
    m = load_cmm(path, pump)
    big = r_a + float(pump.housing.tip_clearance)
    for side in ("driving", "driven"):
        assert m.reference_radius[side] == pytest.approx(big, abs=1e-10)
        assert m.reference_rms[side] < 1e-10
        np.testing.assert_allclose(m.axis[side][1], (2e-4, -1e-4), atol=1e-8)
    back = m.bore_profile(pump)
    np.testing.assert_allclose(back.radius, profile.radius, atol=1e-4 * u.MM)
    wear_rows = m.wear()
    assert {w["path"] for w in wear_rows} == {"L1", "L2", "L3"}
    for w in wear_rows:
        g = 0 if w["side"] == "driving" else 1
        want = float(np.max(profile.radius[g]) - big) / u.MM
        assert w["max_penetration_mm"] == pytest.approx(want, abs=1e-6)


def test_the_shipped_synthetic_cmm_example_is_what_its_header_says(pump):
    path = LIBRARY / "synthetic-cmm-ref-8.2cc.csv"
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# SYNTHETIC")
    m = load_cmm(path, pump)
    profile = load_pump("ref-8.2cc").housing.bore_profile
    back = m.bore_profile(pump)
    np.testing.assert_allclose(back.radius, profile.radius, atol=2e-4 * u.MM)


def _cmm_cases(good: str):
    lines = good.splitlines()
    head = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    data = lines[head + 1 :]

    def edit(k, new):
        out = list(lines)
        out[head + 1 + k] = new
        return "\n".join(out) + "\n"

    def drop(pred):
        return "\n".join(lines[: head + 1] + [x for x in data if not pred(x)]) + "\n"

    l2_start = set([x for x in data if x.startswith("driven,L2,")][:5])  # its first 8 deg
    first_ref = next(k for k, x in enumerate(data) if ",ref_A," in x)
    first_l1 = next(k for k, x in enumerate(data) if x.startswith("driving,L1,"))
    s, p, x, y, z = data[first_ref].split(",")
    bumped = f"{s},{p},{float(x) + 0.3:.7f},{y},{z}"
    far = data[first_l1].split(",")
    far = ",".join([far[0], far[1], f"{float(far[2]) + 5.0:.7f}", far[3], far[4]])
    return {
        "unknown side": (edit(3, data[3].replace("driving", "left", 1)), 5, "side"),
        "not a number": (edit(4, data[4].rsplit(",", 1)[0] + ",ten"), 6, "z_mm"),
        "NaN": (edit(5, data[5].rsplit(",", 1)[0] + ",nan"), 7, "z_mm"),
        "missing column": (
            "\n".join(lines[:head] + ["side,path,x_mm,y_mm"] + [r.rsplit(",", 1)[0] for r in data])
            + "\n",
            1,
            "z_mm",
        ),
        "reference not round": (edit(first_ref, bumped), None, "path"),
        "point far from the bore": (edit(first_l1, far), first_l1 + 2, "x_mm"),
        "no second reference": (drop(lambda r: r.startswith("driven,ref_B,")), None, "path"),
        "path short of the arc": (drop(lambda r: r in l2_start), None, "path"),
    }


def test_bad_cmm_files_are_refused_naming_file_row_and_column(tmp_path, pump, arc, r_a):
    good = cmm_text(pump, _worn(pump, arc, r_a), step_deg=2.0)
    for i, (kind, (text, row, column)) in enumerate(_cmm_cases(good).items()):
        path = tmp_path / f"cmm{i}.csv"
        path.write_text(text, encoding="utf-8")
        with pytest.raises(gp.BenchFileError) as info:
            load_cmm(path, pump)
        first = info.value.problems[0]
        line = str(info.value).splitlines()[0]
        assert first.path == path and str(path) in line, (kind, line)
        assert first.column == column, (kind, line)
        if row is not None:
            assert first.row == row and f"row {row}" in line, (kind, line)
        elif kind != "no second reference":
            assert first.row is not None, (kind, line)


def test_the_geometry_store_keeps_a_worn_bore_and_misses_on_another(
    monkeypatch, tmp_path, pump, arc, r_a
):
    def build(p):
        base = built_geometry(pump)
        return eqx.tree_at(lambda g: g.bores, base, gaps.bores(p, base.r_a))

    monkeypatch.setattr(store, "build_geometry", build)
    profile = _worn(pump, arc, r_a)
    worn = gp.with_bore_profile(pump, profile)
    first, loaded = store.load_or_build(worn, tmp_path)
    again, loaded_again = store.load_or_build(worn, tmp_path)
    assert not loaded and loaded_again
    for a, b in zip(first.bores, again.bores, strict=True):
        assert isinstance(b, gaps.ProfileBore) and b.sense == a.sense
        np.testing.assert_array_equal(np.asarray(b.values), np.asarray(a.values))
        np.testing.assert_array_equal(np.asarray(b.curvature), np.asarray(a.curvature))
    other = np.array(profile.radius)
    other[1, 100] += 1e-9
    key = store.geometry_key(gp.with_bore_profile(pump, BoreProfile(profile.theta, other)))
    assert key != store.geometry_key(worn) != store.geometry_key(pump)


def test_a_schedule_file_reads_in_order_and_bad_cells_are_named(tmp_path):
    good = tmp_path / "steps.csv"
    good.write_text("# run-in\nspeed_rpm,p_delivery_bar\n2000,100\n2000,200\n1500,300\n")
    assert read_schedule(good) == (
        RunInStep(2000.0, 100.0),
        RunInStep(2000.0, 200.0),
        RunInStep(1500.0, 300.0),
    )
    bad = tmp_path / "bad.csv"
    bad.write_text("speed_rpm,p_delivery_bar,temperature_degC\n2000,100,40\n-5,200,40\n")
    with pytest.raises(gp.BenchFileError) as info:
        read_schedule(bad)
    first = info.value.problems[0]
    assert (first.path, first.row, first.column) == (bad, 3, "speed_rpm")
    bad.write_text("speed_rpm,temperature_degC\n2000,40\n")
    with pytest.raises(gp.BenchFileError, match="'p_delivery_bar' is missing"):
        read_schedule(bad)
