"""The optimiser: L-BFGS (optax) on an augmented Lagrangian, in the variables' logistic u.

The objective is a weighted sum of named objectives, each divided by its value at the initial
design (so that weights compare fractions, not units; an objective that starts at 0, a pump
that does not cavitate, is divided by 1). The constraints g <= 0 (each scaled to order one by
:data:`CONSTRAINT_SCALES`) enter through the augmented Lagrangian for inequalities,

    phi(u) = F(u) + sum_j (max(0, lam_j + mu g_j)^2 - lam_j^2) / (2 mu),

minimised by L-BFGS (``optax.scale_by_lbfgs`` gives the direction) with a backtracking Armijo
line search on phi. Every trial point is evaluated with its gradient (one compiled program
serves the whole study; with few variables a tangent costs little beside the solve), and a
trial whose solve does not converge counts as a failed step. When the inner iteration stalls
or converges, the multipliers are updated (lam <- max(0, lam + mu g)) and mu grows tenfold if
the worst violation did not fall by four; the study ends when the step in u and the change in
phi are below their tolerances with every constraint met, or after ``max_iter`` accepted steps.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import jax.numpy as jnp
import numpy as np
import optax

from .constraints import DEFAULT_LIMITS, UNITS
from .objectives import OBJECTIVES
from .problem import CONSTRAINT_NAMES, DesignProblem, Evaluation

CONSTRAINT_SCALES = {
    "tip_thickness": 0.05,
    "contact_ratio": 0.02,
    "backlash": 0.005,
    "undercut": 0.02,
    "groove_sealing": 0.01,
    "displacement": 0.1,
}
"""The change of each constraint (in its unit) that counts as order one for the penalty."""


@dataclasses.dataclass(frozen=True)
class Constraint:
    """``name sense limit``: a geometric constraint of :data:`CONSTRAINT_NAMES`, or the mean of
    an objective of :data:`OBJECTIVES`. ``relative``: the limit is a change from the initial
    design's value (written with a sign, e.g. ``volumetric_efficiency<=+0.005``)."""

    name: str
    sense: str
    limit: float
    relative: bool = False

    def text(self) -> str:
        lim = f"{self.limit:+g}" if self.relative else f"{self.limit:g}"
        return f"{self.name}{self.sense}{lim}"


def parse_constraint(text: str) -> Constraint:
    """``NAME<=v``, ``NAME>=v``, or with a signed v relative to the initial design."""
    from ..pump.errors import PumpFileError

    allowed = sorted(set(CONSTRAINT_NAMES) | set(OBJECTIVES))
    for sense in ("<=", ">="):
        name, sep, value = text.partition(sense)
        if sep:
            name, value = name.strip(), value.strip()
            if name not in allowed:
                raise PumpFileError(
                    f"--constraint {text!r}: unknown name {name!r}; allowed: " + ", ".join(allowed),
                    key="constraint",
                    value=text,
                    allowed=", ".join(allowed),
                )
            try:
                limit = float(value)
            except ValueError:
                raise PumpFileError(
                    f"--constraint {text!r}: {value!r} is not a number",
                    key="constraint",
                    value=text,
                    allowed="NAME<=v or NAME>=v (a signed v: relative to the initial design)",
                ) from None
            return Constraint(name, sense, limit, relative=value[:1] in "+-")
    raise PumpFileError(
        f"--constraint {text!r}: allowed: NAME<=v or NAME>=v, e.g. contact_ratio>=1.1 or "
        "volumetric_efficiency<=+0.005 (a signed v: relative to the initial design)",
        key="constraint",
        value=text,
        allowed="NAME<=v or NAME>=v",
    )


