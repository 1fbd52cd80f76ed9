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
    lines (values as text), ``comments`` the other comment lines, ``notes`` what the reader
    accepted leniently (a decimal-comma export, columns it ignored), for reports to repeat.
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
    notes: tuple[str, ...] = ()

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
            labels = tuple(table.columns[j])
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
        notes=tuple(table.notes),
    )


def _check_duplicates(table, values, labels, probs: Problems) -> None:
    keys = list(DUPLICATE_TOLERANCE)
    x = np.stack([values[c] for c in keys], axis=1)
    tol = np.asarray([DUPLICATE_TOLERANCE[c] for c in keys])
    if labels is None:
        group = np.zeros(len(x), dtype=np.int64)
    else:
        ids: dict[str, int] = {}
        group = np.fromiter((ids.setdefault(s, len(ids)) for s in labels), np.int64, len(labels))
    for later, earlier in duplicate_pairs(x, tol, group, MAX_REPORTED_PROBLEMS):
        r1, r2 = table.rows[earlier], table.rows[later]
        probs.add(
            f"rows {r1} and {r2} are the same operating point (speed_rpm, p_suction_bar, "
            "p_delivery_bar, T_oil_degC"
            + (", sample" if labels is not None else "")
            + " equal within 0.01 rpm, 0.001 bar, 0.01 degC); remove the copy, or "
            "average repeated measurements into one row and give their spread in "
            "flow_lpm_std / torque_Nm_std",
            r2,
            None,
            table.lines[later],
        )


# A point's tolerance box spans at most an eighth of a cell in each direction, so it reaches
# into at most one neighbouring cell per dimension, and only for a point near its cell's edge.
_CELL = 8.0
_EDGE = 1.0 / _CELL + 1e-6  # the margin covers rounding in x / cell
_FIRST_CHUNK = 1 << 12  # candidate pairs checked at first; the chunks double up to _MAX_CHUNK
_MAX_CHUNK = 1 << 20
_MIX = np.uint64(0x9E3779B97F4A7C15)


def _cell_keys(cells: np.ndarray, group: np.ndarray) -> np.ndarray:
    # A hash, not an exact code: a collision only adds candidates, which are checked exactly.
    k = group.astype(np.uint64)
    for d in range(cells.shape[1]):
        k = (k ^ cells[:, d].astype(np.uint64)) * _MIX
        k ^= k >> np.uint64(31)
    return k


def _sorted_unique(a: np.ndarray) -> np.ndarray:
    a = np.sort(a)
    return a[np.append(True, a[1:] != a[:-1])] if a.size else a


def duplicate_pairs(
    x: np.ndarray, tol: np.ndarray, group: np.ndarray, limit: int
) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``j < i``, of rows of ``x`` with ``|x[i] - x[j]| <= tol`` in every
    column and the same ``group``: the first ``limit`` of them ordered by ``i``, then ``j``.

    Rows are binned on a grid of cells ``_CELL * tol`` wide and compared only with the earlier
    rows of the cells their tolerance box touches, so the work grows with the number of rows and
    of near pairs, not with the square of the rows that share a value (all rows at one speed).
    """
    n, dims = x.shape
    if n < 2:
        return []
    u = x / (_CELL * tol) + 0.5
    cells = np.floor(u).astype(np.int64)
    frac = u - cells
    side = np.where(frac < _EDGE, -1, np.where(frac > 1.0 - _EDGE, 1, 0)).astype(np.int64)
    keys = _cell_keys(cells, group)
    order = np.argsort(keys, kind="stable")  # within a cell, rows stay in file order
    sorted_keys = keys[order]
    new = np.empty(n, dtype=bool)
    new[0] = True
    np.not_equal(sorted_keys[1:], sorted_keys[:-1], out=new[1:])
    rank = np.cumsum(new) - 1
    starts = np.flatnonzero(new)
    pos = np.empty(n, dtype=np.int64)
    pos[order] = np.arange(n)

    # Candidates in a row's own cell: the rows before it there.
    own_start = starts[rank[pos]]
    count = pos - own_start
    hit = np.flatnonzero(count > 0)
    qi, qlo, qcount = [hit], [own_start[hit]], [count[hit]]

    # Candidates in the neighbouring cells a row's box reaches: one batched, sorted lookup.
    near = side != 0
    q_rows, q_keys = [], []
    for mask in range(1, 1 << dims):
        use = [d for d in range(dims) if mask >> d & 1]
        rows = np.flatnonzero(near[:, use].all(axis=1))
        if rows.size:
            shifted = cells[rows]
            shifted[:, use] += side[rows][:, use]
            q_rows.append(rows)
            q_keys.append(_cell_keys(shifted, group[rows]))
    if q_rows:
        rows, q = np.concatenate(q_rows), np.concatenate(q_keys)
        by_key = np.argsort(q)
        rows, q = rows[by_key], q[by_key]
        lo = np.minimum(np.searchsorted(sorted_keys, q), n - 1)
        found = sorted_keys[lo] == q
        rows, lo = rows[found], lo[found]
        # (cell rank, row) in sorted order: where row i falls counts a cell's rows before it.
        end = np.searchsorted(rank * n + order, rank[lo] * n + rows)
        c = end - lo
        hit = c > 0
        qi.append(rows[hit])
        qlo.append(lo[hit])
        qcount.append(c[hit])

    qi = np.concatenate(qi)
    if qi.size == 0:
        return []
    by_row = np.argsort(qi, kind="stable")
    qi = qi[by_row]
    qlo = np.concatenate(qlo)[by_row]
    qcount = np.concatenate(qcount)[by_row]
    total = np.cumsum(qcount)
    last_of_row = np.append(qi[1:] != qi[:-1], True)
    # Rows are checked in file order, in chunks that end between rows: once `limit` pairs are
    # found, the first ones are complete and the rest need not be looked at.
    found_pairs: list[np.ndarray] = []
    n_found, a, chunk = 0, 0, _FIRST_CHUNK
    while a < qi.size:
        done = total[a - 1] if a else 0
        b = max(int(np.searchsorted(total, done + chunk, side="right")), a + 1)
        while b < qi.size and not last_of_row[b - 1]:
            b += 1
        cnt = qcount[a:b]
        i = np.repeat(qi[a:b], cnt)
        j = order[np.repeat(qlo[a:b] - (np.cumsum(cnt) - cnt), cnt) + np.arange(i.size)]
        same = np.all(np.abs(x[i] - x[j]) <= tol, axis=1) & (group[i] == group[j])
        if same.any():
            found_pairs.append(_sorted_unique(i[same] * n + j[same]))
            n_found += found_pairs[-1].size
            if n_found >= limit:
                break
        a, chunk = b, min(2 * chunk, _MAX_CHUNK)
    if not found_pairs:
        return []
    pairs = _sorted_unique(np.concatenate(found_pairs))[:limit]
    return [(int(p // n), int(p % n)) for p in pairs]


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
