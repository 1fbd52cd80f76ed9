"""The thesis's test grids for both reference pumps at 30 and 60 degC, as performance maps.

    .venv/bin/python experiments/thesis_grids.py [--quick] [--pumps ref-8.2cc ref-16cc]

Question: what does the model predict over the operating grids the thesis measured, so the maps
can be laid next to its figures (and, later, the bench data)? The grids follow
/work/shared/guide/reference-pumps.md ("Operating grids"):

- ref-8.2cc: 1000, 1500, ..., 3500 rpm x 50, 100, ..., 250 bar (60 points over both temperatures);
- ref-16cc: 500, 1000, ..., 3000 rpm x 50, 100, 150, 200, 240 bar (the thesis's range ends at
  240 bar, not 250), both at 30 and 60 degC, suction at atmospheric (0 bar gauge).

Each pump's map goes to ``experiments/results/thesis_grids/<pump>/``: points.csv, summary.json
and the figures of :mod:`gpjax_pump.plots.sweep`. ``--quick`` solves 2 points of ref-8.2cc
(1000 rpm, 50 bar, 30 and 60 degC) into ``.../quick/`` to check the script works. The full run
takes roughly a second per point after a compilation of a minute or two per pump. Uses the
CLI's persistent compilation cache.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import gpjax_pump
from gpjax_pump.cache import enable_compilation_cache
from gpjax_pump.maps import sweep
from gpjax_pump.plots.sweep import sweep_figures

GRIDS = {
    "ref-8.2cc": ([1000, 1500, 2000, 2500, 3000, 3500], [50, 100, 150, 200, 250]),
    "ref-16cc": ([500, 1000, 1500, 2000, 2500, 3000], [50, 100, 150, 200, 240]),
}
TEMPERATURES_C = [30, 60]
QUICK = {"ref-8.2cc": ([1000], [50])}
RESULTS = Path(__file__).resolve().parent / "results" / "thesis_grids"


def run_pump(name: str, speeds, pressures, temps, folder: Path, chunk_size=None) -> dict:
    pump = gpjax_pump.load_pump(name)
    res = sweep(pump, speeds, pressures, temps, chunk_size=chunk_size, source=name)
    folder.mkdir(parents=True, exist_ok=True)
    res.to_csv(folder / "points.csv")
    plots, notes = sweep_figures(res, folder, title=name)
    summary = {
        **res.summary(),
        "failures": [
            {k: r[k] for k in ("speed_rpm", "p_delivery_bar", "T_oil_degC", "result")}
            for r in res.rows
            if r["converged"] is not True
        ],
        "files": [str(folder / "points.csv")] + [str(p) for p in plots],
        "notes": notes,
    }
    (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(
        f"{name}: {res.points} points, {res.converged} converged, {res.failed} failed, "
        f"{res.seconds:.0f} s -> {folder}",
        file=sys.stderr,
    )
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="2 points of ref-8.2cc only")
    ap.add_argument("--pumps", nargs="+", default=list(GRIDS), choices=list(GRIDS))
    ap.add_argument("--chunk-size", type=int, default=None)
    args = ap.parse_args(argv)
    enable_compilation_cache()

    grids = QUICK if args.quick else {k: GRIDS[k] for k in args.pumps}
    out = {}
    for name, (speeds, pressures) in grids.items():
        folder = RESULTS / ("quick" if args.quick else name)
        out[name] = run_pump(name, speeds, pressures, TEMPERATURES_C, folder, args.chunk_size)
    print(
        json.dumps(
            {
                k: {x: v[x] for x in ("points", "converged", "failed", "seconds")}
                for k, v in out.items()
            }
        )
    )
    return 0 if all(v["failed"] == 0 for v in out.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
