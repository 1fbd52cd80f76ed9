"""Load, check, export and write pump files.

A pump file is TOML whose dotted keys are the contract in :mod:`gpjax_pump.pump.schema`. Loading
goes: read -> flatten to dotted keys -> apply ``--set`` overrides -> check every key against its
:class:`~gpjax_pump.pump.schema.FieldSpec` (unknown keys, types, NaN, ranges, choices, missing
keys) -> :func:`~gpjax_pump.pump.model.build_pump` -> physical consistency
(:func:`gpjax_pump.pump.validation.validate`). Any problem raises
:class:`~gpjax_pump.pump.errors.PumpFileError` before anything is computed; the schema stage
reports all of its problems at once, one line per key.
"""

from __future__ import annotations

import importlib.resources
import math
import os
import sys
import tomllib
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path

import tomli_w

from ..edges import atomic_write_text, did_you_mean, suggest
from . import schema
from .bore import BoreProfile, read_bore_profile, write_bore_profile
from .errors import PumpFileError, format_value, problem
from .model import Pump, build_pump, to_values, with_bore_profile
from .validation import tip_radius_of, validate, wall_arc

__all__ = [
    "PumpFileError",
    "PumpFileWarning",
    "load_pump",
    "load_pump_with_warnings",
    "check_values",
    "parse_override",
    "list_pumps",
    "pump_path",
    "export_pump",
    "dump_pump",
    "pump_to_toml",
]

_LIBRARY_PACKAGE = "gpjax_pump.pump"
_LIBRARY_DIR = "library"


class PumpFileWarning(UserWarning):
    """A pump that loads but has a questionable choice (e.g. a bearing model outside its L/D)."""


# Every table path a file may open: "gears", "leakage", "leakage.radial", ...
_TABLES: frozenset[str] = frozenset(
    ".".join(spec.key.split(".")[:i])
    for spec in schema.FIELDS
    for i in range(1, spec.key.count(".") + 1)
)


# --- named reference pumps ------------------------------------------------------------------


def _library():
    return importlib.resources.files(_LIBRARY_PACKAGE).joinpath(_LIBRARY_DIR)


def list_pumps() -> list[str]:
    """Names of the reference pumps shipped with the package (``"ref-16cc"``, ``"ref-8.2cc"``)."""
    names = [
        entry.name[: -len(".toml")]
        for entry in _library().iterdir()
        if entry.is_file() and entry.name.endswith(".toml")
    ]
    return sorted(names)


def _unknown_pump(name: str) -> PumpFileError:
    names = list_pumps()
    reason = f"no named pump {name!r} and no such file" + did_you_mean(name, names, cutoff=0.5)
    return PumpFileError(
        reason + "; allowed: one of " + ", ".join(names) + " or a path to a .toml file",
        key=None,
        value=name,
        allowed="one of " + ", ".join(names) + " or a path to a TOML file",
        source=name,
    )


def pump_path(name: str) -> Path:
    """Path of the shipped file of a named reference pump; :class:`PumpFileError` if unknown."""
    if name not in list_pumps():
        raise _unknown_pump(name)
    entry = _library().joinpath(f"{name}.toml")
    # Installed as a directory (editable or wheel), a Traversable is a real path.
    return Path(os.fspath(entry))


def _read_named(name: str) -> str:
    return _library().joinpath(f"{name}.toml").read_text(encoding="utf-8")


# --- reading and flattening -----------------------------------------------------------------


def _read_source(source: str | os.PathLike) -> tuple[str, str]:
    """The TOML text of ``source`` and a label for messages (pump name or file path)."""
    if isinstance(source, str) and source in list_pumps():
        return _read_named(source), source
    path = Path(source)
    label = os.fspath(source)
    try:
        # is_file() raises rather than answers for some bad names (ENAMETOOLONG).
        is_file, exists = path.is_file(), path.exists()
    except (OSError, ValueError) as e:
        reason = getattr(e, "strerror", None) or str(e)
        raise PumpFileError(
            f"not a usable file name ({reason}); allowed: a pump name or a TOML file",
            value=label,
            source=label,
        ) from None
    if is_file:
        try:
            # A byte-order mark (as Windows editors write) is not TOML; the bench loader also
            # ignores one.
            return path.read_text(encoding="utf-8-sig"), label
        except UnicodeDecodeError as e:
            raise PumpFileError(f"not a UTF-8 text file ({e.reason})", source=label) from None
        except OSError as e:
            raise PumpFileError(f"cannot read the file ({e.strerror})", source=label) from None
    if exists:
        raise PumpFileError("not a file; allowed: a pump name or a TOML file", source=label)
    looks_like_name = isinstance(source, str) and os.sep not in source and "/" not in source
    if looks_like_name and not source.endswith(".toml"):
        raise _unknown_pump(source)
    raise PumpFileError(
        "no such file; allowed: one of " + ", ".join(list_pumps()) + " or an existing TOML file",
        value=label,
        source=label,
    )