def default_constraints(extra: Sequence[Constraint] = (), displacement_tol: float | None = None):
    """The constraints a study keeps: the validity limits, then the user's (which replace a
    default of the same name and sense)."""
    out = {(n, s): Constraint(n, s, v) for n, (s, v) in DEFAULT_LIMITS.items()}
    if displacement_tol is not None:
        out[("displacement", "<=")] = Constraint("displacement", "<=", displacement_tol)
        out[("displacement", ">=")] = Constraint("displacement", ">=", -displacement_tol)
    for c in extra:
        out[(c.name, c.sense)] = c
    return list(out.values())


@dataclasses.dataclass
class DesignResult:
    """The outcome of :func:`optimise` (values in file units; objective values are the true
    means over the points, beside the smooth ones the optimiser saw)."""

    problem: DesignProblem
    weights: dict
    constraints: list
    initial: Evaluation
    optimum: Evaluation
    history: list
    iterations: int
    converged: bool
    message: str
    seconds: float
    objective_initial: float
    objective_optimum: float

    @property
    def pump(self):
        return self.problem.pump_at(self.optimum.x)

    def summary(self) -> dict:
        """Variables, objectives, constraints, iterations and time as plain data (the
        command's ``summary.json``)."""
        from .report import summary

        return summary(self)

    def point_rows(self) -> list[dict]:
        """Before and after at every operating point (the command's ``points.csv``)."""
        from .report import point_rows

        return point_rows(self)

    def constraint_table(self, ev: Evaluation | None = None) -> dict:
        """name -> {value, limit, sense, unit, active, met} at ``ev`` (the optimum)."""
        ev = self.optimum if ev is None else ev
        out = {}
        for c in self.constraints:
            value, limit = _constraint_value(c, ev, self.initial)
            g = _signed(c, value, limit)
            scale = _scale(c, self.initial)
            out[c.text()] = {
                "name": c.name,
                "value": value,
                "limit": limit,
                "sense": c.sense,
                "unit": UNITS.get(c.name, "-"),
                "active": bool(abs(g) <= 0.02 * scale),
                "met": bool(g <= 1e-3 * scale),
            }
        return out


def _true_constraint(ev: Evaluation, name: str) -> float:
    if name in CONSTRAINT_NAMES:
        return float(ev.report["constraints"][name])
    return float(np.mean(ev.report["objectives"][name]))


def _smooth_constraint(ev: Evaluation, name: str) -> float:
    if name in CONSTRAINT_NAMES:
        return float(ev.constraints_smooth[name])
    return float(ev.objectives[name])


def _constraint_value(c: Constraint, ev: Evaluation, initial: Evaluation):
    value = _true_constraint(ev, c.name)
    limit = c.limit + (_true_constraint(initial, c.name) if c.relative else 0.0)
    return value, limit


def _signed(c: Constraint, value, limit):
    return value - limit if c.sense == "<=" else limit - value


def _scale(c: Constraint, initial: Evaluation) -> float:
    if c.name in CONSTRAINT_SCALES:
        return CONSTRAINT_SCALES[c.name]
    return max(abs(c.limit) if c.relative else 0.01 * abs(_true_constraint(initial, c.name)), 1e-6)


def _row_of(problem: DesignProblem, name: str) -> int:
    if name in CONSTRAINT_NAMES:
        return len(problem.objectives) + CONSTRAINT_NAMES.index(name)
    return problem.objectives.index(name)


