"""The edges of the library: the shared pieces every input and output goes through.

Pump files, bench CSVs, operating points, CLI options, sweep columns and report keys all name
quantities with a unit suffix, check them against a range, report problems with where they were
found, and write files whole or not at all. Each of those concepts lives here once:

- :mod:`.units`: the table of unit suffixes (``_mm``, ``_bar``, ``_lpm``, ...) and their SI scales;
- :mod:`.quantity`: :class:`Quantity`, a named quantity with its unit, range and ``allowed()`` text;
- :mod:`.problems`: :class:`InputError`, the one error type that collects problems (each with its
  file, row, column or key), and :func:`suggest` for "did you mean" hints;
- :mod:`.files`: :func:`atomic_write_text` / :func:`atomic_write_bytes`, :func:`staged_files`, and
  the checks of output paths made before any work starts.

Nothing here imports the physics: every stage may use it.
"""

from .files import atomic_write_bytes as atomic_write_bytes
from .files import atomic_write_text as atomic_write_text
from .files import check_output_dir as check_output_dir
from .files import check_output_file as check_output_file
from .files import output_mode as output_mode
from .files import staged_files as staged_files
from .problems import InputError as InputError
from .problems import UsageError as UsageError
from .problems import did_you_mean as did_you_mean
from .problems import suggest as suggest
from .quantity import Quantity as Quantity
from .units import UNITS as UNITS
from .units import Unit as Unit
from .units import split_unit as split_unit

__all__ = [
    "UNITS",
    "InputError",
    "Quantity",
    "Unit",
    "UsageError",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_dir",
    "check_output_file",
    "did_you_mean",
    "output_mode",
    "split_unit",
    "staged_files",
    "suggest",
]
