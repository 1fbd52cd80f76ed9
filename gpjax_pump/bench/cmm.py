"""Measured housing bores: coordinate-measuring-machine (CMM) point clouds to bore profiles
(thesis §6.1, Fig. 92-95).

The thesis measures each bore along several circumferential paths at set axial positions (three
per side, Fig. 93), and two more profiles 10 mm from the housing's faces, in zones the gears
never touch. Those two are fitted by circles; the line through their centres is the bore's
reference axis, the same before and after the run-in (Fig. 94). Every other path is then a
radius against the angle about that axis.

The file is a CSV (``# key: value`` metadata lines and ``#`` comments allowed before the
header)::

    # reference_paths: ref_A,ref_B
    side,path,x_mm,y_mm,z_mm
    driving,ref_A,-18.02,0.61,10.0
    ...

* ``side``: ``driving`` (gear 1, the bore below) or ``driven`` (gear 2, above);
* ``path``: a label; the paths named in the metadata ``reference_paths`` (default
  ``ref_A,ref_B``) define the axis, at least two of them at different ``z`` on each side;
* ``x_mm, y_mm, z_mm``: the point in the housing's frame (x toward delivery, y along the line
  of centres toward the driven gear, z axial), any origin: each side's axis is fitted.

theta follows the bore-profile convention (:mod:`gpjax_pump.pump.bore`, the thesis's Fig. 95),
from the pump's wall ends. Every problem names the file, row, line and column.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .. import units as u
from ..pump.bore import BoreProfile
from ..pump.model import Pump
from ..pump.validation import wall_arc
from .columns import ColumnSpec
from .errors import BenchFileError, file_problems
from .table import numeric_column, parse_table, read_text

__all__ = [
    "CMM_COLUMNS",
    "CmmMeasurement",
    "CmmPath",
    "cmm_text",
    "load_cmm",
]

SIDES = ("driving", "driven")
DEFAULT_REFERENCE_PATHS = ("ref_A", "ref_B")
# A reference profile that is not round to this (RMS of its circle fit) is not in an unworn
# zone, or not of this bore: the axis through it would tilt the whole profile.
MAX_REFERENCE_RMS = 0.01 * u.MM
# A point this far from its side's reference circle belongs to another bore or frame.
MAX_DEVIATION = 1.0 * u.MM
MIN_REFERENCE_POINTS = 5
# A probe cannot follow the bore to the very edge of a port: a profile path may stop this
# short of the wall's ends, its end radius held to the end (rad).
END_GAP = math.radians(2.0)

CMM_COLUMNS = {
    c.name: c
    for c in (
        ColumnSpec("side", kind="str", quantity="bore side", dimension="label"),
        ColumnSpec("path", kind="str", quantity="measurement path", dimension="label"),
        ColumnSpec("x_mm", "mm", low=-1000.0, high=1000.0, quantity="x coordinate"),
        ColumnSpec("y_mm", "mm", low=-1000.0, high=1000.0, quantity="y coordinate"),
        ColumnSpec("z_mm", "mm", low=-1000.0, high=1000.0, quantity="z coordinate"),
    )
}


@dataclasses.dataclass(frozen=True)
class CmmPath:
    """One measured path about its side's reference axis (SI).

    Attributes:
        side, name: which bore and which path.
        z: mean axial position (m).
        theta: angles (rad, the bore-profile convention), increasing.
        radius: radii from the axis (m) at ``theta``.
    """

    side: str
    name: str
    z: float
    theta: np.ndarray
    radius: np.ndarray


@dataclasses.dataclass(frozen=True)
class CmmMeasurement:
    """A CMM file read and referred to its axes.

    Attributes:
        path: the file.
        axis: per side, (centre at z = 0 (2,), direction dxy/dz (2,)) of the reference axis (m).
        reference_radius: per side, the mean radius of its reference circles (m): the bore as
            machined.
        reference_rms: per side, the largest RMS residual of a reference circle fit (m).
        paths: the profile paths, each a :class:`CmmPath`.
        metadata: the file's ``# key: value`` lines.
    """

    path: Path
    axis: dict
    reference_radius: dict
    reference_rms: dict
    paths: tuple[CmmPath, ...]
    metadata: dict

    def side_paths(self, side: str) -> list[CmmPath]:
        return [p for p in self.paths if p.side == side]

    def bore_profile(self, pump: Pump, *, step_deg: float = 0.25, path: str | None = None):
        """The bore profile of both sides on a uniform theta grid over the housing arc: the
        mean over a side's profile paths (or the path named ``path``), linearly interpolated
        between the measured points (and held at the end radii where a path stops short of
        the wall's ends). Raises :class:`BenchFileError` when a path does not
        cover the arc."""
        arc = wall_arc(pump)
        n = int(math.ceil(math.degrees(arc) / step_deg)) + 1
        theta = np.linspace(0.0, arc, n)
        rows = []
        for side in SIDES:
            paths = [p for p in self.side_paths(side) if path is None or p.name == path]
            if not paths:
                raise BenchFileError(
                    self.path,
                    f"no profile path {path!r} on the {side} side"
                    if path
                    else f"the {side} side has no profile path besides the reference paths",
                    column="path",
                )
            rows.append(np.mean([np.interp(theta, p.theta, p.radius) for p in paths], axis=0))
        return BoreProfile(theta=theta, radius=np.stack(rows))

    def wear(self, threshold: float = 0.005 * u.MM) -> list[dict]:
        """Per profile path, the wear against the reference circle, as the thesis tables it
        (Table 1): the extent of the zone where the radius exceeds the reference by more than
        ``threshold`` (the measured boundary is not sharp) and the maximum penetration."""
        out = []
        for p in self.paths:
            excess = p.radius - self.reference_radius[p.side]
            worn = excess > threshold
            steps = np.diff(p.theta)
            zone = float(np.sum(np.where(worn[:-1] & worn[1:], steps, 0.0)))
            out.append(
                {
                    "side": p.side,
                    "path": p.name,
                    "z_mm": p.z / u.MM,
                    "wear_zone_deg": math.degrees(zone),
                    "max_penetration_mm": float(excess.max()) / u.MM,
                }
            )
        return out


def _fit_circle(x, y):
    """Least-squares circle through points: (cx, cy, r, rms). Algebraic (Kasa) start, then
    Gauss-Newton on the geometric distances, which the algebraic fit biases on a partial
    arc."""
    a = np.stack([x, y, np.ones_like(x)], axis=1)
    b = x * x + y * y
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = 0.5 * sol[0], 0.5 * sol[1]
    r = math.sqrt(max(sol[2] + cx * cx + cy * cy, 0.0))
    for _ in range(20):
        dx, dy = x - cx, y - cy
        d = np.hypot(dx, dy)
        res = d - r
        jac = np.stack([-dx / d, -dy / d, -np.ones_like(d)], axis=1)
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        cx, cy, r = cx + step[0], cy + step[1], r + step[2]
        if np.max(np.abs(step)) < 1e-15:
            break
    rms = float(np.sqrt(np.mean((np.hypot(x - cx, y - cy) - r) ** 2)))
    return cx, cy, r, rms


def _theta(pump: Pump, side: str, angle):
    """The bore-profile theta of angles about a bore's axis."""
    h = pump.housing
    if side == "driving":
        start = 0.5 * math.pi + float(h.suction_wall_end)
        t = angle - start
    else:
        end = 1.5 * math.pi - float(h.suction_wall_end)
        t = end - angle
    # Into (-(2 pi - arc)/2, arc + (2 pi - arc)/2]: the wall in the middle, the ports around.
    arc = wall_arc(pump)
    gap = 2.0 * math.pi - arc
    return np.mod(t + 0.5 * gap, 2.0 * math.pi) - 0.5 * gap


def load_cmm(path: str | Path, pump: Pump) -> CmmMeasurement:
    """Read a CMM file of ``pump``'s housing (format in the module docstring), fit each side's
    reference axis and refer every other path to it.

    Raises:
        BenchFileError: every problem of the file, each naming its row and column: missing or
            unknown columns, cells that are not numbers or NaN, an unknown side, a side
            without two reference paths at different z, a reference path of too few points or
            that is not round, a point far from its bore, a profile path that does not cover
            the housing arc.
    """
    path = Path(path)
    probs = file_problems(path)
    table = parse_table(read_text(path), path, CMM_COLUMNS, probs)
    cols: dict[str, np.ndarray] = {}
    if table is not None:
        for name in CMM_COLUMNS:
            if name not in table.header:
                probs.add(
                    f"the column {name!r} is missing; a CMM file has the columns "
                    + ",".join(CMM_COLUMNS),
                    row=1,
                    column=name,
                    line=table.header_line,
                )
        for j, name in enumerate(table.header):
            if name in ("side", "path"):
                cells = table.columns[j]
                for k, c in enumerate(cells):
                    if name == "side" and c not in SIDES:
                        probs.add(
                            f"side = {c!r}; allowed: " + " or ".join(SIDES),
                            row=table.rows[k],
                            column=name,
                            line=table.lines[k],
                        )
                    elif c == "":
                        probs.add(
                            f"empty {name}; allowed: a label",
                            row=table.rows[k],
                            column=name,
                            line=table.lines[k],
                        )
                cols[name] = np.asarray(cells, dtype=object)
            elif name in CMM_COLUMNS:
                vals = numeric_column(table, j, CMM_COLUMNS[name], probs)
                if vals is not None:
                    cols[name] = vals * u.MM
    probs.raise_if_any()
    refs_text = table.metadata.get("reference_paths")
    refs = (
        tuple(p.strip() for p in refs_text.split(",") if p.strip())
        if refs_text
        else DEFAULT_REFERENCE_PATHS
    )
    rows = np.asarray(table.rows)
    lines = np.asarray(table.lines)
    side, name = cols["side"], cols["path"]
    x, y, z = cols["x_mm"], cols["y_mm"], cols["z_mm"]

    def where(mask):
        k = int(np.flatnonzero(mask)[0])
        return int(rows[k]), int(lines[k])

    axis, r_ref, rms_ref = {}, {}, {}
    for s in SIDES:
        fits, rejected = [], False
        for ref in refs:
            mask = (side == s) & (name == ref)
            if not mask.any():
                continue
            if mask.sum() < MIN_REFERENCE_POINTS:
                row, line = where(mask)
                probs.add(
                    f"the reference path {ref!r} of the {s} side has {int(mask.sum())} points; "
                    f"allowed: at least {MIN_REFERENCE_POINTS} to fit its circle",
                    row=row,
                    column="path",
                    line=line,
                )
                rejected = True
                continue
            cx, cy, r, rms = _fit_circle(x[mask], y[mask])
            if not rms <= MAX_REFERENCE_RMS:
                row, line = where(mask)
                probs.add(
                    f"the reference path {ref!r} of the {s} side is not round (RMS "
                    f"{rms / u.MM:.4g} mm from its circle); allowed: a profile in an unworn "
                    f"zone, within {MAX_REFERENCE_RMS / u.MM:g} mm of a circle",
                    row=row,
                    column="path",
                    line=line,
                )
                rejected = True
                continue
            fits.append((float(np.mean(z[mask])), cx, cy, r, rms, mask))
        zs = sorted({f[0] for f in fits})
        if rejected:
            continue  # its problem is reported; the axis it would have given is not
        if len(fits) < 2 or zs[-1] - zs[0] < 1e-6:
            probs.add(
                f"the {s} side needs two reference paths at different z (named by the metadata "
                f"'reference_paths', here {', '.join(refs)}) to fit its axis; found "
                f"{len(fits)}" + (" at one z" if len(fits) >= 2 else ""),
                column="path",
            )
            continue
        zf = np.array([f[0] for f in fits])
        cf = np.array([[f[1], f[2]] for f in fits])
        # The axis through the reference centres (least squares over two or more).
        slope = np.polyfit(zf, cf, 1)
        axis[s] = (slope[1], slope[0])
        r_ref[s] = float(np.mean([f[3] for f in fits]))
        rms_ref[s] = float(max(f[4] for f in fits))
    probs.raise_if_any()

    arc = wall_arc(pump)
    out = []
    for s in SIDES:
        centre0, direction = axis[s]
        on_side = side == s
        for label in dict.fromkeys(name[on_side]):
            mask = on_side & (name == label)
            cx = centre0[0] + direction[0] * z[mask]
            cy = centre0[1] + direction[1] * z[mask]
            dx, dy = x[mask] - cx, y[mask] - cy
            r = np.hypot(dx, dy)
            far = np.abs(r - r_ref[s]) > MAX_DEVIATION
            if far.any():
                k = int(np.flatnonzero(mask)[np.flatnonzero(far)[0]])
                probs.add(
                    f"the point lies {abs(r[far][0] - r_ref[s]) / u.MM:.4g} mm from the {s} "
                    f"bore (reference radius {r_ref[s] / u.MM:.6g} mm); allowed: within "
                    f"{MAX_DEVIATION / u.MM:g} mm (is it of the other side, or another frame?)",
                    row=int(rows[k]),
                    column="x_mm",
                    line=int(lines[k]),
                )
                continue
            if label in refs:
                continue
            t = _theta(pump, s, np.arctan2(dy, dx))
            order = np.argsort(t, kind="stable")
            t, r = t[order], r[order]
            if t[0] > END_GAP or t[-1] < arc - END_GAP:
                k = int(np.flatnonzero(mask)[order[0 if t[0] > END_GAP else -1]])
                probs.add(
                    f"the path {label!r} of the {s} side covers theta = "
                    f"{math.degrees(t[0]):.4g} .. {math.degrees(t[-1]):.4g} deg; allowed: a "
                    f"path over the whole housing arc 0 .. {math.degrees(arc):.6g} deg",
                    row=int(rows[k]),
                    column="path",
                    line=int(lines[k]),
                )
                continue
            if np.any(np.diff(t) <= 0.0):
                k = int(np.flatnonzero(mask)[order[int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1]])
                probs.add(
                    f"the path {label!r} of the {s} side measures one angle twice; allowed: "
                    "one point an angle",
                    row=int(rows[k]),
                    column="path",
                    line=int(lines[k]),
                )
                continue
            out.append(CmmPath(s, str(label), float(np.mean(z[mask])), t, r))
    probs.raise_if_any()
    return CmmMeasurement(
        path=path,
        axis=axis,
        reference_radius=r_ref,
        reference_rms=rms_ref,
        paths=tuple(out),
        metadata=dict(table.metadata),
    )


def cmm_text(
    pump: Pump,
    profile: BoreProfile,
    *,
    z_paths_mm=(5.0, 7.5, 10.0),
    z_reference_mm=(-10.0, 25.0),
    reference_radius: float | None = None,
    centre_mm=(0.25, -0.4),
    tilt=(2e-4, -1e-4),
    step_deg: float = 0.5,
    header: str = "",
) -> str:
    """The CMM file a machine would write for the bore ``profile`` of ``pump``: per side,
    reference circles (radius ``reference_radius``, default the profile's smallest, over the
    housing arc) at ``z_reference_mm`` and the profile along paths at ``z_paths_mm``, every
    point every ``step_deg`` about an axis through ``centre_mm`` at z = 0 tilted by ``tilt``
    (dx/dz, dy/dz). Used to make the synthetic example and its round-trip test."""
    arc = wall_arc(pump)
    h = pump.housing
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines += ["# reference_paths: ref_A,ref_B", ",".join(CMM_COLUMNS)]
    theta_grid = np.asarray(profile.theta)
    n = int(math.ceil(math.degrees(arc) / step_deg)) + 1
    t = np.linspace(0.0, arc, n)
    # The driven bore's centre sits a centre distance above the driving one's.
    offsets = {"driving": 0.0, "driven": float(pump.gears.centre_distance)}
    for g, s in enumerate(SIDES):
        r_prof = np.interp(t, theta_grid, np.asarray(profile.radius[g]))
        r0 = float(np.min(profile.radius)) if reference_radius is None else reference_radius
        if s == "driving":
            angle = 0.5 * math.pi + float(h.suction_wall_end) + t
        else:
            angle = 1.5 * math.pi - float(h.suction_wall_end) - t
        paths = [(f"ref_{'AB'[i]}", zr, np.full_like(t, r0)) for i, zr in enumerate(z_reference_mm)]
        paths[1:1] = [(f"L{i + 1}", zp, r_prof) for i, zp in enumerate(z_paths_mm)]
        for label, zmm, r in paths:
            zz = zmm * u.MM
            cx = centre_mm[0] * u.MM + tilt[0] * zz
            cy = centre_mm[1] * u.MM + offsets[s] + tilt[1] * zz
            px, py = cx + r * np.cos(angle), cy + r * np.sin(angle)
            lines += [
                f"{s},{label},{a / u.MM:.7f},{b / u.MM:.7f},{zmm:.4f}"
                for a, b in zip(px, py, strict=True)
            ]
    return "\n".join(lines) + "\n"
