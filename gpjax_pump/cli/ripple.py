"""``gpjax-pump ripple PUMP``: the pressure ripple of a pump in a delivery line.

Solves the coupled steady state with the pump's port at the line's mean pressure, linearises
the pump about it (ISO 10767-1's source flow ripple and source impedance, and the coupling
between harmonics) and solves the line per harmonic (:mod:`gpjax_pump.ripple`). The line is
``--line FILE`` (or a shipped line's name), else the pump's own (a ``<pump>.line.toml`` beside
its pump file), else the shipped example bench line; the output says which. The valve's area
is set so that the mean pressure at the sensor is ``--pressure-bar`` unless the line file gives
it. Pressures are gauge, in bar.
"""

from __future__ import annotations

import argparse
import io
import math
import time
from pathlib import Path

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
    staged_files,
    table_lines,
)

__all__ = ["register", "run"]

HELP = "pressure ripple in a delivery line, and the pump's ISO 10767-1 source characteristics"
DESCRIPTION = (
    "Solve the pressure ripple of a pump (name or file) in a delivery line at one operating "
    "point: the mean pressure at the sensor, the ripple's peak to peak, its harmonics of the "
    "tooth-passing frequency, and the pump's ISO 10767-1 source flow ripple and source "
    "impedance with its anechoic and blocked ripple. --pressure-bar is the mean pressure asked "
    "at the sensor (the valve's area is set for it). A point that does not converge is "
    "reported with converged = false and exit code 1."
)
MAX_HARMONICS = 40


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "ripple", run, HELP, DESCRIPTION)
    add_pump_argument(parser)
    add_number_option(parser, "--speed-rpm", "shaft speed [rpm]", required=True)
    add_number_option(
        parser, "--pressure-bar", "mean pressure at the sensor [bar gauge]", required=True
    )
    add_suction_option(parser)
    add_number_option(
        parser, "--temperature-c", "oil temperature [degC] (default 40)", default=40.0
    )
    parser.add_argument(
        "--line",
        metavar="FILE",
        default=None,
        help="a delivery-line TOML file or a shipped line's name (default: the pump's own "
        "<pump>.line.toml, else the shipped 'thesis-bench')",
    )
    add_number_option(
        parser,
        "--sensor-mm",
        "sensor position along the line from the delivery port [mm] (default: the line "
        "file's first sensor)",
    )
    parser.add_argument(
        "--harmonics",
        type=int,
        default=10,
        metavar="N",
        help=f"harmonics of the tooth-passing frequency to solve (1..{MAX_HARMONICS}, default 10)",
    )
    parser.add_argument(
        "--csv",
        metavar="FILE",
        default=None,
        help="write the ripple over one revolution net of its mean (angle_deg,time_s,p_bar)",
    )
    add_json_option(parser)
    add_plot_option(
        parser, "draw the ripple over a revolution and its first harmonics as PNG files into DIR"
    )
    return parser


def _line_for(args, pump_arg: str):
    """(line, where it came from)."""
    from ..line import DEFAULT_LINE, load_line

    if args.line:
        return load_line(args.line), f"--line {args.line}"
    path = Path(pump_arg)
    own = path.with_name(path.stem + ".line.toml") if path.suffix == ".toml" else None
    if own is None:
        from .. import pump as pump_package

        own = Path(pump_package.__file__).parent / "library" / f"{pump_arg}.line.toml"
    if own.is_file():
        return load_line(own), f"the pump's own line ({own})"
    return load_line(DEFAULT_LINE), f"the shipped example line '{DEFAULT_LINE}' (dimensions ours)"


def laminar_warnings(model, op, res, line) -> list[str]:
    """Pipes whose mean flow is not laminar (Re > 2300), where the line's friction laws do
    not hold."""
    import numpy as np

    from ..line.elements import Pipe
    from ..ripple import line_fluid

    fluid = line_fluid(model.hydraulics.oil, op.temperature, res.port_mean_pressure)
    nu = float(fluid.viscosity / fluid.density)
    out = []
    for i, e in enumerate(line.elements):
        if isinstance(e, Pipe):
            re = 4.0 * float(res.mean_flow) / (np.pi * e.diameter * nu)
            if re > 2300.0:
                out.append(
                    f"line element {i} (pipe, {e.diameter * 1e3:g} mm): Reynolds number "
                    f"{re:.0f} > 2300; its laminar friction laws underestimate the losses"
                )
    return out


def _check(args):
    from ..edges import UsageError
    from ..edges.files import check_output_file

    if not 1 <= args.harmonics <= MAX_HARMONICS:
        raise UsageError(
            f"--harmonics {args.harmonics}: out of range; allowed: an integer in "
            f"[1, {MAX_HARMONICS}]"
        )
    if args.csv:
        check_output_file("--csv", args.csv)


