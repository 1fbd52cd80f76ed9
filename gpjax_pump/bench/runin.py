"""Running-in of the housing (thesis §5, Fig. 89-91): the pump's first hours on the bench.

A new pump is run in on a bench at a fixed speed through a schedule of delivery-pressure steps.
The pressure pushes each gear toward suction by the bushing gap plus its journal eccentricity;
its tip circle cuts into the softer aluminium housing, and the bore becomes a union of arcs.
The model, after the thesis: at each step

1. solve the coupled steady state (pressures, forces, bearings) on the current bore;
2. place each gear's tip circle at its centre (:func:`gpjax_pump.coupling.micromotion`: the
   bushing gap toward suction plus the journal eccentricity);
3. set the new bore to the larger of the old bore and that circle at every angle
   (:func:`gpjax_pump.geometry.wear.cut`).

The worn bore changes the tip gaps, so the forces and the eccentricities; where the thesis
takes one pass a step, each step here is repeated on its own result until no pass cuts more
than ``tol`` (default ten times the pump's ``numerics.coupling_tol_um``, since each solve
places the gears only to that tolerance), at most ``max_passes`` times; ``max_passes=1`` is
the thesis's single pass. Each pass is one jitted coupled solve, warm-started from the last
eccentricities; the outer loop is Python.

The bore is a table over theta (the angle from the start of the housing profile on the suction
side, in each gear's sense of rotation, Fig. 95) on a grid of ``step_deg``. The wear zone is
where the tip circles reached beyond the housing as it was before the run-in, its edges placed
between the grid's angles by interpolation; the maximum penetration is the largest radius
increase (the thesis's definition, Table 1).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import units as u
from ..coupling import micromotion
from ..geometry import gaps, wear
from ..geometry.build import Geometry, build_geometry
from ..pump.bore import BoreProfile
from ..pump.model import Pump, anonymous, with_bore_profile
from ..pump.validation import wall_arc
from ..solver import RESULT_MESSAGES, build_model, check_operating_point, operating_point, solve
from .columns import ColumnSpec
from .errors import BenchFileError, file_problems
from .table import numeric_column, parse_table, read_text

__all__ = [
    "RunInResult",
    "RunInStep",
    "StepRecord",
    "read_schedule",
    "run_in",
    "schedule",
    "thesis_schedule",
]

THESIS_TEMPERATURE_DEGC = 40.0
# Thesis §7: the 8.2 cc pumps run in at 2000 rpm, 100/200/300 bar; the 16 cc at 1500 rpm,
# 100/220/300 bar; both on ISO VG 46 at 40 degC.
THESIS_SCHEDULES = {
    "8.2cc": (2000.0, (100.0, 200.0, 300.0)),
    "16cc": (1500.0, (100.0, 220.0, 300.0)),
}
DEFAULT_STEP_DEG = 0.25
DEFAULT_MAX_PASSES = 8


@dataclasses.dataclass(frozen=True)
class RunInStep:
    """One step of a run-in schedule, in engineering units (gauge pressures)."""

    speed_rpm: float
    p_delivery_bar: float
    temperature_degC: float = THESIS_TEMPERATURE_DEGC
    p_suction_bar: float = 0.0


def schedule(
    speed_rpm: float,
    pressures_bar: Sequence[float],
    temperature_degC: float = THESIS_TEMPERATURE_DEGC,
) -> tuple[RunInStep, ...]:
    """Steps at one speed and temperature through ``pressures_bar``, checked before any work."""
    steps = tuple(RunInStep(speed_rpm, float(p), temperature_degC) for p in pressures_bar)
    if not steps:
        raise ValueError("a run-in schedule needs at least one step")
    for s in steps:
        check_operating_point(s.speed_rpm, s.p_delivery_bar, s.p_suction_bar, s.temperature_degC)
    return steps


def thesis_schedule(pump: Pump) -> tuple[RunInStep, ...]:
    """The thesis's schedule for a pump: the 16 cc one for a pump of 12 cc or more (its
    stated displacement, or the closed form's), else the 8.2 cc one."""
    from ..pump.validation import summarize

    nominal = float(pump.nominal_displacement)
    v = nominal if nominal > 0.0 else summarize(pump).displacement
    speed, pressures = THESIS_SCHEDULES["16cc" if v >= 12.0 * u.CC else "8.2cc"]
    return schedule(speed, pressures)


