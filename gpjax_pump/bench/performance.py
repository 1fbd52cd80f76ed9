"""The steady performance CSV: one row per operating point, measured flow and/or torque.

Units are in the column names (``speed_rpm``, ``p_delivery_bar``, ``flow_lpm``, ...; the columns
are :data:`~gpjax_pump.bench.columns.PERFORMANCE_COLUMNS`), with optional ``# key: value``
metadata comment lines before the header. :func:`load_performance_csv` returns
:class:`PerformanceData` (SI arrays) or raises :class:`~gpjax_pump.bench.errors.BenchFileError`
listing every problem; nothing is converted before everything is checked. Uncertainties not in
the file are the thesis bench defaults (:data:`~gpjax_pump.bench.columns.THESIS_BENCH_UNCERTAINTY`,
divided by ``# sensor_error_k`` where the file gives it), and which ones were used is recorded.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..edges.problems import MAX_REPORTED_PROBLEMS, Problems
from .columns import (
    DUPLICATE_TOLERANCE,
    MEASURED_COLUMNS,
    PERFORMANCE_COLUMNS,
    REQUIRED_COLUMNS,
    THESIS_BENCH_UNCERTAINTY,
)
from .errors import file_problems
from .table import Table, freeze, number, numeric_column, parse_table, read_text

__all__ = ["PerformanceData", "load_performance_csv", "parse_performance_csv"]


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class PerformanceData:
    """Validated steady performance measurements, one entry per operating point, in SI.

    Arrays (read-only numpy, length :meth:`n_points`): ``speed`` rad/s, ``p_suction`` and
    ``p_delivery`` Pa gauge, ``T_oil`` K, ``flow`` m^3/s or ``None``, ``torque`` N m or ``None``,
    ``T_delivery`` K or ``None``; standard uncertainties in the same units: ``speed_std``,
    ``p_suction_std``, ``p_delivery_std``, ``T_oil_std`` (always), ``flow_std`` /
    ``torque_std`` (with their measured column). Uncertainties not in the file are the thesis
    bench defaults (:data:`THESIS_BENCH_UNCERTAINTY`); their column names are listed in
    ``uncertainty_defaults_used`` and :meth:`describe_uncertainties` words them for reports.

    ``rows``/``lines`` give each point's spreadsheet row (header = 1) and physical file line, so
    later messages can point back into the file. ``metadata`` holds the ``# key: value`` comment
    lines (values as text), ``comments`` the other comment lines.
    """

    path: Path | None
    columns: tuple[str, ...]
    rows: np.ndarray
    lines: np.ndarray
    speed: np.ndarray
    p_suction: np.ndarray
    p_delivery: np.ndarray
    T_oil: np.ndarray
    flow: np.ndarray | None
    torque: np.ndarray | None
    T_delivery: np.ndarray | None
    sample: tuple[str, ...] | None
    speed_std: np.ndarray
    p_suction_std: np.ndarray
    p_delivery_std: np.ndarray
    T_oil_std: np.ndarray
    flow_std: np.ndarray | None
    torque_std: np.ndarray | None
    metadata: Mapping[str, str]
    comments: tuple[str, ...]
    uncertainty_defaults_used: tuple[str, ...]
    sensor_error_k: float
    _file_columns: Mapping[str, np.ndarray] = dataclasses.field(repr=False)

    def n_points(self) -> int:
        return int(self.speed.shape[0])

    def has_flow(self) -> bool:
        return self.flow is not None

    def has_torque(self) -> bool:
        return self.torque is not None

    def is_synthetic(self) -> bool:
        """True when the file says ``# synthetic: true`` (generated, not measured)."""
        return self.metadata.get("synthetic", "").strip().lower() in ("true", "yes", "1")

    def to_file_units(self, include_default_uncertainties: bool = False) -> dict[str, np.ndarray]:
        """The columns as in the file (exact file values), keyed by column name, in file units.

        With ``include_default_uncertainties`` the defaulted ``*_std`` columns are added, so a
        report can show every uncertainty used. ``write_performance_csv(path, data.to_file_units(),
        data.metadata)`` writes an equivalent file.
        """
        out = {k: v.copy() for k, v in self._file_columns.items()}
        if include_default_uncertainties:
            for name in self.uncertainty_defaults_used:
                of = name[: -len("_std")]
                out[name] = THESIS_BENCH_UNCERTAINTY[name].std(
                    self._file_columns[of], self.sensor_error_k
                )
        return out

    def describe_uncertainties(self) -> list[str]:
        """One line per defaulted uncertainty, naming the sensor and source (for reports)."""
        return [
            "default " + THESIS_BENCH_UNCERTAINTY[n].describe(self.sensor_error_k)
            for n in self.uncertainty_defaults_used
        ]

    def __repr__(self) -> str:
        meas = [n for n, f in (("flow", self.flow), ("torque", self.torque)) if f is not None]
        return (
            f"PerformanceData(path={str(self.path)!r}, n_points={self.n_points()}, "
            f"measured={meas}, uncertainty_defaults_used={self.uncertainty_defaults_used}, "
            f"synthetic={self.is_synthetic()})"
        )


