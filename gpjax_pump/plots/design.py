"""Figures of a design study: convergence, the objective along each variable through the
optimum, and a chamber's pressure over the shaft angle before and after."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import units as u
from .geometry import new_figure, save_figure

__all__ = ["convergence_figure", "scan_figure", "trapped_pressure_figure"]


def convergence_figure(res, path) -> Path:
    """The weighted objective and each variable against the iteration."""
    h = res.history
    it = [r["iteration"] for r in h]
    fig = new_figure((10.0, 4.0))
    a, b = fig.subplots(1, 2)
    a.plot(it, [r["objective"] for r in h], "o-", label="objective (true means)")
    a.plot(it, [r["merit"] for r in h], "s--", ms=3, label="merit (smooth, with penalties)")
    a.set_xlabel("iteration")
    a.set_ylabel("weighted objective [-] (1: initial design)")
    a.grid(True, lw=0.3)
    a.legend(fontsize=8)
    for v in res.problem.variables:
        x = np.array([r[v.key] for r in h])
        b.plot(it, (x - v.lower) / (v.upper - v.lower), "o-", ms=3, label=f"{v.key} [{v.unit}]")
    b.set_ylim(-0.02, 1.02)
    b.set_xlabel("iteration")
    b.set_ylabel("variable, as a fraction of its bounds")
    b.grid(True, lw=0.3)
    b.legend(fontsize=7)
    return save_figure(fig, path)


def scan_figure(res, scans: dict, path) -> Path:
    """The weighted objective along each variable through the optimum."""
    n = len(scans)
    fig = new_figure((4.2 * n, 3.6))
    axes = np.atleast_1d(fig.subplots(1, n))
    for ax, (v, (xs, fs)) in zip(
        axes, zip(res.problem.variables, scans.values(), strict=True), strict=True
    ):
        ax.plot(xs, fs, "o-", color="tab:blue")
        j = res.problem.variables.index(v)
        ax.axvline(res.optimum.x[j], color="tab:red", lw=1.0, label="optimum")
        ax.axvline(v.initial, color="0.5", lw=1.0, ls="--", label="initial")
        ax.set_xlabel(f"{v.key} [{v.unit}]")
        ax.grid(True, lw=0.3)
    axes[0].set_ylabel("weighted objective [-]")
    axes[0].legend(fontsize=8)
    return save_figure(fig, path)


def trapped_pressure_figure(res, path) -> Path:
    """The reference chamber's pressure over one revolution before and after, first point."""
    op = res.problem.op
    fig = new_figure((8.0, 4.0))
    ax = fig.subplots(1, 1)
    for tag, ev, style in (("initial", res.initial, "--"), ("optimised", res.optimum, "-")):
        p = np.asarray(ev.report["chamber_pressure"][0]) / u.BAR
        phi = np.linspace(0.0, 360.0, p.size, endpoint=False)
        ax.plot(phi, p, style, lw=1.2, label=tag)
    ax.axhline(float(op.p_delivery[0]) / u.BAR, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("shaft angle [deg]")
    ax.set_ylabel("chamber pressure [bar gauge]")
    ax.set_title(
        f"tooth space V1,0 at {float(op.speed[0]) / u.RPM:g} rpm, "
        f"{float(op.p_delivery[0]) / u.BAR:g} bar, {float(op.temperature[0]) - u.KELVIN:g} degC",
        fontsize=10,
    )
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)
