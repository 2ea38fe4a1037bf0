"""One interface for the constant-gain tracking filters that run at the 0.02 s sample.

An estimator is configured in its constructor (engine, design point, tuners, sensors, weights),
stepped with the measurements and the engine inputs of the sample, and exposes read-only views:
the tuner estimates, the estimated thrust, the innovation or tracking error, and its gains.
Estimators are registered by name (``"KTF"``, ``"CTF"``) so scenario files can name them.

Timing convention of :meth:`TrackingFilter.step`: ``y`` are the sensor values of the real engine at
t_k (after its step with the inputs u_{k-1}); ``u`` are those same inputs u_{k-1} and ``flight`` the
flight condition of that step (``(H, Ma, dT)``, or ``(H, Ma, dT, bleed_kg_s, offtake_W)`` with the
runtime demands of a scenario's ``[inputs]``, -1 for the nominal values: an onboard model with
effect ``demands`` follows them, a lean one keeps its nominal values). The estimator advances its
own onboard model(s) with them, so both sides describe the same instant.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..atmosphere import flight_condition
from ..engine.design import fc_array
from ..engine.layout import N_FC, NOMINAL
from ..engine.stepping import SURGE
from ..engine.transient import TransientEngine, TransientError, engine_tables
from ..errors import EstimatorError
from ..sensors import DEFAULT_SENSORS, nominal_table, resolve
from . import layout as L
from .kernels import est_step, guard, screen_step
from .kernels import model_outputs as kernel_model_outputs
from .laws import compile_law
from .tuners import Tuners
from .layout import GROSS  # noqa: F401 - re-exported; one definition, in estimation/layout.py
from .arming import arm_time_s
from .screening import ARM_FALLBACK_S, AUTO, SCREENING, SCREENING_DEFAULTS, soak_fractions
from ..health import DEFAULT_TUNERS  # the paper's, in its order (one definition, in health.py)
from ..plugins import PluginError, load_class
from ..control.baseline import control_signals


#: room for this many screening events per sensor (a sensor may fail, be re-admitted, fail...)
EVENT_ROOM = 4


#: per process, read-only (copies returned): what an estimator's packing derives from its
#: design alone, the same every run of a batch (measured about 17 ms a run for the benchmark's
#: six): the declared-fault table by the linear model's exact matrices, the onboard sensor
#: table by the onboard engine (held), its definition, effects and the sensor names
_DROP_TABLES: dict = {}
_SENSOR_TABLES: dict = {}


def _bounded(cache: dict, most: int = 64) -> dict:
    if len(cache) >= most:
        cache.clear()
    return cache


def _scalars0() -> np.ndarray:
    """An estimator's scalar state before its first step (no thrust std yet: NaN)."""
    z = np.zeros(L.EST_SCALARS.width)
    z[L.EST_SCALARS.fn_std] = np.nan
    return z


def estimator_inputs(engine) -> tuple:
    """The actuators an estimator's inputs u are (in order)."""
    return engine.arch.actuator_names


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

    try:
        cls = load_class(path, "estimator")
    except PluginError as exc:
        raise EstimatorError(str(exc)) from None
    if not (isinstance(cls, type) and issubclass(cls, TrackingFilter)):
        raise EstimatorError(f"{path!r} is not a subclass of turbotrack.estimation.TrackingFilter")
    return cls


def registered_classes() -> dict:
    """The registered estimator classes by kind (a copy)."""
    return dict(_REGISTRY)


def estimator_class(kind: str) -> type:
    """The class of estimator ``kind``: registered ('KTF', 'CTF', 'EKF', or one registered
    with :func:`register`), or a user's class by import path ``"package.module:ClassName"``
    (:func:`load_plugin`). Raises :class:`EstimatorError` for an unknown kind."""
    if ":" in kind:
        return load_plugin(kind)
    if kind in _REGISTRY:
        return _REGISTRY[kind]
    raise EstimatorError(
        f"unknown estimator {kind!r} (known: {', '.join(estimator_names())}, "
        "or 'package.module:ClassName')"
    )


