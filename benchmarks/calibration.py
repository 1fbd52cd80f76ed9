"""B3 of the performance plan: the cost of the calibration Jacobian over the forward solve.

    .venv/bin/python benchmarks/calibration.py [--quick]

For ref-8.2cc (flank formulation 2, as in calibration/recover_8p2cc.py) on a small map, in one
process: the batched forward solve (``gpjax_pump.calibrate.forward``: mean flow of every point)
and the residuals with their Jacobian in the three calibration parameters
(``lateral_gap.height_mm``, ``leakage.flank.cq_max``, ``leakage.flank.lambda_crit``) by
``jax.jacfwd`` through the same batched solve (``CalibrationProblem.evaluate``, what each
Levenberg-Marquardt iteration costs). Both are timed after their compilation (median of the
repeats); B3 = t_jacobian / t_forward. The compile times (first call minus a later one) are
reported too. Progress goes to stderr; the last line of stdout is the JSON (also written to
benchmarks/results/).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import jax
import numpy as np
from _record import write_record

import gpjax_pump  # noqa: F401  (float64)
from gpjax_pump import calibrate as cal
from gpjax_pump import units as u
from gpjax_pump.bench import parse_performance_csv
from gpjax_pump.geometry.build import build_geometry
from gpjax_pump.hydraulics.model import operating_point
from gpjax_pump.pump.loader import load_pump

KEYS = ("lateral_gap.height_mm", "leakage.flank.cq_max", "leakage.flank.lambda_crit")


def say(s):
    print(s, file=sys.stderr, flush=True)


def timed(fn, repeats):
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return first, statistics.median(times), times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 points, one repeat")
    args = ap.parse_args()
    speeds, pressures = (
        ([1500.0, 2500.0], [150.0]) if args.quick else ([1500.0, 2500.0], [100.0, 250.0])
    )
    repeats = 1 if args.quick else 3
    grid = [(n, p) for n in speeds for p in pressures]
    pump = load_pump("ref-8.2cc", {"leakage.flank.formulation": 2})
    say("building the geometry ...")
    geo = build_geometry(pump)
    jax.block_until_ready(geo.tables.values)
    n = np.array([g[0] for g in grid])
    p = np.array([g[1] for g in grid])
    op = operating_point(n, p, 0.0, np.full(len(grid), 40.0))

    def fwd():
        flow, _, conv = cal.forward(pump, geo, op)
        jax.block_until_ready(flow)
        return flow, conv

    say(f"forward: {len(grid)} points (first call compiles) ...")
    f_first, f_med, f_all = timed(fwd, repeats)
    flow, conv = fwd()
    rows = "\n".join(
        f"{a:g},0,{b:g},40,{float(q) / u.LPM!r}"
        for (a, b), q in zip(grid, np.asarray(flow), strict=True)
    )
    data = parse_performance_csv(
        "# synthetic: true\nspeed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm\n"
        + rows
        + "\n"
    )
    prob = cal.CalibrationProblem(pump, data, KEYS, geometry=geo, targets=("flow",))
    u0 = prob.u_of(prob.initial)
    say(f"jacobian: {len(KEYS)} parameters by jacfwd (first call compiles) ...")
    j_first, j_med, j_all = timed(lambda: prob.evaluate(u0), repeats)
    out = {
        "b3_ratio": j_med / f_med,
        "t_forward_s": f_med,
        "t_jacobian_s": j_med,
        "t_forward_all_s": f_all,
        "t_jacobian_all_s": j_all,
        "compile_forward_s": f_first - f_med,
        "compile_jacobian_s": j_first - j_med,
        "points": len(grid),
        "parameters": list(KEYS),
        "converged": bool(np.all(np.asarray(conv))),
        "quick": args.quick,
        "machine": "shared 2-core CPU (timings vary up to 2x with the load)",
        "jax": jax.__version__,
    }
    write_record("calibration_quick" if args.quick else "calibration", out)


if __name__ == "__main__":
    main()
