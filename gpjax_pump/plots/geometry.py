"""Figures of the pump geometry: the gear pair in mesh and the mesh tables against the angle.

* :func:`draw_gear_pair` / :func:`gear_pair_figure` / :func:`mesh_angles_figure`: both gears at
  a shaft angle phi (backlash taken up as in the tables, centres at the nominal distance, no
  micromotion), the 2z chambers as Voronoi cells (each gear's tooth spaces inside its tip circle,
  cut at the bisector of the centres; the sliver hand-over at the throats is not drawn), the
  reference chambers V_1,1 and V_2,1 highlighted, the relief-groove footprints, the housing
  bores' walls, and the reference chambers' throats where they act as chamber boundaries.
* :func:`volumes_figure`: V1(phi), V2(phi), the trapped pair V1(phi) + V2(phi + 2 pi/z), the sum
  of all 2z chambers (constant: the cells partition the tip circles) and the kinematic flow.
* :func:`openings_figure`: radial openings to the ports and relief-groove overlaps.
* :func:`gaps_figure`: the throats (contact side and flank gap), their connection and boundary
  weights, the flank-gap curvature radius and the tip gaps of one tooth per gear.
* :func:`geometry_figures`: all of them for one :class:`~gpjax_pump.geometry.build.Geometry`.

Inputs are SI (m, rad, m^2, m^3) as the library holds them; the figures are in mm, mm^2, mm^3
and degrees. Each function returns the path it saved; files are written atomically.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .. import units as u
from ..edges import atomic_write_bytes

__all__ = [
    "FIGURES",
    "clip_below",
    "draw_gear_pair",
    "gaps_figure",
    "gear_pair_figure",
    "geometry_figures",
    "legend_handles",
    "mesh_angles_figure",
    "new_figure",
    "openings_figure",
    "pair_outlines",
    "save_figure",
    "table_columns",
    "tip_gaps",
    "volumes_figure",
]

# File names written by :func:`geometry_figures`, in order.
FIGURES = ("gear_pair.png", "mesh_angles.png", "volumes.png", "openings.png", "gaps.png")

_GEAR_FACE = "#d9d9d9"
_GEAR_EDGE = "#404040"
_CHAMBER = ("#c6dbef", "#fdd0a2")  # gear 1, gear 2
_REFERENCE = ("#3182bd", "#e6550d")  # V_1,1 and V_2,1
_GROOVE = "#31a354"
_BORE = "#252525"
_THROAT = "#d62728"


# --- figures and files ----------------------------------------------------------------------


def _largest_radius(bore) -> float:
    """The largest radius of a bore over its wall (a circle's radius; a worn bore's deepest)."""
    t = jnp.linspace(bore.wall_start, bore.wall_end, 181)
    return float(jnp.max(bore.radius(t)))


def new_figure(figsize=(8.0, 6.0)):
    """A matplotlib Figure on an Agg canvas (no pyplot, no global state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path, *, dpi: int = 110) -> Path:
    """Save ``fig`` to ``path`` whole or not at all (:func:`~gpjax_pump.edges.atomic_write_bytes`).

    The format follows the suffix (png when there is none). Returns the path.
    """
    path = Path(path)
    buffer = io.BytesIO()
    fig.savefig(buffer, format=path.suffix.lstrip(".").lower() or "png", dpi=dpi)
    return atomic_write_bytes(path, buffer.getvalue())


def _deg(phi) -> np.ndarray:
    return np.asarray(phi) / u.DEG


# --- what is drawn, in numbers ----------------------------------------------------------------


def table_columns(
    geometry, phi, names: Sequence[str] | None = None, centre_distance=None
) -> dict[str, np.ndarray]:
    """Columns of the mesh tables at shaft angles ``phi`` (rad), read through the periodic
    spline the hydraulics use, at a centre distance (nominal by default). SI values."""
    from ..geometry.tables import COL, COLUMNS

    t = geometry.tables
    cd = t.nominal if centre_distance is None else centre_distance
    y = np.asarray(_spline_columns(t, jnp.asarray(phi, dtype=float), cd))
    return {n: y[..., COL[n]] for n in (COLUMNS if names is None else names)}


