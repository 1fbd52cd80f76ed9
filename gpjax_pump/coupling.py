"""The coupled steady state: chamber pressures, gear forces and journal bearings together.

The eccentricities of the gears in their bearings set the tip gaps, the effective centre
distance, the flank gap and the backlash take-up; those set the pressures, and the pressures
load the bearings. The thesis breaks this algebraic loop with delay blocks and lets the
transient settle (about five pitch periods, with no convergence test). Here the loop is a fixed
point of the four eccentricity components e = (e_x1, e_y1, e_x2, e_y2),

    e = G(e) = bearings(mean gear forces(periodic orbit(micromotion(e)))),

iterated until the largest change is below ``numerics.coupling_tol_um``, together with the
periodic orbit of the chamber pressures: each iteration integrates one pitch at the current
(orbit state, eccentricities) and takes a Newton step of the orbit and an Anderson step of the
eccentricities from it (:func:`_iterate`), so the whole coupled solve costs about as many
pitches as the bearings' fixed point needs iterations (five to ten). Near free flow, where the
almost unloaded bearings make the loop's gain large, the eccentricities take Newton steps on
the joint system instead, globalised by pseudo-transient continuation.

Gradients do not unroll the iterations: at the fixed point, de = (I - dG/de)^-1 dG/dtheta dtheta
and the orbit's ds = (S - M)^-1 dP (a custom JVP, :func:`_coupled_jvp`); the 4 x 4 Jacobian and
the parameters' tangent come from forward passes through one pitch at the answer.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

from . import bearings as jb
from .geometry.build import Geometry
from .hydraulics import steady as st
from .hydraulics.model import Micromotion, OperatingPoint, hydraulics
from .hydraulics.results import HydraulicResult, steady_result
from .mechanics.balance import MechanicsOptions, MechanicsResult, balance
from .pump.model import Pump

Array = jax.Array

# Result codes of the coupled solve. 0-2 are the hydraulic solve's own (steady.RESULT_MESSAGES).
CONVERGED = st.CONVERGED
COUPLING_MAX_ITERATIONS = 3
BEARING_OVERLOADED = 4
RESULT_MESSAGES = {
    **st.RESULT_MESSAGES,
    COUPLING_MAX_ITERATIONS: "the eccentricity coupling did not converge in the iterations allowed",
    BEARING_OVERLOADED: "a journal bearing cannot carry its load (eccentricity ratio above "
    "eps_max)",
}


class CouplingOptions(eqx.Module):
    """Convergence of the eccentricity fixed point (from ``pump.numerics`` by default)."""

    tol: float = eqx.field(static=True, default=1e-8)  # m, on the largest component change
    max_iter: int = eqx.field(static=True, default=30)
    # Relaxation pitches from the initial guess before the joint loop. One is enough: the
    # first eccentricity step moves the orbit by ~10 bar whatever the orbit's state, so more
    # (the periodic solve's three bring the guess's mismatch to ~0.03 bar) would be wasted.
    warmup: int = eqx.field(static=True, default=1)
    # When Anderson mixing hands over to the joint Newton (see :func:`_iterate`): a loop gain
    # |dG| / |de| above ``gain_limit`` along a step, or ``anderson_iter`` iterations.
    gain_limit: float = eqx.field(static=True, default=2.0)
    anderson_iter: int = eqx.field(static=True, default=10)
    # The joint Newton's first pseudo time step (in bearing settling times, so 1 is a damped
    # step halfway to Newton's) and its longest eccentricity step, a fraction of the radial
    # clearance (0.2 of 35 um: the loop gain near free flow changes several-fold over ~5 um).
    h0: float = eqx.field(static=True, default=1.0)
    step_max: float = eqx.field(static=True, default=0.2)
    # The probes' displacement for dG/de, a fraction of the radial clearance (35 nm on the
    # reference pumps: small against the micrometres over which the gain changes, large
    # against the orbit's noise, which the shared orbit state cancels in the differences).
    probe: float = eqx.field(static=True, default=1e-3)


def coupling_options_from(numerics) -> CouplingOptions:
    return CouplingOptions(
        tol=float(numerics.coupling_tol), max_iter=int(numerics.coupling_max_iter)
    )


class PumpResult(eqx.Module):
    """The coupled steady state at one operating point (SI; batch axes lead when vmapped).

    Attributes:
        hydraulic: pressures, flows and leakages (a ``HydraulicResult``).
        mechanics: forces, torques, losses and bearings (a ``MechanicsResult``).
        eccentricity: journal centre minus bushing centre of each gear, (2, 2) (m).
        coupling_iterations: iterations of the joint loop (one pitch and one evaluation of the
            bearings each) until the orbit and the eccentricities had both converged.
        coupling_change: the largest eccentricity change of the last iteration (m).
        result: a code of :data:`RESULT_MESSAGES` (0 when everything converged).
    """

    hydraulic: HydraulicResult
    mechanics: MechanicsResult
    eccentricity: Array
    coupling_iterations: Array
    coupling_change: Array
    result: Array

    @property
    def converged(self):
        return self.result == CONVERGED

    @property
    def flow(self):
        return self.hydraulic.flow

    @property
    def volumetric_efficiency(self):
        return self.hydraulic.volumetric_efficiency

    @property
    def torque(self):
        return self.mechanics.torque

    @property
    def hydromechanical_efficiency(self):
        return self.mechanics.hydromechanical_efficiency

    @property
    def overall_efficiency(self):
        return self.mechanics.overall_efficiency


def micromotion(pump: Pump, ecc) -> Micromotion:
    """Gear centres from the bearing eccentricities ``ecc`` (2, 2): bushing gap toward suction
    plus each journal's offset in its bushing (thesis Eq. 61)."""
    g = pump.housing.bushing_gap
    push = jnp.stack([-g, jnp.zeros_like(g)])
    return Micromotion(offset_1=push + ecc[0], offset_2=push + ecc[1])


