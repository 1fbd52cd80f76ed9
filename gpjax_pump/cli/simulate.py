"""``gpjax-pump simulate PUMP``: the coupled steady state at one operating point.

Builds the pump's geometry and solves the periodic steady state of the chamber pressures
together with the gear forces and the journal-bearing eccentricities (:mod:`gpjax_pump.simulate`),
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
    add_json_option,
    add_pump_argument,
    emit,
    geometry_of,
    info,
    load_pump_from_args,
    programs_dir,
    staged_files,
)
from .geometry import _output_dir

__all__ = ["register", "run"]


def register(subparsers) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "simulate",
        help="solve one operating point: flow, torque, efficiencies, leakages, forces, bearings",
        description="Solve the coupled steady state of a pump (name or file) at one "
        "operating point (chamber pressures, gear forces and journal-bearing eccentricities "
        "together) and report flows, volumetric, hydro-mechanical and overall efficiency, "
        "shaft torque and its losses, leakage by path, gear forces, bearing eccentricities, "
        "chamber pressure extremes and flow ripple. Pressures are gauge. The first run in a "
        "process "
        "compiles for a minute or two (the persistent cache shortens later runs). A point that "
        "does not converge is reported with converged = false and exit code 1.",
    )
    add_pump_argument(parser)
    parser.add_argument("--speed-rpm", type=float, required=True, help="shaft speed [rpm]")
    parser.add_argument(
        "--pressure-bar", type=float, required=True, help="delivery pressure [bar gauge]"
    )
    parser.add_argument(
        "--suction-bar", type=float, default=0.0, help="suction pressure [bar gauge] (default 0)"
    )
    parser.add_argument(
        "--temperature-c", type=float, default=40.0, help="oil temperature [degC] (default 40)"
    )
    add_json_option(parser)
    parser.add_argument(
        "--plot",
        metavar="DIR",
        default=None,
        help="draw chamber pressures, flow ripple, leakage breakdown, gear forces over a pitch "
        "and the bearing loci as PNG files into DIR",
    )
    parser.set_defaults(handler=run)
    return parser


def run(args: argparse.Namespace) -> int:
    from .. import simulate as sim
    from ..bearings import JournalBearing

    plot_dir = _output_dir("--plot", args.plot)[0] if args.plot else None
    sim.check_operating_point(
        args.speed_rpm, args.pressure_bar, args.suction_bar, args.temperature_c
    )
    pump, warnings = load_pump_from_args(args, echo_warnings=True)
    if not args.json:
        info(f"building the geometry of {pump.name or args.pump} ...")
    t0 = time.perf_counter()
    model = sim.build_model(pump, geometry=geometry_of(args, pump))
    build_seconds = time.perf_counter() - t0
    if not args.json:
        info("solving the coupled steady state (pressures, forces, bearings) ...")
    op = sim.operating_point(
        args.speed_rpm, args.pressure_bar, args.suction_bar, args.temperature_c
    )
    t1 = time.perf_counter()
    res, loaded = cached_call(sim.solve, "simulate", (model, op), programs_dir(args))
    if loaded and not args.json:
        info("compiled solve loaded from the cache")
    res.flow.block_until_ready()
    solve_seconds = time.perf_counter() - t1
    values = sim.to_engineering(res)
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
        "displacement_cc": float(model.geometry.sealed_displacement) / 1e-6,
        "build_seconds": build_seconds,
        "solve_seconds": solve_seconds,
        "files": files,
        "warnings": warnings,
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
            ("theoretical flow", f"{v['theoretical_flow_lpm']:.4f} L/min"),
            ("volumetric efficiency", f"{v['volumetric_efficiency']:.4f}"),
            ("flow ripple", f"{v['flow_ripple_lpm']:.4f} L/min peak to peak"),
            (
                "chamber pressure",
                f"{v['chamber_pressure_min_bar']:.2f} .. {v['chamber_pressure_max_bar']:.2f} bar",
            ),
        ]
        rows += [(f"leakage {k}", f"{x:.4f} L/min") for k, x in v["leakage_lpm"].items()]
        rows += [
            (
                "shaft torque",
                f"{v['torque_Nm']:.3f} N m (theoretical {v['theoretical_torque_Nm']:.3f})",
            ),
            (
                "efficiency",
                f"hydro-mechanical {v['hydromechanical_efficiency']:.4f}, "
                f"overall {v['overall_efficiency']:.4f}",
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
                f"{v['flank_gap_mm'] * 1e3:.1f} um, contact force {v['contact_force_N']:.0f} N",
            )
        )
        rows.append(("time", f"geometry {build_seconds:.1f} s, solve {solve_seconds:.2f} s"))
        rows += [("figure", f) for f in files]
        width = max(len(r[0]) for r in rows)
        return "\n".join(f"{a:<{width}}  {b}" for a, b in rows)

    emit(args, payload, human)
    if not values["converged"]:
        info(f"error: the steady state did not converge: {values['result']}")
        return 1
    return 0
