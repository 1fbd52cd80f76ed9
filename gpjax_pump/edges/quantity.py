"""A named quantity at the edges: its unit, its allowed range and the words for it.

The pump file's keys (:mod:`gpjax_pump.pump.schema`), the bench files' columns
(:mod:`gpjax_pump.bench.columns`) and the operating-point limits (:mod:`gpjax_pump.solver`)
are all :class:`Quantity` records, so a range is checked, and described in an error message, in
one way everywhere.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .units import UNITS


@dataclasses.dataclass(frozen=True)
class Quantity:
    """A named value with a unit suffix and an allowed range (in the named unit).

    Attributes:
        name: the name as written at the edge (``"speed_rpm"``, ``"gears.width_mm"``).
        unit: the unit suffix, a key of :data:`~gpjax_pump.edges.units.UNITS`.
        kind: ``"float"``, ``"int"``, ``"str"`` or ``"bool"``.
        low, high: the range in the named unit, ``None`` where unbounded; ``low_open`` and
            ``high_open`` make a bound strict.
        choices: the allowed values of an enumeration (``str`` or ``int``), else ``None``.
        unit_text: how the unit reads in messages when it differs from the table's
            (``"bar (gauge)"``).
    """

    name: str
    unit: str = ""
    kind: str = "float"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    unit_text: str | None = None

    @property
    def scale(self) -> float:
        return UNITS[self.unit].scale

    @property
    def offset(self) -> float:
        return UNITS[self.unit].offset

    @property
    def text(self) -> str:
        """The unit as it reads in a message."""
        return UNITS[self.unit].text if self.unit_text is None else self.unit_text

    @property
    def numeric(self) -> bool:
        return self.kind in ("float", "int") and self.choices is None

    def interval(self) -> str:
        """``"(0, 20000]"``: the range with its open and closed ends."""
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        lb = "(" if (self.low is None or self.low_open) else "["
        hb = ")" if (self.high is None or self.high_open) else "]"
        return f"{lb}{lo}, {hi}{hb}"

    def allowed(self, *, finite: bool = False) -> str:
        """What the quantity accepts, in words: ``"a number in (0, 20000] rpm"``."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return "a string"
        what = "an integer" if self.kind == "int" else "a number"
        if finite:
            what = "a finite number"
        text = self.text
        return f"{what} in {self.interval()}" + (f" {text}" if text else "")

    def in_range(self, value):
        """Whether ``value`` (a number or an array) lies in the range; NaN never does."""
        if isinstance(value, np.ndarray):
            ok = ~np.isnan(value)
            if self.low is not None:
                ok &= (value > self.low) if self.low_open else (value >= self.low)
            if self.high is not None:
                ok &= (value < self.high) if self.high_open else (value <= self.high)
            return ok
        if isinstance(value, float) and math.isnan(value):
            return False
        if self.low is not None:
            if value < self.low or (self.low_open and value == self.low):
                return False
        if self.high is not None:
            if value > self.high or (self.high_open and value == self.high):
                return False
        return True

    def to_si(self, value):
        return value * self.scale + self.offset

    def from_si(self, value):
        return (value - self.offset) / self.scale
