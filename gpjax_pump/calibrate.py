"""Fit uncertain pump-file parameters to test-bench data, with their uncertainty.

:func:`calibrate` minimises the weighted least squares

    cost(theta) = 1/2 sum_i r_i^2,   r_i = (model_i(theta) - measured_i) / std_i,

over the mean delivered flow of every bench point (and the shaft torque, once the model gives
one and the file holds it), ``std_i`` the file's standard uncertainties or the thesis bench
defaults (:data:`gpjax_pump.bench.THESIS_BENCH_UNCERTAINTY`).

Parameters are the pump file's dotted keys (``lateral_gap.height_mm``...). Each moves inside
bounds through a smooth transform, ``theta = lo + (hi - lo) sigmoid(u)``, in log space when both
bounds are positive (so a factor of 3 up and down costs the same; the default bounds, a factor
of 5 either side of the initial value clipped to the schema's range, put the start at u = 0).

The solver is a Levenberg-Marquardt loop written here, with the Jacobian dr/du by forward-mode
AD (``jax.jacfwd``) through the whole batched steady-state solve (whose custom JVP is the
implicit-function tangent). Why not ``optimistix.LevenbergMarquardt``: a point whose periodic
solve fails at a trial parameter must reject the step rather than feed NaN to the solver, the
user wants progress per iteration, and one compiled function that returns the residuals *and*
the Jacobian at each trial point (reused when the step is accepted, the common case) compiles
once, where optimistix would compile the solve inside its own loop, twice (value and tangent).

Parameters that do not change the geometry (lateral gap, leakage laws, bearings, fluid) reuse
the geometry tables built once; the model is rebuilt from the pump inside the traced function,
so e.g. ``lateral_gap.height`` flows through :func:`gpjax_pump.hydraulics.model.hydraulics`.
A geometry key (:data:`GEOMETRY_PREFIXES`) makes the geometry be rebuilt inside the traced
function at every evaluation: correct but slow (the tables are most of a build's time), and keys
that the table builder reads as concrete numbers (e.g. ``gears.module_mm``) cannot be fitted.

The uncertainty is the Gauss-Newton covariance at the optimum, ``s^2 (J^T J)^-1`` in the
parameters (J of the weighted residuals), scaled by the residual variance
``s^2 = 2 cost / (n - p)`` (the reduced chi-square, as ``scipy.optimize.curve_fit`` does by
default), so it stays honest when the stated uncertainties are off; the unscaled ``(J^T J)^-1``
is reported as well (``std_unscaled``). Uncertainty of the operating point itself (speed,
pressures, temperature) is not propagated: the fit treats them as exact.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import simulate as sim
from . import units as u
from .bench.io import PerformanceData
from .exported import cached_call
from .geometry import build as geometry_build
from .hydraulics.model import OperatingPoint
from .pump import schema
from .pump.errors import PumpFileError
from .pump.model import Pump, anonymous, get_si, set_si

__all__ = [
    "GEOMETRY_PREFIXES",
    "CalibrationError",
    "CalibrationProblem",
    "CalibrationResult",
    "calibrate",
    "check_fit_keys",
    "fittable_keys",
    "model_outputs",
    "parse_bounds",
    "relative_covariance",
]

# Keys that the geometry builder reads (build_geometry, mesh_setup, bores, tables); the
# grooves and the whole housing are included to be safe: a rebuild is slow but never wrong.
GEOMETRY_PREFIXES = (
    "gears.",
    "tool.",
    "housing.",
    "grooves.",
    "chambers.",
    "lateral_gap.drain_inner_radius_mm",
    "lateral_gap.drain_width_factor",
    "leakage.tip.closed_below_um",
)

DEFAULT_FACTOR = 5.0
"""Default bounds: [initial / 5, initial * 5] for a positive parameter (then the schema range)."""

# Identifiability flags (see CalibrationResult.warnings).
REL_STD_LIMIT = 0.5
CONDITION_LIMIT = 1e3  # of the column-normalised Jacobian (1e6 for J^T J)
CORRELATION_LIMIT = 0.95


class CalibrationError(ValueError):
    """A calibration that cannot run or cannot be trusted (bad key, no usable points...)."""


# --------------------------------------------------------------------------------------------
# Keys and bounds
# --------------------------------------------------------------------------------------------


def fittable_keys() -> tuple[str, ...]:
    """Pump-file keys a calibration may fit: differentiable numbers, not numerics settings."""
    return tuple(k for k in schema.numeric_keys() if not k.startswith("numerics."))


def is_geometry_key(key: str) -> bool:
    return key.startswith(GEOMETRY_PREFIXES)


def check_fit_keys(keys: Sequence[str]) -> tuple[str, ...]:
    """The keys, checked: raises :class:`PumpFileError` naming a bad key and close matches."""
    keys = tuple(k.strip() for k in keys)
    allowed = fittable_keys()
    problems = []
    if not keys or any(not k for k in keys):
        raise PumpFileError(
            "--fit: give one or more pump-file keys separated by commas, e.g. "
            "lateral_gap.height_mm,leakage.flank.cq_max",
            key="fit",
            value=",".join(keys),
            allowed="a differentiable number key of the pump file",
        )
    for k in keys:
        if k in allowed:
            continue
        close = difflib.get_close_matches(k, allowed, n=4, cutoff=0.5)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        if k in schema.FIELDS_BY_KEY:
            why = "is not a differentiable number (a choice, integer, text or numerics setting)"
        else:
            why = "is not a key of the pump file"
        problems.append(
            PumpFileError(
                f"{k!r} {why}; allowed: a differentiable number key of the pump file{hint}",
                key=k,
                value=k,
                allowed="a differentiable number key (see gpjax_pump/pump/schema.py)",
            )
        )
    seen = set()
    for k in keys:
        if k in seen:
            problems.append(PumpFileError(f"{k!r} is listed twice", key=k, value=k))
        seen.add(k)
    if problems:
        raise PumpFileError.collect(problems, source="--fit")
    return keys


def parse_bounds(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``["key=lo:hi", ...]`` (file units) -> ``{key: (lo, hi)}``; raises PumpFileError."""
    out = {}
    for text in items:
        key, sep, rng = text.partition("=")
        key = key.strip()
        lo_s, sep2, hi_s = rng.partition(":")
        try:
            if not (sep and sep2):
                raise ValueError
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise PumpFileError(
                f"--bounds {text!r}: allowed: key=lo:hi in the key's file unit, e.g. "
                "lateral_gap.height_mm=0.002:0.05",
                key=key or None,
                value=text,
                allowed="key=lo:hi",
            ) from None
        out[key] = (lo, hi)
    return out


