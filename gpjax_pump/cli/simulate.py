"""``gpjax-pump simulate PUMP``: the coupled steady state at one operating point.

Builds the pump's geometry and solves the periodic steady state of the chamber pressures
together with the gear forces and the journal-bearing eccentricities (:mod:`gpjax_pump.solver`),
then prints the delivered and theoretical flow, the volumetric efficiency, the leakage by path,
the chamber pressure extremes, the flow ripple, the shaft torque, the efficiencies, the torque
losses, the gear forces and the bearing state. Pressures on the command line are gauge, in bar.
The operating point is checked before any work; figures are written whole or not at all.
"""

from __future__ import annotations

import argparse
import time

from ..exported import cached_call
from .common import (
    add_command,
    add_json_option,
    add_number_option,
    add_plot_option,
    add_pump_argument,
    add_suction_option,
    emit,
    geometry_of,
    info,
    load_pump_from_args,
    optional_output_dir,
    programs_dir,
    staged_files,
    table_lines,
)

__all__ = ["register", "run"]


HELP = "solve one operating point: flow, torque, efficiencies, leakages, forces, bearings"
DESCRIPTION = (
    "Solve the coupled steady state of a pump (name or file) at one "
    "operating point (chamber pressures, gear forces and journal-bearing eccentricities "
    "together) and report flows, volumetric, hydro-mechanical and overall efficiency, "
    "shaft torque and its losses, leakage by path, gear forces, bearing eccentricities, "
    "chamber pressure extremes and flow ripple. Pressures are gauge. The first run in a "
    "process "
    "compiles for a minute or two (the persistent cache shortens later runs). A point that "
    "does not converge is reported with converged = false and exit code 1."
)


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "simulate", run, HELP, DESCRIPTION)
    add_pump_argument(parser)
    add_number_option(parser, "--speed-rpm", "shaft speed [rpm]", required=True)
    add_number_option(parser, "--pressure-bar", "delivery pressure [bar gauge]", required=True)
    add_suction_option(parser)
    add_number_option(
        parser, "--temperature-c", "oil temperature [degC] (default 40)", default=40.0
    )
    add_json_option(parser)
    add_plot_option(
        parser,
        "draw chamber pressures, flow ripple, leakage breakdown, gear forces over a pitch "
        "and the bearing loci as PNG files into DIR",
    )
    return parser


