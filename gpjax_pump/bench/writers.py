"""Writing bench files that load back: the performance CSV and the ripple CSV with its sidecar.

A writer renders the file in memory, validates the text with the same parser the loader uses
(:class:`~gpjax_pump.bench.errors.BenchFileError` if it would be rejected, with the rows as
they would be in the file), and only then writes it whole or not at all
(:func:`gpjax_pump.edges.atomic_write_text`; the folder is made as needed), so a file is never
half-written and never unreadable. Numbers are written with ``repr`` so they load back bit for
bit.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import tomli_w

from ..edges import atomic_write_text
from .columns import PERFORMANCE_COLUMNS, RIPPLE_OPERATING_POINT_KEYS, unknown_name_reason
from .errors import BenchFileError
from .performance import PerformanceData, parse_performance_csv
from .ripple import RippleData, parse_ripple_csv, read_sidecar
from .table import LINE_SPLIT, META_KEY, meta_str

__all__ = ["write_performance_csv", "write_ripple_csv"]


def _metadata_lines(metadata: Mapping | None) -> list[str]:
    """``# key: value`` lines; :class:`ValueError` for a key or value the loader would misread."""
    out = []
    for key, val in (metadata or {}).items():
        key = str(key)
        text = meta_str(val)
        if not META_KEY.match(key):
            raise ValueError(
                f"metadata key {key!r}: allowed are letters, digits, '_', '.', '-' (not first)"
            )
        if LINE_SPLIT.search(text):
            raise ValueError(f"metadata {key!r}: the value must be a single line")
        out.append(f"# {key}: {text.strip()}")
    return out


def _cell(v, text: bool) -> str:
    if text:
        s = str(v)
        if any(ch in s for ch in ',"') or s != s.strip():
            s = '"' + s.replace('"', '""') + '"'
        return s
    if isinstance(v, str):
        return v.strip()
    return repr(float(v))


def _render_rows(columns: Mapping[str, Sequence], text_cols: Sequence[str]) -> list[str]:
    names = list(columns)
    cols = []
    n = None
    for name in names:
        v = columns[name]
        v = list(v) if not isinstance(v, np.ndarray) else v.tolist()
        if n is None:
            n = len(v)
        elif len(v) != n:
            raise ValueError(f"column {name!r} has {len(v)} values, {names[0]!r} has {n}")
        cols.append(v)
    lines = [",".join(names)]
    for i in range(n or 0):
        cells = (_cell(c[i], nm in text_cols) for nm, c in zip(names, cols, strict=True))
        lines.append(",".join(cells))
    return lines


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)


def write_performance_csv(
    path: str | os.PathLike,
    rows: Mapping[str, Sequence],
    metadata: Mapping[str, object] | None = None,
) -> PerformanceData:
    """Write a performance CSV: ``# key: value`` metadata lines, the header, the rows.

    Args:
        path: destination (``.csv``).
        rows: column name -> values in file units (the :data:`PERFORMANCE_COLUMNS` names, e.g.
            ``{"speed_rpm": [...], "p_suction_bar": [...], ..., "flow_lpm": [...]}``); columns
            are written in the canonical order. Numbers are written with ``repr`` so they load
            back bit for bit.
        metadata: written as comment lines (``{"synthetic": True, "seed": 3}`` ->
            ``# synthetic: true``, ``# seed: 3``); loaded back as text.

    The file is rendered and validated in memory first (:class:`BenchFileError` if the loader
    would reject it, with rows as they would be in the file), then written atomically.

    Returns:
        the :class:`PerformanceData` of the written file.
    """
    path = Path(path)
    unknown = [c for c in rows if c not in PERFORMANCE_COLUMNS]
    if unknown:
        raise BenchFileError.collect(
            [
                BenchFileError(
                    path, unknown_name_reason(c, list(PERFORMANCE_COLUMNS.values())), 1, c
                )
                for c in unknown
            ]
        )
    ordered = {c: rows[c] for c in PERFORMANCE_COLUMNS if c in rows}
    text = "\n".join([*_metadata_lines(metadata), *_render_rows(ordered, ("sample",))]) + "\n"
    data = parse_performance_csv(text, path=path)
    _write(path, text)
    return data


def write_ripple_csv(
    path: str | os.PathLike,
    time_s: Sequence[float],
    p_delivery_bar: Sequence[float],
    operating_point: Mapping[str, object],
    *,
    sensor: Mapping[str, object] | None = None,
    metadata: Mapping[str, object] | None = None,
    sidecar: bool = True,
) -> RippleData:
    """Write a ripple CSV, with the operating point in ``FILE.toml`` (default) or the header.

    ``operating_point`` holds ``speed_rpm``, ``p_suction_bar``, ``p_delivery_bar`` (mean),
    ``T_oil_degC`` and optionally ``sample``; ``sensor`` goes to the sidecar's ``[sensor]`` table
    (``sidecar=True`` only). Validated in memory first, then written atomically (sidecar first).
    With ``sidecar=False`` an existing ``FILE.toml`` is left alone and must agree.
    """
    path = Path(path)
    side = path.with_suffix(".toml")
    op = dict(operating_point)
    for key in op:
        if key not in RIPPLE_OPERATING_POINT_KEYS:
            raise BenchFileError(
                side if sidecar else path,
                unknown_name_reason(key, list(RIPPLE_OPERATING_POINT_KEYS.values()), "key"),
                column=key,
            )
    if sidecar and sensor is None:
        sensor_tbl = None
    elif not sidecar and sensor:
        raise ValueError("sensor information needs the sidecar (sidecar=True)")
    else:
        sensor_tbl = dict(sensor) if sensor else None
    meta_lines = _metadata_lines(metadata)
    side_table = None
    toml_text = None
    if sidecar:
        side_table = {k: (v if isinstance(v, str) else float(v)) for k, v in op.items()}
        if sensor_tbl:
            side_table["sensor"] = sensor_tbl
        toml_text = tomli_w.dumps(side_table)
        side_table = tomllib.loads(toml_text)
    else:
        meta_lines += _metadata_lines(
            {k: (v if isinstance(v, str) else repr(float(v))) for k, v in op.items()}
        )
        if side.is_file():
            side_table = read_sidecar(side)
    body = _render_rows({"time_s": time_s, "p_delivery_bar": p_delivery_bar}, ())
    text = "\n".join([*meta_lines, *body]) + "\n"
    data = parse_ripple_csv(text, path=path, sidecar=side_table, sidecar_path=side)
    if toml_text is not None:
        _write(side, toml_text)
    _write(path, text)
    return data
