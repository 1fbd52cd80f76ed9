"""Leakage gaps: tooth tip and housing, lateral faces, drain (thesis §2.6.1-2.6.4).

The tip gaps depend on where each gear sits in its housing bore (bushing gap plus bearing
eccentricity), which changes with the operating point, so they are evaluated on the fly from
the tip lands' angles rather than tabulated. The housing is an object with a ``radius(angle)``
about its bore centre: a :class:`CircularBore`, or a :class:`ProfileBore` through a radius
table (a worn profile, the union of arcs the displaced gears cut during running-in, or a
measured one), which replaces the circle without touching the rest.

Conventions: angles about a gear's centre in the aligned pair frame (gear 1 below, delivery on
+x); a gear's *offset* is the vector from its bore centre to the gear centre (the thesis's
O_g - O_h: -g_jb,h + ecc_x, ecc_y).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from . import smooth
from .smooth import smoothstep

Array = jax.Array


class CircularBore(eqx.Module):
    """A housing bore: circle of radius ``radius_`` about the bore centre, wall between angles
    ``wall_start`` and ``wall_end`` (counter-clockwise, radians about the bore centre)."""

    radius_: Array
    wall_start: Array
    wall_end: Array

    def radius(self, angle):
        return self.radius_ + 0.0 * angle


class ProfileBore(eqx.Module):
    """A tabulated housing bore: radius against theta, a natural cubic spline through the table.

    ``theta`` (K,) are the table's angles from the start of the housing profile on the suction
    side, in the gear's sense of rotation; ``values`` (K,) the radii there and ``curvature``
    (K,) the spline's second derivatives (:func:`spline_curvature`). The angle about the bore
    centre of theta is ``start + sense * theta``: for gear 1 (counter-clockwise, ``sense`` +1)
    ``start`` is the wall start, for gear 2 (clockwise, -1) its wall end. Beyond the table the
    radius holds its end value (only the smoothing of the wall ends reaches there).

    The spline is C2, so the tip gaps the implicit solvers integrate stay smooth in the
    micromotion; a constant table gives the constant exactly (up to rounding), so a profile of
    a circle reproduces the circular bore.
    """

    theta: Array
    values: Array
    curvature: Array
    start: Array
    wall_start: Array
    wall_end: Array
    sense: int = eqx.field(static=True)

    def local(self, angle):
        """theta of an angle about the bore centre (any whole turn of it)."""
        mid = 0.5 * (self.wall_start + self.wall_end)
        return self.sense * (_wrap_near(angle, mid) - self.start)

    def angle(self, theta):
        """The angle about the bore centre of ``theta``."""
        return self.start + self.sense * theta

    def radius(self, angle):
        t = jnp.clip(self.local(angle), self.theta[0], self.theta[-1])
        k = jnp.clip(jnp.searchsorted(self.theta, t, side="right") - 1, 0, self.theta.size - 2)
        t0, t1 = self.theta[k], self.theta[k + 1]
        h = t1 - t0
        a = (t1 - t) / h
        b = 1.0 - a
        m0, m1 = self.curvature[k], self.curvature[k + 1]
        return (
            a * self.values[k]
            + b * self.values[k + 1]
            + (h * h / 6.0) * ((a**3 - a) * m0 + (b**3 - b) * m1)
        )


def spline_curvature(x, y):
    """Second derivatives of the natural cubic spline through (x, y) (K >= 2 knots)."""
    n = x.shape[0]
    if n < 3:
        return jnp.zeros_like(y)
    h = jnp.diff(x)
    slope = jnp.diff(y) / h
    rhs = 6.0 * (slope[1:] - slope[:-1])
    diag = 2.0 * (h[:-1] + h[1:])
    lower = jnp.concatenate([jnp.zeros(1), h[1:-1]])
    upper = jnp.concatenate([h[1:-1], jnp.zeros(1)])
    inner = jax.lax.linalg.tridiagonal_solve(lower, diag, upper, rhs[:, None])[:, 0]
    return jnp.concatenate([jnp.zeros(1), inner, jnp.zeros(1)])


def profile_bore(theta, radius, wall_start, wall_end, gear: int) -> ProfileBore:
    """The :class:`ProfileBore` of gear 1 or 2 through the table (theta, radius)."""
    theta = jnp.asarray(theta, dtype=jnp.float64)
    radius = jnp.asarray(radius, dtype=jnp.float64)
    return ProfileBore(
        theta=theta,
        values=radius,
        curvature=spline_curvature(theta, radius),
        start=wall_start if gear == 1 else wall_end,
        wall_start=wall_start,
        wall_end=wall_end,
        sense=1 if gear == 1 else -1,
    )


def wall_angles(pump):
    """(wall_start, wall_end) of gear 1 and of gear 2, counter-clockwise about each bore
    centre: gear 1's wall runs around the bottom from the suction side (left) to the delivery
    side, gear 2's, mirrored across the bisector, around the top from delivery to suction."""
    h = pump.housing
    one = (0.5 * jnp.pi + h.suction_wall_end, 2.5 * jnp.pi - h.delivery_wall_end)
    two = (-0.5 * jnp.pi + h.delivery_wall_end, 1.5 * jnp.pi - h.suction_wall_end)
    return one, two