def _anderson(g_hist, f_hist, count, g, f, m):
    """Anderson-accelerated next iterate from the last ``m`` (G(e), G(e) - e) pairs.

    The map is close to linear and contracts by about a quarter per plain iteration; mixing
    the last few iterates (Anderson's type II, the least-squares combination of residual
    differences) removes the slow modes, so the loop converges in a few evaluations of G.
    ``count``: how many pairs the history holds.
    """
    g_hist = jnp.roll(g_hist, -1, axis=0).at[-1].set(g)
    f_hist = jnp.roll(f_hist, -1, axis=0).at[-1].set(f)
    d_f = (f_hist[1:] - f_hist[:-1]).T  # (4, m)
    d_g = (g_hist[1:] - g_hist[:-1]).T
    used = (jnp.arange(m) >= m - jnp.minimum(count, m)).astype(f.dtype)  # valid differences
    d_f = d_f * used
    d_g = d_g * used
    a = d_f.T @ d_f
    scale = jnp.maximum(jnp.trace(a), 1e-300)
    a = a + (1e-10 * scale) * jnp.eye(m) + jnp.diag(1.0 - used)
    gamma = jnp.linalg.solve(a, d_f.T @ f) * used
    return g - d_g @ gamma, g_hist, f_hist


def _results(pump, geo, hyd, op, mm, sol, samples, hopts, mopts):
    """The hydraulic results of an orbit (its solution record and pitch samples, pressures)
    and the force balance on them."""
    hres = steady_result(hyd, op, hopts, sol, geo.sealed_displacement, samples)
    return hres, balance(pump, geo, hyd, op, hres.pitch_pressures, mm, hres.flow, mopts)


def _clip_to_clearance(ecc, c_max):
    """Each journal centre pulled back inside ``c_max`` of its bushing centre, (2, 2)."""
    r = jnp.linalg.norm(ecc, axis=1, keepdims=True)
    return ecc * jnp.minimum(1.0, c_max / jnp.maximum(r, 1e-30))


