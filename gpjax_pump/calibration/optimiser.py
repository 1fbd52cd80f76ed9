"""Levenberg-Marquardt on a :class:`~gpjax_pump.calibration.problem.CalibrationProblem`.

The loop is written here rather than taken from ``optimistix.LevenbergMarquardt``: a bench
point whose periodic solve fails at a trial parameter must reject the step rather than feed
NaN to the solver, the user wants progress per iteration, and one compiled function that
returns the residuals *and* the Jacobian at each trial point (reused when the step is accepted,
the common case) compiles once, where optimistix would compile the solve inside its own loop,
twice (value and tangent).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .problem import CalibrationProblem, Evaluation

__all__ = ["Run", "levenberg_marquardt"]


@dataclasses.dataclass
class Run:
    """One start's outcome: the best evaluation, counts, whether and why it stopped."""

    best: Evaluation
    iterations: int
    evaluations: int
    converged: bool
    reason: str
    history: list


def levenberg_marquardt(
    prob: CalibrationProblem,
    first: Evaluation,
    max_steps: int,
    ftol: float,
    xtol: float,
    gtol: float,
    label: str = "",
) -> Run:
    """Marquardt-scaled LM with Nielsen's damping update; a trial point where an active bench
    point fails to converge counts as a failed step (more damping), never as data."""
    cur = first
    lam, nu = 1e-3, 2.0
    history = [cur.cost]
    evaluations = 0
    reason, converged = f"max_steps = {max_steps} reached", False
    for it in range(1, max_steps + 1):
        J, r = cur.jac, cur.r
        g = J.T @ r
        jtj = J.T @ J
        d = np.sqrt(np.maximum(np.diag(jtj), 1e-300))
        if np.max(np.abs(g) / d) <= gtol * max(1.0, math.sqrt(2.0 * cur.cost)):
            reason, converged = "gradient below gtol", True
            break
        a = np.vstack([J, math.sqrt(lam) * np.diag(d)])
        b = np.concatenate([-r, np.zeros(len(d))])
        step = np.linalg.lstsq(a, b, rcond=None)[0]
        trial_u = cur.u + step
        trial = prob.evaluate(trial_u)
        evaluations += 1
        ok = bool(np.all(trial.converged[prob.active])) and np.all(np.isfinite(trial.r))
        predicted = -(g @ step) - 0.5 * step @ jtj @ step
        actual = cur.cost - trial.cost if ok else -np.inf
        rho = actual / predicted if predicted > 0 else -np.inf
        small_step = np.max(np.abs(step)) <= xtol * (1.0 + np.max(np.abs(cur.u)))
        if ok and actual > 0 and rho > 0:
            rel = actual / max(cur.cost, 1e-300)
            cur = trial
            lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            history.append(cur.cost)
            prob.progress(
                f"{label}iteration {it}: cost {cur.cost:.6g}, values "
                + ", ".join(
                    f"{k}={v:.6g}" for k, v in zip(prob.keys, prob.values(cur.u), strict=True)
                )
            )
            if small_step:
                reason, converged = "step below xtol", True
                break
            if rel <= ftol:
                reason, converged = "relative cost decrease below ftol", True
                break
        else:
            why = "a bench point did not converge" if not ok else "no decrease"
            prob.progress(f"{label}iteration {it}: step rejected ({why}), damping {lam * nu:.3g}")
            lam *= nu
            nu *= 2.0
            if small_step:
                reason, converged = "step below xtol (no further decrease)", True
                break
            if lam > 1e12:
                reason = "damping exceeded 1e12 without a decrease"
                break
    else:
        it = max_steps
    return Run(cur, it, evaluations, converged, reason, history)