class _Merit:
    """F, the constraints g (scaled, <= 0 feasible) and their gradients at an evaluation."""

    def __init__(self, problem, weights, constraints, initial: Evaluation):
        self.problem, self.weights, self.constraints = problem, weights, constraints
        self.norm = {
            n: (abs(initial.objectives[n]) if abs(initial.objectives[n]) > 1e-9 else 1.0)
            for n in weights
        }
        self.limits = []
        for c in constraints:
            base = _smooth_constraint(initial, c.name) if c.relative else 0.0
            self.limits.append((c, c.limit + base, _scale(c, initial)))

    def objective(self, ev: Evaluation):
        """(F, dF/du); the gradient is None for an evaluation without tangents."""
        f = sum(w * ev.objectives[n] / self.norm[n] for n, w in self.weights.items())
        if ev.jac is None:
            return float(f), None
        grad = sum(
            w * ev.jac[_row_of(self.problem, n)] / self.norm[n] for n, w in self.weights.items()
        )
        return float(f), np.asarray(grad, dtype=float)

    def constraints_at(self, ev: Evaluation):
        g = np.zeros(len(self.limits))
        jac = np.zeros((len(self.limits), len(ev.u)))
        for j, (c, limit, scale) in enumerate(self.limits):
            sign = 1.0 if c.sense == "<=" else -1.0
            g[j] = sign * (_smooth_constraint(ev, c.name) - limit) / scale
            jac[j] = sign * ev.jac[_row_of(self.problem, c.name)] / scale
        return g, jac

    def merit(self, ev: Evaluation, lam, mu):
        f, gf = self.objective(ev)
        g, jg = self.constraints_at(ev)
        act = np.maximum(0.0, lam + mu * g)
        phi = f + float(np.sum(act**2 - lam**2) / (2.0 * mu))
        return phi, gf + act @ jg, g


def optimise(
    problem: DesignProblem,
    weights: dict,
    constraints: Sequence[Constraint],
    *,
    max_iter: int = 30,
    step_tol: float = 1e-4,
    merit_tol: float = 1e-6,
    progress: Callable[[str], None] | None = None,
) -> DesignResult:
    """Minimise the weighted objectives under the constraints (module notes)."""
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    u = problem.u_of([v.initial for v in problem.variables])
    ev = problem.evaluate(u)
    if not ev.converged:
        raise RuntimeError(
            "the initial design's steady state did not converge at every operating point; "
            "a design study needs a pump that solves"
        )
    initial = ev
    merit = _Merit(problem, weights, list(constraints), initial)
    lam = np.zeros(len(merit.limits))
    mu = 10.0
    lbfgs = optax.scale_by_lbfgs(memory_size=10)
    state = lbfgs.init(jnp.asarray(u))
    phi, grad, g = merit.merit(ev, lam, mu)
    history = []
    f0 = merit.objective(ev)[0]

    def record(k, ev, phi, step, evals):
        row = {
            "iteration": k,
            "evaluations": evals,
            "seconds": round(time.perf_counter() - t0, 2),
            "merit": phi,
            "objective": merit.objective(ev)[0],
            "step": step,
        }
        for v, x in zip(problem.variables, ev.x, strict=True):
            row[v.key] = float(x)
        for n in problem.objectives:
            row[n] = float(np.mean(ev.report["objectives"][n]))
        for c in merit.constraints:
            row[c.text()] = _true_constraint(ev, c.name)
        history.append(row)
        parts = ", ".join(
            f"{v.key.split('.')[-1]}={x:.5g}" for v, x in zip(problem.variables, ev.x, strict=True)
        )
        say(
            f"iteration {k:3d}: objective {row['objective']:.6g}, merit {phi:.6g}, "
            f"worst constraint {np.max(merit.constraints_at(ev)[0], initial=-np.inf):+.3g}, "
            f"{parts} ({row['seconds']:.0f} s)"
        )

    evals = 1
    record(0, ev, phi, 0.0, evals)
    converged, message = False, f"stopped after {max_iter} iterations"
    worst_prev = np.max(np.maximum(g, 0.0), initial=0.0)
    stall = 0
    k = 0
    first = True
    while k < max_iter:
        d, state_new = lbfgs.update(jnp.asarray(grad), state, jnp.asarray(u))
        d = -np.asarray(d, dtype=float)
        if first or not np.dot(d, grad) < 0:
            d = -grad  # steepest descent: the first step, and whenever L-BFGS is not descending
        big = np.max(np.abs(d))
        cap = 0.5 if first else 1.5
        if big > cap:
            d = d * (cap / big)
        slope = float(np.dot(d, grad))
        t, accepted = 1.0, None
        for _ in range(6):
            trial = problem.evaluate(u + t * d)
            evals += 1
            if trial.converged:
                phi_t, grad_t, g_t = merit.merit(trial, lam, mu)
                if np.isfinite(phi_t) and phi_t <= phi + 1e-4 * t * slope:
                    accepted = (trial, phi_t, grad_t, g_t)
                    break
            t *= 0.5
        k += 1
        if accepted is None:
            stall += 1
            record(k, ev, phi, 0.0, evals)
            if stall >= 2:
                message = "no step lowered the merit function (a local minimum within tolerance)"
                converged = bool(np.all(merit.constraints_at(ev)[0] <= 1e-3))
                break
            state = lbfgs.init(jnp.asarray(u))  # restart the curvature pairs
            first = True
            continue
        stall = 0
        first = False
        state = state_new
        step = float(np.max(np.abs(t * d)))
        dphi = phi - accepted[1]
        u = u + t * d
        ev, phi, grad, g = accepted
        record(k, ev, phi, step, evals)
        small = step < step_tol or abs(dphi) < merit_tol * max(1.0, abs(phi))
        if small:
            worst = np.max(np.maximum(g, 0.0), initial=0.0)
            if worst <= 1e-3:
                converged, message = True, "converged: step and merit change below tolerance"
                break
            lam = np.maximum(0.0, lam + mu * g)
            if worst > 0.25 * worst_prev:
                mu *= 10.0
            worst_prev = worst
            phi, grad, g = merit.merit(ev, lam, mu)
            state = lbfgs.init(jnp.asarray(u))
            first = True
    f_opt = merit.objective(ev)[0]
    return DesignResult(
        problem=problem,
        weights=dict(weights),
        constraints=list(merit.constraints),
        initial=initial,
        optimum=ev,
        history=history,
        iterations=k,
        converged=converged,
        message=message,
        seconds=time.perf_counter() - t0,
        objective_initial=f0,
        objective_optimum=f_opt,
    )


