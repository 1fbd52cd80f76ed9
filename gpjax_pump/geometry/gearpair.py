"""The two gears in mesh at shaft angle phi (thesis §2.2.5, Eq. 57-66), and their throats.

Frame: the *aligned* frame of the pair, with the driving gear's centre O1 at the origin and the
driven gear's centre O2 at (0, I) on the +y axis, I the effective centre distance. Delivery is on
+x, suction on -x. Gear 1 turns counter-clockwise by phi, gear 2 clockwise by phi. Micromotion
(the bushing gap and the bearing eccentricities) moves O2 relative to O1; the mesh depends only
on their distance I (the thesis's I_wm, Eq. 63) once the frame is turned onto the actual line of
centres (Eq. 64), so mesh quantities are tabulated over (phi, I). The frame's rotation phi_gap2
(of order 1e-3 rad) is neglected in the phase.

Reference configuration (phi = 0, thesis Fig. 19): a tooth of gear 1 points along +y at O2 and a
space of gear 2 points along -y at O1. The backlash is then taken up (Eq. 60) by turning gear 1
counter-clockwise by phi_gap1 = g_n(I) / (2 r_b), with g_n the normal backlash *at the effective
centre distance I*: the driving torque keeps the driving flanks in contact whatever the
micromotion (the thesis evaluates g_n at the nominal distance; we keep contact exact instead).

Teeth and chambers (indices follow the thesis, Eq. 67):

* gear 1, tooth k has its axis at pi/2 + k alpha + phi + phi_gap1 (alpha = 2 pi / z). The
  reference chamber V_1,1 is the space between tooth L = 0 and tooth R = -1; it is in the mesh
  at phi = 0 and reaches its minimum near phi = pi / z.
* gear 2, tooth j has its axis at -pi/2 + pi/z + j alpha - phi about O2. Tooth T = 0 sits in
  V_1,1. The reference chamber V_2,1 is the space between T and T' = 1, which holds gear 1's
  tooth R; it is V_1,1 delayed by half a pitch.
* chamber i is the reference chamber delayed by (i - 1) pitches.

Gear 1 drives with the flanks on its counter-clockwise side (its leading side in the mesh), so

* pair c = (R's ccw half, T's ccw half) is the contact side: its throat is the opening A_c
  between V_1,i and V_2,i (thesis Eq. 73), closed while the teeth touch;
* pair b = (L's cw half, T's cw half) is the backlash side: its throat is the flank gap
  h_flank between V_1,i and V_2,i-1 (thesis Eq. 88-92).

A *throat* is the shortest segment between the two half outlines of a pair. Chord sag of the
polylines (about 1 um for 24 points per involute) would bias the micrometre gaps, so distances
are measured to the polylines corrected to second order by the local curvature.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..pump import involute
from .rack import TIP, ToothProfile
from .smooth import smoothstep

Array = jax.Array


def rot(theta):
    c, s = jnp.cos(theta), jnp.sin(theta)
    return jnp.array([[c, -s], [s, c]])


def rotate(points, theta):
    """Rotate (N, 2) points counter-clockwise by theta about the origin."""
    return points @ rot(theta).T


class HalfOutline(eqx.Module):
    """One side of a tooth, from the middle of the space on the root circle to the tip axis.

    In the tooth frame (axis on +y). ``curvature`` is the per-edge second-derivative vector of the
    curve (d^2 r / ds^2) estimated inside each segment of the profile (zero across corners), used
    for the sag correction of throat distances. ``corner`` is the index of the tip corner (where
    the involute meets the tip land); ``labels`` are the profile segment labels.
    """

    points: Array
    curvature: Array
    corner: int = eqx.field(static=True)
    labels: tuple = eqx.field(static=True)


def _edge_curvature(points, edge_curve):
    """Second-derivative vectors per edge from discrete second differences within one curve.

    ``edge_curve`` labels each edge with the curve both its end points lie on; at a vertex where
    the curve changes (a junction, possibly a corner) no second difference is taken.
    """
    d = points[1:] - points[:-1]
    length = jnp.linalg.norm(d, axis=1)
    t = d / length[:, None]
    kv = (t[1:] - t[:-1]) / (0.5 * (length[1:] + length[:-1]))[:, None]
    same = edge_curve[1:] == edge_curve[:-1]
    kv = jnp.where(jnp.asarray(same)[:, None], kv, 0.0)
    zero = jnp.zeros((1, 2))
    k_left = jnp.concatenate([zero, kv])  # vertex at the start of each edge
    k_right = jnp.concatenate([kv, zero])  # vertex at the end of each edge
    n_left = jnp.concatenate([jnp.zeros(1), jnp.asarray(same, dtype=float)])
    n_right = jnp.concatenate([jnp.asarray(same, dtype=float), jnp.zeros(1)])
    count = n_left + n_right
    k = k_left * n_left[:, None] + k_right * n_right[:, None]
    return k / jnp.maximum(count, 1.0)[:, None]


def _edge_curves(labels, n):
    """Curve of each edge of a half outline: a junction point (root/fillet at n - 1, the form
    point at 2 n, the tip corner at 3 n) lies on both curves it joins, so an edge takes the label
    of its other end."""
    labels = np.asarray(labels)
    junction = np.zeros(labels.shape[0], dtype=bool)
    junction[[n - 1, 2 * n, 3 * n]] = True
    left, right = labels[:-1], labels[1:]
    return np.where(left == right, left, np.where(junction[:-1], right, left))


def half_outlines(profile: ToothProfile) -> tuple[HalfOutline, HalfOutline]:
    """The ccw (left, x < 0) and cw (right, mirrored) halves of a tooth, root to tip axis."""
    n = profile.n
    pts = profile.points
    labels = profile.segment
    n_tip_half = (n + 1) // 2  # tip points with polar angle >= pi/2 (uniform in angle)
    axis = jnp.array([[0.0, 1.0]]) * profile.r_a
    left = jnp.concatenate([pts[: 3 * n + n_tip_half], axis])
    lab = np.concatenate([labels[: 3 * n + n_tip_half], [TIP]])
    if n % 2 == 1:
        # with an odd count the middle tip point is the axis itself: drop the duplicate
        left = jnp.concatenate([pts[: 3 * n + n_tip_half]])
        lab = labels[: 3 * n + n_tip_half].copy()
    corner = 3 * n
    curv = _edge_curvature(left, _edge_curves(lab, n))
    right = left * jnp.array([-1.0, 1.0])
    curv_r = curv * jnp.array([-1.0, 1.0])
    return (
        HalfOutline(points=left, curvature=curv, corner=corner, labels=tuple(map(int, lab))),
        HalfOutline(points=right, curvature=curv_r, corner=corner, labels=tuple(map(int, lab))),
    )


def backlash_takeup(gears, centre_distance):
    """phi_gap1 = g_n(I) / (2 r_b) (Eq. 60) at the effective centre distance."""
    m, z, a, x = gears.module, gears.teeth, gears.pressure_angle, gears.profile_shift
    g_n = involute.normal_backlash(centre_distance, m, z, a, x)
    return g_n / (2.0 * involute.base_radius(m, z, a))


def gear1_axis(k, phi, gap1, z):
    """Polar angle about O1 of gear 1's tooth k."""
    return 0.5 * jnp.pi + k * (2.0 * jnp.pi / z) + phi + gap1


