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

from ..engine.transient import TransientEngine, TransientError
from ..errors import TurbotrackError
from ..sensors import DEFAULT_SENSORS, resolve
from .tuners import Tuners

DEFAULT_TUNERS = ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff")  # the paper's, in its order


GROSS = 5.0  # an innovation beyond GROSS * diverge_limit stops the filter at once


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


def load_plugin(path: str) -> type:
    """The estimator class named by import path ``"package.module:ClassName"``: a subclass of
    :class:`TrackingFilter` (raises :class:`EstimatorError` naming what is wrong). A plug-in is
    code: its module is imported only when the user allowed it or it is a registered entry
    point (:mod:`turbotrack.plugins`)."""
    from ..plugins import PluginError, load_class

    try:
        cls = load_class(path, "estimator")
    except PluginError as exc:
        raise EstimatorError(str(exc)) from None
    if not (isinstance(cls, type) and issubclass(cls, TrackingFilter)):
        raise EstimatorError(f"{path!r} is not a subclass of turbotrack.estimation.TrackingFilter")
    return cls


def make_estimator(kind: str, engine, point=None, **settings):
    """Build the estimator registered as ``kind`` ('KTF', 'CTF', 'EKF', or one registered with
    :func:`register`), or a user's class named ``"package.module:ClassName"``; ``settings`` go to
    its constructor (a setting it does not take is an :class:`EstimatorError`)."""
    if ":" in kind:
        cls = load_plugin(kind)
    elif kind in _REGISTRY:
        cls = _REGISTRY[kind]
    else:
        raise EstimatorError(
            f"unknown estimator {kind!r} (known: {', '.join(estimator_names())}, "
            "or 'package.module:ClassName')"
        )
    try:
        return cls(engine, point, **settings)
    except TypeError as exc:
        if "keyword argument" in str(exc) or "positional argument" in str(exc):
            raise EstimatorError(f"estimator {kind!r}: a setting it does not take: {exc}") from None
        raise


class OnboardModel:
    """The nonlinear engine model run onboard: the same model as the engine, with its own health,
    driven by the inputs the controller sends to the real engine."""

    def __init__(self, engine, point, tuners, sensors, dt):
        self.sim = TransientEngine(engine, point, dt=dt)
        self.tuners = (
            tuners if isinstance(tuners, Tuners) else Tuners.named(tuners, engine.health_names)
        )
        self.sensor_slots = np.array([resolve(s, engine.arch)[0] for s in sensors], dtype=np.int64)
        self._fn = engine.arch.slot("Fn")
        self.sim.hp[:] = 0.0  # the onboard model starts healthy; only tuners move

    def advance(self, u, flight, tuners=None):
        """One step with the actuators u (the engine's ``actuator_names``, e.g. (Wf, A8, Wfab)
        [kg/s, m^2, kg/s]) at flight = (H, Ma, dT)."""
        sim = self.sim
        sim.u[:] = u
        sim.set_flight_condition(*flight)
        if tuners is not None:
            sim.hp[:] = self.tuners.matrix @ tuners
        sim.advance()

    @property
    def y(self) -> np.ndarray:
        return self.sim.out[self.sensor_slots]

    @property
    def thrust(self) -> float:
        return float(self.sim.out[self._fn])

    @property
    def speeds(self) -> np.ndarray:
        return self.sim.N


