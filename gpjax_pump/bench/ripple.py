"""The pressure-ripple CSV: a delivery-pressure time history at one operating point.

The file holds exactly the columns ``time_s, p_delivery_bar``
(:data:`~gpjax_pump.bench.columns.RIPPLE_COLUMNS`), sampled regularly (at least
:data:`RIPPLE_MIN_SAMPLES` samples, jitter below :data:`RIPPLE_MAX_JITTER`). The operating point
(:data:`~gpjax_pump.bench.columns.RIPPLE_OPERATING_POINT_KEYS`) is in a sidecar ``FILE.toml``
next to the CSV or in ``# speed_rpm: 2000`` header comments, or both where they agree. The
record's mean must match the stated mean delivery pressure within the sensor's tolerance
(:func:`mean_tolerance_bar`), so that a record filed under another operating point is caught.
:func:`load_ripple_csv` returns :class:`RippleData` or raises
:class:`~gpjax_pump.bench.errors.BenchFileError` listing every problem of the CSV and sidecar.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import tomllib
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..edges.problems import Problems
from .columns import (
    P_DELIVERY,
    P_DELIVERY_RIPPLE,
    P_SUCTION,
    RIPPLE_COLUMNS,
    RIPPLE_OPERATING_POINT_KEYS,
    RIPPLE_SIDECAR_KEYS,
    SPEED,
    T_OIL,
    unknown_name_reason,
)
from .errors import BenchFileError, file_problems
from .table import Table, freeze, meta_str, number, numeric_column, parse_table, read_text

__all__ = [
    "RIPPLE_MAX_JITTER",
    "RIPPLE_MEAN_TOLERANCE_BAR",
    "RIPPLE_MEAN_TOLERANCE_REL",
    "RIPPLE_MIN_SAMPLES",
    "RippleData",
    "load_ripple_csv",
    "mean_tolerance_bar",
    "parse_ripple_csv",
    "read_sidecar",
    "sensor_problems",
]

RIPPLE_MIN_SAMPLES = 64
RIPPLE_MEAN_TOLERANCE_BAR = 3.0
"""Default allowed difference of a record's mean from the stated mean delivery pressure, at
least: the 3 bar of the bench's mean-pressure sensor (0.5 % of 600 bar, thesis Table 16)."""
RIPPLE_MEAN_TOLERANCE_REL = 0.02
"""... or this fraction of the stated pressure where that is larger (a dynamic transducer's
offset grows with the pressure)."""
RIPPLE_MAX_JITTER = 1e-3
"""Largest allowed ``|dt_i / median(dt) - 1|`` of a ripple time history."""


@dataclasses.dataclass(frozen=True, eq=False, repr=False)
class RippleData:
    """A validated delivery-pressure time history at one operating point, in SI.

    ``time`` s (as in the file, strictly increasing, regular), ``p_delivery`` Pa gauge
    (instantaneous), ``sample_rate_hz`` = 1 / median interval. Operating point: ``speed`` rad/s,
    ``p_suction`` Pa, ``p_delivery_mean`` Pa (the mean-pressure sensor), ``T_oil`` K, ``sample``
    label or ``None``; ``sensor`` is the sidecar's free-form ``[sensor]`` table.
    ``operating_point_source`` is ``"sidecar"``, ``"header"`` or ``"both"``; ``notes`` what the
    reader accepted leniently (a decimal-comma export, columns it ignored).
    """

    path: Path | None
    sidecar_path: Path | None
    time: np.ndarray
    p_delivery: np.ndarray
    sample_rate_hz: float
    speed: float
    p_suction: float
    p_delivery_mean: float
    T_oil: float
    sample: str | None
    sensor: Mapping[str, object]
    metadata: Mapping[str, str]
    comments: tuple[str, ...]
    operating_point_source: str
    first_row: int
    first_line: int
    notes: tuple[str, ...] = ()

    def n_samples(self) -> int:
        return int(self.time.shape[0])

    def duration_s(self) -> float:
        return float(self.time[-1] - self.time[0])

    def is_synthetic(self) -> bool:
        return self.metadata.get("synthetic", "").strip().lower() in ("true", "yes", "1")

    def operating_point_file_units(self) -> dict[str, float | str]:
        """The operating point in file units (``p_delivery_bar`` is the mean), as in the file."""
        op: dict[str, float | str] = {
            "speed_rpm": SPEED.from_si(self.speed),
            "p_suction_bar": P_SUCTION.from_si(self.p_suction),
            "p_delivery_bar": P_DELIVERY.from_si(self.p_delivery_mean),
            "T_oil_degC": T_OIL.from_si(self.T_oil),
        }
        if self.sample is not None:
            op["sample"] = self.sample
        return op

    def __repr__(self) -> str:
        op = ", ".join(
            f"{k}={v:g}" if isinstance(v, float) else f"{k}={v!r}"
            for k, v in self.operating_point_file_units().items()
        )
        return (
            f"RippleData(path={str(self.path)!r}, n_samples={self.n_samples()}, "
            f"sample_rate_hz={self.sample_rate_hz:.6g}, {op})"
        )


