"""Steady hydrodynamic journal bearings: a fixed bushing under a steady load (thesis §3.5, §4).

Each gear of the pump runs in two identical plain journal bearings. Everything here is **per
bearing**: the caller gives each bearing its share of the gear's mean force (half of it) and adds
the two friction torques. SI units throughout (m, N, Pa s, rad/s, N m).

Symbols: ``D`` journal diameter (``R = D/2``), ``L`` bearing length, ``C`` radial clearance,
``eps = e/C`` the eccentricity ratio, ``phi`` the attitude angle (between the load line and the
line of centres), ``U = |omega| R`` the journal surface speed, ``mu`` the viscosity.

The omega-bar convention (Booker's mobility method, thesis Eq. 162)
-----------------------------------------------------------------
Booker writes the Reynolds equation with ``omega_bar = (omega_journal + omega_bearing)/2 -
omega_load``, the mean surface speed relative to the load. For a fixed bushing
(``omega_bearing = 0``) and a steady load (``omega_load = 0``)::

    omega_bar = |omega| / 2.

The steady mobility equations (Eq. 184, 186, 189, 191) are then all of the form (Eq. 195)::

    F (C/R)^2 / (omega_bar mu L D) = f(eps, L/D).

Check with the short pi film, Eq. 191: ``F = f omega_bar mu L D (R/C)^2`` with
``f = eps (L/D)^2 / (1-eps^2)^2 sqrt(pi^2 (1-eps^2) + 16 eps^2)`` gives
``(L^2/(4R^2)) (omega/2) mu L (2R) (R^2/C^2) = mu (omega R) L^3 / (4 C^2)``, i.e. Ocvirk's

    W = mu U L^3/(4 C^2) * eps/(1-eps^2)^2 * sqrt(pi^2 (1-eps^2) + 16 eps^2).

With ``omega_bar = omega`` instead, every load would come out twice too large (the slip the model
map warns about). The same check holds for the long (Sommerfeld, Guembel) and short 2pi forms;
the tests compare all four with closed forms written independently.

The four load functions f(eps, L/D) (``load_number``)
------------------------------------------------------
* long, 2pi (full Sommerfeld, Eq. 184): ``12 pi eps / ((2+eps^2) sqrt(1-eps^2)) * Pi``, phi = pi/2.
* long, pi (Guembel / half Sommerfeld, Eq. 186):
  ``6 eps sqrt(pi^2 (1-eps^2) + 4 eps^2) / ((2+eps^2)(1-eps^2)) * Pi``,
  ``tan phi = pi sqrt(1-eps^2) / (2 eps)`` (Eq. 185).
* short, 2pi (full Ocvirk, Eq. 189): ``2 pi eps (L/D)^2 / (1-eps^2)^(3/2)``, phi = pi/2.
* short, pi (Ocvirk, Eq. 191): ``eps (L/D)^2 sqrt(pi^2 (1-eps^2) + 16 eps^2) / (1-eps^2)^2``,
  ``tan phi = pi sqrt(1-eps^2) / (4 eps)`` (Eq. 190).

The short-bearing forms follow from the Ocvirk pressure (Eq. 167) with ``J_3^{20}(0, 2pi) =
pi/(1-eps^2)^(3/2)``, ``J_3^{20}(0, pi) = pi/(2 (1-eps^2)^(3/2))`` and ``J_3^{11}(0, pi) =
-2 eps/(1-eps^2)^2``: ``F sin(phi) = 2 (L/D)^2 eps J_3^{20}``, ``F cos(phi) = -2 (L/D)^2 eps
J_3^{11}`` in the units of Eq. 195.

Booker's finite-length factor ``Pi = 1 - tanh(x)/x``, ``x = lambda L/D`` (Eq. 174), multiplies the
long-bearing loads when ``finite_length_correction`` is set (``Pi = 1`` otherwise, the infinitely
long bearing). It is the z-average of Warner's separable pressure ``p_inf(theta) (1 -
cosh(lambda z/R)/cosh(lambda L/D))``, so both load components (and the attitude angle) keep their
long-bearing ratio. In steady state (``eps_dot = phi_dot = 0``, so S = 0 in Eq. 175-176)

    lambda^2 = 2 (1+G)(3-G^2) / (G (5+3G)),  G = sqrt(1-eps^2)     (Eq. 187 = Eq. 178 at phi = pi/2)

for both films: the Ritz ratio ``int h^3 p_inf'^2 / int h^3 p_inf^2`` has integrands symmetric about
theta = pi, so the pi film (0..pi) has the same lambda as the 2pi film. At eps -> 0, lambda = 1,
which is the exact finite-length solution for a vanishing eccentricity (p ~ sin(theta) g(z),
g'' R^2 = g - 1); the tests check both facts by quadrature.

Slips in the thesis text noted here (they do not enter the steady state we use):

* Eq. 177 as printed gives ``A3/A6`` equal to **twice** Eq. 187 at S = 0 (the ``1/(2 (2+eps^2)^2)``
  in A6 should be ``1/(2+eps^2)^2``, or A1-A3 halved); Eq. 187 agrees with the Ritz ratio, so we
  use Eq. 187.
* Eq. 178's M_phi does not reduce to Eq. 184 in steady state (it gives 3 pi eps Pi / G); the
  consistent form is ``M_phi = -G (2+eps^2) sin(phi) / (12 pi Pi)``.
* Eq. 180's M_phi has ``(1-eps^2)^(5/2)``; steady state (Eq. 189, and ``J_3^{20}(0, 2pi)``)
  needs ``(1-eps^2)^(3/2)``.

Friction torque (``friction_torque``, Eq. 134/136/138, corrected)
------------------------------------------------------------------
The thesis writes ``2 pi mu omega r^2 l / c * g(eps)``: that is a force (N), the friction force
on the journal surface. The torque is one factor R more; at eps = 0 it must be Petroff's
``T0 = 2 pi mu omega R^3 L / C``. Derivation: the shear on the journal is ``mu U/h + (h/2R)
dp/dtheta``, so ``T = R^2 L int (mu U/h) dtheta + (e/2) W sin(phi) = T0/sqrt(1-eps^2) + (e/2) W
sin(phi)``. With the Sommerfeld load (W sin(phi) = W) this is Eq. 134 times R::

    long 2pi: T = T0 * 2 (1+2 eps^2) / ((2+eps^2) sqrt(1-eps^2))
    long pi:  T = T0 * (2 + 3 eps^2/(2+eps^2)) / (2 sqrt(1-eps^2))          (Eq. 136 times R)
    short:    T = T0 / sqrt(1-eps^2)                                         (Eq. 138 times R)

(the Couette shear is taken over the full 2 pi in both films, as the thesis does). With the
finite-length factor the pressure part ``(e/2) W sin(phi)`` is scaled by the same Pi as the load;
with ``Pi = 1`` the thesis forms are recovered exactly. For the short bearing the thesis keeps only
the Couette part; the dropped ``(e/2) W sin(phi)`` is ``(L/D)^2 eps^2 / (4 (1-eps^2))`` of it,
of the order the short-bearing approximation already neglects. The thesis's factor 2 (two
bearings per gear) and its sign (opposing the rotation) are left to the caller: the torque here
is the magnitude for one bearing.

Geometry of the solution (``solve``, thesis Eq. 193-194, Fig. 82)
-----------------------------------------------------------------
``force_xy`` is the force acting ON the journal from the gear side (the gear's mean force share).
The film force on the journal balances it, so it points against the load; the film carries load
where it is thin, so the journal centre moves **toward the load**: the minimum film lies on the
load side, turned by the attitude angle in the sense of rotation::

    offset = eps C [cos(phi_F + s phi), sin(phi_F + s phi)],  phi_F = atan2(F_y, F_x),
    s = sign(omega)  (+1 counter-clockwise: the driving gear; -1 clockwise: the driven gear).

The offset is the journal centre relative to the bushing centre; the minimum film ``C (1-eps)``
sits in the offset's direction. (Check: with the CCW journal at offset (e, 0), the short pi-film
pressure is positive on ``-pi < psi < 0``, and the film force on the journal is
``(-2 eps/(1-eps^2)^2, +pi/(2 (1-eps^2)^(3/2)))`` times a positive constant, so the load is at
``-phi``: offset = load direction turned by +phi. The tests check this by quadrature of the
Reynolds pressure in absolute coordinates, for both senses of rotation.)

Solving for the eccentricity
----------------------------
``f`` rises monotonically from 0 (``f ~ a eps``) to infinity (``f ~ b (1-eps)^(-k)``,
k = 1/2, 1, 3/2, 2 for long 2pi, long pi, short 2pi, short pi). In the logit variable
``u = log(eps/(1-eps))`` both asymptotes of ``log f`` are straight lines (slope 1 at eps -> 0,
slope k at eps -> 1), so a bracketed Newton iteration on ``log f(u) - log target``, started where
the governing asymptote crosses the target (the lower line for k <= 1, the upper one for k > 1),
converges in a handful of steps for any load. We run a fixed ``NEWTON_ITERATIONS = 12``; the tests
show that 5 already reach the fixed point to rounding for targets from 1e-300 to 1e+300 and L/D
from 0.01 to 100, all models (targets beyond ``f(1 - e^-745)`` stop at that bound: eps = 1 to
rounding, an overload). ``1 - eps`` is carried as ``log sigmoid(-u)``, so the minimum film stays
accurate when eps rounds to 1. The solve is a ``jax.custom_jvp``: ``du = (d log target -
d_{L/D} log f dLD) / d_u log f`` (implicit function theorem), never unrolled. Zero load gives
eps = 0 with the slope ``d eps/d target = 1/f'(0)``.

Everything broadcasts over its array arguments and works under ``jit``, ``vmap`` and ``grad``.
"""