def run(args: argparse.Namespace) -> int:
    import jax

    from ..edges import UsageError
    from ..edges.files import atomic_write_text
    from ..line.elements import describe
    from ..line.loader import LineFileError
    from ..ripple import (
        RIPPLE_MESSAGES,
        VALVE_UNREACHABLE,
        check_reachable,
        ripple_to_engineering,
        solve_ripple,
    )
    from ..ripple import time_history as history
    from ..solver import (
        build_model,
        check_operating_point,
        operating_point,
        physics_warnings,
        to_engineering,
    )
    from ..units import LPM

    _check(args)
    plot_dir = optional_output_dir("--plot", args.plot)
    check_operating_point(args.speed_rpm, args.pressure_bar, args.suction_bar, args.temperature_c)
    line, line_source = _line_for(args, str(args.pump))
    if args.sensor_mm is not None:
        x = args.sensor_mm * 1e-3
        if not 0.0 <= x <= line.length + 1e-12:
            raise UsageError(
                f"--sensor-mm {args.sensor_mm:g}: beyond the line; allowed: a position in "
                f"[0, {line.length * 1e3:g}] mm"
            )
        line = line.with_sensor(x, f"at {args.sensor_mm:g} mm")
    pump, warnings = load_pump_from_args(args, echo_warnings=True)
    if not args.json:
        info(f"line: {line_source}")
        info(f"building the geometry of {pump.name or args.pump} ...")
    t0 = time.perf_counter()
    model = build_model(pump, geometry=geometry_of(args, pump), displacement_basis="eq102")
    build_seconds = time.perf_counter() - t0
    op = operating_point(args.speed_rpm, args.pressure_bar, args.suction_bar, args.temperature_c)
    check_reachable(model, op, line, line.sensors[0])
    if not args.json:
        info("solving the steady state and the ripple in the line ...")
    t1 = time.perf_counter()
    orders = args.harmonics
    res = jax.jit(lambda m, o: solve_ripple(m, o, line, orders))(model, op)
    res.pressure.block_until_ready()
    solve_seconds = time.perf_counter() - t1
    z = pump.gears.teeth
    values = ripple_to_engineering(res, z, op.speed, line)
    if int(res.result) == VALVE_UNREACHABLE:
        raise LineFileError(
            f"valve: cannot reach {args.pressure_bar:g} bar at the sensor: "
            + RIPPLE_MESSAGES[VALVE_UNREACHABLE],
            key="element[-1] (valve)",
            value=args.pressure_bar,
            allowed="a pressure above the line's mean losses downstream of the sensor",
            source=line.source or None,
        )
    notes = physics_warnings(to_engineering(res.pump)) + laminar_warnings(model, op, res, line)
    if not args.json:
        for note in notes:
            info(f"warning: {note}")
    files = []
    if args.csv:
        phi, t, p = history(res.pressure, z, op.speed)
        buf = io.StringIO()
        buf.write("angle_deg,time_s,p_bar\n")
        for a, b, c in zip(phi, t, p, strict=True):
            buf.write(f"{math.degrees(a):.6f},{b:.9e},{c / 1e5:.9e}\n")
        files.append(str(atomic_write_text(args.csv, buf.getvalue())))
    if plot_dir is not None:
        from ..plots.ripple import ripple_figures

        title = (
            f"{pump.name}: {args.speed_rpm:g} rpm, {args.pressure_bar:g} bar, "
            f"{args.temperature_c:g} degC"
        )
        files += staged_files(
            plot_dir,
            lambda stage: ripple_figures(res, stage, teeth=z, speed=op.speed, title=title),
            prefix="ripple",
        )
    payload = {
        "source": str(args.pump),
        "overrides": list(args.overrides),
        "speed_rpm": args.speed_rpm,
        "pressure_bar": args.pressure_bar,
        "suction_bar": args.suction_bar,
        "temperature_degC": args.temperature_c,
        "line": line.name,
        "line_source": line_source,
        "line_elements": describe(line),
        "sensor_mm": line.sensors[0] * 1e3,
        **values,
        "flow_lpm": float(res.pump.flow) / LPM,
        "build_seconds": build_seconds,
        "solve_seconds": solve_seconds,
        "files": files,
        "warnings": warnings + notes,
    }

    def human() -> str:
        v = values
        rows = [
            ("line", line_source),
            ("sensor", f"{v['sensor']} at {payload['sensor_mm']:g} mm"),
            ("converged", f"{v['converged']} ({v['result']})"),
            ("mean pressure", f"{v['mean_pressure_bar']:.3f} bar at the sensor, "
             f"{v['port_mean_pressure_bar']:.3f} bar at the port"),
            ("mean flow", f"{v['mean_flow_lpm']:.3f} L/min"),
            ("valve area", f"{v['valve_area_mm2']:.4f} mm^2"),
            ("ripple", f"{v['ripple_peak_to_peak_bar']:.3f} bar peak to peak"),
            ("anechoic / blocked RMS", f"{v['anechoic_ripple_rms_bar']:.3f} / "
             f"{v['blocked_ripple_rms_bar']:.3f} bar"),
        ]  # fmt: skip
        for h, q, zs in zip(v["harmonics"], v["source_flow_ripple"], v["source_impedance"],
                            strict=True):  # fmt: skip
            rows.append(
                (
                    f"f{h['order']} {h['frequency_Hz']:.0f} Hz",
                    f"{h['amplitude_bar']:.4f} bar {h['phase_deg']:+.1f} deg; Q_s "
                    f"{q['amplitude_lpm']:.4f} L/min {q['phase_deg']:+.1f} deg; |Z_s| "
                    f"{zs['magnitude_Pa_s_per_m3']:.3e} Pa s/m^3 {zs['phase_deg']:+.1f} deg",
                )
            )
        rows.append(("time", f"geometry {build_seconds:.1f} s, solve {solve_seconds:.2f} s"))
        rows += [("file", f) for f in files]
        return "\n".join(table_lines(rows, indent=""))

    emit(args, payload, human)
    if not values["converged"]:
        info(f"error: the ripple solve did not converge: {values['result']}")
        return 1
    return 0
