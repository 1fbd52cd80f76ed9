"""Chamber volumes, openings and pressure surfaces of the reference chambers at one (phi, I).

How the fluid between the gears is divided (our construction; the thesis's case logic with
l_min, §2.2.6, made continuous and exactly conservative):

1. Each gear owns the fluid inside its tip circle that is nearer to its own centre: the two
   cells of a pair are split by the perpendicular bisector of O1 O2 (a Voronoi split). A cell
   of gear j is the part of that region in the angular sector of one tooth space (between two
   tooth axes), minus both gears' solids. Every point inside either tip circle then belongs to
   exactly one cell, so the cells' total volume is constant: the pump's variable volumes sum
   to a constant, and the delivery and suction volumes (outside both tip circles) are constant.
2. The pockets that physically form in the mesh are bounded by *throats*, the shortest segments
   between adjacent teeth of the two gears, not by the bisector. The region between a throat and
   the bisector, bounded by the two flanks (a *sliver*), is handed from one cell to the other, so
   that a contact point or a flank gap seals where it physically is. The hand-over is weighted by
   ``w``, 1 for throats shorter than l_min (0.9 mm in the thesis) and 0 for throats longer than
   l_min + transition, smoothly in between; transfers are zero-sum, so conservation is exact.
3. Openings: the radial opening of a chamber to a port is the arc of its tip circle between its
   two tips that faces the port window (between the end of the housing wall and the corner where
   the two tip circles meet); the chamber-chamber openings are the throats (A_c on the contact
   side, the flank gap on the backlash side); the relief-groove opening is the overlap of the
   cell with the groove's footprint (the half-plane beyond its edge), limited by the groove's
   cross-section. The groove overlap is computed on the Voronoi cell (slivers not subtracted).
4. Pressure surfaces: the load of a uniform pressure on an outline portion depends only on its
   end points (force b (dy, -dx) along the outline with the solid on its right, torque
   -b (r_end^2 - r_start^2) / 2 about the gear centre), so each pressure class is tabulated from
   the points where the wetting changes: throats, bisector crossings, tip corners, window edges.

All lengths in metres; areas of cells are per unit width and multiplied by the gear width here.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..pump import involute
from ..pump.model import Pump
from . import gearpair as gp
from . import smooth
from .polar import fan_areas, polyline_edges
from .rack import ToothProfile, tooth_profile

Array = jax.Array

# Classes of pressure that load a chamber's outline (see ``loads``): the chamber itself, the two
# chambers of the other gear across its throats, the two half tip lands under the housing, and the
# delivery and suction volumes.
LOAD_CLASSES = ("own", "partner_l", "partner_r", "tip_l", "tip_r", "delivery", "suction")

ANGLE_SMOOTH = 1e-3  # rad: width of the smoothed max/min in arc overlaps (~0.06 deg)


class MeshSetup(eqx.Module):
    """Everything about the pump that the mesh geometry needs, in the tooth frame and SI."""

    profile: ToothProfile
    ccw: gp.HalfOutline
    cw: gp.HalfOutline
    teeth: int = eqx.field(static=True)
    width: Array
    r_a: Array
    r_base: Array
    tip_half_angle: Array
    delivery_wall_end: Array
    suction_wall_end: Array
    groove_delivery: Array
    groove_suction: Array
    groove_widths: tuple
    l_min: Array
    transition: Array
    closed_below: Array
    gears: object
    box: Array
    solid: Array


def mesh_setup(pump: Pump, *, throw: bool = True) -> MeshSetup:
    """The profile and half outlines the mesh tables are cut from. ``throw`` as in
    :func:`gpjax_pump.geometry.rack.tooth_profile` (with False, ``setup.profile.valid`` carries
    the check)."""
    profile = tooth_profile(pump.gears, pump.tool, pump.numerics.profile_points, throw=throw)
    ccw, cw = gp.half_outlines(profile)
    r_a = profile.r_a
    h = 2.5 * r_a
    box = jnp.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    # The other gear's teeth as seen by a cell: its root arcs can never enter this gear's tip
    # circle (the root clearance I - r_a - r_root is positive), so they are dropped and each
    # tooth is joined to the next by a chord inside the root circle, which lies outside our tip
    # circle too. The intersection with the cell is unchanged and a third of the edges go.
    n = profile.n
    solid = profile.points[n - 1 : 6 * n + 1]
    return MeshSetup(
        profile=profile,
        solid=solid,
        ccw=ccw,
        cw=cw,
        teeth=pump.gears.teeth,
        width=pump.gears.width,
        r_a=r_a,
        r_base=profile.r_base,
        tip_half_angle=profile.tip_half_angle,
        delivery_wall_end=pump.housing.delivery_wall_end,
        suction_wall_end=pump.housing.suction_wall_end,
        groove_delivery=pump.grooves.delivery.distance,
        groove_suction=pump.grooves.suction.distance,
        groove_widths=(pump.grooves.delivery.width, pump.grooves.suction.width),
        l_min=pump.chambers.l_min,
        transition=pump.chambers.transition,
        closed_below=pump.leakage.tip.closed_below,
        gears=pump.gears,
        box=box,
    )


class MeshSample(eqx.Module):
    """Mesh quantities of the reference chambers V_1,1 and V_2,1 at one (phi, I).

    Volumes in m^3, areas in m^2, lengths in m; ``loads_1``/``loads_2`` are (7, 3): per load
    class, the force (x, y) in N and the torque about the gear's centre in N m, per pascal.
    """

    volume_1: Array
    volume_2: Array
    voronoi_1: Array
    voronoi_2: Array
    radial_d_1: Array
    radial_s_1: Array
    radial_d_2: Array
    radial_s_2: Array
    arc_d_1: Array
    arc_s_1: Array
    arc_d_2: Array
    arc_s_2: Array
    groove_d_1: Array
    groove_s_1: Array
    groove_d_2: Array
    groove_s_2: Array
    throat_c: Array
    throat_b: Array
    conn_c: Array
    conn_b: Array
    weight_c: Array
    weight_b: Array
    sliver_c: Array
    sliver_b: Array
    flank_radius: Array
    loads_1: Array
    loads_2: Array


def _smax(x, y, e=ANGLE_SMOOTH):
    return smooth.smax(x, y, e)


def _smin(x, y, e=ANGLE_SMOOTH):
    return smooth.smin(x, y, e)


def _splus(x, e=ANGLE_SMOOTH):
    return smooth.relu(x, e)


def _wrap(a):
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))


def arc_overlap(a0, a1, w0, w1):
    """Smoothed overlap [lo, hi] of angular intervals [a0, a1] and [w0, w1] (a0 < a1, w0 < w1).

    The arc is moved by whole turns next to the window's middle first. Returns (lo, hi, length).
    """
    mid = 0.5 * (w0 + w1)
    shift = _wrap(0.5 * (a0 + a1) - mid) - (0.5 * (a0 + a1) - mid)
    b0, b1 = a0 + shift, a1 + shift
    lo = _smax(b0, w0)
    hi = _smin(b1, w1)
    length = _splus(hi - lo)
    hi = lo + length
    return lo, hi, length


def _arc_load(radius, u, v, width):
    """Force of a unit pressure on the arc from angle u to v (traversed with the solid on its
    right, i.e. clockwise about the centre: u > v), and its torque (zero on a centred arc)."""
    ax, ay = radius * jnp.cos(u), radius * jnp.sin(u)
    bx, by = radius * jnp.cos(v), radius * jnp.sin(v)
    return jnp.stack([width * (by - ay), -width * (bx - ax), 0.0 * ax])


def _path_load(a, b, width):
    """Load of a unit pressure on an outline portion from a to b (solid on the right)."""
    return jnp.stack(
        [width * (b[1] - a[1]), -width * (b[0] - a[0]), -0.5 * width * (b @ b - a @ a)]
    )


def windows(s: MeshSetup, level, gear: int):
    """Angular windows about a gear's centre: delivery, suction, lens and wall (a partition)."""
    x_c = jnp.sqrt(jnp.maximum(s.r_a**2 - level**2, 0.0))
    g_c = jnp.arctan2(level, x_c)  # the tip circles' corner on the delivery side, from +x
    d = (0.5 * jnp.pi - s.delivery_wall_end, g_c)
    su = (jnp.pi - g_c, 0.5 * jnp.pi + s.suction_wall_end)
    lens = (g_c, jnp.pi - g_c)
    wall = (0.5 * jnp.pi + s.suction_wall_end, 2.5 * jnp.pi - s.delivery_wall_end)
    if gear == 1:
        return {"delivery": d, "suction": su, "lens": lens, "wall": wall}
    flip = lambda w: (-w[1], -w[0])  # noqa: E731  (gear 2 mirrors gear 1 across the bisector)
    return {
        k: flip(v) for k, v in {"delivery": d, "suction": su, "lens": lens, "wall": wall}.items()
    }