from __future__ import annotations

import functools
import inspect
import math

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import lax

__all__ = [
    "MODELS",
    "FILMS",
    "OK",
    "OVERLOADED",
    "NEWTON_ITERATIONS",
    "JournalBearing",
    "BearingSolution",
    "omega_bar",
    "finite_length_factor",
    "load_number",
    "attitude_angle",
    "load_capacity",
    "sommerfeld_number",
    "eccentricity_from_load",
    "log_load_number_of_logit",
    "newton_logit",
    "friction_torque",
    "petroff_torque",
    "solve",
]

Array = jax.Array

MODELS = ("short", "long")
FILMS = ("pi", "2pi")

OK = 0
OVERLOADED = 1

NEWTON_ITERATIONS = 12  # measured: 5 reach the fixed point to rounding (see tests)
_U_LO = -800.0  # logit bounds: eps = e^-800 (any positive target) ... 1 - eps = e^-745
_U_HI = 745.0
_CF_DEPTH = 7
_U_REF = 40.0  # a point deep in the eps -> 1 asymptote, for the starting guess
_K_ASYMPTOTE = {
    ("long", "2pi"): 0.5,
    ("long", "pi"): 1.0,
    ("short", "2pi"): 1.5,
    ("short", "pi"): 2.0,
}


def _as_float(x) -> Array:
    return jnp.asarray(x, dtype=float)


