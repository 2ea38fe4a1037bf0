"""Health parameters: two fractional modifiers per turbomachine.

For each compressor and turbine of an engine (on the reference engine: fan, HPC, HPT and LPT) an
efficiency modifier ``<element>_eff`` (eff = eff_map * (1 + d_eff)) and a flow-capacity modifier
``<element>_flow`` (W = W_map * (1 + d_flow)); 0 is a healthy engine. The paper degrades the four
efficiencies by 0.1 %; realistic wear is 1 to 3 %. The names of an engine's modifiers are
``EngineModel.health_names``; the functions here default to the reference engine's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .engine.layout import HEALTH_NAMES
from .errors import EnvelopeError

HEALTH_LIMIT = 0.2  # |modifier| allowed [-]
#: The paper's tuners (the health parameters the filters estimate), in its order; the default of
#: the linearization and of every packaged estimator.
DEFAULT_TUNERS = ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff")


def health_vector(
    health: Mapping[str, float] | np.ndarray | None = None, names: tuple = HEALTH_NAMES
) -> np.ndarray:
    """The vector of health modifiers ``names`` from a mapping name -> value (missing names are 0).

    Raises :class:`~turbotrack.errors.EnvelopeError` on an unknown name, a non-finite value or a
    modifier outside [-0.2, 0.2].
    """
    n = len(names)
    v = np.zeros(n)
    if health is None:
        return v
    if isinstance(health, np.ndarray):
        if health.shape != (n,):
            raise EnvelopeError(f"health vector must have shape ({n},), got {health.shape}")
        items = zip(names, health.tolist())
    else:
        items = health.items()
    for name, value in items:
        if name not in names:
            raise EnvelopeError(f"unknown health parameter {name!r} (allowed: {', '.join(names)})")
        value = float(value)
        if not math.isfinite(value) or abs(value) > HEALTH_LIMIT:
            raise EnvelopeError(
                f"health parameter {name} = {value!r} is outside the allowed range "
                f"[{-HEALTH_LIMIT}, {HEALTH_LIMIT}]"
            )
        v[names.index(name)] = value
    return v


def health_dict(v: np.ndarray, names: tuple = HEALTH_NAMES) -> dict[str, float]:
    """The mapping name -> value of a health vector."""
    return {n: float(x) for n, x in zip(names, v)}
