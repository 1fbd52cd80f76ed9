"""Manufacturing and validity limits of a design, traceable in the pump's numbers.

Each constraint is a value with a limit and a sense (``<=`` or ``>=``); :func:`constraint_values`
returns them as the optimiser sees them (smooth) and as they are (true). All are geometry,
cheap beside a solve, and computed from the same tables the solve uses:

- ``tip_thickness``: the tip land over the module, 2 r_a psi_a / m >= 0.2 (a pointed or
  nearly pointed tooth chips and wears the housing);
- ``contact_ratio``: the transverse contact ratio at the largest centre distance of the
  tables (the gears pushed apart by their bearings' play) >= 1.05;
- ``backlash``: the circumferential backlash at the smallest centre distance of the tables,
  in mm, >= 0 (the teeth must not jam);
- ``undercut``: how far the tool's flank rounding reaches past the base circle's tangent
  point on the line of action, over the module, <= 0 (h_a0 - x - rho_a0 (1 - sin a) -
  z sin^2(a) / 2; positive means the tool undercuts the involute);
- ``groove_sealing``: the largest area (mm^2), over the angle and every chamber, by which one
  chamber is open to the delivery side (its delivery arc or the delivery groove) and to the
  suction side at once, <= 0: a groove must never connect suction and delivery through one
  chamber. The optimiser sees the root mean square of those areas over the samples (0 exactly
  when sealed); :func:`sealing_problems` names the groove and the angle in words;
- ``displacement``: the change of the Eq. 102 displacement from the initial design, in %,
  within +-``tol``; with ``hold_displacement`` the width is adjusted instead and this only
  reports.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .. import units as u
from ..pump import involute as inv

DEFAULT_LIMITS = {
    "tip_thickness": (">=", 0.2),
    "contact_ratio": (">=", 1.05),
    "backlash": (">=", 0.0),
    "undercut": ("<=", 0.0),
    "groove_sealing": ("<=", 0.0),
}
"""The constraints every design study keeps, with their limits."""

UNITS = {
    "tip_thickness": "module",
    "contact_ratio": "-",
    "backlash": "mm",
    "undercut": "module",
    "groove_sealing": "mm2",
    "displacement": "%",
}


def undercut_margin(gears, tool):
    """h_a0 - x - rho_a0 (1 - sin a) - z sin^2(a) / 2 (in modules): positive where the tool's
    flank rounding reaches past the line of action's tangent point, so undercuts the tooth."""
    a = gears.pressure_angle
    return (
        tool.addendum_coeff
        - gears.profile_shift
        - tool.tip_radius_coeff * (1.0 - jnp.sin(a))
        - 0.5 * gears.teeth * jnp.sin(a) ** 2
    )


def _openings(hyd, samples_per_pitch: int):
    """(delivery side, suction side) opening areas of every chamber over one pitch, (K, 2z)."""
    z = hyd.teeth
    phi = jnp.arange(samples_per_pitch) * (2.0 * np.pi / z) / samples_per_pitch

    def at(p):
        a = hyd.node(p).area
        n = 2 * z
        return a[:n] + a[2 * n : 3 * n], a[n : 2 * n] + a[3 * n : 4 * n]

    return jax.vmap(at)(phi), phi


def _groove_parts(hyd, samples_per_pitch: int):
    z = hyd.teeth
    n = 2 * z
    phi = jnp.arange(samples_per_pitch) * (2.0 * np.pi / z) / samples_per_pitch

    def at(p):
        a = hyd.node(p).area
        return a[:n], a[n : 2 * n], a[2 * n : 3 * n], a[3 * n : 4 * n]

    return jax.vmap(at)(phi), phi


def constraint_values(pump, geometry, hyd, displacement0) -> tuple[dict, dict]:
    """(smooth, true): name -> value, for the constraints of the module notes."""
    g = pump.gears
    m, z, alpha, x = g.module, g.teeth, g.pressure_angle, g.profile_shift
    prof = geometry.setup.profile
    tables = geometry.tables
    lo_cd = g.centre_distance + min(tables.offsets)
    hi_cd = g.centre_distance + max(tables.offsets)
    true = {
        "tip_thickness": 2.0 * prof.r_a * prof.tip_half_angle / m,
        "contact_ratio": inv.contact_ratio(hi_cd, m, z, alpha, prof.r_a),
        "backlash": inv.circumferential_backlash(lo_cd, m, z, alpha, x) / u.MM,
        "undercut": undercut_margin(g, pump.tool),
        "displacement": 100.0 * (geometry.sealed_displacement / displacement0 - 1.0),
    }
    smooth = dict(true)
    (open_d, open_s), _ = _openings(hyd, tables.points // z)
    both = jnp.minimum(open_d, open_s) / u.MM**2
    true["groove_sealing"] = jnp.max(both)
    smooth["groove_sealing"] = jnp.sqrt(jnp.mean(jnp.maximum(both, 0.0) ** 2))
    return smooth, true


def sealing_problems(hyd, tol_mm2: float = 1e-6) -> list[str]:
    """Where one chamber is open to both sides, in words (concrete values; empty if sealed)."""
    z = hyd.teeth
    k = int(hyd.points) // z
    (arc_d, arc_s, g_d, g_s), phi = _groove_parts(hyd, k)
    arc_d, arc_s, g_d, g_s = (np.asarray(a) / u.MM**2 for a in (arc_d, arc_s, g_d, g_s))
    both = np.minimum(arc_d + g_d, arc_s + g_s)
    problems = []
    for name, own, other in (
        ("grooves.delivery", g_d, arc_s + g_s),
        ("grooves.suction", g_s, arc_d + g_d),
    ):
        bad = (np.minimum(own, other) > tol_mm2) & (both > tol_mm2)
        if bad.any():
            i, j = np.unravel_index(np.argmax(np.where(bad, both, -1.0)), both.shape)
            angle = (float(phi[i]) - j * 2.0 * np.pi / z) % (2.0 * np.pi)
            problems.append(
                f"{name}: connects suction and delivery through one chamber (chamber {j} at "
                f"shaft angle {np.degrees(float(phi[i])):.2f} deg, tooth space at "
                f"{np.degrees(angle):.1f} deg; open {both[i, j]:.4g} mm2 to both sides); "
                "allowed: a groove that never reaches a chamber open to the other port"
            )
    if not problems and (both > tol_mm2).any():
        i, j = np.unravel_index(np.argmax(both), both.shape)
        problems.append(
            f"housing: chamber {j} is open to both ports at shaft angle "
            f"{np.degrees(float(phi[i])):.2f} deg ({both[i, j]:.4g} mm2)"
        )
    return problems