@eqx.filter_jit
def _spline_columns(tables, phi, centre_distance):
    from ..geometry.tables import spline_eval

    vals, curv = tables.at_distance(centre_distance)
    return spline_eval(vals, curv, tables.step, phi)[0]


def _arc(centre, radius, a0, a1, n=48):
    t = jnp.linspace(0.0, 1.0, n)[:, None]
    ang = a0 + (a1 - a0) * t
    return centre[None, :] + radius * jnp.concatenate([jnp.cos(ang), jnp.sin(ang)], axis=1)


def clip_below(poly, level, below: bool = True) -> np.ndarray:
    """The part of a closed polygon (N, 2) with y <= level (or y >= level): Sutherland-Hodgman
    against one line. May be empty (shape (0, 2))."""
    p = np.asarray(poly, dtype=float)
    side = (level - p[:, 1]) if below else (p[:, 1] - level)
    out = []
    for i in range(len(p)):
        j = (i + 1) % len(p)
        a, b, sa, sb = p[i], p[j], side[i], side[j]
        if sa >= 0.0:
            out.append(a)
        if (sa >= 0.0) != (sb >= 0.0):
            t = sa / (sa - sb)
            out.append(a + t * (b - a))
    return np.array(out).reshape(-1, 2)


@eqx.filter_jit
def _pair_arrays(setup, phi, centre_distance):
    from ..geometry import gearpair as gp
    from ..geometry.rack import full_gear_outline

    s = setup
    z = s.teeth
    cd = centre_distance
    gap1 = gp.backlash_takeup(s.gears, cd)
    o1 = jnp.zeros(2)
    o2 = jnp.array([0.0, 1.0]) * cd

    def ax1(k):
        return gp.gear1_axis(k, phi, gap1, z)

    def ax2(j):
        return gp.gear2_axis(j, phi, z)

    full = full_gear_outline(s.profile, closed=True)
    chambers1, chambers2 = [], []
    for i in range(1, z + 1):
        # V_1,i: between gear 1's teeth -(i - 1) and -i; V_2,i: between gear 2's i - 1 and i.
        left = gp.place(s.cw.points, ax1(-(i - 1)), o1)[::-1]
        right = gp.place(s.ccw.points, ax1(-i), o1)[1:]
        arc = _arc(o1, s.r_a, ax1(-i), ax1(-(i - 1)))[1:]
        chambers1.append(jnp.concatenate([left, right, arc]))
        left = gp.place(s.cw.points, ax2(i), o2)[::-1]
        right = gp.place(s.ccw.points, ax2(i - 1), o2)[1:]
        arc = _arc(o2, s.r_a, ax2(i - 1), ax2(i))[1:]
        chambers2.append(jnp.concatenate([left, right, arc]))

    def placed(h, ang, centre):
        return gp.place(h.points, ang, centre), gp.rotate(h.curvature, ang - 0.5 * jnp.pi)

    # The reference chambers' flank pairs, as in chambers.sample.
    tc = gp.throat(*placed(s.ccw, ax1(-1), o1), *placed(s.ccw, ax2(0), o2))
    tb = gp.throat(*placed(s.cw, ax1(0), o1), *placed(s.cw, ax2(0), o2))
    return {
        "o1": o1,
        "o2": o2,
        "gear1": gp.place(full, ax1(0), o1),
        "gear2": gp.place(full, ax2(0), o2),
        "chambers1": jnp.stack(chambers1),
        "chambers2": jnp.stack(chambers2),
        "throat_c": jnp.stack([tc.p, tc.q]),
        "throat_b": jnp.stack([tb.p, tb.q]),
        "throat_c_length": tc.length,
        "throat_b_length": tb.length,
    }


