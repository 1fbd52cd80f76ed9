"""What every command shares: options, pump loading, output, errors.

Output rules: with ``--json`` a command prints exactly one JSON object on stdout and nothing
else (progress and warnings go to stderr); without it, a short human summary. A command that
fails under ``--json`` prints one error object instead (:func:`error_payload`), whatever failed:
a usage error of argparse, an :class:`~gpjax_pump.edges.InputError`, an interrupt or anything
else. Exit codes: 0 ok, 2 bad input (every :class:`~gpjax_pump.edges.InputError`: pump and bench
files, option values, usage; and argparse errors), 1 anything else.

A command module builds its parser from the helpers here (:func:`add_command`,
:func:`add_pump_argument`, :func:`add_json_option`, :func:`add_number_option`,
:func:`add_grid_options`, :func:`add_suction_option`, :func:`add_plot_option`), so an option
shared by several commands is defined once, with one spelling, default and help text.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from .. import enable_compilation_cache
from ..edges import (
    InputError,
    UsageError,
    atomic_write_text,
    check_output_dir,
    check_output_file,
    staged_files,
)
from ..edges.files import check_replaceable_dir, replace_folder
from ..pump.errors import PumpFileError

__all__ = [
    "EXIT_OK",
    "EXIT_ERROR",
    "EXIT_USAGE",
    "GRID_AXES",
    "MAX_GRID_POINTS",
    "InputError",
    "UsageError",
    "add_command",
    "add_grid_options",
    "add_json_option",
    "add_number_option",
    "add_plot_option",
    "add_pump_argument",
    "add_set_option",
    "add_suction_option",
    "check_grid_size",
    "check_output_dir",
    "check_output_file",
    "check_replaceable_dir",
    "emit",
    "enable_compilation_cache",
    "error_payload",
    "geometry_of",
    "grid_of",
    "info",
    "load_geometry",
    "load_pump_for_summary",
    "load_pump_from_args",
    "optional_output_dir",
    "parse_axis",
    "programs_dir",
    "replace_folder",
    "staged_files",
    "table_lines",
    "to_jsonable",
    "write_json",
]

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2


# More points than this on one axis is almost surely a typo in the step.
MAX_AXIS_POINTS = 10_000


def parse_axis(option: str, text: str) -> list[float]:
    """Values of a grid axis: comma-separated items, each a number or a range
    ``start:stop:step`` (``1000:3500:500``, ``30,60``, ``50:250:50,300``).

    A range includes ``stop`` when it lies on the grid (within a millionth of a step), and its
    values are rounded to 12 significant digits so that ``0.1:0.3:0.1`` gives the decimals
    typed. Raises :class:`UsageError` naming the option for an empty item, a non-number, a
    range that is not ``start:stop:step`` with step > 0 and stop >= start, a repeated value,
    or more than ``MAX_AXIS_POINTS`` values.
    """
    allowed = "allowed: numbers a,b,c and/or ranges start:stop:step (step > 0, stop >= start)"

    def number(part: str, what: str) -> float:
        try:
            x = float(part)
        except ValueError:
            raise UsageError(
                f"{option} {text!r}: {what} {part!r} is not a number; {allowed}"
            ) from None
        if not math.isfinite(x):
            raise UsageError(f"{option} {text!r}: {what} {part!r} is not finite; {allowed}")
        return x

    out: list[float] = []
    for item in str(text).split(","):
        item = item.strip()
        if not item:
            raise UsageError(f"{option} {text!r}: an empty item; {allowed}")
        parts = item.split(":")
        if len(parts) == 1:
            out.append(number(item, "value"))
        elif len(parts) != 3:
            raise UsageError(f"{option} {text!r}: {item!r} is not start:stop:step; {allowed}")
        else:
            names = ("start", "stop", "step")
            start, stop, step = (number(q.strip(), w) for q, w in zip(parts, names, strict=True))
            if step <= 0.0:
                raise UsageError(f"{option} {text!r}: step {step:g} must be > 0; {allowed}")
            if stop < start:
                raise UsageError(f"{option} {text!r}: stop {stop:g} is below start {start:g}")
            count = math.floor((stop - start) / step + 1e-6) + 1
            if count > MAX_AXIS_POINTS:
                raise UsageError(
                    f"{option} {text!r}: {count} values; allowed: at most {MAX_AXIS_POINTS}"
                )
            # start + k step (multiplied, not accumulated), rounded to the decimals typed
            out.extend(float(f"{start + k * step:.12g}") for k in range(count))
        if len(out) > MAX_AXIS_POINTS:
            raise UsageError(f"{option}: over {MAX_AXIS_POINTS} values")
    if len(set(out)) != len(out):
        raise UsageError(f"{option} {text!r}: a value appears twice")
    return out


def load_geometry(args: argparse.Namespace, pump) -> tuple:
    """The pump's built geometry and whether it was loaded: from the disk cache beside the
    compilation cache when that is on (a second run of the same pump skips the build,
    :mod:`gpjax_pump.geometry.store`), else built here. Returns ``(geometry, loaded)``."""
    folder = getattr(args, "cache_dir", None)
    if folder is None:
        from ..geometry.build import build_geometry

        return build_geometry(pump), False
    from ..geometry.store import load_or_build

    geo, loaded = load_or_build(pump, Path(folder) / "geometry")
    if loaded and not getattr(args, "json", False):
        info("geometry tables loaded from the cache")
    return geo, loaded


def geometry_of(args: argparse.Namespace, pump):
    """The pump's built geometry, loaded or built as :func:`load_geometry` says."""
    return load_geometry(args, pump)[0]