def _jit_floats(fn):
    """``jax.jit`` with every non-Module argument made a float64 array first.

    Python floats and arrays then hit the same compiled function (jit keys on weak types), so
    mixing ``solve(f, 150.0, ...)`` and ``solve(f, jnp.asarray(150.0), ...)`` compiles once; so
    do calls with and without a defaulted argument.
    """
    jitted = jax.jit(fn)
    signature = inspect.signature(fn)

    def convert(a):
        return a if isinstance(a, eqx.Module) else _as_float(a)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()  # defaults passed explicitly: one signature, one compilation
        return jitted(*(convert(a) for a in bound.args))

    return wrapper


class JournalBearing(eqx.Module):
    """One plain journal bearing: fixed bushing, rotating journal (thesis Fig. 78).

    Attributes:
        diameter: journal diameter D [m] (``R = D/2`` enters every formula).
        length: axial length L [m].
        clearance: radial clearance C = r_bearing - r_shaft [m].
        model: ``"short"`` (Ocvirk) or ``"long"`` (Sommerfeld).
        film: ``"pi"`` (Guembel, ruptured: positive pressure only) or ``"2pi"`` (full film).
        finite_length_correction: multiply the long solution by Booker's Pi (Eq. 174); with
            False, Pi = 1 (the infinitely long bearing). Ignored by the short model.
    """

    diameter: Array = eqx.field(converter=_as_float)
    length: Array = eqx.field(converter=_as_float)
    clearance: Array = eqx.field(converter=_as_float)
    model: str = eqx.field(static=True, default="short")
    film: str = eqx.field(static=True, default="pi")
    finite_length_correction: bool = eqx.field(static=True, default=True)

    def __check_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"bearing model must be one of {MODELS}, got {self.model!r}")
        if self.film not in FILMS:
            raise ValueError(f"bearing film must be one of {FILMS}, got {self.film!r}")

    @property
    def radius(self) -> Array:
        return 0.5 * self.diameter

    @property
    def length_ratio(self) -> Array:
        """L/D."""
        return self.length / self.diameter

    @classmethod
    def from_spec(cls, spec) -> JournalBearing:
        """From a :class:`gpjax_pump.pump.model.Bearings` (the pump's four identical bearings)."""
        return cls(
            diameter=spec.journal_diameter,
            length=spec.length,
            clearance=spec.radial_clearance,
            model=spec.model,
            film=spec.film,
            finite_length_correction=bool(spec.finite_length_correction),
        )