def _iterate(pump, geo, op, ecc0, hopts, mopts, copts, memory=3):
    """The orbit and the eccentricities iterated together, from ``ecc0``.

    A plain pitch from the initial guess at ``ecc0`` settles the fast chamber modes. Then
    each iteration integrates one pitch at the current (orbit state s, eccentricities e), with
    its monodromy and samples: the monodromy gives the Newton step of the orbit, the samples
    carried along that step (by their own sensitivities) the forces on the corrected orbit and
    so the bearings' answer G(e). The orbit's error after a Newton step is quadratic, so G is
    nearly exact while the orbit converges, and the loop takes about as many pitches as the
    bearings' fixed point needs iterations, instead of a periodic solve (two or three pitches)
    for each; ``benchmarks/steady_state.py`` (B1) and ``benchmarks/sweep.py`` (B2) report the
    iterations and the time.

    The eccentricities move in one of two ways. Where the loaded bearings make G a
    contraction (its Jacobian's spectral radius about a quarter on the reference pumps),
    Anderson mixing of the last iterates converges in five to ten pitches. Near free flow
    (0 bar delivery) the bearings are almost unloaded and the trapped volume's peak pressure
    (hundreds of bar on cold oil) hangs on the centre distance, so one mode of G has a gain of
    -2 to -12 that also changes several-fold within a few micrometres, and another may sit
    near +1; Anderson's secants then extrapolate across that nonlinearity into centre
    distances where the orbit is tens of bar off, and the loop wanders. So when a step shows a
    loop gain above ``copts.gain_limit``, or after ``copts.anderson_iter`` iterations, the
    loop turns to Newton on the joint (orbit, eccentricity) system, globalised as a
    pseudo-transient continuation (:func:`_continuation_step`). Its dG/de and the orbit's
    response come from four probe pitches at eccentricities displaced by ``copts.probe`` of
    the clearance, differences of the same evaluation as every other iteration's: one traced
    pitch in the loop keeps the compilation as it was, and the contracting points never pay
    the probes. ``iterations`` counts the evaluations at the iterates, not the probes.

    It stops when the pitch mismatch is below the hydraulic tolerance and the eccentricity
    change below the coupling tolerance at the same evaluation, whose results are the answer.
    Returns the eccentricities, the hydraulic and mechanical results of that evaluation
    (reduced once, after the loop, from its orbit solution and samples), and (iterations,
    change, hydraulic result code).
    """
    S = jnp.asarray(st.shift_matrix(geo.teeth))
    hyd0 = hydraulics(pump, geo, micromotion(pump, ecc0))
    w = hyd0.oil.vapour_floor
    s_first = st.relax(hyd0, op, hopts, st.initial_guess(hyd0, op), copts.warmup)
    clearance = pump.bearings.radial_clearance
    c_max = 0.999 * clearance
    delta = copts.probe * clearance

    def evaluate(ecc, s, k):
        mm = micromotion(pump, ecc)
        hyd = hydraulics(pump, geo, mm)
        s1, M, sres, (ys, dys) = st.pitch_map(
            hyd, op, s, hopts, sensitivity=True, samples=True, sample_monodromy=True
        )
        R = s1 - S @ s
        ds = st.newton_step(M, S, R)
        res = st.residual_bar(s, R)
        finite = jnp.all(jnp.isfinite(s1)) & jnp.isfinite(res)
        code = jnp.where(
            ~finite, st.NONFINITE, jnp.where(res <= hopts.tol_bar, st.CONVERGED, st.MAX_ITERATIONS)
        )
        sol = st.PeriodicSolution(
            p0=st.from_log(s, w),
            residual=res,
            iterations=k + 1,
            stage_residual=sres,
            result=code,
        )
        # The bearings answer the orbit after this Newton step, to first order (the samples'
        # own sensitivities carry the step along the pitch): the orbit's error is quadratic
        # there, so G is nearly exact while the orbit is still converging. Only the bearing
        # offsets are used (the flow enters the efficiencies alone), and the results of the
        # evaluation itself are reduced once, after the loop, from its solution and samples.
        ys_next = ys + jnp.einsum("kij,j->ki", dys, ds)
        mech_next = balance(pump, geo, hyd, op, st.from_log(ys_next, w), mm, 0.0, mopts)
        return mech_next.bearing_offset, sol, ys, ds

    shapes = jax.eval_shape(lambda: evaluate(ecc0, s_first, 0)[1:3])
    empty = jax.tree_util.tree_map(lambda x: jnp.zeros(x.shape, x.dtype), shapes)
    n = s_first.shape[0]

    def cond(c):
        going = (c["change"] > copts.tol) | (c["res"] > hopts.tol_bar)
        return (c["k"] == 0) | (
            (c["probe"] > 0) | ((c["k"] < copts.max_iter) & going & (c["code"] != st.NONFINITE))
        )

    def at_iterate(c, g, sol, ys, ds):
        """An evaluation at the iterate (ecc, s): Anderson's step, or the joint Newton's
        start (its probes follow), or, once the eccentricities have settled, the orbit's
        Newton step alone."""
        f = (g - c["ecc"]).reshape(4)
        finite = (sol.result != st.NONFINITE) & jnp.all(jnp.isfinite(g))
        change = jnp.where(finite, jnp.max(jnp.abs(f)), jnp.inf)
        done = finite & (change <= copts.tol) & (sol.residual <= hopts.tol_bar)
        # A Newton step whose pitch fails (non-finite) is retried shorter from the last good
        # state, the eccentricities held; after a few retries (or at the first pitch) the
        # solve gives up and says so.
        lam = jnp.where(finite, 1.0, c["lam"] / 4.0)
        give_up = ~finite & ((c["k"] == 0) | (lam < 0.02))
        code = jnp.where(give_up, st.NONFINITE, jnp.where(finite, sol.result, st.MAX_ITERATIONS))

        # The loop's gain along the last step, |dG| / |de|, from the previous pair in the
        # history: above the limit, G is far from a contraction and Anderson's secants cannot
        # be trusted across a step.
        e_prev = c["g_hist"][-1] - c["f_hist"][-1]
        d_e = jnp.linalg.norm(c["ecc"].reshape(4) - e_prev)
        d_g = jnp.linalg.norm(g.reshape(4) - c["g_hist"][-1])
        steep = (c["n_g"] >= 1) & (d_e > copts.tol) & (d_g > copts.gain_limit * d_e)
        slow = c["k"] + 1 >= copts.anderson_iter
        newton = c["newton"] | (finite & ~done & (change > copts.tol) & (steep | slow))
        probe = finite & newton & (change > copts.tol)

        nxt, g_new, f_new = _anderson(c["g_hist"], c["f_hist"], c["n_g"], g.reshape(4), f, memory)
        # An extrapolated journal centre stays inside its clearance.
        nxt = _clip_to_clearance(nxt.reshape(2, 2), c_max)
        # Done: stay at the evaluated point, whose results are the answer. Once the
        # eccentricities have settled they stay, and the orbit's Newton finishes alone (moving
        # them by less than the tolerance would only perturb it again). Probing holds both.
        hold = done | (change <= copts.tol) | ~finite | newton
        ecc_new = jnp.where(hold, c["ecc"], nxt)
        retry = st.clip_state(c["s_good"] + lam * c["ds_good"], op)
        moved = st.clip_state(c["s"] + ds, op)
        s_new = jnp.where(done | probe, c["s"], jnp.where(finite, moved, retry))
        return c | {
            "k": c["k"] + 1,
            "ecc": ecc_new,
            "s": s_new,
            "change": change,
            "res": jnp.where(finite, sol.residual, jnp.inf),
            "code": code,
            "g_hist": jnp.where(finite, g_new, c["g_hist"]),
            "f_hist": jnp.where(finite, f_new, c["f_hist"]),
            "n_g": c["n_g"] + finite.astype(c["n_g"].dtype),
            "s_good": jnp.where(finite, c["s"], c["s_good"]),
            "ds_good": jnp.where(finite, ds, c["ds_good"]),
            "lam": lam,
            "newton": newton,
            "probe": jnp.where(probe, 1, 0),
            "g0": g.reshape(4),
            "ds0": ds,
            "ecc_eval": c["ecc"],
            "sol": sol,
            "ys": ys,
        }

    def at_probe(c, g, ds):
        """A probe at ecc + delta u_j (s held): column j of dG/de and of the orbit's
        response; after the fourth, the continuation step."""
        j = c["probe"] - 1
        ok = jnp.all(jnp.isfinite(g)) & jnp.all(jnp.isfinite(ds))
        col = jnp.where(ok, (g.reshape(4) - c["g0"]) / delta, 0.0)
        d_col = jnp.where(ok, (ds - c["ds0"]) / delta, 0.0)
        J = c["J"].at[:, j].set(col)
        D = c["D"].at[:, j].set(d_col)
        last = c["probe"] == 4
        f = c["g0"] - c["ecc"].reshape(4)
        cap = copts.step_max * clearance
        de, h = _continuation_step(J, f, c["h"], c["f_prev"], cap, copts)
        ecc_step = _clip_to_clearance(c["ecc"] + de.reshape(2, 2), c_max)
        # The orbit's Newton step follows the eccentricities' (ds = (S - M)^-1 (R + dP/de de)),
        # so the orbit stays closed to first order while the journals move.
        s_step = c["ds0"] + D @ (ecc_step - c["ecc"]).reshape(4)
        s_step = jnp.clip(s_step, -st.NEWTON_STEP_LIMIT, st.NEWTON_STEP_LIMIT)
        return c | {
            "J": J,
            "D": D,
            "probe": jnp.where(last, 0, c["probe"] + 1),
            "ecc": jnp.where(last, ecc_step, c["ecc"]),
            "s": jnp.where(last, st.clip_state(c["s"] + s_step, op), c["s"]),
            "h": jnp.where(last, h, c["h"]),
            "f_prev": jnp.where(last, jnp.max(jnp.abs(f)), c["f_prev"]),
        }

    def body(c):
        probing = c["probe"] > 0
        u = jax.nn.one_hot(c["probe"] - 1, 4, dtype=c["ecc"].dtype) * probing
        g, sol, ys, ds = evaluate(c["ecc"] + delta * u.reshape(2, 2), c["s"], c["k"])
        return jax.tree_util.tree_map(
            lambda a, b: jnp.where(probing, a, b),
            at_probe(c, g, ds),
            at_iterate(c, g, sol, ys, ds),
        )

    hist = jnp.zeros((memory + 1, 4))
    init = {
        "k": jnp.asarray(0),
        "ecc": ecc0,
        "s": s_first,
        "change": jnp.asarray(jnp.inf),
        "res": jnp.asarray(jnp.inf),
        "code": jnp.asarray(st.CONVERGED),
        "g_hist": hist,
        "f_hist": hist,
        "n_g": jnp.asarray(0),
        "s_good": s_first,
        "ds_good": jnp.zeros_like(s_first),
        "lam": jnp.asarray(1.0),
        "newton": jnp.asarray(False),
        "probe": jnp.asarray(0),
        "J": jnp.zeros((4, 4)),
        "D": jnp.zeros((n, 4)),
        "g0": jnp.zeros(4),
        "ds0": jnp.zeros_like(s_first),
        "h": jnp.asarray(copts.h0),
        "f_prev": jnp.asarray(jnp.inf),
        "ecc_eval": ecc0,
        "sol": empty[0],
        "ys": empty[1],
    }
    out = jax.lax.while_loop(cond, body, init)
    k, ecc, change, code = out["k"], out["ecc"], out["change"], out["code"]
    mm = micromotion(pump, out["ecc_eval"])
    hyd = hydraulics(pump, geo, mm)
    hres, mech = _results(
        pump, geo, hyd, op, mm, out["sol"], st.from_log(out["ys"], w), hopts, mopts
    )
    return ecc, hres, mech, (k, change, code)


