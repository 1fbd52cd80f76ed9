"""Experiment design: which operating points to measure so that the fitted keys are known best.

The Gauss-Newton covariance of a calibration is ``(J^T J)^-1`` in the weighted residuals' Jacobian
J (:mod:`.uncertainty`), and J does not depend on what the bench measures, only on where it
measures and how well (the stated 1 sigma of each channel). So before a point is measured, the
model's own Jacobian over a candidate grid, at the current estimate of the keys, tells what each
point would add: its Fisher information ``J_i^T J_i`` (its flow and torque rows together). A
design is the subset of ``budget`` candidates that maximises the information's determinant
(D-optimal: the smallest joint confidence ellipsoid) or minimises the trace of its inverse
(A-optimal: the smallest sum of the keys' relative variances), found by Fedorov exchanges of
one point for another from a greedy start and from random ones.

The 1 sigma reported are unscaled (``std_unscaled`` of a calibration): they assume the stated
channel uncertainties are right, here the thesis bench's (flow 0.75 L/min, torque 0.5 N m).
The information is that of the current estimate, so a design is only as good as the model at
the keys' initial values; after a first fit, designing again at the fitted values refines it.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..bench import THESIS_BENCH_UNCERTAINTY, parse_performance_csv
from ..bench.synth import check_grid
from ..pump.model import Pump
from .keys import check_fit_keys
from .problem import TARGETS, CalibrationError, CalibrationProblem

__all__ = [
    "CRITERIA",
    "CandidateInformation",
    "Design",
    "candidate_information",
    "design_experiment",
    "exchange_design",
    "information",
]

CRITERIA = ("D", "A")
"""D: maximise det of the information; A: minimise the trace of its inverse (relative)."""


@dataclasses.dataclass
class Design:
    """The chosen points and the 1 sigma they give, against the whole candidate grid's.

    ``std`` / ``std_reference``: key -> 1 sigma in the key's file unit, with the design and with
    every candidate measured once; ``*_relative``: the same over the keys' values.
    ``candidates``: how many candidates converged and were weighed; ``dropped``: those whose
    solve did not converge (left out of the design).
    """

    keys: tuple[str, ...]
    values: dict
    criterion: str
    budget: int
    points: list[dict]
    std: dict
    std_relative: dict
    std_reference: dict
    std_reference_relative: dict
    candidates: int
    dropped: list[dict]
    targets: tuple[str, ...]
    noise: dict
    seconds: float

    def to_json(self) -> dict:
        return {
            "criterion": self.criterion,
            "budget": self.budget,
            "fit": list(self.keys),
            "at": self.values,
            "targets": list(self.targets),
            "noise": self.noise,
            "design": self.points,
            "std": self.std,
            "std_relative": self.std_relative,
            "std_reference": self.std_reference,
            "std_reference_relative": self.std_reference_relative,
            "candidates": self.candidates,
            "dropped": self.dropped,
            "seconds": self.seconds,
        }


def information(jrel: np.ndarray, n: int, n_targets: int) -> np.ndarray:
    """Each candidate's Fisher information (n, p, p) from the weighted residuals' Jacobian in
    relative changes of the keys, whose rows are the targets' blocks of ``n`` points."""
    blocks = jrel.reshape(n_targets, n, -1)
    return np.einsum("tia,tib->iab", blocks, blocks)


def _score(f: np.ndarray, criterion: str, ridge: np.ndarray) -> float:
    """Larger is better: log det (D) or minus the trace of the inverse (A)."""
    m = f + ridge
    if criterion == "D":
        sign, logdet = np.linalg.slogdet(m)
        return logdet if sign > 0 else -math.inf
    try:
        return -float(np.trace(np.linalg.inv(m)))
    except np.linalg.LinAlgError:
        return -math.inf


def _exchange(info, chosen, criterion, ridge):
    """Fedorov exchanges from ``chosen``: swap a chosen point for an unchosen one while that
    improves the criterion. Returns (chosen, score)."""
    n = info.shape[0]
    chosen = list(chosen)
    total = info[chosen].sum(axis=0)
    current = _score(total, criterion, ridge)
    improved = True
    while improved:
        improved = False
        for a, b in itertools.product(range(len(chosen)), range(n)):
            if b in chosen:
                continue
            trial = total - info[chosen[a]] + info[b]
            s = _score(trial, criterion, ridge)
            margin = 1e-12 * max(1.0, abs(current)) if math.isfinite(current) else 0.0
            if s > current + margin:
                chosen[a], total, current, improved = b, trial, s, True
    return chosen, current


