"""Actuator dynamics of a real engine (effect ``actuators``, the definition's ``[actuators]``).

The fuel metering valve and the nozzle-area actuator follow their commands through a first-order
lag (``fuel_tau_s``, ``a8_tau_s``; exact over a step) and a rate limit (``fuel_rate``, ``a8_rate``
in design values per second), applied in that order each step:

    dy = (1 - exp(-dt / tau)) (u_cmd - y),   |dy| <= rate * y_design * dt.

The afterburner fuel is not lagged (its light-off is a discrete event of the control). The
estimators' onboard models are driven by the actuator positions (a FADEC measures its metering
valve and nozzle actuator positions), so the actuator dynamics act on the control loop: the
engine answers the control later and slower.

One compiled step, :func:`actuate`, on the parameters (layout :data:`ACTUATORS`) and the
positions (:data:`ACTUATOR_STATE`): :meth:`ActuatorDynamics.step` calls it, and so does the
compiled run loop on the same arrays.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..layouts import declare

_jit = numba.njit(cache=True)

#: time constants [s], rate limits [design values / s] (nan: none), design values (nan: none)
ACTUATORS = declare("ACTUATORS", "wf_tau wf_rate wf_ref a8_tau a8_rate a8_ref dt")
#: the positions: fuel flow [kg/s], nozzle throat area [m^2] (nan: no variable nozzle)
ACTUATOR_STATE = declare("ACTUATOR_STATE", "wf a8")


@_jit
def follow(y, cmd, tau, rate, ref, dt):
    """One actuator over a step: lag, then rate limit (nan rate or ref, or ref 0: no limit)."""
    dy = cmd - y if tau <= 0.0 else (1.0 - math.exp(-dt / tau)) * (cmd - y)
    if not math.isnan(rate) and ref != 0.0 and not math.isnan(ref):
        lim = rate * ref * dt
        dy = max(-lim, min(lim, dy))
    return y + dy


@_jit
def actuate(prm, st, wf_cmd, a8_cmd):
    """The positions (Wf, A8) after one step of the commands (A8 followed only where the engine
    has a nozzle actuator, a finite position, and a command that is not nan); st advances."""
    A, S = ACTUATORS, ACTUATOR_STATE
    dt = prm[A.dt]
    st[S.wf] = follow(st[S.wf], wf_cmd, prm[A.wf_tau], prm[A.wf_rate], prm[A.wf_ref], dt)
    if not math.isnan(st[S.a8]) and not math.isnan(a8_cmd):
        st[S.a8] = follow(st[S.a8], a8_cmd, prm[A.a8_tau], prm[A.a8_rate], prm[A.a8_ref], dt)
    return st[S.wf], st[S.a8]


def _nan(v):
    return np.nan if v is None else float(v)


class ActuatorDynamics:
    """Lags and rate limits of the fuel flow and the nozzle area (see the module).

    ``params`` and ``state`` are the compiled step's arrays (layouts :data:`ACTUATORS`,
    :data:`ACTUATOR_STATE`)."""

    def __init__(self, table: dict, wf_design: float, a8_design: float | None, dt: float):
        self.dt = float(dt)
        A = ACTUATORS
        p = np.full(A.width, np.nan)
        p[A.wf_tau], p[A.wf_rate], p[A.wf_ref] = (
            table.get("fuel_tau_s", 0.0),
            _nan(table.get("fuel_rate")),
            _nan(wf_design),
        )
        p[A.a8_tau], p[A.a8_rate], p[A.a8_ref] = (
            table.get("a8_tau_s", 0.0),
            _nan(table.get("a8_rate")),
            _nan(a8_design),
        )
        p[A.dt] = self.dt
        self.params = p
        self.state = np.full(ACTUATOR_STATE.width, np.nan)

    def reset(self, wf: float, a8: float | None) -> None:
        """Start at rest at these positions."""
        self.state[ACTUATOR_STATE.wf] = float(wf)
        self.state[ACTUATOR_STATE.a8] = _nan(a8)

    @property
    def y(self) -> dict:
        """The positions: {'Wf': [kg/s], 'A8': [m^2] or None}."""
        a8 = float(self.state[ACTUATOR_STATE.a8])
        return {"Wf": float(self.state[ACTUATOR_STATE.wf]), "A8": None if math.isnan(a8) else a8}

    def step(self, wf_cmd: float, a8_cmd: float | None) -> tuple:
        """The actuator positions (Wf [kg/s], A8 [m^2] or None) after one step of the commands."""
        wf, a8 = actuate(self.params, self.state, float(wf_cmd), _nan(a8_cmd))
        return wf, (None if a8_cmd is None or math.isnan(a8) else a8)
