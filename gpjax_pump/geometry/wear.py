"""Housing wear by the displaced gears (thesis §5, Fig. 90): the union of the bore and the
tip circles, and what a worn profile's wear zone and penetration are.

Pressure pushes each gear toward suction by the bushing gap plus its journal eccentricity, so
its tip circle (radius r_a, centre at the gear's *offset* from the bore centre) reaches beyond
the bore over part of the wall, and the softer housing is cut to it: the worn bore is the larger
of the old radius and the tip circle's at every angle. Everything here is a pure function of
arrays (jit- and vmap-able) on a table over theta, the angle from the start of the housing
profile on the suction side in the gear's sense of rotation (see
:class:`~gpjax_pump.geometry.gaps.ProfileBore`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .gaps import wall_angles

Array = jax.Array

__all__ = ["angles_of", "cut", "reach", "wear_zone"]


def reach(offset, r_a, angle):
    """How far from the bore centre the tip circle reaches along the direction ``angle``:
    rho = o.u + sqrt(r_a^2 - (o x u)^2), for a tip circle of radius ``r_a`` whose centre is at
    ``offset`` (2,) from the bore centre (|offset| < r_a)."""
    ux, uy = jnp.cos(angle), jnp.sin(angle)
    along = offset[0] * ux + offset[1] * uy
    across = offset[0] * uy - offset[1] * ux
    return along + jnp.sqrt(r_a**2 - across**2)


def angles_of(pump, theta, gear: int):
    """The angles about gear ``gear``'s bore centre (counter-clockwise from +x) of ``theta``."""
    (s1, _), (_, e2) = wall_angles(pump)
    return s1 + theta if gear == 1 else e2 - theta


def cut(pump, theta, radius, offsets, r_a):
    """The bore table after the gears at ``offsets`` (2, 2) (gear 1, gear 2; m) have cut it:
    max(radius, tip-circle reach) at every theta. ``radius`` is (2, K); returns
    ``(worn, reach)``, both (2, K), ``reach`` the tip circles' own radii there."""
    rows = [reach(offsets[g], r_a, angles_of(pump, theta, g + 1)) for g in range(2)]
    rho = jnp.stack(rows)
    return jnp.maximum(radius, rho), rho


def wear_zone(theta, margin):
    """Extent of the wear zone of one gear from a signed margin over theta.

    ``margin`` (K,): how far the cutting tip circles reach beyond the housing as it was before
    the run-in (m; negative where they stay inside). The zone is where the margin is positive;
    its edges, where the margin crosses zero, are placed by linear interpolation between the
    table's angles (the margin is smooth there, one tip circle's reach minus the bore).

    Returns ``(extent, first, last, depth)``: the zone's angular measure within the table
    (rad), the first and the last angle of the zone (rad; nan when there is none) and the
    largest margin (m, at least 0), the maximum penetration.
    """
    m0, m1 = margin[:-1], margin[1:]
    t0, t1 = theta[:-1], theta[1:]
    both = (m0 > 0) & (m1 > 0)
    one = (m0 > 0) != (m1 > 0)
    cross = t0 + (t1 - t0) * m0 / jnp.where(one, m0 - m1, 1.0)
    inside = jnp.where(m0 > 0, cross - t0, t1 - cross)
    extent = jnp.sum(jnp.where(both, t1 - t0, jnp.where(one, inside, 0.0)))
    pos = margin > 0
    # The zone's first angle: the table's start if it begins worn, else the first up-crossing.
    up = one & (m1 > 0)
    down = one & (m0 > 0)
    big = jnp.inf
    first = jnp.where(pos[0], theta[0], jnp.min(jnp.where(up, cross, big)))
    last = jnp.where(pos[-1], theta[-1], jnp.max(jnp.where(down, cross, -big)))
    any_ = jnp.any(pos)
    return (
        extent,
        jnp.where(any_, first, jnp.nan),
        jnp.where(any_, last, jnp.nan),
        jnp.maximum(jnp.max(margin), 0.0),
    )