def exchange_design(info: np.ndarray, budget: int, criterion: str = "D", starts: int = 16):
    """The ``budget`` candidates (indices, sorted) of the best design found: Fedorov exchanges
    (swap a chosen point for an unchosen one while the criterion improves) from a greedy start
    and from ``starts`` random ones (seeded, so the answer is repeatable), the best kept.

    One exchange at a time stops at local optima (on random sets of ten candidates the A
    criterion's greedy start alone ended 2 % off in one case of twelve), hence the restarts. A
    ridge of 1e-10 of the mean information's scale lets the greedy start below as many points
    as keys, where the information is still singular."""
    n, p, _ = info.shape
    if not 1 <= budget <= n:
        raise ValueError(f"budget = {budget}; allowed: 1 to the {n} candidates")
    scale = float(np.trace(info.sum(axis=0))) / max(n * p, 1)
    ridge = 1e-10 * max(scale, 1e-300) * np.eye(p)
    greedy: list[int] = []
    total = np.zeros((p, p))
    for _ in range(budget):
        rest = [i for i in range(n) if i not in greedy]
        best = max(rest, key=lambda i: _score(total + info[i], criterion, ridge))
        greedy.append(best)
        total = total + info[best]
    rng = np.random.default_rng(0)
    tries = [greedy] + [list(rng.choice(n, budget, replace=False)) for _ in range(starts)]
    results = [_exchange(info, t, criterion, ridge) for t in tries]
    chosen, _ = max(results, key=lambda r: r[1])
    return sorted(int(i) for i in chosen)


def _candidate_data(pump_name: str, grid, targets: Sequence[str]):
    """A bench file of the candidate grid with placeholder readings and the thesis bench's
    stated 1 sigma: the Jacobian, which is all a design needs, does not see the readings."""
    header = ["speed_rpm", "p_suction_bar", "p_delivery_bar", "T_oil_degC"]
    std = {}
    for t, col in (("flow", "flow_lpm"), ("torque", "torque_Nm")):
        if t in targets:
            header += [col, f"{col}_std"]
            std[col] = float(THESIS_BENCH_UNCERTAINTY[f"{col}_std"].std(np.zeros(1))[0])
    lines = [f"# note: candidate grid of an experiment design for {pump_name}, not measured"]
    lines.append(",".join(header))
    for n, p, t in grid:
        row = [repr(float(n)), "0.0", repr(float(p)), repr(float(t))]
        for s in std.values():
            row += ["1.0", repr(s)]
        lines.append(",".join(row))
    return parse_performance_csv("\n".join(lines) + "\n"), std


@dataclasses.dataclass
class CandidateInformation:
    """The Fisher information of every converged candidate, (m, p, p) in relative changes of
    the keys, with the grid, the converged mask and the keys' values (file units)."""

    keys: tuple[str, ...]
    values: np.ndarray
    grid: list[tuple[float, float, float]]
    converged: np.ndarray
    info: np.ndarray
    targets: tuple[str, ...]
    noise: dict

    def sigma(self, picked) -> tuple[np.ndarray, np.ndarray]:
        """(relative, file-unit) 1 sigma of the keys from the candidates ``picked`` (indices
        into :attr:`info`), each measured once."""
        cov = np.linalg.pinv(self.info[list(picked)].sum(axis=0), rcond=1e-14)
        rel = np.sqrt(np.maximum(np.diag(cov), 0.0))
        return rel, rel * np.abs(self.values)