class TrackingFilter(ABC):
    """Base class of the constant-gain tracking filters.

    ``fault_limit`` [-], ``fault_persist_s`` [s]: sensor-fault screening (see :meth:`_screen`;
    2 % for 3 samples by default, 0 disables it). With as many tuners
    as sensors the residuals carry no redundancy: a sensor bias can be matched exactly by the
    tuners, so a fast filter (the CTF) must catch it at its onset, before it has been absorbed,
    and a slow drift is not caught at all (measured in study B6).

    ``diverge_limit`` [-], ``diverge_persist_s`` [s]: a normalized innovation (KTF) or tracking
    error (CTF) of any sensor beyond ``diverge_limit`` for ``diverge_persist_s`` without a break,
    or beyond :data:`GROSS` times ``diverge_limit`` at all (a dead or railed sensor, a filter gone
    wild: its onboard model would fail within the second), stops the estimator with
    :class:`EstimatorError` (default 5 % for 1 s, or 25 %; 0 s: at once). A
    healthy filter on its own model stays within fractions of a percent even through throttle
    and flight transients, and an unstable one limit-cycles between its tuner bounds with errors
    of several percent that last; but an onboard model that differs from the real engine starts
    off by the whole mismatch, which the filter then absorbs: at 8-12 km the lean onboard model
    of ``reference-real`` with a fleet engine's scatter and wear starts up to 10 % off in T5 and
    back under 5 % within 0.6 s (study B7; an immediate stop there removed 9 of 20 runs at
    altitude, the worst ones, from its statistics).

    Subclasses implement :meth:`_update` and set ``self._tuners``, ``self._thrust`` and
    ``self._innovation``. ``point`` is the operating point the filter is designed at (default the
    engine's design point), ``start`` the healthy operating point its onboard model(s) start from
    (default ``point``).
    """

    kind = "?"

    def __init__(
        self,
        engine,
        point=None,
        *,
        tuners=DEFAULT_TUNERS,
        sensors=DEFAULT_SENSORS,
        dt: float = 0.02,
        diverge_limit: float = 0.05,
        name: str | None = None,
        start=None,
        fault_limit: float = 0.02,
        fault_persist_s: float = 0.06,
        diverge_persist_s: float = 1.0,
    ):
        names = engine.health_names
        if (
            not isinstance(tuners, Tuners)
            and tuple(tuners) == DEFAULT_TUNERS
            and not all(t in names for t in tuners)
        ):
            # default tuners on another engine: the efficiency of every turbomachine
            tuners = tuple(n for n in names if n.endswith("_eff"))
        if tuple(sensors) == DEFAULT_SENSORS and not all(
            s in engine.arch.outputs or s in engine.arch.aliases for s in sensors
        ):
            from ..control.baseline import control_signals

            sensors = tuple(dict.fromkeys(control_signals(engine)))
        if not isinstance(tuners, Tuners):
            for t in tuners:
                if t not in names:
                    raise EstimatorError(f"unknown tuner {t!r} (allowed: {', '.join(names)})")
            tuners = Tuners.named(tuners, names)
        self.tuner_set = tuners
        tuners = tuners.names
        for s in sensors:
            resolve(s, engine.arch)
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
        self._thrust = float(self.start.Fn)
        self._innovation = np.zeros(len(sensors))
        if not (0.0 <= fault_limit < 1.0 and 0.0 <= fault_persist_s <= 10.0):
            raise EstimatorError(
                f"{self.name}: fault_limit = {fault_limit!r} must be in [0, 1) "
                f"and fault_persist_s = {fault_persist_s!r} in [0, 10] s"
            )
        self.fault_limit = float(fault_limit)
        self.fault_persist_s = float(fault_persist_s)
        if not 0.0 <= diverge_persist_s <= 10.0:
            raise EstimatorError(
                f"{self.name}: diverge_persist_s = {diverge_persist_s!r} must be in [0, 10] s"
            )
        self.diverge_persist_s = float(diverge_persist_s)
        self._diverge_s = 0.0  # how long the worst innovation has been beyond diverge_limit
        self._failed = np.zeros(len(sensors), dtype=bool)
        self._held = np.zeros(len(sensors), dtype=bool)
        self._over_s = np.zeros(len(sensors))
        # what the screening has seen, so that the usual sample costs one comparison
        self._any_failed = self._any_held = self._any_over = False
        self.fault_events: list[dict] = []

    # ------------------------------------------------------------------ the interface
    def step(self, y, u, flight) -> float:
        """Advance one sample with the measurements y [sensor units], the engine inputs
        u (the engine's actuators, on the reference engine (Wf [kg/s], A8 [m^2], Wfab [kg/s])) and
        flight = (H [m], Ma [-], dT [K]).
        Returns the estimated net thrust [N]."""
        y = np.asarray(y, dtype=np.float64)
        if y.shape != (len(self.sensor_names),) or not np.isfinite(y).all():
            raise EstimatorError(
                f"{self.name}: measurement at t = {self.t:.3f} s must be "
                f"{len(self.sensor_names)} finite values ({', '.join(self.sensor_names)}), "
                f"got {y!r}",
                self.t,
                self.name,
            )
        if self.fault_limit > 0.0 and self.t > 0.0:
            self._screen(y)
        failed = self._failed
        if self._any_held:
            self._failed = failed | self._held  # what _update sees as not to be used
        try:
            self._update(y, u, flight)
        except TransientError as exc:
            raise self.model_error(exc) from exc
        finally:
            self._failed = failed
        self.t += self.dt
        if not math.isfinite(self._thrust) or not np.isfinite(self._tuners).all():
            raise self.nonfinite_error()
        a = np.abs(self._innovation)
        worst = float(a.max())
        if worst > self.diverge_limit:
            self._diverge_s += self.dt
            if (
                self._diverge_s >= self.diverge_persist_s - 1e-12
                or worst > GROSS * self.diverge_limit
            ):
                raise self.diverged_error(int(np.argmax(a)), worst)
        else:
            self._diverge_s = 0.0
        return self._thrust

    # the errors of a step (also raised for the compiled loop, simulation/compiled.py)
    def model_error(self, exc) -> EstimatorError:
        """The onboard model's step failed with ``exc`` (a TransientError)."""
        return EstimatorError(
            f"{self.name}: onboard model failed at t = {self.t:.3f} s: {exc}", self.t, self.name
        )

    def nonfinite_error(self) -> EstimatorError:
        return EstimatorError(
            f"{self.name}: non-finite estimate at t = {self.t:.3f} s", self.t, self.name
        )

    def diverged_error(self, k: int, worst: float) -> EstimatorError:
        """Sensor k's innovation (tracking error) is ``worst``, beyond ``diverge_limit``."""
        return EstimatorError(
            f"{self.name}: tracking error diverged at t = {self.t:.3f} s: "
            f"{self.sensor_names[k]} off by {100 * worst:.1f} % (limit "
            f"{100 * self.diverge_limit:.0f} % for {self.diverge_persist_s:g} s)",
            self.t,
            self.name,
        )

    def _screen(self, y) -> None:
        """Sensor-fault screening before the update, against the filter's last model output y_m.

        d = |y / y_m - 1| per sensor. When exactly one sensor is off by more than ``fault_limit``
        while every other agrees within half of it, that sensor is held out of this update (the
        filter uses its own prediction instead); if that lasts ``fault_persist_s``, or at once when
        it is off by more than ``diverge_limit`` (a dropout, a gross bias), the sensor is declared
        failed for good and the event recorded in :attr:`fault_events`. A health change moves
        several sensors together and a noise spike lasts one sample, so neither is declared."""
        lim = self.fault_limit
        ym = self.model_outputs
        if not self._any_failed and all(
            abs(a - b) <= lim * abs(b) for a, b in zip(y.tolist(), ym.tolist())
        ):  # the usual sample, in plain floats: no sensor off (nothing held, no count)
            if self._any_held:
                self._held[:] = False
                self._any_held = False
            if self._any_over:
                self._over_s[:] = 0.0
                self._any_over = False
            return
        dev = np.abs(y / ym - 1.0)
        dev[self._failed] = 0.0
        self._held[:] = False
        self._any_held = False
        over = dev > lim
        if over.sum() != 1 or not (dev[~over] < 0.5 * self.fault_limit).all():
            self._over_s[:] = 0.0
            return
        i = int(np.argmax(over))
        self._over_s[np.arange(dev.size) != i] = 0.0
        self._over_s[i] += self.dt
        self._any_over = True
        if dev[i] > self.diverge_limit or self._over_s[i] >= self.fault_persist_s - 1e-12:
            self._failed[i] = True
            self._any_failed = True
            self.fault_events.append(
                {
                    "time_s": round(self.t, 6),
                    "sensor": self.sensor_names[i],
                    "deviation": float(y[i] / self.model_outputs[i] - 1.0),
                    "kind": "gross" if dev[i] > self.diverge_limit else "persistent",
                }
            )
        else:
            self._held[i] = True
            self._any_held = True

    @property
    def failed_sensors(self) -> np.ndarray:
        """Per sensor: True once it has been declared failed (read-only)."""
        v = self._failed.copy()
        v.setflags(write=False)
        return v

    @abstractmethod
    def _update(self, y, u, flight):
        """One sample; failed sensors (``self._failed``) must not drive the estimate."""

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
    def model_outputs(self) -> np.ndarray:
        """The filter's model prediction of the sensors at the last sample [sensor units]."""

    @property
    @abstractmethod
    def gains(self) -> dict:
        """The filter's gains (read-only arrays)."""
