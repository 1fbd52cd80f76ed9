"""The pump's delivery line: elements, line files and their transmission matrices.

A line is data (:mod:`.loader`: a TOML file, engineering units in the keys); its elements and
their frequency-domain matrices are :mod:`.elements`. The ripple a pump makes in a line is
:mod:`gpjax_pump.ripple`.
"""

from .elements import (
    ELEMENT_TYPES as ELEMENT_TYPES,
)
from .elements import (
    FRICTION_MODELS as FRICTION_MODELS,
)
from .elements import (
    DeliveryLine as DeliveryLine,
)
from .elements import (
    Fluid as Fluid,
)
from .elements import (
    Orifice as Orifice,
)
from .elements import (
    Pipe as Pipe,
)
from .elements import (
    Valve as Valve,
)
from .elements import (
    Volume as Volume,
)
from .loader import DEFAULT_LINE as DEFAULT_LINE
from .loader import LineFileError as LineFileError
from .loader import line_names as line_names
from .loader import load_line as load_line
from .loader import parse_line as parse_line
