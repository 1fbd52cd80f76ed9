"""``gpjax-pump pumps``: list the named reference pumps; ``pumps export NAME FILE`` copies one."""

from __future__ import annotations

import argparse
import tomllib

from ..pump import loader
from .common import UsageError, add_command, add_json_option, emit

HELP = "list the named reference pumps, or export one to edit"
DESCRIPTION = (
    "List the reference pumps shipped with gpjax_pump, or write one's file "
    "(comments included) to edit: 'gpjax-pump pumps export ref-8.2cc my-pump.toml'."
)


def register(subparsers) -> argparse.ArgumentParser:
    parser = add_command(subparsers, "pumps", run_list, HELP, DESCRIPTION)
    add_json_option(parser)
    actions = parser.add_subparsers(dest="pumps_action", metavar="ACTION")

    listing = actions.add_parser("list", help="list the named pumps (the default)")
    add_json_option(listing, inherited=True)
    listing.set_defaults(handler=run_list)

    export = add_command(
        actions,
        "export",
        run_export,
        help="write a named pump's TOML file to edit",
        description="Write the file of a named reference pump to FILE, comments included, "
        'with its name set to FILE\'s stem (my-pump.toml: name = "my-pump") so that the '
        "edited pump does not report itself as the reference. Refuses to overwrite an "
        "existing file unless --force; the file appears whole or not at all.",
    )
    export.add_argument("name", metavar="NAME", help="a named pump (see 'gpjax-pump pumps')")
    export.add_argument("file", metavar="FILE", help="where to write it (e.g. my-pump.toml)")
    export.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    add_json_option(export, inherited=True)
    return parser


def _describe(name: str) -> dict:
    path = loader.pump_path(name)
    meta = tomllib.loads(path.read_text(encoding="utf-8")).get("pump", {})
    return {"name": name, "description": meta.get("description", ""), "path": str(path)}


def run_list(args: argparse.Namespace) -> int:
    pumps = [_describe(name) for name in loader.list_pumps()]

    def human() -> str:
        width = max(len(p["name"]) for p in pumps)
        lines = [f"{p['name']:<{width}}  {p['description']}" for p in pumps]
        lines.append("")
        lines.append("Export one to edit: gpjax-pump pumps export NAME FILE.toml")
        return "\n".join(lines)

    emit(args, {"pumps": pumps}, human)
    return 0


def run_export(args: argparse.Namespace) -> int:
    try:
        path = loader.export_pump(args.name, args.file, overwrite=args.force)
    except FileExistsError:
        raise UsageError(f"{args.file} exists; refusing to overwrite it (use --force)") from None
    except OSError as e:
        raise UsageError(f"cannot write {args.file}: {e.strerror or e}") from None
    emit(
        args,
        {"name": args.name, "path": str(path), "written": True},
        f"wrote {path} (from {args.name}, named {path.stem}); load it with: "
        f"gpjax-pump check {path}",
    )
    return 0
