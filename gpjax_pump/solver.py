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

import dataclasses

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
from .mechanics.balance import MESH_FRICTION_RANGES, MechanicsOptions
from .pump.errors import PumpFileError
from .pump.model import Pump

__all__ = [
    "BATCH_MODES",
    "DISPLACEMENT_BASES",
    "ISO8426_PRESSURE_BAR",
    "ISO8426_SPEEDS_RPM",
    "ISO8426_TEMPERATURE_DEGC",
    "MechanicsOptions",
    "Model",
    "NOT_PHYSICAL_ENERGY",
    "NOT_PHYSICAL_FLOW",
    "NOT_PHYSICAL_SWEPT",
    "NOT_PHYSICAL_TORQUE",
    "OperatingPoint",
    "PumpResult",
    "RESULT_MESSAGES",
    "batch_mode",
    "build_model",
    "cached_hydraulic_solver",
    "check_operating_point",
    "derived_displacement",
    "forward",
    "iso8426_points",
    "model_outputs",
    "on_basis",
    "operating_point",
    "physical_result",
    "physics_warnings",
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
Array = jax.Array


class Model(eqx.Module):
    """A pump ready to solve: its geometry, the chamber ODE at a fixed micromotion (for
    :func:`solve_hydraulics`), the displacement its efficiencies are computed against and the
    numerical and modelling options (static)."""

    pump: Pump
    geometry: Geometry
    hydraulics: Hydraulics
    displacement: Array
    options: st.SolverOptions = eqx.field(static=True)
    mechanics_options: MechanicsOptions = eqx.field(static=True, default=MechanicsOptions())
    coupling_options: cp.CouplingOptions = eqx.field(static=True, default=cp.CouplingOptions())
    displacement_basis: str = eqx.field(static=True, default="eq102")


# The displacement bases (see :func:`build_model`).
DISPLACEMENT_BASES = ("auto", "nominal", "derived", "eq102")
# ISO 8426's derived displacement, as a bench determines it: the slope of the delivered flow
# against speed at the lowest pressure difference. [ours] five speeds, free flow (0 bar gauge
# on both ports), the oil at 40 degC, the reference temperature of the ISO VG grades.
ISO8426_SPEEDS_RPM = (500.0, 1000.0, 1500.0, 2000.0, 2500.0)
ISO8426_PRESSURE_BAR = 0.0
ISO8426_TEMPERATURE_DEGC = 40.0


def iso8426_points() -> OperatingPoint:
    """The operating points of the derived displacement (a batch of five)."""
    speeds = np.asarray(ISO8426_SPEEDS_RPM)
    return operating_point(
        speeds,
        np.full_like(speeds, ISO8426_PRESSURE_BAR),
        np.full_like(speeds, ISO8426_PRESSURE_BAR),
        np.full_like(speeds, ISO8426_TEMPERATURE_DEGC),
    )


def derived_displacement(model: Model, solver=None):
    """ISO 8426's derived displacement of ``model``'s pump from its own flows (m^3).

    The least-squares slope of the delivered flow against speed over :func:`iso8426_points`,
    solved with the gears at the model's micromotion (by default the bushing gap toward
    suction and concentric journals: at free flow the bearings carry next to nothing).
    ``solver(model, op)`` solves the batch (default :func:`solve_hydraulics`). Returns
    ``(displacement, flows, converged)``: the slope, the five flows (m^3/s) and whether
    every point converged.
    """
    op = iso8426_points()
    res = (solve_hydraulics if solver is None else solver)(model, op)
    n = np.asarray(ISO8426_SPEEDS_RPM) / 60.0  # rev/s
    q = jnp.asarray(res.flow)
    nc = n - n.mean()
    slope = jnp.sum(nc * (q - jnp.mean(q))) / np.sum(nc * nc)
    converged = jnp.all(res.solution.result == st.CONVERGED)
    return slope, q, converged


def cached_hydraulic_solver(programs):
    """A ``solver`` for :func:`derived_displacement` that keeps its compiled program in the
    folder ``programs`` (:func:`gpjax_pump.exported.cached_call`), or None for a plain jit."""
    if programs is None:
        return None
    from .exported import cached_call

    return lambda model, op: cached_call(
        solve_hydraulics, "derived-displacement", (model, op), programs
    )[0]


def build_model(
    pump: Pump,
    micromotion: Micromotion | None = None,
    geometry: Geometry | None = None,
    mechanics: MechanicsOptions | None = None,
    displacement_basis: str = "auto",
    solver=None,
) -> Model:
    """Geometry (or the one given, built for this pump), chamber ODE and displacement basis.

    ``micromotion`` fixes the gear centres for :func:`solve_hydraulics` (default: the bushing
    gap toward suction, concentric journals); :func:`solve` finds them itself. ``mechanics``
    chooses the torque losses included (default: all).

    ``displacement_basis``: what the theoretical flow and torque, and so every efficiency,
    are computed against (ISO 4409 asks for it to be stated):

    * ``"nominal"``: the pump file's ``pump.nominal_displacement_cc`` (the catalogue value);
    * ``"derived"``: ISO 8426's derived displacement of the model itself
      (:func:`derived_displacement`: five hydraulic solves at free flow, ``solver`` if given);
    * ``"eq102"``: the thesis's Eq. 102, each tooth space's swing from under the housing to
      its minimum (no solve);
    * ``"auto"`` (default): nominal where the pump file states it, else derived.

    A derived displacement whose solves do not all converge falls back to Eq. 102, and the
    basis says so (``"eq102 (derived did not converge)"``).
    """
    if displacement_basis not in DISPLACEMENT_BASES:
        raise ValueError(
            f"displacement_basis = {displacement_basis!r}; allowed: one of "
            + ", ".join(DISPLACEMENT_BASES)
        )
    geo = build_geometry(pump) if geometry is None else geometry
    model = Model(
        pump=pump,
        geometry=geo,
        hydraulics=hydraulics(pump, geo, micromotion),
        displacement=jnp.asarray(geo.sealed_displacement),
        options=st.options_from(pump.numerics),
        mechanics_options=MechanicsOptions() if mechanics is None else mechanics,
        coupling_options=cp.coupling_options_from(pump.numerics),
        displacement_basis="eq102",
    )
    basis = displacement_basis
    if basis == "auto":
        nominal = pump.nominal_displacement
        stated = not isinstance(nominal, jax.core.Tracer) and float(nominal) > 0.0
        basis = "nominal" if stated else "derived"
    if basis == "nominal":
        if not isinstance(pump.nominal_displacement, jax.core.Tracer) and not (
            float(pump.nominal_displacement) > 0.0
        ):
            raise PumpFileError(
                "displacement basis 'nominal' needs pump.nominal_displacement_cc > 0",
                key="pump.nominal_displacement_cc",
                value=0.0,
                allowed="a displacement > 0 cc",
            )
        return _with_basis(model, pump.nominal_displacement, "nominal")
    if basis == "derived":
        v, _, ok = derived_displacement(model, solver)
        if isinstance(ok, jax.core.Tracer) or bool(ok):
            return _with_basis(model, v, "derived")
        return _with_basis(model, geo.sealed_displacement, "eq102 (derived did not converge)")
    return model


def _with_basis(model: Model, displacement, basis: str) -> Model:
    model = eqx.tree_at(lambda m: m.displacement, model, jnp.asarray(displacement))
    return dataclasses.replace(model, displacement_basis=basis)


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
    return steady_result(
        hyd, op, model.options, sol, model.displacement, basis=model.displacement_basis
    )


@eqx.filter_jit
def solve_hydraulics(model: Model, op: OperatingPoint, batch: str = "auto") -> HydraulicResult:
    """The hydraulic steady state at ``op`` with the gears held at the model's micromotion; a
    batched ``op`` (arrays of equal shape) is solved as ``batch`` says (:func:`batch_mode`),
    the batch axis leading every output."""
    return _batched(_solve_hydraulics, model, op, batch=batch)


def _solve(model: Model, op: OperatingPoint, ecc0) -> cp.PumpResult:
    res = cp.coupled_steady_state(
        model.pump,
        model.geometry,
        op,
        model.options,
        model.mechanics_options,
        model.coupling_options,
        ecc0,
    )
    res = on_basis(res, op, model.displacement, model.displacement_basis)
    return eqx.tree_at(lambda r: r.result, res, physical_result(res, op, model.geometry))


# Result codes beyond the coupled solve's (:data:`gpjax_pump.coupling.RESULT_MESSAGES`): a
# solve that converged to a state no pump can be in. The bounds are physics, not a basis:
# what the tooth spaces sweep (Eq. 102) bounds the flow, energy the torque.
NOT_PHYSICAL_FLOW = 11
NOT_PHYSICAL_SWEPT = 12
NOT_PHYSICAL_TORQUE = 13
NOT_PHYSICAL_ENERGY = 14
RESULT_MESSAGES = {
    **cp.RESULT_MESSAGES,
    NOT_PHYSICAL_FLOW: "not physical: the delivered flow is not positive",
    NOT_PHYSICAL_SWEPT: "not physical: the delivered flow exceeds what the tooth spaces sweep "
    "(Eq. 102 displacement times speed)",
    NOT_PHYSICAL_TORQUE: "not physical: the shaft torque is not positive",
    NOT_PHYSICAL_ENERGY: "not physical: the shaft power is below the hydraulic power Q dp "
    "(overall efficiency above 1)",
}


def physical_result(res: cp.PumpResult, op: OperatingPoint, geometry: Geometry):
    """``res.result``, or where the solve converged to an unphysical state, the code of the
    first bound it breaks (jit- and vmap-able). The swept bound allows 0.1 % for the tables'
    interpolation."""
    q = res.hydraulic.flow
    swept = geometry.sealed_displacement * op.speed / (2.0 * np.pi)
    dp = op.p_delivery - op.p_suction
    m = res.mechanics.torque
    code = jnp.where(q <= 0.0, NOT_PHYSICAL_FLOW, cp.CONVERGED)
    code = jnp.where((code == cp.CONVERGED) & (q > 1.001 * swept), NOT_PHYSICAL_SWEPT, code)
    code = jnp.where((code == cp.CONVERGED) & (m <= 0.0), NOT_PHYSICAL_TORQUE, code)
    energy = (dp > 0.0) & (m * op.speed < q * dp)
    code = jnp.where((code == cp.CONVERGED) & energy, NOT_PHYSICAL_ENERGY, code)
    return jnp.where(res.result == cp.CONVERGED, code, res.result)


def on_basis(res: cp.PumpResult, op: OperatingPoint, displacement, basis: str) -> cp.PumpResult:
    """``res`` (solved against Eq. 102) with its theoretical flow and torque, efficiencies and
    the parts they feed restated against ``displacement`` (jit- and vmap-able).

    The pressure part of the torque loss is the mean pressure torque in excess of the
    theoretical torque, and the displacement part of the flow deficit the theoretical flow in
    excess of the swept volume's: both move by the change of basis, so the losses still add
    up to shaft minus theoretical torque and the deficit's parts to the deficit.
    """
    h, m = res.hydraulic, res.mechanics
    rev = op.speed / (2.0 * np.pi)
    dp = op.p_delivery - op.p_suction
    q_th = displacement * rev
    t_th = displacement * dp / (2.0 * np.pi)
    breakdown = dict(h.flow_deficit_breakdown)
    breakdown["displacement"] = breakdown["displacement"] + (q_th - h.theoretical_flow)
    h = eqx.tree_at(
        lambda r: (
            r.theoretical_flow,
            r.volumetric_efficiency,
            r.flow_deficit,
            r.flow_deficit_breakdown,
            r.displacement,
        ),
        h,
        (q_th, h.flow / q_th, q_th - h.flow, breakdown, jnp.asarray(displacement)),
    )
    h = dataclasses.replace(h, displacement_basis=basis)
    loss = dict(m.torque_loss)
    loss["pressure"] = loss["pressure"] + (m.theoretical_torque - t_th)
    m = eqx.tree_at(
        lambda r: (r.theoretical_torque, r.hydromechanical_efficiency, r.torque_loss),
        m,
        (t_th, t_th / m.torque, loss),
    )
    return eqx.tree_at(lambda r: (r.hydraulic, r.mechanics), res, (h, m))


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


def physics_warnings(values: dict, closed_below_um: float = 0.0) -> list[str]:
    """What a reader of :func:`to_engineering`'s values should know before trusting them: a
    friction law used outside its stated range, tips in contact with the housing.

    ``closed_below_um``: the pump's ``leakage.tip.closed_below_um``. A tip reaching less than
    that beyond the bore is not worth a warning: the tip gap is taken as closed below it
    anyway (a run-in bore, cut at a few operating points, is passed by a fraction of a
    micrometre at others)."""
    out = []
    if values.get("mesh_friction_outside"):
        out.append(
            "the mesh friction coefficient's law is used outside its stated range: "
            + values["mesh_friction_outside"]
        )
    for gear, t in values.get("tip_interference", {}).items():
        if t["depth_um"] > closed_below_um:
            out.append(
                f"the {gear} gear's tips reach {t['depth_um']:.1f} um beyond the bore over "
                f"{t['extent_deg']:.1f} deg of the wall; that arc is treated as a bore worn "
                "to the tips, in contact (zero gap)"
            )
    return out


def _loaded(eta, m) -> float | None:
    return float(eta) if float(m.theoretical_torque) != 0.0 else None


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
            # Without a pressure difference the pump does no hydraulic work, and neither
            # efficiency is defined (ISO 4409 states them under load): null, not 0.
            "hydromechanical_efficiency": _loaded(m.hydromechanical_efficiency, m),
            "overall_efficiency": _loaded(m.overall_efficiency, m),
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
            "mesh_friction_law": m.mesh_friction_law,
            "mesh_friction_in_range": bool(m.mesh_friction_valid),
            "mesh_friction_outside": "; ".join(
                f"{name} ({allowed})"
                for (name, allowed), ok in zip(
                    MESH_FRICTION_RANGES, np.asarray(m.mesh_friction_flags), strict=True
                )
                if not ok
            ),
            "mesh_transmitted_torque_Nm": float(m.mesh_transmitted_torque),
            "tip_interference": _gears(
                lambda j: {
                    "depth_um": float(m.tip_interference[j, 0]) / 1e-6,
                    "extent_deg": float(np.degrees(m.tip_interference[j, 1])),
                }
            ),
            "coupling_iterations": int(res.coupling_iterations),
            "coupling_change_um": float(res.coupling_change) / 1e-6,
            "converged": bool(code == cp.CONVERGED),
            "result": RESULT_MESSAGES[code],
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
    # Flow and torque do not depend on the displacement basis; Eq. 102 needs no solve.
    model = build_model(pump, geometry=geo, displacement_basis="eq102")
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