def _bounds_for(pump: Pump, keys, bounds: Mapping[str, tuple[float, float]] | None):
    """Per key: (initial, lo, hi) in file units, checked; raises PumpFileError."""
    bounds = dict(bounds or {})
    problems = []
    for k in bounds:
        if k not in keys:
            problems.append(
                PumpFileError(
                    f"{k!r} is not among the fitted keys ({', '.join(keys)})",
                    key=k,
                    value=k,
                    allowed="one of the --fit keys",
                )
            )
    out = []
    for k in keys:
        spec = schema.field(k)
        x0 = float(get_si(pump, k)) / spec.scale
        if k in bounds:
            lo, hi = bounds[k]
        elif x0 > 0:
            lo, hi = x0 / DEFAULT_FACTOR, x0 * DEFAULT_FACTOR
        elif x0 < 0:
            lo, hi = x0 * DEFAULT_FACTOR, x0 / DEFAULT_FACTOR
        else:
            problems.append(
                PumpFileError(
                    f"{k} starts at 0, so no default range can be scaled from it; "
                    f"give --bounds {k}=lo:hi",
                    key=k,
                    value=x0,
                    allowed="explicit bounds",
                )
            )
            continue
        if k not in bounds:
            # Default bounds are clipped to the schema range; a user's must lie inside it.
            if spec.low is not None:
                lo = max(lo, spec.low)
            if spec.high is not None:
                hi = min(hi, spec.high)
        ok = math.isfinite(lo) and math.isfinite(hi) and lo < hi
        inside = spec.in_range(lo) and spec.in_range(hi)
        if spec.low_open and lo == spec.low:
            # The transform never reaches the bound itself, so an open bound may be touched.
            inside = spec.in_range(hi)
        if not ok or not inside:
            problems.append(
                PumpFileError(
                    f"{k}={lo:g}:{hi:g}: need lo < hi, both {spec.allowed()}",
                    key=k,
                    value=(lo, hi),
                    allowed=spec.allowed(),
                )
            )
            continue
        if not lo < x0 < hi:
            problems.append(
                PumpFileError(
                    f"{k}={lo:g}:{hi:g}: the initial value {x0:g} lies outside; "
                    "widen the bounds or start inside them with --set",
                    key=k,
                    value=x0,
                    allowed=f"bounds with lo < {x0:g} < hi",
                )
            )
            continue
        out.append((x0, lo, hi))
    if problems:
        raise PumpFileError.collect(problems, source="--bounds")
    return out


