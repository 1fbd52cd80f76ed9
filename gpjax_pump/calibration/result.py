"""What a calibration found, and its reports: the JSON dict, the human text, the pump file."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import units as u
from ..bench import PerformanceData
from ..pump.model import Pump
from .problem import Evaluation

__all__ = ["CalibrationResult", "bench_points", "rms_residuals"]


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
            after, residuals, used): :func:`bench_points`.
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
        """``{key: {value, std, std_unscaled, initial, bounds, unit}}`` in file units."""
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

    def report(
        self,
        *,
        pump: str | None,
        source: str,
        bench: str,
        overrides: Sequence[str] = (),
        pump_warnings: Sequence[str] = (),
        pump_file: str | None = None,
        files: Sequence[str] = (),
    ) -> dict:
        """:meth:`to_dict` with where its inputs came from and what was written: the pump's name
        and ``source``, the ``bench`` file, the ``overrides`` and the pump's consistency
        warnings, the calibrated ``pump_file`` and every file written (the CLI's report)."""
        return {
            "pump": pump,
            "source": source,
            "bench": bench,
            "overrides": list(overrides),
            **self.to_dict(),
            "pump_warnings": pump_warnings,
            "pump_file": pump_file,
            "files": list(files),
        }

    def to_text(self, *, pump: str | None, bench: str, files: Sequence[str] = ()) -> str:
        """The human summary: convergence, each value with 1 sigma and its initial value, the
        correlations (several keys), RMS residuals before and after, the uncertainties used,
        the warnings, and a line per file written."""
        lines = [
            f"calibration of {pump} against {bench}"
            + (" (SYNTHETIC data)" if self.synthetic_data else ""),
            f"converged: {self.converged} ({self.reason}), {self.iterations} iterations, "
            f"{self.evaluations} evaluations, {self.seconds:.1f} s",
            "parameter                              value        1 sigma      initial",
        ]
        for k, p in self.parameters().items():
            lines.append(
                f"  {k:<36} {p['value']:<12.6g} {p['std']:<12.3g} {p['initial']:<12.6g} {p['unit']}"
            )
        if len(self.keys) > 1:
            lines.append("correlation:")
            for i, k in enumerate(self.keys):
                row = " ".join(f"{self.correlation[i, j]:+.3f}" for j in range(len(self.keys)))
                lines.append(f"  {k:<36} {row}")

        def fmt(x):
            return "n/a" if x is None else f"{x:.4g}"

        lines.append(
            f"RMS flow residual: {fmt(self.rms_flow_lpm_before)} -> "
            f"{fmt(self.rms_flow_lpm_after)} L/min"
        )
        if self.rms_torque_Nm_before is not None:
            lines.append(
                f"RMS torque residual: {fmt(self.rms_torque_Nm_before)} -> "
                f"{fmt(self.rms_torque_Nm_after)} N m"
            )
        lines += [f"uncertainty: {d}" for d in self.uncertainty_descriptions]
        lines += [f"warning: {w}" for w in self.warnings]
        lines += [f"wrote {f}" for f in files]
        return "\n".join(lines)

    def write_pump(self, path, *, overwrite: bool = True) -> Path:
        """Write the calibrated pump file, a header comment saying what was fitted (validated
        before writing; whole or not at all, :func:`gpjax_pump.pump.loader.dump_pump`)."""
        from ..pump.loader import dump_pump

        lines = ["Calibrated by gpjax_pump.calibration:"]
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


def rms_residuals(
    data: PerformanceData,
    before: Evaluation,
    after: Evaluation,
    active: np.ndarray,
    targets: Sequence[str],
) -> dict[str, tuple[float | None, float | None]]:
    """``{"flow_lpm": (before, after), "torque_Nm": (before, after)}``: RMS of model - measured
    over the ``active`` points, (None, None) for a quantity not fitted."""
    rms = {}
    for name, meas, b, a, scale in (
        ("flow_lpm", data.flow, before.flow, after.flow, u.LPM),
        ("torque_Nm", data.torque, before.torque, after.torque, 1.0),
    ):
        target = "flow" if name == "flow_lpm" else "torque"
        if meas is None or target not in targets:
            rms[name] = (None, None)
        else:
            rms[name] = (_rms((b - meas) / scale, active), _rms((a - meas) / scale, active))
    return rms


def bench_points(
    data: PerformanceData,
    before: Evaluation,
    after: Evaluation,
    active: np.ndarray,
    targets: Sequence[str],
) -> list[dict]:
    """One dict per bench point, engineering units: file row, operating point, whether it was
    used and converged, measured value with its std, model before and after, residuals (the
    torque entries only when torque was fitted)."""
    points = []
    flow_m, torque_m = data.flow, data.torque
    for i in range(data.n_points()):
        pt = {
            "row": int(data.rows[i]),
            "speed_rpm": float(data.speed[i] / u.RPM),
            "p_suction_bar": float(data.p_suction[i] / u.BAR),
            "p_delivery_bar": float(data.p_delivery[i] / u.BAR),
            "T_oil_degC": float(data.T_oil[i] - u.KELVIN),
            "used": bool(active[i]),
            "converged_before": bool(before.converged[i]),
            "converged_after": bool(after.converged[i]),
        }
        if flow_m is not None:
            pt.update(
                flow_lpm=float(flow_m[i] / u.LPM),
                flow_std_lpm=float(data.flow_std[i] / u.LPM),
                model_flow_lpm_before=float(before.flow[i] / u.LPM),
                model_flow_lpm_after=float(after.flow[i] / u.LPM),
                residual_flow_lpm_before=float((before.flow[i] - flow_m[i]) / u.LPM),
                residual_flow_lpm_after=float((after.flow[i] - flow_m[i]) / u.LPM),
            )
        if torque_m is not None and "torque" in targets:
            pt.update(
                torque_Nm=float(torque_m[i]),
                torque_std_Nm=float(data.torque_std[i]),
                model_torque_Nm_before=float(before.torque[i]),
                model_torque_Nm_after=float(after.torque[i]),
                residual_torque_Nm_before=float(before.torque[i] - torque_m[i]),
                residual_torque_Nm_after=float(after.torque[i] - torque_m[i]),
            )
        points.append(pt)
    return points