# No pump-file value nests more than a few levels; a deeper one is refused before the
# recursive parser, flattening or message formatting can exhaust Python's stack.
MAX_NESTING = 32


def _nesting_depth(value: object) -> int:
    depth, level = 0, [value]
    while level:
        depth += 1
        nxt: list = []
        for v in level:
            if isinstance(v, dict):
                nxt.extend(v.values())
            elif isinstance(v, list):
                nxt.extend(v)
        level = nxt
    return depth - 1


def _loads(text: str) -> dict:
    """``tomllib.loads``, with input nested too deeply for it, or an integer too long for it,
    raised as a decode error."""
    try:
        table = tomllib.loads(text)
    except RecursionError:
        table = None
    except tomllib.TOMLDecodeError:
        raise
    except ValueError:
        # tomllib reads an integer with int(), which refuses one of more digits than this.
        raise tomllib.TOMLDecodeError(
            f"an integer of more than {sys.get_int_max_str_digits()} digits"
        ) from None
    if table is None or _nesting_depth(table) > MAX_NESTING:
        raise tomllib.TOMLDecodeError(
            f"arrays or tables nested more than {MAX_NESTING} levels deep"
        )
    return table


def _parse_toml(text: str, label: str | None) -> dict:
    try:
        return _loads(text)
    except tomllib.TOMLDecodeError as e:
        raise PumpFileError(f"not valid TOML: {e}", source=label) from None


# The leaf cutoff finds a key in the wrong section ("gears.tip_clearance_mm").
_HINT = {"cutoff": 0.6, "leaf_cutoff": 0.75}


def _suggest(name: str, candidates: Iterable[str]) -> str | None:
    hits = suggest(name, candidates, **_HINT)
    return hits[0] if hits else None


def _unknown_key(key: str, value: object) -> PumpFileError:
    reason = f"{key} = {format_value(value)}: unknown key"
    reason += did_you_mean(key, schema.FIELDS_BY_KEY, quote=False, **_HINT)
    section = key.rsplit(".", 1)[0] if "." in key else None
    if section in _TABLES:
        keys = [
            s.key.rsplit(".", 1)[-1] for s in schema.FIELDS if s.key.rsplit(".", 1)[0] == section
        ]
        allowed = f"the keys of [{section}]: " + ", ".join(keys)
    else:
        allowed = "a key of the pump-file schema (see the README)"
    return PumpFileError(f"{reason}; allowed: {allowed}", key=key, value=value, allowed=allowed)


def _unknown_section(name: str, table: dict) -> PumpFileError:
    hint = _suggest(name, _TABLES)
    inner = ", ".join(list(table)[:4]) + (", ..." if len(table) > 4 else "")
    reason = f"[{name}]: unknown section (holding {inner})"
    if hint:
        reason += f"; did you mean [{hint}]?"
    top = sorted({t.split(".")[0] for t in _TABLES})
    allowed = "the sections " + ", ".join(top)
    return PumpFileError(f"{reason}; allowed: {allowed}", key=name, value=table, allowed=allowed)


def _flatten(
    table: Mapping, prefix: str, out: dict[str, object], problems: list[PumpFileError]
) -> None:
    for name, value in table.items():
        key = f"{prefix}{name}"
        if isinstance(value, dict):
            if key in schema.FIELDS_BY_KEY:
                spec = schema.FIELDS_BY_KEY[key]
                problems.append(
                    problem(key, value, "a table where a value is expected", spec.allowed())
                )
            elif key in _TABLES:
                _flatten(value, key + ".", out, problems)
            else:
                problems.append(_unknown_section(key, value))
        elif key in schema.FIELDS_BY_KEY:
            out[key] = value
        elif key in _TABLES:
            problems.append(
                problem(key, value, "a value where a section is expected", f"a [{key}] table")
            )
        else:
            problems.append(_unknown_key(key, value))


