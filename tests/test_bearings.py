"""Journal bearings (gpjax_pump.bearings) against closed forms and Reynolds-equation quadrature.

Every reference here is written independently of the library's formulas: textbook closed forms
(Sommerfeld, Guembel, Ocvirk, Petroff), and pressures integrated numerically from the Reynolds
equation in absolute coordinates, which also fixes the direction of the journal's offset.
"""

import argparse
import functools
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate

import gpjax_pump  # noqa: F401  (float64)
from gpjax_pump import bearings as jb
from gpjax_pump import units as u

D, L, C = 0.020, 0.015, 20e-6  # journal diameter, length, radial clearance [m]
R = D / 2
MU = 0.03  # Pa s
OMEGA = 1500 * u.RPM  # rad/s
U = OMEGA * R

COMBOS = [("short", "pi"), ("short", "2pi"), ("long", "pi"), ("long", "2pi")]
# finite_length_correction only acts on the long model; the short variants run with False so that
# the tests share compiled functions
COMBOS_CORR = [
    ("short", "pi", False),
    ("short", "2pi", False),
    ("long", "pi", True),
    ("long", "2pi", True),
]
ALL_VARIANTS = COMBOS_CORR + [("long", "pi", False), ("long", "2pi", False)]


def bearing(model="short", film="pi", corr=False, d=D, length=L, c=C):
    return jb.JournalBearing(d, length, c, model=model, film=film, finite_length_correction=corr)


# ---------------------------------------------------------------------------------------------
# closed forms (Pi = 1 for the long bearing), written out here


def closed_form(model, film, e, mu=MU, omega=OMEGA, r=R, length=L, c=C):
    """(W [N], attitude [rad]) from the textbook forms."""
    uu = omega * r
    g2 = 1 - e**2
    short = mu * uu * length**3 / c**2  # Ocvirk's scale
    long = mu * uu * r**2 * length / c**2  # Sommerfeld's scale
    if (model, film) == ("short", "pi"):  # Ocvirk
        w = short / 4 * e / g2**2 * np.sqrt(np.pi**2 * g2 + 16 * e**2)
        phi = np.arctan(np.pi * np.sqrt(g2) / (4 * e))
    elif (model, film) == ("short", "2pi"):  # full Ocvirk film: twice the pi-film tangential
        w = short * np.pi * e / (2 * g2**1.5)
        phi = np.full_like(e, np.pi / 2)
    elif (model, film) == ("long", "pi"):  # Guembel (half Sommerfeld)
        w = long * 6 * e * np.sqrt(np.pi**2 * g2 + 4 * e**2) / ((2 + e**2) * g2)
        phi = np.arctan(np.pi * np.sqrt(g2) / (2 * e))
    else:  # full Sommerfeld
        w = long * 12 * np.pi * e / ((2 + e**2) * np.sqrt(g2))
        phi = np.full_like(e, np.pi / 2)
    return w, phi


@pytest.mark.parametrize("model,film", COMBOS)
def test_load_and_attitude_match_closed_forms(model, film):
    e = np.linspace(0.01, 0.99, 99)
    b = bearing(model, film, corr=False)
    w_ref, phi_ref = closed_form(model, film, e)
    w = np.asarray(jb.load_capacity(jnp.asarray(e), OMEGA, MU, b))
    phi = np.asarray(jb.attitude_angle(jnp.asarray(e), b))
    np.testing.assert_allclose(w, w_ref, rtol=1e-6)
    np.testing.assert_allclose(phi, phi_ref, rtol=1e-6)
    # the load number is the dimensionless form with omega_bar = omega/2 (Eq. 195)
    f = np.asarray(jb.load_number(jnp.asarray(e), b))
    np.testing.assert_allclose(f, w_ref * (C / R) ** 2 / ((OMEGA / 2) * MU * L * D), rtol=1e-12)
    # the sign of omega does not matter for magnitudes
    np.testing.assert_allclose(np.asarray(jb.load_capacity(e, -OMEGA, MU, b)), w, rtol=1e-14)