def bores(pump, r_a):
    """The two bores (gear 1 below, gear 2 above) of a pump, mirror images about the bisector:
    circles of radius r_a + tip clearance, or the housing's bore profile where it has one."""
    h = pump.housing
    if h.bore_profile is not None:
        p = h.bore_profile
        return tuple(
            profile_bore(p.theta, p.radius[g - 1], *ends, gear=g)
            for g, ends in zip((1, 2), wall_angles(pump), strict=True)
        )
    radius = r_a + h.tip_clearance
    # Gear 1: the wall runs around the bottom, from the suction side (left) to the delivery side.
    b1 = CircularBore(
        radius_=radius,
        wall_start=0.5 * jnp.pi + h.suction_wall_end,
        wall_end=2.5 * jnp.pi - h.delivery_wall_end,
    )
    # Gear 2: mirrored across the bisector: around the top, from delivery (right) to suction.
    b2 = CircularBore(
        radius_=radius,
        wall_start=-0.5 * jnp.pi + h.delivery_wall_end,
        wall_end=1.5 * jnp.pi - h.suction_wall_end,
    )
    return b1, b2


def _wrap_near(a, ref):
    """Angle a moved by whole turns to within pi of ref."""
    return ref + jnp.arctan2(jnp.sin(a - ref), jnp.cos(a - ref))


_smax = smooth.smax
_smin = smooth.smin

# Width of the rounded corner where a local tip gap meets zero (contact), m.
CONTACT_SMOOTHING = 5e-8


def tip_interference(bore, offset, r_a, samples: int = 3601):
    """How far a gear's tip circle, its centre at ``offset`` from the bore centre, reaches
    beyond the bore wall: (depth, extent), the largest radial overlap (m) and the angle of
    the wall arc over which it overlaps (rad), both 0 when the tip circle stays inside.

    Sampled over the wall arc (``samples`` points, the crossings placed by linear
    interpolation), so any bore with a ``radius(angle)`` will do. Not differentiable where the
    overlap starts (a report, not a model input)."""
    theta = jnp.linspace(bore.wall_start, bore.wall_end, samples)
    p = offset + r_a * jnp.stack([jnp.cos(theta), jnp.sin(theta)], axis=-1)
    d = jnp.linalg.norm(p, axis=-1) - bore.radius(theta)
    depth = jnp.maximum(jnp.max(d), 0.0)
    d0, d1 = d[:-1], d[1:]
    step = (bore.wall_end - bore.wall_start) / (samples - 1)
    # The part of each interval where the overlap is positive, with d linear over it.
    both = (d0 > 0) & (d1 > 0)
    one = (d0 > 0) != (d1 > 0)
    frac_cross = jnp.where(one, jnp.maximum(d0, d1) / jnp.maximum(jnp.abs(d1 - d0), 1e-300), 0.0)
    extent = step * jnp.sum(jnp.where(both, 1.0, frac_cross))
    return depth, extent


