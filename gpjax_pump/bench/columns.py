"""The columns of the bench files: names, units, ranges, roles, and the default uncertainties.

A column's name carries its unit (``speed_rpm``, ``p_delivery_bar``, ``flow_lpm``); each column
is a :class:`ColumnSpec`, a :class:`~gpjax_pump.edges.Quantity` whose unit suffix, SI scale and
offset come from the one table :data:`gpjax_pump.edges.units.UNITS`. A name that is not a column
gets a reason: the expected unit with a conversion hint (:data:`UNIT_HINTS`), or a "did you mean".

Missing uncertainties default to the thesis test bench (Table 16 of the reference thesis,
:data:`THESIS_BENCH_UNCERTAINTY`). The table's "error" figures (percent of full scale, +-2 rpm,
PT100 class A) are treated as *standard* uncertainties (one sigma) unless the file states a
coverage factor with ``# sensor_error_k: K``, in which case each figure is divided by ``K``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from types import MappingProxyType

import numpy as np

from ..edges import UNITS, Quantity, suggest

__all__ = [
    "DUPLICATE_TOLERANCE",
    "MEASURED_COLUMNS",
    "PERFORMANCE_COLUMNS",
    "REQUIRED_COLUMNS",
    "RIPPLE_COLUMNS",
    "RIPPLE_OPERATING_POINT_KEYS",
    "RIPPLE_SIDECAR_KEYS",
    "THESIS_BENCH_UNCERTAINTY",
    "UNIT_HINTS",
    "ColumnSpec",
    "SensorUncertainty",
    "unknown_name",
    "unknown_name_reason",
]


@dataclasses.dataclass(frozen=True, kw_only=True)
class ColumnSpec(Quantity):
    """One column (or operating-point key) of a bench file: a named quantity with its role.

    Besides the :class:`~gpjax_pump.edges.Quantity` (``name``, ``unit``, ``kind``, the range
    ``low``/``high`` in file units made strict by ``low_open``/``high_open``, ``unit_text``):

    Attributes:
        quantity: what the column holds, in words (``"shaft speed"``).
        base: the name without its unit (``speed`` of ``speed_rpm``); derived when not given.
        dimension: the unit's dimension in :data:`~gpjax_pump.edges.units.UNITS`
            (``"speed"``), which picks the hints of :data:`UNIT_HINTS`; derived when not given.
        std: an uncertainty column (``*_std``): converts to SI without the unit's offset.
        role: ``"required"``, ``"measured"`` or ``"optional"``.
        doc: the column's meaning, for the format's description.

    ``unit_text`` is always set (the table's text unless given, e.g. ``"bar (gauge)"``). Values
    in file units convert to SI as ``value * scale + offset``.
    """

    quantity: str
    base: str | None = None
    dimension: str | None = None
    std: bool = False
    role: str = "optional"
    doc: str = ""

    def __post_init__(self):
        unit = UNITS[self.unit]
        if self.unit_text is None:
            object.__setattr__(self, "unit_text", unit.text)
        if self.dimension is None:
            object.__setattr__(self, "dimension", unit.dimension)
        if self.base is None:
            stem = self.name[: -len("_std")] if self.std else self.name
            if self.unit:
                stem = stem[: -len(self.unit) - 1]
            object.__setattr__(self, "base", stem)

    @property
    def offset(self) -> float:
        # An uncertainty is a difference: a temperature's spread in degC is the same in K.
        return 0.0 if self.std else UNITS[self.unit].offset

    def allowed(self, *, finite: bool = True) -> str:
        if self.kind == "str":
            return "a non-empty text label"
        return super().allowed(finite=finite)

    def to_si(self, v):
        return super().to_si(np.asarray(v, dtype=np.float64))


SPEED = ColumnSpec(
    "speed_rpm", "rpm", low=0.0, high=20000.0, low_open=True, quantity="shaft speed",
    role="required", doc="shaft speed (a magnitude: the rotation sense is in the pump file)",
)  # fmt: skip
P_SUCTION = ColumnSpec(
    "p_suction_bar", "bar", low=-1.0, high=50.0, unit_text="bar (gauge)",
    quantity="suction pressure", role="required", doc="mean suction pressure, gauge",
)  # fmt: skip
P_DELIVERY = ColumnSpec(
    "p_delivery_bar", "bar", low=-1.0, high=1000.0, unit_text="bar (gauge)",
    quantity="delivery pressure", role="required",
    doc="mean delivery pressure, gauge; not below p_suction_bar",
)  # fmt: skip
T_OIL = ColumnSpec(
    "T_oil_degC", "degC", low=-40.0, high=200.0, quantity="oil temperature", role="required",
    doc="oil temperature in the tank (the thesis reference temperature)",
)  # fmt: skip
FLOW = ColumnSpec(
    "flow_lpm", "lpm", low=0.0, high=5000.0, quantity="delivery flow rate", role="measured",
    doc="measured delivery flow rate",
)  # fmt: skip
TORQUE = ColumnSpec(
    "torque_Nm", "Nm", low=-1000.0, high=5000.0, low_open=True, quantity="shaft torque",
    role="measured", doc="measured shaft (input) torque",
)  # fmt: skip


def _std(of: ColumnSpec, high: float, doc: str) -> ColumnSpec:
    return dataclasses.replace(
        of, name=of.name + "_std", quantity=of.quantity + " standard uncertainty",
        low=0.0, high=high, low_open=True, high_open=True, std=True, role="optional", doc=doc,
    )  # fmt: skip


T_DELIVERY = ColumnSpec(
    "T_delivery_degC", "degC", low=-40.0, high=200.0, quantity="delivery temperature",
    doc="oil temperature at the delivery port",
)  # fmt: skip
SAMPLE = ColumnSpec(
    "sample", kind="str", quantity="pump sample label", dimension="label",
    doc="which pump sample (e.g. 'No.1'); free text",
)  # fmt: skip

PERFORMANCE_COLUMNS: Mapping[str, ColumnSpec] = MappingProxyType(
    {
        c.name: c
        for c in (
            SPEED,
            P_SUCTION,
            P_DELIVERY,
            T_OIL,
            FLOW,
            TORQUE,
            _std(FLOW, 100.0, "standard uncertainty of flow_lpm"),
            _std(TORQUE, 100.0, "standard uncertainty of torque_Nm"),
            _std(SPEED, 500.0, "standard uncertainty of speed_rpm"),
            _std(P_SUCTION, 5.0, "standard uncertainty of p_suction_bar"),
            _std(P_DELIVERY, 100.0, "standard uncertainty of p_delivery_bar"),
            _std(T_OIL, 20.0, "standard uncertainty of T_oil_degC (in K)"),
            T_DELIVERY,
            SAMPLE,
        )
    }
)
"""Every column a performance CSV may hold, in the order the writer puts them."""

REQUIRED_COLUMNS = tuple(c.name for c in PERFORMANCE_COLUMNS.values() if c.role == "required")
MEASURED_COLUMNS = tuple(c.name for c in PERFORMANCE_COLUMNS.values() if c.role == "measured")

TIME = ColumnSpec("time_s", "s", low=-1e9, high=1e9, quantity="time", doc="sample time")
P_DELIVERY_RIPPLE = dataclasses.replace(P_DELIVERY, doc="instantaneous delivery pressure, gauge")
RIPPLE_COLUMNS: Mapping[str, ColumnSpec] = MappingProxyType(
    {"time_s": TIME, "p_delivery_bar": P_DELIVERY_RIPPLE}
)
"""The two columns of a ripple CSV (both required, nothing else)."""

RIPPLE_OPERATING_POINT_KEYS: Mapping[str, ColumnSpec] = MappingProxyType(
    {
        "speed_rpm": SPEED,
        "p_suction_bar": P_SUCTION,
        "p_delivery_bar": dataclasses.replace(
            P_DELIVERY, quantity="mean delivery pressure", doc="mean delivery pressure, gauge"
        ),
        "T_oil_degC": T_OIL,
        "sample": SAMPLE,
    }
)
"""Operating-point keys of a ripple file (``sample`` optional, the others required)."""

RIPPLE_SIDECAR_KEYS = (*RIPPLE_OPERATING_POINT_KEYS, "sensor", "metadata")
"""The keys a ripple file's sidecar TOML may hold."""

DUPLICATE_TOLERANCE: Mapping[str, float] = MappingProxyType(
    {"speed_rpm": 0.01, "p_suction_bar": 1e-3, "p_delivery_bar": 1e-3, "T_oil_degC": 0.01}
)
"""Two performance rows closer than this in every key (file units) and with the same sample are
the same operating point."""

UNIT_HINTS: Mapping[str, Mapping[str, str]] = {
    "speed": {
        "rps": "rev/s x 60 = rpm", "hz": "rev/s x 60 = rpm", "rev_s": "rev/s x 60 = rpm",
        "rad_s": "rad/s x 9.5493 = rpm", "rads": "rad/s x 9.5493 = rpm",
        "radps": "rad/s x 9.5493 = rpm", "rpm": "only the letter case differs",
        "min": "rev/min is rpm: rename", "1_min": "rev/min is rpm: rename",
    },
    "pressure": {
        "psi": "psi x 0.0689476 = bar", "pa": "Pa x 1e-5 = bar", "kpa": "kPa x 0.01 = bar",
        "mpa": "MPa x 10 = bar", "mbar": "mbar x 0.001 = bar",
        "bar_abs": "pressures are gauge: absolute bar - 1.01325 = gauge bar",
        "bara": "pressures are gauge: absolute bar - 1.01325 = gauge bar",
        "barabs": "pressures are gauge: absolute bar - 1.01325 = gauge bar",
        "bar_a": "pressures are gauge: absolute bar - 1.01325 = gauge bar",
        "abs_bar": "pressures are gauge: absolute bar - 1.01325 = gauge bar",
        "barg": "gauge bar is what is expected: rename", "bar_g": "gauge bar is expected: rename",
        "bar_gauge": "gauge bar is what is expected: rename", "bar": "only the letter case differs",
    },
    "temperature": {
        "k": "K - 273.15 = degC", "degk": "K - 273.15 = degC", "kelvin": "K - 273.15 = degC",
        "degf": "(degF - 32) / 1.8 = degC", "f": "(degF - 32) / 1.8 = degC",
        "c": "Celsius is expected: rename", "celsius": "Celsius is expected: rename",
        "degc": "only the letter case differs",
    },
    "flow": {
        "lps": "L/s x 60 = L/min", "l_s": "L/s x 60 = L/min", "m3s": "m^3/s x 60000 = L/min",
        "m3_s": "m^3/s x 60000 = L/min", "m3h": "m^3/h x 16.667 = L/min",
        "m3_h": "m^3/h x 16.667 = L/min", "gpm": "US gal/min x 3.78541 = L/min",
        "cm3_s": "cm^3/s x 0.06 = L/min", "cc_s": "cm^3/s x 0.06 = L/min",
        "l_min": "L/min is expected: rename", "lmin": "L/min is expected: rename",
        "lpm": "only the letter case differs",
    },
    "torque": {
        "nmm": "N mm x 0.001 = N m", "n_mm": "N mm x 0.001 = N m", "knm": "kN m x 1000 = N m",
        "lbft": "lbf ft x 1.35582 = N m", "ftlb": "lbf ft x 1.35582 = N m",
        "lbf_ft": "lbf ft x 1.35582 = N m", "n_m": "N m is expected: rename",
        "nm": "only the letter case differs",
    },
    "time": {
        "ms": "ms x 0.001 = s", "us": "us x 1e-6 = s", "min": "min x 60 = s",
        "sec": "seconds are expected: rename",
    },
}  # fmt: skip
"""Hints for a wrong unit suffix, by the dimension of the expected unit (the dimension names of
:data:`gpjax_pump.edges.units.UNITS`): the found suffix in lower case -> how to convert."""


def unknown_name_reason(name: str, specs: Sequence[ColumnSpec], what: str = "column") -> str:
    """Why ``name`` is not accepted, with the expected unit or a "did you mean" suggestion."""
    return unknown_name(name, specs, what)[0]


def unknown_name(
    name: str, specs: Sequence[ColumnSpec], what: str = "column"
) -> tuple[str, str | None]:
    """(reason, the accepted name it probably meant or None)."""
    allowed = [s.name for s in specs]
    low = name.lower()
    std = low.endswith("_std")
    core = name[:-4] if std else name
    for s in specs:
        if s.std != std or s.kind == "str":
            continue
        if core.lower().startswith(s.base.lower() + "_"):
            found = core[len(s.base) + 1 :]
            hint = UNIT_HINTS.get(s.dimension, {}).get(found.lower())
            if hint is None and found.lower().startswith(s.unit.lower() + "_"):
                continue  # right unit, odd ending ("flow_lpm_sigma"): leave it to the suggestion
            reason = (
                f"unknown {what}: {s.quantity} must be given in {s.unit_text}, as {s.name!r} "
                f"(found unit {found!r})"
            )
            return reason + (f"; {hint}" if hint else ""), s.name
    for s in specs:
        if s.name.lower() == low:
            return f"unknown {what}; did you mean {s.name!r}? (names are case-sensitive)", s.name
    close = suggest(name, allowed, cutoff=0.6, ignore_case=True)
    if close:
        return f"unknown {what}; did you mean {close[0]!r}?", close[0]
    return f"unknown {what}; allowed: " + ", ".join(allowed), None


@dataclasses.dataclass(frozen=True)
class SensorUncertainty:
    """A default standard uncertainty ``(absolute + relative * |value|) / k`` in file units."""

    column: str
    absolute: float
    relative: float
    sensor: str
    source: str

    def std(self, values: np.ndarray, k: float = 1.0) -> np.ndarray:
        return (self.absolute + self.relative * np.abs(values)) / k

    def describe(self, k: float = 1.0) -> str:
        unit = PERFORMANCE_COLUMNS[self.column].unit_text
        fig = f"{self.absolute:g} {unit}".replace(" bar (gauge)", " bar")
        if self.relative:
            fig = f"({self.absolute:g} + {self.relative:g} |t|) K"
        kk = "" if k == 1.0 else f", divided by sensor_error_k = {k:g}"
        return f"{self.column} = {fig} ({self.sensor}: {self.source}{kk})"


THESIS_BENCH_UNCERTAINTY: Mapping[str, SensorUncertainty] = MappingProxyType(
    {
        s.column: s
        for s in (
            SensorUncertainty("flow_lpm_std", 0.75, 0.0, "Kracht VC5-F1PS flowmeter",
                              "0.3 % of 250 L/min full scale, thesis Table 16"),
            SensorUncertainty("torque_Nm_std", 0.5, 0.0, "Kistler 4503B torquemeter",
                              "0.05 % of 1000 N m full scale, thesis Table 16"),
            SensorUncertainty("p_delivery_bar_std", 3.0, 0.0, "Wika S20 transducer",
                              "0.5 % of 600 bar full scale, thesis Table 16"),
            SensorUncertainty("p_suction_bar_std", 0.05, 0.0, "Trafag 8380 transducer",
                              "0.5 % of the -1..10 bar range taken as 10 bar, thesis Table 16"),
            SensorUncertainty("speed_rpm_std", 2.0, 0.0, "Kistler 4503B speed sensor",
                              "+-2 rpm, thesis Table 16"),
            SensorUncertainty("T_oil_degC_std", 0.15, 0.002, "PT100 IEC 751 class A",
                              "class A tolerance, thesis Table 16"),
        )
    }
)  # fmt: skip
"""Default standard uncertainties (file units) where a performance file has no ``*_std`` column:
the sensors of the thesis test bench, Table 16, with the table's error figures read as standard
uncertainties (one sigma) unless the file sets ``# sensor_error_k``."""
