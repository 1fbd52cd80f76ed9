"""``gpjax-pump optimise PUMP --vary KEYS --objective NAMES --points ... --out DIR``.

A gradient-based design study (:mod:`gpjax_pump.design`): the keys named by ``--vary`` move
inside their bounds to minimise the weighted objectives, the mean over the operating points,
under the validity constraints (tip land, contact ratio, backlash, undercut, groove sealing)
and the user's ``--constraint``\\ s. DIR receives ``pump.toml`` (the optimised pump, a pump file
every command accepts), ``history.csv`` (one row an iteration), ``points.csv`` (before and
after at every operating point), ``summary.json`` (what ``--json`` prints) and the figures
``convergence.png``, ``scan.png`` (the objective along each variable through the optimum,
``--scan`` points each) and ``trapped_pressure.png`` (a chamber's pressure over the shaft angle
before and after, at the first point). DIR is replaced as a whole once everything is written.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import re
from pathlib import Path

import numpy as np

from .common import (
    UsageError,
    add_command,
    add_json_option,
    add_pump_argument,
    check_replaceable_dir,
    csv_text,
    emit,
    info,
    load_pump_from_args,
    replace_folder,
    write_json,
)

__all__ = ["register", "run"]

HELP = "optimise a design with gradients: grooves, tooth and tool parameters"
DESCRIPTION = (
    "Move the pump-file keys named by --vary inside their bounds (default: -+25 %% of the "
    "pump's value) to minimise the weighted objectives, each the mean over the operating "
    "points, under the validity constraints (tooth tip land >= 0.2 m, contact ratio >= 1.05, "
    "backlash >= 0, no undercut, grooves that never connect suction and delivery through one "
    "chamber) and any --constraint. L-BFGS (optax) on an augmented Lagrangian, gradients by "
    "forward-mode differentiation through the geometry tables and the coupled steady state. "
    "Writes DIR/pump.toml, history.csv, points.csv, summary.json and three figures. "
    "Objectives: peak_trapped_pressure, cavitation, flow_ripple, volumetric_efficiency, "
    "hydromechanical_efficiency, overall_efficiency (1 - eta), root_stress. Exit 2 for bad "
    "input (nothing written), 1 when the study did not converge (files written)."
)

_OUTPUT_NAMES = re.compile(
    r"pump\.toml|pump\.bore\.csv|history\.csv|points\.csv|summary\.json|convergence\.png|"
    r"scan\.png|trapped_pressure\.png|\..+\.[0-9a-f]{16}\.tmp"
)
OUTPUTS = "a design study's outputs (pump.toml, history.csv, points.csv, summary.json, figures)"


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "optimise", run, HELP, DESCRIPTION)
    add_pump_argument(parser)
    parser.add_argument(
        "--vary",
        required=True,
        metavar="KEY1,KEY2,...",
        help="the pump-file keys to vary, e.g. grooves.delivery.distance_mm,"
        "grooves.suction.distance_mm",
    )
    parser.add_argument(
        "--bounds",
        action="append",
        default=[],
        metavar="KEY=LO:HI",
        help="a key's range in its file unit (repeatable; default -+25 %% of its value)",
    )
    parser.add_argument(
        "--objective",
        required=True,
        metavar="NAME[:WEIGHT],...",
        help="what to minimise: named objectives with weights (default 1), each divided by "
        "its value at the initial design",
    )
    parser.add_argument(
        "--points",
        required=True,
        metavar="RPM/BAR/DEGC,...|FILE.csv",
        help="operating points: speed/delivery pressure (gauge)/oil temperature triples, or a "
        "CSV with columns speed_rpm,p_delivery_bar,T_oil_degC",
    )
    parser.add_argument(
        "--constraint",
        action="append",
        default=[],
        metavar="NAME<=V",
        help="a constraint (repeatable): NAME<=V or NAME>=V, NAME a constraint "
        "(tip_thickness, contact_ratio, backlash, undercut, groove_sealing, displacement) "
        "or an objective (its mean); a signed V is a change from the initial design, e.g. "
        "volumetric_efficiency<=+0.005",
    )
    parser.add_argument(
        "--hold-displacement",
        action="store_true",
        help="keep the displacement by adjusting the gear width",
    )
    parser.add_argument(
        "--max-iter", type=int, default=30, metavar="N", help="accepted steps at most (30)"
    )
    parser.add_argument(
        "--scan",
        type=int,
        default=5,
        metavar="K",
        help="points along each variable through the optimum for scan.png (5; 0: none)",
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="the study's own folder")
    add_json_option(parser)
    return parser


def parse_points(text: str):
    """``rpm/bar/degC,...`` or a CSV file -> (speeds, pressures, temperatures) lists."""
    path = Path(text)
    if text.endswith(".csv") or path.is_file():
        if not path.is_file():
            raise UsageError(f"--points {text}: no such file")
        rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8-sig"))))
        need = ("speed_rpm", "p_delivery_bar", "T_oil_degC")
        if not rows or any(c not in rows[0] for c in need):
            raise UsageError(
                f"--points {text}: allowed: a CSV with columns {', '.join(need)} and one row "
                "a point"
            )
        out = []
        for i, r in enumerate(rows, start=2):
            try:
                out.append(tuple(float(r[c]) for c in need))
            except (TypeError, ValueError):
                raise UsageError(f"--points {text}: row {i}: not three numbers") from None
    else:
        out = []
        for item in text.split(","):
            parts = item.strip().split("/")
            try:
                if len(parts) != 3:
                    raise ValueError
                out.append(tuple(float(p) for p in parts))
            except ValueError:
                raise UsageError(
                    f"--points {text!r}: {item!r}: allowed: rpm/bar/degC triples separated by "
                    "commas, e.g. 2000/150/40,1000/250/30, or a CSV file"
                ) from None
    for n, p, t in out:
        if not (n > 0 and p >= 0 and -40 <= t <= 150):
            raise UsageError(
                f"--points: {n:g}/{p:g}/{t:g}: allowed: speed > 0 rpm, delivery pressure >= 0 "
                "bar gauge, temperature -40 .. 150 degC"
            )
    if not out:
        raise UsageError("--points: give at least one operating point")
    return [o[0] for o in out], [o[1] for o in out], [o[2] for o in out]


def parse_objectives(text: str) -> dict:
    from ..design import OBJECTIVES

    weights = {}
    for item in text.split(","):
        name, _, w = item.strip().partition(":")
        if name not in OBJECTIVES:
            raise UsageError(
                f"--objective {item!r}: unknown objective; allowed: " + ", ".join(OBJECTIVES)
            )
        try:
            weight = float(w) if w else 1.0
        except ValueError:
            raise UsageError(f"--objective {item!r}: the weight is not a number") from None
        if not weight > 0:
            raise UsageError(f"--objective {item!r}: allowed: a weight > 0")
        weights[name] = weight
    return weights


def _owns(name: str) -> bool:
    return _OUTPUT_NAMES.fullmatch(name) is not None


def run(args: argparse.Namespace) -> int:
    from ..calibration.keys import parse_bounds
    from ..design import OBJECTIVES, DesignProblem, variables_for
    from ..design.optimise import default_constraints, optimise, parse_constraint
    from ..design.report import point_rows, scan, summary
    from ..hydraulics.model import operating_point
    from ..pump.loader import dump_pump

    if not 1 <= args.max_iter <= 1000:
        raise UsageError(f"--max-iter {args.max_iter}: allowed: 1 .. 1000")
    if not 0 <= args.scan <= 21:
        raise UsageError(f"--scan {args.scan}: allowed: 0 .. 21")
    weights = parse_objectives(args.objective)
    speeds, pressures, temps = parse_points(args.points)
    constraints = [parse_constraint(c) for c in args.constraint]
    out_dir = check_replaceable_dir("--out", args.out, _owns, OUTPUTS)
    pump, warnings = load_pump_from_args(args, echo_warnings=not args.json)
    keys = [k.strip() for k in args.vary.split(",")]
    variables = variables_for(pump, keys, parse_bounds(args.bounds))
    say = None if args.json else info
    extra_objectives = [
        c.name for c in constraints if c.name not in weights and c.name in OBJECTIVES
    ]
    names = list(weights) + list(dict.fromkeys(extra_objectives))
    op = operating_point(np.array(speeds), np.array(pressures), 0.0, np.array(temps))

    if say:
        say(
            f"design study of {pump.name}: {len(variables)} variable(s), {len(speeds)} point(s); "
            "the first evaluation compiles the geometry and the solve with their tangents "
            "(minutes)"
        )
    problem = DesignProblem(
        pump,
        variables,
        names,
        op,
        hold_displacement=args.hold_displacement,
        progress=say,
    )
    res = optimise(
        problem,
        weights,
        default_constraints(constraints),
        max_iter=args.max_iter,
        progress=say,
    )
    scans = scan(res, args.scan, progress=say) if args.scan else None
    payload = summary(res)
    name = pump.name or Path(str(args.pump)).stem
    optimised = dataclasses.replace(
        res.pump,
        name=f"{name}-optimised",
        description=f"{name} optimised by gpjax-pump optimise: "
        + ", ".join(
            f"{v.key} {v.initial:g} -> {x:.6g}"
            for v, x in zip(variables, res.optimum.x, strict=True)
        ),
    )
    pump_file = out_dir / "pump.toml"
    files = {
        "pump_file": str(pump_file),
        "history_csv": str(out_dir / "history.csv"),
        "points_csv": str(out_dir / "points.csv"),
        "summary_json": str(out_dir / "summary.json"),
    }

    def write(stage: Path) -> dict:
        from ..plots.design import convergence_figure, scan_figure, trapped_pressure_figure

        dump_pump(
            optimised,
            stage / "pump.toml",
            header=optimised.description,
            profile_name="pump.bore.csv",
        )
        (stage / "history.csv").write_text(csv_text(res.history), encoding="utf-8")
        (stage / "points.csv").write_text(csv_text(point_rows(res)), encoding="utf-8")
        plots = [str(out_dir / "convergence.png"), str(out_dir / "trapped_pressure.png")]
        convergence_figure(res, stage / "convergence.png")
        trapped_pressure_figure(res, stage / "trapped_pressure.png")
        if scans is not None:
            scan_figure(res, scans, stage / "scan.png")
            plots.append(str(out_dir / "scan.png"))
        out = {
            "source": str(args.pump),
            "pump": pump.name,
            "overrides": list(args.overrides),
            **payload,
            **files,
            "plots": plots,
            "warnings": warnings,
        }
        write_json(stage / "summary.json", out)
        return out

    out = replace_folder(out_dir, write, owns=_owns, prefix="optimise")

    def human() -> str:
        lines = [
            f"{name}: {res.message} after {res.iterations} iteration(s), {res.seconds:.0f} s",
            f"  objective {res.objective_initial:.6g} -> {res.objective_optimum:.6g}",
        ]
        for k, v in payload["variables"].items():
            lines.append(
                f"  {k}: {v['initial']:.6g} -> {v['optimum']:.6g} {v['unit']} "
                f"[{v['lower']:.4g}, {v['upper']:.4g}]"
            )
        for k, v in payload["objectives"].items():
            lines.append(f"  {k}: {v['initial']:.6g} -> {v['optimum']:.6g}")
        for k, c in payload["constraints"].items():
            flag = "active" if c["active"] else ("met" if c["met"] else "VIOLATED")
            lines.append(f"  {k}: {c['value']:.5g} {c['unit']} ({flag})")
        lines.append(f"pump file: {pump_file}")
        lines += [f"figure: {p}" for p in out["plots"]]
        return "\n".join(lines)

    emit(args, out, human)
    if not res.converged:
        info(f"error: the design study did not converge ({res.message})")
        return 1
    return 0