def gear2_axis(j, phi, z):
    """Polar angle about O2 of gear 2's tooth j."""
    return -0.5 * jnp.pi + jnp.pi / z + j * (2.0 * jnp.pi / z) - phi


def place(points, axis_angle, centre):
    """Tooth-frame points (axis on +y) placed with their axis at ``axis_angle`` about ``centre``."""
    return rotate(points, axis_angle - 0.5 * jnp.pi) + centre


def pitch_polyline(profile: ToothProfile, axes, centre):
    """Consecutive pitches of a gear outline for the given tooth axis angles (decreasing), CW."""
    pieces = []
    for i, ax in enumerate(axes):
        p = place(profile.points, ax, centre)
        pieces.append(p if i == len(axes) - 1 else p[:-1])
    return jnp.concatenate(pieces)


def teeth_polyline(tooth, axes, centre):
    """Teeth (tooth-frame polylines, axis on +y) at decreasing axis angles, joined in order (CW)."""
    return jnp.concatenate([place(tooth, ax, centre) for ax in axes])


def _chord_distance2(p, seg_a, seg_b):
    """Squared distances from points p (P, 2) to edges (E, 2)."""
    d = seg_b - seg_a
    L2 = jnp.maximum(jnp.sum(d * d, axis=1), 1e-30)
    rel = p[:, None, :] - seg_a[None]
    s = jnp.clip(jnp.sum(rel * d[None], axis=2) / L2[None], 0.0, 1.0)
    diff = rel - s[..., None] * d[None]
    return jnp.sum(diff * diff, axis=2)