def _cell(s: MeshSetup, own_outline, other_polygon, ref, level_line, grooves, bands):
    """Fluid area of a Voronoi cell and of its parts inside the two relief-groove footprints.

    ``own_outline`` spans the sector clockwise; ``other_polygon`` is closed and clockwise (or
    None away from the mesh); all relative to the cell's gear centre. Returns
    (cell, inside the delivery groove, inside the suction groove).

    A groove's footprint is beyond its edge (x >= d toward its port) and inside its band around
    the pitch point, whose edge on this gear's side is ``bands[k]``; its overlap with the cell is
    found by inclusion-exclusion over the complements, which contain the gear centre as the
    polar primitive requires.
    """
    half = jnp.pi / s.teeth
    polylines = [(s.box, True), (own_outline, False)]
    if other_polygon is not None:
        polylines.append((other_polygon, True))
    parts = [polyline_edges(p, closed=c) for p, c in polylines]
    a = jnp.concatenate([p[0] for p in parts])
    b = jnp.concatenate([p[1] for p in parts])

    def lines(regions):
        ln = jnp.stack([jnp.stack([jnp.asarray(x[0], dtype=float) for x in r]) for r in regions])
        ld = jnp.stack([jnp.stack([jnp.asarray(x[1], dtype=float) for x in r]) for r in regions])
        return ln, ld

    cell = fan_areas(a, b, -half, half, s.r_a, *lines([[level_line]]), ref=ref)[0]
    if grooves is None:
        return cell, 0.0 * cell, 0.0 * cell
    # The groove openings are orifice areas, not volumes: every third vertex is plenty, and
    # conservation does not depend on them. Open outlines keep their end points on the sector.
    sub_a, sub_b = [], []
    for p, closed in polylines:
        keep = np.unique(np.r_[0 : len(p) : 3 if len(p) > 8 else 1, len(p) - 1])  # keep the box
        pa, pb = polyline_edges(p[keep], closed=closed)
        sub_a.append(pa)
        sub_b.append(pb)
    sa, sb = jnp.concatenate(sub_a), jnp.concatenate(sub_b)
    # A band's complement lies inside the bisector's half-plane (both are parallel to the
    # bisector), so the bisector drops out of the regions that carry a band.
    one = fan_areas(
        sa, sb, -half, half, s.r_a, *lines([[level_line]] + [[bd] for bd in bands]), ref=ref
    )
    two = fan_areas(
        sa,
        sb,
        -half,
        half,
        s.r_a,
        *lines(
            [
                [level_line, grooves[0]],
                [grooves[0], bands[0]],
                [level_line, grooves[1]],
                [grooves[1], bands[1]],
            ]
        ),
        ref=ref,
    )
    in_d = one[0] - one[1] - two[0] + two[1]
    in_s = one[0] - one[2] - two[2] + two[3]
    return cell, in_d, in_s