def candidate_information(
    pump: Pump,
    speeds_rpm: Sequence[float],
    pressures_bar: Sequence[float],
    temperatures_degC: Sequence[float],
    fit: Sequence[str],
    *,
    targets: Sequence[str] = TARGETS,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    geometry=None,
    progress: Callable[[str], None] | None = None,
    programs=None,
) -> CandidateInformation:
    """The model's Jacobian over the grid speeds x pressures x temperatures (suction at 0 bar
    gauge) at the keys' values in ``pump``, as each point's information."""
    say = progress or (lambda s: None)
    problems = check_grid(speeds_rpm, pressures_bar, temperatures_degC)
    if problems:
        raise CalibrationError("; ".join(problems))
    grid = list(itertools.product(speeds_rpm, pressures_bar, temperatures_degC))
    data, std = _candidate_data(pump.name or "the pump", grid, targets)
    prob = CalibrationProblem(
        pump, data, fit, bounds, geometry=geometry, targets=targets, progress=say,
        programs=programs,
    )  # fmt: skip
    p = len(prob.keys)
    say(f"the Jacobian at {len(grid)} candidate points (the first evaluation compiles, minutes)")
    u0 = prob.u_of(prob.initial)
    ev = prob.evaluate(u0)
    x = prob.values(u0)
    jrel = ev.jac / prob.dvalues_du(u0)[None, :] * np.where(x != 0, x, 1.0)[None, :]
    ok = np.asarray(ev.converged, dtype=bool) & np.all(
        np.isfinite(jrel.reshape(len(prob.targets), len(grid), p)), axis=(0, 2)
    )
    info = information(np.nan_to_num(jrel), len(grid), len(prob.targets))[ok]
    return CandidateInformation(
        keys=prob.keys,
        values=x,
        grid=grid,
        converged=ok,
        info=info,
        targets=prob.targets,
        noise={f"{c}_std": v for c, v in std.items()},
    )


def design_experiment(
    pump: Pump,
    speeds_rpm: Sequence[float],
    pressures_bar: Sequence[float],
    temperatures_degC: Sequence[float],
    fit: Sequence[str],
    budget: int,
    *,
    criterion: str = "D",
    targets: Sequence[str] = TARGETS,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    geometry=None,
    progress: Callable[[str], None] | None = None,
    programs=None,
) -> Design:
    """The ``budget`` operating points of the grid speeds x pressures x temperatures (suction
    at 0 bar gauge) that pin down the keys ``fit`` best at their values in ``pump``."""
    t0 = time.perf_counter()
    if criterion not in CRITERIA:
        raise CalibrationError(f"criterion = {criterion!r}; allowed: one of {', '.join(CRITERIA)}")
    n_grid = len(speeds_rpm) * len(pressures_bar) * len(temperatures_degC)
    if not isinstance(budget, int) or not 1 <= budget <= n_grid:
        raise CalibrationError(f"budget = {budget!r}; allowed: 1 to the {n_grid} candidates")
    p = len(check_fit_keys(fit))
    n_targets = len(tuple(targets))
    if budget * n_targets < p:
        raise CalibrationError(
            f"budget = {budget}: {budget * n_targets} readings cannot determine {p} keys; "
            f"allowed: at least {math.ceil(p / n_targets)} points"
        )
    ci = candidate_information(
        pump, speeds_rpm, pressures_bar, temperatures_degC, fit, targets=targets,
        bounds=bounds, geometry=geometry, progress=progress, programs=programs,
    )  # fmt: skip
    where = np.flatnonzero(ci.converged)
    if budget > where.size:
        raise CalibrationError(
            f"budget = {budget}: only {where.size} of the {n_grid} candidates converged"
        )
    picked = exchange_design(ci.info, budget, criterion)
    rel_d, std_d = ci.sigma(picked)
    rel_r, std_r = ci.sigma(range(where.size))

    def point(i):
        n, pd, t = ci.grid[i]
        return {"speed_rpm": float(n), "p_delivery_bar": float(pd), "T_oil_degC": float(t)}

    keys = ci.keys
    return Design(
        keys=keys,
        values={k: float(v) for k, v in zip(keys, ci.values, strict=True)},
        criterion=criterion,
        budget=budget,
        points=[point(int(where[i])) for i in picked],
        std=dict(zip(keys, std_d.tolist(), strict=True)),
        std_relative=dict(zip(keys, rel_d.tolist(), strict=True)),
        std_reference=dict(zip(keys, std_r.tolist(), strict=True)),
        std_reference_relative=dict(zip(keys, rel_r.tolist(), strict=True)),
        candidates=int(where.size),
        dropped=[point(i) for i in range(n_grid) if not ci.converged[i]],
        targets=ci.targets,
        noise=ci.noise,
        seconds=time.perf_counter() - t0,
    )