def programs_dir(args: argparse.Namespace) -> Path | None:
    """Where exported solves are kept between runs (:mod:`gpjax_pump.exported`): beside the
    compilation cache, or None when that is off."""
    folder = getattr(args, "cache_dir", None)
    return None if folder is None else Path(folder) / "exported"


# --- parsers and options ----------------------------------------------------------------------


def add_command(
    subparsers, name: str, handler: Callable | None, help: str, description: str
) -> argparse.ArgumentParser:
    """A command's parser under ``subparsers``, with its one-line ``help`` (in the list of
    commands), its ``description`` (atop its own ``--help``) and its ``handler`` (None: the
    command only groups sub-commands, each with its own)."""
    parser = subparsers.add_parser(name, help=help, description=description)
    if handler is not None:
        parser.set_defaults(handler=handler)
    return parser


def add_json_option(parser: argparse.ArgumentParser, *, inherited: bool = False) -> None:
    """``--json``: print exactly one JSON object on stdout instead of the human summary.

    ``inherited``: on a sub-command of a command that has ``--json`` too; its default is then
    left out, so ``--json`` before the sub-command still counts.
    """
    if inherited:
        parser.add_argument(
            "--json",
            action="store_true",
            default=argparse.SUPPRESS,
            help="print exactly one JSON object on stdout",
        )
    else:
        parser.add_argument(
            "--json",
            action="store_true",
            help="print exactly one JSON object on stdout (messages go to stderr)",
        )


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable): override a pump-file key before validation."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a pump-file key, e.g. --set gears.width_mm=15 (TOML value syntax; "
        "repeatable; applied before validation)",
    )


def add_pump_argument(parser: argparse.ArgumentParser) -> None:
    """The positional pump (a reference pump name or a TOML file) and ``--set``."""
    parser.add_argument(
        "pump",
        metavar="PUMP",
        help="a named reference pump (see 'gpjax-pump pumps') or a pump TOML file",
    )
    add_set_option(parser)


def add_number_option(
    parser: argparse.ArgumentParser,
    flag: str,
    help: str,
    *,
    metavar: str | None = None,
    default: float | None = None,
    required: bool = False,
) -> None:
    """A float option ``flag`` (its value checked by the command, which names the flag)."""
    parser.add_argument(
        flag, type=float, required=required, default=default, metavar=metavar, help=help
    )


