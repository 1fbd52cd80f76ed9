"""The geometry tables against references independent of the code, and the geometry command.

* Displacement and kinematic flow irregularity of identical involute gears in closed form,
  V = 2 pi b (r_a^2 - r_w^2 - p_b^2/12) and delta = (p_b^2/4) / (r_a^2 - r_w^2 - p_b^2/12),
  written out here from the gear data (not through gpjax_pump.pump.involute), for both
  reference pumps and a standard (x = 0) pair.
* Mirror symmetry of identical gears about the bisector of the centres.
* Conservation (the 2z chambers partition the tip circles) and no jumps in the columns the
  hydraulics read, beyond what the stated smoothing allows.
* Gradients through the real geometry code (profile, gear pair, chamber cells) against central
  finite differences and against the closed form's derivatives.
* ``gpjax-pump geometry`` in-process: JSON, human output, profile CSV, figures, bad input.

The table build compiles once per process (about a minute on 2 cores) and then takes a few
seconds per pump; the three pumps are built once for the module and the command reuses them.
"""

import csv
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry

import gpjax_pump.cli as cli
import gpjax_pump.geometry.build as geometry_build
from gpjax_pump.cli import main
from gpjax_pump.geometry import chambers as ch
from gpjax_pump.geometry import kinematics
from gpjax_pump.geometry.rack import SEGMENT_NAMES
from gpjax_pump.geometry.tables import COL, spline_eval
from gpjax_pump.plots.geometry import FIGURES
from gpjax_pump.pump.loader import load_pump_with_warnings
from gpjax_pump.pump.model import get_si, get_value, set_si

STANDARD = "standard x=0"
PUMPS = ("ref-8.2cc", "ref-16cc", STANDARD)

# The columns the chamber model reads (gpjax_pump.hydraulics), flank_radius aside (see
# test_tables_have_no_jumps).
HYDRAULIC_COLUMNS = (
    tuple(
        f"{c}_{g}"
        for g in (1, 2)
        for c in ("volume", "radial_d", "arc_d", "radial_s", "arc_s", "groove_d", "groove_s")
    )
    + ("throat_c", "conn_c", "throat_b", "conn_b", "weight_c", "weight_b")
    + (
        "lateral_mask_1",
        "lateral_mask_2",
    )
)


# --- references, in plain math from the gear data ---------------------------------------------


def gear_data(pump) -> dict:
    g, t = pump.gears, pump.tool
    m, z = float(g.module), g.teeth
    x, alpha = float(g.profile_shift), float(g.pressure_angle)
    return {
        "m": m,
        "z": z,
        "x": x,
        "alpha": alpha,
        "b": float(g.width),
        "I": float(g.centre_distance),
        "r_a": 0.5 * m * z + (float(t.dedendum_coeff) + x) * m,  # the tool dedendum cuts the tip
        "r_root": 0.5 * m * z - (float(t.addendum_coeff) - x) * m,
        "r_b": 0.5 * m * z * math.cos(alpha),
        "p_b": math.pi * m * math.cos(alpha),
    }


def closed_forms(pump) -> tuple[float, float]:
    """(displacement per revolution, kinematic flow irregularity) of the identical pair."""
    d = gear_data(pump)
    core = d["r_a"] ** 2 - (0.5 * d["I"]) ** 2 - d["p_b"] ** 2 / 12.0
    return 2.0 * math.pi * d["b"] * core, (d["p_b"] ** 2 / 4.0) / core


