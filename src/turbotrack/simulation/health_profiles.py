"""Time-varying health: the engine's modifiers as inputs made of steps, ramps and sequences of them.

A :class:`HealthProfile` is an initial health (mapping name -> fractional modifier) plus a list of
:class:`HealthEvent`; events add up (they are cumulative): a ``step`` adds ``delta`` at ``t_s``, a
``ramp`` adds it linearly over [``t_s``, ``t_s + duration_s``]. The paper's sequence (-0.1 % steps
of the fan, LPT, HPC and HPT efficiencies every 5 s from t = 5 s) is :func:`paper_sequence`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..engine.layout import HEALTH_NAMES, N_HEALTH
from ..errors import ScenarioError
from ..health import HEALTH_LIMIT, health_vector

EVENT_KINDS = ("step", "ramp")
PAPER_ORDER = ("fan_eff", "lpt_eff", "hpc_eff", "hpt_eff")


@dataclass(frozen=True)
class HealthEvent:
    """One change of one modifier: ``name``, ``kind`` ('step' or 'ramp'), ``t_s`` [s] start,
    ``delta`` [-] fractional change, ``duration_s`` [s] ramp length (0 for a step)."""

    name: str
    kind: str
    t_s: float
    delta: float
    duration_s: float = 0.0

    def __post_init__(self):
        if self.kind not in EVENT_KINDS:
            raise ScenarioError(
                f"health event kind {self.kind!r} is not one of {', '.join(EVENT_KINDS)}"
            )
        if self.kind == "ramp" and not self.duration_s > 0:
            raise ScenarioError(f"a ramp needs duration_s > 0, got {self.duration_s!r}")

    def amount(self, t: float) -> float:
        """The part of ``delta`` applied at time t [s]."""
        if t < self.t_s:
            return 0.0
        if self.kind == "step" or t >= self.t_s + self.duration_s:
            return self.delta
        return self.delta * (t - self.t_s) / self.duration_s


@dataclass(frozen=True)
class HealthProfile:
    """Initial health plus cumulative events on the modifiers ``names`` (an engine's
    ``health_names``; default the reference engine's); :meth:`value` is the vector at a time."""

    initial: dict = field(default_factory=dict)
    events: tuple = ()
    names: tuple = HEALTH_NAMES

    def __post_init__(self):
        names = tuple(self.names)
        object.__setattr__(self, "names", names)
        # validates names and range
        object.__setattr__(self, "_v0", health_vector(self.initial, names))
        for e in self.events:
            if e.name not in names:
                raise ScenarioError(
                    f"unknown health parameter {e.name!r} (allowed: {', '.join(names)})"
                )
        object.__setattr__(self, "_idx", tuple(names.index(e.name) for e in self.events))

    def value(self, t: float) -> np.ndarray:
        """The health modifiers [-] at time t [s] (checked against the allowed range)."""
        v = self._v0.copy()
        for i, e in zip(self._idx, self.events):
            v[i] += e.amount(t)
        if np.abs(v).max() > HEALTH_LIMIT:
            return health_vector(v, self.names)  # raises, naming the parameter
        return v

    def steady_until(self, t: float) -> float:
        """The time [s] until which :meth:`value` keeps its value at ``t``: the next event start
        after ``t`` (inf: none), or ``t`` itself while a ramp is under way."""
        nxt = math.inf
        for e in self.events:
            if e.t_s > t:
                nxt = min(nxt, e.t_s)
            elif e.kind == "ramp" and t < e.t_s + e.duration_s:
                return t
        return nxt

    def change_times(self) -> list[float]:
        """The times [s] at which some event starts."""
        return sorted({e.t_s for e in self.events})


def paper_sequence(
    start_s: float = 5.0,
    interval_s: float = 5.0,
    delta: float = -0.001,
    order=PAPER_ORDER,
    initial=None,
) -> HealthProfile:
    """The paper's cumulative steps: ``delta`` on each of ``order`` every ``interval_s`` [s]."""
    events = tuple(
        HealthEvent(n, "step", start_s + i * interval_s, delta) for i, n in enumerate(order)
    )
    return HealthProfile(dict(initial or {}), events)


__all__ = ["HealthEvent", "HealthProfile", "paper_sequence", "EVENT_KINDS", "N_HEALTH"]