def add_suction_option(parser: argparse.ArgumentParser) -> None:
    """``--suction-bar``: the suction pressure, gauge, default 0."""
    add_number_option(
        parser, "--suction-bar", "suction pressure [bar gauge] (default 0)", default=0.0
    )


# The axes of a grid of operating points: option, what it holds, an example.
GRID_AXES: tuple[tuple[str, str, str], ...] = (
    ("--speeds-rpm", "shaft speeds [rpm]", "1000:3500:500"),
    ("--pressures-bar", "delivery pressures [bar gauge]", "50:250:50"),
    ("--temperatures-c", "oil temperatures [degC]", "30,60"),
)


def add_grid_options(
    parser: argparse.ArgumentParser, *, metavar: str = "AXIS", examples: bool = True
) -> None:
    """The three required axes of :data:`GRID_AXES` (values as :func:`parse_axis` reads them),
    their help with an example unless ``examples`` is false."""
    for flag, what, example in GRID_AXES:
        text = f"{what}, e.g. {example}" if examples else what
        parser.add_argument(flag, required=True, metavar=metavar, help=text)


def grid_of(args: argparse.Namespace) -> tuple[list[float], list[float], list[float]]:
    """The speeds, pressures and temperatures of :func:`add_grid_options`' options, parsed."""
    speeds, pressures, temps = (
        parse_axis(flag, getattr(args, flag[2:].replace("-", "_"))) for flag, _, _ in GRID_AXES
    )
    return speeds, pressures, temps


# The most points a grid may have unless the command is told otherwise. At the measured
# 0.2 s a point on two CPU cores this is over half an hour of solving; a larger grid is almost
# always a step typed too small, and 100,000 points or more would hold its rows in memory
# for hours before writing anything.
MAX_GRID_POINTS = 10_000


def check_grid_size(axes: Sequence[Sequence[float]], *, allow_flag: str, allowed: bool) -> int:
    """The number of points of the grid of ``axes`` (one per option of :data:`GRID_AXES`), or
    :class:`UsageError` when it is over :data:`MAX_GRID_POINTS` and ``allowed`` is false,
    naming the three options, their counts, the total, the limit and ``allow_flag``. Made
    before any grid is built, so a huge one costs nothing."""
    counts = [len(a) for a in axes]
    total = math.prod(counts)
    if total > MAX_GRID_POINTS and not allowed:
        parts = " x ".join(
            f"{flag} ({n:,} value{'' if n == 1 else 's'})"
            for (flag, _, _), n in zip(GRID_AXES, counts, strict=True)
        )
        raise UsageError(
            f"the grid {parts} has {total:,} points; allowed: at most {MAX_GRID_POINTS:,} "
            f"points (a coarser step, or {allow_flag} to run it anyway)"
        )
    return total


def add_plot_option(parser: argparse.ArgumentParser, help: str) -> None:
    """``--plot DIR``: draw the command's figures into DIR (see :func:`optional_output_dir`)."""
    parser.add_argument("--plot", metavar="DIR", default=None, help=help)


def optional_output_dir(option: str, value: str | None) -> Path | None:
    """The folder an output option names, checked before any work
    (:func:`~gpjax_pump.edges.check_output_dir`), or None when the option was not given."""
    return check_output_dir(option, value)[0] if value else None


# --- loading the pump ---------------------------------------------------------------------------


def load_pump_from_args(args: argparse.Namespace, *, echo_warnings: bool = True):
    """Load ``args.pump`` with ``args.overrides``; print consistency warnings to stderr.

    Returns ``(pump, warnings)``; raises :class:`PumpFileError` for bad input. A command that
    shows the warnings in its own human output passes ``echo_warnings=False`` for that case.
    """
    from ..pump.loader import load_pump_with_warnings

    pump, warnings = load_pump_with_warnings(args.pump, list(getattr(args, "overrides", []) or []))
    if echo_warnings:
        for text in warnings:
            info(f"warning: {text}")
    return pump, warnings


