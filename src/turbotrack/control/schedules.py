"""Control schedules: PLA -> demands, nozzle area, afterburner fuel and the Wf/P3 limits.

Power lever angle (PLA) [deg]: 20 idle, 70 maximum dry, 70-115 afterburner (minimum to maximum).

- :func:`pla_to_n1c`: corrected fan speed demand [fraction of design corrected N1], linear from
  0.6 at PLA 20 to 1.0 at PLA 70, flat above (the afterburner does not change the fan demand).
- :func:`a8_schedule`: dry nozzle throat area, the design A8 at PLA 70 and opened linearly to
  +8 % at idle. A slightly open nozzle at low power lowers the LP-turbine back pressure, so the fan
  runs further from surge and the LP spool accelerates with less fuel at the start of a slam
  acceleration; 8 % keeps the idle thrust and the steady operating line close to the fixed-A8 ones.
- :func:`ab_fraction`: afterburner demand 0 at PLA 70 to 1 at PLA 115.
- :class:`WfP3Schedule`: acceleration / deceleration limits in ratio units Wf/P3 [kg/s/Pa] as a
  function of corrected core speed, built from the steady operating line of the healthy engine
  (the ratio on the line times ``k_acc`` = 2.0 and ``k_dec`` = 0.4).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from ..engine.components import T_STD  # reference temperature of corrected speeds [K]
from ..memo import Memo, engine_alive

PLA_IDLE = 20.0
PLA_MAX_DRY = 70.0
PLA_MAX_AB = 115.0
PLA_RANGE = (PLA_IDLE, PLA_MAX_AB)
N1C_IDLE = 0.6


def pla_to_n1c(pla: float) -> float:
    """Corrected fan speed demand [fraction of the design corrected N1] at PLA [deg]."""
    p = min(max(float(pla), PLA_IDLE), PLA_MAX_DRY)
    return N1C_IDLE + (1.0 - N1C_IDLE) * (p - PLA_IDLE) / (PLA_MAX_DRY - PLA_IDLE)


def a8_schedule(pla: float, a8_design: float, open_at_idle: float = 0.08) -> float:
    """Dry nozzle throat area [m^2] at PLA [deg]: ``a8_design`` at PLA >= 70, opened linearly to
    ``(1 + open_at_idle) * a8_design`` at idle."""
    p = min(max(float(pla), PLA_IDLE), PLA_MAX_DRY)
    return a8_design * (1.0 + open_at_idle * (PLA_MAX_DRY - p) / (PLA_MAX_DRY - PLA_IDLE))


def ab_fraction(pla: float) -> float:
    """Afterburner demand [0..1] at PLA [deg] (0 at or below 70 deg, 1 at 115 deg)."""
    p = min(max(float(pla), PLA_MAX_DRY), PLA_MAX_AB)
    return (p - PLA_MAX_DRY) / (PLA_MAX_AB - PLA_MAX_DRY)


def theta2(T2_K: float) -> float:
    """sqrt(T2 / 288.15): the speed correction factor [-]."""
    return math.sqrt(T2_K / T_STD)


class WfP3Schedule:
    """Acceleration and deceleration limits on Wf/P3 [kg/s/Pa] versus corrected N2 [fraction].

    Parameters: n2c [fraction of design N2] increasing grid, ratio [kg/s/Pa] the steady Wf/P3 on
    the operating line at those speeds, k_acc, k_dec the multipliers of the limits.
    """

    def __init__(self, n2c, ratio, k_acc: float = 2.0, k_dec: float = 0.4):
        self.n2c = np.asarray(n2c, dtype=float)
        self.ratio = np.asarray(ratio, dtype=float)
        self.k_acc = float(k_acc)
        self.k_dec = float(k_dec)
        self._x = self.n2c.tolist()  # plain floats: one call per control sample
        self._y = self.ratio.tolist()

    def limits(self, n2c: float) -> tuple[float, float]:
        """(min, max) Wf/P3 [kg/s/Pa] at corrected N2 ``n2c`` [fraction] (linear between the
        grid points, held flat outside: numpy.interp's rule)."""
        xs, ys = self._x, self._y
        if n2c <= xs[0]:
            r = ys[0]
        elif n2c >= xs[-1]:
            r = ys[-1]
        else:
            j = bisect.bisect_right(xs, n2c) - 1  # xs[j] <= n2c < xs[j + 1]
            if n2c == xs[j]:
                r = ys[j]
            else:  # numpy.interp's arithmetic, operation for operation
                r = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]) * (n2c - xs[j]) + ys[j]
        return self.k_dec * r, self.k_acc * r

    @classmethod
    def from_engine(cls, engine, n1c=(0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0, 1.05), **kw):
        """Build the schedule from sea-level static trims of the healthy engine at ``n1c``."""
        key = tuple(float(n) for n in n1c)
        hit = _SCHEDULES.get(key, engine_alive(engine))
        if hit is None:
            hit = _SCHEDULES.put(key, engine_alive(engine), cls._grid(engine, n1c))
        return cls(hit[0].copy(), hit[1].copy(), **kw)

    @staticmethod
    def _grid(engine, n1c) -> tuple:
        """(n2c, ratio) of the schedule's trims (see :meth:`from_engine`)."""
        from .baseline import control_signals  # baseline imports this module: a cycle

        _, sig_n2, sig_p3, _ = control_signals(engine)
        n2d = engine.design_point.output(sig_n2)
        xs, rs = [], []
        guess = None
        for n in sorted(n1c, reverse=True):
            try:
                p = engine.trim(0.0, 0.0, n1=n, guess=guess, check=False)
            except Exception:  # noqa: BLE001 - a failed grid point is skipped
                continue
            if not p.solver.converged:
                continue
            guess = p
            xs.append(p.output(sig_n2) / n2d)
            rs.append(p.output("Wf") / p.output(sig_p3))
        order = np.argsort(xs)
        return np.array(xs)[order], np.array(rs)[order]


#: an engine's schedule grid per speed list (turbotrack.memo): the eight trims are made once per
#: process and engine (each run of a fleet builds a controller on the same onboard model)
_SCHEDULES = Memo(16)


__all__ = [
    "PLA_IDLE",
    "PLA_MAX_DRY",
    "PLA_MAX_AB",
    "PLA_RANGE",
    "pla_to_n1c",
    "a8_schedule",
    "ab_fraction",
    "theta2",
    "WfP3Schedule",
]
