"""Experiment design on ref-8.2cc: how many bench points, and which, pin the lateral gap to 5 %?

    .venv/bin/python experiments/design_study.py [--quick] [--out DIR]

The truth is the calibration study's (``calibration/recover_8p2cc.py``): flank formulation 2,
``lateral_gap.height_mm`` +30 %, ``leakage.flank.cq_max`` -40 %, ``leakage.flank.lambda_crit``
x3, and the three keys are fitted together to flow and torque with the thesis bench's noise
(flow 0.75 L/min, torque 0.5 N m, 1 sigma). The Fisher information at the truth is computed
once over two candidate grids:

* the thesis grid, 1000-3500 rpm x 50-250 bar x 30 and 60 degC (60 points);
* a wide grid a bench can run, 300-3500 rpm x 20-300 bar x 20-90 degC.

For each grid it prints and records the 1 sigma of the whole grid measured once, and the
D-optimal design of N points for growing N, with the smallest N whose lateral-gap 1 sigma is
5 % or less. Each point is measured once; repeating the design r times divides every 1 sigma
by sqrt(r), which the record states as well. Writes ``design_study.json`` and a figure of
sigma against N under ``--out`` (default ``experiments/results/design_study/``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from gpjax_pump.cache import enable_compilation_cache
from gpjax_pump.calibration.design import candidate_information, exchange_design
from gpjax_pump.geometry.build import build_geometry
from gpjax_pump.pump.loader import load_pump
from gpjax_pump.pump.model import get_value

KEYS = ("lateral_gap.height_mm", "leakage.flank.cq_max", "leakage.flank.lambda_crit")
TRUTH_FACTORS = {KEYS[0]: 1.3, KEYS[1]: 0.6, KEYS[2]: 3.0}
BASE = {"leakage.flank.formulation": 2}
TARGET = 0.05
RESULTS = Path(__file__).resolve().parent / "results" / "design_study"


def say(s):
    print(s, file=sys.stderr, flush=True)


def grids(quick: bool) -> dict:
    if quick:
        return {"thesis": ([1000.0, 3500.0], [50.0, 250.0], [30.0, 60.0])}
    return {
        "thesis": ([1000.0 + 500.0 * i for i in range(6)], [50.0 * (i + 1) for i in range(5)],
                   [30.0, 60.0]),
        "wide": ([300.0, 600.0, 1000.0, 1500.0, 2000.0, 2500.0, 3500.0],
                 [20.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0], [20.0, 40.0, 60.0, 90.0]),
    }  # fmt: skip


def study(ci, name: str) -> dict:
    rel_all, _ = ci.sigma(range(ci.info.shape[0]))
    m = ci.info.shape[0]
    rows = []
    smallest = None
    for n in sorted({*range(2, min(m, 12) + 1), *range(12, m + 1, max(1, m // 12)), m}):
        picked = exchange_design(ci.info, n, "D")
        rel, _ = ci.sigma(picked)
        pts = [ci.grid[int(i)] for i in np.flatnonzero(ci.converged)[picked]]
        rows.append({"n": n, "std_relative": dict(zip(ci.keys, rel.tolist(), strict=True)),
                     "points": [list(p) for p in pts]})  # fmt: skip
        if smallest is None and rel[0] <= TARGET:
            smallest = rows[-1]
        say(f"  {name}: N = {n:3d}: gap {100 * rel[0]:6.2f} %, cq_max {100 * rel[1]:8.1f} %, "
            f"lambda_crit {100 * rel[2]:8.1f} %")  # fmt: skip
    gap_all = rel_all[0]
    return {
        "candidates": m,
        "dropped": int((~ci.converged).sum()),
        "std_relative_all_once": dict(zip(ci.keys, rel_all.tolist(), strict=True)),
        "designs": rows,
        "smallest_design_with_gap_5_percent": smallest,
        "repeats_of_the_whole_grid_for_gap_5_percent": math.ceil((gap_all / TARGET) ** 2),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one small grid (a smoke run)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    enable_compilation_cache()
    t0 = time.perf_counter()
    ref = load_pump("ref-8.2cc", BASE)
    truth = load_pump(
        "ref-8.2cc", {**BASE, **{k: get_value(ref, k) * f for k, f in TRUTH_FACTORS.items()}}
    )
    geo = build_geometry(ref)
    record = {"keys": list(KEYS), "truth_factors": TRUTH_FACTORS, "target_gap_std": TARGET}
    for name, (n, p, t) in grids(args.quick).items():
        say(f"{name} grid: {len(n) * len(p) * len(t)} candidates")
        ci = candidate_information(truth, n, p, t, KEYS, geometry=geo, progress=say)
        record[name] = {"speeds_rpm": n, "pressures_bar": p, "temperatures_degC": t,
                        "noise": ci.noise, **study(ci, name)}  # fmt: skip
    record["seconds"] = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "design_study.json").write_text(json.dumps(record, indent=1) + "\n")
    _figure(record, args.out / "design_study.png")
    say(f"wrote {args.out} in {record['seconds']:.0f} s")
    return 0


def _figure(record: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for name in ("thesis", "wide"):
        if name not in record:
            continue
        rows = record[name]["designs"]
        ns = [r["n"] for r in rows]
        for key, style in zip(KEYS, ("-", "--", ":"), strict=True):
            ax.plot(ns, [100 * r["std_relative"][key] for r in rows], style,
                    label=f"{name}: {key.split('.')[-1]}")  # fmt: skip
    ax.axhline(100 * TARGET, color="k", lw=0.8)
    ax.set_xlabel("points measured (D-optimal design)")
    ax.set_ylabel("relative 1 sigma [%]")
    ax.set_yscale("log")
    ax.set_title("ref-8.2cc, three keys, thesis bench noise")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
