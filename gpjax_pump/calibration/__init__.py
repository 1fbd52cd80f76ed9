"""Fit uncertain pump-file parameters to test-bench data, with their uncertainty.

:func:`calibrate` minimises the weighted least squares

    cost(theta) = 1/2 sum_i r_i^2,   r_i = (model_i(theta) - measured_i) / std_i,

over the mean delivered flow of every bench point and the shaft torque where the file holds
it, ``std_i`` the file's standard uncertainties or the thesis bench defaults
(:data:`gpjax_pump.bench.THESIS_BENCH_UNCERTAINTY`). Parameters are the pump file's dotted keys
(``lateral_gap.height_mm``...). The model is :func:`gpjax_pump.solver.model_outputs`, the
batched coupled steady state.

The pieces, in the order a fit uses them:

- :mod:`.keys`: which keys may be fitted (:func:`check_fit_keys`) and their bounds
  (:func:`parse_bounds`, :func:`bounds_for`);
- :mod:`.problem`: :class:`CalibrationProblem`, the bounded transform of the keys and the
  compiled residual-and-Jacobian function (forward-mode AD through the solve);
- :mod:`.optimiser`: the Levenberg-Marquardt loop, which rejects a step where a bench point
  stops converging;
- :mod:`.uncertainty`: the Gauss-Newton covariance scaled by the residual variance, and the
  identifiability warnings;
- :mod:`.result`: :class:`CalibrationResult` and its reports (JSON dict, text, pump file);
- :mod:`.fit`: :func:`calibrate`, which ties them together (starts, runs, result);
- :mod:`.design`: :func:`design_experiment`, the operating points to measure before any fit,
  D- or A-optimal from the model's Fisher information.
"""

from .design import CRITERIA, Design, design_experiment
from .fit import calibrate
from .keys import (
    DEFAULT_FACTOR,
    GEOMETRY_PREFIXES,
    bounds_for,
    check_fit_keys,
    fittable_keys,
    is_geometry_key,
    parse_bounds,
)
from .optimiser import Run, levenberg_marquardt
from .problem import TARGETS, CalibrationError, CalibrationProblem, Evaluation
from .result import CalibrationResult, bench_points, rms_residuals
from .uncertainty import (
    CONDITION_LIMIT,
    CORRELATION_LIMIT,
    REL_STD_LIMIT,
    Uncertainty,
    parameter_uncertainty,
    relative_covariance,
)

__all__ = [
    "CONDITION_LIMIT",
    "CORRELATION_LIMIT",
    "CRITERIA",
    "DEFAULT_FACTOR",
    "GEOMETRY_PREFIXES",
    "REL_STD_LIMIT",
    "TARGETS",
    "CalibrationError",
    "CalibrationProblem",
    "CalibrationResult",
    "Design",
    "Evaluation",
    "Run",
    "Uncertainty",
    "bench_points",
    "bounds_for",
    "calibrate",
    "check_fit_keys",
    "design_experiment",
    "fittable_keys",
    "is_geometry_key",
    "levenberg_marquardt",
    "parameter_uncertainty",
    "parse_bounds",
    "relative_covariance",
    "rms_residuals",
]
