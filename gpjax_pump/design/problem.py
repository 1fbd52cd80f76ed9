"""A design problem: design variables in, objectives and constraints with their gradients out.

The variables are pump-file keys (tooth, tool, groove, housing, gap or leakage numbers) moved
inside bounds by a logistic transform, x = lo + (hi - lo) sigmoid(u), so that the optimiser
works unbounded in u. One evaluation sets them in the pump, builds the geometry tables from it
inside the trace (for a key of the geometry), solves the coupled steady state at every operating
point, and reduces the results to each objective's smooth mean over the points and to the
constraints; ``jax.jacfwd`` gives their derivatives with respect to u in the same program, so
an evaluation with its gradient costs one pass with n tangents (n variables).

The tables' window (the angles cut with the other gear and the grooves, a static index set)
is the union of the windows at the corners of the bounds
(:func:`gpjax_pump.geometry.tables.envelope_window`): one compiled program serves the whole
study, and the before and after reports use the same window as the optimiser did.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import units as u
from ..calibration.keys import is_geometry_key
from ..geometry.build import build_geometry
from ..geometry.tables import envelope_window
from ..hydraulics.model import OperatingPoint
from ..pump import involute as inv
from ..pump import schema
from ..pump.errors import PumpFileError
from ..pump.model import Pump, get_si, set_si
from ..solver import build_model, solve
from .constraints import constraint_values, sealing_problems
from .objectives import point_values


def _dtype_name(x) -> str:
    return x.dtype.name if hasattr(x, "dtype") else np.asarray(x).dtype.name


def _leaf_key(x):
    if hasattr(x, "shape") and hasattr(x, "dtype"):
        a = np.asarray(x)
        return ("array", a.shape, a.dtype.name, hashlib.sha256(a.tobytes()).hexdigest())
    try:
        hash(x)
    except TypeError:
        return ("repr", repr(x))
    return x


_PROGRAMS: dict = {}
"""Compiled design programs by the structure of the problem (two problems of one shape, e.g.
a study and its command-line twin, share one)."""

OUTPUT_NAMES = ("flow_lpm", "torque_Nm")
"""Rows after the objectives and constraints: the mean flow and torque over the points."""

CONSTRAINT_NAMES = (
    "tip_thickness",
    "contact_ratio",
    "backlash",
    "undercut",
    "groove_sealing",
    "displacement",
)


class _Design(eqx.Module):
    pump: Pump
    geometry: object
    op: OperatingPoint
    lo: jax.Array
    hi: jax.Array
    displacement0: jax.Array
    width0: jax.Array
    closed0: jax.Array
    keys: tuple = eqx.field(static=True)
    objectives: tuple = eqx.field(static=True)
    window: tuple = eqx.field(static=True)
    rebuild: bool = eqx.field(static=True)
    hold_displacement: bool = eqx.field(static=True)


def _closed_form(pump):
    g = pump.gears
    r_a = inv.tip_radius(g.module, g.teeth, g.profile_shift, pump.tool.dedendum_coeff)
    return inv.displacement_closed_form(
        g.centre_distance, g.module, g.teeth, g.pressure_angle, r_a, g.width
    )


def _pump_at(x, d: _Design):
    pump = d.pump
    for i, k in enumerate(d.keys):
        pump = set_si(pump, k, x[i])
    if d.hold_displacement:
        # The width that keeps the displacement: the closed form (Eq. 102's involute limit) is
        # proportional to the width, so scaling by its ratio holds the tables' displacement to
        # the closed form's relative accuracy in the tooth's change (checked in the report).
        w = d.width0 * d.closed0 / (_closed_form(pump) / pump.gears.width)
        pump = set_si(pump, "gears.width_mm", w)
    return pump


def _design_point(u_, d: _Design):
    """The pump and its geometry at u (the first of the two programs)."""
    x = d.lo + (d.hi - d.lo) * jax.nn.sigmoid(u_)
    pump = _pump_at(x, d)
    geo = build_geometry(pump, window=d.window) if d.rebuild else d.geometry
    return pump, geo


def _outputs(pump, geo, d: _Design):
    """Objectives, constraints and the report of a pump and its geometry (the second)."""
    model = build_model(pump, geometry=geo, displacement_basis="eq102")
    res = solve(model, d.op)
    smooth_o, true_o = point_values(res, d.op, geo, d.objectives)
    smooth_c, true_c = constraint_values(pump, geo, model.hydraulics, d.displacement0)
    converged = res.converged & jnp.isfinite(res.flow) & jnp.isfinite(res.torque)
    vec = jnp.concatenate(
        [
            jnp.stack([jnp.mean(smooth_o[n]) for n in d.objectives]),
            jnp.stack([smooth_c[n] for n in CONSTRAINT_NAMES]),
            jnp.stack([jnp.mean(res.flow) / u.LPM, jnp.mean(res.torque)]),
        ]
    )
    report = {
        "objectives": true_o,
        "objectives_smooth": smooth_o,
        "constraints": true_c,
        "flow": res.flow,
        "torque": res.torque,
        "volumetric_efficiency": res.hydraulic.volumetric_efficiency,
        "hydromechanical_efficiency": res.mechanics.hydromechanical_efficiency,
        "chamber_pressure_max": res.hydraulic.chamber_pressure_max,
        "chamber_pressure_min": res.hydraulic.chamber_pressure_min,
        "chamber_pressure": res.hydraulic.chamber_pressure[:, 0],
        "converged": converged,
        "width": pump.gears.width,
    }
    return vec, report


def _point_and_tangents(u_, d: _Design):
    """The first program with its tangents: the pump's and the tables' floating-point leaves
    and their derivatives along each u_i (stacked on a leading axis)."""

    def g(v):
        return eqx.filter(_design_point(v, d), eqx.is_inexact_array)

    def one(e):
        return jax.jvp(g, (u_,), (e,))

    # Under vmap the primal does not depend on the batched tangent: it is computed once.
    return jax.vmap(one, out_axes=(None, 0))(jnp.eye(u_.shape[0]))


def _point_only(u_, d: _Design):
    return eqx.filter(_design_point(u_, d), eqx.is_inexact_array)


def _outputs_and_jac(diff, tangents, rest, d: _Design):
    """The second program with its tangents: (vec, d vec / du (rows: vec, columns: u), report)."""

    def f(x):
        vec, report = _outputs(*eqx.combine(x, rest), d)
        return vec, report

    def one(t):
        return jax.jvp(f, (diff,), (t,), has_aux=True)

    vec, dvec, report = jax.vmap(one, out_axes=(None, 0, None))(tangents)
    return vec, dvec.T, report


def _outputs_only(diff, rest, d: _Design):
    return _outputs(*eqx.combine(diff, rest), d)


@dataclasses.dataclass
class Variable:
    """One design variable: its pump-file key and unit, and its values in that unit."""

    key: str
    initial: float
    lower: float
    upper: float

    @property
    def unit(self) -> str:
        return schema.field(self.key).unit_text or "-"

    @property
    def scale(self) -> float:
        return schema.field(self.key).scale


@dataclasses.dataclass
class Evaluation:
    """One design evaluated: the variables (file units), the smooth objective means and
    constraint values, the mean flow and torque (``outputs``), their Jacobian d/du (rows:
    objectives, :data:`CONSTRAINT_NAMES`, :data:`OUTPUT_NAMES`), and the true per-point values
    (``report``)."""

    u: np.ndarray
    x: np.ndarray
    objectives: dict
    constraints_smooth: dict
    outputs: dict
    jac: np.ndarray | None
    report: dict

    @property
    def converged(self) -> bool:
        return bool(np.all(self.report["converged"]))

    def gradient(self, problem: DesignProblem, row: str) -> np.ndarray:
        """d(row)/d(variable in its file unit): an objective, constraint or output name."""
        names = [*problem.objectives, *CONSTRAINT_NAMES, *OUTPUT_NAMES]
        s = 1.0 / (1.0 + np.exp(-self.u))
        dx_du = (problem._hi - problem._lo) * s * (1.0 - s) / problem._scale
        return self.jac[names.index(row)] / dx_du


DEFAULT_SPAN = 0.25
"""Default bounds: the initial value -+25 % (clipped to the key's schema range)."""


def variables_for(pump: Pump, keys: Sequence[str], bounds: dict | None) -> list[Variable]:
    """The design variables, checked (raises :class:`PumpFileError` naming the key)."""
    from ..calibration.keys import check_fit_keys

    keys = check_fit_keys(keys)
    bounds = dict(bounds or {})
    problems = []
    for k in bounds:
        if k not in keys:
            problems.append(
                PumpFileError(
                    f"--bounds {k}: not among the --vary keys ({', '.join(keys)})",
                    key=k,
                    value=k,
                    allowed="one of the --vary keys",
                )
            )
    out = []
    for k in keys:
        spec = schema.field(k)
        x0 = float(get_si(pump, k)) / spec.scale
        if k in bounds:
            lo, hi = bounds[k]
        elif x0 != 0.0:
            lo, hi = sorted((x0 * (1 - DEFAULT_SPAN), x0 * (1 + DEFAULT_SPAN)))
            lo = max(lo, spec.low) if spec.low is not None else lo
            hi = min(hi, spec.high) if spec.high is not None else hi
        else:
            problems.append(
                PumpFileError(
                    f"{k} starts at 0, so no default range can be scaled from it; give "
                    f"--bounds {k}=lo:hi",
                    key=k,
                    value=x0,
                    allowed="explicit bounds",
                )
            )
            continue
        if not (
            np.isfinite(lo)
            and np.isfinite(hi)
            and lo < hi
            and spec.in_range(lo)
            and spec.in_range(hi)
        ):
            problems.append(
                PumpFileError(
                    f"--bounds {k}={lo:g}:{hi:g}: need lo < hi, both {spec.allowed()}",
                    key=k,
                    value=(lo, hi),
                    allowed=spec.allowed(),
                )
            )
            continue
        if not lo < x0 < hi:
            problems.append(
                PumpFileError(
                    f"--bounds {k}={lo:g}:{hi:g}: the pump's value {x0:g} must lie strictly "
                    "inside the bounds",
                    key=k,
                    value=(lo, hi),
                    allowed=f"lo < {x0:g} < hi",
                )
            )
            continue
        out.append(Variable(k, x0, lo, hi))
    if problems:
        raise PumpFileError.collect(problems, source="--vary/--bounds")
    return out


class DesignProblem:
    """Objectives and constraints of a pump over operating points, in the variables' u."""

    def __init__(
        self,
        pump: Pump,
        variables: Sequence[Variable],
        objectives: Sequence[str],
        op: OperatingPoint,
        *,
        geometry=None,
        hold_displacement: bool = False,
        progress=None,
    ):
        self.pump = pump
        self.variables = list(variables)
        self.objectives = tuple(objectives)
        self.keys = tuple(v.key for v in self.variables)
        shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in jax.tree_util.tree_leaves(op)))
        if len(shape) != 1:
            raise ValueError("op: a design study needs a 1-D batch of operating points")
        op = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(jnp.asarray(x, float), shape), op)
        self.op = op
        self.progress = progress or (lambda msg: None)
        self.rebuild = any(is_geometry_key(k) for k in self.keys) or hold_displacement
        scale = np.array([v.scale for v in self.variables])
        self._lo = np.array([v.lower for v in self.variables]) * scale
        self._hi = np.array([v.upper for v in self.variables]) * scale
        self._scale = scale
        corners = []
        if self.rebuild:
            geo_idx = [i for i, k in enumerate(self.keys) if is_geometry_key(k)]
            for combo in itertools.product((0, 1), repeat=len(geo_idx)):
                p = pump
                for i, c in zip(geo_idx, combo, strict=True):
                    p = set_si(p, self.keys[i], (self._lo, self._hi)[c][i])
                corners.append(p)
        self.window = envelope_window([pump, *corners])
        if geometry is None or self.rebuild:
            self.progress("building the initial geometry")
            geometry = build_geometry(pump, window=self.window)
        self.geometry = geometry
        problems = sealing_problems(
            build_model(pump, geometry=geometry, displacement_basis="eq102").hydraulics
        )
        if problems:
            raise PumpFileError.collect(
                [
                    PumpFileError(t, key=t.split(":")[0], value=t, allowed="sealing grooves")
                    for t in problems
                ],
                source=pump.name or "pump",
            )
        self._d = _Design(
            pump=pump,
            geometry=geometry,
            op=op,
            lo=jnp.asarray(self._lo),
            hi=jnp.asarray(self._hi),
            displacement0=jnp.asarray(geometry.sealed_displacement),
            width0=jnp.asarray(pump.gears.width),
            closed0=jnp.asarray(_closed_form(pump) / pump.gears.width),
            keys=self.keys,
            objectives=self.objectives,
            window=self.window,
            rebuild=self.rebuild,
            hold_displacement=hold_displacement,
        )
        # The pump's and the tables' leaves that are not floats (counts, indices) and the
        # static fields: the same at every u, handed to the second program as constants.
        x0 = [v.initial for v in self.variables]
        self._rest = eqx.partition((self.pump_at(x0), geometry), eqx.is_inexact_array)[1]

    # -- transforms (file units) --------------------------------------------------------------

    def x_of(self, u_) -> np.ndarray:
        s = 1.0 / (1.0 + np.exp(-np.asarray(u_, dtype=float)))
        return (self._lo + (self._hi - self._lo) * s) / self._scale

    def u_of(self, x) -> np.ndarray:
        t = (np.asarray(x, dtype=float) * self._scale - self._lo) / (self._hi - self._lo)
        return np.log(t) - np.log1p(-t)

    def pump_at(self, x) -> Pump:
        """The pump with the variables at ``x`` (file units), the width held if asked."""
        u_ = jnp.asarray(self.u_of(x))
        return _pump_at(self._d.lo + (self._d.hi - self._d.lo) * jax.nn.sigmoid(u_), self._d)

    # -- evaluation ---------------------------------------------------------------------------

    def _compiled(self, name: str, fn, args, static):
        """``fn(*args, *static)`` compiled ahead of time, shared by the problems of one shape.

        The evaluation is two programs: the pump and its tables (with their tangents), then
        the solve and the reductions. One program of both compiled for 7-18 min on this 2-core
        machine (XLA's time grows faster than the program); apart, each is about the size of a
        program the rest of the package compiles. XLA's lowest backend optimisation level
        halved the plain table build's compilation but made the tangent program 5x slower to
        run, so the default level stays.
        """
        leaves, treedef = jax.tree_util.tree_flatten(args)
        key = (name, treedef, tuple((np.shape(x), _dtype_name(x)) for x in leaves))
        key += (jax.tree_util.tree_structure(static),)
        key += tuple(_leaf_key(x) for x in jax.tree_util.tree_leaves(static))
        if key not in _PROGRAMS:

            def call(*a):
                return fn(*a, *static)

            _PROGRAMS[key] = jax.jit(call).lower(*args).compile()
        return _PROGRAMS[key](*args)

    def evaluate(self, u_, gradient: bool = True) -> Evaluation:
        u_ = jnp.asarray(u_, dtype=jnp.float64)
        dyn, static = eqx.partition(self._d, eqx.is_array)

        def design(dyn_, static_):
            return eqx.combine(dyn_, static_)

        if gradient:
            diff, tangents = self._compiled(
                "design-point-tangents",
                lambda v, dd, st: _point_and_tangents(v, design(dd, st)),
                (u_, dyn),
                (static,),
            )
            vec, jac, report = self._compiled(
                "design-outputs-tangents",
                lambda x, t, dd, st, rest: _outputs_and_jac(x, t, rest, design(dd, st)),
                (diff, tangents, dyn),
                (static, self._rest),
            )
            jac = np.asarray(jac)
        else:
            diff = self._compiled(
                "design-point",
                lambda v, dd, st: _point_only(v, design(dd, st)),
                (u_, dyn),
                (static,),
            )
            vec, report = self._compiled(
                "design-outputs",
                lambda x, dd, st, rest: _outputs_only(x, rest, design(dd, st)),
                (diff, dyn),
                (static, self._rest),
            )
            jac = None
        vec = np.asarray(vec)
        m, c = len(self.objectives), len(CONSTRAINT_NAMES)
        report = jax.tree_util.tree_map(np.asarray, report)
        return Evaluation(
            u=np.asarray(u_, dtype=float),
            x=self.x_of(u_),
            objectives=dict(zip(self.objectives, vec[:m].tolist(), strict=True)),
            constraints_smooth=dict(zip(CONSTRAINT_NAMES, vec[m : m + c].tolist(), strict=True)),
            outputs=dict(zip(OUTPUT_NAMES, vec[m + c :].tolist(), strict=True)),
            jac=jac,
            report=report,
        )
