"""The uncertainty of fitted values, and warnings where the data cannot pin them down.

The covariance is the Gauss-Newton one at the optimum, ``s^2 (J^T J)^-1`` in the parameters
(J of the weighted residuals), scaled by the residual variance ``s^2 = 2 cost / (n - p)`` (the
reduced chi-square, as ``scipy.optimize.curve_fit`` does by default), so it stays honest when
the stated uncertainties are off; the unscaled ``(J^T J)^-1`` is reported as well
(``std_unscaled``). Uncertainty of the operating point itself (speed, pressures, temperature) is
not propagated: the fit treats them as exact.

The identifiability checks work on the Jacobian with respect to relative changes of the
parameters, its columns normalised, so that they do not depend on the keys' units.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .problem import CalibrationProblem, Evaluation

__all__ = [
    "CONDITION_LIMIT",
    "CORRELATION_LIMIT",
    "REL_STD_LIMIT",
    "Uncertainty",
    "relative_covariance",
    "parameter_uncertainty",
]

REL_STD_LIMIT = 0.5
"""A relative 1 sigma above this flags a key as poorly identifiable."""
CONDITION_LIMIT = 1e3
"""Of the column-normalised Jacobian (its square, 1e6, of J^T J): above it the keys' weakest
combination is flagged."""
CORRELATION_LIMIT = 0.95
"""A correlation above this (in magnitude) flags the pair of keys."""


def relative_covariance(jrel):
    """Gauss-Newton 1 sigma of relative changes and the correlation matrix, from the weighted
    residuals' Jacobian with respect to relative changes of the parameters (its columns
    d r / d value times the value)."""
    cov = np.linalg.pinv(jrel.T @ jrel, rcond=1e-14)
    var = np.diag(cov)
    d = np.sqrt(np.maximum(var, 1e-300))
    return np.sqrt(np.maximum(var, 0.0)), cov / np.outer(d, d)


@dataclasses.dataclass
class Uncertainty:
    """1 sigma (scaled by ``s2`` and not), correlation, conditioning and their warnings.

    ``jacobian`` is d residual / d value (file units); ``condition_number`` and
    ``singular_values`` are of the column-normalised Jacobian in relative changes.
    """

    std: np.ndarray
    std_unscaled: np.ndarray
    correlation: np.ndarray
    condition_number: float
    singular_values: np.ndarray
    s2: float
    dof: int
    warnings: list[str]
    jacobian: np.ndarray


def parameter_uncertainty(prob: CalibrationProblem, ev: Evaluation, n_used: int) -> Uncertainty:
    """The uncertainty at ``ev`` from ``n_used`` residuals, with identifiability warnings (a key
    without effect, a near-singular Jacobian naming the keys of its weakest direction, a large
    relative 1 sigma, a value at its bound, strongly correlated pairs)."""
    p = len(prob.keys)
    dx = prob.dvalues_du(ev.u)
    jx = ev.jac / dx[None, :]  # d r / d value (file units)
    x = prob.values(ev.u)
    jrel = jx * np.where(x != 0, x, 1.0)[None, :]
    norms = np.linalg.norm(jrel, axis=0)
    warnings = []
    dead = [prob.keys[i] for i in range(p) if norms[i] == 0 or not np.isfinite(norms[i])]
    for k in dead:
        warnings.append(f"not identifiable: {k} has no effect on the fitted residuals")
    safe = np.where(norms > 0, norms, 1.0)
    sv = np.linalg.svd(jrel / safe[None, :], compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    dof = n_used - p
    s2 = 2.0 * ev.cost / dof if dof > 0 else 1.0
    if dof <= 0:
        warnings.append(
            f"{n_used} residuals for {p} parameters: no degrees of freedom left; std not scaled"
        )
    rel_un, corr = relative_covariance(jrel)
    std_un = rel_un * np.abs(x)
    std = std_un * math.sqrt(s2)
    if cond > CONDITION_LIMIT:
        _, _, vt = np.linalg.svd(jrel / safe[None, :])
        v = vt[-1]
        names = [prob.keys[i] for i in np.argsort(-np.abs(v)) if abs(v[i]) > 0.3]
        warnings.append(
            f"near-singular J^T W J (condition number {cond:.3g} of the normalised Jacobian, "
            f"{cond * cond:.3g} of J^T J): the data barely separate "
            + ", ".join(names)
            + "; their combination along the weakest direction is not identifiable"
        )
    for i, k in enumerate(prob.keys):
        rel = std[i] / abs(x[i]) if x[i] != 0 else math.inf
        if rel > REL_STD_LIMIT:
            warnings.append(
                f"poorly identifiable: {k} relative 1 sigma {100 * rel:.3g} % (> "
                f"{100 * REL_STD_LIMIT:g} %)"
            )
        s = 1.0 / (1.0 + math.exp(-ev.u[i]))
        if s < 1e-3 or s > 1 - 1e-3:
            lo, hi = prob.bounds[i]
            warnings.append(
                f"{k} = {x[i]:.6g} sits at its bound [{lo:g}, {hi:g}]; its std is not reliable"
            )
    for i in range(p):
        for j in range(i + 1, p):
            if abs(corr[i, j]) > CORRELATION_LIMIT:
                warnings.append(
                    f"strongly correlated: {prob.keys[i]} and {prob.keys[j]} "
                    f"(correlation {corr[i, j]:+.3f})"
                )
    return Uncertainty(std, std_un, corr, cond, sv, s2, dof, warnings, jx)