def _continuation_step(J, f, h, f_prev, cap, copts):
    """One pseudo-transient continuation step of the eccentricities: (de (4,), h).

    (I / h + I - J) de = G(e) - e: with a short pseudo time step h it follows the bearings'
    own settling (de ~ h f, which approaches the fixed point whatever the gain, as long as the
    gain's real part is below 1), and h grows as the residual falls (switched evolution
    relaxation, at most doubling), so the last steps are Newton's. A step longer than ``cap``
    is shortened: the gain changes several-fold over a few micrometres of centre distance.
    """
    fn = jnp.max(jnp.abs(f))
    h = jnp.where(
        jnp.isfinite(f_prev),
        jnp.minimum(h * jnp.minimum(2.0, f_prev / jnp.maximum(fn, 1e-300)), 1e12),
        copts.h0,
    )
    # Where a mode of G has a gain above 1 (the free-flow points' almost unloaded bearings),
    # a pseudo time step past 1 / (gain - 1) reverses that mode's step, and the iteration
    # runs away from the settling it is meant to follow: h is halved until I + h (I - J)
    # keeps the positive determinant it has as h -> 0.
    eye = jnp.eye(4)
    h = jax.lax.fori_loop(
        0,
        30,
        lambda _, hh: jnp.where(jnp.linalg.det(eye + hh * (eye - J)) > 0, hh, 0.5 * hh),
        h,
    )
    de = jnp.linalg.solve(eye / h + eye - J, f)
    return de * jnp.minimum(1.0, cap / jnp.maximum(jnp.max(jnp.abs(de)), 1e-300)), h