def _connects(length, l_end):
    """Whether a throat is a passage between the pair's two chambers (1) or not (0).

    Near the mesh the shortest segment between adjacent teeth of the two gears is the narrowest
    section of the passage between their chambers. Far from the mesh the same two teeth face
    away from each other and the segment runs through solids; by then both chambers open to a
    port or lie under the housing. The passage fades out between l_end and 1.25 l_end, l_end
    being where the throat stops bounding the chambers.
    """
    return smooth.smoothstep((1.125 * l_end - length) / (0.125 * l_end))


def _far_pair(corner) -> gp.PairSample:
    """Stand-in for a flank pair far from the mesh: no throat role, wetted as the own chamber."""
    c = jnp.asarray(float(corner))
    th = gp.Throat(length=jnp.asarray(1.0), t_x=c, t_y=c, p=jnp.zeros(2), q=jnp.zeros(2))
    return gp.PairSample(
        throat=th, sliver=jnp.asarray(0.0), weight=jnp.asarray(0.0), t_bis_x=c, t_bis_y=c
    )


def sample(s: MeshSetup, phi, centre_distance, mesh: bool = True) -> MeshSample:
    """All mesh quantities of the reference chambers at shaft angle phi and centre distance I.

    With ``mesh=False`` the other gear and the grooves are ignored: valid only where the
    reference chambers are plain tooth spaces, away from the mesh (the table builder decides).
    """
    z = s.teeth
    alpha = 2.0 * jnp.pi / z
    level = 0.5 * centre_distance
    gap1 = gp.backlash_takeup(s.gears, centre_distance)
    o1 = jnp.zeros(2)
    o2 = jnp.array([0.0, 1.0]) * centre_distance
    ax1 = lambda k: gp.gear1_axis(k, phi, gap1, z)  # noqa: E731
    ax2 = lambda j: gp.gear2_axis(j, phi, z)  # noqa: E731

    def placed(h: gp.HalfOutline, ang, centre):
        return gp.place(h.points, ang, centre), gp.rotate(h.curvature, ang - 0.5 * jnp.pi)

    L_cw, kL = placed(s.cw, ax1(0), o1)  # gear 1 tooth L: cw half faces V_1,1
    R_ccw, kR = placed(s.ccw, ax1(-1), o1)  # gear 1 tooth R: ccw half faces V_1,1
    R_cw, kRc = placed(s.cw, ax1(-1), o1)  # ... and its cw half faces V_1,2
    T_ccw, kT = placed(s.ccw, ax2(0), o2)  # gear 2 tooth T: ccw half faces R (V_2,1 side)
    T_cw, kTc = placed(s.cw, ax2(0), o2)  # ... cw half faces L (V_2,0 side)
    Tp_cw, kTp = placed(s.cw, ax2(1), o2)  # gear 2 tooth T': cw half faces V_2,1

    if mesh:
        common = (level, s.l_min, s.transition, o1, o2, s.r_a)
        pc = gp.pair_sample(R_ccw, kR, T_ccw, kT, common[0], +1.0, *common[1:])
        pb = gp.pair_sample(L_cw, kL, T_cw, kTc, common[0], -1.0, *common[1:])
        pb2 = gp.pair_sample(R_cw, kRc, Tp_cw, kTp, common[0], -1.0, *common[1:])
        conn_c = _connects(pc.throat.length, s.l_min + s.transition)
        conn_b = _connects(pb.throat.length, s.l_min + s.transition)
    else:
        pc = pb = pb2 = _far_pair(s.cw.corner)
        conn_c = conn_b = jnp.asarray(0.0)

    width = s.width
    grooves = ((0.0, s.groove_delivery), (jnp.pi, s.groove_suction)) if mesh else None

    # --- gear 1 cell: sector between the axes of R and L, relative to O1 ------------------
    space1 = jnp.concatenate([L_cw[::-1], R_ccw[1:]])
    g2_poly = None
    if mesh:
        g2_poly = jnp.concatenate(
            [gp.teeth_polyline(s.solid, [ax2(1), ax2(0), ax2(-1)], o2), o2[None]]
        )
    # Complements of the groove bands on each gear's side: {y < I/2 - w/2} about O1 and
    # {y > I/2 + w/2} about O2.
    bands1 = [(0.5 * jnp.pi, level - 0.5 * w) for w in s.groove_widths]
    bands2 = [(-0.5 * jnp.pi, level - 0.5 * w) for w in s.groove_widths]
    cell1, gd1, gs1 = _cell(
        s, space1, g2_poly, ax1(0) - 0.5 * alpha, (0.5 * jnp.pi, level), grooves, bands1
    )
    # --- gear 2 cell: sector between the axes of T and T', relative to O2 -------------------
    space2 = jnp.concatenate([Tp_cw[::-1], T_ccw[1:]]) - o2
    g1_poly = None
    if mesh:
        g1_poly = (
            jnp.concatenate([gp.teeth_polyline(s.solid, [ax1(0), ax1(-1), ax1(-2)], o1), o1[None]])
            - o2
        )
    cell2, gd2, gs2 = _cell(
        s, space2, g1_poly, ax2(0) + 0.5 * alpha, (-0.5 * jnp.pi, level), grooves, bands2
    )

    t1 = pc.weight * pc.sliver + pb.weight * pb.sliver
    t2 = pc.weight * pc.sliver + pb2.weight * pb2.sliver
    volume_1 = width * (cell1 - t1)
    volume_2 = width * (cell2 + t2)

    # --- radial openings: the mouth arc facing a port window --------------------------------
    w1 = windows(s, level, 1)
    w2 = windows(s, level, 2)
    mouth1 = (ax1(-1) + s.tip_half_angle, ax1(0) - s.tip_half_angle)
    mouth2 = (ax2(0) + s.tip_half_angle, ax2(1) - s.tip_half_angle)
    arc_d1 = s.r_a * arc_overlap(*mouth1, *w1["delivery"])[2]
    arc_s1 = s.r_a * arc_overlap(*mouth1, *w1["suction"])[2]
    arc_d2 = s.r_a * arc_overlap(*mouth2, *w2["delivery"])[2]
    arc_s2 = s.r_a * arc_overlap(*mouth2, *w2["suction"])[2]

    # --- flank gap curvature (Formulation 1, Eq. 89): involute radii at the throat ends ------
    rb2 = s.r_base**2
    r1sq = jnp.sum(pb.throat.p**2)
    r2sq = jnp.sum((pb.throat.q - o2) ** 2)
    rho1 = jnp.sqrt(jnp.maximum(r1sq - rb2, 1e-12))
    rho2 = jnp.sqrt(jnp.maximum(r2sq - rb2, 1e-12))
    flank_radius = rho1 * rho2 / (rho1 + rho2)

    loads_1 = _outline_loads(s, L_cw, R_ccw, pb, pc, "x", o1, w1, ax1(0), ax1(-1))
    loads_2 = _outline_loads(s, Tp_cw, T_ccw, pb2, pc, "y", o2, w2, ax2(1), ax2(0))

    return MeshSample(
        volume_1=volume_1,
        volume_2=volume_2,
        voronoi_1=width * cell1,
        voronoi_2=width * cell2,
        radial_d_1=width * arc_d1,
        radial_s_1=width * arc_s1,
        radial_d_2=width * arc_d2,
        radial_s_2=width * arc_s2,
        arc_d_1=arc_d1,
        arc_s_1=arc_s1,
        arc_d_2=arc_d2,
        arc_s_2=arc_s2,
        groove_d_1=gd1,
        groove_s_1=gs1,
        groove_d_2=gd2,
        groove_s_2=gs2,
        throat_c=pc.throat.length,
        throat_b=pb.throat.length,
        conn_c=conn_c,
        conn_b=conn_b,
        weight_c=pc.weight,
        weight_b=pb.weight,
        sliver_c=width * pc.sliver,
        sliver_b=width * pb.sliver,
        flank_radius=flank_radius,
        loads_1=loads_1,
        loads_2=loads_2,
    )


