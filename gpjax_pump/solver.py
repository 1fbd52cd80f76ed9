"""One operating point end to end: pump -> geometry -> hydraulics -> mechanics and bearings ->
coupled steady state.

``build_model(pump)`` does the per-pump work once (the geometry tables, a few seconds);
``solve(model, op)`` is the jitted, vmappable coupled steady state of one operating point (or of
a batch: give :func:`operating_point` arrays): chamber pressures, flows, forces, torques and the
journal-bearing eccentricities that carry the gear forces. ``solve_hydraulics(model, op)`` is
the hydraulic steady state alone at the model's fixed micromotion. ``simulate(pump, ...)`` does
it all for a single point from engineering units. Gradients flow through all of it (the periodic
solve and the eccentricity fixed point by the implicit function theorem, the geometry by plain
autodiff).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import coupling as cp
from .edges import Quantity
from .geometry.build import Geometry, build_geometry
from .hydraulics import steady as st
from .hydraulics.model import (
    Hydraulics,
    Micromotion,
    OperatingPoint,
    hydraulics,
    operating_point,
)
from .hydraulics.results import HydraulicResult, steady_result
from .hydraulics.results import to_engineering as _hydraulic_engineering
from .mechanics.balance import MechanicsOptions
from .pump.errors import PumpFileError
from .pump.model import Pump

__all__ = [
    "BATCH_MODES",
    "MechanicsOptions",
    "Model",
    "OperatingPoint",
    "PumpResult",
    "batch_mode",
    "build_model",
    "check_operating_point",
    "forward",
    "model_outputs",
    "operating_point",
    "simulate",
    "solve",
    "solve_hydraulics",
    "to_engineering",
]

# Limits of an operating point a user may ask for (engineering units). They bound the model's
# validity, not any pump's rating: outside them the oil laws or the lumped model do not hold.
LIMITS: dict[str, Quantity] = {
    q.name: q
    for q in (
        Quantity("speed_rpm", "rpm", low=0.0, high=20_000.0, low_open=True),
        Quantity("p_delivery_bar", "bar", low=-1.0, high=1000.0),
        Quantity("p_suction_bar", "bar", low=-0.95, high=100.0),
        Quantity("temperature_degC", "degC", low=-20.0, high=150.0),
    )
}


PumpResult = cp.PumpResult


class Model(eqx.Module):
    """A pump ready to solve: its geometry, the chamber ODE at a fixed micromotion (for
    :func:`solve_hydraulics`) and the numerical and modelling options (static)."""

    pump: Pump
    geometry: Geometry
    hydraulics: Hydraulics
    options: st.SolverOptions = eqx.field(static=True)
    mechanics_options: MechanicsOptions = eqx.field(static=True, default=MechanicsOptions())
    coupling_options: cp.CouplingOptions = eqx.field(static=True, default=cp.CouplingOptions())


def build_model(
    pump: Pump,
    micromotion: Micromotion | None = None,
    geometry: Geometry | None = None,
    mechanics: MechanicsOptions | None = None,
) -> Model:
    """Geometry (or the one given, built for this pump) and chamber ODE of a pump.

    ``micromotion`` fixes the gear centres for :func:`solve_hydraulics` (default: the bushing
    gap toward suction, concentric journals); :func:`solve` finds them itself. ``mechanics``
    chooses the torque losses included (default: all).
    """
    geo = build_geometry(pump) if geometry is None else geometry
    return Model(
        pump=pump,
        geometry=geo,
        hydraulics=hydraulics(pump, geo, micromotion),
        options=st.options_from(pump.numerics),
        mechanics_options=MechanicsOptions() if mechanics is None else mechanics,
        coupling_options=cp.coupling_options_from(pump.numerics),
    )


BATCH_MODES = ("auto", "vmap", "map")


def batch_mode(batch: str) -> str:
    """The way a batch of operating points is solved: ``"vmap"`` vectorises the points (every
    member runs the loops of the slowest; what an accelerator wants), ``"map"`` runs them one
    after the other inside the one compiled program (``jax.lax.map``: each point stops at its
    own convergence).

    ``"auto"``: ``"map"`` on a CPU, else ``"vmap"``. On a CPU vectorising gains nothing and
    the waiting costs: one pitch of ref-8.2cc vmapped over 60 copies of one point took
    90.6 ms a point against 95.4 ms for the point alone (the work is arithmetic, not
    dispatch), and over 60 different points 299 ms a point (a step that one member must redo
    in sub-steps is redone for all)."""
    if batch not in BATCH_MODES:
        raise ValueError(f"batch = {batch!r}; allowed: one of {', '.join(BATCH_MODES)}")
    if batch == "auto":
        return "map" if jax.default_backend() == "cpu" else "vmap"
    return batch


def _batched(fn, model, op, *extra, batch="auto"):
    fields = jnp.broadcast_arrays(op.speed, op.p_suction, op.p_delivery, op.temperature)
    shape = fields[0].shape
    if shape == ():
        return fn(model, op, *extra)
    flat = OperatingPoint(*(jnp.reshape(x, (-1,)) for x in fields))
    if batch_mode(batch) == "map":
        out = jax.lax.map(lambda o: fn(model, o, *extra), flat)
    else:
        axes = (None, 0) + (None,) * len(extra)
        out = jax.vmap(fn, in_axes=axes)(model, flat, *extra)
    return jax.tree_util.tree_map(lambda x: jnp.reshape(x, shape + x.shape[1:]), out)


def _solve_hydraulics(model: Model, op: OperatingPoint) -> HydraulicResult:
    hyd = model.hydraulics
    sol = st.periodic_steady_state(hyd, op, model.options)
    return steady_result(hyd, op, model.options, sol, model.geometry.sealed_displacement)


@eqx.filter_jit
def solve_hydraulics(model: Model, op: OperatingPoint, batch: str = "auto") -> HydraulicResult:
    """The hydraulic steady state at ``op`` with the gears held at the model's micromotion; a
    batched ``op`` (arrays of equal shape) is solved as ``batch`` says (:func:`batch_mode`),
    the batch axis leading every output."""
    return _batched(_solve_hydraulics, model, op, batch=batch)


def _solve(model: Model, op: OperatingPoint, ecc0) -> cp.PumpResult:
    return cp.coupled_steady_state(
        model.pump,
        model.geometry,
        op,
        model.options,
        model.mechanics_options,
        model.coupling_options,
        ecc0,
    )


@eqx.filter_jit
def solve(model: Model, op: OperatingPoint, ecc0=None, batch: str = "auto") -> cp.PumpResult:
    """The coupled steady state at ``op`` (pressures, flows, forces, torques, bearings); a
    batched ``op`` (arrays of equal shape) is solved as ``batch`` says (:func:`batch_mode`:
    vmapped on an accelerator, one point after the other in the compiled program on a CPU),
    the batch axis leading every output.

    ``ecc0`` (2, 2): starting journal eccentricities in m (default
    :func:`gpjax_pump.coupling.default_start`).
    """
    if ecc0 is None:
        ecc0 = cp.default_start(model.pump)
    ecc0 = jnp.asarray(ecc0, dtype=jnp.float64)
    return _batched(_solve, model, op, ecc0, batch=batch)


def check_operating_point(
    speed_rpm, p_delivery_bar, p_suction_bar=0.0, temperature_degC=40.0
) -> None:
    """Raise :class:`PumpFileError` naming the value and the allowed range, before any work."""
    values = {
        "speed_rpm": speed_rpm,
        "p_delivery_bar": p_delivery_bar,
        "p_suction_bar": p_suction_bar,
        "temperature_degC": temperature_degC,
    }
    problems = []
    for key, v in values.items():
        q = LIMITS[key]
        for x in jnp.ravel(jnp.asarray(v, dtype=float)).tolist():
            if not q.in_range(x):
                problems.append(
                    PumpFileError(
                        f"operating point: {key} = {x!r} is outside {q.interval()} {q.text}",
                        key=key,
                        value=x,
                        allowed=q.allowed(),
                    )
                )
                break
    # The model has no reverse flow: delivery below suction converges to a meaningless state.
    # Equal pressures (no load) are allowed, as in bench files.
    pd, ps = np.broadcast_arrays(
        np.asarray(p_delivery_bar, dtype=float), np.asarray(p_suction_bar, dtype=float)
    )
    low = np.flatnonzero(pd.ravel() < ps.ravel())
    if low.size:
        x, y = float(pd.ravel()[low[0]]), float(ps.ravel()[low[0]])
        problems.append(
            PumpFileError(
                f"operating point: p_delivery_bar = {x:g} bar is below p_suction_bar = {y:g} "
                "bar; delivery pressure must not be below suction pressure (both gauge)",
                key="p_delivery_bar",
                value=x,
                allowed=f"a delivery pressure >= the suction pressure ({y:g} bar)",
            )
        )
    if problems:
        raise PumpFileError(problems[0].reason, key=problems[0].key, problems=problems)


def simulate(
    pump: Pump,
    speed_rpm: float,
    p_delivery_bar: float,
    p_suction_bar: float = 0.0,
    temperature_degC: float = 40.0,
    model: Model | None = None,
) -> cp.PumpResult:
    """Coupled steady state at one operating point, gauge pressures in bar (checks the inputs
    first)."""
    check_operating_point(speed_rpm, p_delivery_bar, p_suction_bar, temperature_degC)
    model = build_model(pump) if model is None else model
    op = operating_point(speed_rpm, p_delivery_bar, p_suction_bar, temperature_degC)
    return solve(model, op)


def _xy(v) -> dict:
    return {"x": float(v[0]), "y": float(v[1])}


def _gears(fn) -> dict:
    return {"driving": fn(0), "driven": fn(1)}


def to_engineering(res) -> dict:
    """The JSON-ready values of one (unbatched) result, engineering units in the keys.

    A :class:`PumpResult` gives the hydraulic keys of
    :func:`gpjax_pump.hydraulics.results.to_engineering` and the mechanical ones; ``converged``
    and ``result`` then describe the whole coupled solve. A :class:`HydraulicResult` gives the
    hydraulic keys only.
    """
    if isinstance(res, HydraulicResult):
        return _hydraulic_engineering(res)
    out = _hydraulic_engineering(res.hydraulic)
    m = res.mechanics
    code = int(res.result)
    out.pop("converged")
    out.pop("result")
    out["newton_iterations"] = out.pop("iterations")
    mm = 1e-3
    out.update(
        {
            "torque_Nm": float(m.torque),
            "theoretical_torque_Nm": float(m.theoretical_torque),
            "hydromechanical_efficiency": float(m.hydromechanical_efficiency),
            "overall_efficiency": float(m.overall_efficiency),
            "torque_loss_Nm": {k: float(v) for k, v in m.torque_loss.items()},
            "gear_force_N": _gears(
                lambda j: {
                    **_xy(m.gear_force[j]),
                    "magnitude": float(jnp.linalg.norm(m.gear_force[j])),
                }
            ),
            "contact_force_N": float(m.contact_force),
            "eccentricity_ratio": _gears(lambda j: float(m.eccentricity_ratio[j])),
            "attitude_deg": _gears(lambda j: float(jnp.degrees(m.attitude_angle[j]))),
            "min_film_mm": _gears(lambda j: float(m.min_film[j]) / mm),
            "gear_centre_offset_mm": _gears(
                lambda j: {k: v / mm for k, v in _xy(m.centre_offset[j]).items()}
            ),
            "effective_centre_distance_mm": float(m.effective_centre_distance) / mm,
            "flank_gap_mm": float(m.flank_gap) / mm,
            "mesh_friction_coefficient": float(m.mesh_friction),
            "mesh_friction_in_range": bool(m.mesh_friction_valid),
            "coupling_iterations": int(res.coupling_iterations),
            "coupling_change_um": float(res.coupling_change) / 1e-6,
            "converged": bool(code == cp.CONVERGED),
            "result": cp.RESULT_MESSAGES[code],
        }
    )
    return out


def model_outputs(pump: Pump, geometry, op: OperatingPoint, rebuild_geometry: bool = False):
    """(delivered flow m^3/s, shaft torque N m, converged) of a batched operating point.

    Traceable in the pump's numbers: what a calibration fits (its residuals and their Jacobian)
    and ``bench synth`` writes. A point counts as converged only where the coupled solve
    converged and both outputs are finite. ``rebuild_geometry`` builds the tables from ``pump``
    inside the trace, for a parameter that changes the geometry; otherwise ``geometry`` (built
    for the same geometry keys) is used as is.
    """
    geo = build_geometry(pump) if rebuild_geometry else geometry
    model = build_model(pump, geometry=geo)
    res = solve(model, op)
    converged = res.converged & jnp.isfinite(res.flow) & jnp.isfinite(res.torque)
    return res.flow, res.torque, converged


def _forward(pump, geometry, op):
    return model_outputs(pump, geometry, op)


def forward(pump: Pump, geometry, op: OperatingPoint, programs=None):
    """:func:`model_outputs` compiled, the geometry given: what ``bench synth`` evaluates.

    ``programs``: a folder for the exported program (:func:`gpjax_pump.exported.cached_call`),
    so that a later process loads it instead of tracing the solve again; None: a plain jit.
    The pump's name and description are dropped first, so pumps that differ only in their
    numbers share one program.
    """
    from .exported import cached_call
    from .pump.model import anonymous

    args = (anonymous(pump), geometry, op)
    return cached_call(_forward, "simulate-forward", args, programs)[0]
