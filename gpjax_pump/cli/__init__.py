"""The ``gpjax-pump`` command line: thin over the library.

Commands are plug-ins: each lives in ``gpjax_pump/cli/<name>.py`` with a
``register(subparsers)`` that adds its parser and sets ``handler`` (a function of the parsed
arguments returning an exit code or None); :func:`.common.add_command` does both, from the
module's one-line ``HELP`` and its ``DESCRIPTION``. To add one, write the module and add its name to
:data:`COMMANDS`; a listed module that cannot be imported is an error, never skipped.

Exit codes: 0 ok, 2 bad input (every :class:`~gpjax_pump.edges.InputError`: pump file,
``--set``, bench file, option values, usage; and argparse's usage errors), 1 anything else, 130
interrupted (Ctrl-C), 143 terminated (SIGTERM, which unwinds like Ctrl-C so that no half-written
output is left). Bad input never prints a traceback; an unexpected error prints one line, and
the traceback with ``GPJAX_PUMP_DEBUG=1``. Whenever ``--json`` is among the arguments, a failure
also prints one JSON error object on stdout (:func:`.common.error_payload`), argparse's errors
included; the human message stays on stderr.
XLA's native log lines (its "Very slow compile?" banner among them) stay off the terminal unless
``GPJAX_PUMP_DEBUG=1``: see :func:`quiet_native_logs`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sys
import threading
import traceback
from collections.abc import Sequence

from .common import (
    EXIT_ERROR,
    EXIT_OK,
    EXIT_USAGE,
    InputError,
    UsageError,
    emit,
    enable_compilation_cache,
    error_payload,
    info,
)

__all__ = [
    "COMMANDS",
    "CommandParser",
    "Terminated",
    "UsageExit",
    "build_parser",
    "main",
    "quiet_native_logs",
    "wants_json",
]

# The command modules, in the order ``--help`` lists them. Extend this tuple to add one.
COMMANDS: tuple[str, ...] = (
    "pumps",
    "check",
    "oil",
    "bearing",
    "geometry",
    "simulate",
    "ripple",
    "sweep",
    "runin",
    "bench",
    "calibrate",
    "optimise",
)

_EPILOG = (
    "Pressures are gauge (bar) unless named _abs. Exit codes: 0 ok, 2 bad input, 1 other "
    "errors (GPJAX_PUMP_DEBUG=1 shows the traceback, and XLA's own log lines). The JAX "
    "compilation cache lives in $GPJAX_PUMP_CACHE_DIR (default $XDG_CACHE_HOME/gpjax_pump/jax "
    "or ~/.cache/gpjax_pump/jax); --no-cache or GPJAX_PUMP_NO_CACHE=1 turns it off."
)


def _import_command(name: str):
    try:
        module = importlib.import_module(f"{__name__}.{name}")
    except ImportError as e:
        raise ImportError(
            f"command module {__name__}.{name} listed in COMMANDS cannot be imported: {e}"
        ) from e
    if not callable(getattr(module, "register", None)):
        raise ImportError(f"command module {__name__}.{name} has no register(subparsers)")
    return module


def _subparsers_of(parser: argparse.ArgumentParser):
    for action in parser._actions:  # argparse has no public walk over sub-commands
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.values()


def _add_global_options_everywhere(parser: argparse.ArgumentParser) -> None:
    # Accept --no-cache after the command too; SUPPRESS keeps a sub-command's default from
    # overwriting a --no-cache given before it.
    for sub in _subparsers_of(parser):
        sub.add_argument(
            "--no-cache",
            action="store_true",
            default=argparse.SUPPRESS,
            help="do not use the persistent JAX compilation cache",
        )
        _add_global_options_everywhere(sub)


# A number, or a range start:stop[:step], or a comma list of those (the grid-axis syntax).
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_RANGE = rf"{_NUMBER}(?::{_NUMBER}){{0,2}}"
_NUMBERS = re.compile(rf"{_RANGE}(?:,{_RANGE})*")


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """The option strings, of every command, that take exactly one value."""
    found = {
        flag
        for action in parser._actions
        if action.option_strings and action.nargs is None
        for flag in action.option_strings
    }
    for sub in _subparsers_of(parser):
        found |= _value_options(sub)
    return found


def join_negative_values(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """``argv`` with ``--opt -10,20`` written as ``--opt=-10,20``.

    argparse takes a value starting with '-' for an option unless it is a plain negative
    number, so a list (``-10,20``), a range (``-20:40:10``) or an exponent (``-1e3``) after an
    option would be refused as "expected one argument". Only values that read as numbers are
    joined: whether a negative value is allowed is the range check's decision, with its own
    message.
    """
    flags = _value_options(parser)
    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        if token == "--":
            out.extend(argv[i:])
            break
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if (
            token in flags
            and nxt is not None
            and nxt.startswith("-")
            and _NUMBERS.fullmatch(nxt.strip())
        ):
            out.append(f"{token}={nxt}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


class UsageExit(SystemExit):
    """argparse's exit (code 2) after a usage error, carrying what it printed: ``message``
    and the command's ``usage`` line. A :class:`SystemExit`, so callers of ``parse_args``
    see argparse's own behaviour."""

    def __init__(self, code, message: str, usage: str):
        super().__init__(code)
        self.message = message
        self.usage = usage


class CommandParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors raise :class:`UsageExit`, so
    that :func:`main` can repeat them as JSON. Its sub-command parsers are of this class too
    (argparse makes them of the parent's class)."""

    def error(self, message):
        try:
            super().error(message)  # prints the usage and "prog: error: message" on stderr
        except SystemExit as exc:
            raise UsageExit(exc.code, message, self.format_usage().strip()) from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every command of :data:`COMMANDS` registered."""
    from .. import __version__

    parser = CommandParser(
        prog="gpjax-pump",
        description="Differentiable model of external spur-gear pumps: list and check pump "
        "files, oil properties, a journal bearing, the geometry tables, one operating point, "
        "a performance map, synthetic bench data and calibration against bench data.",
        epilog=_EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"gpjax-pump {__version__}")
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="do not use the persistent JAX compilation cache (also GPJAX_PUMP_NO_CACHE=1)",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        _import_command(name).register(subparsers)
    _add_global_options_everywhere(parser)
    return parser


def _debug() -> bool:
    return os.environ.get("GPJAX_PUMP_DEBUG", "").strip() not in ("", "0")


def quiet_native_logs() -> None:
    """Keep XLA's native log lines below FATAL off stderr, unless ``GPJAX_PUMP_DEBUG=1``.

    A cold run compiles the steady-state solve for minutes on purpose, and XLA's slow-compile
    alarm (``xla/service/slow_operation_alarm.cc``) logs a framed "Very slow compile?" banner
    at ERROR level after two minutes of it, which reads like a failure. ``TF_CPP_MIN_LOG_LEVEL``
    is read when jaxlib loads, which importing :mod:`gpjax_pump` has already done, so the level
    is set through JAX's ``jax_logging_level``, which lowers the native level at once (and
    JAX's Python loggers with it). It is process-wide and leaves the compiled programs and the
    cache keys alone; every problem of ours is reported by the command itself.
    """
    if _debug():
        return
    import jax

    jax.config.update("jax_logging_level", "CRITICAL")


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    first = text[0] if text else ""
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__


def wants_json(argv: Sequence[str]) -> bool:
    """Whether ``--json`` (or a prefix of it that argparse would accept) is among the arguments
    before ``--``: looked at in the raw arguments, so that it holds when they do not parse."""
    for token in argv:
        if token == "--":
            return False
        if len(token) >= 3 and token.startswith("--j") and "--json".startswith(token):
            return True
    return False


def _print_json_error(exc: BaseException, usage: str | None = None) -> None:
    emit(argparse.Namespace(json=True), error_payload(exc, usage=usage), "")


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that it unwinds like Ctrl-C: the ``finally``
    clauses that remove staging folders and temporary files run."""


def _raise_terminated(signum, frame):
    raise Terminated()


def _catch_sigterm():
    """Install :func:`_raise_terminated` for SIGTERM; returns how to undo it."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None  # only the main thread may set handlers
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    return lambda: signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    try:
        parser = build_parser()
    except Exception as exc:  # a broken command module: say which, in one line
        if _debug():
            traceback.print_exc()
        info(f"error: {_one_line(exc)}")
        return EXIT_ERROR
    raw = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser.parse_args(join_negative_values(parser, raw))
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
        if isinstance(exc, UsageExit) and wants_json(raw):
            _print_json_error(UsageError(exc.message), exc.usage)
        code = exc.code
        return code if isinstance(code, int) else (EXIT_OK if code is None else EXIT_USAGE)

    handler = getattr(args, "handler", None)
    if handler is None:
        parser.print_usage(sys.stderr)
        info(f"error: command {args.command!r} registered no handler")
        return EXIT_ERROR
    # The folder (or None) also holds the built geometry of a pump (cli.common.load_geometry).
    args.cache_dir = None if getattr(args, "no_cache", False) else enable_compilation_cache()
    quiet_native_logs()
    # A command given --json its parser does not know has failed in parse_args above.
    as_json = bool(getattr(args, "json", False))
    restore = _catch_sigterm()
    try:
        code = handler(args)
    except UsageExit as exc:  # a handler's check of option combinations, as argparse's own
        if as_json:
            _print_json_error(UsageError(exc.message), exc.usage)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    except InputError as exc:
        if as_json:
            _print_json_error(exc)
        for line in str(exc).splitlines():
            info(f"error: {line}")
        return EXIT_USAGE
    except (KeyboardInterrupt, Terminated) as exc:
        word = "terminated" if isinstance(exc, Terminated) else "interrupted"
        if as_json:
            emit(args, {"error": {"type": type(exc).__name__, "message": word}}, "")
        info(word)
        return 143 if isinstance(exc, Terminated) else 130
    except Exception as exc:
        if as_json:
            _print_json_error(exc)
        if _debug():
            traceback.print_exc()
        hint = "" if _debug() else " (GPJAX_PUMP_DEBUG=1 shows the traceback)"
        info(f"error: {_one_line(exc)}{hint}")
        return EXIT_ERROR
    finally:
        restore()
    return EXIT_OK if code is None else int(code)
