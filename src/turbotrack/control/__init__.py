"""Engine control: PLA schedules, the baseline speed governor with its limiters, the thrust loop.

See :mod:`turbotrack.control.baseline` for the architecture and the chosen gains.
"""

from .baseline import SpeedController, ThrustController, ThrustDemand
from .schedules import (
    PLA_IDLE,
    PLA_MAX_AB,
    PLA_MAX_DRY,
    WfP3Schedule,
    a8_schedule,
    ab_fraction,
    pla_to_n1c,
)

__all__ = [
    "SpeedController",
    "ThrustController",
    "ThrustDemand",
    "WfP3Schedule",
    "pla_to_n1c",
    "a8_schedule",
    "ab_fraction",
    "PLA_IDLE",
    "PLA_MAX_DRY",
    "PLA_MAX_AB",
]
