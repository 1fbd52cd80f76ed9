"""The generic reader of the bench CSV files: text, metadata lines, header, cells, numbers.

A bench CSV is UTF-8 text (a byte-order mark allowed, any line ending): optional
``# key: value`` metadata lines and free ``#`` comments before the header, the header naming the
columns, then one row per line, comma-separated, quoted cells allowed but not across lines.
:func:`parse_table` splits the text and reports every structural problem with its row (header =
row 1) and physical line; :func:`numeric_column` reads a column as finite numbers in its range.
What the columns mean is the formats' business (:mod:`.performance`, :mod:`.ripple`).

Two habits of bench software are read rather than refused, each said in the table's ``notes``:

* a header split by ``;`` and not by ``,`` marks the spreadsheet export of a decimal-comma locale:
  cells are split at ``;`` and ``,`` is their decimal point (a cell that mixes ``.`` and ``,``, or
  whose ``.`` could be a thousands separator, is refused as ambiguous);
* a column whose name resembles no bench column (a time stamp, an operator, a channel the model
  does not use) is ignored. A name close to a bench column's (``torqe_Nm``, ``speed_rps``) is
  still an error, since it is most likely that column misspelt or in the wrong unit.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..edges.problems import MAX_REPORTED_PROBLEMS, Problems
from .columns import ColumnSpec, unknown_name
from .errors import BenchFileError

__all__ = [
    "LINE_SPLIT",
    "META",
    "META_KEY",
    "Table",
    "freeze",
    "meta_str",
    "number",
    "numeric_column",
    "parse_table",
    "read_text",
    "split_cells",
]

LINE_SPLIT = re.compile(r"\r\n|\r|\n")
META = re.compile(r"#\s*([A-Za-z_][A-Za-z0-9_.\-]*)\s*:(.*)$")
META_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")


def read_text(path: Path) -> str:
    """The text of a bench file; :class:`BenchFileError` for a file that is missing, cannot be
    read or is not UTF-8 (naming the line of the first bad byte)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError as e:
        raise BenchFileError(path, "file not found") from e
    except IsADirectoryError as e:
        raise BenchFileError(path, "is a folder, not a file") from e
    except OSError as e:
        raise BenchFileError(path, f"cannot read the file ({e.strerror or e})") from e
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise BenchFileError(
            path, "the file is not valid UTF-8 text; save it as UTF-8 (CSV UTF-8)", line=line
        ) from e


def split_cells(line: str, sep: str = ",") -> list[str]:
    """Cells of one physical line (quoted cells allowed, but not across lines); stripped."""
    if '"' not in line:
        return [c.strip() for c in line.split(sep)]
    return [c.strip() for c in next(csv.reader([line], strict=True, delimiter=sep))]


@dataclasses.dataclass
class Table:
    """A CSV split into its parts: the cells as text, not yet read as numbers."""

    header: list[str]
    header_line: int  # 1-based physical line
    columns: list[list[str]]  # the cells of each header column, one a data row
    rows: list[int]  # spreadsheet row of each data row (header = 1)
    lines: list[int]  # physical line of each data row
    metadata: dict[str, str]
    meta_lines: dict[str, int]
    comments: list[str]
    suggested: set[str]
    separator: str = ","  # ";": a decimal-comma export, whose cells use ',' as decimal point
    ignored: list[str] = dataclasses.field(default_factory=list)  # unknown columns, dropped
    notes: list[str] = dataclasses.field(default_factory=list)  # what was read leniently, why


