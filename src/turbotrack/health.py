"""Health parameters: the 8 fractional modifiers of the four turbomachines.

For each of fan, HPC, HPT and LPT an efficiency modifier (eff = eff_map * (1 + d_eff)) and a
flow-capacity modifier (W = W_map * (1 + d_flow)); 0 is a healthy engine. The paper degrades the four
efficiencies by 0.1 %; realistic wear is 1 to 3 %.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from .engine.layout import HEALTH_NAMES, N_HEALTH
from .errors import EnvelopeError

HEALTH_LIMIT = 0.2  # |modifier| allowed [-]


def health_vector(health: Mapping[str, float] | np.ndarray | None = None) -> np.ndarray:
    """The 8-vector of health modifiers from a mapping name -> value (missing names are 0).

    Raises :class:`~turbotrack.errors.EnvelopeError` on an unknown name, a non-finite value or a
    modifier outside [-0.2, 0.2].
    """
    v = np.zeros(N_HEALTH)
    if health is None:
        return v
    if isinstance(health, np.ndarray):
        if health.shape != (N_HEALTH,):
            raise EnvelopeError(f"health vector must have shape ({N_HEALTH},), got {health.shape}")
        items = zip(HEALTH_NAMES, health.tolist())
    else:
        items = health.items()
    for name, value in items:
        if name not in HEALTH_NAMES:
            raise EnvelopeError(
                f"unknown health parameter {name!r} (allowed: {', '.join(HEALTH_NAMES)})")
        value = float(value)
        if not math.isfinite(value) or abs(value) > HEALTH_LIMIT:
            raise EnvelopeError(
                f"health parameter {name} = {value!r} is outside the allowed range "
                f"[{-HEALTH_LIMIT}, {HEALTH_LIMIT}]")
        v[HEALTH_NAMES.index(name)] = value
    return v


def health_dict(v: np.ndarray) -> dict[str, float]:
    """The mapping name -> value of a health vector."""
    return {n: float(x) for n, x in zip(HEALTH_NAMES, v)}
