"""B3 of the performance plan: the cost of the calibration Jacobian over the forward solve.

    .venv/bin/python benchmarks/calibration.py [--quick] [--gradient-check]

For ref-8.2cc (flank formulation 2, as in calibration/recover_8p2cc.py) on a small map, in one
process: the batched forward solve (:func:`gpjax_pump.solver.forward`: mean flow of every
point) and the residuals with their Jacobian in the three calibration parameters
(``lateral_gap.height_mm``, ``leakage.flank.cq_max``, ``leakage.flank.lambda_crit``) by
``jax.jacfwd`` through the same batched solve (``CalibrationProblem.evaluate``, what each
Levenberg-Marquardt iteration costs). Both are timed after their compilation (median of the
repeats); B3 = t_jacobian / t_forward. The compile times (first call minus a later one) are
reported too. Progress goes to stderr; the last line of stdout is the JSON (also written to
benchmarks/results/).

``--gradient-check`` also compares every column of that Jacobian (d residual / d value) with
central differences of the residuals from the forward solve, at relative steps of 1e-2, 1e-3
and 1e-4 of each value: the study behind the single-key, single-step check of
tests/test_calibrate.py. The bench data are the model's flow at values moved away from the
reference ones (the truth of calibration/recover_8p2cc.py), so the residuals are not zero.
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
from gpjax_pump import calibration as cal
from gpjax_pump import solver as sim
from gpjax_pump import units as u
from gpjax_pump.bench import parse_performance_csv
from gpjax_pump.geometry.build import build_geometry
from gpjax_pump.hydraulics.model import operating_point
from gpjax_pump.pump import schema
from gpjax_pump.pump.loader import load_pump
from gpjax_pump.pump.model import get_value, set_si

KEYS = ("lateral_gap.height_mm", "leakage.flank.cq_max", "leakage.flank.lambda_crit")
TRUTH_FACTORS = (1.3, 0.6, 3.0)  # of each key, for the gradient check's data
FD_STEPS = (1e-2, 1e-3, 1e-4)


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


def bench_data(grid, flow):
    rows = "\n".join(
        f"{a:g},0,{b:g},40,{float(q) / u.LPM!r}"
        for (a, b), q in zip(grid, np.asarray(flow), strict=True)
    )
    return parse_performance_csv(
        "# synthetic: true\nspeed_rpm,p_suction_bar,p_delivery_bar,T_oil_degC,flow_lpm\n"
        + rows
        + "\n"
    )


def gradient_check(pump, geo, op, grid) -> dict:
    """Per key and step: the largest relative difference between the AD Jacobian column and
    the central differences of the residuals (over the points)."""
    truth = pump
    for k, f in zip(KEYS, TRUTH_FACTORS, strict=True):
        truth = set_si(truth, k, get_value(pump, k) * f * schema.field(k).scale)
    flow_truth, _, conv = sim.forward(truth, geo, op)
    assert np.asarray(conv).all(), "the truth did not converge at every point"
    data = bench_data(grid, flow_truth)
    prob = cal.CalibrationProblem(pump, data, KEYS, geometry=geo, targets=("flow",))
    u0 = prob.u_of(prob.initial)
    say(f"gradient check: the Jacobian at the reference values, {len(KEYS)} keys ...")
    ev = prob.evaluate(u0)
    jx = ev.jac / prob.dvalues_du(u0)[None, :]  # d r / d value (file units)

    def residuals(p):
        flow, _, conv = sim.forward(p, geo, op)
        assert np.asarray(conv).all()
        return (np.asarray(flow) - data.flow) / data.flow_std

    out = {}
    for i, k in enumerate(KEYS):
        x0 = prob.initial[i]
        scale = schema.field(k).scale
        rows = {}
        for h in FD_STEPS:
            say(f"  {k}: central difference, step {h:g} of the value ...")
            r_up = residuals(set_si(pump, k, x0 * (1 + h) * scale))
            r_dn = residuals(set_si(pump, k, x0 * (1 - h) * scale))
            fd = (r_up - r_dn) / (2 * h * x0)
            rel = float(np.max(np.abs(jx[:, i] - fd)) / np.max(np.abs(fd)))
            rows[f"{h:g}"] = {"fd": fd.tolist(), "max_relative_difference": rel}
        out[k] = {"jacobian": jx[:, i].tolist(), "steps": rows}
        best = min(r["max_relative_difference"] for r in rows.values())
        say(f"  {k}: best relative difference {best:.3g}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 points, one repeat")
    ap.add_argument(
        "--gradient-check",
        action="store_true",
        help="also compare the Jacobian with central differences of the forward solve",
    )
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
        flow, _, conv = sim.forward(pump, geo, op)
        jax.block_until_ready(flow)
        return flow, conv

    say(f"forward: {len(grid)} points (first call compiles) ...")
    f_first, f_med, f_all = timed(fwd, repeats)
    flow, conv = fwd()
    data = bench_data(grid, flow)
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
    if args.gradient_check:
        out["gradient_check"] = gradient_check(pump, geo, op, grid)
    write_record("calibration_quick" if args.quick else "calibration", out)


if __name__ == "__main__":
    main()
