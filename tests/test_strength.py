"""Tooth-root strength factors against ISO 6336-3:2019 method B, written here.

The standard's closed forms (the critical section from the rack, the tip load's lever from the
involute at the tip) are independent of the generated fillet in ``geometry/rack.py`` that
``geometry/strength.py`` reads; where both describe the same curve they must agree.
"""

import math

import jax
import jax.numpy as jnp
import pytest

import gpjax_pump  # noqa: F401  (float64)
from gpjax_pump.geometry import rack
from gpjax_pump.geometry.strength import root_strength
from gpjax_pump.pump.model import Gears, Tool

M = 2.5e-3
ALPHA = math.radians(20.0)


def inv(a):
    return math.tan(a) - a


def make(z, x, rho, ha=1.25, hf=1.0):
    gears = Gears(
        teeth=z,
        module=jnp.asarray(M),
        pressure_angle=jnp.asarray(ALPHA),
        profile_shift=jnp.asarray(x),
        width=jnp.asarray(14.9e-3),
        centre_distance=jnp.asarray(31.9e-3),
    )
    tool = Tool(
        addendum_coeff=jnp.asarray(ha),
        dedendum_coeff=jnp.asarray(hf),
        tip_radius_coeff=jnp.asarray(rho),
    )
    return gears, tool


def iso_tip_load(z, m, alpha, x, h_fp, rho_fp, hf):
    """(Y_Fa, Y_Sa, h_Fa, s_Fn) of ISO 6336-3:2019 method B with the load at the tip
    (d_en = d_a), external spur gear cut by a rack without protuberance."""
    e = (
        math.pi * m / 4.0
        - h_fp * math.tan(alpha)
        - (1.0 - math.sin(alpha)) * rho_fp / math.cos(alpha)
    )
    g = rho_fp / m - h_fp / m + x
    h = 2.0 / z * (math.pi / 2.0 - e / m) - math.pi / 3.0
    theta = math.pi / 6.0
    for _ in range(200):
        theta = 2.0 * g / z * math.tan(theta) - h
    s_fn = m * (
        z * math.sin(math.pi / 3.0 - theta) + math.sqrt(3.0) * (g / math.cos(theta) - rho_fp / m)
    )
    rho_f = rho_fp + m * 2.0 * g**2 / (math.cos(theta) * (z * math.cos(theta) ** 2 - 2.0 * g))
    d = m * z
    d_b = d * math.cos(alpha)
    d_a = d + 2.0 * (hf + x) * m
    a_en = math.acos(d_b / d_a)
    gamma_e = (0.5 * math.pi + 2.0 * x * math.tan(alpha)) / z + inv(alpha) - inv(a_en)
    a_fen = a_en - gamma_e
    h_fe = (
        0.5
        * m
        * (
            (math.cos(gamma_e) - math.sin(gamma_e) * math.tan(a_fen)) * d_a / m
            - z * math.cos(math.pi / 3.0 - theta)
            - g / math.cos(theta)
            + rho_fp / m
        )
    )
    y_f = 6.0 * (h_fe / m) * math.cos(a_fen) / ((s_fn / m) ** 2 * math.cos(alpha))
    ell = s_fn / h_fe
    q_s = s_fn / (2.0 * rho_f)
    y_s = (1.2 + 0.13 * ell) * q_s ** (1.0 / (1.21 + 2.3 / ell))
    return y_f, y_s, h_fe, s_fn


@pytest.mark.parametrize(
    "z,x,rho", [(12, 0.446, 0.38), (12, 0.3, 0.25), (17, 0.0, 0.38), (25, 0.2, 0.3)]
)
def test_tip_load_factors_match_iso_6336_3(z, x, rho):
    p = rack.tooth_profile(*make(z, x, rho), 24, throw=False)
    rs = root_strength(p)
    y_f, y_s, h_fe, s_fn = iso_tip_load(z, M, ALPHA, x, 1.25 * M, rho * M, 1.0)
    assert abs(float(rs.s_Fn) - s_fn) < 1e-9
    assert abs(float(rs.h_Fa) - h_fe) < 1e-9
    assert float(rs.Y_Fa) == pytest.approx(y_f, rel=1e-7)
    assert float(rs.Y_Sa) == pytest.approx(y_s, rel=1e-7)
    # The range the standard's charts span for such gears.
    assert 3.5 < float(rs.Y_FS) < 5.5


def test_more_teeth_and_more_shift_lower_the_root_stress():
    def yfs(z, x):
        return float(root_strength(rack.tooth_profile(*make(z, x, 0.38), 24, throw=False)).Y_FS)

    assert yfs(12, 0.6) < yfs(12, 0.446) < yfs(12, 0.3)
    assert yfs(25, 0.2) < yfs(17, 0.2) < yfs(12, 0.2)


def test_gradient_matches_central_differences():
    def f(x):
        gears, tool = make(12, 0.446, 0.38)
        gears = Gears(
            teeth=12,
            module=gears.module,
            pressure_angle=gears.pressure_angle,
            profile_shift=x[0],
            width=gears.width,
            centre_distance=gears.centre_distance,
        )
        tool = Tool(
            addendum_coeff=tool.addendum_coeff,
            dedendum_coeff=tool.dedendum_coeff,
            tip_radius_coeff=x[1],
        )
        return root_strength(rack.tooth_profile(gears, tool, 24, throw=False)).Y_FS

    x0 = jnp.array([0.446, 0.38])
    g = jax.grad(f)(x0)
    for i in range(2):
        h = 1e-5
        e = jnp.zeros(2).at[i].set(h)
        fd = (f(x0 + e) - f(x0 - e)) / (2 * h)
        assert float(g[i]) == pytest.approx(float(fd), rel=1e-5)
