"""Imports every case module so that they register (order = table order)."""

from . import extremes  # noqa: F401
from . import static  # noqa: F401
from . import element  # noqa: F401
from . import dynamics  # noqa: F401
from . import mms  # noqa: F401
from . import fracture_onset  # noqa: F401
from . import thesis  # noqa: F401
from . import collected  # noqa: F401
from . import pareto  # noqa: F401
from . import toughness  # noqa: F401
from . import pareto_studies  # noqa: F401
from . import sweeps  # noqa: F401
from . import violent  # noqa: F401
from . import fracture_stress  # noqa: F401
from . import averaging  # noqa: F401
from . import cohesive  # noqa: F401
from . import validation  # noqa: F401
from . import notched_plate  # noqa: F401
from . import architecture  # noqa: F401
