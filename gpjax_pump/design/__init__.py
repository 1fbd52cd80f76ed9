"""Design optimisation with gradients: relief grooves, tooth and tool parameters."""

from .constraints import DEFAULT_LIMITS, constraint_values, sealing_problems
from .objectives import OBJECTIVES, point_values
from .optimise import Constraint, DesignResult, optimise, optimise_design
from .problem import CONSTRAINT_NAMES, DesignProblem, Evaluation, Variable, variables_for

__all__ = [
    "CONSTRAINT_NAMES",
    "Constraint",
    "DesignResult",
    "DEFAULT_LIMITS",
    "OBJECTIVES",
    "DesignProblem",
    "Evaluation",
    "Variable",
    "constraint_values",
    "optimise",
    "optimise_design",
    "point_values",
    "sealing_problems",
    "variables_for",
]