class BearingSolution(eqx.Module):
    """Steady equilibrium of one bearing under one load.

    Attributes:
        eccentricity_ratio: eps = e/C (the true value, also when overloaded).
        attitude_angle: phi [rad], between the load and the line of centres (>= 0).
        offset: journal centre minus bushing centre, shape ``(..., 2)`` [m].
        min_film: ``C (1 - eps)`` [m] (computed from ``1 - eps`` directly, so accurate near 1).
        friction_torque: friction torque magnitude on the journal, one bearing [N m].
        load: load magnitude [N].
        result: ``OK`` (0) or ``OVERLOADED`` (1: eps > eps_max, the film cannot carry the load).
    """

    eccentricity_ratio: Array
    attitude_angle: Array
    offset: Array
    min_film: Array
    friction_torque: Array
    load: Array
    result: Array


# ------------------------------------------------------------------------------------------------
# dimensionless functions of (eps, log(1 - eps)); log_q = log(1 - eps) is carried separately so
# that eps -> 1 keeps full precision when the solver supplies it.


def omega_bar(omega) -> Array:
    """Booker's mean surface speed relative to the load, fixed bushing, steady load: |omega|/2."""
    return 0.5 * jnp.abs(_as_float(omega))


def _log_1m_eps2(eps, log_q):
    """log(1 - eps^2) = log(1 - eps) + log(1 + eps)."""
    return log_q + jnp.log1p(eps)


def _finite_length_factor(log_1me2, ld):
    """Booker's Pi (Eq. 174) with the steady lambda of Eq. 187, from log(1 - eps^2) and L/D."""
    g = jnp.maximum(jnp.exp(0.5 * log_1me2), 1e-100)  # floor: Pi = 1 to rounding there
    lam2 = 2.0 * (1.0 + g) * (3.0 - g * g) / (g * (5.0 + 3.0 * g))
    x = jnp.sqrt(lam2) * ld
    return _one_minus_tanhc(x)


def _one_minus_tanhc(x):
    """1 - tanh(x)/x for x >= 0, accurate to rounding also where the difference cancels.

    For x < 1, Lambert's continued fraction tanh(x) = x/(1 + x^2/(3 + x^2/(5 + ...))) gives
    1 - tanh(x)/x = y/(1 + y) with y = x^2/(3 + x^2/(5 + ...)): all terms positive, no
    cancellation (depth 7 is exact to rounding for x <= 1: 3e-16 against 50-digit arithmetic).
    """
    small = x < 1.0
    xs = jnp.where(small, 1.0, x)
    direct = 1.0 - jnp.tanh(xs) / xs
    x2 = jnp.where(small, x, 0.0) ** 2  # keeps the unused branch (and its gradient) finite
    tail = jnp.full_like(x2, 2.0 * _CF_DEPTH + 3.0)
    for k in range(_CF_DEPTH, 0, -1):
        tail = (2.0 * k + 1.0) + x2 / tail
    y = x2 / tail
    return jnp.where(small, y / (1.0 + y), direct)


def _log_r(eps, log_q, ld, model, film, corr):
    """log(f(eps)/eps): smooth and finite on [0, 1), +inf at eps = 1."""
    l1e2 = _log_1m_eps2(eps, log_q)
    one_m_e2 = jnp.exp(l1e2)
    e2 = eps * eps
    if model == "long":
        if film == "2pi":  # Eq. 184
            out = math.log(12.0 * math.pi) - jnp.log(2.0 + e2) - 0.5 * l1e2
        else:  # Eq. 186
            out = (
                math.log(6.0)
                - jnp.log(2.0 + e2)
                - l1e2
                + 0.5 * jnp.log(math.pi**2 * one_m_e2 + 4.0 * e2)
            )
        if corr:
            out = out + jnp.log(_finite_length_factor(l1e2, ld))
        else:
            out = out + jnp.zeros_like(ld)
        return out
    log_ld2 = 2.0 * jnp.log(ld)
    if film == "2pi":  # Eq. 189
        return math.log(2.0 * math.pi) + log_ld2 - 1.5 * l1e2
    # Eq. 191
    return log_ld2 - 2.0 * l1e2 + 0.5 * jnp.log(math.pi**2 * one_m_e2 + 16.0 * e2)