def load_pump_for_summary(args: argparse.Namespace):
    """:func:`load_pump_from_args` for a command whose human summary lists the warnings itself:
    they go to stderr only under ``--json``."""
    return load_pump_from_args(args, echo_warnings=bool(getattr(args, "json", False)))


# --- output -------------------------------------------------------------------------------------


def table_lines(rows: Sequence[tuple[str, str]], indent: str = "  ") -> list[str]:
    """``rows`` of (label, value) as lines, the values aligned in one column."""
    width = max(len(label) for label, _ in rows)
    return [f"{indent}{label:<{width}}  {value}" for label, value in rows]


def info(message: str) -> None:
    """A message for the person at the terminal: always on stderr."""
    print(message, file=sys.stderr, flush=True)


def to_jsonable(value):
    """Plain JSON types from numbers, arrays, tuples and mappings (NaN and inf become null)."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, str | bool) or value is None:
        return value
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy / jax arrays and scalars
        return to_jsonable(value.tolist())
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return str(value)


def emit(args: argparse.Namespace, payload: Mapping, human: str | Callable[[], str]) -> None:
    """Print ``payload`` as one JSON object (``--json``) or the human text."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(to_jsonable(payload), allow_nan=False) + "\n")
    else:
        text = human() if callable(human) else human
        sys.stdout.write(text.rstrip("\n") + "\n")
    sys.stdout.flush()


def csv_text(rows: Sequence[Mapping]) -> str:
    """Rows of one shape as CSV text: a header from the first row's keys, floats to 9 digits."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def write_json(path, payload: Mapping, *, indent: int | None = 2) -> Path:
    """Write ``payload`` (through :func:`to_jsonable`) as a JSON file, whole or not at all
    (:func:`~gpjax_pump.edges.atomic_write_text`). Returns the path."""
    text = json.dumps(to_jsonable(payload), indent=indent, allow_nan=False) + "\n"
    return atomic_write_text(path, text)


def _problem(p: InputError) -> dict:
    """One problem of an input error as JSON: its one-line text and where it was found."""
    if isinstance(p, PumpFileError):
        return {
            "key": p.key,
            "value": to_jsonable(p.value) if not isinstance(p.value, dict) else None,
            "allowed": p.allowed,
            "source": p.source,
            # one_line(), not line(): a bore-profile problem's ``line`` is its file's line number.
            "message": p.one_line(),
        }
    where = {}
    for field in ("path", "row", "column"):  # a bench file's location, where there is one
        if hasattr(p, field):
            value = getattr(p, field)
            where[field] = None if value is None else to_jsonable(value)
    line = getattr(p, "line", None)
    if isinstance(line, int):
        where["line"] = line
    return {**where, "message": p.one_line()}


def error_payload(exc: BaseException, *, usage: str | None = None) -> dict:
    """The one JSON object printed on stdout for a failed command under ``--json``:
    ``{"error": {"type", "message", "problems"?, "more"?, "usage"?}}``.

    ``type`` is the error's class (``UsageError`` for argparse's usage errors too) and
    ``message`` its text, one line a problem as on stderr. Every
    :class:`~gpjax_pump.edges.InputError` also lists ``problems``, each with its ``message``
    and its location (a pump file's ``key``, ``value``, ``allowed``, ``source``; a bench file's
    ``path``, ``row``, ``column``, ``line``), and ``more``, the problems found but not listed,
    when there are any. ``usage`` is the command's usage line, for an argparse error."""
    error: dict = {"type": type(exc).__name__, "message": str(exc)}
    if isinstance(exc, InputError):
        error["problems"] = [_problem(p) for p in exc.problems]
        if exc.more:
            error["more"] = exc.more
    if usage:
        error["usage"] = usage
    return {"error": error}