def optimise_design(
    pump,
    vary: Sequence[str],
    objectives,
    points: Sequence[tuple[float, float, float]],
    *,
    bounds: dict | None = None,
    constraints: Sequence[str | Constraint] = (),
    hold_displacement: bool = False,
    max_iter: int = 30,
    progress: Callable[[str], None] | None = None,
) -> DesignResult:
    """A design study in one call: vary the pump-file ``vary`` keys (``bounds``: key ->
    (lo, hi) in file units, default -+25 %) to minimise ``objectives`` (a name, a list of names
    or name -> weight), the mean over ``points`` ((rpm, bar gauge, degC) triples), under the
    validity constraints and ``constraints`` (``"NAME<=v"`` texts or :class:`Constraint`).
    ``result.pump`` is the optimised pump; :func:`gpjax_pump.design.report.summary` its summary.
    """
    from ..hydraulics.model import operating_point
    from .problem import variables_for

    if isinstance(objectives, str):
        objectives = [objectives]
    weights = dict(objectives) if isinstance(objectives, dict) else dict.fromkeys(objectives, 1.0)
    unknown = [n for n in weights if n not in OBJECTIVES]
    if unknown:
        raise ValueError(f"objectives {unknown}: allowed: " + ", ".join(OBJECTIVES))
    cons = [parse_constraint(c) if isinstance(c, str) else c for c in constraints]
    names = list(weights) + [c.name for c in cons if c.name in OBJECTIVES and c.name not in weights]
    n, p, t = (np.asarray(c, dtype=float) for c in zip(*points, strict=True))
    problem = DesignProblem(
        pump,
        variables_for(pump, list(vary), bounds),
        list(dict.fromkeys(names)),
        operating_point(n, p, 0.0, t),
        hold_displacement=hold_displacement,
        progress=progress,
    )
    return optimise(
        problem, weights, default_constraints(cons), max_iter=max_iter, progress=progress
    )
