"""Plain time integration of the chamber pressures: the thesis's way to a steady state.

The thesis reached the periodic steady state by integrating revolutions from a start-up until
the pressures repeat; :mod:`.steady` solves for the orbit directly instead. This module keeps
the plain integration, as the baseline the steady solve is measured against
(``benchmarks/steady_state.py``) and for users who want a transient (a start-up, or a change of
operating point from a given state).

The independent variable is the shaft angle phi (the ODE is ds/dphi, as everywhere in the
package) and the state the log of the entrained air's absolute pressure, s = ln(p_air / P_ATM),
with :func:`.steady.to_log`/:func:`.steady.from_log`/:func:`.steady._dlog_dp` and the same
clipping of trial states: :func:`vector_field` is exactly the right-hand side of
:func:`.steady.pitch_map`, at any angle. (In the plain pressure a cavitating chamber makes the
ODE violently stiff; see :mod:`.steady`.) The integrator is diffrax's (an SDIRK, Kvaerno5 by
default, with its default VeryChord Newton and a Jacobian linearised once per step), an adaptive
PID step size controller on rtol/atol of s (atol = rtol by default: an error of 1e-6 in s is a
relative error of 1e-6 in pressure, wherever the pressure is), and output at requested angles.

Cold start (:func:`cold_start`, default ``"suction"``): every chamber and the suction volume at
the suction pressure, the delivery volume at the delivery pressure, i.e. the pump switched on
against its load; ``"guess"`` is :func:`.steady.initial_guess` (the ramp along the sealed
transit).

Nothing is silently NaN: :class:`TransientSolution` carries diffrax's RESULTS (the solve runs
with ``throw=False``) and angles a failed solve did not reach are NaN only alongside a result
that says so; :func:`transient_until_periodic` returns a code of :data:`RESULT_MESSAGES`.

Choice of the defaults (ref-8.2cc, one pitch from the orbit state, where the end must be S p0):
every solver and tolerance from 1e-6 to 1e-8 ends within the steady orbit's own error, well
under 0.1 bar, so the rest is cost. The problem needs thousands of steps per pitch whatever the
integrator (the steps spread over the whole pitch: with 24 chambers some chamber is always at a
port edge or a throat); the softer PID 0.3/0.4 of diffrax's documentation rejects 2-5x fewer
steps than a plain I controller and is the default here (except Kvaerno5 at 1e-8, where it
rejects half its steps), and Kvaerno3 is about twice as fast as Kvaerno5 at equal accuracy.
Kvaerno5 stays the default solver for the order; pass ``solver=diffrax.Kvaerno3()`` for speed.

From a cold start the transient is short: the chamber modes relax in microseconds and the
pitch-to-pitch mismatch falls by ~20x per pitch, below 1e-4 bar after about 6 pitches (half a
revolution). Below ~1e-4 bar the mismatch reaches the integrator's noise (the step sequence
differs from pitch to pitch), so a tolerance of 1e-4 bar wants rtol <= 1e-7 with scipy's LSODA
or BDF. End to end, cold start to 1e-4 bar plus one sampled pitch, the transient is about ten
times slower than the periodic solve of :mod:`.steady` at the same accuracy; both are measured
by ``benchmarks/steady_state.py``.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import units as u
from . import steady as st
from .model import Hydraulics, OperatingPoint

Array = jax.Array

# Result codes of :func:`transient_until_periodic`.
PERIODIC, MAX_REVOLUTIONS, FAILED = 0, 1, 2
RESULT_MESSAGES = {
    PERIODIC: "periodic within the tolerance",
    MAX_REVOLUTIONS: "not periodic within the revolutions allowed",
    FAILED: "the time integration failed (see the diffrax result)",
}


def vector_field(hyd: Hydraulics, op: OperatingPoint):
    """ds/dphi(phi, s) in the log-air-pressure state of :mod:`.steady` (the same right-hand
    side as :func:`.steady.pitch_map`, evaluated at any angle)."""
    f = st.log_rhs(hyd, op)
    return lambda phi, s, args=None: f(hyd.node(phi), s)


def cold_start(hyd: Hydraulics, op: OperatingPoint, kind: str = "suction"):
    """Gauge pressures (Pa) of a cold start at phi = 0.

    ``"suction"``: every chamber and the suction volume at the suction pressure, the delivery
    volume at the delivery pressure (the pump switched on against its load, as the thesis
    starts). ``"guess"``: :func:`.steady.initial_guess` (the ramp along the sealed transit).
    """
    z = hyd.teeth
    if kind == "suction":
        p = jnp.full(2 * z + 2, 1.0) * op.p_suction
        return p.at[2 * z + 1].set(op.p_delivery)
    if kind == "guess":
        return st.from_log(st.initial_guess(hyd, op), hyd.oil.vapour_floor)
    raise ValueError(f"cold start kind {kind!r}: expected 'suction' or 'guess'")


class TransientSolution(eqx.Module):
    """Result of :func:`transient`.

    ``phi``: saved angles (rad); ``p``: gauge pressures (Pa) of the 2z + 2 volumes there,
    (len(phi), 2z + 2), original chamber labels; ``result``: diffrax's RESULTS;
    ``num_steps``, ``num_accepted_steps``, ``num_rejected_steps``: from diffrax's stats.
    """

    phi: Array
    p: Array
    result: diffrax.RESULTS
    num_steps: Array
    num_accepted_steps: Array
    num_rejected_steps: Array

    @property
    def successful(self):
        return self.result == diffrax.RESULTS.successful


def _controller(rtol, atol, pcoeff, icoeff):
    return diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=pcoeff, icoeff=icoeff)


def _solve(hyd, op, s0, t0, t1, saveat, rtol, atol, solver, max_steps, pcoeff, icoeff, dt0):
    term = diffrax.ODETerm(vector_field(hyd, op))
    return diffrax.diffeqsolve(
        term,
        solver,
        t0,
        t1,
        dt0,
        s0,
        saveat=saveat,
        stepsize_controller=_controller(rtol, atol, pcoeff, icoeff),
        max_steps=max_steps,
        throw=False,
    )


def transient(
    hyd: Hydraulics,
    op: OperatingPoint,
    revolutions: float,
    p0=None,
    rtol: float = 1e-6,
    atol: float | None = None,
    solver=diffrax.Kvaerno5(),
    max_steps: int | None = None,
    save_phi=None,
    pcoeff: float = 0.3,
    icoeff: float = 0.4,
    dt0: float | None = None,
) -> TransientSolution:
    """Integrate the chamber pressures over ``revolutions`` turns from phi = 0.

    Args:
        p0: gauge pressures (Pa) of the 2z + 2 volumes at phi = 0; default :func:`cold_start`.
        rtol, atol: of the step size controller, on s = ln(p_air / P_ATM) (atol = rtol).
        solver: a diffrax solver (implicit: the problem is stiff).
        max_steps: default 20 000 per pitch (see the module notes for what a pitch needs).
        save_phi: angles (rad) to save at, in (0, 2 pi revolutions]; default the end of every
            pitch.
        pcoeff, icoeff: of diffrax's PIDController (0.3 / 0.4 by default, see the module notes).
        dt0: the first step (rad), default 1e-4 of a pitch (a cold start is stiff at once).

    Static under ``eqx.filter_jit``: ``revolutions``, ``solver``, ``max_steps`` and the Python
    floats; ``save_phi``'s length.
    """
    z = hyd.teeth
    alpha = 2.0 * np.pi / z
    w = hyd.oil.vapour_floor
    p0 = cold_start(hyd, op) if p0 is None else p0
    atol = rtol if atol is None else atol
    t1 = 2.0 * np.pi * revolutions
    if save_phi is None:
        n_save = max(int(round(revolutions * z)), 1)
        save_phi = jnp.linspace(t1 / n_save, t1, n_save)
    # diffrax wants every save time inside [t0, t1]; an angle a rounding error past t1 is t1.
    save_phi = jnp.clip(jnp.asarray(save_phi, dtype=float), 0.0, t1)
    dt0 = alpha * 1e-4 if dt0 is None else dt0
    if max_steps is None:
        max_steps = 20_000 * max(int(np.ceil(revolutions * z)), 1)
    sol = _solve(
        hyd,
        op,
        st.to_log(p0, w),
        0.0,
        t1,
        diffrax.SaveAt(ts=save_phi),
        rtol,
        atol,
        solver,
        max_steps,
        pcoeff,
        icoeff,
        dt0,
    )
    # Save times the solve did not reach (diffrax fills them with inf) are NaN; ``result``
    # says why.
    p = jnp.where(jnp.isfinite(sol.ys), st.from_log(sol.ys, w), jnp.nan)
    return TransientSolution(
        phi=save_phi,
        p=p,
        result=sol.result,
        num_steps=sol.stats["num_steps"],
        num_accepted_steps=sol.stats["num_accepted_steps"],
        num_rejected_steps=sol.stats["num_rejected_steps"],
    )


class PeriodicTransient(eqx.Module):
    """Result of :func:`transient_until_periodic`.

    ``p0``: gauge pressures (Pa) at phi = 0 (relabelled by the shift, as in :mod:`.steady`)
    after the last pitch; ``residual``: the last pitch-to-pitch mismatch max |P(p) - S p| (bar);
    ``pitches``: pitches integrated; ``num_steps``, ``num_rejected_steps``: diffrax's, summed
    over the pitches; ``result``: a code of ``RESULT_MESSAGES``; ``diffrax_result``: the last
    pitch's diffrax RESULTS.
    """

    p0: Array
    residual: Array
    pitches: Array
    num_steps: Array
    num_rejected_steps: Array
    result: Array
    diffrax_result: diffrax.RESULTS
    teeth: int = eqx.field(static=True)

    @property
    def revolutions(self):
        return self.pitches / self.teeth

    def physical_time(self, op: OperatingPoint):
        """Seconds of pump running the integration covered."""
        return self.revolutions * 2.0 * np.pi / op.speed

    @property
    def converged(self):
        return self.result == PERIODIC


def transient_until_periodic(
    hyd: Hydraulics,
    op: OperatingPoint,
    tol_bar: float = 1e-4,
    max_revolutions: float = 10.0,
    p0=None,
    rtol: float = 1e-6,
    atol: float | None = None,
    solver=diffrax.Kvaerno5(),
    max_steps: int = 100_000,
    pcoeff: float = 0.3,
    icoeff: float = 0.4,
    dt0: float | None = None,
) -> PeriodicTransient:
    """Integrate pitch by pitch from a cold start (``p0``, default :func:`cold_start`
    ``"suction"``) until the pitch-to-pitch mismatch max |P(p) - S p| is below ``tol_bar``.

    Each pitch is one diffrax solve over [0, alpha] from the relabelled state S^T s: the ODE is
    equivariant under the shift (chamber i + 1 at phi + alpha is where chamber i was at phi),
    so this is the continued integration in phi, and P, S and the mismatch are those of
    :mod:`.steady`. The step size controller restarts at ``dt0`` every pitch; ``max_steps`` is
    per pitch; the other arguments are :func:`transient`'s. The loop is a ``while_loop``
    (jit-able; ``max_revolutions`` is static, ``tol_bar`` may be traced); it stops at the
    first pitch within the tolerance, after ``max_revolutions``, or at a failed pitch.
    """
    z = hyd.teeth
    alpha = 2.0 * np.pi / z
    w = hyd.oil.vapour_floor
    S = jnp.asarray(st.shift_matrix(z))
    atol = rtol if atol is None else atol
    dt0 = alpha * 1e-4 if dt0 is None else dt0
    max_pitches = int(np.ceil(max_revolutions * z))
    p_start = cold_start(hyd, op) if p0 is None else jnp.asarray(p0, dtype=float)

    def cond(c):
        _, _, res, k, _, _, ok, _ = c
        return ok & (k < max_pitches) & (res > tol_bar)

    def body(c):
        s, p, _, k, steps, rej, _, _ = c
        sol = _solve(
            hyd,
            op,
            s,
            0.0,
            alpha,
            diffrax.SaveAt(t1=True),
            rtol,
            atol,
            solver,
            max_steps,
            pcoeff,
            icoeff,
            dt0,
        )
        s1 = sol.ys[-1]
        p1 = st.from_log(s1, w)
        res = jnp.max(jnp.abs(p1 - S @ p)) / u.BAR
        ok = (sol.result == diffrax.RESULTS.successful) & jnp.all(jnp.isfinite(p1))
        res = jnp.where(ok, res, jnp.inf)
        return (
            jnp.where(ok, S.T @ s1, s),
            jnp.where(ok, S.T @ p1, p),
            res,
            k + 1,
            steps + sol.stats["num_steps"],
            rej + sol.stats["num_rejected_steps"],
            ok,
            sol.result,
        )

    zero = jnp.asarray(0)
    init = (
        st.to_log(p_start, w),
        p_start,
        jnp.asarray(jnp.inf),
        zero,
        zero,
        zero,
        jnp.asarray(True),
        diffrax.RESULTS.successful,
    )
    s, p, res, k, steps, rej, ok, dres = jax.lax.while_loop(cond, body, init)
    result = jnp.where(~ok, FAILED, jnp.where(res <= tol_bar, PERIODIC, MAX_REVOLUTIONS))
    return PeriodicTransient(
        p0=p,
        residual=res,
        pitches=k,
        num_steps=steps,
        num_rejected_steps=rej,
        result=result,
        diffrax_result=dres,
        teeth=z,
    )


# --- for integrators outside JAX (scipy's solve_ivp in the tests and the benchmark) ------------
# Jitted once for every operating point: hyd and op are arguments, not constants.


@jax.jit
def rhs_at(phi, s, hyd, op):
    """:func:`vector_field` at one angle, jitted with the model as an argument."""
    return vector_field(hyd, op)(phi, s)


rhs_jacobian_at = jax.jit(jax.jacfwd(rhs_at, argnums=1))
rhs_jacobian_at.__doc__ = "d rhs_at / d s, jitted (for scipy's implicit methods)."


@jax.jit
def delivered_flow(phis, p, hyd, op):
    """Q_DP (m^3/s, at the suction density, as in :mod:`.results`) at angles phis for the
    pressures p (Pa), (k, 2z + 2)."""
    rho_s = hyd.oil.at(op.temperature).density(op.p_suction)
    flows = jax.vmap(lambda ph, pp: hyd.flows(ph, pp, op))(phis, p)
    return -flows["delivery_port"][:, 0] / rho_s