def make_estimator(kind: str, engine, point=None, **settings):
    """Build the estimator of ``kind`` (:func:`estimator_class`); ``settings`` go to its
    constructor (a setting it does not take is an :class:`EstimatorError`)."""
    cls = estimator_class(kind)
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
        [kg/s, m^2, kg/s]) at flight = (H, Ma, dT[, bleed_kg_s, offtake_W])."""
        sim = self.sim
        sim.u[:] = u
        sim.set_flight_condition(*flight[:3])
        sim.set_demands(*_demands(flight))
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


def _demands(flight) -> tuple:
    """The runtime demands of a flight tuple (customer bleed [kg/s], offtake [W]; -1 nominal)."""
    if len(flight) > 3:
        return float(flight[3]), float(flight[4])
    return NOMINAL, NOMINAL


class TrackingFilter(ABC):
    """Base class of the constant-gain tracking filters.

    ``fault_limit`` [-], ``fault_sigma`` [-], ``fault_persist_s`` [s], ``fault_arm_s`` [s],
    ``fault_window_s`` [s], ``fault_readmit_s`` [s], ``fault_lag_s`` [s], ``fault_soak_s`` [s],
    ``fault_soak_frac`` [-]:
    sensor-fault screening (see
    :mod:`turbotrack.estimation.screening`, the settings and their ranges, and
    :func:`turbotrack.estimation.kernels.screen`; ``fault_limit`` 0 disables it).
    With as many tuners as sensors the residuals carry no redundancy: a sensor bias can be matched exactly by the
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

    The state is one flat array, ``state``, and the parameters another, ``params``, with the
    declared layout of :mod:`turbotrack.estimation.layout` (``table`` the offsets of their
    blocks); :meth:`step` runs the compiled step :func:`turbotrack.estimation.kernels.est_step`
    on them (the KTF, CTF, EKF and :class:`CompiledLawFilter`: ``compiled_kind``), the very
    function the compiled loop runs. A Python subclass implements :meth:`_update` instead
    (it runs between the compiled screening and divergence guard, in the driver loop) and sets
    ``self._tuners``, ``self._thrust`` and ``self._innovation`` (views of ``state``).
    ``point`` is the operating point the filter is designed at (default the engine's design
    point), ``start`` the healthy operating point its onboard model(s) start from (default
    ``point``).
    """

    kind = "?"
    #: the estimator's compiled update (estimation.layout KIND_*; 0: a Python ``_update``, run
    #: in the driver loop)
    compiled_kind = 0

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
        fault_limit: float = SCREENING_DEFAULTS["fault_limit"],
        fault_persist_s: float = SCREENING_DEFAULTS["fault_persist_s"],
        diverge_persist_s: float = 1.0,
        fault_sigma: float = SCREENING_DEFAULTS["fault_sigma"],
        fault_arm_s: float = SCREENING_DEFAULTS["fault_arm_s"],
        fault_window_s: float = SCREENING_DEFAULTS["fault_window_s"],
        fault_readmit_s: float = SCREENING_DEFAULTS["fault_readmit_s"],
        fault_lag_s: float = SCREENING_DEFAULTS["fault_lag_s"],
        fault_soak_s: float = SCREENING_DEFAULTS["fault_soak_s"],
        fault_soak_frac: float = SCREENING_DEFAULTS["fault_soak_frac"],
    ):
        tuners, sensors = self._names(engine, tuners, sensors)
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
        given = {
            "fault_limit": fault_limit,
            "fault_sigma": fault_sigma,
            "fault_persist_s": fault_persist_s,
            "fault_arm_s": fault_arm_s,
            "fault_window_s": fault_window_s,
            "fault_readmit_s": fault_readmit_s,
            "fault_lag_s": fault_lag_s,
            "fault_soak_s": fault_soak_s,
            "fault_soak_frac": fault_soak_frac,
        }
        #: the screening's settings (:data:`turbotrack.estimation.screening.SCREENING`)
        # (None: derived, fault_arm_s from the filter's innovation dynamics: _pack)
        self.screening = {
            k: None
            if v is None and k in AUTO
            else SCREENING[k].check(v, f"{self.name}: {k}", EstimatorError)
            for k, v in given.items()
        }
        if not 0.0 <= diverge_persist_s <= 10.0:
            raise EstimatorError(
                f"{self.name}: diverge_persist_s = {diverge_persist_s!r} must be in [0, 10] s"
            )
        self.fault_limit = self.screening["fault_limit"]
        self.fault_persist_s = self.screening["fault_persist_s"]
        self.diverge_persist_s = float(diverge_persist_s)
        self.fault_events: list[dict] = []
        self._use_held = False
        self._pack(0)
        self._thrust = float(self.start.Fn)

    def _names(self, engine, tuners, sensors):
        """The tuners (a :class:`Tuners`, also kept as ``tuner_set``) and sensors on ``engine``:
        the defaults adapted to another engine, every name checked."""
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
            sensors = tuple(dict.fromkeys(control_signals(engine)))
        if not isinstance(tuners, Tuners):
            for t in tuners:
                if t not in names:
                    raise EstimatorError(f"unknown tuner {t!r} (allowed: {', '.join(names)})")
            tuners = Tuners.named(tuners, names)
        self.tuner_set = tuners
        for s in sensors:
            resolve(s, engine.arch)
        return tuners.names, sensors

    # ------------------------------------------------------------------ the compiled tables
    def _pack(self, kind, ints=None, params=None, state=None, models=(), slots=None, law=None):
        """The estimator's compiled tables (layout :mod:`turbotrack.estimation.layout`):
        ``table`` (its EI row, [1, EI_COLS]), ``sensor_table`` (ESN: the indices of its sensors
        in its measurements, 0..m-1, then its model's output slots), ``params`` (EP) and
        ``state`` (ES), the common blocks first (the scalars, tuners, innovations, failed, held
        and over-limit times: kept from the last packing), then the kind's: ``ints`` {EI column:
        value}, ``params`` / ``state`` {EP / ES column: array}; ``models`` the onboard models
        (TransientEngine) its EI_ENG_A, EI_ENG_B index."""
        m, p = len(self.sensor_names), len(self.tuner_names)
        old = getattr(self, "state", None)
        T = np.zeros((1, L.EI_COLS), dtype=np.int64)
        T[0, L.EI_KIND], T[0, L.EI_M], T[0, L.EI_P] = kind, m, p
        T[0, L.EI_ENG_A] = T[0, L.EI_ENG_B] = -1
        for col, v in (ints or {}).items():
            T[0, col] = v
        prm = np.zeros(L.EST_PARAMS.width)
        P = L.EST_PARAMS
        prm[P.dt], prm[P.diverge_limit] = self.dt, self.diverge_limit
        for k, v in self.screening.items():
            if k != "fault_soak_frac":  # per sensor: the EP_SOAK block
                prm[getattr(P, k)] = v
        if self.screening["fault_arm_s"] is None:
            prm[P.fault_arm_s] = arm_time_s(
                self, kind, ARM_FALLBACK_S, self.screening["fault_window_s"]
            )
        prm[P.diverge_persist_s] = self.diverge_persist_s
        prm[P.fn_std_rel] = self.thrust_std_rel()
        EP, ES = [], []
        for buf, blocks in (
            (
                EP,
                {
                    L.EP_SCAL: prm,
                    L.EP_DROP: self.degrade_table(),
                    L.EP_SLAG: self.sensor_models(),
                    L.EP_SOAK: self.soak_fractions(),
                    **(params or {}),
                },
            ),
            (
                ES,
                {
                    L.ES_SCAL: _scalars0(),
                    **self._common(m, p),
                    **(state or {}),
                    L.ES_LAGY: np.full(2 * m, np.nan),
                },
            ),
        ):
            for col, arr in blocks.items():
                T[0, col] = len(buf)
                buf.extend(np.asarray(arr, dtype=np.float64).ravel().tolist())
        w = max(T[0, L.EI_NA], T[0, L.EI_N], p, m)
        T[0, L.ES_SCR] = len(ES)
        ES.extend([0.0] * (2 * m + 3 * w))  # see kernels._scratch
        common = None if old is None else old[: int(self.table[0, L.ES_FRZ]) + p].copy()
        self.table = T
        self.params = np.array(EP + [0.0])
        self.state = np.array(ES + [0.0])
        if common is not None:
            self.state[: common.size] = common
        self.sensor_table = np.concatenate(
            [np.arange(m), np.zeros(m) if slots is None else slots]
        ).astype(np.int64)
        self.models = list(models)
        self.law_cfunc = law  # a compiled law's cfunc (kept alive: the table holds its address)
        self._G = None
        self._work = (np.zeros(L.INFO.width), np.zeros(m), np.zeros(m))
        self._events = (np.zeros((EVENT_ROOM * m, L.FAULT_EVENT.width)), np.zeros(1))
        self._redesign_req = np.zeros((1, L.REDESIGN.u + len(estimator_inputs(self.engine))))
        self._fct, self._fct_key = np.zeros((1, 3 + N_FC)), None
        self._bind()

    def _common(self, m, p) -> dict:
        z = np.zeros(m)
        blocks = {L.ES_TUN: np.zeros(p), L.ES_INN: z, L.ES_FAIL: z, L.ES_HELD: z, L.ES_OVER: z}
        return {**blocks, L.ES_SIG: np.zeros(12 * m + 5), L.ES_AGR: z, L.ES_FRZ: np.full(p, np.nan)}

    def sensor_models(self) -> np.ndarray:
        """The onboard model's sensors (layout :data:`turbotrack.sensors.SENSOR`, one row per
        sensor): noise-free and unbiased, with the nominal dynamics of the onboard engine's
        definition where its effect ``sensor_dynamics`` is on (a thermocouple's lag depending
        on the flow: :func:`turbotrack.sensors.nominal_dynamics`). The compiled step passes the
        model's outputs through them (the sensors' own lag step), so that the filter compares
        the real engine's lagged readings with lagged predictions."""
        eng = self.engine
        sha = getattr(getattr(eng, "definition", None), "sha256", None)
        key = (id(eng), sha, frozenset(eng.arch.effects), tuple(self.sensor_names))
        hit = _SENSOR_TABLES.get(key)
        if hit is None or hit[0] is not eng:  # the engine is held: its id is not reused
            hit = (eng, nominal_table(eng, self.sensor_names))
            _bounded(_SENSOR_TABLES)[key] = hit
        return hit[1].copy()

    def soak_fractions(self) -> np.ndarray:
        """The screening's heat-soak fraction of each sensor [-] (the EP_SOAK block):
        ``fault_soak_frac`` where given (every sensor), else each sensor's default
        (:func:`turbotrack.estimation.screening.soak_fractions`)."""
        return soak_fractions(
            self.sensor_names, self.engine.arch, self.screening["fault_soak_frac"]
        )

    #: whether a declared sensor fault holds a tuner (fewer tuners; the prior filter: False)
    degrades = True

    @property
    def fault_arm_s(self) -> float:
        """The screening's earliest arming [s]: as given, or (``fault_arm_s`` None, the
        default) the settling time of the filter's innovation
        (:func:`turbotrack.estimation.arming.arm_time_s`)."""
        return float(self.params[self.table[0, L.EP_SCAL] + L.EST_PARAMS.fault_arm_s])

    def degrade_table(self) -> np.ndarray:
        """Per sensor k, the tuner a declared fault of k holds at its value (-1: none): the one
        least observable without k, i.e. whose column removed leaves the steady sensitivity of
        the other sensors to the other tuners (``Sy = H - C A^-1 G`` of ``linear_model``) the
        largest smallest singular value. Only where the sensors left are fewer than the tuners
        (and a linear model is there)."""
        m, p = len(self.sensor_names), len(self.tuner_names)
        drop = np.full(m, -1.0)
        lm = getattr(self, "linear_model", None)
        if not self.degrades or lm is None or p < m or p < 2 or lm.H.shape != (m, p):
            return drop
        key = tuple(
            (a.dtype.str, a.shape, a.tobytes()) for a in map(np.asarray, (lm.A, lm.C, lm.G, lm.H))
        )
        hit = _DROP_TABLES.get(key)
        if hit is not None:
            return hit.copy()
        Sy = lm.H - lm.C @ np.linalg.solve(lm.A, lm.G)
        for k in range(m):
            rows = [r for r in range(m) if r != k]
            best = [
                np.linalg.svd(np.delete(Sy[rows], j, axis=1), compute_uv=False)[-1]
                for j in range(p)
            ]
            drop[k] = float(np.argmax(best))
        _bounded(_DROP_TABLES)[key] = drop.copy()
        return drop

    def thrust_std_rel(self) -> float:
        """A constant relative thrust std [-] of a constant-gain Kalman design (its augmented
        state's covariance ``core.P`` and thrust row ``core.Czbar``: sqrt(cz P cz'), the KTF);
        0: none (the CTF). A filter with its own covariance overrides it or reports
        ``fn_std`` from its compiled update (the prior filter)."""
        core = getattr(self, "core", None)
        Pc, cz = getattr(core, "P", None), getattr(core, "Czbar", None)
        if Pc is None or cz is None:
            return 0.0
        cz = np.atleast_2d(cz)[0]
        return float(np.sqrt(max(cz @ Pc @ cz, 0.0)))

    def adopt(self, params: np.ndarray, state: np.ndarray) -> None:
        """Move the parameters and state into these arrays (slices of a run's concatenated
        ones) and keep them there: a compiled loop that steps them steps this estimator."""
        params[:] = self.params
        state[:] = self.state
        self.params, self.state = params, state
        self._bind()

    def _bind(self) -> None:  # noqa: B027 - a hook, nothing by default
        """Rebind the views a subclass keeps of ``params`` and ``state`` (after _pack, adopt)."""

    def _block(self, col: int, n: int, of=None) -> np.ndarray:
        """A view of the block at EI column ``col`` (n values) of ``state`` (or ``of``)."""
        o = int(self.table[0, col])
        return (self.state if of is None else of)[o : o + n]

    def _scalar(self, name: str) -> float:
        return float(self.state[self.table[0, L.ES_SCAL] + getattr(L.EST_SCALARS, name)])

    def _set_scalar(self, name: str, v) -> None:
        self.state[self.table[0, L.ES_SCAL] + getattr(L.EST_SCALARS, name)] = v

    # the state a Python subclass reads and sets (views of ``state``)
    t = property(lambda s: s._scalar("t"), lambda s, v: s._set_scalar("t", v), doc="Time [s].")
    _thrust = property(lambda s: s._scalar("thrust"), lambda s, v: s._set_scalar("thrust", v))

    @property
    def _tuners(self) -> np.ndarray:
        return self._block(L.ES_TUN, len(self.tuner_names))

    @_tuners.setter
    def _tuners(self, v) -> None:
        self._block(L.ES_TUN, len(self.tuner_names))[:] = v

    @property
    def _innovation(self) -> np.ndarray:
        return self._block(L.ES_INN, len(self.sensor_names))

    @_innovation.setter
    def _innovation(self, v) -> None:
        self._block(L.ES_INN, len(self.sensor_names))[:] = v

    @property
    def _failed(self) -> np.ndarray:
        """The sensors ``_update`` must not use: declared failed (and, during an update, held
        out this sample by the screening)."""
        m = len(self.sensor_names)
        f = self._block(L.ES_FAIL, m) != 0.0
        if self._use_held:
            f |= self._block(L.ES_HELD, m) != 0.0
        return f

    def _tables(self):
        """(G, S): the estimator's engines and its tables, as :mod:`kernels` takes them."""
        G = self._G
        if self.models and (G is None or self.models[0].buffer.base is not G[3]):
            G = self._G = engine_tables(self.models)  # its models' state: views of G's
        return G, (self.table, self.sensor_table, self.params, self.state)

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
        info, yb, ym = self._work
        EVENTS, NEV = self._events
        NEV[0] = 0.0
        if self.compiled_kind:
            st = self._compiled_step(y, u, flight)
        else:
            st = self._python_step(y, u, flight)
        self.record_events(EVENTS, int(NEV[0]))
        if st == L.ERR_EST_NONFINITE:
            raise self.nonfinite_error()
        if st == L.ERR_EST_DIVERGED:
            raise self.diverged_error(int(info[L.INFO.detail]), float(info[L.INFO.extra]))
        return self._thrust

    def _compiled_step(self, y, u, flight) -> int:
        """The compiled step on the estimator's own tables (the compiled loop's, one row)."""
        info, yb, ym = self._work
        G, S = self._tables()
        key = tuple(float(v) for v in flight)
        if key != self._fct_key:
            self._fct[0, :3] = key[:3]
            self._fct[0, 3:] = fc_array(flight_condition(*key[:3]), *_demands(key))
            self._fct_key = key
        RD = self._redesign_req
        u = np.ascontiguousarray(u, dtype=np.float64)
        # one compiled copy for the KTF and the CTF, one for each other kind
        KF = L.KIND_FLAGS[self.compiled_kind]
        st = est_step(G, S, 0, y, u, self._fct, 0, info, yb, ym, *self._events, RD, *KF)
        if st == L.ERR_EST_MODEL:
            s = self.models[int(info[L.INFO.detail])]
            code = int(info[L.INFO.status])
            exc = s.surge_error(int(info[L.INFO.extra])) if code == SURGE else s.step_error(code)
            raise self.model_error(exc) from exc
        if RD[0, L.REDESIGN.asked] != 0.0:
            RD[0, L.REDESIGN.asked] = 0.0
            self.redesign(tuple(float(v) for v in u), key)
        return st

    def _python_step(self, y, u, flight) -> int:
        """A Python ``_update`` between the compiled screening and guard."""
        info = self._work[0]
        S = (self.table, self.sensor_table, self.params, self.state)
        if self.t > 0.0:  # as the compiled step: the transient allowances, the screening
            ym = np.ascontiguousarray(self.model_outputs, dtype=np.float64)
            screen_step(S, 0, y, ym, *self._events)
        self._use_held = self._scalar("any_held") != 0.0
        try:
            self._update(y, u, flight)
        except TransientError as exc:
            raise self.model_error(exc) from exc
        finally:
            self._use_held = False
        return guard(S, 0, info)

    def record_events(self, EVENTS, n: int, index=None) -> None:
        """Append the first n rows of a compiled screening's EVENTS (layout FAULT_EVENT; only
        those of estimator ``index`` when given) to :attr:`fault_events`."""
        V = L.FAULT_EVENT
        for row in EVENTS[: min(n, EVENTS.shape[0])]:
            if index is not None and int(row[V.estimator]) != index:
                continue
            self.fault_events.append(
                {
                    "time_s": round(float(row[V.time]), 6),
                    "sensor": self.sensor_names[int(row[V.sensor])],
                    "deviation": float(row[V.deviation]),
                    "kind": L.SCREENING_EVENTS[int(row[V.gross])],
                }
            )

    def redesign(self, u, flight) -> None:  # noqa: B027 - a hook, nothing by default
        """What the compiled update asks every ``relin_s`` (the EKF: a new gain at these inputs
        and flight condition); nothing by default."""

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

    @property
    def diverging_s(self) -> float:
        """How long [s] the worst innovation has been beyond ``diverge_limit`` (0: within)."""
        return self._scalar("diverge_s")

    @property
    def failed_sensors(self) -> np.ndarray:
        """Per sensor: True once it has been declared failed (read-only)."""
        v = self._block(L.ES_FAIL, len(self.sensor_names)) != 0.0
        v.setflags(write=False)
        return v

    def _update(self, y, u, flight):
        """One sample of a Python estimator; failed sensors (``self._failed``) must not drive
        the estimate. The packaged filters and a :class:`CompiledLawFilter` have a compiled
        update instead (``compiled_kind``)."""
        raise NotImplementedError(f"{type(self).__name__} has neither _update nor a compiled step")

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
    def thrust_std(self) -> float:
        """The standard deviation [N] of the thrust estimate where the method gives one (the
        prior filter: its covariance; the KTF, the EKF: their design covariance); NaN
        otherwise (the CTF)."""
        return self._scalar("fn_std")

    @property
    def innovation(self) -> np.ndarray:
        """Normalized innovation (KTF) or tracking error (CTF) of each sensor [-]."""
        v = self._innovation.copy()
        v.setflags(write=False)
        return v

    @property
    def model_outputs(self) -> np.ndarray:
        """The filter's model prediction of the sensors at the last sample [sensor units] (a
        compiled estimator's from its compiled tables; a Python one overrides this)."""
        if not self.compiled_kind:
            raise NotImplementedError(f"{type(self).__name__} must define model_outputs")
        G, S = self._tables()
        ym = np.zeros(len(self.sensor_names))
        kernel_model_outputs(G, S, 0, ym)
        return ym

    @property
    @abstractmethod
    def gains(self) -> dict:
        """The filter's gains (read-only arrays)."""