def _attitude(eps, log_q, model, film):
    if film == "2pi":  # Eq. 183, 188
        return jnp.full(jnp.shape(eps), 0.5 * math.pi) + 0.0 * eps
    g = jnp.exp(0.5 * _log_1m_eps2(eps, log_q))
    denom = 2.0 if model == "long" else 4.0  # Eq. 185, 190
    return jnp.arctan2(math.pi * g, denom * eps)


def log_load_number_of_logit(u, ld, model, film, corr):
    """log f(eps, L/D) at eps = sigmoid(u), the function the eccentricity solve inverts.

    ``ld`` is L/D; ``model``, ``film`` and ``corr`` (the finite-length correction) are a
    bearing's static settings. Written in u so that both ends stay exact: log eps as
    ``log_sigmoid(u)``, 1 - eps as ``log_sigmoid(-u)``.
    """
    eps = jax.nn.sigmoid(u)
    log_q = jax.nn.log_sigmoid(-u)
    return jax.nn.log_sigmoid(u) + _log_r(eps, log_q, ld, model, film, corr)


# ------------------------------------------------------------------------------------------------
# public dimensionless functions


@_jit_floats
def finite_length_factor(eps, bearing: JournalBearing) -> Array:
    """Booker's Pi(eps, L/D) of Eq. 174/187 (in (0, 1); -> 1 as L/D -> infinity)."""
    eps = _as_float(eps)
    return _finite_length_factor(_log_1m_eps2(eps, jnp.log1p(-eps)), bearing.length_ratio)


@_jit_floats
def load_number(eps, bearing: JournalBearing) -> Array:
    """f(eps, L/D) = F (C/R)^2 / (omega_bar mu L D) of Eq. 195 for the bearing's model and film."""
    eps = _as_float(eps)
    b = bearing
    return eps * jnp.exp(
        _log_r(eps, jnp.log1p(-eps), b.length_ratio, b.model, b.film, b.finite_length_correction)
    )


@_jit_floats
def attitude_angle(eps, bearing: JournalBearing) -> Array:
    """Attitude angle phi [rad] (Eq. 183/185/188/190): pi/2 for 2pi films, -> pi/2 at eps -> 0."""
    eps = _as_float(eps)
    return _attitude(eps, jnp.log1p(-eps), bearing.model, bearing.film)


def _load_scale(omega, mu, bearing):
    """omega_bar mu L D (R/C)^2: the load per unit load number [N]."""
    b = bearing
    return omega_bar(omega) * _as_float(mu) * b.length * b.diameter * (b.radius / b.clearance) ** 2


@_jit_floats
def load_capacity(eps, omega, mu, bearing: JournalBearing) -> Array:
    """Load W [N] the film carries at eccentricity ratio eps, speed omega [rad/s], viscosity mu."""
    return load_number(eps, bearing) * _load_scale(omega, mu, bearing)


@_jit_floats
def sommerfeld_number(W, omega, mu, bearing: JournalBearing) -> Array:
    """Raimondi-Boyd S = (R/C)^2 mu N / P, N = |omega|/(2 pi) [rev/s], P = W/(L D) (= 1/(pi f))."""
    b = bearing
    n = jnp.abs(_as_float(omega)) / (2.0 * math.pi)
    return (b.radius / b.clearance) ** 2 * _as_float(mu) * n * b.length * b.diameter / W


# ------------------------------------------------------------------------------------------------
# the inversion


