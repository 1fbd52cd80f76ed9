"""``gpjax-pump calibrate PUMP --bench FILE.csv --fit KEYS``: fit pump-file keys to bench data.

Weighted least squares of the model's mean flow (and shaft torque, when both the file and the
model have it) against a performance CSV (docs/bench-formats.md), solved by Levenberg-Marquardt
with the Jacobian by forward-mode AD (:mod:`gpjax_pump.calibrate`). Reports the fitted values
with 1 sigma (Gauss-Newton covariance scaled by the residual variance), the correlation
matrix, identifiability warnings naming the parameters, RMS residuals before and after. With
``--out DIR`` it writes the calibrated pump file, the JSON report and the figures (model vs
bench against pressure, per speed), each whole or not at all.

Exit codes: 0 fitted and converged, 2 bad input (unknown or non-numeric --fit key, bad bounds,
a bench file that breaks the format), 1 anything else, including a fit that did not converge.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import (
    UsageError,
    add_json_option,
    add_pump_argument,
    emit,
    geometry_of,
    info,
    load_pump_from_args,
    programs_dir,
    staged_files,
    to_jsonable,
)

__all__ = ["register", "run"]


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "calibrate",
        help="fit uncertain pump-file parameters to bench data, with 1-sigma uncertainty",
        description="Fit pump-file keys (e.g. lateral_gap.height_mm, leakage.flank.cq_max) to "
        "a bench performance CSV by weighted least squares (residuals over the file's or the "
        "thesis bench's standard uncertainties), Levenberg-Marquardt with forward-mode AD "
        "Jacobians. Prints fitted values with 1 sigma, correlations, identifiability warnings "
        "and RMS residuals before and after. The first evaluation compiles for minutes.",
    )
    add_pump_argument(parser)
    parser.add_argument("--bench", required=True, metavar="FILE.csv", help="performance CSV")
    parser.add_argument(
        "--fit", required=True, metavar="KEYS", help="comma-separated pump-file keys to fit"
    )
    parser.add_argument(
        "--bounds",
        action="append",
        default=[],
        metavar="KEY=LO:HI",
        help="bounds of a fitted key in its file unit (repeatable; default a factor 5 either "
        "side of the initial value, within the key's allowed range)",
    )
    parser.add_argument(
        "--multistart", type=int, default=0, metavar="N", help="N further random starts"
    )
    parser.add_argument("--max-steps", type=int, default=30, help="most LM iterations per start")
    parser.add_argument(
        "--targets",
        default=None,
        metavar="LIST",
        help="what to fit: flow, torque or flow,torque (default: what the file holds)",
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="write the calibrated pump file, calibration.json and PNG figures into DIR",
    )
    parser.add_argument("--no-plots", action="store_true", help="with --out: no figures")
    add_json_option(parser)
    parser.set_defaults(handler=run)
    return parser


def run(args: argparse.Namespace) -> int:
    from .. import calibrate as cal
    from ..bench.io import BenchFileError, load_performance_csv

    keys = cal.check_fit_keys(args.fit.split(","))
    bounds = cal.parse_bounds(args.bounds)
    if args.multistart < 0:
        raise UsageError(f"--multistart {args.multistart}: allowed: an integer >= 0")
    if args.max_steps < 1:
        raise UsageError(f"--max-steps {args.max_steps}: allowed: an integer >= 1")
    targets = None
    if args.targets is not None:
        targets = tuple(t.strip() for t in args.targets.split(","))
        bad = [t for t in targets if t not in ("flow", "torque")]
        if bad or not targets:
            raise UsageError(f"--targets {args.targets!r}: allowed: flow, torque or flow,torque")
    out = None
    if args.out is not None:
        from .geometry import _output_dir

        out = _output_dir("--out", args.out)[0]
    try:
        data = load_performance_csv(args.bench)
    except BenchFileError as e:
        raise UsageError(str(e)) from None
    pump, pump_warnings = load_pump_from_args(args, echo_warnings=True)
    # Bounds and targets are checked here, before the geometry is built.
    cal._bounds_for(pump, keys, bounds)
    if targets:
        for t in targets:
            if getattr(data, t) is None:
                raise UsageError(f"--targets {t}: the bench file {args.bench} has no {t} column")
    say = None if args.json else info
    try:
        res = cal.calibrate(
            pump,
            data,
            keys,
            bounds,
            multistart=args.multistart,
            max_steps=args.max_steps,
            progress=say,
            targets=targets,
            geometry=geometry_of(args, pump),
            programs=programs_dir(args),
        )
    except cal.CalibrationError as e:
        info(f"error: {e}")
        if args.json:
            emit(args, {"error": {"type": "CalibrationError", "message": str(e)}}, "")
        return 1
    payload = {
        "pump": pump.name,
        "source": str(args.pump),
        "bench": str(args.bench),
        "overrides": list(args.overrides),
        **res.to_dict(),
        "pump_warnings": pump_warnings,
        "pump_file": None,
        "files": [],
    }
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        stem = (pump.name or Path(str(args.pump)).stem or "pump").replace("/", "_")
        pump_file = out / f"{stem}-calibrated.toml"
        res.write_pump(pump_file)
        payload["pump_file"] = str(pump_file)
        files = [str(pump_file)]
        if not args.no_plots:
            from ..plots.calibrate import calibration_figures

            files += staged_files(
                out,
                lambda stage: calibration_figures(
                    res.points, stage, title=f"{pump.name}: {args.bench}"
                ),
                prefix="calibrate",
            )
        payload["files"] = files + [str(out / "calibration.json")]
        from ..bench.io import _atomic_write

        _atomic_write(
            out / "calibration.json",
            json.dumps(to_jsonable(payload), indent=1, allow_nan=False) + "\n",
        )

    def human() -> str:
        lines = [
            f"calibration of {pump.name} against {args.bench}"
            + (" (SYNTHETIC data)" if res.synthetic_data else ""),
            f"converged: {res.converged} ({res.reason}), {res.iterations} iterations, "
            f"{res.evaluations} evaluations, {res.seconds:.1f} s",
            "parameter                              value        1 sigma      initial",
        ]
        for k, p in res.parameters().items():
            lines.append(
                f"  {k:<36} {p['value']:<12.6g} {p['std']:<12.3g} {p['initial']:<12.6g} {p['unit']}"
            )
        if len(res.keys) > 1:
            lines.append("correlation:")
            for i, k in enumerate(res.keys):
                row = " ".join(f"{res.correlation[i, j]:+.3f}" for j in range(len(res.keys)))
                lines.append(f"  {k:<36} {row}")

        def fmt(x):
            return "n/a" if x is None else f"{x:.4g}"

        lines.append(
            f"RMS flow residual: {fmt(res.rms_flow_lpm_before)} -> "
            f"{fmt(res.rms_flow_lpm_after)} L/min"
        )
        if res.rms_torque_Nm_before is not None:
            lines.append(
                f"RMS torque residual: {fmt(res.rms_torque_Nm_before)} -> "
                f"{fmt(res.rms_torque_Nm_after)} N m"
            )
        lines += [f"uncertainty: {d}" for d in res.uncertainty_descriptions]
        lines += [f"warning: {w}" for w in res.warnings]
        if payload["files"]:
            lines += [f"wrote {f}" for f in payload["files"]]
        else:
            lines.append("(no files written; give --out DIR for the pump file and figures)")
        return "\n".join(lines)

    emit(args, payload, human)
    return 0 if res.converged else 1
