"""B6: one operating point with a delivery line (pressure ripple) against the same point
without it, and the ripple's accuracy against the time-domain reference.

Times, in one process, after compilation: the plain coupled point (``gpjax_pump.solve``) and
the ripple point (``gpjax_pump.ripple.solve_ripple``: the same coupled solve at the port's
pressure, the augmented pitch that linearises the pump, and the line per harmonic) on ref-8.2cc
at the given points with the shipped ``thesis-bench`` line and 10 harmonics; reports each
point's median wall times and their ratio (target <= 2). The accuracy figures are read from
``experiments/results/ripple_time_domain/summary.json`` when it exists (its script integrates
the pump and a finely lumped line with diffrax; minutes). Ends with one JSON line.

    .venv/bin/python benchmarks/ripple.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import jax
from _record import write_record

import gpjax_pump as gp
from gpjax_pump.cache import cache_dir
from gpjax_pump.geometry.store import load_or_build
from gpjax_pump.line import load_line
from gpjax_pump.ripple import solve_ripple

PUMP = "ref-8.2cc"
POINTS = ((1000.0, 50.0), (2000.0, 150.0), (3000.0, 250.0))
SUMMARY = (
    Path(__file__).resolve().parents[1] / "experiments/results/ripple_time_domain/summary.json"
)


def median_time(fn, repeats):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--harmonics", type=int, default=10)
    args = ap.parse_args(argv)
    pump = gp.load_pump(PUMP)
    geo, _ = load_or_build(pump, cache_dir() / "geometry")
    model = gp.build_model(pump, geometry=geo, displacement_basis="eq102")
    line = load_line("thesis-bench")
    plain = jax.jit(gp.solve)
    ripple = jax.jit(lambda m, o: solve_ripple(m, o, line, args.harmonics))
    rows = []
    for speed, p in POINTS:
        op = gp.operating_point(speed, p, 0.0, 40.0)
        t0 = time.perf_counter()
        jax.block_until_ready(plain(model, op))
        t1 = time.perf_counter()
        r = ripple(model, op)
        jax.block_until_ready(r)
        t2 = time.perf_counter()
        tp = median_time(lambda op=op: plain(model, op), args.repeats)
        tr = median_time(lambda op=op: ripple(model, op), args.repeats)
        rows.append(
            {
                "speed_rpm": speed,
                "pressure_bar": p,
                "plain_seconds": tp,
                "ripple_seconds": tr,
                "ratio": tr / tp,
                "first_call_plain_seconds": t1 - t0,
                "first_call_ripple_seconds": t2 - t1,
                "converged": bool(r.converged),
                "first_harmonic_bar": float(abs(r.pressure[0])) / 1e5,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    accuracy = json.loads(SUMMARY.read_text()) if SUMMARY.is_file() else None
    out = {
        "benchmark": "ripple",
        "pump": PUMP,
        "line": "thesis-bench",
        "harmonics": args.harmonics,
        "b6_ratio_max": max(r["ratio"] for r in rows),
        "b6_ratio_median": statistics.median(r["ratio"] for r in rows),
        "points": rows,
        "time_domain_reference": accuracy,
    }
    write_record("ripple", out)


if __name__ == "__main__":
    main()
