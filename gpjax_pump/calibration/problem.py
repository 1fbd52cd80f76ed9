"""The residual problem: bench data, fitted keys and bounds, and the compiled function that
gives the weighted residuals with their Jacobian.

Each fitted key moves inside its bounds through a smooth transform,
``theta = lo + (hi - lo) sigmoid(u)``, in log space when both bounds are positive (so a factor
of 3 up and down costs the same; the default bounds, a factor of 5 either side of the initial
value clipped to the schema's range, put the start at u = 0). The residuals are
``r_i = (model_i(theta) - measured_i) / std_i`` of the mean flow and the shaft torque, and the
Jacobian dr/du is forward-mode AD (``jax.jacfwd``) through the whole batched steady-state solve
(whose custom JVP is the implicit-function tangent).

Keys that do not change the geometry (lateral gap, leakage laws, bearings, fluid) reuse the
geometry tables built once; the model is rebuilt from the pump inside the traced function, so
e.g. ``lateral_gap.height`` flows through :func:`gpjax_pump.hydraulics.model.hydraulics`. A
geometry key (:data:`~gpjax_pump.calibration.keys.GEOMETRY_PREFIXES`) makes the geometry be
rebuilt inside the traced function at every evaluation: correct but slow (the tables are most
of a build's time), and keys that the table builder reads as concrete numbers (e.g.
``gears.module_mm``) cannot be fitted.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..bench import PerformanceData
from ..exported import cached_call
from ..geometry import build as geometry_build
from ..hydraulics.model import OperatingPoint
from ..pump import schema
from ..pump.model import Pump, anonymous, set_si
from ..solver import model_outputs
from .keys import bounds_for, check_fit_keys, is_geometry_key

__all__ = ["TARGETS", "CalibrationError", "CalibrationProblem", "Evaluation"]

TARGETS = ("flow", "torque")
"""What a calibration can fit: the bench file's mean flow and shaft torque."""


class CalibrationError(ValueError):
    """A calibration that cannot run or cannot be trusted (bad key, no usable points...)."""


class _Problem(eqx.Module):
    """Everything the traced residual needs; arrays are dynamic, structure is static."""

    pump: Pump
    geometry: object
    op: OperatingPoint
    flow: jax.Array
    flow_std: jax.Array
    torque: jax.Array
    torque_std: jax.Array
    lo: jax.Array  # transform-space bounds (log of the SI bound where log)
    hi: jax.Array
    keys: tuple = eqx.field(static=True)
    log: tuple = eqx.field(static=True)
    use_flow: bool = eqx.field(static=True)
    use_torque: bool = eqx.field(static=True)
    rebuild_geometry: bool = eqx.field(static=True)


def _values(u_, prob: _Problem):
    y = prob.lo + (prob.hi - prob.lo) * jax.nn.sigmoid(u_)
    return jnp.where(jnp.asarray(prob.log), jnp.exp(y), y)


def _residuals(u_, prob: _Problem, active):
    x = _values(u_, prob)
    pump = prob.pump
    for i, k in enumerate(prob.keys):
        pump = set_si(pump, k, x[i])
    flow, torque, converged = model_outputs(pump, prob.geometry, prob.op, prob.rebuild_geometry)
    parts = []
    if prob.use_flow:
        parts.append((flow - prob.flow) / prob.flow_std)
    if prob.use_torque:
        parts.append((torque - prob.torque) / prob.torque_std)
    mask = jnp.concatenate([active] * len(parts))
    r = jnp.concatenate(parts)
    # where, not a product: a masked NaN must not reach the tangents either.
    r = jnp.where(mask, r, 0.0)
    return r, (r, flow, torque, converged)


def _value_and_jac(u_, prob: _Problem, active):
    jac, aux = jax.jacfwd(_residuals, has_aux=True)(u_, prob, active)
    return jac, aux


@dataclasses.dataclass
class Evaluation:
    """Residuals (weighted), Jacobian dr/du, model flow (m^3/s) and torque (N m), converged."""

    u: np.ndarray
    r: np.ndarray
    jac: np.ndarray
    flow: np.ndarray
    torque: np.ndarray
    converged: np.ndarray

    @property
    def cost(self) -> float:
        return 0.5 * float(self.r @ self.r)


