"""``gpjax-pump bearing``: steady equilibrium of one journal bearing (gpjax_pump.bearings).

One bearing, one steady load on a fixed bushing: the eccentricity ratio, attitude angle,
minimum film and friction torque for the short (Ocvirk) or long (Sommerfeld) solution with a
pi (Guembel) or 2pi (full) film. In the pump each gear runs in two bearings, each carrying half
of the gear's mean force; give this command the load of one bearing.
"""

from __future__ import annotations

import argparse
import math

from .. import units as u
from .common import UsageError, add_command, add_json_option, add_number_option, emit, table_lines

__all__ = ["register", "run", "bearing_report"]

HELP = "eccentricity, attitude, minimum film and friction of one journal bearing"
DESCRIPTION = (
    "Steady hydrodynamic journal bearing (fixed bushing, steady load): solve "
    "Booker's steady mobility equations (thesis §4, Eq. 184-191) for the eccentricity "
    "ratio and report the attitude angle, minimum film C(1-eps) and friction torque "
    "(thesis Eq. 134-138, with the torque's factor R restored). Exit code 2 for invalid "
    "option values. 'overloaded' is true when eps exceeds --eps-max (the load is not "
    "carried with a safe film); eps is reported as it is."
)

# The required numbers of one bearing: option, metavar, help.
_INPUTS = (
    ("--load-N", "W", "load on this bearing [N] (>= 0)"),
    ("--speed-rpm", "N", "journal speed [rev/min] (> 0)"),
    ("--viscosity-Pa-s", "MU", "dynamic viscosity of the oil [Pa s] (> 0)"),
    ("--diameter-mm", "D", "journal diameter [mm] (> 0)"),
    ("--length-mm", "L", "bearing length [mm] (> 0)"),
    ("--clearance-mm", "C", "radial clearance [mm] (> 0, below the journal radius)"),
)


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "bearing", run, HELP, DESCRIPTION)
    for flag, metavar, text in _INPUTS:
        add_number_option(parser, flag, text, metavar=metavar, required=True)
    parser.add_argument(
        "--model",
        choices=("short", "long"),
        default="short",
        help="short (Ocvirk, L/D < 1) or long (Sommerfeld) solution (default: short)",
    )
    parser.add_argument(
        "--film",
        choices=("pi", "2pi"),
        default="pi",
        help="pi (Guembel, ruptured film) or 2pi (full film) (default: pi)",
    )
    parser.add_argument(
        "--infinite-length",
        action="store_true",
        help="long model: drop Booker's finite-length factor Pi (Eq. 174), i.e. "
        "the infinitely long bearing",
    )
    add_number_option(
        parser,
        "--eps-max",
        "largest acceptable eccentricity ratio (default 0.995)",
        metavar="E",
        default=0.995,
    )
    add_json_option(parser)
    return parser


def _require(option: str, value, *, allow_zero: bool = False, unit: str = "") -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{option} = {value!r}: not a number") from None
    ok = math.isfinite(x) and (x >= 0.0 if allow_zero else x > 0.0)
    if not ok:
        allowed = "a finite number >= 0" if allow_zero else "a finite number > 0"
        raise UsageError(f"{option} = {x:g}: invalid; allowed: {allowed}{unit}")
    return x