def run(args: argparse.Namespace) -> int:
    from ..bearings import JournalBearing
    from ..solver import (
        build_model,
        cached_hydraulic_solver,
        check_operating_point,
        operating_point,
        physics_warnings,
        solve,
        to_engineering,
    )

    plot_dir = optional_output_dir("--plot", args.plot)
    check_operating_point(args.speed_rpm, args.pressure_bar, args.suction_bar, args.temperature_c)
    pump, warnings = load_pump_from_args(args, echo_warnings=True)
    if not args.json:
        info(f"building the geometry of {pump.name or args.pump} ...")
    t0 = time.perf_counter()
    model = build_model(
        pump,
        geometry=geometry_of(args, pump),
        solver=cached_hydraulic_solver(programs_dir(args)),
    )
    build_seconds = time.perf_counter() - t0
    if not args.json:
        info("solving the coupled steady state (pressures, forces, bearings) ...")
    op = operating_point(args.speed_rpm, args.pressure_bar, args.suction_bar, args.temperature_c)
    t1 = time.perf_counter()
    res, loaded = cached_call(solve, "simulate", (model, op), programs_dir(args))
    if loaded and not args.json:
        info("compiled solve loaded from the cache")
    res.flow.block_until_ready()
    solve_seconds = time.perf_counter() - t1
    values = to_engineering(res)
    notes = physics_warnings(values, float(pump.leakage.tip.closed_below) / 1e-6)
    if not args.json:
        for note in notes:
            info(f"warning: {note}")
    files = []
    if plot_dir is not None:
        from ..plots.simulate import simulate_figures

        title = (
            f"{pump.name}: {args.speed_rpm:g} rpm, {args.pressure_bar:g} bar, "
            f"{args.temperature_c:g} degC"
        )
        files = staged_files(
            plot_dir,
            lambda stage: simulate_figures(
                res,
                stage,
                teeth=pump.gears.teeth,
                title=title,
                bearing=JournalBearing.from_spec(pump.bearings),
            ),
            prefix="simulate",
        )
    payload = {
        "source": str(args.pump),
        "overrides": list(args.overrides),
        "speed_rpm": args.speed_rpm,
        "pressure_bar": args.pressure_bar,
        "suction_bar": args.suction_bar,
        "temperature_degC": args.temperature_c,
        **values,
        "build_seconds": build_seconds,
        "solve_seconds": solve_seconds,
        "files": files,
        "warnings": warnings + notes,
    }

    def human() -> str:
        v = values
        rows = [
            (
                "operating point",
                f"{args.speed_rpm:g} rpm, {args.suction_bar:g} -> "
                f"{args.pressure_bar:g} bar, {args.temperature_c:g} degC",
            ),
            (
                "converged",
                f"{v['converged']} ({v['result']}, residual {v['residual_bar']:.2e} bar, "
                f"{v['newton_iterations']} Newton iterations, {v['coupling_iterations']} "
                "coupling iterations)",
            ),
            ("delivered flow", f"{v['flow_lpm']:.4f} L/min (suction {v['suction_flow_lpm']:.4f})"),
            (
                "theoretical flow",
                f"{v['theoretical_flow_lpm']:.4f} L/min (displacement "
                f"{v['displacement_cc']:.4f} cc, {v['displacement_basis']})",
            ),
            ("volumetric efficiency", f"{v['volumetric_efficiency']:.4f}"),
            ("flow deficit", f"{v['flow_deficit_lpm']:.4f} L/min, of which:"),
            ("flow ripple", f"{v['flow_ripple_lpm']:.4f} L/min peak to peak"),
            (
                "chamber pressure",
                f"{v['chamber_pressure_min_bar']:.2f} .. {v['chamber_pressure_max_bar']:.2f} bar",
            ),
        ]
        rows[-2:-2] = [
            (f"  {k}", f"{x:.4f} L/min") for k, x in v["flow_deficit_breakdown_lpm"].items()
        ]
        rows += [
            (f"leakage {k} (power-equivalent)", f"{x:.4f} L/min")
            for k, x in v["leakage_lpm"].items()
        ]
        rows += [
            (
                "shaft torque",
                f"{v['torque_Nm']:.3f} N m (theoretical {v['theoretical_torque_Nm']:.3f})",
            ),
            (
                "efficiency",
                f"hydro-mechanical {_eta(v['hydromechanical_efficiency'])}, "
                f"overall {_eta(v['overall_efficiency'])}",
            ),
        ]
        rows += [(f"torque loss {k}", f"{x:.4f} N m") for k, x in v["torque_loss_Nm"].items()]
        for gear in ("driving", "driven"):
            f = v["gear_force_N"][gear]
            o = v["gear_centre_offset_mm"][gear]
            rows.append(
                (
                    f"{gear} gear",
                    f"force ({f['x']:.0f}, {f['y']:.0f}) N, |F| {f['magnitude']:.0f} N; "
                    f"eps {v['eccentricity_ratio'][gear]:.3f}, centre offset "
                    f"({o['x'] * 1e3:.1f}, {o['y'] * 1e3:.1f}) um",
                )
            )
        rows.append(
            (
                "mesh",
                f"centre distance {v['effective_centre_distance_mm']:.4f} mm, flank gap "
                f"{v['flank_gap_mm'] * 1e3:.1f} um, contact force {v['contact_force_N']:.0f} N, "
                f"friction coefficient {v['mesh_friction_coefficient']:.4f}",
            )
        )
        rows.append(("time", f"geometry {build_seconds:.1f} s, solve {solve_seconds:.2f} s"))
        rows += [("figure", f) for f in files]
        return "\n".join(table_lines(rows, indent=""))

    emit(args, payload, human)
    if not values["converged"]:
        info(f"error: the steady state did not converge: {values['result']}")
        return 1
    return 0


def _eta(x) -> str:
    return "n/a (no pressure difference)" if x is None else f"{x:.4f}"
