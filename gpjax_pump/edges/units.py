"""The one table of unit suffixes used at the edges: pump-file keys, CSV columns, CLI options,
JSON report keys and sweep columns.

A name carries its unit as its last ``_``-separated part (``width_mm``, ``p_delivery_bar``,
``flow_lpm``); :data:`UNITS` says what each suffix means and how it converts to SI
(``si = value * scale + offset``). The SI constants themselves live in :mod:`gpjax_pump.units`,
which the physics imports; this table is for names.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType

from .. import units as u


@dataclasses.dataclass(frozen=True)
class Unit:
    """A unit suffix: ``value [suffix] * scale + offset = value [SI]``.

    ``text`` is how the unit reads in a message (``"L/min"`` for ``lpm``); ``dimension`` groups
    suffixes of one quantity (``"pressure"``), for hints about a wrong unit.
    """

    suffix: str
    scale: float
    text: str
    dimension: str
    offset: float = 0.0

    def to_si(self, value):
        return value * self.scale + self.offset

    def from_si(self, value):
        return (value - self.offset) / self.scale


def _table(*units: Unit) -> Mapping[str, Unit]:
    return MappingProxyType({x.suffix: x for x in units})


UNITS: Mapping[str, Unit] = _table(
    Unit("", 1.0, "", "dimensionless"),
    Unit("mm", u.MM, "mm", "length"),
    Unit("um", u.UM, "um", "length"),
    Unit("m", 1.0, "m", "length"),
    Unit("deg", u.DEG, "deg", "angle"),
    Unit("rad", 1.0, "rad", "angle"),
    Unit("bar", u.BAR, "bar", "pressure"),
    Unit("Pa", 1.0, "Pa", "pressure"),
    Unit("GPa", u.GPA, "GPa", "pressure"),
    Unit("cm3", u.CC, "cm^3", "volume"),
    Unit("cc", u.CC, "cm^3", "volume"),
    Unit("lpm", u.LPM, "L/min", "flow"),
    Unit("rpm", u.RPM, "rpm", "speed"),
    Unit("Hz", 1.0, "Hz", "frequency"),
    Unit("degC", 1.0, "degC", "temperature", offset=u.KELVIN),
    Unit("K", 1.0, "K", "temperature"),
    Unit("N", 1.0, "N", "force"),
    Unit("Nm", 1.0, "N m", "torque"),
    Unit("W", 1.0, "W", "power"),
    Unit("kW", 1e3, "kW", "power"),
    Unit("J", 1.0, "J", "energy"),
    Unit("s", 1.0, "s", "time"),
    Unit("pct", 0.01, "%", "ratio"),
    Unit("cSt", u.CST, "cSt", "kinematic viscosity"),
)
"""Every unit suffix a name at the edges may end in."""

REPORT_SUFFIXES: tuple[str, ...] = (
    "lpm", "bar", "Pa", "Nm", "N", "kW", "W", "rpm", "degC", "K", "mm", "um", "m", "s", "cc",
    "deg", "rad", "pct", "J", "Hz",
)  # fmt: skip
"""The suffixes a nested report key may carry; a flat column (a sweep's CSV) moves the unit of a
nested key to its end (``gear_force_N: {driving: {x}}`` -> ``gear_force_driving_x_N``)."""


def split_unit(name: str, suffixes=REPORT_SUFFIXES) -> tuple[str, str | None]:
    """``("p_delivery", "bar")`` for ``"p_delivery_bar"``; ``(name, None)`` without a suffix."""
    stem, sep, tail = name.rpartition("_")
    if sep and stem and tail in suffixes:
        return stem, tail
    return name, None
