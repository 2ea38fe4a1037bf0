"""The onboard model alone, without tracking: the baseline of every tracking filter.

:class:`OpenModel` runs the (lean) onboard model on the real engine's inputs and flight condition
with its tuners held at zero. Its thrust error is the model-truth mismatch itself, what a tracking
filter has to remove (study B8). Name it in a scenario by import path,
``kind = "turbotrack.estimation.open_model:OpenModel"``.
"""

from __future__ import annotations

import numpy as np

from .base import OnboardModel, TrackingFilter


class OpenModel(TrackingFilter):
    """The onboard model, untuned (``fault_limit`` 0 and ``diverge_limit`` 50 % by default: its
    innovations are the mismatch, not a filter's divergence)."""

    def __init__(self, engine, point=None, **common):
        common.setdefault("fault_limit", 0.0)
        common.setdefault("diverge_limit", 0.5)
        super().__init__(engine, point, **common)
        self.onboard = OnboardModel(engine, self.start, self.tuner_set, self.sensor_names, self.dt)

    def _update(self, y, u, flight):
        self.onboard.advance(u, flight)
        y_m = self.onboard.y
        self._innovation = (y - y_m) / y_m
        self._thrust = self.onboard.thrust

    @property
    def model_outputs(self) -> np.ndarray:
        return self.onboard.y.copy()

    @property
    def gains(self) -> dict:
        return {}
