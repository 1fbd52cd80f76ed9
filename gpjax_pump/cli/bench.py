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
        help="bench data tools: 'bench synth' writes a synthetic bench file from the model, "
        "'bench synth-ripple' a synthetic pressure-ripple file",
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
    _register_ripple_synth(sub)
    return parser


def _register_ripple_synth(sub) -> None:
    rs = sub.add_parser(
        "synth-ripple",
        help="write a synthetic pressure-ripple CSV from the model in a delivery line",
        description="Solve the pressure ripple of the pump in a delivery line at one operating "
        "point (as 'gpjax-pump ripple') and write the sensor's pressure over --revolutions "
        "revolutions at --rate-hz as a ripple CSV with its sidecar, marked synthetic, with "
        "Gaussian transducer noise (--noise-bar, one sigma) and a first shaft-order component "
        "(--shaft-bar, random phase) from numpy's default_rng(SEED), as a real bench records.",
    )
    add_pump_argument(rs)
    rs.add_argument("--speed-rpm", type=float, required=True, help="shaft speed [rpm]")
    rs.add_argument(
        "--pressure-bar", type=float, required=True, help="mean pressure at the sensor [bar]"
    )
    rs.add_argument("--temperature-c", type=float, default=40.0, help="oil temperature [degC]")
    rs.add_argument("--suction-bar", type=float, default=0.0, help="suction pressure [bar]")
    rs.add_argument("--line", metavar="FILE", default=None, help="delivery-line file or name")
    rs.add_argument("--harmonics", type=int, default=10, help="harmonics solved (default 10)")
    rs.add_argument("--revolutions", type=float, default=10.0, help="record length [rev]")
    rs.add_argument("--rate-hz", type=float, default=51_200.0, help="sample rate [Hz]")
    rs.add_argument("--noise-bar", type=float, default=0.02, help="noise, one sigma [bar]")
    rs.add_argument("--shaft-bar", type=float, default=0.1, help="shaft order amplitude [bar]")
    rs.add_argument("--seed", type=int, default=0, help="seed of the noise (>= 0)")
    rs.add_argument("--out", required=True, metavar="FILE.csv", help="the file to write")
    rs.add_argument("--force", action="store_true", help="overwrite FILE.csv if it exists")
    add_json_option(rs)
    rs.set_defaults(handler=run_synth_ripple)


def run_synth_ripple(args: argparse.Namespace) -> int:
    from .. import solver as sim
    from ..bench.ripple_synth import synthetic_record, write_synthetic_ripple
    from ..ripple import check_reachable, solve_ripple
    from .ripple import MAX_HARMONICS, _line_for

    checks = (
        (args.seed >= 0, f"--seed {args.seed}: negative; allowed: an integer >= 0"),
        (1 <= args.harmonics <= MAX_HARMONICS,
         f"--harmonics {args.harmonics}: allowed: an integer in [1, {MAX_HARMONICS}]"),
        (args.revolutions >= 1, f"--revolutions {args.revolutions:g}: allowed: >= 1"),
        (args.noise_bar >= 0, f"--noise-bar {args.noise_bar:g}: allowed: >= 0"),
        (args.shaft_bar >= 0, f"--shaft-bar {args.shaft_bar:g}: allowed: >= 0"),
    )  # fmt: skip
    for ok, message in checks:
        if not ok:
            raise UsageError(message)
    sim.check_operating_point(args.speed_rpm, args.pressure_bar, args.suction_bar,
                              args.temperature_c)  # fmt: skip
    out = check_output_file("--out", args.out)
    if out.exists() and not args.force:
        raise UsageError(f"--out {args.out}: exists; refusing to overwrite it (use --force)")
    line, line_source = _line_for(args, str(args.pump))
    pump, _ = load_pump_from_args(args, echo_warnings=True)
    f_top = args.harmonics * pump.gears.teeth * args.speed_rpm / 60.0
    if not args.rate_hz > 2.0 * f_top:
        raise UsageError(
            f"--rate-hz {args.rate_hz:g}: too low for {args.harmonics} harmonics at "
            f"{args.speed_rpm:g} rpm; allowed: > {2.0 * f_top:g} Hz (twice the highest)"
        )
    t0 = time.perf_counter()
    model = sim.build_model(pump, geometry=geometry_of(args, pump), displacement_basis="eq102")
    op = sim.operating_point(args.speed_rpm, args.pressure_bar, args.suction_bar,
                             args.temperature_c)  # fmt: skip
    check_reachable(model, op, line, line.sensors[0])
    if not args.json:
        info(f"line: {line_source}; solving the ripple ...")
    res = solve_ripple(model, op, line, args.harmonics)
    if not bool(res.converged):
        info("error: the ripple solve did not converge; nothing written")
        return 1
    rec = synthetic_record(res, pump.gears.teeth, float(op.speed), args.revolutions,
                           args.rate_hz, args.noise_bar, args.shaft_bar, args.seed)  # fmt: skip
    point = {
        "speed_rpm": args.speed_rpm,
        "p_suction_bar": args.suction_bar,
        "p_delivery_bar": float(res.mean_pressure) / 1e5,
        "T_oil_degC": args.temperature_c,
    }
    sensor = {"line": line.name, "position_mm": line.sensors[0] * 1e3,
              "name": line.sensor_names[0] if line.sensor_names else ""}  # fmt: skip
    data = write_synthetic_ripple(out, rec, point, sensor)
    payload = {
        "file": str(out),
        "samples": int(data.time.shape[0]),
        "line_source": line_source,
        "seed": args.seed,
        "noise_bar": args.noise_bar,
        "shaft_bar": args.shaft_bar,
        "seconds": time.perf_counter() - t0,
    }
    emit(args, payload, f"wrote {out}: {data.time.shape[0]} samples, {line_source}")
    return 0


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
