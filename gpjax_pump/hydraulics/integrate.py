"""Stiff integration of the chamber equations over one tooth pitch, with its sensitivity.

The periodic steady state needs the state after one pitch *and* its derivative with respect to
the state at the start (the monodromy matrix) for Newton's method. We integrate with a Radau
IIA method (L-stable: the trapped volumes make the system stiff, with time constants of
microseconds against a pitch of milliseconds) on a fixed grid of steps over the pitch, solving
each step's stage equations by simplified Newton with the Jacobian J at the step's start. Two
methods (:class:`RadauIIA`, ``numerics.radau_stages``): three stages, order 5, the default, and
two stages, order 3.

As in Hairer and Wanner's RADAU5, the sn x sn stage matrix I - h A (x) J is split by the
eigenvectors of A, A = V D V^-1: with three stages it becomes one real and one complex n x n
system (I - h d_k J), the third being the conjugate of the second; with two stages, one complex
system and its conjugate. At convergence the step map's derivative is, with that same Jacobian,
    dy_{n+1}/dy_n = I + [(I - h A (x) J)^{-1} (h c (x) J)]_s,
which reuses the factorisations; the product over the steps is the monodromy. (n x n solves
are also far faster than one sn x sn solve with many right-hand sides in XLA on CPU.)

Why three stages by default: a step's cost is its Jacobian, its factorisations and its stage
corrections (s right-hand sides each), so two stages make the coupled solve about a quarter
cheaper, but at the grid the periodic solve needs (180 steps a pitch, set by the tables' knots
and the ripple) only order 5 keeps the pressures over the pitch within the performance guide's
0.1 bar of a fine reference (B5); ``benchmarks/steady_state.py`` measures both, with
``--set numerics.radau_stages=2`` for the order-3 method.

A fixed grid keeps the cost independent of the operating point and batches without waste
under ``vmap``; its accuracy is checked against scipy's LSODA in the tests and the benchmark.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from ..geometry.smooth import smoothstep

_S6 = np.sqrt(6.0)
RADAU_A = np.array(
    [
        [(88 - 7 * _S6) / 360, (296 - 169 * _S6) / 1800, (-2 + 3 * _S6) / 225],
        [(296 + 169 * _S6) / 1800, (88 + 7 * _S6) / 360, (-2 - 3 * _S6) / 225],
        [(16 - _S6) / 36, (16 + _S6) / 36, 1 / 9],
    ]
)
RADAU_C = np.array([(4 - _S6) / 10, (4 + _S6) / 10, 1.0])
RADAU2_A = np.array([[5 / 12, -1 / 12], [3 / 4, 1 / 4]])
RADAU2_C = np.array([1 / 3, 1.0])


class RadauIIA:
    """A Radau IIA method: its tableau and the eigen-split of A, A = V D V^-1, that turns the
    stage system into one n x n system per real eigenvalue and per complex pair.

    ``RadauIIA(3)``: order 5, one real and one complex factorisation a step. ``RadauIIA(2)``:
    order 3, one complex factorisation a step and two stages to correct, so half the
    right-hand sides a correction. Both are L-stable and stiffly accurate (the last stage is
    the step's end).
    """

    def __init__(self, stages: int):
        if stages not in (2, 3):
            raise ValueError(f"RadauIIA: stages = {stages!r}; allowed: 2 or 3")
        self.stages = stages
        self.order = 2 * stages - 1
        self.A = RADAU_A if stages == 3 else RADAU2_A
        self.c = RADAU_C if stages == 3 else RADAU2_C
        d, v = np.linalg.eig(self.A)
        order = np.argsort(np.abs(d.imag))  # a real eigenvalue first, then the complex pair
        d, v = d[order], v[:, order]
        k = stages - 2  # where the pair starts
        if d[k].imag < 0:  # keep the pair as (d, conj d)
            d[[k, k + 1]] = d[[k + 1, k]]
            v[:, [k, k + 1]] = v[:, [k + 1, k]]
        self.d, self.V, self.Vinv = d, v, np.linalg.inv(v)
        # The last stage of (I - h A (x) J)^{-1} (c (x) B), what a step's sensitivity needs,
        # is sum_k g_k (I - h d_k J)^{-1} B with g_k = V[-1, k] (V^-1 c)_k; the pair's two
        # terms are conjugate, so the real part of twice the first is their sum.
        g = v[-1] * (self.Vinv @ self.c)
        assert np.allclose(g[k + 1], np.conj(g[k])) and abs(g[:k].imag).max(initial=0) < 1e-14
        self.g_real = float(g[0].real) if k else None
        self.g_pair = complex(g[k])

    def __repr__(self):
        return f"RadauIIA({self.stages})"


RADAU3 = RadauIIA(3)
RADAU2 = RadauIIA(2)
_METHODS = {2: RADAU2, 3: RADAU3}


def method(stages: int) -> RadauIIA:
    """The Radau IIA method with ``stages`` stages (2 or 3; another count is refused by
    :class:`RadauIIA`)."""
    return _METHODS[stages] if stages in _METHODS else RadauIIA(stages)


def after(first, x):
    """``x``, made to depend on ``first`` so that it is not computed before.

    jaxlib 0.10's batched LAPACK kernels on the CPU (what ``vmap`` makes of an LU) split the
    batch over XLA's worker pool and wait for the pieces on a worker thread. When two such
    kernels that do not depend on each other (the real and the complex factorisation of a
    step) start together on a two-thread pool, both workers wait and nothing runs the pieces:
    the process hangs, both workers in ``ParallelBatchMap``. So every LAPACK call of a step
    waits for the one before it: real LU, complex LU, then each solve, the sensitivity's after
    the stage iterations', the sub-steps' after those. The dependence is arithmetic (zero times
    an entry of ``first``, taken as 0 where that is not finite, so that a failed step cannot
    poison the state its sub-steps start from, and without a tangent, so that it cannot poison
    tangents either), because an optimization barrier between the two LUs does not keep XLA
    from starting them together. ``tests/test_batched_lapack.py`` runs the case that hangs.
    """
    first = jax.lax.stop_gradient(jnp.real(jax.tree_util.tree_leaves(first)[0].ravel()[0]))
    zero = 0.0 * jnp.where(jnp.isfinite(first), first, 0.0)
    return x + zero.astype(x.dtype)


class Factors:
    """LU factorisations of I - h d_k J for the eigenvalues of the method's A: the real one
    (three stages) and one of the complex pair."""

    def __init__(self, J, h, method: RadauIIA = RADAU3):
        n = J.shape[0]
        eye = jnp.eye(n)
        self.method = method
        d = method.d
        if method.stages == 3:
            self.real = jsl.lu_factor(eye - h * float(d[0].real) * J)
            a_cplx = after(self.real, eye.astype(jnp.complex128) - h * complex(d[1]) * J)
        else:
            self.real = None
            a_cplx = eye.astype(jnp.complex128) - h * complex(d[0]) * J
        self.cplx = jsl.lu_factor(a_cplx)

    def solve(self, R):
        """(I - h A (x) J)^{-1} R for R of shape (s, n) or (s, n, k) (real)."""
        vinv = jnp.asarray(self.method.Vinv)
        v = jnp.asarray(self.method.V)
        W = jnp.tensordot(vinv, R.astype(jnp.complex128), axes=1)
        if self.real is None:
            w1 = jsl.lu_solve(self.cplx, W[0])  # after its LU by data, nothing else to wait on
            Wn = jnp.stack([w1, jnp.conj(w1)])
        else:
            w0 = jsl.lu_solve(self.real, after(self.cplx, W[0].real)).astype(jnp.complex128)
            w1 = jsl.lu_solve(self.cplx, after(w0, W[1]))
            Wn = jnp.stack([w0, w1, jnp.conj(w1)])
        return jnp.tensordot(v, Wn, axes=1).real

    def last_stage_of_c(self, B):
        """The last stage of (I - h A (x) J)^{-1} (c (x) B) for B of shape (n, k) (real):
        one solve per factorisation, without the stages the caller does not need."""
        m = self.method
        w = jsl.lu_solve(self.cplx, B.astype(jnp.complex128))
        out = 2.0 * (m.g_pair * w).real
        if self.real is not None:
            out = out + m.g_real * jsl.lu_solve(self.real, after(w, B))
        return out


# The first sub-step of a step that missed the tolerance, as a fraction of it: most such steps
# go through in two halves, where a start at a quarter takes three sub-steps (a quarter, a
# half, a quarter); measured by ``benchmarks/steady_state.py``.
SUBSTEP_START = 0.5

# Where the extra stage corrections start to be blended in, as a fraction of the tolerance.
BLEND_FROM = 0.25


def log_ramp(r, lo, hi):
    """A C1 ramp from 0 (r <= lo) to 1 (r >= hi) on the logarithm of r > 0: the smooth switch
    on a convergence residual that spans decades."""
    x = (jnp.log(jnp.maximum(r, 1e-300)) - np.log(lo)) / (np.log(hi) - np.log(lo))
    return smoothstep(2.0 * x - 1.0)


def radau_step(
    f,
    nodes,
    y,
    h,
    newton: int,
    extra: int = 0,
    tol: float = 0.0,
    method: RadauIIA = RADAU3,
    jac=None,
    start=None,
    stages_out: bool = False,
):
    """One Radau IIA step of y' = f(node, y); returns (y_next, factors, J, residual), and the
    stage increments Z (stages, n) after them with ``stages_out``.

    ``jac(node, y)``, when given, returns (f, df/dy) (an assembled Jacobian); else the
    Jacobian is ``jax.jacfwd`` of f.

    ``nodes`` holds what f needs at the step's start and at its stage points (a pytree with a
    leading axis of ``method.stages + 1``), precomputed because the grid is fixed. The stage
    increments start from ``start`` (zero when None; :func:`integrate` extrapolates the step
    before, see :func:`extrapolation`) and take ``newton`` simplified-Newton corrections;
    ``residual`` is the max-norm of the last correction, a convergence diagnostic. A step
    whose last correction is above a quarter of ``tol`` takes ``extra`` more with the same
    factorisations, blended in as the correction rises to ``tol`` (fully taken above it),
    before its caller falls back to sub-steps; the steps that converge in ``newton`` skip
    them (a while loop).
    """
    if extra > 0 and not tol > 0.0:
        raise ValueError(
            f"radau_step: extra={extra} corrections need a tolerance tol > 0, got {tol}"
        )
    n = y.shape[0]
    s = method.stages
    a = jnp.asarray(method.A)
    node = [jax.tree_util.tree_map(lambda x, i=i: x[i], nodes) for i in range(s + 1)]
    J = jax.jacfwd(lambda yy: f(node[0], yy))(y) if jac is None else jac(node[0], y)[1]
    fac = Factors(J, h, method)
    Z = jnp.zeros((s, n)) if start is None else start

    def body(Z, _):
        F = jnp.stack([f(node[i + 1], y + Z[i]) for i in range(s)])
        G = Z - h * (a @ F)
        dZ = fac.solve(-G)
        return Z + dZ, jnp.max(jnp.abs(dZ))

    Z, res = jax.lax.scan(body, Z, None, length=newton)
    res = res[-1]
    if extra > 0:
        # A few more corrections are far cheaper than redoing the step in sub-steps (a new
        # Jacobian and two factorisations for each): most steps that miss the tolerance after
        # ``newton`` are converging, only slowly, because the Jacobian changes within the step
        # (a port edge). Taking them only where the residual is above the tolerance would make
        # the answer jump by a correction where the residual crosses it (finite differences of
        # the flow would miss its tangent by about 1 %); instead the ``extra`` corrections, a fixed
        # count, are blended in smoothly as the residual rises from a quarter of the tolerance
        # to the tolerance. Steps below that take exactly ``newton`` and skip the loop.
        w = jnp.where(jnp.isfinite(res), log_ramp(res, BLEND_FROM * tol, tol), 1.0)

        def more(c):
            _, _, k = c
            return (w > 0.0) & (k < extra)

        def one(c):
            Zc, _, k = c
            Zn, r = body(Zc, None)
            return Zn, r, k + 1

        Zx, res_x, _ = jax.lax.while_loop(more, one, (Z, res, jnp.asarray(0)))
        Z = Z + w * (Zx - Z)
        res = (1.0 - w) * res + w * res_x
    if stages_out:
        return y + Z[-1], fac, J, res, Z
    return y + Z[-1], fac, J, res


def extrapolation(method: RadauIIA, ratio: float) -> np.ndarray:
    """E with Z_next^0 = E Z: the starting stage increments of a step of length ratio h after
    a step of length h with stage increments Z, from the step before's collocation
    polynomial (through its start and its stage values) at the new stage points, as in
    Hairer and Wanner's RADAU5.

    On the orbit this start is about three orders of magnitude closer than zero, so three
    corrections leave what four from zero do (:class:`.steady.SolverOptions` takes three;
    ``benchmarks/pitch_profile.py`` times a step). Far from the orbit it overshoots more often,
    but those steps fall back to sub-steps, which start from zero, and the step after one
    starts from zero too.

    :func:`integrate` weighs the start down smoothly when the step before converged slowly
    (``EXTRAP_FULL``, ``EXTRAP_NONE``): E's rows sum to up to 91 in magnitude, so through a run
    of slowly converging steps a difference in the last bit would grow step after step, and two
    compiled programs of the same solve (a sweep's and a single point's) would give flows about
    1e-9 apart, relative, instead of about 1e-11."""
    tau = np.concatenate([[0.0], method.c])

    def lagrange(j, t):
        return np.prod([(t - tau[k]) / (tau[j] - tau[k]) for k in range(len(tau)) if k != j])

    s = method.stages
    return np.array(
        [
            [
                lagrange(j + 1, 1.0 + method.c[i] * ratio) - (1.0 if j == s - 1 else 0.0)
                for j in range(s)
            ]
            for i in range(s)
        ]
    )


EXTRAP_FULL, EXTRAP_NONE = 1e-6, 1e-5


def step_sensitivity(fac: Factors, J, h, y_next):
    """dy_{n+1}/dy_n of a converged Radau step with the simplified Jacobian J (its solves
    ordered after the step's own, which gave ``y_next``: see :func:`after`)."""
    return jnp.eye(J.shape[0]) + fac.last_stage_of_c(after(y_next, h * J))


# The first uniform step is split into steps growing by factors of 2 from 1/64 of it. The state
# a solver starts a pitch from is never exactly on the orbit (it is a Newton iterate, or a
# guess), and its fast components relax in microseconds, often with the oil's stiffness
# changing by orders of magnitude (a chamber falling toward vacuum); small first steps keep the
# stage iterations converging through that, and cost five extra steps per pitch.
GRADING = np.array([1, 1, 2, 4, 8, 16, 32]) / 64.0


def step_grid(span, steps: int):
    """Step sizes (as fractions of ``span``) of the graded grid: ``steps + 6`` steps."""
    return np.concatenate([GRADING, np.ones(steps - 1)]) / steps


def step_nodes(make_node, t0, span, steps: int, method: RadauIIA = RADAU3):
    """What f needs at each step's start and stage points: pytree with leading axes
    (steps + 6, stages + 1), on the graded grid, and the step sizes."""
    frac = step_grid(span, steps)
    h = span * frac
    starts = t0 + span * np.concatenate([[0.0], np.cumsum(frac)[:-1]])
    offsets = np.concatenate([[0.0], method.c])
    t = jnp.asarray(starts)[:, None] + jnp.asarray(h)[:, None] * offsets[None, :]
    return jax.vmap(jax.vmap(make_node))(t), jnp.asarray(h)


def _substeps(
    f,
    make_node,
    t0,
    h,
    y,
    newton,
    tol,
    sensitivity,
    max_attempts,
    skip=False,
    extra=0,
    method: RadauIIA = RADAU3,
    jac=None,
):
    """Integrate over [t0, t0 + h] with step halving and doubling until every sub-step's
    stage iterations converge below ``tol``: the rare steps where a chamber's state swings
    through orders of magnitude of stiffness (a void collapsing as a cavitating chamber opens
    to a high pressure). Returns (y, step derivative, attempts used, worst accepted residual).

    ``skip`` (traced) starts the loop as already done: under vmap a ``lax.cond`` runs both of
    its branches for every batch member, so the caller calls this unconditionally and the
    members that do not need sub-steps skip the loop (it runs only while one of them does).
    """
    n = y.shape[0]
    offsets = jnp.concatenate([jnp.zeros(1), jnp.asarray(method.c)])

    def attempt(t, hs, yy):
        nodes = jax.vmap(make_node)(t + hs * offsets)
        return radau_step(f, nodes, yy, hs, newton, extra, tol, method, jac)

    def cond(c):
        done, _, _, _, _, k, _ = c
        return (done < h * (1.0 - 1e-12)) & (k < max_attempts)

    def body(c):
        done, hs, yy, M, worst, k, _ = c
        hs = jnp.minimum(hs, h - done)
        y1, fac, J, res = attempt(t0 + done, hs, yy)
        ok = (res < tol) & jnp.all(jnp.isfinite(y1))
        if sensitivity:
            M1 = step_sensitivity(fac, J, hs, y1) @ M
            M = jnp.where(ok, M1, M)
        yy = jnp.where(ok, y1, yy)
        done = jnp.where(ok, done + hs, done)
        worst = jnp.where(ok, jnp.maximum(worst, res), worst)
        hs = jnp.where(ok, 2.0 * hs, 0.25 * hs)
        return done, hs, yy, M, worst, k + 1, res

    M0 = jnp.eye(n) if sensitivity else jnp.zeros((0, 0))
    done0 = jnp.where(skip, h, 0.0)
    init = (done0, SUBSTEP_START * h, y, M0, jnp.asarray(0.0), jnp.asarray(0), jnp.asarray(0.0))
    done, _, yy, M, worst, k, last = jax.lax.while_loop(cond, body, init)
    # Out of attempts: report the failure through the residual rather than a silent result.
    worst = jnp.where(done < h * (1.0 - 1e-12), jnp.maximum(last, 1e30), worst)
    return yy, (M if sensitivity else None), k, worst


def integrate(
    f,
    nodes,
    y0,
    span,
    steps: int,
    newton: int,
    sensitivity: bool,
    samples: bool,
    make_node=None,
    t0=0.0,
    tol: float = 1e-6,
    max_attempts: int = 200,
    sample_monodromy: bool = False,
    extra: int = 0,
    method: RadauIIA = RADAU3,
    jac=None,
):
    """Integrate y' = f(node, y) over ``span`` on the graded grid of :func:`step_nodes`.

    ``nodes`` is the pair returned by :func:`step_nodes` for the same ``method``. A step whose
    stage iterations do not converge below ``tol`` (in ``newton`` corrections and up to
    ``extra`` more) is redone by adaptive sub-steps (which need ``make_node`` to evaluate f's
    nodes at other angles).
    Returns (y_end, monodromy or None, max accepted stage residual, samples or None) where
    samples are the states at the ends of the uniform steps, (steps, n) (the graded start
    counts as one uniform step). With ``sample_monodromy`` (and ``sensitivity``) the samples
    are a pair (states, their derivatives with respect to y0, (steps, n, n)). ``jac`` as in
    :func:`radau_step`.
    """
    keep_m = sensitivity and samples and sample_monodromy
    nodes, hs = nodes
    n = y0.shape[0]
    starts = t0 + jnp.concatenate([jnp.zeros(1), jnp.cumsum(hs)[:-1]])

    hs_np = step_grid(1.0, steps)
    ratios = np.concatenate([[1.0], hs_np[1:] / hs_np[:-1]])
    Es = jnp.asarray(np.stack([extrapolation(method, r) for r in ratios]))

    def body(carry, x):
        nd, h, t, E = x
        y, M, Zp, rp = carry
        # The extrapolation's weight falls smoothly from 1 to 0 as the step before converged
        # more slowly (its last correction from EXTRAP_FULL to EXTRAP_NONE): a start built from
        # a poorly converged step would carry its error on (E is large), step after step.
        wp = 1.0 - log_ramp(rp, EXTRAP_FULL, EXTRAP_NONE)
        y1, fac, J, res, Z = radau_step(
            f,
            nd,
            y,
            h,
            newton,
            extra,
            tol,
            method,
            jac,
            start=wp * (E @ Zp),
            stages_out=True,
        )
        ok = (res < tol) & jnp.all(jnp.isfinite(y1))
        Zp = jnp.where(ok, Z, 0.0)
        rp = jnp.where(ok, res, 1.0)
        if sensitivity:
            S1 = step_sensitivity(fac, J, h, y1)
        if make_node is not None:
            y_sub = after(S1, y) if sensitivity else y
            y2, S2, _, res2 = _substeps(
                f,
                make_node,
                t,
                h,
                y_sub,
                newton + 1,  # the sub-steps start from zero: one correction more
                tol,
                sensitivity,
                max_attempts,
                ok,
                extra,
                method,
                jac,
            )
            y1 = jnp.where(ok, y1, y2)
            res = jnp.where(ok, res, res2)
            if sensitivity:
                S1 = jnp.where(ok, S1, S2)
        if sensitivity:
            M = S1 @ M
        return (y1, M, Zp, rp), (res, y1 if samples else None, M if keep_m else None)

    M0 = jnp.eye(n) if sensitivity else None
    Z0 = jnp.zeros((method.stages, n))
    init = (y0, M0, Z0, jnp.asarray(0.0))
    (y_end, M, _, _), (res, ys, Ms) = jax.lax.scan(body, init, (nodes, hs, starts, Es))
    if samples:
        ys = ys[len(GRADING) - 1 :]
    if keep_m:
        ys = (ys, Ms[len(GRADING) - 1 :])
    return y_end, M, jnp.max(res), ys