def load_ripple_csv(path: str | os.PathLike) -> RippleData:
    """Load and validate a ripple CSV and its operating point (``FILE.toml`` and/or header).

    Raises:
        BenchFileError: listing every problem found (CSV and sidecar).
    """
    path = Path(path)
    text = read_text(path)
    side = path.with_suffix(".toml")
    sidecar = None
    if side.is_file():
        sidecar = read_sidecar(side)
    elif side.exists():
        raise BenchFileError(side, "the sidecar path exists but is not a file")
    return parse_ripple_csv(text, path=path, sidecar=sidecar, sidecar_path=side)


def read_sidecar(side: Path) -> dict:
    """The table of a sidecar file; :class:`BenchFileError` where it is not TOML."""
    text = read_text(side)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise BenchFileError(side, f"not valid TOML ({e})") from e
    except RecursionError:
        reason = "arrays or tables nested too deeply"
    except ValueError:
        # tomllib reads an integer with int(), which refuses one of more digits than this.
        reason = f"an integer of more than {sys.get_int_max_str_digits()} digits"
    raise BenchFileError(side, f"not valid TOML ({reason})")


def parse_ripple_csv(
    text: str,
    path: str | os.PathLike | None = None,
    sidecar: Mapping | None = None,
    sidecar_path: str | os.PathLike | None = None,
) -> RippleData:
    """:func:`load_ripple_csv` on text in memory; ``sidecar`` is the parsed TOML table or None."""
    path = None if path is None else Path(path)
    side_path = None if sidecar_path is None else Path(sidecar_path)
    if side_path is None and sidecar is not None:
        side_path = None if path is None else path.with_suffix(".toml")
    probs = file_problems(path)
    table = parse_table(text, path, RIPPLE_COLUMNS, probs)
    t = p = rate = None

    op_values, op_source, sensor, side_meta = _ripple_operating_point(
        table, sidecar, path, side_path, probs
    )

    if table is not None:
        for name, spec in RIPPLE_COLUMNS.items():
            if name not in table.header and name not in table.suggested:
                probs.add(
                    f"required column {name!r} is missing ({spec.quantity} in {spec.unit_text}); "
                    "a ripple file has exactly the columns time_s, p_delivery_bar",
                    row=1,
                    line=table.header_line,
                )
        cols = {}
        for j, name in enumerate(table.header):
            if name in RIPPLE_COLUMNS and not probs.full():
                cols[name] = numeric_column(table, j, RIPPLE_COLUMNS[name], probs)
        t, p = cols.get("time_s"), cols.get("p_delivery_bar")
        n = len(table.rows)
        if n and n < RIPPLE_MIN_SAMPLES:
            probs.add(
                f"only {n} samples; a ripple record needs at least {RIPPLE_MIN_SAMPLES}",
                row=table.rows[-1],
                line=table.lines[-1],
            )
        rate = _check_time(table, t, probs) if t is not None and n >= 2 else None
        if p is not None:
            _check_mean(p, op_values, sensor, table, side_path, probs)

    probs.raise_if_any()
    if table is None or t is None or p is None or rate is None:  # pragma: no cover
        raise AssertionError("ripple validation passed without data")
    meta = dict(table.metadata)
    for key in RIPPLE_OPERATING_POINT_KEYS:
        meta.pop(key, None)
    for key, val in side_meta.items():
        meta.setdefault(key, val)
    return RippleData(
        path=path,
        sidecar_path=side_path if sidecar is not None else None,
        time=freeze(t),
        p_delivery=freeze(P_DELIVERY_RIPPLE.to_si(p)),
        sample_rate_hz=rate,
        speed=float(SPEED.to_si(op_values["speed_rpm"])),
        p_suction=float(P_SUCTION.to_si(op_values["p_suction_bar"])),
        p_delivery_mean=float(P_DELIVERY.to_si(op_values["p_delivery_bar"])),
        T_oil=float(T_OIL.to_si(op_values["T_oil_degC"])),
        sample=op_values.get("sample"),
        sensor=MappingProxyType(dict(sensor)),
        metadata=MappingProxyType(meta),
        comments=tuple(table.comments),
        operating_point_source=op_source,
        first_row=table.rows[0],
        first_line=table.lines[0],
        notes=tuple(table.notes),
    )