# --------------------------------------------------------------------------------------------
# The model as the fit sees it
# --------------------------------------------------------------------------------------------


def model_outputs(pump: Pump, geometry, op: OperatingPoint, rebuild_geometry: bool = False):
    """(flow m^3/s, torque N m or None, converged) of a batched operating point (traceable)."""
    geo = geometry_build.build_geometry(pump) if rebuild_geometry else geometry
    model = sim.build_model(pump, geometry=geo)
    res = sim.solve(model, op)
    converged = res.converged & jnp.isfinite(res.flow)
    torque = getattr(res, "torque", None)
    if torque is not None:
        converged = converged & jnp.isfinite(torque)
    return res.flow, torque, converged


def _forward(pump, geometry, op):
    return model_outputs(pump, geometry, op)


def forward(pump: Pump, geometry, op: OperatingPoint, programs=None):
    """:func:`model_outputs` jitted (geometry given): what ``bench synth`` evaluates.

    ``programs``: a folder for the exported program (:func:`gpjax_pump.exported.cached_call`),
    so that a later process loads it instead of tracing the solve again; None: a plain jit.
    """
    args = (anonymous(pump), geometry, op)
    return cached_call(_forward, "calibrate-forward", args, programs)[0]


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
        if torque is None:
            raise CalibrationError(
                "the bench file holds torque but the model gives no shaft torque yet "
                "(res.torque); fit flow only (targets=('flow',), CLI --targets flow)"
            )
        parts.append((torque - prob.torque) / prob.torque_std)
    mask = jnp.concatenate([active] * len(parts))
    r = jnp.concatenate(parts)
    # where, not a product: a masked NaN must not reach the tangents either.
    r = jnp.where(mask, r, 0.0)
    t = jnp.zeros_like(flow) if torque is None else torque
    return r, (r, flow, t, converged)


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
    is exported there (:func:`gpjax_pump.exported.cached_call`): tracing it takes about 40 s on
    a 2-core CPU, and a later process with the same shapes and code loads it instead.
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
            np.array(a, dtype=float)
            for a in zip(*_bounds_for(pump, self.keys, bounds), strict=True)
        )
        self.bounds = tuple(zip(lo.tolist(), hi.tolist(), strict=True))
        available = tuple(t for t in ("flow", "torque") if getattr(data, t) is not None)
        if targets is None:
            targets = available
        targets = tuple(targets)
        for t in targets:
            if t not in ("flow", "torque"):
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


# --------------------------------------------------------------------------------------------
# Levenberg-Marquardt
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass
class _Run:
    best: Evaluation
    iterations: int
    evaluations: int
    converged: bool
    reason: str
    history: list


