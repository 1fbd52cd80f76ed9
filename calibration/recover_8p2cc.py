"""Recovery case: fit three leakage parameters of ref-8.2cc to synthetic bench data.

    .venv/bin/python calibration/recover_8p2cc.py [--quick] [--noise default|none] [--seed N]
        [--targets flow,torque] [--ftol F] [--max-steps N] [--multistart N] [--bench FILE]
        [--at-truth]

The "true" pump is ref-8.2cc with flank formulation 2 and ``lateral_gap.height_mm`` +30 %,
``leakage.flank.cq_max`` -40 %, ``leakage.flank.lambda_crit`` x3. Its flow on 1000-3500 rpm
(step 500) x 50-250 bar (step 50) x 30 and 60 degC (60 points; ``--quick``: 2000 rpm x 100 and
250 bar x 30 and 60 degC, 4 points) and its shaft torque get the thesis bench's noise (flow
0.75 L/min, torque 0.5 N m, one sigma, seeded; ``--noise none``: none) and are written as a
synthetic bench file. The three parameters are then calibrated from the reference values
(formulation 2 in the fit too) to the flow and the torque (``--targets``). Prints recovered
values against the truth with 2 sigma and the lateral gap's error against the 5 % criterion,
the identifiability warnings, the RMS residuals before and after against the noise level, and
the wall time; writes everything under ``calibration/results/recover_8p2cc[_quick][_noisefree]/``
(ignored by git): the bench file, the JSON report, the weighted Jacobian at the fit
(``jacobian.npz``), the calibrated pump file and the figures.

``--at-truth`` fits nothing: it evaluates the residuals' Jacobian at the true values and
reports the 1 sigma that a fit converging there would quote (the Gauss-Newton covariance from
the stated uncertainties), for the flow alone, the torque alone and both: what this test plan
can pin down at all, whatever the optimiser does.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import numpy as np

import gpjax_pump  # noqa: F401  (float64)
from gpjax_pump import calibration as cal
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


def identifiability(res) -> dict:
    """Relative 1 sigma (Gauss-Newton, stated uncertainties) of each key from each target's
    rows of the weighted Jacobian alone and from all of them, with the largest correlation."""
    n = len(res.points)
    used = np.array([p["used"] for p in res.points])
    blocks = {t: res.jacobian[i * n : (i + 1) * n][used] for i, t in enumerate(res.targets)}
    if len(blocks) > 1:
        blocks[" + ".join(res.targets)] = np.vstack(list(blocks.values()))
    out = {}
    for name, jb in blocks.items():
        rel, corr = cal.relative_covariance(jb * res.values[None, :])
        off = corr - np.eye(len(rel))
        out[name] = {
            "relative_std": dict(zip(KEYS, rel.tolist(), strict=True)),
            "worst_correlation": float(off.flat[np.argmax(np.abs(off))]),
        }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4 points instead of 60")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--noise", choices=("default", "none"), default="default")
    ap.add_argument(
        "--ftol", type=float, default=1e-5,
        help="stop when an accepted step lowers the cost by less than this fraction (at the "
        "noise level, cost ~ 58, 1e-5 is a chi-square change of ~1e-3)",
    )  # fmt: skip
    ap.add_argument(
        "--bench",
        type=Path,
        default=None,
        help="fit this bench file (written by an earlier run) instead of synthesising it again",
    )
    ap.add_argument("--max-steps", type=int, default=30)
    ap.add_argument(
        "--at-truth", action="store_true",
        help="no fit: the uncertainty a fit would have at the true values",
    )  # fmt: skip
    ap.add_argument("--multistart", type=int, default=0)
    ap.add_argument(
        "--targets", default="flow,torque", help="what to fit: flow, torque or flow,torque"
    )
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.quick:
        speeds, pressures = [2000.0], [100.0, 250.0]
    else:
        speeds = [1000.0 + 500.0 * i for i in range(6)]
        pressures = [50.0 * (i + 1) for i in range(5)]
    temps = [30.0, 60.0]
    here = Path(__file__).resolve().parent
    name = "recover_8p2cc" + ("_quick" if args.quick else "")
    name += "_noisefree" if args.noise == "none" else ""
    out = here / "results" / (name + ("_at_truth" if args.at_truth else ""))
    out.mkdir(parents=True, exist_ok=True)

    ref = load_pump("ref-8.2cc", BASE)
    truth_values = {k: get_value(ref, k) * f for k, f in TRUTH_FACTORS.items()}
    truth = load_pump("ref-8.2cc", {**BASE, **truth_values})
    say("building the geometry once (none of the fitted keys changes it) ...")
    geo = build_geometry(ref)
    jax.block_until_ready(geo.tables.values)
    if args.bench is None:
        say(f"synthesising {len(speeds) * len(pressures) * len(temps)} points from the truth ...")
        syn = synthesize(
            truth, speeds, pressures, temps, noise=args.noise, seed=args.seed, geometry=geo,
            source="ref-8.2cc",
            overrides=[f"{k}={v!r}" for k, v in {**BASE, **truth_values}.items()], progress=say,
        )  # fmt: skip
        bench = out / "bench.csv"
        write_synthetic(bench, syn)
        if syn.dropped:
            say(f"{len(syn.dropped)} grid point(s) did not converge and were left out: "
                f"{syn.dropped}")  # fmt: skip
    else:
        bench = args.bench
    data = load_performance_csv(bench)
    res = cal.calibrate(
        ref, data, KEYS, multistart=args.multistart,
        max_steps=0 if args.at_truth else args.max_steps, progress=say, geometry=geo,
        targets=tuple(args.targets.split(",")), seed=args.seed, ftol=args.ftol,
        initial=truth_values if args.at_truth else None,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    noise = THESIS_BENCH_UNCERTAINTY["flow_lpm_std"].absolute if args.noise == "default" else 0.0
    noise_t = THESIS_BENCH_UNCERTAINTY["torque_Nm_std"].absolute if args.noise == "default" else 0.0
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
    if res.rms_torque_Nm_after is not None:
        print(f"torque RMS: {res.rms_torque_Nm_before:.4g} -> {res.rms_torque_Nm_after:.4g} N m "
              f"(noise 1 sigma {noise_t:g} N m)")  # fmt: skip
    gap_err = res.values[0] / truth_values[KEYS[0]] - 1.0
    print(f"lateral gap {100 * gap_err:+.2f} % from the truth "
          f"({'within' if abs(gap_err) <= 0.05 else 'NOT within'} the 5 % criterion)")  # fmt: skip
    print(f"converged: {res.converged} ({res.reason}), {res.iterations} iterations, "
          f"{res.evaluations} evaluations; fit {res.seconds:.1f} s, wall {wall:.1f} s")  # fmt: skip
    for w in res.warnings:
        print(f"warning: {w}")
    ident = identifiability(res)
    for name_t, row in ident.items():
        print(f"1 sigma from the stated uncertainties, {name_t}: "
              + ", ".join(f"{k} {100 * v:.3g} %" for k, v in row["relative_std"].items())
              + f"; worst correlation {row['worst_correlation']:+.3f}")  # fmt: skip
    res.write_pump(out / "ref-8.2cc-calibrated.toml")
    figures = calibration_figures(res.points, out, title=f"ref-8.2cc recovery ({bench.name})")
    report = {
        **res.to_dict(),
        "truth": truth_values,
        "recovery": rows,
        "noise_flow_lpm": noise,
        "noise_torque_Nm": noise_t,
        "identifiability": ident,
        "at_truth": args.at_truth,
        "lateral_gap_relative_error": gap_err,
        "wall_seconds": wall,
        "bench_file": str(bench),
        "figures": [str(f) for f in figures],
        "quick": args.quick,
    }
    used = np.array([p["used"] for p in res.points])
    np.savez(out / "jacobian.npz", jacobian=res.jacobian, keys=np.array(KEYS),
             targets=np.array(res.targets), active=used)  # fmt: skip
    (out / "report.json").write_text(json.dumps(to_jsonable(report), indent=1) + "\n")
    print(f"wrote {out}")
    return 0 if res.converged else 1


if __name__ == "__main__":
    raise SystemExit(main())