def load_performance_csv(path: str | os.PathLike) -> PerformanceData:
    """Load and validate a steady performance CSV (see ``docs/bench-formats.md``).

    Raises:
        BenchFileError: listing every problem found; nothing is returned half-checked.
    """
    path = Path(path)
    return parse_performance_csv(read_text(path), path=path)


def parse_performance_csv(text: str, path: str | os.PathLike | None = None) -> PerformanceData:
    """:func:`load_performance_csv` on text already in memory (``path`` only labels messages)."""
    path = None if path is None else Path(path)
    probs = file_problems(path)
    table = parse_table(text, path, PERFORMANCE_COLUMNS, probs)
    if table is None:
        probs.raise_if_any()
        raise AssertionError("unreachable")  # pragma: no cover
    present = [c for c in table.header if c in PERFORMANCE_COLUMNS]
    hl = table.header_line
    for name in REQUIRED_COLUMNS:
        if name not in present and name not in table.suggested:
            spec = PERFORMANCE_COLUMNS[name]
            probs.add(
                f"required column {name!r} is missing ({spec.quantity} in {spec.unit_text})",
                row=1,
                line=hl,
            )
    if not any(m in present or m in table.suggested for m in MEASURED_COLUMNS):
        probs.add(
            "no measured column: at least one of 'flow_lpm' (L/min) or 'torque_Nm' (N m) is needed",
            row=1,
            line=hl,
        )
    for name in present:
        if name.endswith("_std") and name[:-4] not in present:
            probs.add(
                f"{name!r} is an uncertainty of {name[:-4]!r}, which is not in the file",
                row=1,
                column=name,
                line=hl,
            )
    k = _coverage_k(table, probs)

    values: dict[str, np.ndarray] = {}
    labels: tuple[str, ...] | None = None
    for j, name in enumerate(table.header):
        spec = PERFORMANCE_COLUMNS.get(name)
        if spec is None or probs.full():
            continue
        if spec.kind == "str":
            labels = tuple(r[j] for r in table.cells)
            for i, lab in enumerate(labels):
                if not lab:
                    probs.add(
                        f"empty cell; {name} must be {spec.allowed()}",
                        table.rows[i],
                        name,
                        table.lines[i],
                    )
            continue
        col = numeric_column(table, j, spec, probs)
        if col is not None:
            values[name] = col

    # Cross-column checks, where the columns involved are clean.
    if "p_delivery_bar" in values and "p_suction_bar" in values:
        pd, ps = values["p_delivery_bar"], values["p_suction_bar"]
        for i in np.flatnonzero(pd < ps)[:MAX_REPORTED_PROBLEMS]:
            probs.add(
                f"p_delivery_bar = {pd[i]:g} bar is below p_suction_bar = {ps[i]:g} bar; delivery "
                "pressure must not be below suction pressure (both gauge)",
                table.rows[i],
                "p_delivery_bar",
                table.lines[i],
            )
    keys = ("speed_rpm", "p_suction_bar", "p_delivery_bar", "T_oil_degC")
    labels_ok = labels is None or all(labels)
    if all(c in values for c in keys) and labels_ok and not probs.full():
        _check_duplicates(table, values, labels, probs)
    probs.raise_if_any()

    # ---- everything checked: convert -------------------------------------------------------
    file_cols: dict[str, np.ndarray] = {}
    for name in table.header:  # keep the file's column order
        if name == "sample":
            file_cols[name] = np.asarray(labels, dtype=str)
        else:
            file_cols[name] = freeze(values[name])
    for v in file_cols.values():
        v.setflags(write=False)

    used: list[str] = []

    def std_of(of: str) -> np.ndarray:
        name = of + "_std"
        spec = PERFORMANCE_COLUMNS[name]
        if name in values:
            return freeze(spec.to_si(values[name]))
        used.append(name)
        return freeze(spec.to_si(THESIS_BENCH_UNCERTAINTY[name].std(values[of], k)))

    def si(name: str) -> np.ndarray | None:
        return freeze(PERFORMANCE_COLUMNS[name].to_si(values[name])) if name in values else None

    has_flow, has_torque = "flow_lpm" in values, "torque_Nm" in values
    # Defaults listed measured first, then the operating-point sensors.
    flow_std = std_of("flow_lpm") if has_flow else None
    torque_std = std_of("torque_Nm") if has_torque else None
    p_delivery_std = std_of("p_delivery_bar")
    p_suction_std = std_of("p_suction_bar")
    speed_std = std_of("speed_rpm")
    T_oil_std = std_of("T_oil_degC")
    ints = np.asarray(table.rows, dtype=np.int64)
    ints.setflags(write=False)
    lines = np.asarray(table.lines, dtype=np.int64)
    lines.setflags(write=False)
    return PerformanceData(
        path=path,
        columns=tuple(table.header),
        rows=ints,
        lines=lines,
        speed=si("speed_rpm"),
        p_suction=si("p_suction_bar"),
        p_delivery=si("p_delivery_bar"),
        T_oil=si("T_oil_degC"),
        flow=si("flow_lpm"),
        torque=si("torque_Nm"),
        T_delivery=si("T_delivery_degC"),
        sample=labels,
        speed_std=speed_std,
        p_suction_std=p_suction_std,
        p_delivery_std=p_delivery_std,
        T_oil_std=T_oil_std,
        flow_std=flow_std,
        torque_std=torque_std,
        metadata=MappingProxyType(dict(table.metadata)),
        comments=tuple(table.comments),
        uncertainty_defaults_used=tuple(used),
        sensor_error_k=k,
        _file_columns=MappingProxyType(file_cols),
    )