def _sag_point(seg_a, seg_b, curv, s):
    """Point at parameter s of an edge's curve: chord plus sag -s (1 - s) L^2 r'' / 2."""
    d = seg_b - seg_a
    L2 = jnp.sum(d * d)
    return seg_a + s * d - 0.5 * s * (1.0 - s) * L2 * curv


def _refine(p, X_a, X_b, curv, j):
    """Sag-corrected distance from point p to edges j-1, j, j+1 of a polyline; the best one."""
    e = X_a.shape[0]
    js = jnp.clip(j + jnp.arange(-1, 2), 0, e - 1)
    a, b, k = X_a[js], X_b[js], curv[js]
    d = b - a
    L2 = jnp.maximum(jnp.sum(d * d, axis=1), 1e-30)
    s = jnp.clip(jnp.sum((p - a) * d, axis=1) / L2, 0.0, 1.0)
    feet = jax.vmap(_sag_point)(a, b, k, s)
    dist = jnp.sqrt(jnp.sum((p - feet) ** 2, axis=1) + 1e-36)
    i = jnp.argmin(dist)
    return dist[i], js[i] + s[i], feet[i]


class Throat(eqx.Module):
    """Shortest segment between two half outlines X and Y.

    ``length``: its length (m); ``t_x``/``t_y``: fractional vertex indices of its ends along X and
    Y; ``p``/``q``: its ends.
    """

    length: Array
    t_x: Array
    t_y: Array
    p: Array
    q: Array


def throat(X, curv_x, Y, curv_y) -> Throat:
    """The shortest segment between polylines X and Y.

    The nearest vertex-edge pair is found on the chords in both directions, then the distance is
    corrected for the curves' sag on the neighbouring vertices and edges, so micrometre gaps
    between touching involutes are not biased by the discretisation.
    """
    dxy = _chord_distance2(X, Y[:-1], Y[1:])  # X vertices to Y edges
    dyx = _chord_distance2(Y, X[:-1], X[1:])  # Y vertices to X edges
    i1 = jnp.argmin(dxy)
    i2 = jnp.argmin(dyx)
    a1, b1 = i1 // dxy.shape[1], i1 % dxy.shape[1]
    a2, b2 = i2 // dyx.shape[1], i2 % dyx.shape[1]
    cands = []
    for da in (-1, 0, 1):
        va = jnp.clip(a1 + da, 0, X.shape[0] - 1)
        d1, t1, f1 = _refine(X[va], Y[:-1], Y[1:], curv_y, b1)
        cands.append((d1, va.astype(float), t1, X[va], f1))
        vb = jnp.clip(a2 + da, 0, Y.shape[0] - 1)
        d2, t2, f2 = _refine(Y[vb], X[:-1], X[1:], curv_x, b2)
        cands.append((d2, t2, vb.astype(float), f2, Y[vb]))
    dists = jnp.stack([c[0] for c in cands])
    k = jnp.argmin(dists)

    def pick(i):
        return jnp.stack([c[i] for c in cands])[k]

    return Throat(length=dists[k], t_x=pick(1), t_y=pick(2), p=pick(3), q=pick(4))


def at_param(X, t):
    """Point of polyline X at fractional vertex index t."""
    n = X.shape[0]
    i = jnp.clip(jnp.floor(t), 0, n - 2).astype(int)
    f = t - i
    return X[i] * (1.0 - f) + X[i + 1] * f


def cumulative_cross(X):
    """Prefix sums C_i = sum_{k<i} cross(X_k, X_{k+1}) for partial shoelace sums."""
    cr = X[:-1, 0] * X[1:, 1] - X[1:, 0] * X[:-1, 1]
    return jnp.concatenate([jnp.zeros(1), jnp.cumsum(cr)])


