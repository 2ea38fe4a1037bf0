"""Actuator dynamics of a real engine (effect ``actuators``, the definition's ``[actuators]``).

The fuel metering valve and the nozzle-area actuator follow their commands through a first-order
lag (``fuel_tau_s``, ``a8_tau_s``; exact over a step) and a rate limit (``fuel_rate``, ``a8_rate``
in design values per second), applied in that order each step:

    dy = (1 - exp(-dt / tau)) (u_cmd - y),   |dy| <= rate * y_design * dt.

The afterburner fuel is not lagged (its light-off is a discrete event of the control). The
estimators' onboard models are driven by the actuator positions (a FADEC measures its metering
valve and nozzle actuator positions), so the actuator dynamics act on the control loop: the
engine answers the control later and slower.
"""

from __future__ import annotations

import math


class ActuatorDynamics:
    """Lags and rate limits of the fuel flow and the nozzle area (see the module)."""

    def __init__(self, table: dict, wf_design: float, a8_design: float | None, dt: float):
        self.dt = float(dt)
        self._spec = {
            "Wf": (table.get("fuel_tau_s", 0.0), table.get("fuel_rate"), wf_design),
            "A8": (table.get("a8_tau_s", 0.0), table.get("a8_rate"), a8_design),
        }
        self.y = {}

    def reset(self, wf: float, a8: float | None) -> None:
        """Start at rest at these positions."""
        self.y = {"Wf": float(wf), "A8": None if a8 is None else float(a8)}

    def _follow(self, name: str, cmd: float) -> float:
        tau, rate, ref = self._spec[name]
        y = self.y[name]
        dy = cmd - y if tau <= 0.0 else (1.0 - math.exp(-self.dt / tau)) * (cmd - y)
        if rate is not None and ref:
            lim = rate * ref * self.dt
            dy = max(-lim, min(lim, dy))
        self.y[name] = y + dy
        return self.y[name]

    def step(self, wf_cmd: float, a8_cmd: float | None) -> tuple:
        """The actuator positions (Wf [kg/s], A8 [m^2] or None) after one step of the commands."""
        wf = self._follow("Wf", wf_cmd)
        a8 = None if a8_cmd is None or self.y["A8"] is None else self._follow("A8", a8_cmd)
        return wf, a8