@functools.partial(jax.jit, static_argnums=(2, 3, 4), static_argnames=("iterations", "history"))
def newton_logit(log_t, ld, model, film, corr, iterations=NEWTON_ITERATIONS, history=False):
    """The logit u = log(eps / (1 - eps)) with :func:`log_load_number_of_logit` = ``log_t``.

    A bracketed Newton iteration, ``iterations`` steps whatever the convergence, on u in
    [-800, 745] (eps from e^-800 up to 1 - e^-745), started where the governing asymptote of
    log f crosses ``log_t`` (module docstring). Arguments as for
    :func:`log_load_number_of_logit`, broadcast together; with ``history`` it returns every
    iterate, shape ``(iterations, ...)``, instead of the last. Its derivatives would follow the
    iterations; :func:`eccentricity_from_load` and :func:`solve` take theirs from the implicit
    function theorem instead.
    """
    log_t, ld = jnp.broadcast_arrays(_as_float(log_t), _as_float(ld))

    def g(u):
        return log_load_number_of_logit(u, ld, model, film, corr) - log_t

    # starting point: where the two straight asymptotes of log f(u) cross log_t
    u_small = log_t - _log_r(jnp.zeros_like(ld), jnp.zeros_like(ld), ld, model, film, corr)
    k = _K_ASYMPTOTE[(model, film)]
    u_ref = jnp.full_like(ld, _U_REF)
    u_large = u_ref + (log_t - log_load_number_of_logit(u_ref, ld, model, film, corr)) / k
    u_small = jnp.clip(u_small, _U_LO, _U_HI)
    u_large = jnp.clip(u_large, _U_LO, _U_HI)
    # log f follows the lower of the two lines for k <= 1 and the upper one for k > 1
    u0 = jnp.maximum(u_small, u_large) if k <= 1 else jnp.minimum(u_small, u_large)
    u0 = jnp.where(jnp.isnan(u0), 0.0, u0)
    lo0 = jnp.full_like(u0, _U_LO)
    hi0 = jnp.full_like(u0, _U_HI)
    ones = jnp.ones_like(u0)

    def body(_, state):
        u, lo, hi = state
        val, der = jax.jvp(g, (u,), (ones,))
        lo = jnp.where(val < 0, u, lo)
        hi = jnp.where(val > 0, u, hi)
        un = u - val / der
        bad = (un < lo) | (un > hi) | ~jnp.isfinite(un)
        un = jnp.where(bad, 0.5 * (lo + hi), un)
        return un, lo, hi

    if history:

        def scan_body(state, _):
            new = body(0, state)
            return new, new[0]

        _, us = lax.scan(scan_body, (u0, lo0, hi0), None, length=iterations)
        return us
    u, _, _ = lax.fori_loop(0, iterations, body, (u0, lo0, hi0))
    return u


@functools.partial(jax.custom_jvp, nondiff_argnums=(2, 3, 4))
def _solve_logit(log_t, ld, model, film, corr):
    return newton_logit(log_t, ld, model, film, corr)


@_solve_logit.defjvp
def _solve_logit_jvp(model, film, corr, primals, tangents):
    log_t, ld = primals
    dlog_t, dld = tangents
    u = _solve_logit(log_t, ld, model, film, corr)  # no stop_gradient: higher orders need it
    _, dfdu = jax.jvp(
        lambda uu: log_load_number_of_logit(uu, ld, model, film, corr), (u,), (jnp.ones_like(u),)
    )
    _, dfdld = jax.jvp(lambda ll: log_load_number_of_logit(u, ll, model, film, corr), (ld,), (dld,))
    return u, (dlog_t - dfdld) / dfdu


def _eps_from_target(target, ld, model, film, corr):
    """(eps, log(1 - eps)) with f(eps) = target >= 0; target = 0 gives eps = 0, slope 1/f'(0)."""
    target = _as_float(target)
    ld = _as_float(ld)
    pos = target > 0
    t_safe = jnp.where(pos, target, 1.0)
    u = _solve_logit(jnp.log(t_safe), ld, model, film, corr)
    slope0 = jnp.exp(_log_r(jnp.zeros_like(ld), jnp.zeros_like(ld), ld, model, film, corr))
    eps_lin = target / slope0  # exact value (0) and slope at zero load
    eps = jnp.where(pos, jax.nn.sigmoid(u), eps_lin)
    lin_safe = jnp.where(pos, 0.0, eps_lin)
    log_q = jnp.where(pos, jax.nn.log_sigmoid(-u), jnp.log1p(-lin_safe))
    return eps, log_q