def _outline_loads(s: MeshSetup, left, right, pair_l, pair_r, side, centre, win, ax_l, ax_r):
    """Loads per unit pressure of each class on a reference chamber's outline.

    ``left``/``right`` are the two half outlines facing the chamber (root to tip axis) of its
    counter-clockwise (L) and clockwise (R) teeth; ``pair_l``/``pair_r`` their flank pairs;
    ``side`` says whether this gear is X ("x", gear 1) or Y ("y", gear 2) in the pairs.
    """
    corner = s.cw.corner
    width = s.width

    def split(pair: gp.PairSample):
        if side == "x":
            t_th, t_bis = pair.throat.t_x, pair.t_bis_x
        else:
            t_th, t_bis = pair.throat.t_y, pair.t_bis_y
        t = pair.weight * t_th + (1.0 - pair.weight) * t_bis
        return jnp.clip(t, 0.0, float(corner))

    sl = split(pair_l)
    sr = split(pair_r)
    pl_s = gp.at_param(left, sl) - centre
    pr_s = gp.at_param(right, sr) - centre
    pl_c = left[corner] - centre
    pr_c = right[corner] - centre
    own = _path_load(pl_s, pr_s, width)
    partner_l = _path_load(pl_c, pl_s, width)
    partner_r = _path_load(pr_s, pr_c, width)

    # Tip lands: L's half from its axis down to its corner, R's half from its corner to its axis.
    h = s.tip_half_angle
    lands = {"l": (ax_l - h, ax_l), "r": (ax_r, ax_r + h)}
    out = {k: jnp.zeros(3) for k in LOAD_CLASSES}
    out["own"] = own
    out["partner_l"] = partner_l
    out["partner_r"] = partner_r
    for key, (lo, hi) in lands.items():
        for wname, (w0, w1) in win.items():
            a, b, _ = arc_overlap(lo, hi, w0, w1)
            load = _arc_load(s.r_a, b, a, width)
            cls = {
                "wall": "tip_" + key,
                "delivery": "delivery",
                "suction": "suction",
                "lens": "partner_" + key,
            }[wname]
            out[cls] = out[cls] + load
    return jnp.stack([out[k] for k in LOAD_CLASSES])


def displacement_closed_form(pump: Pump):
    g = pump.gears
    r_a = involute.tip_radius(g.module, g.teeth, g.profile_shift, pump.tool.dedendum_coeff)
    return involute.displacement_closed_form(
        g.centre_distance, g.module, g.teeth, g.pressure_angle, r_a, g.width
    )