def parse_table(
    text: str, path: Path | None, specs: Mapping[str, ColumnSpec], probs: Problems
) -> Table | None:
    """Split ``text`` into metadata, header and rows; structural problems go to ``probs``.

    Returns ``None`` when the structure is too broken to look at cells.
    """
    lines = LINE_SPLIT.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    metadata: dict[str, str] = {}
    meta_lines: dict[str, int] = {}
    comments: list[str] = []
    h = None
    for i, raw in enumerate(lines):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = META.match(s)
            if m:
                key, value = m.group(1), m.group(2).strip()
                if key in metadata and metadata[key] != value:
                    probs.add(
                        f"metadata key {key!r} is given twice with different values "
                        f"(line {meta_lines[key]}: {metadata[key]!r}, here: {value!r}); keep one",
                        line=i + 1,
                        column=key,
                    )
                elif key not in metadata:
                    metadata[key] = value
                    meta_lines[key] = i + 1
            else:
                c = s[1:].strip()
                if c:
                    comments.append(c)
            continue
        h = i
        break
    example = ",".join(specs) if len(specs) <= 2 else ",".join([*list(specs)[:5], "..."])
    if h is None:
        what = "empty" if not any(x.strip() for x in lines) else "only comment lines"
        probs.add(f"the file is {what}: expected a header line naming the columns, e.g. {example}")
        return None

    hline = h + 1
    notes: list[str] = []
    sep = ","
    try:
        header = split_cells(lines[h])
        if len(header) == 1 and ";" in header[0]:
            sep = ";"
            header = split_cells(lines[h], sep)
            notes.append(
                "the header is split by ';': read as a decimal-comma export (cells split at ';', "
                "',' read as the decimal point)"
            )
    except csv.Error as e:
        probs.add(f"cannot split the header into cells ({e})", row=1, line=hline)
        return None
    if len(header) == 1 and "\t" in header[0]:
        probs.add(
            "the header has a single column: the file seems to use a tab as separator; "
            "bench files are comma-separated (use '.' as decimal point), or ';'-separated with "
            "decimal commas",
            row=1,
            line=hline,
        )
        return None

    if len(header) == 1 and META.match("#" + header[0]) and header[0] not in specs:
        probs.add(
            f"this line should be the header but looks like a metadata line ({header[0][:40]!r}) "
            "without its leading '#'; metadata lines start with '# key: value'",
            row=1,
            line=hline,
        )
        return None
    if sum(isinstance(number(c), float) for c in header) > len(header) // 2:
        probs.add(
            "this line should be the header but holds numbers; the first line after the '#' "
            f"comments must name the columns, e.g. {example}",
            row=1,
            line=hline,
        )
        return None

    seen: dict[str, int] = {}
    suggested: set[str] = set()  # columns an unknown-column message already points to
    ignored: list[int] = []
    broken = False
    for j, name in enumerate(header):
        if not name:
            probs.add(
                f"column {j + 1} of the header has no name (a stray comma?); "
                "every column needs one of: " + ", ".join(specs),
                row=1,
                line=hline,
            )
            broken = True
        elif name in seen:
            probs.add(
                f"column name appears twice (columns {seen[name] + 1} and {j + 1}); "
                "each column may appear once",
                row=1,
                column=name,
                line=hline,
            )
            broken = True
        else:
            seen[name] = j
            if name not in specs:
                reason, meant = unknown_name(name, list(specs.values()))
                if meant is None:
                    ignored.append(j)
                else:
                    probs.add(reason, row=1, column=name, line=hline)
                    suggested.add(meant)

    plain = _plain_rows(lines, h, header, sep)
    if plain is None:
        plain = _read_rows(lines, h, header, probs, sep)
    columns, rows, rlines = plain
    if broken:
        return None
    if ignored:
        names = [header[j] for j in ignored]
        notes.append(
            f"ignored {len(names)} column(s) that are not bench columns: "
            + ", ".join(repr(n) for n in names)
        )
        header = [c for j, c in enumerate(header) if j not in ignored]
        columns = [c for j, c in enumerate(columns) if j not in ignored]
    if not rows and not any(p.row is not None and p.row > 1 for p in probs.items):
        probs.add(
            "the file has a header but no data rows; add at least one row below the header",
            row=1,
            line=hline,
        )
    dropped = [n for n in seen if n not in header]
    return Table(
        header,
        hline,
        columns,
        rows,
        rlines,
        metadata,
        meta_lines,
        comments,
        suggested,
        separator=sep,
        ignored=dropped,
        notes=notes,
    )


def _read_rows(lines: list[str], h: int, header: list[str], probs: Problems, sep: str = ","):
    """The data rows after header line ``h``, one by one, each problem of a row to ``probs``:
    ``(columns, rows, lines)`` of the rows that are fit to read."""
    cells: list[list[str]] = []
    rows: list[int] = []
    rlines: list[int] = []
    n = len(header)
    for i in range(h + 1, len(lines)):
        raw = lines[i]
        row, lno = i - h + 1, i + 1
        if not raw.strip():
            continue
        if probs.full():
            break
        if raw.lstrip().startswith("#"):
            probs.add(
                "comment lines are allowed only before the header; delete it or move it to the top",
                row=row,
                line=lno,
            )
            continue
        try:
            c = split_cells(raw, sep)
        except csv.Error as e:
            probs.add(
                f"cannot split the row into cells ({e}); quotes must be balanced and a quoted "
                "cell may not span lines",
                row=row,
                line=lno,
            )
            continue
        if c == header:
            probs.add(
                "the row repeats the header (were two files pasted together?); keep one header",
                row=row,
                line=lno,
            )
            continue
        if len(c) != n:
            probs.add(
                f"the row has {len(c)} cells but the header has {n} columns; "
                "every row needs one cell per column",
                row=row,
                line=lno,
            )
            continue
        cells.append(c)
        rows.append(row)
        rlines.append(lno)
    columns = [list(c) for c in zip(*cells, strict=True)] if cells else [[] for _ in header]
    return columns, rows, rlines


_SPACE = re.compile(r"[^\S\r\n]")
_ASCII_SPACES = " \t\x0b\x0c\x1c\x1d\x1e\x1f"


def _has_space(text: str) -> bool:
    """Whether ``text`` holds a character ``str.strip`` removes, other than line breaks."""
    if text.isascii():  # a few scans for single characters, far faster than the regex
        return any(c in text for c in _ASCII_SPACES)
    return _SPACE.search(text) is not None