def shoelace_path(X, C, t0, t1):
    """sum of cross products along X from parameter t0 to t1 (either direction)."""

    def c_at(t):
        n = X.shape[0]
        i = jnp.clip(jnp.floor(t), 0, n - 2).astype(int)
        pt = at_param(X, t)
        return C[i] + X[i, 0] * pt[1] - pt[0] * X[i, 1]

    return c_at(t1) - c_at(t0)


def crossing(X, level, rising: bool):
    """First fractional index where X's y crosses ``level`` (rising or falling), and a flag.

    Without a crossing, returns the last index and 0.
    """
    s = X[:, 1] - level
    if rising:
        hit = (s[:-1] < 0.0) & (s[1:] >= 0.0)
    else:
        hit = (s[:-1] > 0.0) & (s[1:] <= 0.0)
    any_hit = jnp.any(hit)
    i = jnp.argmax(hit)
    den = s[i] - s[i + 1]
    f = s[i] / jnp.where(jnp.abs(den) > 1e-300, den, 1.0)
    t = jnp.where(any_hit, i + jnp.clip(f, 0.0, 1.0), X.shape[0] - 1.0)
    return t, any_hit


class PairSample(eqx.Module):
    """What one flank pair contributes at one (phi, I).

    ``throat``: the shortest segment; ``sliver``: signed area between the throat and the
    bisector y = I / 2, bounded by the two flanks, positive when it lies on gear 1's side
    (below the bisector); ``weight``: how far the throat acts as the boundary between the two
    chambers (1 below l_min, 0 beyond, smooth in between, and 0 unless both teeth reach across
    the bisector); ``t_bis_x``/``t_bis_y``: bisector crossings along X and Y.
    """

    throat: Throat
    sliver: Array
    weight: Array
    t_bis_x: Array
    t_bis_y: Array


def extend_to_level(X, centre, level, r_a, below: bool):
    """Append to a half outline (root to tip axis) a point on its tooth axis at the bisector.

    If the tip does not reach the bisector y = level, the sliver is closed along the axis down
    (or up) to it, so that it shrinks continuously to nothing as the tip crosses; otherwise the
    added point coincides with the tip (a zero-length edge).
    """
    u = X[-1] - centre
    u = u / jnp.linalg.norm(u)
    if below:  # a gear 1 tooth, reaching up to the bisector
        rho = (level - centre[1]) / jnp.maximum(u[1], 0.05)
    else:  # a gear 2 tooth, reaching down
        rho = (centre[1] - level) / jnp.maximum(-u[1], 0.05)
    excess = rho - r_a
    rho = r_a + 0.5 * (excess + jnp.sqrt(excess * excess + 1e-12))
    return jnp.concatenate([X, (centre + rho * u)[None]])


def pair_sample(X, cx, Y, cy, level, orientation, l_min, transition, o1, o2, r_a) -> PairSample:
    """Throat, sliver and weight of the pair (X on gear 1, Y on gear 2), both root to tip.

    ``orientation`` is +1 when X lies on the +x side of Y (pair c), -1 otherwise (pair b): it
    makes the loop throat -> X -> bisector -> Y -> throat counter-clockwise when the sliver lies
    below the bisector. The weight depends on the throat's length only: 1 below l_min, 0 above
    l_min + transition, smooth in between.
    """
    th = throat(X, cx, Y, cy)
    Xe = extend_to_level(X, o1, level, r_a, below=True)
    Ye = extend_to_level(Y, o2, level, r_a, below=False)
    tx, _ = crossing(Xe, level, rising=True)
    ty, _ = crossing(Ye, level, rising=False)
    cX = cumulative_cross(Xe)
    cY = cumulative_cross(Ye)
    px = at_param(Xe, tx)
    py = at_param(Ye, ty)
    p = at_param(X, th.t_x)
    q = at_param(Y, th.t_y)
    twice = (
        shoelace_path(Xe, cX, th.t_x, tx)
        + (px[0] * py[1] - py[0] * px[1])
        + shoelace_path(Ye, cY, ty, th.t_y)
        + (q[0] * p[1] - p[0] * q[1])
    )
    sliver = 0.5 * orientation * twice
    weight = smoothstep(2.0 * (l_min - th.length) / transition + 1.0)
    last = float(X.shape[0] - 1)
    return PairSample(
        throat=th,
        sliver=sliver,
        weight=weight,
        t_bis_x=jnp.minimum(tx, last),
        t_bis_y=jnp.minimum(ty, last),
    )