class CompiledLawFilter(TrackingFilter):
    """A tracker whose law is compiled (:mod:`turbotrack.estimation.laws`): one onboard model
    run at the health of the current tuners (its thrust the estimate), the tracking errors
    e = (y - y_m) / y_m, and the subclass's ``law(prm, st, e, tuners, dt)``, a plain function
    numba can compile, updating the tuners. It runs in the compiled loop (and the driver loop
    calls the same compiled step). A subclass sets ``law`` (a function: compiled once per class)
    and, in its constructor, calls :meth:`set_law_arrays` with its parameters and initial state
    (declared with :func:`turbotrack.layouts.declare`); ``settings`` declares its settings for
    scenario files (:mod:`turbotrack.estimation.schema`).
    """

    compiled_kind = L.KIND_LAW
    law = None  # the subclass's law function

    def set_law_arrays(self, params, state) -> None:
        """The law's parameters and initial state (float arrays), and the onboard model."""
        cls = type(self)
        if cls.__dict__.get("_law_cfunc") is None:
            cls._law_cfunc = compile_law(cls.__dict__.get("law") or cls.law)
        self.onboard = OnboardModel(
            self.engine, self.start, self.tuner_set, self.sensor_names, self.dt
        )
        cf = cls._law_cfunc
        params, state = np.asarray(params, float), np.asarray(state, float)
        self._pack(
            L.KIND_LAW,
            ints={
                L.EI_ENG_A: 0,
                L.EI_NHP: len(self.onboard.sim.hp),
                L.EI_NLP: params.size,
                L.EI_NLS: state.size,
                L.EI_LAW: cf.address,
            },
            params={L.EP_TM: self.onboard.tuners.matrix, L.EP_LAW: params},
            state={L.ES_LAW: state},
            models=[self.onboard.sim],
            slots=self.onboard.sensor_slots,
            law=cf,
        )

    @property
    def law_params(self) -> np.ndarray:
        """The law's parameters (a view)."""
        return self._block(L.EP_LAW, int(self.table[0, L.EI_NLP]), of=self.params)

    @property
    def law_state(self) -> np.ndarray:
        """The law's state (a view)."""
        return self._block(L.ES_LAW, int(self.table[0, L.EI_NLS]))

    @property
    def gains(self) -> dict:
        return {"law_params": self.law_params.copy()}
