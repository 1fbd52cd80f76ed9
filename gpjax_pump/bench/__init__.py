"""Test-bench data: load, validate and write the CSV files users bring for calibration.

Two formats are read (``docs/bench-formats.md`` is the user-facing description):

* **steady performance CSV** (:func:`load_performance_csv`, :mod:`.performance`): one row per
  operating point, units in the column names (``speed_rpm``, ``p_delivery_bar``, ``flow_lpm``,
  ...), optional ``# key: value`` metadata comment lines before the header. Returns
  :class:`PerformanceData` (SI arrays).
* **pressure-ripple CSV** (:func:`load_ripple_csv`, :mod:`.ripple`): ``time_s, p_delivery_bar``
  time history, with the operating point in a sidecar ``FILE.toml`` or in ``# speed_rpm: 2000``
  header comments. Returns :class:`RippleData`.

Everything is validated before anything is converted: a loader either returns fully checked data
or raises :class:`BenchFileError` (:mod:`.errors`), which lists every problem found (up to
:data:`MAX_REPORTED_PROBLEMS`), one complete line each, naming the file, the row, the column and
what is allowed. The columns, their units and ranges, and the default uncertainties of the thesis
test bench are in :mod:`.columns`; the generic CSV reading in :mod:`.table`; the writers
(:func:`write_performance_csv`, :func:`write_ripple_csv`), which validate what they write before
writing it atomically, in :mod:`.writers`.

Two more things happen to a pump on the bench before it is measured: it is run in
(:mod:`.runin`, the thesis's run-in model, which solves the pump model and so uses JAX), and
its housing is measured on a CMM (:mod:`.cmm`, point clouds to bore profiles). The rest is
plain numpy.
"""

from .columns import (
    DUPLICATE_TOLERANCE,
    PERFORMANCE_COLUMNS,
    RIPPLE_COLUMNS,
    RIPPLE_OPERATING_POINT_KEYS,
    THESIS_BENCH_UNCERTAINTY,
    ColumnSpec,
    SensorUncertainty,
)
from .errors import MAX_REPORTED_PROBLEMS, BenchFileError
from .performance import PerformanceData, load_performance_csv, parse_performance_csv
from .ripple import (
    RIPPLE_MAX_JITTER,
    RIPPLE_MIN_SAMPLES,
    RippleData,
    load_ripple_csv,
    parse_ripple_csv,
)
from .writers import write_performance_csv, write_ripple_csv

__all__ = [
    "DUPLICATE_TOLERANCE",
    "MAX_REPORTED_PROBLEMS",
    "PERFORMANCE_COLUMNS",
    "RIPPLE_COLUMNS",
    "RIPPLE_MAX_JITTER",
    "RIPPLE_MIN_SAMPLES",
    "RIPPLE_OPERATING_POINT_KEYS",
    "THESIS_BENCH_UNCERTAINTY",
    "BenchFileError",
    "ColumnSpec",
    "PerformanceData",
    "RippleData",
    "SensorUncertainty",
    "load_performance_csv",
    "load_ripple_csv",
    "parse_performance_csv",
    "parse_ripple_csv",
    "write_performance_csv",
    "write_ripple_csv",
]