def _j(n, l, m, e, a, b):
    """J_n^{lm}(a, b) = int_a^b sin^l cos^m / (1 + e cos)^n (Booker's integrals, Eq. 173)."""

    def integrand(t):
        return np.sin(t) ** l * np.cos(t) ** m / (1 + e * np.cos(t)) ** n

    return integrate.quad(integrand, a, b, epsabs=1e-13, epsrel=1e-12, limit=400)[0]


def test_short_2pi_closed_form_by_quadrature():
    """The full-film Ocvirk load: F = 2 (L/D)^2 eps J_3^20(0, 2 pi) with J = pi/(1-e^2)^1.5."""
    for e in (0.1, 0.5, 0.9):
        j20 = _j(3, 2, 0, e, 0.0, 2 * np.pi)
        assert j20 == pytest.approx(np.pi / (1 - e**2) ** 1.5, rel=1e-10)
        j11 = _j(3, 1, 1, e, 0.0, np.pi) + _j(3, 1, 1, e, np.pi, 2 * np.pi)
        assert abs(j11) < 1e-9 * j20  # no radial part: phi = 90 deg
        f = float(jb.load_number(e, bearing("short", "2pi")))
        assert f == pytest.approx(2 * (L / D) ** 2 * e * j20, rel=1e-10)
        # and the pi film: J_3^20(0, pi) and J_3^11(0, pi) give Eq. 191 and Eq. 190
        j20h, j11h = _j(3, 2, 0, e, 0.0, np.pi), _j(3, 1, 1, e, 0.0, np.pi)
        b = bearing("short", "pi")
        f_pi = 2 * (L / D) ** 2 * e * math.hypot(j20h, j11h)
        assert float(jb.load_number(e, b)) == pytest.approx(f_pi, rel=1e-10)
        assert float(jb.attitude_angle(e, b)) == pytest.approx(math.atan2(j20h, -j11h), rel=1e-10)


# ---------------------------------------------------------------------------------------------
# Reynolds pressure by quadrature in absolute coordinates: magnitude, attitude and direction


def film_force_short(offset, omega, model_film="pi", n=400_001):
    """Film force on the journal, Ocvirk pressure p = 3 mu U_s h'/(R h^3) (z^2 - L^2/4)."""
    ex, ey = offset
    psi = np.linspace(0, 2 * np.pi, n)
    h = C - ex * np.cos(psi) - ey * np.sin(psi)
    dh = ex * np.sin(psi) - ey * np.cos(psi)
    us = omega * R  # signed surface speed, +psi direction for CCW
    pbar = -(MU * us * L**3 / (2 * R * h**3)) * dh  # integral of p over z
    if model_film == "pi":
        pbar = np.maximum(pbar, 0.0)
    fx = -integrate.trapezoid(pbar * np.cos(psi), psi) * R
    fy = -integrate.trapezoid(pbar * np.sin(psi), psi) * R
    return np.array([fx, fy])


def long_pressure(offset, omega, n=200_001):
    """Sommerfeld pressure (p = 0 at the maximum film), h^3 dp/dx = 6 mu U_s (h - h_m)."""
    ex, ey = offset
    alpha = math.atan2(ey, ex)
    psi = alpha + np.pi + np.linspace(0, 2 * np.pi, n)  # start at the maximum film
    h = C - ex * np.cos(psi) - ey * np.sin(psi)
    h_m = integrate.trapezoid(h**-2, psi) / integrate.trapezoid(h**-3, psi)  # periodicity
    dp = 6 * MU * omega * R * R * (h - h_m) / h**3
    p = integrate.cumulative_trapezoid(dp, psi, initial=0.0)
    return psi, h, p, dp


def film_force_long(offset, omega, film):
    psi, _, p, _ = long_pressure(offset, omega)
    if film == "pi":
        p = np.maximum(p, 0.0)
    fx = -integrate.trapezoid(p * np.cos(psi), psi) * R * L
    fy = -integrate.trapezoid(p * np.sin(psi), psi) * R * L
    return np.array([fx, fy])


