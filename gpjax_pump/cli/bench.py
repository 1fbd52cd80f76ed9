"""``gpjax-pump bench synth PUMP ...``: a synthetic bench file from the model.

Flow and shaft torque on a grid of speeds x delivery pressures x temperatures, with the thesis
bench's sensor noise (Table 16, one sigma) from a seeded ``numpy.random.default_rng``, written
as a performance CSV marked ``# synthetic: true`` (:mod:`gpjax_pump.bench.synth`). Grid points
where the model does not converge are reported on stderr and in the JSON (``dropped``) and left
out of the file; the command still succeeds unless no point converged (exit 1). Grid values are
lists ``a,b,c`` or ranges ``start:stop:step`` (stop included when it lies on the grid), or both,
comma separated.
"""

from __future__ import annotations

import argparse
import time

from .common import (
    UsageError,
    add_json_option,
    add_pump_argument,
    check_output_file,
    emit,
    geometry_of,
    info,
    load_pump_from_args,
    parse_axis,
    programs_dir,
)

__all__ = ["register", "run"]


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "bench",
        help="bench data tools: 'bench synth' writes a synthetic bench file from the model",
        description="Test-bench data tools (formats: docs/bench-formats.md).",
    )
    sub = parser.add_subparsers(dest="bench_command", metavar="SUBCOMMAND", required=True)
    synth = sub.add_parser(
        "synth",
        help="write a synthetic performance CSV from the model, with the bench's sensor noise",
        description="Solve the model on speeds x delivery pressures x temperatures and write "
        "the mean flow and the shaft torque as a performance CSV marked "
        "'# synthetic: true', with Gaussian sensor noise of the thesis bench (Table 16: flow "
        "0.75 L/min, torque 0.5 N m, one sigma) from numpy's default_rng(SEED), and the std "
        "columns. Choose the 'true' parameter values with --set. Points where the model does "
        "not converge are reported and left out (exit 1 only when none converged). Lists: "
        "'a,b,c' or 'start:stop:step' (stop included when on the grid).",
    )
    add_pump_argument(synth)
    synth.add_argument("--speeds-rpm", required=True, metavar="LIST", help="shaft speeds [rpm]")
    synth.add_argument(
        "--pressures-bar", required=True, metavar="LIST", help="delivery pressures [bar gauge]"
    )
    synth.add_argument(
        "--temperatures-c", required=True, metavar="LIST", help="oil temperatures [degC]"
    )
    synth.add_argument(
        "--suction-bar", type=float, default=0.0, help="suction pressure [bar gauge] (default 0)"
    )
    synth.add_argument(
        "--noise",
        choices=("default", "none"),
        default="default",
        help="'default': thesis Table 16 sensor noise; 'none': the model's values",
    )
    synth.add_argument(
        "--seed", type=int, default=0, help="seed of the noise, an integer >= 0 (default 0)"
    )
    synth.add_argument("--out", required=True, metavar="FILE.csv", help="the file to write")
    synth.add_argument("--force", action="store_true", help="overwrite FILE.csv if it exists")
    add_json_option(synth)
    synth.set_defaults(handler=run_synth)
    return parser


def run_synth(args: argparse.Namespace) -> int:
    from .. import solver as sim
    from ..bench.synth import SynthError, check_grid, synthesize, write_synthetic

    if args.seed < 0:
        # numpy's default_rng refuses a negative seed only once the model has been solved.
        raise UsageError(
            f"--seed {args.seed}: negative; allowed: an integer >= 0 (the noise's seed)"
        )
    speeds = parse_axis("--speeds-rpm", args.speeds_rpm)
    pressures = parse_axis("--pressures-bar", args.pressures_bar)
    temps = parse_axis("--temperatures-c", args.temperatures_c)
    problems = check_grid(speeds, pressures, temps, args.suction_bar)
    if problems:
        raise UsageError("; ".join(problems))
    for n in speeds:
        for p in pressures:
            for t in temps:
                sim.check_operating_point(n, p, args.suction_bar, t)
    out = check_output_file("--out", args.out)
    if out.exists() and not args.force:
        # The file may hold real measurements; replacing it must be asked for.
        raise UsageError(f"--out {args.out}: exists; refusing to overwrite it (use --force)")
    pump, _ = load_pump_from_args(args, echo_warnings=True)
    say = None if args.json else info
    t0 = time.perf_counter()
    try:
        res = synthesize(
            pump,
            speeds,
            pressures,
            temps,
            suction_bar=args.suction_bar,
            noise=args.noise,
            seed=args.seed,
            source=str(args.pump),
            overrides=list(args.overrides),
            progress=say,
            geometry=geometry_of(args, pump),
            programs=programs_dir(args),
        )
    except SynthError as e:
        info(f"error: {e}")
        return 1
    for d in res.dropped:
        info(
            f"warning: not converged, left out: {d['speed_rpm']:g} rpm, "
            f"{d['p_delivery_bar']:g} bar, {d['T_oil_degC']:g} degC"
        )
    data = write_synthetic(out, res)
    payload = {
        "file": str(out),
        "points": data.n_points(),
        "grid_points": len(speeds) * len(pressures) * len(temps),
        "dropped": res.dropped,
        "torque": data.torque is not None,
        "seed": args.seed,
        "noise": args.noise,
        "overrides": list(args.overrides),
        "synthetic": data.is_synthetic(),
        "seconds": time.perf_counter() - t0,
    }
    human = (
        f"wrote {out}: {data.n_points()} synthetic points (flow, torque), "
        f"noise {args.noise}, seed {args.seed}"
        + (f", {len(res.dropped)} non-converged point(s) left out" if res.dropped else "")
    )
    emit(args, payload, human)
    return 0


run = run_synth
