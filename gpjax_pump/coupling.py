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
pitches as the bearings' fixed point needs iterations (five to ten).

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


def _iterate(pump, geo, op, ecc0, hopts, mopts, copts, memory=3):
    """The orbit and the eccentricities iterated together, from ``ecc0``.

    A plain pitch from the initial guess at ``ecc0`` settles the fast chamber modes. Then
    each iteration integrates one pitch at the current (orbit state s, eccentricities e), with
    its monodromy and samples: the monodromy gives the Newton step of the orbit, the samples
    carried along that step (by their own sensitivities) the forces on the corrected orbit and
    so the bearings' answer G(e), and Anderson mixing the next eccentricities. The orbit's
    error after a Newton step is quadratic, so G is nearly exact while the orbit converges,
    and the loop takes about as many pitches as the bearings' fixed point needs iterations
    (five to ten on the reference pumps), instead of a periodic solve (two or three pitches)
    for each; ``benchmarks/steady_state.py`` (B1) and ``benchmarks/sweep.py`` (B2) report the
    iterations and the time.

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
    c_max = 0.999 * pump.bearings.radial_clearance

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

    def cond(c):
        k, _, _, change, res, code, _, _, _, _, _, _, _, _, _ = c
        going = (change > copts.tol) | (res > hopts.tol_bar)
        return (k == 0) | ((k < copts.max_iter) & going & (code != st.NONFINITE))

    def body(c):
        k, ecc, s, _, _, _, g_hist, f_hist, n_g, s_good, ds_good, lam, _, _, _ = c
        g, sol, ys, ds = evaluate(ecc, s, k)
        f = (g - ecc).reshape(4)
        finite = (sol.result != st.NONFINITE) & jnp.all(jnp.isfinite(g))
        change = jnp.where(finite, jnp.max(jnp.abs(f)), jnp.inf)
        done = finite & (change <= copts.tol) & (sol.residual <= hopts.tol_bar)
        nxt, g_new, f_new = _anderson(g_hist, f_hist, n_g, g.reshape(4), f, memory)
        # An extrapolated journal centre stays inside its clearance.
        nxt = nxt.reshape(2, 2)
        r = jnp.linalg.norm(nxt, axis=1, keepdims=True)
        nxt = nxt * jnp.minimum(1.0, c_max / jnp.maximum(r, 1e-30))
        # A Newton step whose pitch fails (non-finite) is retried shorter from the last good
        # state, the eccentricities held; after a few retries (or at the first pitch) the
        # solve gives up and says so.
        lam_new = jnp.where(finite, 1.0, lam / 4.0)
        give_up = ~finite & ((k == 0) | (lam_new < 0.02))
        code = jnp.where(give_up, st.NONFINITE, jnp.where(finite, sol.result, st.MAX_ITERATIONS))
        g_hist = jnp.where(finite, g_new, g_hist)
        f_hist = jnp.where(finite, f_new, f_hist)
        # Done: stay at the evaluated point, whose results are the answer. Once the
        # eccentricities have settled they stay, and the orbit's Newton finishes alone (moving
        # them by less than the tolerance would only perturb it again).
        ecc_new = jnp.where(done | (change <= copts.tol) | ~finite, ecc, nxt)
        retry = st.clip_state(s_good + lam_new * ds_good, op)
        s_new = jnp.where(done, s, jnp.where(finite, st.clip_state(s + ds, op), retry))
        return (
            k + 1,
            ecc_new,
            s_new,
            change,
            jnp.where(finite, sol.residual, jnp.inf),
            code,
            g_hist,
            f_hist,
            n_g + finite.astype(n_g.dtype),
            jnp.where(finite, s, s_good),
            jnp.where(finite, ds, ds_good),
            lam_new,
            ecc,
            sol,
            ys,
        )

    hist = jnp.zeros((memory + 1, 4))
    init = (
        jnp.asarray(0),
        ecc0,
        s_first,
        jnp.asarray(jnp.inf),
        jnp.asarray(jnp.inf),
        jnp.asarray(st.CONVERGED),
        hist,
        hist,
        jnp.asarray(0),
        s_first,
        jnp.zeros_like(s_first),
        jnp.asarray(1.0),
        ecc0,
        *empty,
    )
    out = jax.lax.while_loop(cond, body, init)
    k, ecc, change, code = out[0], out[1], out[3], out[5]
    ecc_eval, sol, ys = out[-3:]
    mm = micromotion(pump, ecc_eval)
    hyd = hydraulics(pump, geo, mm)
    hres, mech = _results(pump, geo, hyd, op, mm, sol, st.from_log(ys, w), hopts, mopts)
    return ecc, hres, mech, (k, change, code)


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
