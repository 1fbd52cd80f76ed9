"""gpjax_pump: a differentiable JAX lumped-parameter model of external spur-gear pumps.

Importing the package enables float64 in JAX (see :mod:`gpjax_pump._config`). The public API is
what this module lists in ``__all__``; everything else may change. In the order a study uses it:

- the pump as data: :func:`load_pump` (a named reference pump or a TOML file), :func:`list_pumps`,
  :func:`export_pump`, :func:`dump_pump`, :func:`validate`, :func:`summarize`, :class:`Pump`;
- the oil: :func:`iso_vg46`, :class:`Oil`;
- one operating point: :func:`build_model`, :func:`operating_point`, :func:`solve` (jitted,
  batched, differentiable), :func:`simulate` (inputs checked first), :func:`to_engineering`;
- a map: :func:`sweep`;
- bench data and calibration: :func:`load_performance_csv`, :func:`load_ripple_csv`,
  :func:`write_performance_csv`, :func:`calibrate`;
- worn housings: :func:`run_in` (the thesis's run-in model, :func:`thesis_schedule`,
  :class:`RunInStep`, :class:`RunInResult`), bore profiles (:class:`BoreProfile`,
  :func:`read_bore_profile`, :func:`write_bore_profile`, :func:`with_bore_profile`; a pump file
  names one with ``housing.bore_profile_file``) and CMM measurements (:func:`load_cmm`,
  :class:`CmmMeasurement`);
- design studies with gradients: :func:`optimise_design` (:class:`DesignResult`), or a
  :class:`DesignProblem` evaluated and optimised step by step (:mod:`.design`);
- pressure ripple in a delivery line: :func:`solve_ripple` (:class:`RippleResult`), lines from
  :func:`load_line` (:class:`DeliveryLine`), :func:`measured_harmonics` of a bench record;
- figures (PNG, matplotlib's Agg backend): :func:`geometry_figures`, :func:`simulate_figures`,
  :func:`sweep_figures`, :func:`calibration_figures`, :func:`bore_profile_figure`;
- compiled programs kept between processes: :func:`enable_compilation_cache`;
- bad input raises an :class:`InputError` (:class:`PumpFileError`, :class:`BenchFileError`) that
  names the key, file, row or column.

The modules behind them, left to right along the pipeline: :mod:`.pump`, :mod:`.fluid`,
:mod:`.geometry`, :mod:`.hydraulics`, :mod:`.mechanics`, :mod:`.bearings`, :mod:`.coupling`,
:mod:`.solver`, :mod:`.maps`, :mod:`.bench`, :mod:`.calibration`; the command line in
:mod:`.cli` uses only what is listed here and in those modules' own ``__all__``.
"""

from . import _config as _config  # noqa: F401  (enables x64 before anything else)
from ._version import __version__ as __version__
from .bearings import JournalBearing as JournalBearing
from .bench import BenchFileError as BenchFileError
from .bench import PerformanceData as PerformanceData
from .bench import RippleData as RippleData
from .bench import load_performance_csv as load_performance_csv
from .bench import load_ripple_csv as load_ripple_csv
from .bench import write_performance_csv as write_performance_csv
from .bench import write_ripple_csv as write_ripple_csv
from .bench.cmm import CmmMeasurement as CmmMeasurement
from .bench.cmm import load_cmm as load_cmm
from .bench.runin import RunInResult as RunInResult
from .bench.runin import RunInStep as RunInStep
from .bench.runin import run_in as run_in
from .bench.runin import thesis_schedule as thesis_schedule
from .cache import enable_compilation_cache as enable_compilation_cache
from .calibration import CalibrationResult as CalibrationResult
from .calibration import calibrate as calibrate
from .coupling import PumpResult as PumpResult
from .design import DesignProblem as DesignProblem
from .design import DesignResult as DesignResult
from .design import optimise_design as optimise_design
from .edges import InputError as InputError
from .fluid import Oil as Oil
from .fluid import iso_vg46 as iso_vg46
from .fluid import oil_from_spec as oil_from_spec
from .geometry.build import Geometry as Geometry
from .geometry.build import build_geometry as build_geometry
from .hydraulics.model import OperatingPoint as OperatingPoint
from .line import DeliveryLine as DeliveryLine
from .line import LineFileError as LineFileError
from .line import load_line as load_line
from .maps import SweepResult as SweepResult
from .maps import sweep as sweep
from .plots.calibrate import calibration_figures as calibration_figures
from .plots.geometry import geometry_figures as geometry_figures
from .plots.runin import bore_profile_figure as bore_profile_figure
from .plots.simulate import simulate_figures as simulate_figures
from .plots.sweep import sweep_figures as sweep_figures
from .pump.bore import BoreProfile as BoreProfile
from .pump.bore import ProfileFileError as ProfileFileError
from .pump.bore import read_bore_profile as read_bore_profile
from .pump.bore import write_bore_profile as write_bore_profile
from .pump.errors import PumpFileError as PumpFileError
from .pump.loader import dump_pump as dump_pump
from .pump.loader import export_pump as export_pump
from .pump.loader import list_pumps as list_pumps
from .pump.loader import load_pump as load_pump
from .pump.model import Pump as Pump
from .pump.model import build_pump as build_pump
from .pump.model import get_value as get_value
from .pump.model import set_si as set_si
from .pump.model import with_bore_profile as with_bore_profile
from .pump.validation import summarize as summarize
from .pump.validation import validate as validate
from .ripple import RippleResult as RippleResult
from .ripple import measured_harmonics as measured_harmonics
from .ripple import solve_ripple as solve_ripple
from .solver import Model as Model
from .solver import build_model as build_model
from .solver import derived_displacement as derived_displacement
from .solver import operating_point as operating_point
from .solver import physics_warnings as physics_warnings
from .solver import simulate as simulate
from .solver import solve as solve
from .solver import solve_hydraulics as solve_hydraulics
from .solver import to_engineering as to_engineering

__all__ = [
    "BenchFileError",
    "BoreProfile",
    "CalibrationResult",
    "CmmMeasurement",
    "DeliveryLine",
    "DesignProblem",
    "DesignResult",
    "Geometry",
    "InputError",
    "JournalBearing",
    "LineFileError",
    "Model",
    "Oil",
    "OperatingPoint",
    "PerformanceData",
    "ProfileFileError",
    "Pump",
    "PumpFileError",
    "PumpResult",
    "RippleData",
    "RippleResult",
    "RunInResult",
    "RunInStep",
    "SweepResult",
    "bore_profile_figure",
    "build_geometry",
    "build_model",
    "build_pump",
    "calibrate",
    "calibration_figures",
    "derived_displacement",
    "dump_pump",
    "enable_compilation_cache",
    "export_pump",
    "geometry_figures",
    "get_value",
    "iso_vg46",
    "list_pumps",
    "load_cmm",
    "load_line",
    "load_performance_csv",
    "load_pump",
    "load_ripple_csv",
    "oil_from_spec",
    "measured_harmonics",
    "optimise_design",
    "operating_point",
    "physics_warnings",
    "read_bore_profile",
    "run_in",
    "set_si",
    "simulate",
    "simulate_figures",
    "solve_ripple",
    "solve",
    "solve_hydraulics",
    "summarize",
    "sweep",
    "sweep_figures",
    "thesis_schedule",
    "to_engineering",
    "validate",
    "with_bore_profile",
    "write_bore_profile",
    "write_performance_csv",
    "write_ripple_csv",
]