SCHEDULE_COLUMNS = {
    c.name: c
    for c in (
        ColumnSpec(
            "speed_rpm", "rpm", low=0.0, high=20000.0, low_open=True, quantity="shaft speed"
        ),
        ColumnSpec("p_delivery_bar", "bar", low=-0.95, high=1000.0, quantity="delivery pressure"),
        ColumnSpec("temperature_degC", "degC", low=-20.0, high=150.0, quantity="oil temperature"),
        ColumnSpec("p_suction_bar", "bar", low=-0.95, high=100.0, quantity="suction pressure"),
    )
}


def read_schedule(path: str | Path) -> tuple[RunInStep, ...]:
    """A run-in schedule from a CSV file: one row a step, in order, with the columns
    ``speed_rpm`` and ``p_delivery_bar`` and optionally ``temperature_degC`` (default 40) and
    ``p_suction_bar`` (default 0). Raises :class:`~gpjax_pump.bench.errors.BenchFileError`
    naming the file, row and column of every problem."""
    path = Path(path)
    probs = file_problems(path)
    table = parse_table(read_text(path), path, SCHEDULE_COLUMNS, probs)
    cols: dict[str, np.ndarray] = {}
    if table is not None:
        for name in ("speed_rpm", "p_delivery_bar"):
            if name not in table.header:
                probs.add(
                    f"the column {name!r} is missing; a schedule needs speed_rpm and "
                    "p_delivery_bar (temperature_degC and p_suction_bar are optional)",
                    row=1,
                    column=name,
                    line=table.header_line,
                )
        for j, name in enumerate(table.header):
            if name in SCHEDULE_COLUMNS:
                vals = numeric_column(table, j, SCHEDULE_COLUMNS[name], probs)
                if vals is not None:
                    cols[name] = vals
    probs.raise_if_any()
    n = len(cols["speed_rpm"])
    temps = cols.get("temperature_degC", np.full(n, THESIS_TEMPERATURE_DEGC))
    suction = cols.get("p_suction_bar", np.zeros(n))
    for k in range(n):
        if cols["p_delivery_bar"][k] < suction[k]:
            raise BenchFileError(
                path,
                f"p_delivery_bar = {cols['p_delivery_bar'][k]:g} is below p_suction_bar = "
                f"{suction[k]:g}; allowed: a delivery pressure at least the suction pressure",
                table.rows[k],
                "p_delivery_bar",
                line=table.lines[k],
            )
    return tuple(
        RunInStep(
            float(cols["speed_rpm"][k]),
            float(cols["p_delivery_bar"][k]),
            float(temps[k]),
            float(suction[k]),
        )
        for k in range(n)
    )


@dataclasses.dataclass(frozen=True)
class StepRecord:
    """What one run-in step did (SI inside; :meth:`RunInResult.to_engineering` converts).

    Attributes:
        step: the schedule's step.
        passes: coupled solves on the step's own result until no pass cut more than the
            tolerance (1 for the thesis's single pass).
        changes: the largest radius increase of each pass (m), per pass.
        eccentricity: the journal eccentricities of the last pass (2, 2) (m).
        offsets: the gear centres from their bore centres of the last pass (2, 2) (m).
        penetration_added: the largest radius increase of the step, per gear (2,) (m).
        first_pass_penetration_added: the same after the step's first pass (the thesis's).
        converged: the step's bore stopped changing within the passes allowed.
        solve_result: the last coupled solve's result message.
        solve_converged: whether every coupled solve of the step converged.
        radius: the bore table after the step (2, K) (m).
    """

    step: RunInStep
    passes: int
    changes: tuple[float, ...]
    eccentricity: np.ndarray
    offsets: np.ndarray
    penetration_added: np.ndarray
    first_pass_penetration_added: np.ndarray
    converged: bool
    solve_result: str
    solve_converged: bool
    radius: np.ndarray


