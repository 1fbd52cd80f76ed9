"""Relief-groove study on ref-8.2cc: lower the peak trapped pressure and the cavitation.

    .venv/bin/python experiments/optimise_grooves.py [--grid 9] [--max-iter 30] [--out DIR]

The two groove distances (``grooves.delivery.distance_mm``, ``grooves.suction.distance_mm``,
3.3 mm each, bounds 2.4-4.2 mm) are optimised for the sum of the peak trapped pressure (over
delivery pressure) and the cavitation depth (bar below suction - 0.2 bar), each divided by its
initial value, mean over four points of 1000-3500 rpm x 50-250 bar at 30 and 60 degC, with
eta_vol not falling by more than 0.5 points and the groove-sealing and tooth constraints kept.

``--grid K`` then evaluates the same objective on a K x K grid over the bounds (brute force,
value only) and checks that the gradient optimum is at or below the grid's best and within one
cell of it. Writes ``optimise_grooves.json`` and figures under ``--out`` (default
``experiments/results/optimise_grooves/``).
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
from gpjax_pump.design.optimise import Constraint, _Merit, default_constraints, optimise
from gpjax_pump.design.report import point_rows, summary
from gpjax_pump.hydraulics.model import operating_point
from gpjax_pump.pump.loader import load_pump

KEYS = ("grooves.delivery.distance_mm", "grooves.suction.distance_mm")
BOUNDS = {KEYS[0]: (2.4, 4.2), KEYS[1]: (2.4, 4.2)}
POINTS = ((1000.0, 250.0, 30.0), (2000.0, 150.0, 60.0), (3500.0, 50.0, 30.0), (3500.0, 250.0, 60.0))
WEIGHTS = {"peak_trapped_pressure": 1.0, "cavitation": 1.0}
RESULTS = Path(__file__).resolve().parent / "results" / "optimise_grooves"


def say(s):
    print(s, file=sys.stderr, flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=0)
    ap.add_argument("--max-iter", type=int, default=30)
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    enable_compilation_cache()
    pump = load_pump("ref-8.2cc")
    variables = variables_for(pump, KEYS, BOUNDS)
    n, p, t = (np.array(c) for c in zip(*POINTS, strict=True))
    op = operating_point(n, p, 0.0, t)
    t0 = time.perf_counter()
    prob = DesignProblem(pump, variables, [*WEIGHTS, "volumetric_efficiency"], op, progress=say)
    cons = default_constraints([Constraint("volumetric_efficiency", "<=", 0.005, relative=True)])
    res = optimise(prob, WEIGHTS, cons, max_iter=args.max_iter, progress=say)
    record = {
        "pump": "ref-8.2cc",
        "points": POINTS,
        "weights": WEIGHTS,
        **summary(res),
        "points_table": point_rows(res),
        "history": res.history,
        "seconds_with_compilation": time.perf_counter() - t0,
    }
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    from gpjax_pump.plots.design import convergence_figure, trapped_pressure_figure

    convergence_figure(res, folder / "convergence.png")
    trapped_pressure_figure(res, folder / "trapped_pressure.png")
    out_json = folder / "optimise_grooves.json"

    def save():
        out_json.write_text(json.dumps(record, indent=2, default=float) + "\n")

    save()
    say(f"wrote {out_json}")
    if args.grid:
        k = args.grid
        merit = _Merit(prob, WEIGHTS, res.constraints, res.initial)
        axes = [np.linspace(v.lower, v.upper, k + 2)[1:-1] for v in variables]
        grid = np.full((k, k), np.nan)
        feasible = np.zeros((k, k), dtype=bool)
        tg = time.perf_counter()
        for i, a in enumerate(axes[0]):
            for j, b in enumerate(axes[1]):
                ev = prob.evaluate(prob.u_of([a, b]), gradient=False)
                if ev.converged:
                    grid[i, j] = merit.objective(ev)[0]
                    table = res.constraint_table(ev)
                    feasible[i, j] = all(c["met"] for c in table.values())
            say(f"grid row {i + 1}/{k} ({time.perf_counter() - tg:.0f} s)")
            record["grid_partial"] = {"rows_done": i + 1, "objective": grid.tolist()}
            save()
        masked = np.where(feasible, grid, np.inf)
        bi, bj = np.unravel_index(np.argmin(masked), masked.shape)
        best = float(masked[bi, bj])
        cell = [float(ax[1] - ax[0]) for ax in axes]
        opt = res.optimum.x
        within = all(abs(opt[d] - axes[d][(bi, bj)[d]]) <= cell[d] + 1e-12 for d in range(2))
        record["grid"] = {
            "k": k,
            "axes": [ax.tolist() for ax in axes],
            "objective": grid.tolist(),
            "feasible": feasible.tolist(),
            "best": best,
            "best_at": [float(axes[0][bi]), float(axes[1][bj])],
            "optimum_at_or_below_best": bool(res.objective_optimum <= best + 1e-9),
            "optimum_within_one_cell": bool(within),
            "seconds": time.perf_counter() - tg,
        }
        say(
            f"grid best {best:.6g} at {record['grid']['best_at']}; gradient optimum "
            f"{res.objective_optimum:.6g} at {[round(float(x), 4) for x in opt]}"
        )
        from gpjax_pump.plots.geometry import new_figure, save_figure

        fig = new_figure((6.0, 5.0))
        ax = fig.subplots(1, 1)
        cs = ax.contourf(axes[1], axes[0], grid, levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, label="weighted objective [-]")
        ax.plot(*np.array([[r[KEYS[1]], r[KEYS[0]]] for r in res.history]).T, "w.-", lw=1)
        ax.plot(opt[1], opt[0], "r*", ms=12, label="gradient optimum")
        ax.plot(axes[1][bj], axes[0][bi], "ks", mfc="none", ms=10, label="grid best")
        ax.set_xlabel(f"{KEYS[1]} [mm]")
        ax.set_ylabel(f"{KEYS[0]} [mm]")
        ax.legend(fontsize=8)
        save_figure(fig, folder / "grid.png")
    (folder / "optimise_grooves.json").write_text(
        json.dumps(record, indent=2, default=float) + "\n"
    )
    say(f"wrote {folder / 'optimise_grooves.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
