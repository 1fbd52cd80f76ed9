"""Closed-form relations of identical involute spur gears cut by a rack (thesis §2.2.1-2.2.2).

They belong to the pump's definition rather than to its geometry: :mod:`.validation` checks a
pump file with them before any table is built, and :mod:`gpjax_pump.geometry` builds on them.

All functions are pure ``jax.numpy`` and differentiable; they accept Python floats too. Lengths in
metres, angles in radians. The pump's two gears are identical (same z, m, alpha, x and tool), so
the pair relations below are written for that case; Eq. 16 reduces to Eq. 17.
"""

import jax.numpy as jnp


def inv(a):
    """Involute function inv(a) = tan(a) - a."""
    return jnp.tan(a) - a


def inv_inverse(v, iterations: int = 30):
    """Solve tan(a) - a = v for a in [0, pi/2) by Newton's method.

    The start a0 = (3v)^(1/3) is exact to first order (tan a - a ~ a^3/3), and Newton on this
    convex function then converges monotonically; 30 steps reach machine precision for every
    v in [0, 10], far beyond any gear in practice.
    """
    a = jnp.cbrt(3.0 * v)
    a = jnp.minimum(a, 1.5)
    for _ in range(iterations):
        f = jnp.tan(a) - a - v
        df = jnp.tan(a) ** 2
        a = a - f / jnp.maximum(df, 1e-30)
    return a


def cutting_pitch_radius(m, z):
    """R_p0 = m z / 2 (Eq. 5)."""
    return 0.5 * m * z


def base_radius(m, z, alpha):
    """r_b = R_p0 cos(alpha) (Eq. 6)."""
    return cutting_pitch_radius(m, z) * jnp.cos(alpha)


def tip_radius(m, z, x, dedendum_coeff):
    """r_a = R_p0 + (dd_c + x) m: the tool dedendum sets the gear addendum (§2.2.1)."""
    return cutting_pitch_radius(m, z) + (dedendum_coeff + x) * m


def root_radius(m, z, x, addendum_coeff):
    """r_r = R_p0 - (ad_c - x) m: the tool addendum cuts the gear root (§2.2.1)."""
    return cutting_pitch_radius(m, z) - (addendum_coeff - x) * m


def pressure_angle_at(r, r_b):
    """alpha_r with cos(alpha_r) = r_b / r (Eq. 8)."""
    return jnp.arccos(jnp.clip(r_b / r, -1.0, 1.0))


def half_thickness_angle(r, m, z, alpha, x):
    """Half the angular tooth thickness at radius r: s_r / (2 r) (Eq. 7, with s_T of §2.2.1).

    s_r = 2 r [ (pi/2 + 2 x tan(alpha)) / z + inv(alpha) - inv(alpha_r) ]
    """
    r_b = base_radius(m, z, alpha)
    return (
        (0.5 * jnp.pi + 2.0 * x * jnp.tan(alpha)) / z + inv(alpha) - inv(pressure_angle_at(r, r_b))
    )


def tooth_thickness(r, m, z, alpha, x):
    """Circular tooth thickness s_r at radius r (Eq. 7)."""
    return 2.0 * r * half_thickness_angle(r, m, z, alpha, x)


def working_pressure_angle(centre_distance, m, z, alpha):
    """alpha_w from cos(alpha_w) = I_c cos(alpha) / I_w (Eq. 12), identical gears."""
    r_b = base_radius(m, z, alpha)
    return jnp.arccos(2.0 * r_b / centre_distance)


def circumferential_backlash(centre_distance, m, z, alpha, x):
    """g_w = v_w2 - s_w1 on the working pitch circle R_w = I_w / 2 (Eq. 9, 13)."""
    r_w = 0.5 * centre_distance
    s_w = tooth_thickness(r_w, m, z, alpha, x)
    return 2.0 * jnp.pi * r_w / z - 2.0 * s_w


def normal_backlash(centre_distance, m, z, alpha, x):
    """g_n,w = g_w cos(alpha_w) (Eq. 14): the gap measured along the line of action."""
    a_w = working_pressure_angle(centre_distance, m, z, alpha)
    return circumferential_backlash(centre_distance, m, z, alpha, x) * jnp.cos(a_w)


def zero_backlash_shift(centre_distance, m, z, alpha):
    """The profile shift x of both gears that meshes without backlash at I_w (Eq. 17)."""
    a_w = working_pressure_angle(centre_distance, m, z, alpha)
    return z * (inv(a_w) - inv(alpha)) / (2.0 * jnp.tan(alpha))


def base_pitch(m, z, alpha):
    """p_b = 2 pi r_b / z."""
    return 2.0 * jnp.pi * base_radius(m, z, alpha) / z


def contact_ratio(centre_distance, m, z, alpha, r_a):
    """Transverse contact ratio of the identical pair: path of contact over the base pitch."""
    r_b = base_radius(m, z, alpha)
    a_w = working_pressure_angle(centre_distance, m, z, alpha)
    path = 2.0 * jnp.sqrt(r_a**2 - r_b**2) - centre_distance * jnp.sin(a_w)
    return path / base_pitch(m, z, alpha)


def rack_tip_radius_max(m, alpha, addendum_coeff):
    """Largest tool tip radius that fits the rack tooth: both roundings then meet on its axis.

    The rounding touches the tool's tip line and flank; its tangent length from the corner,
    rho / tan(45 deg + alpha/2), must not exceed the half-width of the tool tip,
    pi m / 4 - h_a0 tan(alpha).
    """
    half_tip = 0.25 * jnp.pi * m - addendum_coeff * m * jnp.tan(alpha)
    return half_tip * jnp.cos(alpha) / (1.0 - jnp.sin(alpha))


def displacement_closed_form(centre_distance, m, z, alpha, r_a, width):
    """V = 2 pi b (r_a^2 - r_w^2 - p_b^2 / 12) per revolution, identical gears, ideal grooves."""
    r_w = 0.5 * centre_distance
    p_b = base_pitch(m, z, alpha)
    return 2.0 * jnp.pi * width * (r_a**2 - r_w**2 - p_b**2 / 12.0)


def flow_irregularity_closed_form(centre_distance, m, z, alpha, r_a):
    """delta = (p_b^2 / 4) / (r_a^2 - r_w^2 - p_b^2 / 12): (Q_max - Q_min) / Q_mean, kinematic."""
    r_w = 0.5 * centre_distance
    p_b = base_pitch(m, z, alpha)
    return (p_b**2 / 4.0) / (r_a**2 - r_w**2 - p_b**2 / 12.0)