def standard_overrides(ref) -> dict:
    """A standard pair: x = 0, built through the pump API from ref-8.2cc with overrides.

    With the reference tool (20 deg, h_a0 = 1.25 m, rho = 0.38 m) 12 teeth at x = 0 are
    undercut (no undercut for x >= 0.298); a 25 deg tool with h_a0 = 1.2 m and rho = 0.3 m cuts
    them without undercut (x_min = -0.045), and validation raises no warning. The centre
    distance is the standard m z plus 50 um, for a positive backlash at every table node (the
    lowest is I - 30 um). The groove width is chosen so that the tables' mesh window is the
    reference's (the grooves' far corner at the same angle from the line of centres): the
    build then reuses the compiled table function instead of compiling another one.
    """
    m_mm, z = get_value(ref, "gears.module_mm"), get_value(ref, "gears.teeth")
    centre = m_mm * z + 0.05
    r_a = 0.5 * m_mm * z + 1.0 * m_mm
    ref_data = gear_data(ref)
    y_ref = 0.5 * ref_data["I"] / 1e-3 - 0.5 * get_value(ref, "grooves.delivery.width_mm")
    width = round(2.0 * (0.5 * centre - r_a * y_ref / (ref_data["r_a"] / 1e-3)), 9)
    return {
        "pump.name": "standard-x0",
        "gears.profile_shift": 0.0,
        "gears.pressure_angle_deg": 25.0,
        "gears.centre_distance_mm": centre,
        "tool.addendum_coeff": 1.2,
        "tool.tip_radius_coeff": 0.3,
        "grooves.delivery.width_mm": width,
        "grooves.suction.width_mm": width,
        "grooves.delivery.distance_mm": 3.0,
        "grooves.suction.distance_mm": 3.0,
    }


# --- the builds, once per module ---------------------------------------------------------------


@pytest.fixture(scope="module")
def pumps(reference_pumps):
    # From the pump as machined: the run-in bore table of ref-8.2cc fits its own teeth only.
    standard, warnings = load_pump_with_warnings(
        "ref-8.2cc-new", standard_overrides(reference_pumps["ref-8.2cc"])
    )
    assert warnings == []
    return {**{name: reference_pumps[name] for name in PUMPS[:2]}, STANDARD: standard}


@pytest.fixture(scope="module")
def geometries(pumps):
    out = {name: built_geometry(p) for name, p in pumps.items()}
    # Same mesh window, so the standard pair reused the reference's compilation.
    assert out[STANDARD].tables.window == out["ref-8.2cc"].tables.window
    return out


def nominal(geometry):
    vals, curv = geometry.tables.at_distance(geometry.tables.nominal)
    return np.asarray(vals), np.asarray(curv)


# --- closed forms -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PUMPS)
def test_radii_match_the_gear_data(name, pumps, geometries):
    d, geo = gear_data(pumps[name]), geometries[name]
    assert float(geo.r_a) == pytest.approx(d["r_a"], rel=1e-12)
    assert float(geo.r_root) == pytest.approx(d["r_root"], rel=1e-12)
    assert float(geo.r_base) == pytest.approx(d["r_b"], rel=1e-12)


@pytest.mark.parametrize("name", PUMPS)
def test_displacement_matches_the_closed_form(name, pumps, geometries):
    volume, _ = closed_forms(pumps[name])
    assert float(geometries[name].displacement) == pytest.approx(volume, rel=3e-3)


@pytest.mark.parametrize("name", PUMPS)
def test_flow_irregularity_matches_the_closed_form(name, pumps, geometries):
    _, delta = closed_forms(pumps[name])
    tables = geometries[name].tables
    assert float(kinematics.flow_irregularity(tables)) == pytest.approx(delta, rel=2e-2)
    # The mean kinematic flow is the displacement.
    q = np.asarray(kinematics.kinematic_flow(tables))
    assert 2.0 * math.pi * q.mean() == pytest.approx(float(geometries[name].displacement), 1e-3)


# --- symmetry and conservation --------------------------------------------------------------------