class CalibrationProblem:
    """A pump, bench data and fitted keys, ready to evaluate residuals and their Jacobian.

    ``evaluate(u)`` runs the compiled residual-and-Jacobian function (one compile per
    shape: number of points, keys, targets); ``values(u)`` maps the unconstrained ``u`` to the
    parameters in file units, ``u_of(values)`` back. With ``programs`` (a folder) that function
    is exported there (:func:`gpjax_pump.exported.cached_call`): tracing the solve and its
    tangent is most of a first evaluation's wait, and a later process with the same shapes and
    code loads the program instead.
    """

    def __init__(
        self,
        pump: Pump,
        data: PerformanceData,
        fit: Sequence[str],
        bounds: Mapping[str, tuple[float, float]] | None = None,
        *,
        geometry=None,
        targets: Sequence[str] | None = None,
        progress: Callable[[str], None] | None = None,
        programs: str | os.PathLike | None = None,
    ):
        self.keys = check_fit_keys(fit)
        self.programs = programs
        self.pump = pump
        self.data = data
        self.specs = tuple(schema.field(k) for k in self.keys)
        self.initial, lo, hi = (
            np.array(a, dtype=float) for a in zip(*bounds_for(pump, self.keys, bounds), strict=True)
        )
        self.bounds = tuple(zip(lo.tolist(), hi.tolist(), strict=True))
        available = tuple(t for t in TARGETS if getattr(data, t) is not None)
        if targets is None:
            targets = available
        targets = tuple(targets)
        for t in targets:
            if t not in TARGETS:
                raise CalibrationError(f"targets: {t!r} is not one of 'flow', 'torque'")
            if t not in available:
                raise CalibrationError(
                    f"targets: the bench file {data.path} has no {t} column "
                    f"({'flow_lpm' if t == 'flow' else 'torque_Nm'})"
                )
        if not targets:
            raise CalibrationError("targets: nothing to fit (no flow or torque)")
        self.targets = targets
        self.geometry_keys = tuple(k for k in self.keys if is_geometry_key(k))
        self.progress = progress or (lambda s: None)
        scale = np.array([s.scale for s in self.specs])
        lo_si, hi_si = lo * scale, hi * scale
        log = tuple(bool(a > 0 and b > 0) for a, b in zip(lo_si, hi_si, strict=True))
        self._log = np.array(log)
        self._lo = np.where(self._log, np.log(np.abs(lo_si)), lo_si)
        self._hi = np.where(self._log, np.log(np.abs(hi_si)), hi_si)
        self._scale = scale
        if geometry is None:
            self.progress("building the geometry tables (about 10 s; the first build compiles)")
            geometry = geometry_build.build_geometry(pump)
        self.geometry = geometry
        if self.geometry_keys:
            self.progress(
                "fitting geometry key(s) " + ", ".join(self.geometry_keys) + ": the geometry "
                "is rebuilt inside every evaluation (slow)"
            )
        n = data.n_points()
        zeros = np.zeros(n)
        op = OperatingPoint(
            speed=jnp.asarray(data.speed),
            p_suction=jnp.asarray(data.p_suction),
            p_delivery=jnp.asarray(data.p_delivery),
            temperature=jnp.asarray(data.T_oil),
        )
        self._prob = _Problem(
            pump=anonymous(pump),
            geometry=geometry,
            op=op,
            flow=jnp.asarray(data.flow if data.flow is not None else zeros),
            flow_std=jnp.asarray(data.flow_std if data.flow_std is not None else zeros + 1.0),
            torque=jnp.asarray(data.torque if data.torque is not None else zeros),
            torque_std=jnp.asarray(data.torque_std if data.torque_std is not None else zeros + 1.0),
            lo=jnp.asarray(self._lo),
            hi=jnp.asarray(self._hi),
            keys=self.keys,
            log=log,
            use_flow="flow" in targets,
            use_torque="torque" in targets,
            rebuild_geometry=bool(self.geometry_keys),
        )
        self.active = np.ones(n, dtype=bool)

    # -- transforms (file units) --------------------------------------------------------------

    def values(self, u_) -> np.ndarray:
        y = self._lo + (self._hi - self._lo) / (1.0 + np.exp(-np.asarray(u_, dtype=float)))
        return np.where(self._log, np.exp(y), y) / self._scale

    def u_of(self, values) -> np.ndarray:
        si = np.asarray(values, dtype=float) * self._scale
        y = np.where(self._log, np.log(np.abs(si)), si)
        t = (y - self._lo) / (self._hi - self._lo)
        if np.any((t <= 0) | (t >= 1)):
            raise CalibrationError(f"values {values} lie outside the bounds {self.bounds}")
        return np.log(t) - np.log1p(-t)

    def dvalues_du(self, u_) -> np.ndarray:
        """d(value in file units)/du, per key."""
        s = 1.0 / (1.0 + np.exp(-np.asarray(u_, dtype=float)))
        dy = (self._hi - self._lo) * s * (1.0 - s)
        x = self.values(u_)
        return np.where(self._log, x * dy, dy / self._scale)

    # -- evaluation ---------------------------------------------------------------------------

    def evaluate(self, u_, active=None) -> Evaluation:
        active = self.active if active is None else np.asarray(active, dtype=bool)
        args = (jnp.asarray(u_, dtype=jnp.float64), self._prob, jnp.asarray(active))
        out, _ = cached_call(_value_and_jac, "calibrate-jacobian", args, self.programs)
        jac, (r, flow, torque, conv) = out
        return Evaluation(
            u=np.asarray(u_, dtype=float),
            r=np.asarray(r),
            jac=np.asarray(jac),
            flow=np.asarray(flow),
            torque=np.asarray(torque),
            converged=np.asarray(conv),
        )

    def pump_at(self, values) -> Pump:
        """The pump with the fitted keys set to ``values`` (file units)."""
        pump = self.pump
        for k, v, s in zip(self.keys, values, self.specs, strict=True):
            pump = set_si(pump, k, float(v) * s.scale)
        return pump
