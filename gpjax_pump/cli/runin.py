"""``gpjax-pump runin PUMP --out DIR``: run a pump in and write the worn pump (thesis §5).

Each step of the schedule solves the coupled steady state on the current bore, places each
gear's tip circle at its centre (bushing gap plus journal eccentricity) and cuts the housing to
it (:func:`gpjax_pump.bench.runin.run_in`), repeated until the bore stops changing. The default
schedule is the thesis's (8.2 cc: 2000 rpm, 100/200/300 bar; 16 cc: 1500 rpm, 100/220/300 bar;
40 degC); ``--speed-rpm``, ``--pressures-bar`` and ``--temperature-c`` change it, or
``--schedule FILE`` gives one step a row.

DIR receives the run-in pump file ``pump.toml`` with its bore profile ``bore.csv`` (a pump file
every command accepts), ``steps.csv`` (one row a step: eccentricities, gear offsets, the
penetration it added), ``runin.json`` (what ``--json`` prints) and, with ``--plot``, the
figure ``bore_profile.png`` (radius against theta before and after, both gears, as the thesis's
Fig. 97). DIR is replaced as a whole once everything is written (an error leaves it as it was);
a DIR holding anything else is refused before any work.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from collections.abc import Callable
from pathlib import Path

from ..edges import atomic_write_text
from .common import (
    UsageError,
    add_command,
    add_json_option,
    add_number_option,
    add_pump_argument,
    check_replaceable_dir,
    csv_text,
    emit,
    geometry_of,
    info,
    load_pump_from_args,
    parse_axis,
    replace_folder,
    write_json,
)

__all__ = ["register", "run"]

HELP = "run a pump in: wear the housing through a pressure schedule, write the worn pump"
DESCRIPTION = (
    "Simulate the running-in of a pump's housing (thesis §5): at each step of a schedule "
    "(speed, delivery pressure, temperature) solve the coupled steady state on the current "
    "bore, put each gear's tip circle at its centre (bushing gap plus journal eccentricity) "
    "and cut the bore to it, repeating a step until the bore stops changing. The default "
    "schedule is the thesis's (2000 rpm, 100,200,300 bar for an 8.2 cc pump; 1500 rpm, "
    "100,220,300 bar for 12 cc and more; 40 degC). Writes DIR/pump.toml with its bore.csv, "
    "DIR/steps.csv, DIR/runin.json and with --plot DIR/bore_profile.png. Pressures are gauge. "
    "Exit 2 for bad input (nothing written), 1 when a step did not converge (files written)."
)

_OUTPUT_NAMES = re.compile(
    r"pump\.toml|bore\.csv|steps\.csv|runin\.json|bore_profile\.png|\..+\.[0-9a-f]{16}\.tmp"
)
OUTPUTS = "a run-in's outputs (pump.toml, bore.csv, steps.csv, runin.json, bore_profile.png)"


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "runin", run, HELP, DESCRIPTION)
    add_pump_argument(parser)
    add_number_option(parser, "--speed-rpm", "run-in speed [rpm] (default: the thesis's)")
    parser.add_argument(
        "--pressures-bar",
        default=None,
        metavar="P1,P2,...",
        help="delivery pressure of each step [bar gauge], in order (default: the thesis's)",
    )
    add_number_option(parser, "--temperature-c", "oil temperature [degC] (default 40)")
    parser.add_argument(
        "--schedule",
        default=None,
        metavar="FILE",
        help="CSV of steps: speed_rpm,p_delivery_bar[,temperature_degC][,p_suction_bar] "
        "(instead of the three options above)",
    )
    parser.add_argument(
        "--max-passes",
        type=int,
        default=None,
        metavar="N",
        help="solves a step at most until its bore stops changing (default 8; 1: the "
        "thesis's single pass)",
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="the run-in's own folder: new, empty, or one a run-in wrote (replaced as a whole)",
    )
    parser.add_argument(
        "--plot", action="store_true", help="draw DIR/bore_profile.png (as the thesis's Fig. 97)"
    )
    add_json_option(parser)
    return parser


def _schedule(args, pump):
    from ..bench.runin import read_schedule, schedule, thesis_schedule

    given = [args.speed_rpm, args.pressures_bar, args.temperature_c]
    if args.schedule is not None:
        if any(v is not None for v in given):
            raise UsageError(
                "--schedule gives the steps; allowed: either --schedule or --speed-rpm/"
                "--pressures-bar/--temperature-c"
            )
        return read_schedule(args.schedule)
    default = thesis_schedule(pump)
    speed = default[0].speed_rpm if args.speed_rpm is None else args.speed_rpm
    pressures = (
        [s.p_delivery_bar for s in default]
        if args.pressures_bar is None
        else parse_axis("--pressures-bar", args.pressures_bar)
    )
    temp = default[0].temperature_degC if args.temperature_c is None else args.temperature_c
    return schedule(speed, pressures, temp)


def _owns(name: str) -> bool:
    return _OUTPUT_NAMES.fullmatch(name) is not None


def run(args: argparse.Namespace) -> int:
    from ..bench.runin import DEFAULT_MAX_PASSES, run_in
    from ..pump.loader import dump_pump
    from ..pump.model import with_bore_profile

    if args.max_passes is not None and not 1 <= args.max_passes <= 100:
        raise UsageError(f"--max-passes {args.max_passes}: allowed: 1 .. 100")
    out_dir = check_replaceable_dir("--out", args.out, _owns, OUTPUTS)
    pump, warnings = load_pump_from_args(args, echo_warnings=True)
    steps = _schedule(args, pump)
    name = pump.name or Path(str(args.pump)).stem
    progress: Callable[[str], None] | None = None if args.json else info
    if progress:
        progress(f"running {name} in: {len(steps)} step(s) (building the model, then compiling)")
    res = run_in(
        pump,
        steps,
        max_passes=DEFAULT_MAX_PASSES if args.max_passes is None else args.max_passes,
        geometry=geometry_of(args, pump),
        progress=progress,
    )
    values = res.to_engineering()
    pump_file = out_dir / "pump.toml"
    files = {
        "pump_file": str(pump_file),
        "bore_profile": str(out_dir / "bore.csv"),
        "steps_csv": str(out_dir / "steps.csv"),
        "summary_json": str(out_dir / "runin.json"),
    }
    worn_name = f"{name}-runin"
    worn = with_bore_profile(res.pump, res.final)
    header = (
        f"Run-in of {name} ({args.pump}) by gpjax-pump runin: "
        + ", ".join(f"{s.step.speed_rpm:g} rpm {s.step.p_delivery_bar:g} bar" for s in res.steps)
        + f"; converged: {str(res.converged).lower()}."
    )

    def write(stage: Path) -> dict:
        named = dataclasses.replace(worn, name=worn_name, description=header)
        dump_pump(named, stage / pump_file.name, header=header, profile_name="bore.csv")
        atomic_write_text(stage / "steps.csv", csv_text(res.step_rows()))
        plots = []
        if args.plot:
            from ..plots.runin import bore_profile_figure

            bore_profile_figure(
                res.initial.theta,
                res.initial.radius,
                res.final.radius,
                stage / "bore_profile.png",
                title=f"{name}: housing profile before and after run-in",
            )
            plots.append(str(out_dir / "bore_profile.png"))
        payload = {
            "source": str(args.pump),
            "pump": pump.name,
            "overrides": list(args.overrides),
            **values,
            **files,
            "plots": plots,
            "warnings": warnings,
        }
        write_json(stage / "runin.json", payload)
        return payload

    payload = replace_folder(out_dir, write, owns=_owns, prefix="runin")

    def human() -> str:
        lines = [f"{name}: run-in of {len(res.steps)} step(s), converged {res.converged}"]
        for gname, g in values["gears"].items():
            lines.append(
                f"  {gname} gear: wear zone {g['wear_zone_deg']:.1f} deg, max penetration "
                f"{g['max_penetration_mm']:.4f} mm"
            )
        for s in values["steps"]:
            lines.append(
                f"  step {s['step']}: {s['speed_rpm']:g} rpm {s['p_delivery_bar']:g} bar, "
                f"{s['passes']} pass(es), added "
                f"{s['driving']['penetration_added_mm'] * 1e3:.2f} / "
                f"{s['driven']['penetration_added_mm'] * 1e3:.2f} um (driving / driven)"
            )
        lines.append(f"  time {res.seconds:.1f} s")
        lines += [f"pump file: {pump_file}", f"steps: {files['steps_csv']}"]
        lines += [f"figure: {p}" for p in payload["plots"]]
        return "\n".join(lines)

    emit(args, payload, human)
    if not res.converged:
        info("error: a run-in step did not converge (see runin.json)")
        return 1
    return 0