@pytest.mark.parametrize("model,film", COMBOS)
@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_offset_balances_the_load_in_reynolds_quadrature(model, film, sense):
    """The film force at the solved offset is minus the applied load, for CCW and CW journals."""
    b = bearing(model, film, corr=False)
    omega = sense * OMEGA
    for w, angle in ((800.0, -2.0), (3000.0, 0.7)):
        force = np.array([w * math.cos(angle), w * math.sin(angle)])
        sol = jb.solve(jnp.asarray(force), omega, MU, b)
        assert int(sol.result) == jb.OK
        offset = np.asarray(sol.offset)
        if model == "short":
            f_film = film_force_short(offset, omega, film)
        else:
            f_film = film_force_long(offset, omega, film)
        np.testing.assert_allclose(f_film, -force, rtol=0, atol=2e-6 * w)


def test_offset_geometry_and_sense_of_rotation():
    b = bearing("short", "pi")
    w = 2500.0
    for phi_f in (-math.pi / 2, 0.3, 2.5):
        force = jnp.array([w * math.cos(phi_f), w * math.sin(phi_f)])
        ccw = jb.solve(force, OMEGA, MU, b)  # driving gear
        cw = jb.solve(force, -OMEGA, MU, b)  # driven gear
        eps, phi = float(ccw.eccentricity_ratio), float(ccw.attitude_angle)
        assert 0 < phi < math.pi / 2
        assert float(cw.eccentricity_ratio) == pytest.approx(eps, rel=1e-14)
        for sol, s in ((ccw, 1.0), (cw, -1.0)):
            off = np.asarray(sol.offset)
            assert np.hypot(*off) == pytest.approx(eps * C, rel=1e-12)
            # offset turned from the load direction by +phi (CCW) or -phi (CW)
            turn = math.remainder(math.atan2(off[1], off[0]) - phi_f, 2 * math.pi)
            assert turn == pytest.approx(s * phi, abs=1e-12)
            # the journal moves toward the load: positive projection on the load direction
            assert off @ np.array([math.cos(phi_f), math.sin(phi_f)]) > 0
            assert float(sol.min_film) == pytest.approx(C * (1 - eps), rel=1e-12)
            assert float(sol.load) == pytest.approx(w, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# inversion


@functools.partial(jax.jit, static_argnums=(2, 3, 4))
def _inversion(e, log_t, model, film, corr):
    """One compiled function per variant (compiling is what takes time here).

    eps -> W -> solve -> (eps, min film); f on a fine grid; and every Newton iterate with the
    final residual for targets log_t (rows: L/D = 0.01, 0.3, 1, 100).
    """
    b = bearing(model, film, corr)
    w = jb.load_capacity(e, OMEGA, MU, b)
    sol = jb.solve(jnp.stack([w, jnp.zeros_like(w)], axis=-1), OMEGA, MU, b)
    f_grid = jb.load_number(jnp.linspace(0.0, 0.9999, 2001), b)
    ld = jnp.array([0.01, 0.3, 1.0, 100.0])[:, None]
    us = jb.newton_logit(log_t[None, :], ld, model, film, corr, history=True)
    res = jb.log_load_number_of_logit(us[-1], ld, model, film, corr) - log_t
    return sol.eccentricity_ratio, sol.min_film, f_grid, us, res


@pytest.mark.parametrize("model,film,corr", ALL_VARIANTS)
def test_inversion_round_trip_and_convergence(model, film, corr):
    e = np.array([1e-6, 0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.95, 0.99, 0.995, 0.999, 0.9999])
    log_t = np.concatenate([np.linspace(-690.0, 690.0, 1381), np.linspace(-8.0, 12.0, 2001)])
    out = _inversion(jnp.asarray(e), jnp.asarray(log_t), model, film, corr)
    e2, min_film, f_grid, us, res = (np.asarray(x) for x in out)
    # eps -> W -> eps, to 0.9999
    np.testing.assert_allclose(e2, e, rtol=1e-9, atol=0)
    # near eps = 1 the minimum film keeps its relative accuracy
    np.testing.assert_allclose(min_film, C * (1 - e), rtol=1e-9)
    assert np.all(np.diff(f_grid) > 0)  # monotone load number
    # the fixed iteration count: every target from 1e-300 to 1e300 settles long before the end
    assert us.shape == (jb.NEWTON_ITERATIONS, 4, log_t.size)
    final = us[-1]
    assert np.all(np.isfinite(final))
    tol = 1e-14 * (1 + np.abs(final))
    assert np.all(np.abs(us[5:] - final) <= tol)  # settled after 6 (5 measured); we run 12
    in_range = final < 744.0  # beyond: eps = 1 - e^-745, an overload
    scale = 1e-12 * (1 + np.abs(np.broadcast_to(log_t, final.shape)))
    assert np.all(np.abs(res)[in_range] <= scale[in_range])


def test_vmap_and_jit():
    b = bearing("short", "pi")
    w = np.linspace(0.0, 2e4, 17)
    mapped = jax.vmap(lambda x: jb.eccentricity_from_load(x, OMEGA, MU, b))(jnp.asarray(w))
    one_by_one = [float(jb.eccentricity_from_load(float(x), OMEGA, MU, b)) for x in w]
    np.testing.assert_allclose(np.asarray(mapped), one_by_one, rtol=1e-14)
    # vmap over bearings (clearances), and a batch of force vectors in solve
    cs = jnp.asarray([10e-6, 20e-6, 40e-6])
    bs = jax.vmap(lambda c: bearing("short", "pi", c=c))(cs)
    sols = jax.vmap(lambda bb: jb.solve(jnp.array([0.0, -1500.0]), OMEGA, MU, bb))(bs)
    forces = np.stack([np.linspace(-3e3, 3e3, 5), np.linspace(2e3, -1e3, 5)], axis=-1)
    batch = jb.solve(jnp.asarray(forces), OMEGA, MU, b)
    assert batch.offset.shape == (5, 2)
    for i, c in enumerate(np.asarray(cs)):
        one = jb.solve(jnp.array([0.0, -1500.0]), OMEGA, MU, bearing("short", "pi", c=c))
        assert float(sols.eccentricity_ratio[i]) == pytest.approx(float(one.eccentricity_ratio))
    for i, f in enumerate(forces):
        one = jb.solve(jnp.asarray(f), OMEGA, MU, b)
        np.testing.assert_allclose(
            np.asarray(batch.offset[i]), np.asarray(one.offset), rtol=1e-13, atol=1e-22
        )


# ---------------------------------------------------------------------------------------------
# finite-length factor


def test_finite_length_factor_limits():
    e = jnp.asarray([0.05, 0.3, 0.6, 0.9, 0.99])
    for film in ("pi", "2pi"):
        prev = None
        for ld in (0.25, 0.5, 1.0, 2.0, 5.0, 50.0, 1e4):
            corr = jb.load_number(e, bearing("long", film, True, length=ld * D))
            inf = jb.load_number(e, bearing("long", film, False, length=ld * D))
            ratio = np.asarray(corr / inf)
            assert np.all(ratio < 1) and np.all(ratio > 0)
            np.testing.assert_allclose(
                ratio, np.asarray(jb.finite_length_factor(e, bearing(length=ld * D))), rtol=1e-13
            )
            if prev is not None:
                assert np.all(ratio > prev)  # Pi grows with L/D
            prev = ratio
        np.testing.assert_allclose(prev, 1.0, atol=2e-4)  # L/D = 1e4
        # the attitude angle is unchanged by Pi
        np.testing.assert_allclose(
            np.asarray(jb.attitude_angle(e, bearing("long", film, True))),
            np.asarray(jb.attitude_angle(e, bearing("long", film, False))),
            rtol=1e-15,
        )


def test_finite_length_factor_small_eps_is_exact():
    """At eps -> 0, p = sin(theta) g(z) with R^2 g'' = g - 1 exactly: f/eps = 6 pi (1 - tanh/x)."""
    for ld in (0.01, 0.2, 0.75, 1.0, 3.0):
        f = float(jb.load_number(1e-7, bearing("long", "2pi", True, length=ld * D))) / 1e-7
        assert f == pytest.approx(6 * np.pi * (1 - np.tanh(ld) / ld), rel=1e-6)
    # and for a very short bearing it meets the short (Ocvirk) full-film result
    ld = 1e-2
    f_long = float(jb.load_number(1e-4, bearing("long", "2pi", True, length=ld * D)))
    f_short = float(jb.load_number(1e-4, bearing("short", "2pi", length=ld * D)))
    assert f_long == pytest.approx(f_short, rel=1e-4)


def _sommerfeld_p(t, e):
    """Sommerfeld pressure shape sin(t)(2 + e cos t)/h^2 and its derivative, h = 1 + e cos t."""
    h = 1 + e * np.cos(t)
    p = np.sin(t) * (2 + e * np.cos(t)) / h**2
    dp = (np.cos(t) * (2 + e * np.cos(t)) - e * np.sin(t) ** 2) / h**2 + 2 * e * np.sin(t) ** 2 * (
        2 + e * np.cos(t)
    ) / h**3
    return h, p, dp


def _ritz_num(t, e):
    h, _, dp = _sommerfeld_p(t, e)
    return h**3 * dp**2


def _ritz_den(t, e):
    h, p, _ = _sommerfeld_p(t, e)
    return h**3 * p**2


def test_eq187_is_the_ritz_ratio_for_both_films():
    """Eq. 187's lambda^2 = int h^3 p'^2 / int h^3 p^2 (Sommerfeld p), over 0..2pi and 0..pi.

    Also documents the slip in Eq. 177 as printed: its A3/A6 is twice that.
    """
    for e in (0.05, 0.4, 0.8, 0.97):
        g = math.sqrt(1 - e * e)
        lam2 = 2 * (1 + g) * (3 - g * g) / (g * (5 + 3 * g))
        for a, b in ((0.0, 2 * np.pi), (0.0, np.pi)):
            num = integrate.quad(_ritz_num, a, b, args=(e,), epsrel=1e-12)[0]
            den = integrate.quad(_ritz_den, a, b, args=(e,), epsrel=1e-12)[0]
            assert num / den == pytest.approx(lam2, rel=1e-9)
            k = 2 + e * e
            a3 = (
                9 * e * e / k**2 * _j(3, 0, 0, e, a, b)
                + 6 * e / k * _j(3, 0, 1, e, a, b)
                + _j(3, 0, 2, e, a, b)
            )
            a6 = (_j(1, 2, 0, e, a, b) + 3 * _j(0, 2, 0, e, a, b) + e * _j(0, 2, 1, e, a, b)) / (
                2 * k**2
            )
            assert a3 / a6 == pytest.approx(2 * lam2, rel=1e-9)
        # the library's Pi uses this lambda
        ld = 0.8
        x = math.sqrt(lam2) * ld
        pi_ref = 1 - math.tanh(x) / x
        assert float(jb.finite_length_factor(e, bearing(length=ld * D))) == pytest.approx(
            pi_ref, rel=1e-12
        )


# ---------------------------------------------------------------------------------------------
# friction


def test_petroff_limit():
    t0 = 2 * np.pi * MU * OMEGA * R**3 * L / C
    for model, film, corr in ALL_VARIANTS:
        b = bearing(model, film, corr)
        t = np.asarray(jb.friction_torque(jnp.asarray([0.0, 1e-5]), -OMEGA, MU, b))
        np.testing.assert_allclose(t, t0, rtol=1e-9)
        assert t[0] == pytest.approx(t0, rel=1e-14)
    assert float(jb.petroff_torque(OMEGA, MU, bearing())) == pytest.approx(t0, rel=1e-14)
    zero = jb.solve(jnp.zeros(2), OMEGA, MU, bearing())
    assert float(zero.friction_torque) == pytest.approx(t0, rel=1e-14)


def test_friction_closed_forms():
    """Eq. 134, 136, 138 with the torque's missing factor R restored (Pi = 1)."""
    t0 = 2 * np.pi * MU * OMEGA * R**3 * L / C
    e = np.linspace(0.01, 0.99, 50)
    ref = {
        ("long", "2pi"): t0 * 2 * (1 + 2 * e**2) / ((2 + e**2) * np.sqrt(1 - e**2)),
        ("long", "pi"): t0 / (2 * np.sqrt(1 - e**2)) * (2 + 3 * e**2 / (2 + e**2)),
        ("short", "pi"): t0 / np.sqrt(1 - e**2),
        ("short", "2pi"): t0 / np.sqrt(1 - e**2),
    }
    for (model, film), t_ref in ref.items():
        t = np.asarray(jb.friction_torque(jnp.asarray(e), OMEGA, MU, bearing(model, film)))
        np.testing.assert_allclose(t, t_ref, rtol=1e-12)


@pytest.mark.parametrize("film", ["pi", "2pi"])
def test_long_friction_by_shear_quadrature(film):
    """Torque on the journal = R^2 L int (mu U/h + (h/2R) dp/dpsi) dpsi, Sommerfeld pressure."""
    b = bearing("long", film)
    for w in (500.0, 4000.0):
        sol = jb.solve(jnp.array([0.0, -w]), OMEGA, MU, b)
        psi, h, p, _ = long_pressure(np.asarray(sol.offset), OMEGA)
        if film == "pi":
            p = np.maximum(p, 0.0)  # the ruptured zone carries no pressure
        # int h dp = -int p dh (p is continuous and periodic), second-order accurate here
        dh = np.gradient(h, psi)
        t = (
            R**2
            * L
            * (integrate.trapezoid(MU * U / h, psi) - integrate.trapezoid(p * dh, psi) / (2 * R))
        )
        assert float(sol.friction_torque) == pytest.approx(t, rel=1e-6)


def test_finite_length_scales_the_pressure_part_of_the_torque():
    e = jnp.asarray([0.2, 0.6, 0.9])
    for film in ("pi", "2pi"):
        t_inf = jb.friction_torque(e, OMEGA, MU, bearing("long", film, False))
        t_fin = jb.friction_torque(e, OMEGA, MU, bearing("long", film, True))
        t_cou = jb.friction_torque(e, OMEGA, MU, bearing("short", film))
        pi_f = jb.finite_length_factor(e, bearing())
        np.testing.assert_allclose(
            np.asarray(t_fin - t_cou), np.asarray(pi_f * (t_inf - t_cou)), rtol=1e-12
        )


# ---------------------------------------------------------------------------------------------
# gradients (implicit function theorem) against central differences


def _outputs(x, model, film, corr):
    """(eps, friction torque) from solve, as functions of x = (W, C, mu, L)."""
    w, c, mu, length = x[0], x[1], x[2], x[3]
    b = bearing(model, film, corr, c=c, length=length)
    sol = jb.solve(jnp.stack([w, jnp.zeros_like(w)]), OMEGA, mu, b)
    return jnp.stack([sol.eccentricity_ratio, sol.friction_torque])


_jacobian = jax.jit(jax.jacrev(_outputs), static_argnums=(1, 2, 3))  # reverse mode, as grad


@pytest.mark.parametrize("model,film,corr", COMBOS_CORR)
def test_gradients_match_finite_differences(model, film, corr):
    """Reverse-mode derivatives of eps and torque w.r.t. W, C, mu, L vs central differences."""
    for w0 in (300.0, 3000.0):  # moderate and high eccentricity
        x0 = np.array([w0, C, MU, L])
        jac = np.asarray(_jacobian(jnp.asarray(x0), model, film, corr))
        for i in range(4):
            dx = np.zeros(4)
            dx[i] = 1e-6 * x0[i]
            plus = np.asarray(_outputs(jnp.asarray(x0 + dx), model, film, corr))
            minus = np.asarray(_outputs(jnp.asarray(x0 - dx), model, film, corr))
            fd = (plus - minus) / (2 * dx[i])
            np.testing.assert_allclose(jac[:, i], fd, rtol=1e-6, atol=0)


def test_second_derivative_and_plain_grad():
    b = bearing("short", "pi")

    def eps(w):
        return jb.eccentricity_from_load(w, OMEGA, MU, b)

    g = jax.grad(eps)
    assert float(g(3000.0)) == pytest.approx(
        float((eps(3000.003) - eps(2999.997)) / 0.006), rel=1e-6
    )
    d2 = float(jax.jit(jax.grad(g))(3000.0))
    fd2 = float((g(3000.3) - g(2999.7)) / 0.6)
    assert d2 == pytest.approx(fd2, rel=1e-5)


def test_zero_load_is_smooth():
    b = bearing("short", "pi")
    assert float(jb.eccentricity_from_load(0.0, OMEGA, MU, b)) == 0.0
    slope = float(jax.grad(lambda w: jb.eccentricity_from_load(w, OMEGA, MU, b))(0.0))
    small = 1e-3
    assert slope == pytest.approx(
        float(jb.eccentricity_from_load(small, OMEGA, MU, b)) / small, rel=1e-9
    )
    sol = jb.solve(jnp.zeros(2), OMEGA, MU, b)
    assert float(sol.eccentricity_ratio) == 0.0
    assert np.all(np.asarray(sol.offset) == 0.0)
    assert float(sol.min_film) == pytest.approx(C)
    assert int(sol.result) == jb.OK
    grads = jax.grad(lambda f: jb.solve(f, OMEGA, MU, b).friction_torque)(jnp.zeros(2))
    assert np.all(np.isfinite(np.asarray(grads)))


def test_overload_is_flagged_not_clipped():
    b = bearing("short", "pi")
    w_max = float(jb.load_capacity(0.995, OMEGA, MU, b))
    for w in (1.01 * w_max, 1e3 * w_max, 1e30):
        sol = jb.solve(jnp.array([w, 0.0]), OMEGA, MU, b)
        eps = float(sol.eccentricity_ratio)
        assert int(sol.result) == jb.OVERLOADED
        assert 0.995 < eps <= 1.0 and math.isfinite(eps)
        assert float(sol.min_film) > 0
        assert math.isfinite(float(sol.friction_torque))
        if w < 1e20:
            assert float(jb.load_capacity(eps, OMEGA, MU, b)) == pytest.approx(w, rel=1e-8)
    below = jb.solve(jnp.array([0.99 * w_max, 0.0]), OMEGA, MU, b)
    assert int(below.result) == jb.OK
    assert int(jb.solve(jnp.array([w_max * 0.99, 0]), OMEGA, MU, b, eps_max=0.9).result) == 1


def test_from_spec(reference_pumps):
    for pump in reference_pumps.values():
        spec = pump.bearings
        b = jb.JournalBearing.from_spec(spec)
        assert (b.model, b.film, b.finite_length_correction) == (
            spec.model,
            spec.film,
            spec.finite_length_correction,
        )
        assert float(b.diameter) == float(spec.journal_diameter)
        assert float(b.clearance) == float(spec.radial_clearance)
        sol = jb.solve(jnp.array([0.0, -2000.0]), OMEGA, MU, b)
        assert 0 < float(sol.eccentricity_ratio) < 1
    with pytest.raises(ValueError, match="model"):
        jb.JournalBearing(D, L, C, model="medium")
    with pytest.raises(ValueError, match="film"):
        jb.JournalBearing(D, L, C, film="half")


# ---------------------------------------------------------------------------------------------
# command line

ARGS = (
    "--load-N 2000 --speed-rpm 1500 --viscosity-Pa-s 0.03 --diameter-mm 20 --length-mm 15 "
    "--clearance-mm 0.02"
).split()


def test_bearing_report_values():
    from gpjax_pump.cli.bearing import bearing_report

    for model, film, corr in (("short", "pi", False), ("long", "2pi", True)):
        r = bearing_report(2000, 1500, 0.03, 20, 15, 0.02, model, film)
        sol = jb.solve(jnp.array([2000.0, 0.0]), OMEGA, MU, bearing(model, film, corr))
        eps = float(sol.eccentricity_ratio)
        assert r["eccentricity_ratio"] == pytest.approx(eps, rel=1e-12)
        assert r["attitude_deg"] == pytest.approx(math.degrees(float(sol.attitude_angle)))
        assert r["min_film_mm"] == pytest.approx(0.02 * (1 - eps), rel=1e-10)
        assert r["friction_torque_Nm"] == pytest.approx(float(sol.friction_torque), rel=1e-10)
        n = 1500 / 60  # rev/s
        assert r["sommerfeld_number"] == pytest.approx((R / C) ** 2 * MU * n * L * D / 2000.0)
        assert r["overloaded"] is False
        assert (r["model"], r["film"], r["load_N"], r["speed_rpm"]) == (model, film, 2000, 1500)
    zero = bearing_report(0, 1500, 0.03, 20, 15, 0.02)
    assert zero["eccentricity_ratio"] == 0.0 and zero["sommerfeld_number"] is None
    assert zero["friction_torque_Nm"] == pytest.approx(zero["petroff_torque_Nm"])
    assert bearing_report(1e7, 1500, 0.03, 20, 15, 0.02)["overloaded"] is True
    json.dumps(zero, allow_nan=False)


def _parser():
    from gpjax_pump.cli import bearing as cli_bearing

    parser = argparse.ArgumentParser(prog="gpjax-pump")
    sub = parser.add_subparsers(dest="command", required=True)
    cli_bearing.register(sub)
    return parser


@pytest.mark.parametrize(
    "option,value",
    [
        ("--speed-rpm", "0"),
        ("--viscosity-Pa-s", "-1"),
        ("--diameter-mm", "nan"),
        ("--length-mm", "0"),
        ("--clearance-mm", "-0.01"),
        ("--load-N", "-5"),
        ("--clearance-mm", "15"),
        ("--eps-max", "1.5"),
    ],
)
def test_bad_values_name_the_option(option, value):
    from gpjax_pump.cli.common import UsageError

    argv = [*ARGS, "--eps-max", "0.995"]
    argv[argv.index(option) + 1] = value
    args = _parser().parse_args(["bearing", *argv])
    with pytest.raises(UsageError, match=option) as info:
        args.handler(args)
    assert "\n" not in str(info.value)


def test_registered_parser_runs(capsys):
    args = _parser().parse_args(["bearing", *ARGS, "--model", "long", "--json"])
    assert args.handler(args) == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "eccentricity_ratio",
        "attitude_deg",
        "min_film_mm",
        "friction_torque_Nm",
        "load_N",
        "speed_rpm",
        "sommerfeld_number",
        "overloaded",
        "model",
        "film",
    ):
        assert key in out
    assert out["model"] == "long" and out["finite_length_correction"] is True
    with pytest.raises(SystemExit) as exc:  # argparse: not a number
        _parser().parse_args(["bearing", *ARGS[:-1], "abc"])
    assert exc.value.code == 2


def test_main_bearing_command(capsys, monkeypatch):
    """Through the framework's main(): JSON output, exit 0; a bad value gives one line, exit 2."""
    import gpjax_pump.cli as cli

    if "bearing" not in cli.COMMANDS:  # until the framework lists it, plug it in for this test
        monkeypatch.setattr(cli, "COMMANDS", (*cli.COMMANDS, "bearing"))
    assert cli.main(["--no-cache", "bearing", *ARGS, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert 0 < out["eccentricity_ratio"] < 1 and out["overloaded"] is False
    bad = list(ARGS)
    bad[bad.index("--speed-rpm") + 1] = "-1500"
    assert cli.main(["--no-cache", "bearing", *bad]) == 2
    err = capsys.readouterr().err
    assert "--speed-rpm" in err and len(err.strip().splitlines()) == 1
    assert cli.main(["--no-cache", "bearing", *ARGS[:-2]]) == 2  # --clearance-mm missing
