"""``gpjax-pump geometry PUMP``: build the geometry tables and summarise them.

Builds the tooth profile, the mesh tables over the shaft angle and the housing bores of a pump
(:func:`gpjax_pump.geometry.build.build_geometry`), or loads them from the geometry store beside
the compilation cache when this pump was built before (:mod:`gpjax_pump.geometry.store`, as
``simulate`` does), and prints :func:`gpjax_pump.geometry.report.geometry_report`: the
displacement and the kinematic flow irregularity from the tables and from
V = 2 pi b (r_a^2 - r_w^2 - p_b^2/12), the gear radii, the working pressure angle, contact ratio
and backlash, and the extreme chamber volumes. ``--profile-csv`` writes one tooth's profile,
``--plot`` draws the figures of :mod:`gpjax_pump.plots.geometry`.

Output paths are checked before the (slow) build. Each file is written whole or not at all: the
figures are drawn into a hidden folder and moved in once all are complete, and the profile is
written only after the last figure is drawn, so a failure while drawing leaves neither behind.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from ..edges import atomic_write_bytes
from .common import (
    add_command,
    add_json_option,
    add_plot_option,
    add_pump_argument,
    check_output_file,
    emit,
    info,
    load_geometry,
    load_pump_for_summary,
    optional_output_dir,
    staged_files,
    table_lines,
)

__all__ = ["register", "run"]


HELP = "build a pump's geometry tables: displacement, flow irregularity, radii, plots"
DESCRIPTION = (
    "Build the tooth profile and the mesh tables of a pump (name or file) and "
    "compare the displacement and kinematic flow irregularity from the tables with the "
    "closed forms of identical involute gears (V = 2 pi b (r_a^2 - r_w^2 - p_b^2/12)). "
    "The first build in a process compiles for about a minute; the tables are kept beside "
    "the persistent compilation cache, so a later run of the same pump loads them "
    "(build_seconds is then the time to load them). Exit code 2 for an invalid pump or "
    "output path; files are written whole or not at all."
)


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "geometry", run, HELP, DESCRIPTION)
    add_pump_argument(parser)
    add_json_option(parser)
    add_plot_option(
        parser,
        "draw the figures (gear pair, mesh angles, volumes, openings, gaps) as PNG files "
        "into DIR (created if missing; existing figures of the same name are replaced)",
    )
    parser.add_argument(
        "--profile-csv",
        dest="profile_csv",
        metavar="FILE",
        default=None,
        help="write one tooth's profile (both flanks, root to root) as x_mm,y_mm,segment "
        "(root, fillet, involute, tip) to FILE (replaced if it exists)",
    )
    return parser


def _human(report: dict, description: str, warnings: list[str], files: dict, loaded: bool) -> str:
    v = report
    rows = [
        ("teeth z, module", f"{v['teeth']}, {v['module_mm']:.4g} mm"),
        (
            "pressure angle, shift",
            f"{v['pressure_angle_deg']:.4g} deg, x = {v['profile_shift']:.4g}",
        ),
        ("width, centre distance", f"{v['width_mm']:.4g} mm, {v['centre_distance_mm']:.5g} mm"),
        (
            "displacement",
            f"{v['displacement_cc']:.4f} cm^3/rev (closed form "
            f"{v['displacement_closed_form_cc']:.4f}, {v['displacement_deviation_pct']:+.3f} %)",
        ),
        (
            "flow irregularity",
            f"{v['flow_irregularity']:.4f} (closed form {v['flow_irregularity_closed_form']:.4f})",
        ),
        ("tip radius r_a", f"{v['tip_radius_mm']:.5g} mm"),
        ("root radius r_root", f"{v['root_radius_mm']:.5g} mm"),
        ("base radius r_b", f"{v['base_radius_mm']:.5g} mm"),
        (
            "form radius",
            f"{v['form_radius_mm']:.5g} mm" + (" (undercut)" if v["undercut"] else ""),
        ),
        ("working pitch radius r_w", f"{v['working_pitch_radius_mm']:.5g} mm"),
        ("working pressure angle", f"{v['working_pressure_angle_deg']:.4g} deg"),
        ("contact ratio", f"{v['contact_ratio']:.4f}"),
        (
            "backlash",
            f"{v['backlash_mm']:.4f} mm circumferential, {v['normal_backlash_mm']:.4f} mm normal",
        ),
        ("tip land", f"{v['tip_land_mm']:.3f} mm"),
        (
            "chamber volume",
            f"{v['chamber_volume_min_mm3']:.2f} .. {v['chamber_volume_max_mm3']:.2f} mm^3 "
            f"(trapped pair min {v['pair_volume_min_mm3']:.2f})",
        ),
        (
            "tables",
            f"{v['table_points']} angles x {v['centre_distance_nodes']} centre distances, "
            f"{'loaded from the cache' if loaded else 'built'} in {v['build_seconds']:.1f} s",
        ),
    ]
    lines = [f"{v['name']}: {description}" if description else v["name"]]
    lines += table_lines(rows)
    lines += [f"  warning: {w}" for w in warnings]
    if files["profile_csv"]:
        lines.append(f"wrote {files['profile_csv']}")
    for path in files["plots"]:
        lines.append(f"wrote {path}")
    return "\n".join(lines)


# --- the command ------------------------------------------------------------------------------


def _profile_csv_bytes(profile) -> bytes:
    # write_profile_csv writes to a path: a scratch file, whose bytes then reach the target
    # whole or not at all.
    from ..geometry.rack import write_profile_csv

    with tempfile.TemporaryDirectory(prefix="gpjax-pump-") as scratch:
        return write_profile_csv(profile, Path(scratch) / "profile.csv").read_bytes()


def run(args: argparse.Namespace) -> int:
    pump, warnings = load_pump_for_summary(args)
    csv_path = check_output_file("--profile-csv", args.profile_csv) if args.profile_csv else None
    plot_dir = optional_output_dir("--plot", args.plot)

    import jax

    from ..geometry.report import geometry_report

    name = pump.name or args.pump
    numerics = pump.numerics
    size = f"{numerics.table_points} angles x {numerics.centre_distance_nodes} centre distances"
    slow = "the first build in a process compiles, about a minute"
    if getattr(args, "cache_dir", None) is None:
        info(f"building the geometry tables of {name} ({size}; {slow})")
    else:
        info(
            f"the geometry tables of {name} ({size}): from the cache if this pump was built "
            f"before, else built now ({slow})"
        )
    start = time.perf_counter()
    geometry, loaded = load_geometry(args, pump)
    jax.block_until_ready(geometry.tables.values)
    build_seconds = time.perf_counter() - start
    report = geometry_report(pump, geometry, build_seconds)

    files: dict = {"profile_csv": None, "plots": []}
    profile = _profile_csv_bytes(geometry.setup.profile) if csv_path is not None else None

    def write_profile() -> None:
        if profile is not None:
            atomic_write_bytes(csv_path, profile)
            files["profile_csv"] = str(csv_path)

    if plot_dir is None:
        write_profile()
    else:
        from ..plots.geometry import geometry_figures

        def draw(stage):
            info(f"drawing the geometry figures into {plot_dir}")
            drawn = geometry_figures(geometry, stage, name=str(name))
            write_profile()  # once every figure is drawn, before they are moved in
            return drawn

        files["plots"] = staged_files(plot_dir, draw, prefix="gpjax-pump-plots")

    payload = {
        "source": str(args.pump),
        "overrides": list(args.overrides),
        **report,
        "files": files,
        "warnings": warnings,
    }
    emit(args, payload, lambda: _human(report, pump.description, warnings, files, loaded))
    return 0