def test_mirror_symmetry_of_the_tables(pumps, geometries):
    """Identical gears at the nominal centre distance (the tables' micromotion-free state):
    gear 2's chamber is gear 1's, mirrored about the bisector and half a pitch later.

    The mouth arcs depend on the own gear's angle only, so arc_2(phi) = arc_1(phi - pi/z - g)
    holds exactly, g = g_n / (2 r_b) being gear 1's backlash take-up: checked to interpolation
    accuracy. The volumes also see the other gear, whose mirror image has the backlash on the
    other flank; they agree to the first-order effect of the take-up, 2 g max|dV/dphi|. (The
    exact volume symmetry without backlash is test_mirror_symmetry_without_backlash.)
    """
    pump, geo = pumps["ref-8.2cc"], geometries["ref-8.2cc"]
    d = gear_data(pump)
    vals, curv = nominal(geo)
    h = geo.tables.step
    alpha_w = math.acos(2.0 * d["r_b"] / d["I"])
    s_w = d["I"] * ((0.5 * math.pi + 2.0 * d["x"] * math.tan(d["alpha"])) / d["z"])
    s_w += d["I"] * ((math.tan(d["alpha"]) - d["alpha"]) - (math.tan(alpha_w) - alpha_w))
    g_n = (math.pi * d["I"] / d["z"] - 2.0 * s_w) * math.cos(alpha_w)  # Eq. 9, 13, 14
    take_up = g_n / (2.0 * d["r_b"])
    phi = np.arange(8 * geo.tables.points) * (h / 8.0)
    y2, _ = spline_eval(vals, curv, h, jnp.asarray(phi))
    y1, d1 = spline_eval(vals, curv, h, jnp.asarray(phi - math.pi / d["z"] - take_up))
    y1s, _ = spline_eval(vals, curv, h, jnp.asarray(phi - math.pi / d["z"]))
    for port in ("d", "s"):
        a1, a2 = np.asarray(y1[:, COL[f"arc_{port}_1"]]), np.asarray(y2[:, COL[f"arc_{port}_2"]])
        assert np.max(np.abs(a2 - a1)) < 2e-3 * np.max(a1), port  # 3e-3 without g
    v1, v2 = np.asarray(y1s[:, COL["volume_1"]]), np.asarray(y2[:, COL["volume_2"]])
    slope = np.max(np.abs(np.asarray(d1[:, COL["volume_1"]])))
    assert np.max(np.abs(v2 - v1)) < 2.0 * take_up * slope
    assert np.max(np.abs(v2 - v1)) < 0.01 * np.max(v1)


@pytest.mark.parametrize("name", PUMPS)
def test_total_chamber_volume_is_constant(name, geometries):
    """The 2z cells partition the two tip circles: their sum is the same at every angle."""
    geo = geometries[name]
    vals, curv = nominal(geo)
    z, n, h = geo.teeth, geo.tables.points, geo.tables.step
    phi = np.arange(8 * n) * (h / 8.0)
    shifts = (phi[:, None] - np.arange(z)[None, :] * (2.0 * math.pi / z)).ravel()
    y, _ = spline_eval(vals, curv, h, jnp.asarray(shifts))
    y = np.asarray(y).reshape(len(phi), z, -1)
    total = y[..., COL["volume_1"]].sum(axis=1) + y[..., COL["volume_2"]].sum(axis=1)
    assert np.ptp(total) < 1e-8 * total.mean()
    # ... and of the order of what two tip circles hold outside the teeth.
    disc = 2.0 * math.pi * float(geo.r_a) ** 2 * float(geo.setup.width)
    assert 0.1 * disc < total.mean() < 0.5 * disc


