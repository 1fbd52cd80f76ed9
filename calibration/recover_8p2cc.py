"""Recovery case of issue #7: fit three leakage parameters of ref-8.2cc to synthetic bench data.

    .venv/bin/python calibration/recover_8p2cc.py [--quick] [--seed N] [--max-steps N]

The "true" pump is ref-8.2cc with flank formulation 2 and ``lateral_gap.height_mm`` +30 %,
``leakage.flank.cq_max`` -40 %, ``leakage.flank.lambda_crit`` x3. Its flow on 1000-3500 rpm
(step 500) x 50-250 bar (step 50) x 30 and 60 degC (60 points; ``--quick``: 2000 rpm x 100 and
250 bar x 30 and 60 degC, 4 points) gets the thesis bench's flow noise (0.75 L/min,
one sigma, seeded) and is written as a synthetic bench file. The three parameters are then
calibrated from the reference values (formulation 2 in the fit too). Prints recovered values
against the truth with 2 sigma, the identifiability warnings, the flow RMS before and after
against the noise level, and the wall time; writes everything under
``calibration/results/recover_8p2cc[_quick]/`` (ignored by git): the bench file, the JSON
report, the calibrated pump file and the figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax

import gpjax_pump  # noqa: F401  (float64)
from gpjax_pump import calibrate as cal
from gpjax_pump.bench import THESIS_BENCH_UNCERTAINTY, load_performance_csv
from gpjax_pump.bench.synth import synthesize, write_synthetic
from gpjax_pump.cli.common import to_jsonable
from gpjax_pump.geometry.build import build_geometry
from gpjax_pump.plots.calibrate import calibration_figures
from gpjax_pump.pump.loader import load_pump
from gpjax_pump.pump.model import get_value

KEYS = ("lateral_gap.height_mm", "leakage.flank.cq_max", "leakage.flank.lambda_crit")
TRUTH_FACTORS = {KEYS[0]: 1.3, KEYS[1]: 0.6, KEYS[2]: 3.0}
BASE = {"leakage.flank.formulation": 2}


def say(s):
    print(s, file=sys.stderr, flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4 points instead of 60")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-steps", type=int, default=30)
    ap.add_argument("--multistart", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.quick:
        speeds, pressures = [2000.0], [100.0, 250.0]
    else:
        speeds = [1000.0 + 500.0 * i for i in range(6)]
        pressures = [50.0 * (i + 1) for i in range(5)]
    temps = [30.0, 60.0]
    here = Path(__file__).resolve().parent
    out = here / "results" / ("recover_8p2cc_quick" if args.quick else "recover_8p2cc")
    out.mkdir(parents=True, exist_ok=True)

    ref = load_pump("ref-8.2cc", BASE)
    truth_values = {k: get_value(ref, k) * f for k, f in TRUTH_FACTORS.items()}
    truth = load_pump("ref-8.2cc", {**BASE, **truth_values})
    say("building the geometry once (none of the fitted keys changes it) ...")
    geo = build_geometry(ref)
    jax.block_until_ready(geo.tables.values)
    say(f"synthesising {len(speeds) * len(pressures) * len(temps)} points from the truth ...")
    syn = synthesize(
        truth, speeds, pressures, temps, noise="default", seed=args.seed, geometry=geo,
        source="ref-8.2cc", overrides=[f"{k}={v!r}" for k, v in {**BASE, **truth_values}.items()],
        progress=say,
    )  # fmt: skip
    bench = out / "bench.csv"
    write_synthetic(bench, syn)
    data = load_performance_csv(bench)
    if syn.dropped:
        say(f"{len(syn.dropped)} grid point(s) did not converge and were left out: {syn.dropped}")
    res = cal.calibrate(
        ref, data, KEYS, multistart=args.multistart, max_steps=args.max_steps,
        progress=say, geometry=geo, targets=("flow",), seed=args.seed,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    noise = THESIS_BENCH_UNCERTAINTY["flow_lpm_std"].absolute
    rows = []
    print(f"recovery of ref-8.2cc ({data.n_points()} synthetic points, seed {args.seed})")
    print(f"{'parameter':<28} {'truth':>10} {'initial':>10} {'fitted':>10} {'2 sigma':>10}  in 2s")
    for i, k in enumerate(KEYS):
        tv, fv, s2 = truth_values[k], res.values[i], 2.0 * res.std[i]
        ok = abs(fv - tv) <= s2
        rows.append({"key": k, "truth": tv, "initial": res.initial[i], "fitted": fv,
                     "two_sigma": s2, "within_2_sigma": ok})  # fmt: skip
        print(f"{k:<28} {tv:>10.5g} {res.initial[i]:>10.5g} {fv:>10.5g} {s2:>10.3g}  {ok}")
    print(f"flow RMS: {res.rms_flow_lpm_before:.4g} -> {res.rms_flow_lpm_after:.4g} L/min "
          f"(noise 1 sigma {noise:g} L/min)")  # fmt: skip
    print(f"converged: {res.converged} ({res.reason}), {res.iterations} iterations, "
          f"{res.evaluations} evaluations; fit {res.seconds:.1f} s, wall {wall:.1f} s")  # fmt: skip
    for w in res.warnings:
        print(f"warning: {w}")
    res.write_pump(out / "ref-8.2cc-calibrated.toml")
    figures = calibration_figures(res.points, out, title=f"ref-8.2cc recovery ({bench.name})")
    report = {
        **res.to_dict(),
        "truth": truth_values,
        "recovery": rows,
        "noise_flow_lpm": noise,
        "wall_seconds": wall,
        "bench_file": str(bench),
        "figures": [str(f) for f in figures],
        "quick": args.quick,
    }
    (out / "report.json").write_text(json.dumps(to_jsonable(report), indent=1) + "\n")
    print(f"wrote {out}")
    return 0 if res.converged else 1


if __name__ == "__main__":
    raise SystemExit(main())
