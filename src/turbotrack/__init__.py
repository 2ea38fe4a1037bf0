"""turbotrack: model-based thrust estimation for aircraft turbofan engines.

A nonlinear component-level engine model built from an engine definition file (any architecture
of elements and shafts; a two-spool mixed-flow afterburning turbofan, a turbojet and a high-bypass
turbofan are packaged; real gas properties, scaled maps, Newton-Raphson matching), compiled with
numba, with the tracking filters that keep an onboard copy of it matched to the real engine.

Quick start::

    from turbotrack import EngineModel
    engine = EngineModel()                  # the packaged reference engine, sized at design
    p = engine.trim(alt_m=5000, mach=0.9, n1=0.95)
    print(p.Fn, p.station("4")["Tt_K"])
"""

from . import jit_cache  # noqa: F401  (first: drops numba caches older than the source)
from . import warmup  # noqa: F401  (second: on a cold cache, says what the import compiles)
from .atmosphere import FlightCondition, flight_condition
from .engine.definition import EngineDefinition, load_engine, parse_engine
from .engine.layout import HEALTH_NAMES
from .engine.model import EngineModel, OperatingPoint, SolverResult
from .errors import (
    EngineDefinitionError,
    EnvelopeError,
    MatchingError,
    OffMapWarning,
    SurgeError,
    TurbotrackError,
)
from .health import health_vector
from .linear import LinearModel, paper_model
from .linear.interop import linear_model
from .linear.interop import state_space as linearize

__version__ = "0.2.0.dev0"  # the one place the version is written (pyproject reads it)

__all__ = [
    "EngineModel",
    "OperatingPoint",
    "SolverResult",
    "EngineDefinition",
    "load_engine",
    "parse_engine",
    "FlightCondition",
    "flight_condition",
    "HEALTH_NAMES",
    "health_vector",
    "LinearModel",
    "linearize",
    "linear_model",
    "paper_model",
    "TurbotrackError",
    "EngineDefinitionError",
    "EnvelopeError",
    "MatchingError",
    "SurgeError",
    "OffMapWarning",
    "__version__",
]