def _levenberg_marquardt(
    prob: CalibrationProblem,
    first: Evaluation,
    max_steps: int,
    ftol: float,
    xtol: float,
    gtol: float,
    label: str = "",
) -> _Run:
    """Marquardt-scaled LM with Nielsen's damping update; a trial point where an active bench
    point fails to converge counts as a failed step (more damping), never as data."""
    cur = first
    lam, nu = 1e-3, 2.0
    history = [cur.cost]
    evaluations = 0
    reason, converged = f"max_steps = {max_steps} reached", False
    for it in range(1, max_steps + 1):
        J, r = cur.jac, cur.r
        g = J.T @ r
        jtj = J.T @ J
        d = np.sqrt(np.maximum(np.diag(jtj), 1e-300))
        if np.max(np.abs(g) / d) <= gtol * max(1.0, math.sqrt(2.0 * cur.cost)):
            reason, converged = "gradient below gtol", True
            break
        a = np.vstack([J, math.sqrt(lam) * np.diag(d)])
        b = np.concatenate([-r, np.zeros(len(d))])
        step = np.linalg.lstsq(a, b, rcond=None)[0]
        trial_u = cur.u + step
        trial = prob.evaluate(trial_u)
        evaluations += 1
        ok = bool(np.all(trial.converged[prob.active])) and np.all(np.isfinite(trial.r))
        predicted = -(g @ step) - 0.5 * step @ jtj @ step
        actual = cur.cost - trial.cost if ok else -np.inf
        rho = actual / predicted if predicted > 0 else -np.inf
        small_step = np.max(np.abs(step)) <= xtol * (1.0 + np.max(np.abs(cur.u)))
        if ok and actual > 0 and rho > 0:
            rel = actual / max(cur.cost, 1e-300)
            cur = trial
            lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
            nu = 2.0
            history.append(cur.cost)
            prob.progress(
                f"{label}iteration {it}: cost {cur.cost:.6g}, values "
                + ", ".join(
                    f"{k}={v:.6g}" for k, v in zip(prob.keys, prob.values(cur.u), strict=True)
                )
            )
            if small_step:
                reason, converged = "step below xtol", True
                break
            if rel <= ftol:
                reason, converged = "relative cost decrease below ftol", True
                break
        else:
            why = "a bench point did not converge" if not ok else "no decrease"
            prob.progress(f"{label}iteration {it}: step rejected ({why}), damping {lam * nu:.3g}")
            lam *= nu
            nu *= 2.0
            if small_step:
                reason, converged = "step below xtol (no further decrease)", True
                break
            if lam > 1e12:
                reason = "damping exceeded 1e12 without a decrease"
                break
    else:
        it = max_steps
    return _Run(cur, it, evaluations, converged, reason, history)


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass
class CalibrationResult:
    """What a calibration found. Values and std in the keys' file units.

    Attributes:
        keys: the fitted keys; ``values``, ``std`` (1 sigma, Gauss-Newton covariance scaled by
            the residual variance ``s2``), ``std_unscaled`` (from the stated uncertainties
            alone), ``initial``, ``bounds``, ``units``.
        jacobian: d residual / d value (file units) at the fit, residuals weighted by their
            std, rows in the order of ``targets`` then points (unused points' rows are zero).
        correlation: the parameters' correlation matrix.
        condition_number: of the column-normalised weighted Jacobian (its square is that of
            J^T J); ``singular_values`` of it.
        warnings: identifiability and data warnings, each naming the parameter(s) or points.
        rms_*: root mean square of (model - measured) over the points used, before (initial
            values) and after, in L/min and N m (None without that quantity).
        points: one dict per bench point (file row, operating point, measured, model before and
            after, residuals, used).
        pump: the calibrated :class:`Pump`; :meth:`write_pump` writes it.
    """

    keys: tuple[str, ...]
    units: tuple[str, ...]
    values: np.ndarray
    std: np.ndarray
    std_unscaled: np.ndarray
    jacobian: np.ndarray
    initial: np.ndarray
    bounds: tuple
    correlation: np.ndarray
    condition_number: float
    singular_values: np.ndarray
    s2: float
    dof: int
    cost_before: float
    cost_after: float
    rms_flow_lpm_before: float | None
    rms_flow_lpm_after: float | None
    rms_torque_Nm_before: float | None
    rms_torque_Nm_after: float | None
    converged: bool
    reason: str
    iterations: int
    evaluations: int
    seconds: float
    warnings: list[str]
    points: list[dict]
    targets: tuple[str, ...]
    uncertainty_defaults_used: tuple[str, ...]
    uncertainty_descriptions: list[str]
    synthetic_data: bool
    starts: list[dict]
    pump: Pump
    geometry_rebuilt: bool

    def parameters(self) -> dict:
        return {
            k: {
                "value": float(v),
                "std": float(s),
                "std_unscaled": float(su),
                "initial": float(x0),
                "bounds": list(b),
                "unit": unit,
            }
            for k, unit, v, s, su, x0, b in zip(
                self.keys,
                self.units,
                self.values,
                self.std,
                self.std_unscaled,
                self.initial,
                self.bounds,
                strict=True,
            )
        }

    def to_dict(self) -> dict:
        """JSON-ready summary (the CLI's ``--json`` payload, less the file paths)."""
        return {
            "parameters": self.parameters(),
            "covariance_scaling": "residual variance s2 = sum r^2 / (n - p) (reduced chi-square)",
            "s2": self.s2,
            "dof": self.dof,
            "correlation": {
                a: {b: float(self.correlation[i, j]) for j, b in enumerate(self.keys)}
                for i, a in enumerate(self.keys)
            },
            "condition_number": self.condition_number,
            "singular_values": self.singular_values.tolist(),
            "rms_flow_lpm_before": self.rms_flow_lpm_before,
            "rms_flow_lpm_after": self.rms_flow_lpm_after,
            "rms_torque_Nm_before": self.rms_torque_Nm_before,
            "rms_torque_Nm_after": self.rms_torque_Nm_after,
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "converged": self.converged,
            "reason": self.reason,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
            "targets": list(self.targets),
            "warnings": list(self.warnings),
            "uncertainty_defaults_used": list(self.uncertainty_defaults_used),
            "uncertainty_descriptions": list(self.uncertainty_descriptions),
            "synthetic_data": self.synthetic_data,
            "geometry_rebuilt": self.geometry_rebuilt,
            "starts": self.starts,
            "points": self.points,
        }

    def write_pump(self, path, *, overwrite: bool = True) -> Path:
        """Write the calibrated pump file (atomic; validated before writing)."""
        from .pump.loader import dump_pump

        lines = ["Calibrated by gpjax_pump.calibrate:"]
        for k, v, s, x0, unit in zip(
            self.keys, self.values, self.std, self.initial, self.units, strict=True
        ):
            lines.append(f"  {k} = {v:.6g} +- {s:.3g} (1 sigma) {unit}; was {x0:.6g}")
        if self.synthetic_data:
            lines.append("  against SYNTHETIC bench data (generated by the model, not measured)")
        for w in self.warnings:
            lines.append(f"  warning: {w}")
        return dump_pump(self.pump, path, overwrite=overwrite, header="\n".join(lines))