def rate_bounds(pump, vals) -> dict:
    """Largest |d column / d phi| (per radian) that the geometry and its stated smoothing allow.

    * A cell's area changes as its boundaries sweep through it; a boundary rotating about a
      gear centre sweeps at most (r_a^2 - r_root^2)/2 per radian across the tooth annulus. We
      allow four such boundaries: volumes 2 b (r_a^2 - r_root^2), groove overlaps
      2 (r_a^2 - r_root^2).
    * A mouth arc moves rigidly with its gear and is cut by fixed window edges (a smoothed max
      and min, slopes within [0, 1]): arcs r_a, radial openings b r_a.
    * A throat's length is a minimum of distances between points moving at most r_a each:
      2 r_a.
    * Weights are smoothsteps (slope at most 3/4 on [-1, 1]) of the throat length: the boundary
      weight over l_min .. l_min + transition (argument 2 (l_min - l)/transition + 1), the
      passage from l_end to 1.25 l_end (argument (1.125 l_end - l)/(0.125 l_end)); the lateral
      mask is a product of two smoothsteps over 2 % of the chamber's largest volume.
    """
    d = gear_data(pump)
    r_a, b = d["r_a"], d["b"]
    annulus = r_a**2 - d["r_root"] ** 2
    l_min, transition = float(pump.chambers.l_min), float(pump.chambers.transition)
    l_end = l_min + transition
    throat = 2.0 * r_a
    volume = 2.0 * b * annulus
    bounds = {}
    for g in (1, 2):
        bounds[f"volume_{g}"] = volume
        v_max = vals[vals.shape[0] // 2, COL[f"volume_{g}"]]  # under the housing
        bounds[f"lateral_mask_{g}"] = 2.0 * 0.75 * 2.0 / (0.02 * v_max) * volume
        for p in "ds":
            bounds[f"radial_{p}_{g}"] = b * r_a
            bounds[f"arc_{p}_{g}"] = r_a
            bounds[f"groove_{p}_{g}"] = 2.0 * annulus
    for side in "cb":
        bounds[f"throat_{side}"] = throat
        bounds[f"conn_{side}"] = 0.75 / (0.125 * l_end) * throat
        bounds[f"weight_{side}"] = 0.75 * 2.0 / transition * throat
    return bounds


@pytest.mark.parametrize("name", PUMPS)
def test_tables_have_no_jumps(name, pumps, geometries):
    """Every column the hydraulics read changes no faster than its bound (rate_bounds), on the
    table grid (2 % margin: the centre-distance interpolation mixes nodes) and through the
    spline at 8 points per step (25 % margin: a cubic spline overshoots next to a corner).

    The throats jump where the table switches to its far-from-mesh stand-in (a 1 m throat);
    that is allowed only where the throat is neither a passage nor a chamber boundary
    (conn = weight = 0), with 12 steps of margin so that the spline's ringing has decayed
    (a factor 2 - sqrt(3) per step) before the throat matters again.

    flank_radius is not checked: in the constant-gap phase the shortest segment between two
    parallel involutes is degenerate, its ends jump between vertices, and the radius steps by
    up to ~25 % between grid points (reported, not a property we can assert yet).
    """
    pump, geo = pumps[name], geometries[name]
    vals, curv = nominal(geo)
    n, h = geo.tables.points, geo.tables.step
    bounds = rate_bounds(pump, vals)
    fine = 8
    _, der = spline_eval(vals, curv, h, jnp.asarray(np.arange(fine * n) * (h / fine)))
    der = np.asarray(der)
    margin = 12
    problems = []
    for col in HYDRAULIC_COLUMNS:
        y = vals[:, COL[col]]
        rate = np.abs(np.roll(y, -1) - y) / h
        allowed = np.ones(n, dtype=bool)
        if col.startswith("throat_"):
            side = col[-1]
            active = (vals[:, COL[f"conn_{side}"]] > 0.0) | (vals[:, COL[f"weight_{side}"]] > 0.0)
            jumps = np.nonzero(rate > 1.02 * bounds[col])[0]
            near = np.zeros(n, dtype=bool)
            for k in jumps:
                near[np.arange(k - margin, k + margin + 2) % n] = True
            if np.any(near & active):
                problems.append(f"{col}: jumps within {margin} steps of where it matters")
            allowed = ~near
        bad = np.nonzero(allowed & (rate > 1.02 * bounds[col]))[0]
        if len(bad):
            k = bad[np.argmax(rate[bad])]
            problems.append(
                f"{col}: grid rate {rate[k]:.3g} > {bounds[col]:.3g} "
                f"at phi = {np.degrees(k * h):.2f} deg"
            )
        spline_ok = np.repeat(allowed, fine)
        worst = np.max(np.abs(der[spline_ok, COL[col]]))
        if worst > 1.25 * bounds[col]:
            problems.append(f"{col}: spline rate {worst:.3g} > 1.25 x {bounds[col]:.3g}")
    assert not problems, "\n".join(problems)


# --- through the real geometry code: sample-level probes ------------------------------------------

KEYS = (
    "gears.profile_shift",
    "tool.tip_radius_coeff",
    "gears.width_mm",
    "grooves.delivery.distance_mm",
)
N_ANGLES = 8  # angles per probe call (static shape)


@pytest.fixture(scope="module")
def probe(reference_pumps):
    """jvp of the chamber samples of ref-8.2cc with respect to KEYS (SI values), at given
    angles and the nominal centre distance: one compilation for every use below."""
    base = reference_pumps["ref-8.2cc"]

    def pump_of(theta):
        p = base
        for key, value in zip(KEYS, theta, strict=True):
            p = set_si(p, key, value)
        return p

    @jax.jit
    def run(theta, tangent, phis):
        def f(th):
            p = pump_of(th)
            # throw=False keeps eqx.error_if's host callback out of the program, so the
            # persistent cache can store it; the flag is checked below instead.
            setup = ch.mesh_setup(p, throw=False)
            cd = p.gears.centre_distance
            sm = jax.vmap(lambda phi: ch.sample(setup, phi, cd))(phis)
            out = {
                k: getattr(sm, k)
                for k in ("volume_1", "volume_2", "groove_d_1", "groove_d_2", "arc_d_1")
                + ("arc_d_2", "arc_s_1", "arc_s_2", "throat_c", "throat_b")
            }
            return out | {"valid": setup.profile.valid}

        return jax.jvp(f, (theta,), (tangent,))

    theta0 = np.array([float(get_si(base, k)) for k in KEYS])
    return run, theta0


def _angles(*phis):
    out = np.zeros(N_ANGLES)
    out[: len(phis)] = phis
    return jnp.asarray(out)


def test_mirror_symmetry_without_backlash(probe, reference_pumps):
    """With the zero-backlash shift the pair is exactly symmetric about the bisector:
    V2(phi) = V1(phi - pi/z), the mouth arcs alike, and the flank gap of one chamber is the
    contact-side throat of the other. (The groove overlaps use every third outline vertex, not
    mirror-symmetric, so they agree to 1e-3 only.)"""
    run, theta0 = probe
    d = gear_data(reference_pumps["ref-8.2cc"])
    # Eq. 17: inv(alpha_w) = inv(alpha) + 2 x tan(alpha) / z at zero backlash.
    alpha_w = math.acos(2.0 * d["r_b"] / d["I"])
    x0 = d["z"] * ((math.tan(alpha_w) - alpha_w) - (math.tan(d["alpha"]) - d["alpha"]))
    x0 /= 2.0 * math.tan(d["alpha"])
    theta = theta0.copy()
    theta[0] = x0
    z = d["z"]
    phi = np.linspace(-math.pi / z, 2.0 * math.pi / z, N_ANGLES)
    zero = jnp.zeros(len(KEYS))
    one, _ = run(jnp.asarray(theta), zero, jnp.asarray(phi - math.pi / z))
    two, _ = run(jnp.asarray(theta), zero, jnp.asarray(phi))
    one = {k: np.asarray(v) for k, v in one.items()}
    two = {k: np.asarray(v) for k, v in two.items()}
    assert one["valid"] and two["valid"]
    np.testing.assert_allclose(two["volume_2"], one["volume_1"], rtol=1e-10)
    for port in "ds":
        np.testing.assert_allclose(
            two[f"arc_{port}_2"], one[f"arc_{port}_1"], rtol=1e-10, atol=1e-15
        )
    np.testing.assert_allclose(two["throat_c"], one["throat_b"], rtol=1e-9, atol=1e-12)
    scale = np.max(one["groove_d_1"])
    assert scale > 0.0
    assert np.max(np.abs(two["groove_d_2"] - one["groove_d_1"])) < 1e-3 * scale


def test_gradients_match_finite_differences_and_the_closed_form(probe, reference_pumps, geometries):
    """d(displacement) and d(groove overlap) with respect to the profile shift, the tool tip
    radius, the width and the delivery groove's distance, through mesh_setup and
    chambers.sample (the code the tables are built from).

    The displacement is z (W_housing - W_min) with W the trapped pair's volume; on the table
    grid the minimum sits at a fixed angle for small changes, so its derivative is that of the
    samples at that angle (envelope theorem) and its value is the tables' displacement.
    """
    run, theta0 = probe
    pump = reference_pumps["ref-8.2cc"]
    geo = geometries["ref-8.2cc"]
    z = geo.teeth
    alpha = 2.0 * math.pi / z
    pair, _ = kinematics.pair_volume(geo.tables)
    phi_min = int(np.argmin(np.asarray(pair))) * geo.tables.step
    phi_groove = math.radians(1.0)  # gear 1 leaving the delivery groove: its edge cuts the cell
    phis = _angles(phi_min, phi_min + alpha, math.pi + alpha, math.pi + 2.0 * alpha, phi_groove)

    def quantities(out):
        v1, v2 = out["volume_1"], out["volume_2"]
        disp = z * ((v1[2] + v2[3]) - (v1[0] + v2[1]))
        return np.array([float(disp), float(out["groove_d_1"][4])])

    base, _ = run(jnp.asarray(theta0), jnp.zeros(len(KEYS)), phis)
    assert bool(base["valid"])
    f0 = quantities(base)
    assert f0[0] == pytest.approx(float(geo.displacement), rel=1e-6)
    assert f0[1] > 0.0

    steps = np.array([1e-5, 1e-5, 1e-7, 1e-7])  # x, r_u / m, width (m), distance (m)
    ad = np.zeros((2, len(KEYS)))
    fd = np.zeros((2, len(KEYS)))
    for i in range(len(KEYS)):
        e = np.zeros(len(KEYS))
        e[i] = 1.0
        _, tangent = run(jnp.asarray(theta0), jnp.asarray(e), phis)
        ad[:, i] = quantities(tangent)
        plus, _ = run(jnp.asarray(theta0 + steps[i] * e), jnp.zeros(len(KEYS)), phis)
        minus, _ = run(jnp.asarray(theta0 - steps[i] * e), jnp.zeros(len(KEYS)), phis)
        fd[:, i] = (quantities(plus) - quantities(minus)) / (2.0 * steps[i])
    # Compare dimensionless sensitivities theta dF/dtheta / F.
    scale = theta0[None, :] / f0[:, None]
    np.testing.assert_allclose(ad * scale, fd * scale, rtol=1e-4, atol=1e-6)

    # The closed form's derivatives: dV/dx = 4 pi b r_a m, dV/db = V/b, and V depends on
    # neither the tool's tip radius nor the grooves.
    d = gear_data(pump)
    assert ad[0, 0] == pytest.approx(4.0 * math.pi * d["b"] * d["r_a"] * d["m"], rel=3e-3)
    assert ad[0, 2] == pytest.approx(f0[0] / d["b"], rel=1e-9)
    assert abs(ad[0, 1] * scale[0, 1]) < 1e-3
    assert ad[0, 3] == 0.0
    # The groove overlap shrinks as the groove edge moves away, is planar (no width), and
    # depends on the profile.
    assert ad[1, 3] < 0.0 and abs(ad[1, 3] * scale[1, 3]) > 0.1
    assert ad[1, 2] == 0.0
    assert abs(ad[1, 0] * scale[1, 0]) > 1e-3


# --- the command ---------------------------------------------------------------------------------


@pytest.fixture
def command(monkeypatch, geometries):
    """main() in-process with the persistent cache off and the builds memoised."""
    monkeypatch.setattr(cli, "enable_compilation_cache", lambda: None)
    monkeypatch.setattr(geometry_build, "build_geometry", built_geometry)

    def run(capsys, *argv):
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run


def one_json(out: str) -> dict:
    obj = json.loads(out)
    assert isinstance(obj, dict) and out.count("\n") == 1
    return obj


def test_geometry_json_with_profile_and_plots(command, capsys, tmp_path, pumps):
    csv_path = tmp_path / "tooth.csv"
    plot_dir = tmp_path / "figs" / "ref"  # created, parents included
    code, out, err = command(
        capsys,
        "geometry",
        "ref-8.2cc",
        "--json",
        "--profile-csv",
        str(csv_path),
        "--plot",
        str(plot_dir),
    )
    assert code == 0, err
    obj = one_json(out)
    assert obj["displacement_cc"] == pytest.approx(8.2, abs=0.1)
    volume, delta = closed_forms(pumps["ref-8.2cc"])
    assert obj["displacement_closed_form_cc"] == pytest.approx(volume / 1e-6, rel=1e-9)
    assert obj["flow_irregularity_closed_form"] == pytest.approx(delta, rel=1e-9)
    assert obj["flow_irregularity"] == pytest.approx(delta, rel=2e-2)
    d = gear_data(pumps["ref-8.2cc"])
    assert obj["tip_radius_mm"] == pytest.approx(d["r_a"] / 1e-3)
    assert obj["root_radius_mm"] == pytest.approx(d["r_root"] / 1e-3)
    assert obj["base_radius_mm"] == pytest.approx(d["r_b"] / 1e-3)
    assert obj["working_pitch_radius_mm"] == pytest.approx(0.5 * d["I"] / 1e-3)
    for key in (
        "working_pressure_angle_deg",
        "contact_ratio",
        "backlash_mm",
        "tip_land_mm",
        "chamber_volume_max_mm3",
        "chamber_volume_min_mm3",
        "table_points",
        "build_seconds",
    ):
        assert obj[key] is not None, key
    # The check command's closed-form summary agrees (same pump, same relations).
    assert obj["contact_ratio"] == pytest.approx(1.272, abs=1e-3)
    assert obj["tip_land_mm"] == pytest.approx(0.82, abs=0.01)
    assert 0.0 < obj["chamber_volume_min_mm3"] < obj["chamber_volume_max_mm3"]
    assert obj["table_points"] == 720

    # The profile: one tooth, root to root, four segment kinds, in mm.
    with open(csv_path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["x_mm", "y_mm", "segment"]
    n = pumps["ref-8.2cc"].numerics.profile_points
    assert len(rows) == 1 + 7 * n
    assert {r[2] for r in rows[1:]} == set(SEGMENT_NAMES)
    radii = [math.hypot(float(r[0]), float(r[1])) for r in rows[1:]]
    assert max(radii) == pytest.approx(d["r_a"] / 1e-3, rel=1e-9)
    assert min(radii) == pytest.approx(d["r_root"] / 1e-3, rel=1e-9)

    assert obj["files"]["profile_csv"] == str(csv_path)
    assert [p.split("/")[-1] for p in obj["files"]["plots"]] == list(FIGURES)
    for name in FIGURES:
        data = (plot_dir / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name
    # Nothing temporary is left behind.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figs", "tooth.csv"]
    assert sorted(p.name for p in plot_dir.iterdir()) == sorted(FIGURES)


def test_geometry_json_ref_16cc(command, capsys):
    code, out, err = command(capsys, "geometry", "ref-16cc", "--json")
    assert code == 0, err
    obj = one_json(out)
    assert obj["displacement_cc"] == pytest.approx(16.0, abs=0.2)
    assert obj["files"] == {"profile_csv": None, "plots": []}


def test_geometry_human_output(command, capsys):
    code, out, err = command(capsys, "geometry", "ref-8.2cc")
    assert code == 0, err
    for phrase in ("ref-8.2cc", "displacement", "closed form", "flow irregularity", "8.2"):
        assert phrase in out, phrase
    assert "building" in err  # progress goes to stderr


def test_geometry_bad_set_writes_nothing(command, capsys, tmp_path, monkeypatch):
    def no_build(pump):
        raise AssertionError("the build must not start")

    monkeypatch.setattr(geometry_build, "build_geometry", no_build)
    args = ("--profile-csv", str(tmp_path / "t.csv"), "--plot", str(tmp_path / "figs"))
    code, out, err = command(
        capsys, "geometry", "ref-8.2cc", "--set", "gears.width_mm=-3", *args, "--json"
    )
    assert code == 2 and "gears.width_mm" in err and "Traceback" not in err
    assert one_json(out)["error"]["type"] == "PumpFileError"
    code, out, err = command(capsys, "geometry", "ref-8.2cc", "--set", "gears.nope=1", *args)
    assert code == 2 and out == ""
    # Output paths are checked before the build.
    code, _, err = command(
        capsys, "geometry", "ref-8.2cc", "--profile-csv", str(tmp_path / "no" / "t.csv")
    )
    assert code == 2 and "does not exist" in err
    (tmp_path / "file").write_text("x")
    code, _, err = command(capsys, "geometry", "ref-8.2cc", "--plot", str(tmp_path / "file"))
    assert code == 2 and "not a folder" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_geometry_help(command, capsys):
    code, out, _ = command(capsys, "geometry", "--help")
    assert code == 0 and "--profile-csv" in out and "--plot" in out


def test_geometry_failure_while_drawing_leaves_nothing(command, capsys, tmp_path, monkeypatch):
    import gpjax_pump.plots.geometry as plots

    def half_drawn(geometry, out_dir, **kwargs):
        (out_dir / FIGURES[0]).write_bytes(b"\x89PNG partial")
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(plots, "geometry_figures", half_drawn)
    args = ("--profile-csv", str(tmp_path / "t.csv"), "--plot", str(tmp_path / "figs"))
    code, out, err = command(capsys, "geometry", "ref-8.2cc", *args, "--json")
    assert code == 1 and "drawing failed" in err
    assert one_json(out)["error"]["type"] == "RuntimeError"
    assert list(tmp_path.iterdir()) == []
