"""What every command shares: options, pump loading, output, errors.

Output rules: with ``--json`` a command prints exactly one JSON object on stdout and nothing
else (progress and warnings go to stderr); without it, a short human summary. Exit codes: 0 ok,
2 bad input (:class:`~gpjax_pump.pump.errors.PumpFileError`, :class:`UsageError`, argparse
errors), 1 anything else.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from .._cache import cache_dir, cache_disabled_by_env, enable_compilation_cache
from ..pump.errors import PumpFileError

__all__ = [
    "EXIT_OK",
    "EXIT_ERROR",
    "EXIT_USAGE",
    "UsageError",
    "parse_axis",
    "staged_files",
    "geometry_of",
    "programs_dir",
    "add_json_option",
    "add_set_option",
    "add_pump_argument",
    "load_pump_from_args",
    "emit",
    "info",
    "to_jsonable",
    "error_payload",
    "enable_compilation_cache",
    "cache_dir",
    "cache_disabled_by_env",
]

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2


class UsageError(ValueError):
    """A command-line value that makes no sense (exit code 2, one line, no traceback)."""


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


def staged_files(folder, draw: Callable[[Path], Iterable], prefix: str = "gpjax-pump") -> list:
    """Run ``draw(stage)``, which writes files into a hidden staging folder inside ``folder``
    and returns their paths, then move them into ``folder`` only once all are written: a
    failure half-way leaves none of them behind. Returns the final paths (as strings)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{prefix}.", dir=folder))
    try:
        made = list(draw(stage))
        final = []
        for path in made:
            target = folder / Path(path).name
            os.replace(path, target)
            final.append(str(target))
        return final
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def geometry_of(args: argparse.Namespace, pump):
    """The pump's built geometry: from the disk cache beside the compilation cache when that is
    on (a second run of the same pump skips the build, :mod:`gpjax_pump.geometry.store`), else
    built here."""
    folder = getattr(args, "cache_dir", None)
    if folder is None:
        from ..geometry.build import build_geometry

        return build_geometry(pump)
    from ..geometry.store import load_or_build

    geo, loaded = load_or_build(pump, Path(folder) / "geometry")
    if loaded and not getattr(args, "json", False):
        info("geometry tables loaded from the cache")
    return geo


def programs_dir(args: argparse.Namespace) -> Path | None:
    """Where exported solves are kept between runs (:mod:`gpjax_pump.exported`): beside the
    compilation cache, or None when that is off."""
    folder = getattr(args, "cache_dir", None)
    return None if folder is None else Path(folder) / "exported"


def add_json_option(parser: argparse.ArgumentParser) -> None:
    """``--json``: print exactly one JSON object on stdout instead of the human summary."""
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


def error_payload(exc: BaseException) -> dict:
    """The JSON object printed on stdout for a failed command under ``--json``."""
    if isinstance(exc, PumpFileError):
        problems = [
            {
                "key": p.key,
                "value": to_jsonable(p.value) if not isinstance(p.value, dict) else None,
                "allowed": p.allowed,
                "source": p.source,
                "message": p.line(),
            }
            for p in exc.problems
        ]
        return {"error": {"type": "PumpFileError", "message": str(exc), "problems": problems}}
    return {"error": {"type": type(exc).__name__, "message": str(exc)}}
