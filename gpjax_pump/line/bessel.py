"""The laminar-flow friction factor of a pipe in oscillating flow, for complex arguments.

The dissipative transmission-line model (D'Souza and Oldenburger 1964; Stecki and Davis 1986)
writes the series impedance of a rigid pipe of radius r carrying a laminar oscillating flow as

    Z(omega) = i omega rho / (A (1 - g(kappa))),   g(kappa) = 2 J1(kappa) / (kappa J0(kappa)),

with kappa = r sqrt(-i omega / nu). JAX has no Bessel functions of a complex argument, so
:func:`friction_ratio` evaluates g from the power series where |kappa| is small and from
Hankel's asymptotic expansion where it is large (there J_n ~ H_n^(1) / 2 to exp(-sqrt(2)
|kappa|), since Im kappa < 0). The two agree to about 1e-12 where they meet; the tests compare
g with scipy's complex Bessel functions, a separate code path.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

# Where the power series hands over to the asymptotic expansion: the series' largest term is
# about exp(|kappa|) / |kappa|, so at 12 its cancellation costs about 1e-11 of double precision,
# while the asymptotic expansion's exponentially small part, exp(-sqrt(2) 12), is 4e-8 of
# J_n alone and cancels in the ratio to below 1e-14.
SWITCH = 12.0
_SERIES_TERMS = 48
_ASYMPTOTIC_TERMS = 12


def _series(x):
    """J0(x) and J1(x) by their power series (complex x, |x| <= SWITCH)."""
    q = -(x * x) / 4.0
    j0 = jnp.zeros_like(x)
    j1 = jnp.zeros_like(x)
    t0 = jnp.ones_like(x)  # (x/2)^(2m) (-1)^m / (m!)^2
    for m in range(_SERIES_TERMS):
        j0 = j0 + t0
        j1 = j1 + t0 / (m + 1)
        t0 = t0 * q / ((m + 1) ** 2)
    return j0, j1 * x / 2.0


def _hankel_sum(nu: int, x):
    """sum_k i^k a_k(nu) / x^k of Hankel's expansion of H_nu^(1)."""
    mu = 4.0 * nu * nu
    total = jnp.ones_like(x)
    term = jnp.ones_like(x)
    for k in range(1, _ASYMPTOTIC_TERMS + 1):
        term = term * (mu - (2 * k - 1) ** 2) / (k * 8.0) * 1j / x
        total = total + term
    return total


def friction_ratio(kappa):
    """g(kappa) = 2 J1(kappa) / (kappa J0(kappa)) for complex kappa with Im kappa <= 0."""
    kappa = jnp.asarray(kappa, dtype=jnp.complex128)
    small = jnp.abs(kappa) < SWITCH
    ks = jnp.where(small, kappa, SWITCH)
    kl = jnp.where(small, 2.0 * SWITCH, kappa)
    j0, j1 = _series(ks)
    g_series = 2.0 * j1 / (ks * j0)
    # H_1 / H_0 = exp(-i pi / 2) S_1 / S_0 = -i S_1 / S_0.
    ratio = -1j * _hankel_sum(1, kl) / _hankel_sum(0, kl)
    g_asym = 2.0 * ratio / kl
    return jnp.where(small, g_series, g_asym)


def womersley(radius, omega, nu):
    """kappa = r sqrt(-i omega / nu) (omega > 0)."""
    return radius * jnp.sqrt(jnp.asarray(omega, dtype=jnp.complex128) / nu) * _MINUS_I_ROOT


_MINUS_I_ROOT = complex(np.exp(-0.25j * math.pi))
