"""``gpjax-pump check PUMP``: validate a pump file and print its closed-form summary."""

from __future__ import annotations

import argparse
import math

from .. import units as u
from ..pump.validation import summarize
from .common import (
    add_command,
    add_json_option,
    add_pump_argument,
    emit,
    load_pump_for_summary,
    table_lines,
)

HELP = "validate a pump (name or file) and summarise its gears"
DESCRIPTION = (
    "Load a pump, check every key (types, units, ranges) and its physical "
    "consistency, and print the closed-form gear quantities. Exit code 2 and one line per "
    "problem, naming its key, when the pump is invalid."
)


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "check", run, HELP, DESCRIPTION)
    add_pump_argument(parser)
    add_json_option(parser)
    return parser


def summary_values(pump) -> dict:
    """The check summary in engineering units (keys carry their unit)."""
    s = summarize(pump)

    def mm(x):
        return x / u.MM

    def deg(x):
        return x / u.DEG if math.isfinite(x) else x

    return {
        "name": pump.name,
        "description": pump.description,
        "teeth": s.teeth,
        "module_mm": mm(s.module),
        "pressure_angle_deg": deg(s.pressure_angle),
        "profile_shift": s.profile_shift,
        "width_mm": mm(s.width),
        "centre_distance_mm": mm(s.centre_distance),
        "tip_radius_mm": mm(s.tip_radius),
        "root_radius_mm": mm(s.root_radius),
        "base_radius_mm": mm(s.base_radius),
        "working_pressure_angle_deg": deg(s.working_pressure_angle),
        "zero_backlash_shift": s.zero_backlash_shift,
        "backlash_mm": mm(s.backlash),
        "tip_land_mm": mm(s.tip_land),
        "contact_ratio": s.contact_ratio,
        "bore_radius_mm": mm(s.bore_radius),
        "displacement_cm3": s.displacement / u.CC,
        "flow_irregularity": s.flow_irregularity,
        "bearing_model": pump.bearings.model,
        "bearing_L_over_D": s.bearing_l_over_d,
    }


def run(args: argparse.Namespace) -> int:
    pump, warnings = load_pump_for_summary(args)
    values = summary_values(pump)
    payload = {
        "source": str(args.pump),
        "overrides": list(args.overrides),
        "valid": True,
        **values,
        "warnings": warnings,
    }

    def human() -> str:
        v = values
        rows = [
            ("teeth z", f"{v['teeth']}"),
            ("module m", f"{v['module_mm']:.4g} mm"),
            ("pressure angle", f"{v['pressure_angle_deg']:.4g} deg"),
            (
                "profile shift x",
                f"{v['profile_shift']:.4g} (zero backlash: {v['zero_backlash_shift']:.4g})",
            ),
            ("width b", f"{v['width_mm']:.4g} mm"),
            ("centre distance I_w", f"{v['centre_distance_mm']:.5g} mm"),
            ("tip radius r_a", f"{v['tip_radius_mm']:.5g} mm"),
            ("root radius r_root", f"{v['root_radius_mm']:.5g} mm"),
            ("working pressure angle", f"{v['working_pressure_angle_deg']:.4g} deg"),
            ("backlash (circumf.)", f"{v['backlash_mm']:.4f} mm"),
            ("tip land", f"{v['tip_land_mm']:.3f} mm"),
            ("contact ratio", f"{v['contact_ratio']:.4f}"),
            ("displacement", f"{v['displacement_cm3']:.4f} cm^3/rev (closed form)"),
            ("bearings", f"{v['bearing_model']}, L/D = {v['bearing_L_over_D']:.3g}"),
            ("warnings", "none" if not warnings else f"{len(warnings)} (below)"),
        ]
        lines = [f"{pump.name}: {pump.description}" if pump.description else pump.name]
        lines += table_lines(rows)
        lines += [f"  warning: {w}" for w in warnings]
        lines.append("valid: the pump file passed every check")
        return "\n".join(lines)

    emit(args, payload, human)
    return 0