def pair_outlines(geometry, phi, centre_distance=None) -> dict:
    """Outlines of the gear pair at shaft angle ``phi`` (rad), numpy arrays in metres.

    Returns a dict: ``o1``, ``o2`` (centres), ``gear1``, ``gear2`` (closed outlines),
    ``chambers1``/``chambers2`` ((z, P, 2) closed polygons; item i - 1 is chamber V_j,i: the
    tooth space inside the tip circle), ``throat_c``/``throat_b`` ((2, 2) end points of the
    reference chambers' throats on the contact and backlash sides), their lengths, ``r_a``,
    ``centre_distance`` and ``active`` (l_min + transition: throats shorter than this bound
    the chambers).
    """
    s = geometry.setup
    cd = geometry.tables.nominal if centre_distance is None else centre_distance
    out = _pair_arrays(s, jnp.asarray(phi, dtype=float), jnp.asarray(cd, dtype=float))
    out = {k: np.asarray(v) for k, v in out.items()}
    for k in ("throat_c_length", "throat_b_length"):
        out[k] = float(out[k])
    out["r_a"] = float(s.r_a)
    out["centre_distance"] = float(cd)
    out["active"] = float(s.l_min + s.transition)
    return out


def tip_gaps(geometry, phi, offsets=None) -> dict[str, np.ndarray]:
    """Tip gap of tooth 0 of each gear over shaft angles ``phi``: the part of the tip land under
    the housing wall (``tip_length_1/2``, m) and the mean gap height there (``tip_height_1/2``,
    m), for gear centres at ``offsets`` from their bore centres (concentric by default)."""
    offs = (jnp.zeros(2), jnp.zeros(2)) if offsets is None else tuple(map(jnp.asarray, offsets))
    out = _tip_arrays(
        geometry.setup, geometry.bores, jnp.asarray(phi, dtype=float), geometry.tables.nominal, offs
    )
    return {k: np.asarray(v) for k, v in out.items()}


@eqx.filter_jit
def _tip_arrays(setup, bores, phi, centre_distance, offsets):
    from ..geometry import gaps
    from ..geometry import gearpair as gp

    s = setup
    z = s.teeth
    gap1 = gp.backlash_takeup(s.gears, centre_distance)
    half = s.tip_half_angle
    out = {}
    axes = (gp.gear1_axis(0, phi, gap1, z), gp.gear2_axis(0, phi, z))
    for g, (bore, axis) in enumerate(zip(bores, axes, strict=True), 1):
        # The floor fraction (last argument) only scales the flow factors, not drawn here.
        tg = gaps.tip_gap(
            bore, offsets[g - 1], axis - half, axis + half, s.r_a, s.width, s.closed_below, 0.2
        )
        out[f"tip_length_{g}"] = tg.length
        out[f"tip_height_{g}"] = tg.height
    return out


# --- the gear pair ----------------------------------------------------------------------------