def bearing_report(
    load_N,
    speed_rpm,
    viscosity_Pa_s,
    diameter_mm,
    length_mm,
    clearance_mm,
    model: str = "short",
    film: str = "pi",
    finite_length_correction: bool = True,
    eps_max: float = 0.995,
) -> dict:
    """The bearing command's result as a JSON-able dict (engineering units in the key names).

    Raises :class:`~gpjax_pump.cli.common.UsageError` naming the option for invalid values.
    """
    load = _require("--load-N", load_N, allow_zero=True, unit=" N")
    speed = _require("--speed-rpm", speed_rpm, unit=" rpm")
    mu = _require("--viscosity-Pa-s", viscosity_Pa_s, unit=" Pa s")
    d = _require("--diameter-mm", diameter_mm, unit=" mm")
    length = _require("--length-mm", length_mm, unit=" mm")
    c = _require("--clearance-mm", clearance_mm, unit=" mm")
    if c >= 0.5 * d:
        raise UsageError(
            f"--clearance-mm = {c:g}: invalid; allowed: below the journal radius {0.5 * d:g} mm"
        )
    e_max = _require("--eps-max", eps_max)
    if e_max > 1.0:
        raise UsageError(f"--eps-max = {e_max:g}: invalid; allowed: a number in (0, 1]")
    if model not in ("short", "long"):
        raise UsageError(f"--model = {model!r}: invalid; allowed: short, long")
    if film not in ("pi", "2pi"):
        raise UsageError(f"--film = {film!r}: invalid; allowed: pi, 2pi")

    from .. import bearings as jb

    bearing = jb.JournalBearing(
        diameter=d * u.MM,
        length=length * u.MM,
        clearance=c * u.MM,
        model=model,
        film=film,
        finite_length_correction=bool(finite_length_correction),
    )
    omega = speed * u.RPM
    sol = _solve(load, omega, mu, bearing, e_max)
    eps = float(sol.eccentricity_ratio)
    sommerfeld = float(jb.sommerfeld_number(load, omega, mu, bearing)) if load > 0 else None
    return {
        "load_N": load,
        "speed_rpm": speed,
        "viscosity_Pa_s": mu,
        "diameter_mm": d,
        "length_mm": length,
        "clearance_mm": c,
        "model": model,
        "film": film,
        "finite_length_correction": bool(finite_length_correction) and model == "long",
        "L_over_D": length / d,
        "eccentricity_ratio": eps,
        "attitude_deg": float(sol.attitude_angle) / u.DEG,
        "min_film_mm": float(sol.min_film) / u.MM,
        "friction_torque_Nm": float(sol.friction_torque),
        "petroff_torque_Nm": float(jb.petroff_torque(omega, mu, bearing)),
        "sommerfeld_number": sommerfeld,
        "eps_max": e_max,
        "overloaded": bool(int(sol.result) == jb.OVERLOADED),
    }


def _solve(load, omega, mu, bearing, eps_max):
    import jax.numpy as jnp

    from .. import bearings as jb

    return jb.solve(jnp.array([load, 0.0]), omega, mu, bearing, eps_max=eps_max)


def run(args: argparse.Namespace) -> int:
    report = bearing_report(
        args.load_N,
        args.speed_rpm,
        args.viscosity_Pa_s,
        args.diameter_mm,
        args.length_mm,
        args.clearance_mm,
        model=args.model,
        film=args.film,
        finite_length_correction=not args.infinite_length,
        eps_max=args.eps_max,
    )

    def human() -> str:
        v = report
        s = v["sommerfeld_number"]
        rows = [
            (
                "solution",
                f"{v['model']}, {v['film']} film"
                + (", finite-length factor" if v["finite_length_correction"] else ""),
            ),
            ("L/D", f"{v['L_over_D']:.4g}"),
            (
                "eccentricity ratio",
                f"{v['eccentricity_ratio']:.6g}"
                + ("  OVERLOADED (> eps_max)" if v["overloaded"] else ""),
            ),
            ("attitude angle", f"{v['attitude_deg']:.4g} deg"),
            ("minimum film", f"{v['min_film_mm'] * 1e3:.4g} um"),
            (
                "friction torque",
                f"{v['friction_torque_Nm']:.5g} N m (Petroff {v['petroff_torque_Nm']:.5g})",
            ),
            ("Sommerfeld number", "inf (no load)" if s is None else f"{s:.4g}"),
        ]
        head = (
            f"journal bearing: W = {v['load_N']:g} N, n = {v['speed_rpm']:g} rpm, "
            f"mu = {v['viscosity_Pa_s']:g} Pa s, D = {v['diameter_mm']:g} mm, "
            f"L = {v['length_mm']:g} mm, C = {v['clearance_mm']:g} mm"
        )
        return "\n".join([head] + table_lines(rows))

    emit(args, report, human)
    return 0
