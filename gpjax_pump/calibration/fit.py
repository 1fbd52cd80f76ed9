""":func:`calibrate`: starts, Levenberg-Marquardt runs, uncertainty, the result."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ..bench import PerformanceData
from ..pump.model import Pump
from .optimiser import levenberg_marquardt
from .problem import CalibrationError, CalibrationProblem
from .result import CalibrationResult, bench_points, rms_residuals
from .uncertainty import parameter_uncertainty

__all__ = ["calibrate"]

MULTISTART_SPREAD = 0.05
"""Relative spread of a key's final values between starts above which multistart warns."""


def calibrate(
    pump: Pump,
    data: PerformanceData,
    fit: Sequence[str],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    multistart: int = 0,
    max_steps: int = 30,
    progress: Callable[[str], None] | bool | None = None,
    *,
    geometry=None,
    targets: Sequence[str] | None = None,
    initial: Mapping[str, float] | None = None,
    seed: int = 0,
    ftol: float = 1e-8,
    xtol: float = 1e-5,
    gtol: float = 1e-6,
    programs: str | os.PathLike | None = None,
) -> CalibrationResult:
    """Fit the pump-file keys ``fit`` to the bench ``data`` by weighted least squares.

    Args:
        pump: the starting pump; its values of ``fit`` are the initial guess.
        data: validated bench data (:func:`gpjax_pump.bench.load_performance_csv`).
        fit: dotted keys (differentiable numbers, e.g. ``"lateral_gap.height_mm"``).
        bounds: ``{key: (lo, hi)}`` in file units; default a factor 5 either side of the initial
            value, clipped to the key's schema range.
        multistart: further starts drawn uniformly inside the bounds (in the transform's
            space, seeded), the best final cost wins.
        max_steps: most LM iterations per start (each is one residual-and-Jacobian evaluation);
            0 fits nothing and reports the uncertainty at the initial values (what the data
            could pin down there).
        progress: a function of one message, True for stderr, None/False for silence.
        geometry: the pump's geometry tables if already built.
        targets: ``("flow",)``, ``("torque",)`` or both; default whatever the data holds.
        initial: start values (file units) other than the pump's.
        programs: a folder to keep the exported residual-and-Jacobian program in between
            processes (what the CLI passes), or None.

    Returns:
        a :class:`CalibrationResult`.

    Raises:
        PumpFileError: a bad key or bounds (before any work); CalibrationError: a target the
        data do not hold, or no usable points.
    """
    if progress is True:
        import sys

        def progress(s):
            print(s, file=sys.stderr, flush=True)

    if max_steps < 0 or multistart < 0:
        raise CalibrationError(
            f"max_steps = {max_steps}, multistart = {multistart}: allowed: integers >= 0"
        )
    t0 = time.perf_counter()
    prob = CalibrationProblem(
        pump,
        data,
        fit,
        bounds,
        geometry=geometry,
        targets=targets,
        progress=progress or None,
        programs=programs,
    )
    say = prob.progress
    x0 = prob.initial.copy()
    if initial:
        for k, v in initial.items():
            x0[prob.keys.index(k)] = float(v)
    u0 = prob.u_of(x0)
    say(
        f"fitting {', '.join(prob.keys)} to {data.n_points()} bench points "
        f"({', '.join(prob.targets)}); the first evaluation compiles (minutes)"
    )
    first = prob.evaluate(u0)
    warnings = []
    if data.is_synthetic():
        warnings.append("the bench file is marked synthetic: generated data, not measurements")
    bad = ~first.converged
    if np.any(bad):
        rows = data.rows[bad].tolist()
        warnings.append(
            f"{int(bad.sum())} bench point(s) where the model did not converge at the initial "
            f"values are excluded from the fit: file rows {rows}"
        )
        prob.active = first.converged.copy()
        if not prob.active.any():
            raise CalibrationError("the model converged at none of the bench points")
        first = prob.evaluate(u0)
    n_used = int(prob.active.sum()) * len(prob.targets)
    if n_used < len(prob.keys):
        warnings.append(f"fewer residuals ({n_used}) than fitted parameters ({len(prob.keys)})")
    before = first
    runs = [levenberg_marquardt(prob, first, max_steps, ftol, xtol, gtol)]
    starts = [{"start": 0, "initial": x0.tolist()}]
    rng = np.random.default_rng(seed)
    for s in range(1, multistart + 1):
        t = rng.uniform(0.1, 0.9, size=len(prob.keys))
        us = np.log(t) - np.log1p(-t)
        starts.append({"start": s, "initial": prob.values(us).tolist()})
        say(f"start {s}/{multistart} from " + ", ".join(f"{v:.4g}" for v in prob.values(us)))
        ev = prob.evaluate(us)
        if not np.all(ev.converged[prob.active]):
            starts[-1]["skipped"] = "a bench point did not converge at this start"
            runs.append(None)
            continue
        runs.append(levenberg_marquardt(prob, ev, max_steps, ftol, xtol, gtol, f"[{s}] "))
    for st_, run in zip(starts, runs, strict=True):
        if run is not None:
            st_.update(
                final=prob.values(run.best.u).tolist(),
                cost=run.best.cost,
                converged=run.converged,
                iterations=run.iterations,
            )
    best = min((r for r in runs if r is not None), key=lambda r: r.best.cost)
    if multistart:
        finals = np.array([s["final"] for s in starts if "final" in s])
        spread = np.ptp(finals, axis=0) / np.maximum(np.abs(finals.mean(axis=0)), 1e-300)
        for k, sp in zip(prob.keys, spread, strict=True):
            if sp > MULTISTART_SPREAD:
                warnings.append(
                    f"multistart: {k} ends {100 * sp:.3g} % apart between starts (local minima "
                    "or a flat direction)"
                )
    ev = best.best
    unc = parameter_uncertainty(prob, ev, n_used)
    warnings += unc.warnings
    if not best.converged:
        warnings.append(f"the fit did not converge: {best.reason}")
    values = prob.values(ev.u)
    rms = rms_residuals(data, before, ev, prob.active, prob.targets)
    return CalibrationResult(
        keys=prob.keys,
        units=tuple(s.unit for s in prob.specs),
        values=values,
        std=unc.std,
        std_unscaled=unc.std_unscaled,
        jacobian=unc.jacobian,
        initial=x0,
        bounds=prob.bounds,
        correlation=unc.correlation,
        condition_number=unc.condition_number,
        singular_values=unc.singular_values,
        s2=unc.s2,
        dof=unc.dof,
        cost_before=before.cost,
        cost_after=ev.cost,
        rms_flow_lpm_before=rms["flow_lpm"][0],
        rms_flow_lpm_after=rms["flow_lpm"][1],
        rms_torque_Nm_before=rms["torque_Nm"][0],
        rms_torque_Nm_after=rms["torque_Nm"][1],
        converged=best.converged,
        reason=best.reason,
        iterations=sum(r.iterations for r in runs if r is not None),
        evaluations=1 + sum(r.evaluations for r in runs if r is not None),
        seconds=time.perf_counter() - t0,
        warnings=warnings,
        points=bench_points(data, before, ev, prob.active, prob.targets),
        targets=prob.targets,
        uncertainty_defaults_used=data.uncertainty_defaults_used,
        uncertainty_descriptions=data.describe_uncertainties(),
        synthetic_data=data.is_synthetic(),
        starts=starts,
        pump=prob.pump_at(values),
        geometry_rebuilt=bool(prob.geometry_keys),
    )