def flatten(table: Mapping) -> tuple[dict[str, object], list[PumpFileError]]:
    """Dotted keys of a parsed TOML table, and the problems of unknown keys and sections."""
    out: dict[str, object] = {}
    problems: list[PumpFileError] = []
    _flatten(table, "", out, problems)
    return out, problems


# --- overrides ------------------------------------------------------------------------------


def parse_override(text: str) -> tuple[str, object]:
    """Parse one ``"dotted.key=value"`` override, the value in TOML syntax.

    Numbers, ``true``/``false`` and quoted strings are read as TOML; for keys that hold strings
    any unquoted text is taken as the string itself (``--set bearings.model=long``). Raises
    :class:`PumpFileError` for text without ``=`` or a value that is not TOML.
    """
    if "=" not in text:
        raise PumpFileError(
            f"{text!r}: an override needs a value; allowed: dotted.key=value, "
            "e.g. gears.width_mm=15",
            key=text.strip() or None,
            value=text,
            allowed="dotted.key=value",
        )
    key, raw = (part.strip() for part in text.split("=", 1))
    spec = schema.FIELDS_BY_KEY.get(key)
    if spec is None:
        raise _unknown_key(key, raw)
    try:
        parsed = _loads(f"v = {raw}")
        if set(parsed) != {"v"}:
            raise tomllib.TOMLDecodeError("more than one value")
        value = parsed["v"]
    except tomllib.TOMLDecodeError:
        if spec.kind == "str":
            return key, raw
        raise problem(
            key,
            raw,
            "not a TOML value (write numbers as 15 or 1.5e-3, booleans as true/false, "
            'strings in quotes "...")',
            spec.allowed(),
        ) from None
    if spec.kind == "str" and not isinstance(value, str):
        # A bare word that TOML happens to read as a number or boolean is still the string.
        return key, raw
    return key, value


def _overrides_dict(overrides: list[str] | Mapping | None) -> dict[str, object]:
    if overrides is None:
        return {}
    if isinstance(overrides, Mapping):
        out, problems = {}, []
        for key, value in overrides.items():
            if key not in schema.FIELDS_BY_KEY:
                problems.append(_unknown_key(str(key), value))
            else:
                out[key] = value
        if problems:
            raise PumpFileError.collect(problems, source="--set")
        return out
    if isinstance(overrides, str):
        overrides = [overrides]
    out, problems = {}, []
    for text in overrides:
        try:
            key, value = parse_override(text)
        except PumpFileError as e:
            problems.append(e)
            continue
        out[key] = value
    if problems:
        raise PumpFileError.collect(problems, source="--set")
    return out


# --- schema checks --------------------------------------------------------------------------


def _check_one(spec: schema.FieldSpec, value: object) -> tuple[object, PumpFileError | None]:
    """The value normalised to its kind, or the problem with it."""
    key, allowed = spec.key, spec.allowed()

    def bad(reason):
        return value, problem(key, value, reason, allowed)

    if spec.kind == "float":
        if isinstance(value, bool):
            return bad("a boolean where a number is expected")
        if not isinstance(value, int | float):
            return bad(f"a {_type_name(value)} where a number is expected")
        try:
            finite = math.isfinite(value)
        except OverflowError:
            # TOML integers have no size limit; one beyond the largest float is finite, but no
            # range reaches it.
            return bad("out of range")
        if not finite:
            return bad("not a finite number")
        value = float(value)
    elif spec.kind == "int":
        if isinstance(value, bool):
            return bad("a boolean where an integer is expected")
        if isinstance(value, float):
            return bad("a float where an integer is expected (write it without a decimal point)")
        if not isinstance(value, int):
            return bad(f"a {_type_name(value)} where an integer is expected")
    elif spec.kind == "str":
        if not isinstance(value, str):
            return bad(f"a {_type_name(value)} where a string is expected")
    elif spec.kind == "bool":
        if not isinstance(value, bool):
            return bad(f"a {_type_name(value)} where true or false is expected")
    else:  # pragma: no cover - the schema only has these kinds
        raise AssertionError(f"unknown kind {spec.kind!r} of {key}")

    if spec.choices is not None:
        if value not in spec.choices or type(value) is not type(spec.choices[0]):
            return bad("not one of the choices")
    elif spec.kind in ("float", "int") and not spec.in_range(value):
        return bad("out of range")
    return value, None