class TipGap(eqx.Module):
    """The gap over one tooth tip: mean height h, length l (both m), and its Poiseuille and
    Couette factors fhtip_p = L h^3 / (12 l) and fhtip_v = r_a h L / 2 (Eq. 77); ``present``
    is the smooth 0..1 factor that fades the path out as the tip leaves the wall."""

    height: Array
    length: Array
    covered: Array
    fp: Array
    fv: Array
    present: Array


def tip_gap(bore, offset, tip_lo, tip_hi, r_a, width, closed_below, floor_frac):
    """Tip gap of a tooth whose tip land spans angles [tip_lo, tip_hi] about its gear centre.

    Thesis rules (§2.6.1), made smooth: the gap is the tip land's part under the housing wall;
    its height is the mean of the heights at the ends of that part (h = R(angle) - |offset +
    r_a u|); heights below ``closed_below`` close it (smoothly over half that width); its length
    is floored at ``floor_frac`` of the full tip land, and the whole path fades out as the
    covered part shrinks to nothing, so that a tip leaving the wall hands over to the radial
    opening without a jump.
    """
    l_max = r_a * (tip_hi - tip_lo)
    e = 1e-3
    mid_wall = 0.5 * (bore.wall_start + bore.wall_end)
    lo = _wrap_near(tip_lo, mid_wall)
    hi = lo + (tip_hi - tip_lo)
    a = _smax(lo, bore.wall_start, e)
    b = _smin(hi, bore.wall_end, e)
    span = smooth.relu(b - a, e)
    b = a + span

    def height(angle):
        # Where the displaced tip circle reaches beyond the bore, the housing is taken as worn
        # to it (a run-in bore in contact): the local gap is zero there, not negative, so a
        # tip land half in that arc keeps the gap of its other half. Exact above 0.05 um.
        p = offset + r_a * jnp.stack([jnp.cos(angle), jnp.sin(angle)], axis=-1)
        return _smax(bore.radius(angle) - jnp.linalg.norm(p, axis=-1), 0.0, CONTACT_SMOOTHING)

    h_mean = 0.5 * (height(a) + height(b))
    open_ = smoothstep(2.0 * (h_mean - closed_below) / closed_below)
    h = jnp.maximum(h_mean, 0.0) * open_
    length = r_a * span
    floor = floor_frac * l_max
    l_eff = _smax(length, floor, 0.05 * floor)
    present = smoothstep(2.0 * length / (0.25 * l_max) - 1.0)
    fp = present * width * h**3 / (12.0 * l_eff)
    fv = present * r_a * h * width / 2.0
    return TipGap(height=h, length=length, covered=span, fp=fp, fv=fv, present=present)


class LateralFactors(eqx.Module):
    """Geometric sums of the lateral gap over one tooth face, from the fillet start to the tip
    (Eq. 80-85, 123-125): sum b/l, sum r b, and for the viscous torque sum b r and sum l b r^2,
    with b the radial extent, l the tooth thickness and r the mean radius of each segment."""

    sum_b_over_l: Array
    sum_rb: Array
    sum_lbr2: Array


def lateral_factors(half_points, fillet_start: int) -> LateralFactors:
    """From a half outline (tooth frame, root to tip axis): rectangles between its vertices."""
    p = half_points[fillet_start:]
    r = jnp.linalg.norm(p, axis=1)
    half_angle = jnp.abs(jnp.arctan2(p[:, 0], p[:, 1]))
    r0, r1 = r[:-1], r[1:]
    rk = 0.5 * (r0 + r1)
    bk = jnp.abs(r1 - r0)
    lk = 2.0 * rk * 0.5 * (half_angle[:-1] + half_angle[1:])
    lk = jnp.maximum(lk, 1e-6)
    return LateralFactors(
        sum_b_over_l=jnp.sum(bk / lk),
        sum_rb=jnp.sum(rk * bk),
        sum_lbr2=jnp.sum(lk * bk * rk**2),
    )


def drain_factor(r_root, r_hole, teeth, width_factor):
    """(2 pi r_r / z) k / (r_r - r_hole): the drain rectangle's width over its length (Eq. 86)."""
    return (2.0 * jnp.pi * r_root / teeth) * width_factor / (r_root - r_hole)