def _rms(x, mask) -> float | None:
    x = np.asarray(x)[mask]
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def relative_covariance(jrel):
    """Gauss-Newton 1 sigma of relative changes and the correlation matrix, from the weighted
    residuals' Jacobian with respect to relative changes of the parameters (its columns
    d r / d value times the value)."""
    cov = np.linalg.pinv(jrel.T @ jrel, rcond=1e-14)
    var = np.diag(cov)
    d = np.sqrt(np.maximum(var, 1e-300))
    return np.sqrt(np.maximum(var, 0.0)), cov / np.outer(d, d)


def _uncertainty(prob: CalibrationProblem, ev: Evaluation, n_used: int):
    """std (scaled and not), correlation, condition number, singular values, s2, warnings."""
    p = len(prob.keys)
    dx = prob.dvalues_du(ev.u)
    jx = ev.jac / dx[None, :]  # d r / d value (file units)
    x = prob.values(ev.u)
    # Sensitivities to relative changes make the conditioning independent of units.
    jrel = jx * np.where(x != 0, x, 1.0)[None, :]
    norms = np.linalg.norm(jrel, axis=0)
    warnings = []
    dead = [prob.keys[i] for i in range(p) if norms[i] == 0 or not np.isfinite(norms[i])]
    for k in dead:
        warnings.append(f"not identifiable: {k} has no effect on the fitted residuals")
    safe = np.where(norms > 0, norms, 1.0)
    sv = np.linalg.svd(jrel / safe[None, :], compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    dof = n_used - p
    s2 = 2.0 * ev.cost / dof if dof > 0 else 1.0
    if dof <= 0:
        warnings.append(
            f"{n_used} residuals for {p} parameters: no degrees of freedom left; std not scaled"
        )
    rel_un, corr = relative_covariance(jrel)
    std_un = rel_un * np.abs(x)
    std = std_un * math.sqrt(s2)
    if cond > CONDITION_LIMIT:
        _, _, vt = np.linalg.svd(jrel / safe[None, :])
        v = vt[-1]
        names = [prob.keys[i] for i in np.argsort(-np.abs(v)) if abs(v[i]) > 0.3]
        warnings.append(
            f"near-singular J^T W J (condition number {cond:.3g} of the normalised Jacobian, "
            f"{cond * cond:.3g} of J^T J): the data barely separate "
            + ", ".join(names)
            + "; their combination along the weakest direction is not identifiable"
        )
    for i, k in enumerate(prob.keys):
        rel = std[i] / abs(x[i]) if x[i] != 0 else math.inf
        if rel > REL_STD_LIMIT:
            warnings.append(
                f"poorly identifiable: {k} relative 1 sigma {100 * rel:.3g} % (> "
                f"{100 * REL_STD_LIMIT:g} %)"
            )
        s = 1.0 / (1.0 + math.exp(-ev.u[i]))
        if s < 1e-3 or s > 1 - 1e-3:
            lo, hi = prob.bounds[i]
            warnings.append(
                f"{k} = {x[i]:.6g} sits at its bound [{lo:g}, {hi:g}]; its std is not reliable"
            )
    for i in range(p):
        for j in range(i + 1, p):
            if abs(corr[i, j]) > CORRELATION_LIMIT:
                warnings.append(
                    f"strongly correlated: {prob.keys[i]} and {prob.keys[j]} "
                    f"(correlation {corr[i, j]:+.3f})"
                )
    return std, std_un, corr, cond, sv, s2, dof, warnings, jx


def calibrate(
    pump: Pump,
    data: PerformanceData,
    fit: Sequence[str],
    bounds: Mapping[str, tuple[float, float]] | None = None,
    multistart: int = 0,
    max_steps: int = 30,
    progress: Callable[[str], None] | bool | None = None,
    *,
    geometry=None,
    targets: Sequence[str] | None = None,
    initial: Mapping[str, float] | None = None,
    seed: int = 0,
    ftol: float = 1e-8,
    xtol: float = 1e-5,
    gtol: float = 1e-6,
    programs: str | os.PathLike | None = None,
) -> CalibrationResult:
    """Fit the pump-file keys ``fit`` to the bench ``data`` by weighted least squares.

    Args:
        pump: the starting pump; its values of ``fit`` are the initial guess.
        data: validated bench data (:func:`gpjax_pump.bench.load_performance_csv`).
        fit: dotted keys (differentiable numbers, e.g. ``"lateral_gap.height_mm"``).
        bounds: ``{key: (lo, hi)}`` in file units; default a factor 5 either side of the initial
            value, clipped to the key's schema range.
        multistart: further starts drawn uniformly inside the bounds (in the transform's
            space, seeded), the best final cost wins.
        max_steps: most LM iterations per start (each is one residual-and-Jacobian evaluation);
            0 fits nothing and reports the uncertainty at the initial values (what the data
            could pin down there).
        progress: a function of one message, True for stderr, None/False for silence.
        geometry: the pump's geometry tables if already built.
        targets: ``("flow",)``, ``("torque",)`` or both; default whatever the data holds (a
            torque column with a model that gives no torque raises :class:`CalibrationError`).
        initial: start values (file units) other than the pump's.
        programs: a folder to keep the exported residual-and-Jacobian program in between
            processes (what the CLI passes), or None.

    Returns:
        a :class:`CalibrationResult`.

    Raises:
        PumpFileError: a bad key or bounds (before any work); CalibrationError: no usable
        points, or torque to fit without a model torque.
    """
    if progress is True:
        import sys

        def progress(s):
            print(s, file=sys.stderr, flush=True)

    if max_steps < 0 or multistart < 0:
        raise CalibrationError(
            f"max_steps = {max_steps}, multistart = {multistart}: allowed: integers >= 0"
        )
    t0 = time.perf_counter()
    prob = CalibrationProblem(
        pump,
        data,
        fit,
        bounds,
        geometry=geometry,
        targets=targets,
        progress=progress or None,
        programs=programs,
    )
    say = prob.progress
    x0 = prob.initial.copy()
    if initial:
        for k, v in initial.items():
            x0[prob.keys.index(k)] = float(v)
    u0 = prob.u_of(x0)
    say(
        f"fitting {', '.join(prob.keys)} to {data.n_points()} bench points "
        f"({', '.join(prob.targets)}); the first evaluation compiles (minutes)"
    )
    first = prob.evaluate(u0)
    warnings = []
    if data.is_synthetic():
        warnings.append("the bench file is marked synthetic: generated data, not measurements")
    bad = ~first.converged
    if np.any(bad):
        rows = data.rows[bad].tolist()
        warnings.append(
            f"{int(bad.sum())} bench point(s) where the model did not converge at the initial "
            f"values are excluded from the fit: file rows {rows}"
        )
        prob.active = first.converged.copy()
        if not prob.active.any():
            raise CalibrationError("the model converged at none of the bench points")
        first = prob.evaluate(u0)
    n_used = int(prob.active.sum()) * len(prob.targets)
    if n_used < len(prob.keys):
        warnings.append(f"fewer residuals ({n_used}) than fitted parameters ({len(prob.keys)})")
    before = first
    runs = [_levenberg_marquardt(prob, first, max_steps, ftol, xtol, gtol)]
    starts = [{"start": 0, "initial": x0.tolist()}]
    rng = np.random.default_rng(seed)
    for s in range(1, multistart + 1):
        t = rng.uniform(0.1, 0.9, size=len(prob.keys))
        us = np.log(t) - np.log1p(-t)
        starts.append({"start": s, "initial": prob.values(us).tolist()})
        say(f"start {s}/{multistart} from " + ", ".join(f"{v:.4g}" for v in prob.values(us)))
        ev = prob.evaluate(us)
        if not np.all(ev.converged[prob.active]):
            starts[-1]["skipped"] = "a bench point did not converge at this start"
            runs.append(None)
            continue
        runs.append(_levenberg_marquardt(prob, ev, max_steps, ftol, xtol, gtol, f"[{s}] "))
    for st_, run in zip(starts, runs, strict=True):
        if run is not None:
            st_.update(
                final=prob.values(run.best.u).tolist(),
                cost=run.best.cost,
                converged=run.converged,
                iterations=run.iterations,
            )
    best = min((r for r in runs if r is not None), key=lambda r: r.best.cost)
    if multistart:
        finals = np.array([s["final"] for s in starts if "final" in s])
        spread = np.ptp(finals, axis=0) / np.maximum(np.abs(finals.mean(axis=0)), 1e-300)
        for k, sp in zip(prob.keys, spread, strict=True):
            if sp > 0.05:
                warnings.append(
                    f"multistart: {k} ends {100 * sp:.3g} % apart between starts (local minima "
                    "or a flat direction)"
                )
    ev = best.best
    std, std_un, corr, cond, sv, s2, dof, idw, jx = _uncertainty(prob, ev, n_used)
    warnings += idw
    if not best.converged:
        warnings.append(f"the fit did not converge: {best.reason}")
    values = prob.values(ev.u)
    mask = prob.active
    flow_m = data.flow
    torque_m = data.torque
    rms = {}
    for name, meas, b, a, scale in (
        ("flow_lpm", flow_m, before.flow, ev.flow, u.LPM),
        ("torque_Nm", torque_m, before.torque, ev.torque, 1.0),
    ):
        key_t = "flow" if name == "flow_lpm" else "torque"
        if meas is None or key_t not in prob.targets:
            rms[name] = (None, None)
        else:
            rms[name] = (_rms((b - meas) / scale, mask), _rms((a - meas) / scale, mask))
    points = []
    for i in range(data.n_points()):
        pt = {
            "row": int(data.rows[i]),
            "speed_rpm": float(data.speed[i] / u.RPM),
            "p_suction_bar": float(data.p_suction[i] / u.BAR),
            "p_delivery_bar": float(data.p_delivery[i] / u.BAR),
            "T_oil_degC": float(data.T_oil[i] - u.KELVIN),
            "used": bool(mask[i]),
            "converged_before": bool(before.converged[i]),
            "converged_after": bool(ev.converged[i]),
        }
        if flow_m is not None:
            pt.update(
                flow_lpm=float(flow_m[i] / u.LPM),
                flow_std_lpm=float(data.flow_std[i] / u.LPM),
                model_flow_lpm_before=float(before.flow[i] / u.LPM),
                model_flow_lpm_after=float(ev.flow[i] / u.LPM),
                residual_flow_lpm_before=float((before.flow[i] - flow_m[i]) / u.LPM),
                residual_flow_lpm_after=float((ev.flow[i] - flow_m[i]) / u.LPM),
            )
        if torque_m is not None and "torque" in prob.targets:
            pt.update(
                torque_Nm=float(torque_m[i]),
                torque_std_Nm=float(data.torque_std[i]),
                model_torque_Nm_before=float(before.torque[i]),
                model_torque_Nm_after=float(ev.torque[i]),
                residual_torque_Nm_before=float(before.torque[i] - torque_m[i]),
                residual_torque_Nm_after=float(ev.torque[i] - torque_m[i]),
            )
        points.append(pt)
    return CalibrationResult(
        keys=prob.keys,
        units=tuple(s.unit for s in prob.specs),
        values=values,
        std=std,
        std_unscaled=std_un,
        jacobian=jx,
        initial=x0,
        bounds=prob.bounds,
        correlation=corr,
        condition_number=cond,
        singular_values=sv,
        s2=s2,
        dof=dof,
        cost_before=before.cost,
        cost_after=ev.cost,
        rms_flow_lpm_before=rms["flow_lpm"][0],
        rms_flow_lpm_after=rms["flow_lpm"][1],
        rms_torque_Nm_before=rms["torque_Nm"][0],
        rms_torque_Nm_after=rms["torque_Nm"][1],
        converged=best.converged,
        reason=best.reason,
        iterations=sum(r.iterations for r in runs if r is not None),
        evaluations=1 + sum(r.evaluations for r in runs if r is not None),
        seconds=time.perf_counter() - t0,
        warnings=warnings,
        points=points,
        targets=prob.targets,
        uncertainty_defaults_used=data.uncertainty_defaults_used,
        uncertainty_descriptions=data.describe_uncertainties(),
        synthetic_data=data.is_synthetic(),
        starts=starts,
        pump=prob.pump_at(values),
        geometry_rebuilt=bool(prob.geometry_keys),
    )