def _check_duplicates(table, values, labels, probs: Problems) -> None:
    keys = list(DUPLICATE_TOLERANCE)
    x = np.stack([values[c] for c in keys], axis=1)
    tol = np.asarray([DUPLICATE_TOLERANCE[c] for c in keys])
    order = np.argsort(x[:, 0], kind="stable")
    n = len(order)
    reported = 0
    for a in range(n):
        i = order[a]
        for b in range(a + 1, n):
            j = order[b]
            if x[j, 0] - x[i, 0] > tol[0]:
                break
            if np.all(np.abs(x[i] - x[j]) <= tol) and (labels is None or labels[i] == labels[j]):
                r1, r2 = sorted((table.rows[i], table.rows[j]))
                later = i if table.rows[i] == r2 else j
                probs.add(
                    f"rows {r1} and {r2} are the same operating point (speed_rpm, p_suction_bar, "
                    "p_delivery_bar, T_oil_degC"
                    + (", sample" if labels is not None else "")
                    + " equal within 0.01 rpm, 0.001 bar, 0.01 degC); remove the copy, or "
                    "average repeated measurements into one row and give their spread in "
                    "flow_lpm_std / torque_Nm_std",
                    table.rows[later],
                    None,
                    table.lines[later],
                )
                reported += 1
                if reported >= MAX_REPORTED_PROBLEMS:
                    return


def _coverage_k(table: Table, probs: Problems) -> float:
    raw = table.metadata.get("sensor_error_k")
    if raw is None:
        return 1.0
    v = number(raw)
    if isinstance(v, str) or not (1.0 <= v <= 10.0):
        probs.add(
            f"metadata sensor_error_k = {raw!r}; allowed: a number in [1, 10] (the coverage "
            "factor the default sensor errors are divided by; 1 = read as standard uncertainties)",
            column="sensor_error_k",
            line=table.meta_lines["sensor_error_k"],
        )
        return 1.0
    return float(v)
