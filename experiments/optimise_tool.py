"""Rack-tool study on ref-8.2cc: flow irregularity against root stress at fixed displacement.

    .venv/bin/python experiments/optimise_tool.py [--weights 0,0.25,0.5,0.75,1] [--out DIR]

The tool's tip radius (``tool.tip_radius_coeff``), the gear addendum it cuts
(``tool.dedendum_coeff``: r_a = m z / 2 + (h_f0 + x) m) and the profile shift
(``gears.profile_shift``) are varied, the width adjusted to hold the displacement, under the
tooth constraints (tip land, contact ratio, backlash at the tightest centre distance, undercut,
groove sealing). The two objectives pull apart: a longer tooth sweeps more per revolution at a
given width and smooths the flow, and it also carries the tip load on a longer lever.

For each weight w the study minimises (1 - w) flow_ripple + w root_stress (each divided by its
initial value; a weighted-sum Pareto front) at 2000 rpm, 150 bar, 40 degC. One compiled
program serves every weight. Writes ``optimise_tool.json`` and ``pareto.png`` under ``--out``
(default ``experiments/results/optimise_tool/``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from gpjax_pump.cache import enable_compilation_cache
from gpjax_pump.design import DesignProblem, variables_for
from gpjax_pump.design.optimise import default_constraints, optimise
from gpjax_pump.design.report import summary
from gpjax_pump.hydraulics.model import operating_point
from gpjax_pump.pump.loader import load_pump

KEYS = ("tool.tip_radius_coeff", "tool.dedendum_coeff", "gears.profile_shift")
BOUNDS = {KEYS[0]: (0.15, 0.40), KEYS[1]: (0.85, 1.10), KEYS[2]: (0.30, 0.55)}
RESULTS = Path(__file__).resolve().parent / "results" / "optimise_tool"


def say(s):
    print(s, file=sys.stderr, flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", default="0,0.25,0.5,0.75,1")
    ap.add_argument("--max-iter", type=int, default=20)
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    enable_compilation_cache()
    pump = load_pump("ref-8.2cc")
    variables = variables_for(pump, KEYS, BOUNDS)
    op = operating_point(np.array([2000.0]), np.array([150.0]), 0.0, np.array([40.0]))
    t0 = time.perf_counter()
    prob = DesignProblem(
        pump, variables, ["flow_ripple", "root_stress"], op, hold_displacement=True, progress=say
    )
    runs = []
    for w in (float(v) for v in args.weights.split(",")):
        weights = {"flow_ripple": 1.0 - w, "root_stress": w}
        weights = {k: v for k, v in weights.items() if v > 0}
        say(f"weight on root stress {w:g}")
        res = optimise(prob, weights, default_constraints(), max_iter=args.max_iter, progress=say)
        s = summary(res)
        runs.append({"weight_root_stress": w, **s, "history": res.history})
    record = {
        "pump": "ref-8.2cc",
        "point": "2000/150/40",
        "keys": KEYS,
        "bounds": BOUNDS,
        "runs": runs,
        "seconds_total": time.perf_counter() - t0,
    }
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "optimise_tool.json").write_text(json.dumps(record, indent=2, default=float) + "\n")
    from gpjax_pump.plots.geometry import new_figure, save_figure

    fig = new_figure((6.0, 4.5))
    ax = fig.subplots(1, 1)
    fr = [r["objectives"]["flow_ripple"]["optimum"] for r in runs]
    rs = [r["objectives"]["root_stress"]["optimum"] for r in runs]
    ax.plot(fr, rs, "o-", color="tab:blue", label="optimum per weight")
    for r, x, y in zip(runs, fr, rs, strict=True):
        ax.annotate(f"w={r['weight_root_stress']:g}", (x, y), fontsize=7, xytext=(4, 4),
                    textcoords="offset points")  # fmt: skip
    ax.plot(
        runs[0]["objectives"]["flow_ripple"]["initial"],
        runs[0]["objectives"]["root_stress"]["initial"],
        "k*",
        ms=10,
        label="ref-8.2cc",
    )
    ax.set_xlabel("flow ripple, peak to peak over mean [-]")
    ax.set_ylabel("root stress factor Y_Fa Y_Sa [-]")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, folder / "pareto.png")
    say(f"wrote {folder / 'optimise_tool.json'} ({record['seconds_total']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