def _ripple_operating_point(table, sidecar, path, side_path, probs: Problems):
    """Merge and check the operating point from header comments and the sidecar table."""
    side_name = "the sidecar" if side_path is None else str(side_path.name)
    header_op: dict[str, object] = {}
    header_lines: dict[str, int] = {}
    if table is not None:
        for key in RIPPLE_OPERATING_POINT_KEYS:
            if key in table.metadata:
                spec = RIPPLE_OPERATING_POINT_KEYS[key]
                raw = table.metadata[key]
                line = table.meta_lines[key]
                if spec.kind == "str":
                    if raw:
                        header_op[key] = raw
                    else:
                        probs.add(f"empty header comment {key}; it must be {spec.allowed()}",
                                  column=key, line=line)  # fmt: skip
                    continue
                v = number(raw)
                if isinstance(v, str):
                    probs.add(f"header comment {key}: {v}; allowed: {spec.allowed()}",
                              column=key, line=line)  # fmt: skip
                else:
                    header_op[key] = v
                    header_lines[key] = line

    side_op: dict[str, object] = {}
    sensor: Mapping = {}
    side_meta: dict[str, str] = {}
    if sidecar is not None:
        if not isinstance(sidecar, Mapping):
            probs.add("the sidecar must be a TOML table", path=side_path)
            sidecar = {}
        for key, val in sidecar.items():
            if key not in RIPPLE_SIDECAR_KEYS:
                specs = [*RIPPLE_OPERATING_POINT_KEYS.values()]
                reason = unknown_name_reason(str(key), specs, what="key")
                if "did you mean" not in reason and "must be given" not in reason:
                    reason = f"unknown key; allowed: {', '.join(RIPPLE_SIDECAR_KEYS)}"
                probs.add(reason, column=str(key), path=side_path)
                continue
            if key == "sensor":
                if isinstance(val, Mapping):
                    sensor = val
                    for skey, reason in sensor_problems(val):
                        probs.add(reason, column=f"sensor.{skey}", path=side_path)
                else:
                    probs.add("'sensor' must be a table ([sensor] with free-form keys)",
                              column=key, path=side_path)  # fmt: skip
                continue
            if key == "metadata":
                if isinstance(val, Mapping) and all(
                    isinstance(x, str | int | float | bool) for x in val.values()
                ):
                    side_meta = {str(a): meta_str(b) for a, b in val.items()}
                else:
                    probs.add("'metadata' must be a table of plain values (text, numbers, "
                              "true/false)", column=key, path=side_path)  # fmt: skip
                continue
            spec = RIPPLE_OPERATING_POINT_KEYS[key]
            if spec.kind == "str":
                if isinstance(val, str) and val:
                    side_op[key] = val
                else:
                    probs.add(f"{key} must be {spec.allowed()} (a TOML string)",
                              column=key, path=side_path)  # fmt: skip
            elif not _is_number(val):
                probs.add(f"{key} = {_shown(val)}; allowed: {spec.allowed()}", column=key,
                          path=side_path)  # fmt: skip
            else:
                side_op[key] = float(val)

    if table is not None and table.metadata and side_meta:
        for key, val in side_meta.items():
            if key in table.metadata and table.metadata[key] != val:
                probs.add(
                    f"metadata {key!r} disagrees: header comment says {table.metadata[key]!r}, "
                    f"{side_name} says {val!r}; make them equal or keep one",
                    column=key,
                    line=table.meta_lines[key],
                )

    if sidecar is None and not header_op:
        if table is not None or not probs:
            where = "FILE.toml" if side_path is None else str(side_path)
            probs.add(
                f"no operating point: write {where} next to the CSV with speed_rpm, "
                "p_suction_bar, p_delivery_bar (mean, gauge) and T_oil_degC, or put "
                "'# speed_rpm: 2000'-style comment lines before the header"
            )
        return {}, "none", sensor, side_meta

    for key in header_op.keys() & side_op.keys():
        a, b = header_op[key], side_op[key]
        same = a == b if isinstance(a, str) else math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
        if not same:
            probs.add(
                f"the operating point disagrees: header comment says {key}: {a!r}, {side_name} "
                f"says {key} = {b!r}; make them equal or give the operating point in one place",
                column=key,
                line=header_lines.get(key) or (table.meta_lines.get(key) if table else None),
            )
    merged = {**side_op, **header_op}
    source = "both" if (side_op and header_op) else ("sidecar" if sidecar is not None else "header")
    for key, spec in RIPPLE_OPERATING_POINT_KEYS.items():
        if key == "sample":
            continue
        if key not in merged:
            if not any(p.column == key for p in probs.items):
                probs.add(
                    f"the operating point lacks {key} ({spec.quantity} in {spec.unit_text}); "
                    f"give it in {side_name} or as a '# {key}: ...' comment line before the header",
                    column=key,
                )
            continue
        v = merged[key]
        if not spec.in_range(np.asarray(v)):
            probs.add(f"operating point {key} = {v:g} is out of range; allowed: {spec.allowed()}",
                      column=key, path=path if key in header_op else side_path)  # fmt: skip
    ps, pd = merged.get("p_suction_bar"), merged.get("p_delivery_bar")
    if isinstance(ps, float) and isinstance(pd, float) and pd < ps:
        probs.add(
            f"operating point p_delivery_bar = {pd:g} bar (mean) is below p_suction_bar = "
            f"{ps:g} bar; delivery pressure must not be below suction pressure",
            column="p_delivery_bar",
        )
    return merged, source, sensor, side_meta