def draw_gear_pair(
    ax, geometry, phi=0.0, *, centre_distance=None, zoom: bool = False, legend: bool = True
):
    """Draw the gear pair at shaft angle ``phi`` (rad) on a matplotlib Axes, in mm.

    ``zoom`` frames the mesh (the lens between the tip circles and the grooves) instead of the
    whole pair. Returns the outlines of :func:`pair_outlines` (in metres).
    """
    from matplotlib.patches import Polygon, Rectangle

    d = pair_outlines(geometry, phi, centre_distance)
    s = geometry.setup
    k = 1.0 / u.MM
    cd = d["centre_distance"] * k
    r_a = d["r_a"] * k
    level = 0.5 * cd

    # Chambers: each gear's spaces on its own side of the bisector (the Voronoi split).
    for g, polys in enumerate((d["chambers1"], d["chambers2"])):
        for i, poly in enumerate(polys):  # (z, P, 2)
            part = clip_below(poly * k, level, below=(g == 0))
            if len(part) < 3:
                continue
            colour = _REFERENCE[g] if i == 0 else _CHAMBER[g]
            ax.add_patch(Polygon(part, closed=True, facecolor=colour, edgecolor="none", zorder=1))

    # Relief-groove footprints: beyond their edge toward the port, in their band about I/2.
    x_far = 1.15 * (r_a + (_largest_radius(geometry.bores[0]) - float(s.r_a)) * k)
    grooves = (
        (float(s.groove_delivery) * k, float(s.groove_widths[0]) * k, +1.0),
        (float(s.groove_suction) * k, float(s.groove_widths[1]) * k, -1.0),
    )
    for dist, width, sign in grooves:
        if width <= 0.0:
            continue
        x0, x1 = sorted((sign * dist, sign * x_far))
        ax.add_patch(
            Rectangle(
                (x0, level - 0.5 * width),
                x1 - x0,
                width,
                facecolor=_GROOVE,
                edgecolor=_GROOVE,
                alpha=0.25,
                hatch="//",
                zorder=2,
            )
        )

    for key in ("gear1", "gear2"):
        ax.add_patch(
            Polygon(
                d[key] * k,
                closed=True,
                facecolor=_GEAR_FACE,
                edgecolor=_GEAR_EDGE,
                lw=0.8,
                zorder=3,
            )
        )
    for centre in (d["o1"], d["o2"]):
        ax.plot(*(centre * k), marker="+", color=_GEAR_EDGE, ms=8, zorder=4)

    # Housing bores (gear centres on their bore centres: no micromotion).
    for bore, centre in zip(geometry.bores, (d["o1"], d["o2"]), strict=True):
        t = np.linspace(float(bore.wall_start), float(bore.wall_end), 96)
        r = np.asarray(bore.radius(jnp.asarray(t)))[:, None]
        wall = centre * k + r * k * np.stack([np.cos(t), np.sin(t)], axis=1)
        ax.plot(wall[:, 0], wall[:, 1], color=_BORE, lw=2.0, zorder=4)

    ax.axhline(level, color="0.4", lw=0.6, ls="--", zorder=4)
    for key in ("throat_c", "throat_b"):
        if d[f"{key}_length"] < d["active"]:
            seg = d[key] * k
            ax.plot(seg[:, 0], seg[:, 1], color=_THROAT, lw=1.6, marker=".", ms=3, zorder=5)

    ax.set_aspect("equal")
    if zoom:
        half_x = 0.8 * r_a
        half_y = 0.45 * r_a
        ax.set_xlim(-half_x, half_x)
        ax.set_ylim(level - half_y, level + half_y)
    else:
        r_out = 1.12 * _largest_radius(geometry.bores[0]) * k
        ax.set_xlim(-r_out, r_out)
        ax.set_ylim(-r_out, cd + r_out)
        ax.text(0.98 * r_out, level, "delivery", ha="right", va="bottom", fontsize=8)
        ax.text(-0.98 * r_out, level, "suction", ha="left", va="bottom", fontsize=8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title(f"phi = {float(phi) / u.DEG:.2f} deg", fontsize=9)
    if legend:
        ax.legend(
            handles=legend_handles(),
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            fontsize=7,
            frameon=False,
        )
    return d


def legend_handles() -> list:
    """Legend entries of :func:`draw_gear_pair`."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    return [
        Patch(facecolor=_REFERENCE[0], label="V1,1"),
        Patch(facecolor=_REFERENCE[1], label="V2,1"),
        Patch(facecolor=_CHAMBER[0], label="gear 1 chambers"),
        Patch(facecolor=_CHAMBER[1], label="gear 2 chambers"),
        Patch(facecolor=_GROOVE, alpha=0.25, hatch="//", label="relief grooves"),
        Line2D([], [], color=_BORE, lw=2.0, label="housing bores"),
        Line2D([], [], color=_THROAT, lw=1.6, label="throats (A_c, flank gap)"),
    ]


def gear_pair_figure(geometry, path, *, phi=0.0, zoom: bool = False, title: str = "") -> Path:
    """One view of the gear pair at shaft angle ``phi`` (rad), saved to ``path``."""
    fig = new_figure((8.5, 9.0) if not zoom else (10.0, 5.0))
    ax = fig.add_subplot()
    draw_gear_pair(ax, geometry, phi, zoom=zoom)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def mesh_angles_figure(geometry, path, *, angles=None, title: str = "") -> Path:
    """The mesh at several shaft angles (rad; default six over one tooth pitch), saved to
    ``path``."""
    z = geometry.teeth
    if angles is None:
        angles = np.arange(6) * (2.0 * np.pi / z) / 6.0
    angles = list(np.atleast_1d(np.asarray(angles, dtype=float)))
    cols = 3 if len(angles) > 4 else 2
    rows = -(-len(angles) // cols)
    fig = new_figure((4.6 * cols, 3.0 * rows + 1.0))
    for i, phi in enumerate(angles):
        ax = fig.add_subplot(rows, cols, i + 1)
        draw_gear_pair(ax, geometry, phi, zoom=True, legend=False)
    fig.legend(handles=legend_handles(), loc="outside lower center", ncols=4, fontsize=7)
    fig.suptitle(title or "mesh over one tooth pitch (backlash taken up, nominal centres)")
    return save_figure(fig, path)


# --- curves against the shaft angle ------------------------------------------------------------


def _periodic_roll(x, teeth, k=1):
    """x(phi + k 2 pi / z) on a uniform periodic grid whose length is a multiple of z."""
    n = len(x)
    if n % teeth:
        raise ValueError(f"{n} angles: not a multiple of z = {teeth}, cannot shift by a pitch")
    return np.roll(x, -k * (n // teeth))


def volumes_figure(phi, v1, v2, path, *, teeth: int, flow=None, title: str = "") -> Path:
    """V1(phi), V2(phi) (m^3) on a uniform periodic grid ``phi`` (rad, length a multiple of z),
    the trapped pair V1(phi) + V2(phi + 2 pi/z), the sum of all 2z chambers minus its mean, and
    optionally the kinematic flow ``flow = (phi_q, q)`` (m^3/rad). Saved to ``path``."""
    phi = np.asarray(phi)
    v1 = np.asarray(v1)
    v2 = np.asarray(v2)
    pair = v1 + _periodic_roll(v2, teeth)
    total = sum(_periodic_roll(v1, teeth, i) + _periodic_roll(v2, teeth, i) for i in range(teeth))
    k = 1.0 / u.MM**3
    panels = 3 if flow is None else 4
    fig = new_figure((8.0, 2.4 * panels + 0.5))
    axes = fig.subplots(panels, 1, sharex=True)
    deg = _deg(phi)
    axes[0].plot(deg, v1 * k, label="V1 (gear 1, reference chamber)")
    axes[0].plot(deg, v2 * k, label="V2 (gear 2, reference chamber)")
    axes[0].set_ylabel("volume [mm^3]")
    axes[1].plot(deg, pair * k, color="C2", label="V1(phi) + V2(phi + 2pi/z): trapped pair")
    axes[1].axhline(pair.min() * k, color="0.5", lw=0.6, ls=":")
    axes[1].set_ylabel("pair [mm^3]")
    axes[2].plot(deg, (total - total.mean()) * k, color="C3")
    axes[2].set_ylabel("sum - mean [mm^3]")
    axes[2].set_title(
        f"all 2z chambers: {total.mean() * k:.6g} mm^3, constant "
        f"(spread {np.ptp(total) / total.mean():.1e})",
        fontsize=8,
    )
    if flow is not None:
        phi_q, q = (np.asarray(a) for a in flow)
        rev = 2.0 * np.pi / u.CC
        axes[3].plot(_deg(phi_q), q * rev, color="C4")
        axes[3].axhline(q.mean() * rev, color="0.5", lw=0.6, ls=":")
        axes[3].set_ylabel("kinematic flow\n[cm^3/rev]")
        delta = (q.max() - q.min()) / q.mean()
        axes[3].set_title(
            f"mean {q.mean() * rev:.4g} cm^3/rev, irregularity {delta:.4f}", fontsize=8
        )
    _finish_angle_axes(fig, axes, deg, title or "chamber volumes")
    return save_figure(fig, path)


def openings_figure(phi, columns: Mapping[str, np.ndarray], path, *, title: str = "") -> Path:
    """Radial openings ``radial_{d,s}_{1,2}`` (m^2) and relief-groove overlaps
    ``groove_{d,s}_{1,2}`` (m^2, before the groove's cross-section limits them) against the
    shaft angle ``phi`` (rad). Saved to ``path``."""
    deg = _deg(phi)
    k = 1.0 / u.MM**2
    fig = new_figure((8.0, 6.0))
    axes = fig.subplots(2, 1, sharex=True)
    port = {"d": "delivery", "s": "suction"}
    for g in (1, 2):
        for p, name in port.items():
            ls = "-" if g == 1 else "--"
            colour = "C3" if p == "d" else "C0"
            if f"radial_{p}_{g}" in columns:
                axes[0].plot(
                    deg,
                    np.asarray(columns[f"radial_{p}_{g}"]) * k,
                    ls=ls,
                    color=colour,
                    label=f"gear {g}, {name}",
                )
            if f"groove_{p}_{g}" in columns:
                axes[1].plot(
                    deg,
                    np.asarray(columns[f"groove_{p}_{g}"]) * k,
                    ls=ls,
                    color=colour,
                    label=f"gear {g}, {name} groove",
                )
    axes[0].set_ylabel("radial opening [mm^2]")
    axes[0].set_title("reference chambers to the ports (mouth arc x width)", fontsize=8)
    axes[1].set_ylabel("groove overlap [mm^2]")
    axes[1].set_title("overlap of the chamber cell with the groove footprint (raw)", fontsize=8)
    _finish_angle_axes(fig, axes, deg, title or "openings")
    return save_figure(fig, path)


def _where_active(columns, side, values) -> np.ndarray:
    """``values`` where throat ``side`` (c or b) matters (a passage or a chamber boundary), NaN
    elsewhere: far from the mesh the tables hold a stand-in (a 1 m throat)."""
    values = np.asarray(values, dtype=float)
    conn = columns.get(f"conn_{side}")
    weight = columns.get(f"weight_{side}")
    if conn is None or weight is None:
        return values
    active = (np.asarray(conn) > 1e-9) | (np.asarray(weight) > 1e-9)
    return np.where(active, values, np.nan)


def gaps_figure(
    phi, columns: Mapping[str, np.ndarray], path, *, tip: Mapping | None = None, title: str = ""
) -> Path:
    """Throats ``throat_c`` (contact side, A_c) and ``throat_b`` (flank gap), their weights
    ``conn_*``/``weight_*``, the flank curvature radius ``flank_radius`` (all m or 1) against the
    shaft angle ``phi`` (rad), and optionally the tip gaps of :func:`tip_gaps` (on ``phi``).
    Saved to ``path``."""
    deg = _deg(phi)
    k = 1.0 / u.MM
    panels = 3 if tip is None else 4
    fig = new_figure((8.0, 2.4 * panels + 0.5))
    axes = fig.subplots(panels, 1, sharex=True)
    floor = 1e-6  # mm: a closed throat shows at the bottom of the log axis
    for name, label, colour in (
        ("throat_c", "throat c: contact side (A_c / width)", "C3"),
        ("throat_b", "throat b: flank gap h_flank", "C0"),
    ):
        if name in columns:
            side = name[-1]
            axes[0].semilogy(
                deg,
                np.maximum(_where_active(columns, side, columns[name]) * k, floor),
                color=colour,
                label=label,
            )
    axes[0].set_ylabel("throat [mm]")
    axes[0].set_title("where they act (passage or chamber boundary)", fontsize=8)
    for name, ls, colour in (
        ("conn_c", "-", "C3"),
        ("conn_b", "-", "C0"),
        ("weight_c", ":", "C3"),
        ("weight_b", ":", "C0"),
    ):
        if name in columns:
            axes[1].plot(deg, np.asarray(columns[name]), ls=ls, color=colour, label=name)
    axes[1].set_ylabel("weight [-]")
    axes[1].set_title("conn: throat is a passage; weight: throat bounds the chambers", fontsize=8)
    if "flank_radius" in columns:
        r_eq = _where_active(columns, "b", columns["flank_radius"])
        axes[2].plot(deg, r_eq * k, color="C2")
    axes[2].set_ylabel("flank R_eq [mm]")
    axes[2].set_title("curvature radius of the flank gap (Formulation 1)", fontsize=8)
    if tip is not None:
        for g, ls in ((1, "-"), (2, "--")):
            axes[3].plot(
                deg,
                np.asarray(tip[f"tip_length_{g}"]) * k,
                ls=ls,
                color="C5",
                label=f"gear {g} tooth 0: covered tip land [mm]",
            )
        covered = np.asarray(tip["tip_length_1"]) > 0.0
        height = np.where(covered, np.asarray(tip["tip_height_1"]) / u.UM, np.nan)
        twin = axes[3].twinx()
        twin.plot(deg, height, color="C7", lw=0.8)
        twin.ticklabel_format(axis="y", useOffset=False)
        if np.any(covered):
            h_mid = float(np.nanmedian(height))
            twin.set_ylim(0.0, 2.0 * max(h_mid, 1e-3))
        twin.set_ylabel("gear 1 gap height [um]", color="C7")
        axes[3].set_ylabel("tip gap [mm]")
        axes[3].set_title("tip gaps, gears concentric in their bores", fontsize=8)
    _finish_angle_axes(fig, axes, deg, title or "gaps")
    return save_figure(fig, path)


def _finish_angle_axes(fig, axes, deg, title: str) -> None:
    """Grids and legends of panels stacked over one revolution from ``deg[0]``, the angle
    labelled once below them, and the title."""
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("shaft angle phi [deg]")
    axes[-1].set_xlim(deg[0], deg[0] + 360.0)
    fig.suptitle(title)


# --- everything for one pump ---------------------------------------------------------------------


def geometry_figures(
    geometry, out_dir, *, name: str = "", samples_per_step: int = 4, angles=None
) -> list[Path]:
    """Draw every figure of :data:`FIGURES` for ``geometry`` into the folder ``out_dir``
    (which must exist). The curves are read from the tables through their spline at
    ``samples_per_step`` points per table step. Returns the saved paths, in order."""
    from ..geometry import kinematics

    out = Path(out_dir)
    t = geometry.tables
    n = t.points * int(samples_per_step)
    phi = np.arange(n) * (2.0 * np.pi / n)
    cols = table_columns(geometry, phi)
    tag = f"{name}: " if name else ""
    q = np.asarray(kinematics.kinematic_flow(t))
    return [
        gear_pair_figure(geometry, out / FIGURES[0], title=f"{tag}gear pair at phi = 0"),
        mesh_angles_figure(
            geometry, out / FIGURES[1], angles=angles, title=f"{tag}mesh over one tooth pitch"
        ),
        volumes_figure(
            phi,
            cols["volume_1"],
            cols["volume_2"],
            out / FIGURES[2],
            teeth=geometry.teeth,
            flow=(kinematics.grid(t), q),
            title=f"{tag}chamber volumes",
        ),
        openings_figure(phi, cols, out / FIGURES[3], title=f"{tag}openings"),
        gaps_figure(phi, cols, out / FIGURES[4], tip=tip_gaps(geometry, phi), title=f"{tag}gaps"),
    ]
