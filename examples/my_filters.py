"""An example of a user-written tracking filter (see docs/estimators.md).

``IntegralTracker`` is the simplest filter that tracks: its tuners integrate the normalized
tracking error of the onboard model through the pseudo-inverse of the steady-state sensitivity of
the sensors to the tuners, ``d eta / dt = gain * pinv(Sy) e``. It is a plain Python
:class:`~turbotrack.estimation.TrackingFilter` subclass: it runs in the Python loop next to the
packaged filters. Name it in a scenario as ``kind = "my_filters:IntegralTracker"`` (with this
folder on ``sys.path``), with its own setting ``gain``.
"""

import numpy as np

from turbotrack.estimation import OnboardModel, TrackingFilter, linear_model_for


class IntegralTracker(TrackingFilter):
    def __init__(self, engine, point=None, *, gain=2.0, **common):
        super().__init__(engine, point, **common)
        if not 0.0 < gain <= 50.0:
            raise ValueError(f"gain = {gain!r} 1/s must be in (0, 50]")
        lm = linear_model_for(engine, self.point, self.tuner_set, self.sensor_names)
        Sy = lm.H - lm.C @ np.linalg.solve(lm.A, lm.G)  # steady sensor change per tuner
        self.K = float(gain) * np.linalg.pinv(Sy)
        self.onboard = OnboardModel(engine, self.start, self.tuner_set, self.sensor_names, self.dt)

    def _update(self, y, u, flight):
        self.onboard.advance(u, flight, self._tuners)
        y_m = self.onboard.y
        e = (y - y_m) / y_m
        e[self._failed] = 0.0
        self._innovation = e
        self._thrust = self.onboard.thrust
        self._tuners = self._tuners + self.dt * (self.K @ e)

    @property
    def model_outputs(self):
        return self.onboard.y.copy()

    @property
    def gains(self):
        return {"K": self.K.copy()}