def mean_tolerance_bar(stated_bar: float, sensor: Mapping) -> tuple[float, str]:
    """How far a record's mean may lie from the stated mean delivery pressure, and why: the
    sidecar's ``[sensor] mean_tolerance_bar``, else its ``error_percent_fs`` of ``range_bar``,
    else :data:`RIPPLE_MEAN_TOLERANCE_BAR` or :data:`RIPPLE_MEAN_TOLERANCE_REL` of the
    reading, whichever is larger. Call it on a ``sensor`` that :func:`sensor_problems` passed."""
    if "mean_tolerance_bar" in sensor:
        return float(sensor["mean_tolerance_bar"]), "[sensor] mean_tolerance_bar"
    if "error_percent_fs" in sensor:
        tol = float(sensor["error_percent_fs"]) / 100.0 * float(sensor["range_bar"])
        return tol, "[sensor] error_percent_fs of range_bar"
    tol = max(RIPPLE_MEAN_TOLERANCE_BAR, RIPPLE_MEAN_TOLERANCE_REL * abs(stated_bar))
    return tol, (
        f"the default: the larger of {RIPPLE_MEAN_TOLERANCE_BAR:g} bar and "
        f"{100 * RIPPLE_MEAN_TOLERANCE_REL:g} % of the stated pressure; state the sensor's in "
        "the sidecar as [sensor] mean_tolerance_bar"
    )


