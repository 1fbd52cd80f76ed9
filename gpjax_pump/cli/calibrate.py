"""``gpjax-pump calibrate PUMP --bench FILE.csv --fit KEYS``: fit pump-file keys to bench data.

Weighted least squares of the model's mean flow (and shaft torque, when the file has it) against
a performance CSV (docs/bench-formats.md), solved by Levenberg-Marquardt with the Jacobian by
forward-mode AD (:mod:`gpjax_pump.calibration`). Reports the fitted values with 1 sigma
(Gauss-Newton covariance scaled by the residual variance), the correlation matrix,
identifiability warnings naming the parameters, RMS residuals before and after. With ``--out
DIR`` it writes the calibrated pump file, the JSON report and the figures (model vs bench
against pressure, per speed), each whole or not at all.

With ``--design`` (no bench file) it answers the question before the bench: which ``--budget``
operating points of a candidate grid (``--speeds-rpm``, ``--pressures-bar``, ``--temperatures-c``
in ``sweep``'s syntax) pin the keys down best, D- or A-optimal from the model's Fisher
information at the keys' current values (:mod:`gpjax_pump.calibration.design`), and the 1 sigma
that design and the whole grid would give with the thesis bench's noise.

Exit codes: 0 fitted and converged (or a design found), 2 bad input (unknown or non-numeric
--fit key, bad bounds, a bench file that breaks the format), 1 anything else, including a fit
that did not converge.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..edges import check_output_dir
from .common import (
    GRID_AXES,
    UsageError,
    add_json_option,
    add_pump_argument,
    emit,
    geometry_of,
    grid_of,
    info,
    load_pump_from_args,
    programs_dir,
    staged_files,
    write_json,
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
    parser.add_argument("--bench", metavar="FILE.csv", help="performance CSV (not with --design)")
    parser.add_argument(
        "--fit",
        metavar="KEYS",
        help="comma-separated pump-file keys to fit (required with --bench; with --design the "
        f"default is {','.join(DESIGN_KEYS)})",
    )
    design = parser.add_argument_group("experiment design (--design, no bench file needed)")
    design.add_argument(
        "--design",
        action="store_true",
        help="choose the --budget points of the candidate grid that minimise the fitted keys' "
        "covariance, instead of fitting",
    )
    for flag, what, example in GRID_AXES:
        design.add_argument(flag, metavar="AXIS", help=f"candidates: {what}, e.g. {example}")
    design.add_argument("--budget", type=int, metavar="N", help="how many points to measure")
    design.add_argument(
        "--criterion",
        choices=("D", "A"),
        default="D",
        help="D: the smallest joint confidence region (det); A: the smallest sum of relative "
        "variances (default D)",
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
    parser.add_argument(
        "--force",
        action="store_true",
        help="with --out: overwrite the pump file and calibration.json of an earlier run",
    )
    add_json_option(parser)
    # The parser itself, so that option combinations argparse cannot express are its usage
    # errors too (with the usage line, as argparse's own).
    parser.set_defaults(handler=run, calibrate_parser=parser)
    return parser


MAX_DESIGN_CANDIDATES = 2_000
DESIGN_KEYS = ("lateral_gap.height_mm", "leakage.flank.cq_max", "leakage.flank.lambda_crit")


def run(args: argparse.Namespace) -> int:
    from .. import calibration as cal
    from ..bench import BenchFileError, load_performance_csv

    if args.design:
        return _run_design(args)
    given = [flag for flag, _, _ in GRID_AXES if getattr(args, flag[2:].replace("-", "_"))]
    if args.budget is not None:
        given.append("--budget")
    if given:
        args.calibrate_parser.error(f"{', '.join(given)}: allowed only with --design")
    if args.bench is None or args.fit is None:
        missing = ", ".join(f for f, v in (("--bench", args.bench), ("--fit", args.fit)) if not v)
        args.calibrate_parser.error(
            f"the following arguments are required: {missing} (or --design to choose the "
            "points to measure)"
        )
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
    out = None if args.out is None else check_output_dir("--out", args.out)[0]
    try:
        data = load_performance_csv(args.bench)
    except BenchFileError as e:
        raise UsageError(str(e)) from None
    for note in data.notes:
        info(f"note: {args.bench}: {note}")
    pump, pump_warnings = load_pump_from_args(args, echo_warnings=True)
    stem = (pump.name or Path(str(args.pump)).stem or "pump").replace("/", "_")
    if out is not None and not args.force:
        # An earlier calibration's pump file and report are results; keep them unless asked.
        for name in (f"{stem}-calibrated.toml", "calibration.json"):
            if (out / name).exists():
                raise UsageError(
                    f"--out {args.out}: {out / name} exists; refusing to overwrite it (use --force)"
                )
    # Bounds and targets are checked here, before the geometry is built.
    cal.bounds_for(pump, keys, bounds)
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
    files = []
    pump_file = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        pump_file = str(res.write_pump(out / f"{stem}-calibrated.toml"))
        files = [pump_file]
        if not args.no_plots:
            from ..plots.calibrate import calibration_figures

            files += staged_files(
                out,
                lambda stage: calibration_figures(
                    res.points, stage, title=f"{pump.name}: {args.bench}"
                ),
                prefix="calibrate",
            )
        files.append(str(out / "calibration.json"))
    payload = res.report(
        pump=pump.name,
        source=str(args.pump),
        bench=str(args.bench),
        overrides=args.overrides,
        pump_warnings=pump_warnings,
        pump_file=pump_file,
        files=files,
    )
    payload["bench_notes"] = list(data.notes)
    if out is not None:
        write_json(out / "calibration.json", payload, indent=1)

    def human() -> str:
        text = res.to_text(pump=pump.name, bench=args.bench, files=files)
        if not files:
            text += "\n(no files written; give --out DIR for the pump file and figures)"
        return text

    emit(args, payload, human)
    return 0 if res.converged else 1


def _run_design(args: argparse.Namespace) -> int:
    from .. import calibration as cal
    from ..calibration.design import design_experiment

    if args.bench is not None:
        args.calibrate_parser.error(
            "--bench: not with --design (a design chooses the points to measure)"
        )
    missing = [f for f, _, _ in GRID_AXES if not getattr(args, f[2:].replace("-", "_"))]
    if args.budget is None:
        missing.append("--budget")
    if missing:
        args.calibrate_parser.error(f"--design needs {', '.join(missing)}")
    keys = cal.check_fit_keys((args.fit or ",".join(DESIGN_KEYS)).split(","))
    bounds = cal.parse_bounds(args.bounds)
    speeds, pressures, temps = grid_of(args)
    n = len(speeds) * len(pressures) * len(temps)
    if n > MAX_DESIGN_CANDIDATES:
        raise UsageError(
            f"the candidate grid has {n:,} points; allowed: at most {MAX_DESIGN_CANDIDATES:,} "
            "(each candidate is a solve with its tangents; a coarser step)"
        )
    if not 1 <= args.budget <= n:
        raise UsageError(f"--budget {args.budget}: allowed: 1 to the {n} candidate points")
    targets = ("flow", "torque")
    if args.targets is not None:
        targets = tuple(t.strip() for t in args.targets.split(","))
        bad = [t for t in targets if t not in ("flow", "torque")]
        if bad or not targets:
            raise UsageError(f"--targets {args.targets!r}: allowed: flow, torque or flow,torque")
    pump, pump_warnings = load_pump_from_args(args, echo_warnings=True)
    cal.bounds_for(pump, keys, bounds)
    try:
        d = design_experiment(
            pump,
            speeds,
            pressures,
            temps,
            keys,
            args.budget,
            criterion=args.criterion,
            targets=targets,
            bounds=bounds,
            geometry=geometry_of(args, pump),
            progress=None if args.json else info,
            programs=programs_dir(args),
        )
    except cal.CalibrationError as e:
        raise UsageError(str(e)) from None
    payload = {"pump": pump.name, "source": str(args.pump), **d.to_json()}
    payload["pump_warnings"] = list(pump_warnings)

    def human() -> str:
        lines = [
            f"{d.criterion}-optimal design of {d.budget} of {d.candidates} candidate points "
            f"for {', '.join(d.keys)} ({' and '.join(d.targets)}; noise "
            + ", ".join(f"{k} {v:g}" for k, v in d.noise.items())
            + "):"
        ]
        for p in d.points:
            lines.append(
                f"  {p['speed_rpm']:g} rpm, {p['p_delivery_bar']:g} bar, {p['T_oil_degC']:g} degC"
            )
        lines.append("1 sigma (relative) with the design / with every candidate:")
        for k in d.keys:
            lines.append(
                f"  {k}: {d.std[k]:.4g} ({100 * d.std_relative[k]:.3g} %) / "
                f"{d.std_reference[k]:.4g} ({100 * d.std_reference_relative[k]:.3g} %)"
            )
        if d.dropped:
            lines.append(f"{len(d.dropped)} candidate(s) did not converge and were left out")
        return "\n".join(lines)

    emit(args, payload, human)
    return 0
