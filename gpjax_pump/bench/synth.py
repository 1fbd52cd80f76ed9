"""Synthetic bench data: the model's flow and torque on a grid, with the bench's sensor noise.

For testing a calibration against known "true" parameter values. The noise is that of the thesis
test bench (Table 16, one sigma, :data:`gpjax_pump.bench.THESIS_BENCH_UNCERTAINTY`), drawn with
``numpy.random.default_rng(seed)`` in a fixed order (every grid point's flow noise, then every
torque noise) so that a seed gives the same file whichever points converge. The file says it is
synthetic in its metadata lines (``# synthetic: true``, the pump, the overrides, seed, noise),
and carries the standard uncertainties used as ``*_std`` columns, so a fit weighs it as the
generator meant even with ``noise = "none"``.

Grid points where the model does not converge are left out of the file and listed in
:attr:`SynthResult.dropped` (and counted in the ``# nonconverged_dropped`` metadata line).
"""

from __future__ import annotations

import dataclasses
import itertools
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .. import units as u
from .columns import PERFORMANCE_COLUMNS, THESIS_BENCH_UNCERTAINTY
from .performance import PerformanceData
from .writers import write_performance_csv

__all__ = ["NOISE_CHOICES", "SynthResult", "check_grid", "synthesize", "write_synthetic"]

NOISE_CHOICES = ("default", "none")


class SynthError(ValueError):
    """Nothing to write (no grid point converged)."""


@dataclasses.dataclass
class SynthResult:
    """Rows (file units, the performance CSV's columns), metadata lines, dropped points."""

    rows: dict
    metadata: dict
    dropped: list[dict]
    seconds: float


def check_grid(speeds_rpm, pressures_bar, temperatures_degC, suction_bar: float = 0.0) -> list[str]:
    """Problems of a grid against the bench format's ranges, one line each (empty when fine)."""
    problems = []
    for name, values in (
        ("speed_rpm", speeds_rpm),
        ("p_delivery_bar", pressures_bar),
        ("T_oil_degC", temperatures_degC),
        ("p_suction_bar", [suction_bar]),
    ):
        spec = PERFORMANCE_COLUMNS[name]
        v = np.asarray(values, dtype=float)
        if v.size == 0:
            problems.append(f"{name}: no values given")
            continue
        bad = v[~(np.isfinite(v) & spec.in_range(v))]
        if bad.size:
            problems.append(f"{name} = {bad[0]:g} is outside {spec.allowed()}")
        if len(set(v.tolist())) != v.size:
            problems.append(f"{name}: a value is listed twice")
    low = [p for p in pressures_bar if p < suction_bar]
    if low:
        problems.append(
            f"p_delivery_bar = {low[0]:g} is below the suction pressure {suction_bar:g} bar"
        )
    return problems


def synthesize(
    pump,
    speeds_rpm: Sequence[float],
    pressures_bar: Sequence[float],
    temperatures_degC: Sequence[float],
    *,
    suction_bar: float = 0.0,
    noise: str = "default",
    seed: int = 0,
    geometry=None,
    source: str | None = None,
    overrides: Sequence[str] | Mapping | None = None,
    progress=None,
    programs=None,
) -> SynthResult:
    """The model's bench file on the grid speeds x pressures x temperatures (see the module).

    ``programs``: a folder for the exported forward solve (:func:`gpjax_pump.solver.forward`).
    """
    import time

    import jax.numpy as jnp

    from ..geometry import build as geometry_build
    from ..hydraulics.model import operating_point
    from ..solver import forward

    if noise not in NOISE_CHOICES:
        raise ValueError(f"noise = {noise!r}; allowed: one of {', '.join(NOISE_CHOICES)}")
    problems = check_grid(speeds_rpm, pressures_bar, temperatures_degC, suction_bar)
    if problems:
        raise ValueError("; ".join(problems))
    say = progress or (lambda s: None)
    t0 = time.perf_counter()
    grid = list(itertools.product(speeds_rpm, pressures_bar, temperatures_degC))
    n = np.asarray([g[0] for g in grid], dtype=float)
    p = np.asarray([g[1] for g in grid], dtype=float)
    t = np.asarray([g[2] for g in grid], dtype=float)
    if geometry is None:
        say("building the geometry tables (the first build compiles)")
        geometry = geometry_build.build_geometry(pump)
    op = operating_point(jnp.asarray(n), jnp.asarray(p), jnp.asarray(suction_bar + 0 * p), t)
    say(f"solving {len(grid)} operating points (the first solve compiles, minutes)")
    flow, torque, conv = forward(pump, geometry, op, programs=programs)
    flow = np.asarray(flow) / u.LPM
    torque = np.asarray(torque)
    conv = np.asarray(conv)

    rng = np.random.default_rng(seed)
    flow_std = THESIS_BENCH_UNCERTAINTY["flow_lpm_std"].std(np.where(conv, flow, 0.0))
    flow_noise = rng.normal(0.0, 1.0, size=len(grid)) * flow_std
    torque_std = THESIS_BENCH_UNCERTAINTY["torque_Nm_std"].std(np.where(conv, torque, 0.0))
    torque_noise = rng.normal(0.0, 1.0, size=len(grid)) * torque_std
    if noise == "none":
        flow_noise = np.zeros(len(grid))
        torque_noise = np.zeros(len(grid))
    keep = conv
    dropped = [
        {"speed_rpm": float(n[i]), "p_delivery_bar": float(p[i]), "T_oil_degC": float(t[i])}
        for i in np.flatnonzero(~keep)
    ]
    if not keep.any():
        raise SynthError("the model converged at none of the grid points; nothing to write")
    # The format has no negative flow; a noisy point that dips below zero is clipped (noted).
    noisy_flow = np.maximum(flow + flow_noise, 0.0)
    rows = {
        "speed_rpm": n[keep],
        "p_suction_bar": np.full(int(keep.sum()), float(suction_bar)),
        "p_delivery_bar": p[keep],
        "T_oil_degC": t[keep],
        "flow_lpm": noisy_flow[keep],
        "flow_lpm_std": flow_std[keep],
        "torque_Nm": (torque + torque_noise)[keep],
        "torque_Nm_std": torque_std[keep],
    }
    if isinstance(overrides, Mapping):
        over = "; ".join(f"{k}={v}" for k, v in overrides.items())
    else:
        over = "; ".join(overrides or [])
    noise_text = (
        "none (the model's values; std columns are the thesis Table 16 defaults)"
        if noise == "none"
        else "default: Gaussian, thesis Table 16 bench (flow "
        f"{THESIS_BENCH_UNCERTAINTY['flow_lpm_std'].absolute:g} L/min, torque "
        f"{THESIS_BENCH_UNCERTAINTY['torque_Nm_std'].absolute:g} N m, 1 sigma)"
    )
    metadata = {
        "synthetic": True,
        "note": "generated by the gpjax_pump model, not measured",
        "generator": "gpjax-pump bench synth",
        "pump": pump.name or "",
        "source": source or pump.name or "",
        "overrides": over or "none",
        "seed": int(seed),
        "noise": noise_text,
        "torque": "model",
        "nonconverged_dropped": len(dropped),
    }
    clipped = int(np.sum((flow + flow_noise < 0.0) & keep))
    if clipped:
        metadata["flow_clipped_at_zero"] = clipped
    return SynthResult(rows, metadata, dropped, time.perf_counter() - t0)


def write_synthetic(path: str | os.PathLike, result: SynthResult) -> PerformanceData:
    """Write a :class:`SynthResult` as a performance CSV (atomic, validated)."""
    return write_performance_csv(Path(path), result.rows, result.metadata)