@eqx.filter_custom_jvp
def _coupled(pump, geo, op, ecc0, hopts, mopts, copts):
    return _iterate(pump, geo, op, ecc0, hopts, mopts, copts)


def _is_float(x):
    return jnp.issubdtype(jnp.result_type(x), jnp.inexact)


@_coupled.def_jvp
def _coupled_jvp(primals, tangents):
    """Tangent of the coupled fixed point, implicitly: no iteration is differentiated.

    At the answer (orbit state s, eccentricities e) the pitch map closes, P(s; e, theta) = S s,
    and the bearings answer e = G(samples(s; e, theta), e, theta). One pitch from s with its
    monodromy M and its samples' derivatives Y, and a forward pass through the pitch from s
    held (its end and samples, dP_x and dY_x) give, for a direction x of (e, theta), the
    orbit's ds_x = (S - M)^-1 dP_x, the samples' dY_x + Y ds_x, and from them, forward through
    the results and the force balance, dG_x and every output's tangent. The four unit
    eccentricities give J = dG/de (once, whatever the parameters' tangents), and
    de = (I - J)^-1 dG_theta. The solve is not run again at the answer: one pitch with its
    monodromy and samples is all the tangent integrates beyond the forward passes.
    """
    pump, geo, op, ecc0, hopts, mopts, copts = primals
    out = _coupled(pump, geo, op, ecc0, hopts, mopts, copts)
    ecc, hres, mech = out[0], out[1], out[2]
    sol = jax.lax.stop_gradient(hres.solution)
    ecc_s = jax.lax.stop_gradient(ecc)

    # Differentiate through the floating-point leaves only (integer leaves have no tangent).
    theta = (pump, geo, op)
    diff, rest = eqx.partition(theta, eqx.is_inexact_array)

    def tangent_of(t, d):
        if t is None:  # no tangent for this argument at all
            return jax.tree_util.tree_map(jnp.zeros_like, d)
        return jax.tree_util.tree_map(
            lambda ti, x: None if x is None else (jnp.zeros_like(x) if ti is None else ti),
            t,
            d,
            is_leaf=lambda v: v is None,
        )

    t_theta = tuple(tangent_of(t, d) for t, d in zip(tangents[:3], diff, strict=True))

    def system(x):
        e, d = x
        pu, ge, o = eqx.combine(d, rest)
        mm = micromotion(pu, e)
        return pu, ge, o, mm, hydraulics(pu, ge, mm)

    hyd = system((ecc_s, diff))[-1]
    w = hyd.oil.vapour_floor
    s = jax.lax.stop_gradient(st.to_log(sol.p0, w))
    _, M, _, (ys, Ys) = jax.lax.stop_gradient(
        st.pitch_map(hyd, op, s, hopts, sensitivity=True, samples=True, sample_monodromy=True)
    )
    # Factorised once, outside the batched tangents (jaxlib's batched LU on the CPU can
    # deadlock its thread pool).
    orbit_lu = jsl.lu_factor(jnp.asarray(st.shift_matrix(geo.teeth)) - M)

    def outputs(s_, ys_, x):
        pu, ge, o, mm, hy = system(x)
        wv = hy.oil.vapour_floor
        so = eqx.tree_at(lambda v: v.p0, sol, st.from_log(s_, wv))
        h, m = _results(pu, ge, hy, o, mm, so, st.from_log(ys_, wv), hopts, mopts)
        # Integer leaves (codes, counts) carry no tangent: keep only the floats.
        return m.bearing_offset, eqx.filter((h, m), _is_float)

    def pitch(x):
        _, _, o, _, hy = system(x)
        s_end, _, _, samples = st.pitch_map(hy, o, s, hopts, sensitivity=False, samples=True)
        return s_end, samples

    def along(tx):
        dP, dY = jax.jvp(pitch, ((ecc_s, diff),), (tx,))[1]
        ds = jsl.lu_solve(orbit_lu, dP)
        dys = dY + jnp.einsum("kij,j->ki", Ys, ds)
        return jax.jvp(outputs, (s, ys, (ecc_s, diff)), (ds, dys, tx))[1]

    zero_d = jax.tree_util.tree_map(jnp.zeros_like, t_theta)
    d_g_e, d_out_e = jax.vmap(lambda te: along((te, zero_d)))(jnp.eye(4).reshape(4, 2, 2))
    d_g_t, d_out_t = along((jnp.zeros((2, 2)), t_theta))
    J = d_g_e.reshape(4, 4).T  # column j: dG / de_j
    de = jsl.lu_solve(jsl.lu_factor(jnp.eye(4) - J), d_g_t.reshape(4))
    t_out = jax.tree_util.tree_map(
        lambda dt, de_out: dt + jnp.tensordot(de, de_out, axes=1), d_out_t, d_out_e
    )
    t_hres, t_mech = eqx.combine(t_out, jax.tree_util.tree_map(lambda _: None, (hres, mech)))
    t_stats = (None, jnp.zeros_like(out[3][1]), None)
    return out, (de.reshape(2, 2), t_hres, t_mech, t_stats)


