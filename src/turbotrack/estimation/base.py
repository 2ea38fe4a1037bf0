"""One interface for the constant-gain tracking filters that run at the 0.02 s sample.

An estimator is configured in its constructor (engine, design point, tuners, sensors, weights),
stepped with the measurements and the engine inputs of the sample, and exposes read-only views:
the tuner estimates, the estimated thrust, the innovation or tracking error, and its gains.
Estimators are registered by name (``"KTF"``, ``"CTF"``) so scenario files can name them.

Timing convention of :meth:`TrackingFilter.step`: ``y`` are the sensor values of the real engine at
t_k (after its step with the inputs u_{k-1}); ``u`` are those same inputs u_{k-1} and ``flight`` the
flight condition of that step. The estimator advances its own onboard model(s) with them, so both
sides describe the same instant.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from ..engine import layout as L
from ..engine.transient import TransientEngine, TransientError
from ..errors import TurbotrackError
from ..sensors import DEFAULT_SENSORS, resolve

DEFAULT_TUNERS = ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff")   # the paper's, in its order


class EstimatorError(TurbotrackError, RuntimeError):
    """An estimator diverged, or its onboard model failed (the message says when and why)."""

    def __init__(self, message, time=None, estimator=None):
        super().__init__(message)
        self.time = time
        self.estimator = estimator


_REGISTRY: dict[str, type] = {}


def register(name: str):
    """Class decorator: make an estimator constructible by name."""
    def deco(cls):
        _REGISTRY[name] = cls
        cls.kind = name
        return cls
    return deco


def estimator_names() -> tuple:
    return tuple(sorted(_REGISTRY))


def make_estimator(kind: str, engine, point=None, **settings):
    """Build the estimator registered as ``kind`` ('KTF', 'CTF')."""
    if kind not in _REGISTRY:
        raise EstimatorError(f"unknown estimator {kind!r} (known: {', '.join(estimator_names())})")
    return _REGISTRY[kind](engine, point, **settings)


class OnboardModel:
    """The nonlinear engine model run onboard: the same model as the engine, with its own health,
    driven by the inputs the controller sends to the real engine."""

    def __init__(self, engine, point, tuners, sensors, dt):
        self.sim = TransientEngine(engine, point, dt=dt)
        self.tuner_idx = np.array([L.HEALTH_NAMES.index(t) for t in tuners], dtype=np.int64)
        self.sensor_slots = np.array([resolve(s)[0] for s in sensors], dtype=np.int64)
        self.sim.hp[:] = 0.0          # the onboard model starts healthy; only tuners move

    def advance(self, u, flight, tuners=None):
        """One step with inputs u = (Wf, A8, Wfab) [kg/s, m^2, kg/s] at flight = (H, Ma, dT)."""
        sim = self.sim
        sim.u[:3] = u
        sim.set_flight_condition(*flight)
        if tuners is not None:
            sim.hp[self.tuner_idx] = tuners
        sim.advance()

    @property
    def y(self) -> np.ndarray:
        return self.sim.out[self.sensor_slots]

    @property
    def thrust(self) -> float:
        return float(self.sim.out[L.O_FN])

    @property
    def speeds(self) -> np.ndarray:
        return self.sim.N


class TrackingFilter(ABC):
    """Base class of the constant-gain tracking filters.

    ``diverge_limit`` [-]: a normalized innovation (KTF) or tracking error (CTF) of any sensor
    beyond it stops the estimator with :class:`EstimatorError` (default 5 %: the engine and its
    model see the same inputs, so a healthy filter stays within fractions of a percent even
    through throttle and flight transients; an unstable one limit-cycles between its tuner bounds
    with errors of several percent).

    Subclasses implement :meth:`_update` and set ``self._tuners``, ``self._thrust`` and
    ``self._innovation``. ``point`` is the operating point the filter is designed at (default the
    engine's design point), ``start`` the healthy operating point its onboard model(s) start from
    (default ``point``).
    """

    kind = "?"

    def __init__(self, engine, point=None, *, tuners=DEFAULT_TUNERS, sensors=DEFAULT_SENSORS,
                 dt: float = 0.02, diverge_limit: float = 0.05, name: str | None = None,
                 start=None):
        for t in tuners:
            if t not in L.HEALTH_NAMES:
                raise EstimatorError(f"unknown tuner {t!r} (allowed: {', '.join(L.HEALTH_NAMES)})")
        for s in sensors:
            resolve(s)
        if not (isinstance(dt, (int, float)) and 0 < dt <= 0.5):
            raise EstimatorError(f"dt = {dt!r} s must be in (0, 0.5]")
        self.engine = engine
        self.point = engine.design_point if point is None else point
        # where the onboard model(s) start: a healthy operating point (default the design one)
        self.start = self.point if start is None else start
        self.tuner_names = tuple(tuners)
        self.sensor_names = tuple(sensors)
        self.dt = float(dt)
        self.diverge_limit = float(diverge_limit)
        self.name = name or self.kind
        self.t = 0.0
        self._tuners = np.zeros(len(tuners))
        self._thrust = float(self.start.out[L.O_FN])
        self._innovation = np.zeros(len(sensors))

    # ------------------------------------------------------------------ the interface
    def step(self, y, u, flight) -> float:
        """Advance one sample with the measurements y [sensor units], the engine inputs
        u = (Wf [kg/s], A8 [m^2], Wfab [kg/s]) and flight = (H [m], Ma [-], dT [K]).
        Returns the estimated net thrust [N]."""
        y = np.asarray(y, dtype=np.float64)
        if y.shape != (len(self.sensor_names),) or not np.isfinite(y).all():
            raise EstimatorError(f"{self.name}: measurement at t = {self.t:.3f} s must be "
                                 f"{len(self.sensor_names)} finite values ({', '.join(self.sensor_names)}), "
                                 f"got {y!r}", self.t, self.name)
        try:
            self._update(y, u, flight)
        except TransientError as exc:
            raise EstimatorError(f"{self.name}: onboard model failed at t = {self.t:.3f} s: {exc}",
                                 self.t, self.name) from exc
        self.t += self.dt
        if not math.isfinite(self._thrust) or not np.isfinite(self._tuners).all():
            raise EstimatorError(f"{self.name}: non-finite estimate at t = {self.t:.3f} s",
                                 self.t, self.name)
        worst = float(np.abs(self._innovation).max())
        if worst > self.diverge_limit:
            k = int(np.argmax(np.abs(self._innovation)))
            raise EstimatorError(
                f"{self.name}: tracking error diverged at t = {self.t:.3f} s: "
                f"{self.sensor_names[k]} off by {100 * worst:.1f} % (limit "
                f"{100 * self.diverge_limit:.0f} %)", self.t, self.name)
        return self._thrust

    @abstractmethod
    def _update(self, y, u, flight):
        ...

    @property
    def tuners(self) -> np.ndarray:
        """Tuner estimates [-] (fractional modifiers, in the order of ``tuner_names``)."""
        v = self._tuners.copy()
        v.setflags(write=False)
        return v

    @property
    def thrust(self) -> float:
        """Estimated net thrust [N]."""
        return self._thrust

    @property
    def innovation(self) -> np.ndarray:
        """Normalized innovation (KTF) or tracking error (CTF) of each sensor [-]."""
        v = self._innovation.copy()
        v.setflags(write=False)
        return v

    @property
    @abstractmethod
    def gains(self) -> dict:
        """The filter's gains (read-only arrays)."""