@dataclasses.dataclass(frozen=True)
class RunInResult:
    """A finished run-in.

    Attributes:
        pump: the run-in pump: the input pump with the worn bore profile.
        initial, final: the bore profile before and after (on the same theta grid).
        reach: the largest tip-circle radius over the steps at each theta (2, K) (m), whose
            excess over ``initial`` is the signed margin the wear zone is measured from.
        steps: one :class:`StepRecord` a step.
        converged: every step's bore stopped changing and every solve converged.
        seconds: wall time of the run-in (compilation included).
        tol: the tolerance on a pass's radius increase (m).
    """

    pump: Pump
    initial: BoreProfile
    final: BoreProfile
    reach: np.ndarray
    steps: tuple[StepRecord, ...]
    converged: bool
    seconds: float
    tol: float

    def gear(self, g: int) -> dict:
        """Wear of gear ``g`` (0 driving, 1 driven): zone extent, first and last angle (rad)
        and maximum penetration (m)."""
        theta = jnp.asarray(self.initial.theta)
        margin = jnp.asarray(self.reach[g]) - jnp.asarray(self.initial.radius[g])
        extent, first, last, depth = wear.wear_zone(theta, margin)
        worn = np.asarray(self.final.radius[g]) - np.asarray(self.initial.radius[g])
        return {
            "wear_zone": float(extent),
            "zone_start": float(first),
            "zone_end": float(last),
            "max_penetration": float(max(float(depth), float(worn.max()))),
        }

    def to_engineering(self) -> dict:
        """The result in engineering units (deg, mm, um), for JSON."""
        gears = {}
        for g, name in enumerate(("driving", "driven")):
            w = self.gear(g)
            gears[name] = {
                "wear_zone_deg": math.degrees(w["wear_zone"]),
                "zone_start_deg": _deg_or_none(w["zone_start"]),
                "zone_end_deg": _deg_or_none(w["zone_end"]),
                "max_penetration_mm": w["max_penetration"] / u.MM,
            }
        steps = []
        for k, s in enumerate(self.steps):
            steps.append(
                {
                    **_step_fields(k, s),
                    "pass_changes_um": [c / u.UM for c in s.changes],
                    "converged": s.converged,
                    "solve_converged": s.solve_converged,
                    "solve_result": s.solve_result,
                    **{
                        f"{name}": {
                            "eccentricity_mm": _xy(s.eccentricity[g]),
                            "offset_mm": _xy(s.offsets[g]),
                            "penetration_added_mm": float(s.penetration_added[g]) / u.MM,
                            "first_pass_penetration_added_mm": float(
                                s.first_pass_penetration_added[g]
                            )
                            / u.MM,
                        }
                        for g, name in enumerate(("driving", "driven"))
                    },
                }
            )
        return {
            "gears": gears,
            "steps": steps,
            "converged": self.converged,
            "tolerance_um": self.tol / u.UM,
            "grid_deg": math.degrees(float(self.initial.theta[1] - self.initial.theta[0])),
            "seconds": self.seconds,
        }

    def step_rows(self) -> list[dict]:
        """One flat row a step (for a CSV)."""
        rows = []
        for k, s in enumerate(self.steps):
            row = {**_step_fields(k, s), "converged": s.converged}
            for g, name in enumerate(("driving", "driven")):
                row[f"ecc_x_{name}_mm"] = float(s.eccentricity[g, 0]) / u.MM
                row[f"ecc_y_{name}_mm"] = float(s.eccentricity[g, 1]) / u.MM
                row[f"offset_x_{name}_mm"] = float(s.offsets[g, 0]) / u.MM
                row[f"offset_y_{name}_mm"] = float(s.offsets[g, 1]) / u.MM
                row[f"penetration_added_{name}_mm"] = float(s.penetration_added[g]) / u.MM
            row["solve_result"] = s.solve_result
            rows.append(row)
        return rows