def _plain_rows(lines: list[str], h: int, header: list[str], sep: str = ","):
    """The data rows after header line ``h`` when every one is plain (no quote, no comment, one
    cell per column, no repeated header): ``(columns, rows, lines)`` as :func:`_read_rows`
    would give them, else ``None``.

    Split in one go, without a list per row, since a file of a million rows would spend most of
    its load time building and garbage-collecting those lists.
    """
    body = lines[h + 1 :]
    text = "\n".join(body)
    if '"' in text or "#" in text:  # quoted cells and comment lines are read row by row
        return None
    spaces = _has_space(text)
    keep = [k for k, raw in enumerate(body) if (raw.strip() if spaces else raw)]
    kept = [body[k] for k in keep]
    n = len(header)
    if any(raw.count(sep) != n - 1 for raw in kept):
        return None
    flat = sep.join(kept).split(sep) if kept else []
    if spaces:
        flat = [c.strip() for c in flat]
    columns = [flat[j::n] for j in range(n)]
    if header[0] in columns[0]:
        for k, c in enumerate(columns[0]):
            if c == header[0] and all(columns[j][k] == header[j] for j in range(n)):
                return None  # a repeated header, which the row-by-row reading reports
    return columns, [k + 2 for k in keep], [k + h + 2 for k in keep]


def number(cell: str) -> float | str:
    """A finite float, or the reason why ``cell`` is not one."""
    if cell == "":
        return "empty cell; every cell of a present column must hold a number"
    try:
        v = float(cell)
    except ValueError:
        shown = cell if len(cell) <= 40 else cell[:37] + "..."
        if re.fullmatch(r"[+-]?[1-9]\d{0,2},\d{3}", cell):
            # "1,500" is 1500 with a thousands separator or 1.5 with a decimal comma: a hint
            # toward either could turn the cell into the wrong number, so ask.
            decimal = cell.replace(",", ".").rstrip("0").rstrip(".")
            return (
                f"{shown!r} is ambiguous: ',' may be a thousands separator or a decimal comma; "
                f"write {cell.replace(',', '')} or {decimal}, whichever is meant"
            )
        if re.fullmatch(r"[+-]?[1-9]\d{0,2}(?:,\d{3})+(?:\.\d*)?", cell):
            return (
                f"{shown!r} is not a number (',' looks like a thousands separator; "
                f"write {cell.replace(',', '')})"
            )
        extra = " (use '.' as decimal point)" if re.fullmatch(r"[+-]?\d+,\d+", cell) else ""
        return f"{shown!r} is not a number{extra}"
    if math.isnan(v):
        return "NaN is not allowed; a value must be measured (write partial data as a second file)"
    if math.isinf(v):
        return f"{cell!r} is not a finite number"
    return v


_THOUSANDS_DOT = re.compile(r"[+-]?[1-9]\d{0,2}(?:\.\d{3})+")


def _decimal_comma(cells: list[str], table: Table, name: str, probs: Problems) -> list[str]:
    """The cells of a decimal-comma export with '.' as decimal point; an ambiguous cell is a
    problem and becomes empty text (not read further)."""
    out = []
    for k, c in enumerate(cells):
        if "." in c and ("," in c or _THOUSANDS_DOT.fullmatch(c)):
            what = "mixes '.' and ','" if "," in c else "has a '.' that may separate thousands"
            probs.add(
                f"{c!r} {what} in a ';'-separated file, where ',' is the decimal point; write the "
                "number without a thousands separator",
                table.rows[k],
                name,
                table.lines[k],
            )
            out.append("\x00")
        else:
            out.append(c.replace(",", "."))
    return out


def numeric_column(table: Table, j: int, spec: ColumnSpec, probs: Problems) -> np.ndarray | None:
    """Column ``j`` as floats in file units, range-checked; ``None`` if any cell is bad."""
    strs = table.columns[j]
    if table.separator == ";":
        strs = _decimal_comma(strs, table, spec.name, probs)
        if "\x00" in strs:
            return None
    try:
        vals = np.asarray(strs, dtype=np.float64)
        clean = bool(np.isfinite(vals).all())
    except ValueError:
        clean = False
    if not clean:  # slow path: say what is wrong with each bad cell
        parsed = []
        for k, cell in enumerate(strs):
            v = number(cell)
            if isinstance(v, str):
                probs.add(v, table.rows[k], spec.name, table.lines[k])
                if probs.full():
                    return None
                parsed.append(math.nan)
            else:
                parsed.append(v)
        vals = np.asarray(parsed, dtype=np.float64)
        if not np.isfinite(vals).all():
            return None
    inside = spec.in_range(vals)
    if not inside.all():
        for k in np.flatnonzero(~inside)[:MAX_REPORTED_PROBLEMS]:
            extra = ""
            if spec.name == "speed_rpm" and vals[k] <= 0:
                extra = " (speed is a magnitude; the rotation sense belongs to the pump file)"
            probs.add(
                f"{spec.name} = {strs[k]} is out of range; allowed: {spec.allowed()}{extra}",
                table.rows[k],
                spec.name,
                table.lines[k],
            )
        return None
    return vals


def freeze(a: np.ndarray) -> np.ndarray:
    """A read-only float64 copy."""
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def meta_str(v) -> str:
    """A metadata value as text, booleans spelled as in TOML."""
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)
