"""Housing bore profiles as data: a radius table per gear over the housing's arc, and its file.

A worn (run-in) or measured housing is no longer a circle. Its profile is a table of the bore
radius against the angle theta about each bore centre, for both gears, read from a CSV file that
a pump file names with ``housing.bore_profile_file`` (relative to the pump file)::

    theta_deg,radius_driving_mm,radius_driven_mm
    0.0,18.6843,18.6879
    0.25,18.6841,18.6877
    ...

theta = 0 is where the housing profile starts on the suction side (the thesis's Fig. 95) and
theta grows in each gear's sense of rotation, through the wall to the delivery side: for the
driving gear (gear 1, below) counter-clockwise from the angle ``pi/2 + suction_wall_end``, for
the driven gear (gear 2, above) clockwise from ``3 pi/2 - suction_wall_end``, so that the two
columns of a symmetric housing are equal. The rows must cover at least the housing arc,
``0 .. 360 - delivery_wall_end - suction_wall_end`` degrees; a wider range (down to -360,
up to +360) is accepted, and only the rows that bracket the arc are kept. Every radius must be
at least the gears' tip radius (a tip circle on its centre clears the bore) and at most a
millimetre above it.

Every problem names the file, the row (header = row 1, as in a spreadsheet), the physical line
and the column; a file's problems are reported together, before any work starts.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from .. import units as u
from ..edges import atomic_write_text
from ..edges.problems import MAX_REPORTED_PROBLEMS
from .errors import PumpFileError

__all__ = [
    "COLUMNS",
    "MAX_WEAR",
    "BoreProfile",
    "ProfileFileError",
    "bore_profile_text",
    "check_profile",
    "circular_profile",
    "read_bore_profile",
    "write_bore_profile",
]

Array = jax.Array

COLUMNS = ("theta_deg", "radius_driving_mm", "radius_driven_mm")
KEY = "housing.bore_profile_file"
# A bore more than this above the tip circle is not a clearance but a typo (a diameter written
# as a radius, metres for millimetres); the schema's tip clearance stops at the same 1 mm.
MAX_WEAR = 1.0 * u.MM
# theta within this of the arc's ends counts as covering it (files print a few decimals).
COVER_TOLERANCE_DEG = 1e-6


class BoreProfile(eqx.Module):
    """The housing bore of both gears as radius tables, in SI.

    Attributes:
        theta: (K,) increasing angles (rad) from the start of the housing profile on the
            suction side, in each gear's sense of rotation (see the module docstring).
        radius: (2, K) bore radius (m) of the driving gear (row 0) and the driven gear (row 1)
            at ``theta``.
    """

    theta: Array
    radius: Array


class ProfileFileError(PumpFileError):
    """A bore-profile file that cannot be used: each problem names the file, row, column.

    A :class:`~gpjax_pump.pump.errors.PumpFileError` (the pump file's key
    ``housing.bore_profile_file`` is the key), so every caller that handles bad pump files
    handles it, with the location of a table cell besides: ``path``, ``row`` (header = 1),
    ``column`` and ``line`` (the physical line), each ``None`` where it does not apply.
    """

    def __init__(
        self,
        path: str | os.PathLike | None,
        reason: str,
        row: int | None = None,
        column: str | None = None,
        *,
        line: int | None = None,
        value: object = None,
        problems: list[ProfileFileError] | None = None,
    ):
        self.path = None if path is None else Path(path)
        self.row = row
        self.column = column
        self.line = line
        super().__init__(
            reason,
            key=KEY,
            value=value,
            allowed=None,
            source=None if path is None else str(path),
            problems=problems,
        )

    def location(self) -> str:
        parts = []
        if self.row is not None:
            inner = f" (line {self.line})" if self.line is not None else ""
            parts.append(f"row {self.row}{inner}")
        if self.column is not None:
            parts.append(f"column {self.column!r}")
        where = "<text>" if self.path is None else str(self.path)
        return where + (": " + ", ".join(parts) if parts else "")

    def one_line(self) -> str:
        if self.path is None and self.row is None and self.column is None:
            return self.reason
        return f"{self.location()}: {self.reason}"

    def with_source(self, source):
        # The location is the profile file's own, never the pump file that names it.
        return self

    @classmethod
    def gather(cls, problems: list[ProfileFileError]) -> ProfileFileError:
        """One error holding every problem (the first gives its attributes)."""
        shown = problems[:MAX_REPORTED_PROBLEMS]
        if len(shown) == 1:
            return shown[0]
        first = shown[0]
        err = cls(
            first.path,
            first.reason,
            first.row,
            first.column,
            line=first.line,
            value=first.value,
            problems=shown,
        )
        err.more = len(problems) - len(shown)
        err.args = (err.render(),)
        return err


def _cell_number(cell: str) -> float | str:
    if cell == "":
        return "empty cell; every cell must hold a number"
    try:
        v = float(cell)
    except ValueError:
        shown = cell if len(cell) <= 40 else cell[:37] + "..."
        return f"{shown!r} is not a number (write it as 18.65 or 1.865e1, '.' as decimal point)"
    if math.isnan(v):
        return "NaN is not allowed; every angle needs a radius"
    if math.isinf(v):
        return f"{cell!r} is not a finite number"
    return v


def _read_cells(path: Path, text: str, problems: list[ProfileFileError]):
    """Header check and numbers of the rows: (rows, lines, values (n, 3)) or None."""
    lines = text.splitlines()
    header_at = None
    for i, raw in enumerate(lines):
        s = raw.strip()
        if s and not s.startswith("#"):
            header_at = i
            break
    if header_at is None:
        problems.append(
            ProfileFileError(
                path, "the file holds no header; expected the header " + ",".join(COLUMNS)
            )
        )
        return None
    header = [c.strip() for c in lines[header_at].split(",")]
    hline = header_at + 1
    if header != list(COLUMNS):
        for j, name in enumerate(header):
            if name not in COLUMNS:
                problems.append(
                    ProfileFileError(
                        path,
                        f"unknown column {name!r}; allowed: exactly the columns "
                        + ",".join(COLUMNS)
                        + " in this order",
                        1,
                        name or f"#{j + 1}",
                        line=hline,
                    )
                )
        for name in COLUMNS:
            if name not in header:
                problems.append(
                    ProfileFileError(
                        path,
                        f"the column {name!r} is missing; allowed: the header " + ",".join(COLUMNS),
                        1,
                        name,
                        line=hline,
                    )
                )
        if not problems:
            problems.append(
                ProfileFileError(
                    path,
                    "the columns are out of order; allowed: the header " + ",".join(COLUMNS),
                    1,
                    None,
                    line=hline,
                )
            )
        return None
    rows, rlines, values = [], [], []
    for i in range(header_at + 1, len(lines)):
        raw = lines[i]
        row, lno = i - header_at + 1, i + 1
        if not raw.strip():
            continue
        if raw.lstrip().startswith("#"):
            problems.append(
                ProfileFileError(
                    path, "comment lines are allowed only before the header", row, line=lno
                )
            )
            continue
        cells = [c.strip() for c in next(csv.reader([raw]))]
        if len(cells) != len(COLUMNS):
            problems.append(
                ProfileFileError(
                    path,
                    f"the row has {len(cells)} cells but the header has {len(COLUMNS)} columns",
                    row,
                    line=lno,
                )
            )
            continue
        parsed = []
        for name, cell in zip(COLUMNS, cells, strict=True):
            v = _cell_number(cell)
            if isinstance(v, str):
                problems.append(ProfileFileError(path, v, row, name, line=lno, value=cell))
                parsed.append(math.nan)
            else:
                parsed.append(v)
        rows.append(row)
        rlines.append(lno)
        values.append(parsed)
    if not values and not problems:
        problems.append(
            ProfileFileError(path, "the file has a header but no data rows", 1, line=hline)
        )
    return rows, rlines, np.asarray(values, dtype=np.float64).reshape(-1, len(COLUMNS))


def read_bore_profile(
    path: str | os.PathLike, *, arc: float, tip_radius: float, text: str | None = None
) -> BoreProfile:
    """Read and check a bore-profile file (see the module docstring for the format).

    Args:
        path: the CSV file.
        arc: the housing's wall arc (rad), which the rows must cover from theta = 0.
        tip_radius: the gears' tip radius r_a (m), the smallest radius allowed.
        text: the file's text, when already read (``path`` then only names it in messages).

    Returns:
        The :class:`BoreProfile` of the rows that bracket ``[0, arc]``, in SI.

    Raises:
        ProfileFileError: every problem of the file, each naming its row and column.
    """
    path = Path(path)
    if text is None:
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except FileNotFoundError:
            raise ProfileFileError(
                path, "no such file; allowed: a CSV file, relative to the pump file"
            ) from None
        except IsADirectoryError:
            raise ProfileFileError(path, "is a folder, not a file") from None
        except UnicodeDecodeError:
            raise ProfileFileError(path, "not UTF-8 text; save it as UTF-8 CSV") from None
        except OSError as e:
            raise ProfileFileError(path, f"cannot read the file ({e.strerror or e})") from None
    problems: list[ProfileFileError] = []
    cells = _read_cells(path, text, problems)
    if cells is None or problems:
        raise ProfileFileError.gather(problems)
    rows, lines, values = cells
    theta, radii = values[:, 0], values[:, 1:]
    arc_deg = math.degrees(arc)
    for k in range(len(rows)):
        t = theta[k]
        if not -360.0 <= t <= 360.0:
            problems.append(
                ProfileFileError(
                    path,
                    f"theta_deg = {t:g} is outside [-360, 360] deg",
                    rows[k],
                    "theta_deg",
                    line=lines[k],
                    value=t,
                )
            )
        elif k > 0 and not t > theta[k - 1]:
            problems.append(
                ProfileFileError(
                    path,
                    f"theta_deg = {t:g} does not increase (the row before holds "
                    f"{theta[k - 1]:g}); allowed: strictly increasing angles",
                    rows[k],
                    "theta_deg",
                    line=lines[k],
                    value=t,
                )
            )
    low, high = tip_radius / u.MM, (tip_radius + MAX_WEAR) / u.MM
    for j, name in enumerate(COLUMNS[1:]):
        for k in range(len(rows)):
            r = radii[k, j]
            if not low <= r <= high:
                what = "below the tip radius" if r < low else "more than 1 mm above the tip radius"
                problems.append(
                    ProfileFileError(
                        path,
                        f"{name} = {r:g} is {what}; allowed: {low:.6g} .. {high:.6g} mm (the "
                        "tip circle on its centre must clear the bore)",
                        rows[k],
                        name,
                        line=lines[k],
                        value=r,
                    )
                )
                if len(problems) >= MAX_REPORTED_PROBLEMS:
                    break
    if problems:
        raise ProfileFileError.gather(problems)
    span = (theta[0], theta[-1])
    if span[0] > COVER_TOLERANCE_DEG or span[1] < arc_deg - COVER_TOLERANCE_DEG:
        bad = 0 if span[0] > COVER_TOLERANCE_DEG else len(rows) - 1
        raise ProfileFileError(
            path,
            f"the rows cover theta = {span[0]:g} .. {span[1]:g} deg, not the housing arc; "
            f"allowed: rows from 0 (or below) to {arc_deg:.6g} deg (or above), the arc "
            "between the suction and delivery wall ends",
            rows[bad],
            "theta_deg",
            line=lines[bad],
            value=float(theta[bad]),
        )
    # Keep the rows that bracket the arc: the last at or below 0, the first at or above it.
    lo = int(np.searchsorted(theta, 0.0, side="right")) - 1
    hi = int(np.searchsorted(theta, arc_deg, side="left"))
    lo, hi = max(lo, 0), min(hi, len(theta) - 1)
    if hi - lo < 1:
        raise ProfileFileError(
            path,
            "the housing arc holds fewer than two rows; allowed: at least two rows over it",
            rows[lo],
            "theta_deg",
            line=lines[lo],
        )
    keep = slice(lo, hi + 1)
    return BoreProfile(
        theta=np.radians(theta[keep]), radius=np.ascontiguousarray(radii[keep].T) * u.MM
    )


def circular_profile(radius: float, arc: float, step: float) -> BoreProfile:
    """A circular bore of ``radius`` (m) over the arc ``[0, arc]`` (rad) on a grid of about
    ``step`` (rad)."""
    n = max(int(math.ceil(arc / step)), 1) + 1
    theta = np.linspace(0.0, arc, n)
    return BoreProfile(theta=theta, radius=np.full((2, n), float(radius)))


def bore_profile_text(profile: BoreProfile, header: str | None = None) -> str:
    """The CSV text of ``profile`` (radii to 0.1 nm, angles to 1e-6 deg)."""
    theta = np.degrees(np.asarray(profile.theta))
    r = np.asarray(profile.radius) / u.MM
    lines = [f"# {line}" if line else "#" for line in (header or "").splitlines()]
    lines.append(",".join(COLUMNS))
    lines += [f"{t:.6f},{a:.7f},{b:.7f}" for t, a, b in zip(theta, r[0], r[1], strict=True)]
    return "\n".join(lines) + "\n"


def write_bore_profile(
    profile: BoreProfile,
    path: str | os.PathLike,
    *,
    header: str | None = None,
    overwrite: bool = True,
) -> Path:
    """Write ``profile`` as a bore-profile CSV, whole or not at all. Returns the path."""
    return atomic_write_text(Path(path), bore_profile_text(profile, header), overwrite=overwrite)


def check_profile(profile: BoreProfile, *, arc: float, tip_radius: float) -> None:
    """The checks of :func:`read_bore_profile` for a profile built in code (a run-in result):
    finite, increasing, covering the arc, radii in range. Raises :class:`ProfileFileError`
    naming the first bad entry."""
    theta = np.asarray(profile.theta, dtype=float)
    r = np.asarray(profile.radius, dtype=float)
    where = "bore profile"
    if theta.ndim != 1 or r.shape != (2, theta.size) or theta.size < 2:
        raise ProfileFileError(
            None,
            f"{where}: theta (K,) and radius (2, K) with K >= 2 are required, got "
            f"{theta.shape} and {r.shape}",
        )
    if not (np.isfinite(theta).all() and np.isfinite(r).all()):
        raise ProfileFileError(None, f"{where}: holds a value that is not finite")
    if not (np.diff(theta) > 0).all():
        raise ProfileFileError(None, f"{where}: theta does not increase")
    tol = math.radians(COVER_TOLERANCE_DEG)
    if theta[0] > tol or theta[-1] < arc - tol:
        raise ProfileFileError(
            None,
            f"{where}: covers {math.degrees(theta[0]):g} .. {math.degrees(theta[-1]):g} deg, "
            f"not the housing arc 0 .. {math.degrees(arc):.6g} deg",
        )
    if r.min() < tip_radius or r.max() > tip_radius + MAX_WEAR:
        raise ProfileFileError(
            None,
            f"{where}: radii {r.min() / u.MM:.6g} .. {r.max() / u.MM:.6g} mm; allowed: "
            f"{tip_radius / u.MM:.6g} .. {(tip_radius + MAX_WEAR) / u.MM:.6g} mm",
        )