def sensor_problems(sensor: Mapping) -> list[tuple[str, str]]:
    """``(key, reason)`` for each ``[sensor]`` key that states the accuracy unusably."""
    out = []
    for key in ("mean_tolerance_bar", "error_percent_fs", "range_bar"):
        if key in sensor and not (_is_number(sensor[key]) and sensor[key] > 0):
            out.append((key, f"[sensor] {key} = {_shown(sensor[key])}; allowed: a number > 0"))
    if "error_percent_fs" in sensor and "range_bar" not in sensor:
        out.append(
            (
                "error_percent_fs",
                "[sensor] error_percent_fs needs range_bar (the full scale it is a percentage "
                "of) in the same table",
            )
        )
    return out


def _check_mean(p, op_values, sensor, table: Table, side_path, probs: Problems) -> None:
    """The record's mean against the stated mean delivery pressure (another sensor's reading of
    the same pressure), which a file holding another operating point's record would miss."""
    stated = op_values.get("p_delivery_bar")
    if not isinstance(stated, float) or any(q.column == "p_delivery_bar" for q in probs.items):
        return
    if not p.size or sensor_problems(sensor):  # already reported
        return
    mean = float(np.mean(p))
    tol, why = mean_tolerance_bar(stated, sensor)
    if abs(mean - stated) > tol:
        if "p_delivery_bar" in table.metadata:
            where = f"the header comment says p_delivery_bar: {table.metadata['p_delivery_bar']}"
        else:
            side = "the sidecar" if side_path is None else side_path.name
            where = f"{side} says p_delivery_bar = {stated:g}"
        probs.add(
            f"the record's mean delivery pressure is {mean:.6g} bar but {where} (mean, gauge); "
            f"they differ by {abs(mean - stated):.3g} bar, more than the tolerance of {tol:g} bar "
            f"({why}); is the record from another operating point?",
            column="p_delivery_bar",
        )


def _shown(v) -> str:
    """A sidecar value for a message: its repr, cut to one readable line."""
    text = repr(v)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(v) -> bool:
    """A finite number that converts to a float (TOML integers have no size limit)."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _report_intervals(table: Table, probs: Problems, ks: np.ndarray, message, summary) -> None:
    """One problem per interval ``k`` (on the row that ends it) for the first five of ``ks``,
    then ``summary`` when there are more."""
    for k in ks[:5]:
        probs.add(message(k), table.rows[k + 1], "time_s", table.lines[k + 1])
    if ks.size > 5:
        probs.add(summary, column="time_s")


def _check_time(table: Table, t: np.ndarray, probs: Problems) -> float | None:
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        _report_intervals(
            table, probs, back,
            lambda k: f"time_s = {t[k + 1]:.9g} is not after the previous row's {t[k]:.9g}; "
            "time must be strictly increasing (sort the rows, remove repeated samples)",
            f"time_s decreases or repeats at {back.size} rows in all; only the first 5 are listed",
        )  # fmt: skip
        return None
    med = float(np.median(dt))
    rate = 1.0 / med
    jitter = np.abs(dt / med - 1.0)
    bad = np.flatnonzero(jitter > RIPPLE_MAX_JITTER)
    if bad.size:
        _report_intervals(
            table, probs, bad,
            lambda k: f"irregular sampling: interval from the previous row is {dt[k]:.6g} s but "
            f"the median interval is {med:.6g} s (found rate {rate:.6g} Hz), relative jitter "
            f"{jitter[k]:.2g}; it must stay below {RIPPLE_MAX_JITTER:g} (resample the record, "
            "or write time with more digits)",
            f"irregular sampling at {bad.size} of {dt.size} intervals in all (found rate "
            f"{rate:.6g} Hz); only the first 5 are listed",
        )  # fmt: skip
        return None
    return rate