def _step_fields(k: int, s) -> dict:
    """The fields of step ``k`` (a :class:`StepRecord`) its JSON and its CSV row share."""
    return {
        "step": k + 1,
        "speed_rpm": s.step.speed_rpm,
        "p_delivery_bar": s.step.p_delivery_bar,
        "p_suction_bar": s.step.p_suction_bar,
        "temperature_degC": s.step.temperature_degC,
        "passes": s.passes,
    }


def _deg_or_none(x: float):
    return None if not math.isfinite(x) else math.degrees(x)


def _xy(v) -> dict:
    return {"x": float(v[0]) / u.MM, "y": float(v[1]) / u.MM}


def on_bore(model, theta, radius):
    """``model`` with its pump's bore profile set to the table ``radius`` (2, K) over
    ``theta`` and its geometry's bores rebuilt from it: what :func:`~gpjax_pump.solver.solve`
    needs (the model's fixed-micromotion hydraulics, for ``solve_hydraulics``, are not
    rebuilt)."""
    pump = with_bore_profile(model.pump, BoreProfile(theta=theta, radius=radius))
    geo = eqx.tree_at(lambda g: g.bores, model.geometry, gaps.bores(pump, model.geometry.r_a))
    return eqx.tree_at(lambda m: (m.pump, m.geometry), model, (pump, geo))


def _pass(model, theta, radius, op, ecc0):
    """One coupled solve on the bore table ``radius`` (2, K), and the bore the gears cut.

    The solve is :func:`~gpjax_pump.solver.solve` itself, so its one compiled program (a
    model with a bore profile of K angles) serves every pass, every step and any later solve
    of the worn pump."""
    model = on_bore(model, theta, radius)
    res = solve(model, op, ecc0)
    mm = micromotion(model.pump, res.eccentricity)
    offsets = jnp.stack([mm.offset_1, mm.offset_2])
    worn, rho = wear.cut(model.pump, theta, radius, offsets, model.geometry.r_a)
    return res, offsets, worn, rho


def initial_table(pump: Pump, theta, r_a) -> np.ndarray:
    """The pump's bore (its profile, or its circle) on the grid ``theta``: (2, K) (m)."""
    if pump.housing.bore_profile is None:
        r = float(r_a) + float(pump.housing.tip_clearance)
        return np.full((2, len(theta)), r)
    b1, b2 = gaps.bores(pump, r_a)
    return np.stack([np.asarray(b.radius(b.angle(jnp.asarray(theta)))) for b in (b1, b2)], axis=0)


