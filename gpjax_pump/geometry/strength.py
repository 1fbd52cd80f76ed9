"""Tooth-root bending strength factors of the generated tooth: ISO 6336-3, load at the tip.

A design study that varies the tool (tip radius, addendum) or the profile shift trades flow
irregularity against root stress; the root stress is what ISO 6336-3 method B writes as
sigma_F0 = F_t / (b m) Y_Fa Y_Sa with the load applied at the tooth tip (a pump's gears run with
contact ratios near 1, so the tip load is the design case). The factors come from the
generated fillet of :mod:`.rack`, not from the standard's rack approximations:

- the critical section is the chord s_Fn between the 30 deg tangents to the fillets, rho_F the
  fillet's radius of curvature there (:func:`~gpjax_pump.geometry.rack.fillet_30deg`), at
  height y_F on the tooth axis;
- the load acts at the tip corner (polar half-angle psi_a from the axis, radius r_a), normal to
  the involute: inclined by alpha_Fan = alpha_a - psi_a to the normal of the axis, alpha_a the
  involute's pressure angle at r_a;
- it crosses the axis at r_a (cos psi_a - sin psi_a tan alpha_Fan), ISO's first term of h_Fe,
  so h_Fa is that height less y_F;
- Y_Fa = 6 (h_Fa / m) cos alpha_Fan / ((s_Fn / m)^2 cos alpha_n) and
  Y_Sa = (1.2 + 0.13 L) q_s^(1 / (1.21 + 2.3 / L)), L = s_Fn / h_Fa, q_s = s_Fn / (2 rho_F)
  (ISO 6336-3:2019, Eq. 11 and 20, with the tip in place of the outer point of single contact).

Everything is traceable, so a gradient with respect to the tool or the shift reaches it.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .rack import ToothProfile, fillet_point

Array = jax.Array


class RootStrength(eqx.Module):
    """ISO 6336-3 factors for the load at the tip (lengths in metres, angles in radians)."""

    s_Fn: Array
    rho_F: Array
    h_Fa: Array
    alpha_Fan: Array
    Y_Fa: Array
    Y_Sa: Array

    @property
    def Y_FS(self) -> Array:
        """The tooth-root stress factor Y_Fa Y_Sa: sigma_F0 = F_t / (b m) Y_FS."""
        return self.Y_Fa * self.Y_Sa


def root_strength(profile: ToothProfile) -> RootStrength:
    """The tip-load form and stress-correction factors of a generated tooth (module notes)."""
    gen = profile.generation
    m = 2.0 * gen.pitch_radius / gen.teeth
    fp = fillet_point(profile, jnp.pi / 6.0)
    s_fn = -2.0 * fp.point[0]
    y_f = fp.point[1]
    r_a, psi_a = profile.r_a, profile.tip_half_angle
    alpha_a = jnp.arccos(gen.base_radius / r_a)
    alpha_fan = alpha_a - psi_a
    y_load = r_a * (jnp.cos(psi_a) - jnp.sin(psi_a) * jnp.tan(alpha_fan))
    h_fa = y_load - y_f
    y_fa = 6.0 * (h_fa / m) * jnp.cos(alpha_fan) / ((s_fn / m) ** 2 * jnp.cos(gen.pressure_angle))
    ell = s_fn / h_fa
    q_s = s_fn / (2.0 * fp.radius_of_curvature)
    y_sa = (1.2 + 0.13 * ell) * q_s ** (1.0 / (1.21 + 2.3 / ell))
    return RootStrength(
        s_Fn=s_fn,
        rho_F=fp.radius_of_curvature,
        h_Fa=h_fa,
        alpha_Fan=alpha_fan,
        Y_Fa=y_fa,
        Y_Sa=y_sa,
    )
