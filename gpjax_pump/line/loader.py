"""Delivery-line files: a TOML file per circuit, engineering units in the keys.

::

    [line]
    name = "thesis-bench"
    description = "..."
    tank_pressure_bar = 0.0          # optional, default 0 (gauge)

    [[sensor]]                       # one or more; the first is the one a ripple run reports
    name = "P1"
    position_mm = 60.0               # from the pump's delivery port along the line

    [[element]]                      # in order from the delivery port
    type = "pipe"
    length_mm = 1000.0
    inner_diameter_mm = 12.0
    friction = "laminar"             # or "steady", "none" (optional, default "laminar")
    bulk_modulus_bar = 7000.0        # optional: a hose's effective modulus (default: rigid)

    [[element]]
    type = "volume"
    volume_cc = 50.0

    [[element]]
    type = "orifice"
    diameter_mm = 8.0                # or area_mm2
    cq = 0.7

    [[element]]                      # last, exactly one
    type = "valve"
    cq = 0.7
    area_mm2 = 4.0                   # optional: without it the solve sets the area

Every problem is reported before any work, naming the key (``element[2].length_mm``), the value
and what is allowed (:class:`LineFileError`); several are reported together.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ..edges import InputError
from .elements import FRICTION_MODELS, DeliveryLine, Orifice, Pipe, Valve, Volume, positions

__all__ = ["LINE_LIBRARY", "LineFileError", "line_names", "load_line", "parse_line"]

LINE_LIBRARY = Path(__file__).parent / "library"
DEFAULT_LINE = "thesis-bench"

_MM, _BAR, _CC = 1e-3, 1e5, 1e-6


class LineFileError(InputError):
    """A delivery-line file that cannot be used: ``key`` (dotted, e.g. ``element[1].length_mm``),
    ``value`` as written, ``allowed`` in words, ``source`` the file."""

    def __init__(self, reason, *, key=None, value=None, allowed=None, source=None, problems=None):
        self.key, self.value, self.allowed, self.source = key, value, allowed, source
        super().__init__(reason, problems=problems)
        self.args = (self.render(),)

    def one_line(self) -> str:
        return f"{self.source}: {self.reason}" if self.source else self.reason


def line_names() -> list[str]:
    """The shipped lines (``gpjax_pump/line/library/*.toml``)."""
    return sorted(p.stem for p in LINE_LIBRARY.glob("*.toml"))


def load_line(name_or_path) -> DeliveryLine:
    """A shipped line by name, or a line file by path."""
    text = str(name_or_path)
    path = Path(text)
    if not path.suffix and (LINE_LIBRARY / f"{text}.toml").is_file():
        path = LINE_LIBRARY / f"{text}.toml"
    if not path.is_file():
        raise LineFileError(
            f"line file {text!r} not found",
            key=None,
            value=text,
            allowed="a path to a .toml line file or one of: " + ", ".join(line_names()),
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise LineFileError(f"not valid TOML: {e}", source=str(path)) from None
    return parse_line(data, source=str(path))


_TOP = ("line", "sensor", "element")
_LINE_KEYS = ("name", "description", "tank_pressure_bar")
_SENSOR_KEYS = ("name", "position_mm")
_KEYS = {
    "pipe": ("type", "length_mm", "inner_diameter_mm", "friction", "bulk_modulus_bar"),
    "volume": ("type", "volume_cc"),
    "orifice": ("type", "diameter_mm", "area_mm2", "cq"),
    "valve": ("type", "cq", "area_mm2"),
}


def parse_line(data: dict, source: str | None = None) -> DeliveryLine:
    """A :class:`DeliveryLine` from the parsed TOML of a line file (see the module notes)."""
    problems: list[LineFileError] = []

    def bad(key, value, reason, allowed):
        problems.append(
            LineFileError(
                f"{key} = {value!r}: {reason}; allowed: {allowed}",
                key=key,
                value=value,
                allowed=allowed,
                source=source,
            )
        )

    def number(table, key, where, low=None, low_open=True, high=None, required=True, unit=""):
        """A finite number in the range, or None (a problem recorded)."""
        full = f"{where}.{key}"
        rng = _range_text(low, low_open, high, unit)
        if key not in table:
            if required:
                bad(full, None, "missing", rng)
            return None
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            bad(full, v, "not a finite number", rng)
            return None
        v = float(v)
        if low is not None and (v <= low if low_open else v < low):
            bad(full, v, "out of range", rng)
            return None
        if high is not None and v > high:
            bad(full, v, "out of range", rng)
            return None
        return v

    def unknown(table, allowed, where):
        for k in table:
            if k not in allowed:
                bad(f"{where}.{k}" if where else k, table[k], "unknown key", ", ".join(allowed))

    unknown(data, _TOP, "")
    head = data.get("line", {})
    if not isinstance(head, dict):
        bad("line", head, "not a table", "a [line] table")
        head = {}
    unknown(head, _LINE_KEYS, "line")
    tank = number(head, "tank_pressure_bar", "line", low=-1.0, low_open=False, high=1000.0,
                  required=False, unit="bar")  # fmt: skip
    tank = 0.0 if tank is None else tank

    raw = data.get("element", [])
    if not isinstance(raw, list) or not raw:
        bad("element", raw, "no elements", "one [[element]] table or more, the last a valve")
        raw = []
    elements, valve = [], None
    for i, e in enumerate(raw):
        where = f"element[{i}]"
        if not isinstance(e, dict):
            bad(where, e, "not a table", "an [[element]] table")
            continue
        kind = e.get("type")
        if kind not in _KEYS:
            bad(f"{where}.type", kind, "unknown element type", ", ".join(_KEYS))
            continue
        unknown(e, _KEYS[kind], where)
        if kind == "pipe":
            length = number(e, "length_mm", where, low=0.0, high=1e6, unit="mm")
            dia = number(e, "inner_diameter_mm", where, low=0.0, high=1000.0, unit="mm")
            k = number(e, "bulk_modulus_bar", where, low=0.0, high=1e5, required=False,
                       unit="bar")  # fmt: skip
            friction = e.get("friction", "laminar")
            if friction not in FRICTION_MODELS:
                bad(f"{where}.friction", friction, "unknown friction model",
                    ", ".join(FRICTION_MODELS))  # fmt: skip
                friction = "laminar"
            if length is not None and dia is not None:
                elements.append(
                    Pipe(
                        length * _MM,
                        dia * _MM,
                        0.0 if k is None else k * _BAR,
                        friction,
                    )
                )
        elif kind == "volume":
            v = number(e, "volume_cc", where, low=0.0, high=1e6, unit="cc")
            if v is not None:
                elements.append(Volume(v * _CC))
        else:
            cq = number(e, "cq", where, low=0.0, high=1.0)
            area = _area(e, where, kind, number, bad)
            if i != len(raw) - 1 and kind == "valve":
                bad(f"{where}.type", kind, "a valve before the end of the line",
                    "one valve, the last element")  # fmt: skip
            if cq is None or (area is None and kind == "orifice"):
                continue
            if kind == "orifice":
                elements.append(Orifice(area, cq))
            elif i == len(raw) - 1:
                valve = Valve(0.0 if area is None else area, cq)
    if raw and isinstance(raw[-1], dict) and raw[-1].get("type") != "valve":
        bad(f"element[{len(raw) - 1}].type", raw[-1].get("type"), "the line does not end in "
            "a valve", "a last element of type 'valve'")  # fmt: skip

    total = sum(float(e.length) for e in elements if isinstance(e, Pipe)) / _MM
    sensors_raw = data.get("sensor", [])
    if not isinstance(sensors_raw, list) or not sensors_raw:
        bad("sensor", sensors_raw, "no sensor", "one [[sensor]] table or more")
        sensors_raw = []
    names, xs = [], []
    for j, s in enumerate(sensors_raw):
        where = f"sensor[{j}]"
        if not isinstance(s, dict):
            bad(where, s, "not a table", "a [[sensor]] table")
            continue
        unknown(s, _SENSOR_KEYS, where)
        x = number(s, "position_mm", where, low=0.0, low_open=False, unit="mm")
        if x is not None and x > total + 1e-9:
            bad(f"{where}.position_mm", x, "beyond the end of the line",
                f"a position in [0, {total:g}] mm (the line's length)")  # fmt: skip
            x = None
        if x is not None:
            xs.append(x * _MM)
            names.append(str(s.get("name", f"sensor {j}")))
    if problems:
        first = problems[0]
        raise LineFileError(first.reason, key=first.key, value=first.value,
                            allowed=first.allowed, source=source, problems=problems)  # fmt: skip
    line = DeliveryLine(
        elements=tuple(elements),
        valve=valve,
        tank_pressure=tank * _BAR,
        sensors=tuple(xs),
        sensor_names=tuple(names),
        name=str(head.get("name", Path(source).stem if source else "")),
        source=source or "",
    )
    positions(line)
    return line


def _area(e, where, kind, number, bad):
    has_d, has_a = "diameter_mm" in e, "area_mm2" in e
    if kind == "valve":
        if has_d:
            bad(f"{where}.diameter_mm", e["diameter_mm"], "unknown key", "cq, area_mm2")
        a = number(e, "area_mm2", where, low=0.0, high=1e5, required=False, unit="mm^2")
        return None if a is None else a * _MM**2
    if has_d and has_a:
        bad(f"{where}.area_mm2", e["area_mm2"], "both diameter_mm and area_mm2 given",
            "one of them")  # fmt: skip
        return None
    if not has_d and not has_a:
        bad(f"{where}.diameter_mm", None, "missing", "diameter_mm or area_mm2, > 0")
        return None
    if has_d:
        d = number(e, "diameter_mm", where, low=0.0, high=1000.0, unit="mm")
        return None if d is None else math.pi * (d * _MM) ** 2 / 4.0
    a = number(e, "area_mm2", where, low=0.0, high=1e6, unit="mm^2")
    return None if a is None else a * _MM**2


def _range_text(low, low_open, high, unit):
    lo = "" if low is None else (f"> {low:g}" if low_open else f">= {low:g}")
    hi = "" if high is None else f"<= {high:g}"
    txt = " and ".join(t for t in (lo, hi) if t) or "any number"
    return f"a number {txt}" + (f" {unit}" if unit else "")