def _type_name(value: object) -> str:
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "list"
    if isinstance(value, dict):
        return "table"
    if isinstance(value, float):
        return "float"
    if isinstance(value, int):
        return "integer"
    return type(value).__name__


def check_values(values: Mapping[str, object]) -> dict[str, object]:
    """Check dotted-key values (file units) against the schema; return them normalised.

    Every key must be known, of its kind, finite, in range and among its choices; required keys
    (no default) must be present. Raises :class:`PumpFileError` listing every problem.
    """
    out: dict[str, object] = {}
    problems: list[PumpFileError] = []
    for key, value in values.items():
        spec = schema.FIELDS_BY_KEY.get(key)
        if spec is None:
            problems.append(_unknown_key(key, value))
            continue
        value, err = _check_one(spec, value)
        if err is not None:
            problems.append(err)
        else:
            out[key] = value
    for spec in schema.FIELDS:
        if spec.key not in values and spec.default is None:
            problems.append(
                PumpFileError(
                    f"{spec.key} is missing ({spec.doc}); allowed: {spec.allowed()}",
                    key=spec.key,
                    value=None,
                    allowed=spec.allowed(),
                )
            )
    if problems:
        raise PumpFileError.collect(problems)
    return out


# --- loading --------------------------------------------------------------------------------


def load_pump_with_warnings(
    source: str | os.PathLike, overrides: list[str] | Mapping | None = None
) -> tuple[Pump, list[str]]:
    """Like :func:`load_pump`, but return the consistency warnings instead of emitting them."""
    text, label = _read_source(source)
    try:
        table = _parse_toml(text, label)
        values, problems = flatten(table)
        changed = _overrides_dict(overrides)
        values.update(changed)
        try:
            checked = check_values(values)
        except PumpFileError as e:
            problems.extend(e.problems)
        if problems:
            raise PumpFileError.collect(problems)
        pump = build_pump(checked)
        found = validate(pump, changed=set(changed))
        name = checked.get(_PROFILE_KEY, "")
        if name:
            pump = with_bore_profile(pump, _read_profile(pump, _base_dir(source), name), name)
            found = validate(pump, changed=set(changed))
    except PumpFileError as e:
        raise e.with_source(label) from None
    return pump, found


_PROFILE_KEY = "housing.bore_profile_file"


def _base_dir(source: str | os.PathLike) -> Path:
    """The folder a pump file's relative file names start from."""
    if isinstance(source, str) and source in list_pumps():
        return pump_path(source).parent
    return Path(source).parent


def _read_profile(pump: Pump, base: Path, name: str) -> BoreProfile:
    path = Path(name)
    return read_bore_profile(
        path if path.is_absolute() else base / path,
        arc=wall_arc(pump),
        tip_radius=tip_radius_of(pump),
    )


def load_pump(source: str | os.PathLike, overrides: list[str] | Mapping | None = None) -> Pump:
    """Load a pump from a named reference pump or a TOML file, validated.

    Args:
        source: a reference pump name (see :func:`list_pumps`) or a path to a pump file.
        overrides: ``"dotted.key=value"`` strings (the CLI's ``--set``, TOML value syntax) or a
            mapping of dotted keys to values in file units; applied before validation.

    Returns:
        The :class:`~gpjax_pump.pump.model.Pump`, in SI. Questionable but consistent choices
        are emitted as :class:`PumpFileWarning`.

    Raises:
        PumpFileError: the file cannot be read or parsed, a key is unknown, of the wrong type,
            out of range or missing, or the pump is physically inconsistent. Every line of the
            message names its key.
    """
    pump, found = load_pump_with_warnings(source, overrides)
    for text in found:
        warnings.warn(text, PumpFileWarning, stacklevel=2)
    return pump


# --- writing --------------------------------------------------------------------------------


