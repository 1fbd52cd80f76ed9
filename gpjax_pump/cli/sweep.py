"""``gpjax-pump sweep PUMP``: a performance map over speed x delivery pressure x temperature.

Solves the periodic steady state at every point of the grid in batches
(:func:`gpjax_pump.maps.sweep`) and writes ``DIR/points.csv`` (one row per point, units in the
column names, ``converged`` and ``result`` columns), ``DIR/summary.json`` (the grid, the counts,
the times, the pump and its overrides) and the map's figures (:mod:`gpjax_pump.plots.sweep`).

An axis is ``start:stop:step`` (stop included when it falls on the grid), a list ``a,b,c`` or
one number. Every option and every grid value is checked before any work, and nothing is
written on bad input (exit 2). Files appear whole or not at all; the figures are drawn into a
temporary folder inside DIR and moved in once all are complete. Exit 1 when any point failed
(the files are still written), 0 when all converged.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

from .common import (
    UsageError,
    add_command,
    add_grid_options,
    add_json_option,
    add_pump_argument,
    add_suction_option,
    check_output_dir,
    emit,
    geometry_of,
    grid_of,
    info,
    load_pump_from_args,
    programs_dir,
    staged_files,
    write_json,
)

__all__ = ["register", "run"]


def _chunk_size(text):
    if text is None:
        return None
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1 or str(n) != str(text).strip():
        raise UsageError(f"--chunk-size {text}: invalid; allowed: an integer >= 1")
    return n


HELP = "performance map over speed x pressure x temperature: CSV, summary, figures"
DESCRIPTION = (
    "Solve the periodic steady state of a pump (name or file) at every point "
    "of a grid of speed x delivery pressure x temperature, batched and sharded over the "
    "JAX devices, and write DIR/points.csv, DIR/summary.json and the map's figures. An axis "
    "is start:stop:step (stop included), a,b,c or one number. The first run compiles for "
    "a minute or two (the persistent cache shortens later runs). Exit 2 for bad input "
    "(nothing written), 1 when any point failed (files still written), 0 otherwise."
)


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "sweep", run, HELP, DESCRIPTION)
    add_pump_argument(parser)
    add_grid_options(parser)
    add_suction_option(parser)
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="folder for points.csv, summary.json, figures"
    )
    parser.add_argument(
        "--chunk-size",
        default=None,
        metavar="N",
        help="points solved together (default: all, up to 64 per device)",
    )
    parser.add_argument(
        "--batch",
        default="auto",
        choices=("auto", "vmap", "map"),
        help="how a device solves its points: vectorised (vmap), one after the other in the "
        "compiled program (map), or auto (map on a CPU, vmap on an accelerator)",
    )
    parser.add_argument("--no-plot", action="store_true", help="write no figures")
    add_json_option(parser)
    return parser


def run(args: argparse.Namespace) -> int:
    from ..maps import grid_points, sweep
    from ..solver import check_operating_point

    speeds, pressures, temps = grid_of(args)
    chunk = _chunk_size(args.chunk_size)
    if not math.isfinite(args.suction_bar):
        raise UsageError(f"--suction-bar {args.suction_bar}: invalid; allowed: a finite number")
    out_dir, _ = check_output_dir("--out", args.out)
    pts = grid_points(speeds, pressures, temps)
    check_operating_point(pts[:, 0], pts[:, 1], args.suction_bar, pts[:, 2])
    pump, warnings = load_pump_from_args(args, echo_warnings=True)
    name = pump.name or str(args.pump)
    info(
        f"sweeping {name}: {len(speeds)} speeds x {len(pressures)} pressures x "
        f"{len(temps)} temperatures = {len(pts)} points (building the model, then compiling)"
    )
    t_geo = time.perf_counter()
    geometry = geometry_of(args, pump)
    t_geo = time.perf_counter() - t_geo
    res = sweep(
        pump,
        speeds,
        pressures,
        temps,
        p_suction_bar=args.suction_bar,
        chunk_size=chunk,
        source=str(args.pump),
        batch=args.batch,
        geometry=geometry,
        programs=programs_dir(args),
    )
    # The model's build time includes the geometry's, loaded or built before the sweep.
    res = dataclasses.replace(res, build_seconds=res.build_seconds + t_geo)

    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = res.to_csv(out_dir / "points.csv")
    plots, notes = [], []
    if not args.no_plot:
        from ..plots.sweep import sweep_figures

        def draw(stage):
            drawn, found = sweep_figures(res, stage, title=name)
            notes.extend(found)
            return drawn

        plots = staged_files(out_dir, draw, prefix="sweep-plots")
    for note in notes:
        info(f"note: {note}")

    summary_path = out_dir / "summary.json"
    failures = [
        {k: r.get(k) for k in ("speed_rpm", "p_delivery_bar", "T_oil_degC", "result")}
        for r in res.rows
        if r.get("converged") is not True
    ]
    payload = {
        "source": str(args.pump),
        "pump": pump.name,
        "overrides": list(args.overrides),
        **res.summary(),
        "failures": failures,
        "files": {"points_csv": str(csv_path), "summary_json": str(summary_path), "plots": plots},
        "notes": notes,
        "warnings": warnings,
    }
    write_json(summary_path, payload)

    def human() -> str:
        lines = [
            f"{name}: {res.points} points, {res.converged} converged, {res.failed} failed",
            f"time: model {res.build_seconds:.1f} s, solve {res.seconds:.1f} s "
            f"({len(res.chunk_seconds)} chunk(s) of {res.chunk_size} on {res.devices} device(s))",
            f"table: {csv_path}",
            f"summary: {summary_path}",
        ]
        lines += [f"figure: {p}" for p in plots]
        lines += [
            f"failed: {f['speed_rpm']:g} rpm, {f['p_delivery_bar']:g} bar, "
            f"{f['T_oil_degC']:g} degC: {f['result']}"
            for f in failures
        ]
        return "\n".join(lines)

    emit(args, payload, human)
    if failures:
        info(f"error: {len(failures)} of {res.points} points failed (see the result column)")
        return 1
    return 0