def default_start(pump: Pump):
    """Both journals 0.85 of their clearance toward suction (-x)."""
    c = pump.bearings.radial_clearance
    return jnp.stack([jnp.stack([-0.85 * c, 0.0 * c])] * 2)


def coupled_steady_state(
    pump: Pump,
    geo: Geometry,
    op: OperatingPoint,
    hopts: st.SolverOptions,
    mopts: MechanicsOptions,
    copts: CouplingOptions,
    ecc0=None,
) -> PumpResult:
    """The coupled steady state at one operating point (jit-, vmap- and differentiable).

    ``ecc0`` (2, 2): the starting eccentricities (default: both journals at 0.85 of their
    clearance toward suction, where the pressure pushes them; from there the reference pumps
    converge in five to ten iterations (pitches), from concentric journals in a few more).
    """
    ecc0 = default_start(pump) if ecc0 is None else jnp.asarray(ecc0, dtype=jnp.float64)
    ecc, hres, mech, (k, change, code) = _coupled(pump, geo, op, ecc0, hopts, mopts, copts)
    overloaded = jnp.any(mech.bearing_result == jb.OVERLOADED)
    hyd_code = code
    result = jnp.where(
        hyd_code != st.CONVERGED,
        hyd_code,
        jnp.where(
            change > copts.tol,
            COUPLING_MAX_ITERATIONS,
            jnp.where(overloaded, BEARING_OVERLOADED, CONVERGED),
        ),
    )
    return PumpResult(
        hydraulic=hres,
        mechanics=mech,
        eccentricity=ecc,
        coupling_iterations=k,
        coupling_change=change,
        result=result.astype(jnp.int32),
    )