def _eccentricity(W, omega, mu, bearing):
    b = bearing
    target = _as_float(W) / _load_scale(omega, mu, b)
    return _eps_from_target(target, b.length_ratio, b.model, b.film, b.finite_length_correction)


@_jit_floats
def eccentricity_from_load(W, omega, mu, bearing: JournalBearing) -> Array:
    """Eccentricity ratio eps carrying the load magnitude W >= 0 [N] (inverse of load_capacity).

    Solves f(eps) = W (C/R)^2 / (omega_bar mu L D). Finite for every finite load (eps -> 1 as
    W -> infinity); compare with an ``eps_max`` (see :func:`solve`) to flag an overload.
    Differentiable in W, omega, mu and the bearing's dimensions by the implicit function theorem.
    """
    return _eccentricity(W, omega, mu, bearing)[0]


# ------------------------------------------------------------------------------------------------
# friction


@_jit_floats
def petroff_torque(omega, mu, bearing: JournalBearing) -> Array:
    """Petroff's concentric-journal torque 2 pi mu |omega| R^3 L / C [N m]."""
    b = bearing
    return (
        2.0 * math.pi * _as_float(mu) * jnp.abs(_as_float(omega)) * b.radius**3 * b.length
    ) / b.clearance


def _friction(eps, log_q, omega, mu, bearing):
    b = bearing
    t0 = petroff_torque(omega, mu, b)
    l1e2 = _log_1m_eps2(eps, log_q)
    inv_g = jnp.exp(-0.5 * l1e2)
    couette = t0 * inv_g
    if b.model == "short":  # Eq. 138 (times R)
        return couette
    e2 = eps * eps
    # pressure part (e/2) W sin(phi): Eq. 134 / Eq. 136 minus the Couette part, in units of T0
    share = 3.0 if b.film == "2pi" else 1.5
    pressure = share * e2 * inv_g / (2.0 + e2)
    if b.finite_length_correction:
        pressure = pressure * _finite_length_factor(l1e2, b.length_ratio)
    return couette + t0 * pressure


@_jit_floats
def friction_torque(eps, omega, mu, bearing: JournalBearing) -> Array:
    """Friction torque magnitude on the journal of one bearing [N m] (Eq. 134/136/138 times R).

    ``eps -> 0`` gives Petroff's 2 pi mu |omega| R^3 L / C. See the module docstring.
    """
    eps = _as_float(eps)
    return _friction(eps, jnp.log1p(-eps), omega, mu, bearing)


# ------------------------------------------------------------------------------------------------
# the full steady solution


@_jit_floats
def solve(force_xy, omega, mu, bearing: JournalBearing, eps_max=0.995) -> BearingSolution:
    """Steady equilibrium of one bearing under the force ``force_xy`` (shape ``(..., 2)``, N).

    ``force_xy`` acts on the journal (from the gear side); ``omega`` is the signed journal speed
    (counter-clockwise positive) [rad/s]; ``mu`` [Pa s]. The journal centre moves toward the load,
    turned by the attitude angle in the sense of rotation (module docstring, Eq. 193-194).
    An eps above ``eps_max`` is reported as it is, with ``result = OVERLOADED``.
    """
    force_xy = _as_float(force_xy)
    fx = force_xy[..., 0]
    fy = force_xy[..., 1]
    f2 = fx * fx + fy * fy
    pos = f2 > 0
    f2s = jnp.where(pos, f2, 1.0)
    mag_s = jnp.sqrt(f2s)
    load = jnp.where(pos, mag_s, 0.0)
    nx = jnp.where(pos, fx / mag_s, 1.0)
    ny = jnp.where(pos, fy / mag_s, 0.0)

    b = bearing
    eps, log_q = _eccentricity(load, omega, mu, b)
    phi = _attitude(eps, log_q, b.model, b.film)
    turn = jnp.sign(_as_float(omega)) * phi
    c, s = jnp.cos(turn), jnp.sin(turn)
    radius = eps * b.clearance
    offset = jnp.stack([radius * (nx * c - ny * s), radius * (nx * s + ny * c)], axis=-1)
    result = jnp.where(eps > eps_max, OVERLOADED, OK).astype(jnp.int32)
    return BearingSolution(
        eccentricity_ratio=eps,
        attitude_angle=phi,
        offset=offset,
        min_film=b.clearance * jnp.exp(log_q),
        friction_torque=_friction(eps, log_q, omega, mu, b),
        load=load,
        result=result,
    )