def export_pump(name: str, path: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Copy a named reference pump's file, comments included, to ``path`` for editing.

    The copy's ``pump.name`` is the file's stem (``my-pump.toml`` -> ``"my-pump"``), so that
    an edited copy does not report itself as the reference; every other line is kept as it is.
    Raises :class:`PumpFileError` for an unknown name and :class:`FileExistsError` when
    ``path`` exists and ``overwrite`` is false. The file appears whole or not at all.
    """
    if name not in list_pumps():
        raise _unknown_pump(name)
    path = Path(path)
    text = _with_pump_name(_read_named(name), path.stem)
    profile = flatten(_parse_toml(text, name))[0].get(_PROFILE_KEY, "")
    if profile:
        # The copy names its bore profile by the same relative path, so it goes beside it.
        source, target = pump_path(name).parent / profile, path.parent / profile
        if target.exists() and not overwrite:
            raise FileExistsError(f"{target} exists")
        atomic_write_text(target, source.read_text(encoding="utf-8"), overwrite=True)
    return atomic_write_text(path, text, overwrite=overwrite)


def _with_pump_name(text: str, new_name: str) -> str:
    # Only the [pump] table's name line is rewritten, so every comment stays where it was.
    line = tomli_w.dumps({"name": new_name})
    lines = text.splitlines(keepends=True)
    table = None
    for i, old in enumerate(lines):
        bare = old.split("#", 1)[0].strip()
        if bare.startswith("["):
            if table == "[pump]":  # the table has no name yet: it ends here
                lines.insert(i, line)
                return "".join(lines)
            table = bare
        elif table == "[pump]" and bare.partition("=")[0].strip() == "name":
            lines[i] = line
            return "".join(lines)
    return "".join(lines) + ("" if table == "[pump]" else "\n[pump]\n") + line


def _short_float(x: float) -> float:
    # SI -> file units leaves noise like 14.900000000000002; 15 digits is far below any tolerance.
    return float(f"{x:.15g}")


def pump_to_toml(pump: Pump, header: str | None = None) -> str:
    """The TOML text of a pump file holding ``pump`` (checked against the schema first)."""
    values = to_values(pump)
    values = {k: (_short_float(v) if isinstance(v, float) else v) for k, v in values.items()}
    checked = check_values(values)
    tree: dict = {}
    for spec in schema.FIELDS:
        if spec.key == _PROFILE_KEY and checked[spec.key] == spec.default:
            continue  # circular bores: the key stays out of the file
        node = tree
        *sections, leaf = spec.key.split(".")
        for part in sections:
            node = node.setdefault(part, {})
        node[leaf] = checked[spec.key]
    lines = [
        f"# Pump file written by gpjax_pump.dump_pump from pump {pump.name!r}.",
        "# Keys and units: gpjax_pump/pump/schema.py (and the README).",
    ]
    if header:
        lines += [f"# {line}" if line else "#" for line in header.splitlines()]
    return "\n".join(lines) + "\n\n" + tomli_w.dumps(tree)


def dump_pump(
    pump: Pump,
    path: str | os.PathLike,
    *,
    overwrite: bool = False,
    header: str | None = None,
    profile_name: str | None = None,
) -> Path:
    """Write ``pump`` as a pump file that :func:`load_pump` reads back to the same values.

    A pump with a bore profile is written with its profile CSV beside it, named
    ``profile_name`` (default ``<stem>.bore.csv``), which ``housing.bore_profile_file`` names.

    The pump is checked against the schema and for physical consistency before anything is
    written; the file appears whole or not at all (temporary file and rename). ``header`` is an
    optional comment (e.g. what a calibration fitted). Raises :class:`PumpFileError` for an
    invalid pump and :class:`FileExistsError` when ``path`` exists and ``overwrite`` is false.
    """
    path = Path(path)
    profile = pump.housing.bore_profile
    name = "" if profile is None else (profile_name or f"{path.stem}.bore.csv")
    pump = with_bore_profile(pump, profile, name)
    text = pump_to_toml(pump, header)
    # Validate what will be written, exactly as it will be read back.
    values, problems = flatten(tomllib.loads(text))
    if problems:
        raise PumpFileError.collect(problems)
    validate(build_pump(check_values(values), profile))
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists")
    if profile is not None:
        write_bore_profile(
            profile,
            path.parent / name,
            header=f"Bore profile of pump {pump.name!r} ({path.name}).",
        )
    return atomic_write_text(path, text, overwrite=overwrite)