def run_in(
    pump: Pump,
    steps: Sequence[RunInStep] | None = None,
    *,
    step_deg: float = DEFAULT_STEP_DEG,
    tol: float | None = None,
    max_passes: int = DEFAULT_MAX_PASSES,
    geometry: Geometry | None = None,
    progress: Callable[[str], None] | None = None,
) -> RunInResult:
    """Run ``pump`` in through ``steps`` (default :func:`thesis_schedule`).

    Args:
        pump: the pump as built; a bore profile it has is the start.
        steps: the schedule, in order.
        step_deg: the theta grid's spacing (deg) over the housing arc.
        tol: a step is repeated until no pass raises the radius by more than this anywhere
            (m; default ten times ``numerics.coupling_tol_um``).
        max_passes: passes a step at most; 1 is the thesis's single pass.
        geometry: the pump's built geometry, if at hand (its bores are replaced).
        progress: called with one line per pass (e.g. to print on stderr).

    Returns:
        A :class:`RunInResult`; ``converged`` is false where a step needed more passes than
        allowed or a solve did not converge (the result is still the bore reached).
    """
    t_start = time.perf_counter()
    steps = thesis_schedule(pump) if steps is None else tuple(steps)
    if max_passes < 1:
        raise ValueError(f"max_passes = {max_passes}; allowed: at least 1")
    if not (0.0 < step_deg <= 5.0):
        raise ValueError(f"step_deg = {step_deg}; allowed: (0, 5] deg")
    for s in steps:
        check_operating_point(s.speed_rpm, s.p_delivery_bar, s.p_suction_bar, s.temperature_degC)
    tol = 10.0 * pump.numerics.coupling_tol if tol is None else float(tol)
    arc = wall_arc(pump)
    n = int(math.ceil(math.degrees(arc) / step_deg)) + 1
    theta = np.linspace(0.0, arc, n)
    geo = build_geometry(pump) if geometry is None else geometry
    initial = initial_table(pump, theta, geo.r_a)
    current = jnp.asarray(initial)
    theta_j = jnp.asarray(theta)
    # One compiled pass for the whole schedule: the table's values change, not its structure.
    work = with_bore_profile(anonymous(pump), BoreProfile(theta=theta_j, radius=current))
    geo = eqx.tree_at(lambda g: g.bores, geo, gaps.bores(work, geo.r_a))
    model = build_model(work, geometry=geo, displacement_basis="eq102")
    reach = np.full_like(initial, -np.inf)
    ecc = None
    records = []
    all_ok = True
    for k, s in enumerate(steps):
        op = operating_point(s.speed_rpm, s.p_delivery_bar, s.p_suction_bar, s.temperature_degC)
        before = np.asarray(current)
        changes, first_added, solved_ok = [], None, True
        for p in range(max_passes):
            e0 = ecc if ecc is not None else jnp.asarray(model_start(pump))
            res, off_j, worn, rho = _pass(model, theta_j, current, op, e0)
            code = int(res.result)
            solved_ok &= code == 0
            ecc = res.eccentricity
            change = float(jnp.max(worn - current))
            reach = np.maximum(reach, np.asarray(rho))
            current = worn
            changes.append(change)
            if first_added is None:
                first_added = (np.asarray(worn) - before).max(axis=1)
            if progress is not None:
                progress(
                    f"step {k + 1}/{len(steps)} ({s.speed_rpm:g} rpm, {s.p_delivery_bar:g} bar) "
                    f"pass {p + 1}: cut {change / u.UM:.4f} um"
                    + ("" if code == 0 else f" ({RESULT_MESSAGES.get(code, code)})")
                )
            if change <= tol or code != 0:
                break
        # A single pass by request (the thesis's) is complete after it.
        step_ok = solved_ok and (max_passes == 1 or changes[-1] <= tol)
        all_ok &= step_ok
        records.append(
            StepRecord(
                step=s,
                passes=len(changes),
                changes=tuple(changes),
                eccentricity=np.asarray(ecc),
                offsets=np.asarray(off_j),
                penetration_added=(np.asarray(current) - before).max(axis=1),
                first_pass_penetration_added=first_added,
                converged=step_ok,
                solve_result=RESULT_MESSAGES.get(code, str(code)),
                solve_converged=solved_ok,
                radius=np.asarray(current),
            )
        )
    final = BoreProfile(theta=theta, radius=np.asarray(current))
    worn_pump = with_bore_profile(pump, final)
    jax.block_until_ready(current)
    return RunInResult(
        pump=worn_pump,
        initial=BoreProfile(theta=theta, radius=initial),
        final=final,
        reach=reach,
        steps=tuple(records),
        converged=bool(all_ok),
        seconds=time.perf_counter() - t_start,
        tol=tol,
    )


def model_start(pump: Pump):
    """The coupled solve's default start (both journals 0.85 of their clearance toward
    suction)."""
    from ..coupling import default_start

    return default_start(pump)
