"""Scenario files (TOML): what happens to the engine in a run, validated on load.

Layout (every field but ``duration_s`` optional; units in the key names)::

    name = "P1"
    description = "..."
    duration_s = 30.0            # (0, 3600]
    dt_s = 0.02                  # control and engine step, (0, 0.1]
    substeps = 1                 # engine Heun sub-steps per step, [1, 50]

    [control]
    mode = "speed"               # speed | thrust | fuel (open loop: the wf_kg_s / a8_m2 profiles)
    thrust_signal = "true"       # the thrust the thrust loop is given: "true" or an estimator's name
    law = "paper"                # paper (corrected-speed schedule) | realistic (capped by
                                 # physical N1 <= 100 % and T5 <= design T5)

    [profiles]                   # piecewise linear [[t_s, value], ...], times increasing; held
    pla_deg = [[0, 70], [10, 70]]    # outside; a single number is a constant
    alt_m = 0.0
    mach = 0.0
    dT_K = 0.0                   # constant ISA offset
    wf_kg_s = ...                # fuel mode only
    a8_m2 = ...                  # fuel mode only (default design A8)

    [inputs]                     # what the aircraft asks of the engine, piecewise linear like
    bleed_kg_s = [[0, 0.3], [20, 0.6]]   # [profiles]: customer bleed [kg/s] and power offtake
    offtake_kW = 60.0            # [kW]; the real engine and an informed/full onboard model follow
                                 # them (effect "demands"), a lean one keeps its nominal values

    [health]
    initial = { fan_eff = -0.001 }
    [[health.events]]            # cumulative; kind step | ramp
    name = "fan_eff"
    kind = "step"
    t_s = 5.0
    delta = -0.001
    duration_s = 0.0             # ramps only

    [sensors]
    names = ["N1", "N2", "P3", "T5"]   # or a suite, "paper" | "production" (benchmark.sensor_suites);
                                       # extra names are recorded too; the controller always reads
    noise = "none"               # none | gaussian | uniform   N1, N2, P3, T5
    amplitude = 0.0              # fraction of the value, [0, 0.5]
    seed = 0
    lag_s = 0.0
    quantum = {}                 # per-sensor quantization step in its unit, e.g. { T5 = 0.1 }
    bias = {}                    # the real engine's fixed sensor biases [fraction, |b| <= 0.05],
                                 # e.g. { N1 = 3e-4, P3 = -1e-3 }: reads value (1 + b); over the
                                 # definition's [sensor_bias] draw; no onboard model sees them
    [[sensors.faults]]           # bias | drift | stuck | dropout, from t_s (for duration_s)
    sensor = "T5"
    kind = "bias"
    t_s = 10.0
    value = 0.02                 # bias: fraction of the value; drift: fraction per second
    duration_s = 0.0             # 0: to the end

    [[estimators]]               # tracking filters run on the same engine, side by side
    kind = "KTF"                 # KTF | CTF | EKF | "package.module:ClassName" (a user's
                                 # TrackingFilter subclass: name, tuners, design_point and the
                                 # fault_* keys as below, every other key goes to its constructor)
    name = "KTF"                 # label, unique (default: the kind)
    mode = "indirect"            # KTF only: indirect | direct
    design = "continuous"        # KTF only: continuous (ZOH-discretized) | discrete
    q = 4e-6                     # KTF, EKF: Q = q I6 (default 0.002^2); CTF: error weight q_e (2e3)
    r = 4e-6                     # KTF, EKF: R = r I4 (default 0.002^2); CTF: tuner-rate weight (1)
    bounds = [-0.1, 0.1]         # CTF, EKF: tuner bounds (CTF default +-0.1, EKF +-0.2)
    state = "internal"           # CTF: its Kx term on the design model's state, or "model"
    relin_s = 1.0                # EKF: gain redesign interval [s]; 0 keeps the design gain
    sensors = "paper"            # what it measures: "paper" | "production" | a list of names, all
                                 # in [sensors] names (default: the paper's, the control signals)
    tuners = ["fan_eff", "hpc_eff", "lpt_eff", "hpt_eff"]   # or "optimal" (KTF, CTF; with
    prior_std = 0.02             # the prior std of every health parameter: study B5)
    design_point = "design"      # linearize at the engine design point, or "initial" (the run's)
    fault_limit = 0.005          # sensor-fault screening (estimation/screening.py): the smallest
                                 # threshold [-] (0: off) ...
    fault_sigma = 5.0            # ... a threshold of 5 innovation stds ...
    fault_persist_s = 0.06       # ... one sensor alone beyond it for 3 samples: declared failed
    fault_arm_s = 2.0            # armed at 2 s at the earliest, once every innovation has stayed
    fault_window_s = 0.5         # within fault_sigma * fault_limit for 0.5 s
    fault_readmit_s = 2.0        # a failed sensor that agrees again for 2 s is re-admitted (0: never)
    fault_lag_s = 2.0            # transient allowances: an unknown sensor lag up to 2 s ...
    fault_soak_s = 40.0          # ... and heat soak up to 40 s (estimation/screening.py), ...
    fault_soak_frac = 0.25       # ... 25 % of each reading's change (default per sensor: screening.SOAK_FRAC)
    diverge_persist_s = 1.0      # an innovation beyond 5 % this long stops the filter (0: at once)
    onboard_effects = "all"      # this estimator's onboard model: [onboard]'s definition with
                                 # these effects (default: [onboard] as it is)

    [real_engine]                # the real engine (the definition named by engine):
    effects = "all"              # its effects on: all | none | lean | a list of names
    scatter_seed = 7             # another serial than its [scatter] seed (needs [scatter] on)
    [real_engine.map_shape]      # its map-shape error (turbotrack.engine.map_shape), over the
    seed = 11                    # definition's [map_shape]: the serial, and the 1-sigma at the
    flow_std = 0.005             # maps' corners of the corrected-flow and efficiency deviations
    eff_std = 0.005              # (default the definition's [map_shape] amplitudes)
    [real_engine.soak_scatter]   # its thermal scatter (turbotrack.engine.effects.soak_tau_factors):
    seed = 11                    # the serial, each soaking element's soak_tau_s times
    tau_std = 0.2                # 1 + tau_std z (z normal, clipped to +- clip_sigma, default 3);
    clip_sigma = 3.0             # default: the definition's [scatter] soak_tau_std (effect soak_scatter)

    [onboard]                    # the estimators' onboard model (and the control's nominal
    engine = "reference"         # engine): default the real engine's definition ...
    effects = "lean"             # ... lean: no Reynolds, heat soak, bleed, actuator/sensor
                                 # dynamics, scatter (turbotrack.engine.effects.LEAN_OFF)

Any unknown key, wrong type or value out of range raises :class:`ScenarioError` naming the field
(e.g. ``profiles.pla_deg[2]``), before anything runs.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from ..atmosphere import ALT_RANGE, MACH_RANGE
from ..control.baseline import LAWS, control_signals
from ..engine.definition import PACKAGED_ENGINES, load_engine
from ..errors import EngineDefinitionError
from ..errors import ScenarioError, TurbotrackError
from ..estimation.base import estimator_class, estimator_names, registered_classes
from ..estimation.schema import Setting, arguments, owners, schema_of
from ..estimation.screening import AUTO, SCREENING, SCREENING_DEFAULTS
from ..health import HEALTH_LIMIT
from ..safe_io import loads_toml, read_text
from ..sensors import (
    BIAS_MAX,
    DEFAULT_SENSORS,
    FAULT_KINDS,
    NOISE_KINDS,
    QUANTUM_MAX,
    SensorError,
    SensorFault,
    resolve,
)
from ..benchmark.sensor_suites import resolve_sensors, sensor_suite
from .health_profiles import EVENT_KINDS, HealthEvent, HealthProfile
from ..engine.model import EngineModel
from dataclasses import replace
from ..engine.effects import EFFECTS, SELECTIONS, definition_soak_factors, soak_tau_factors
from ..engine.layout import NOMINAL
from ..engine.map_shape import check_amplitudes, definition_draw


MODES = ("speed", "thrust", "fuel")
THRUST_SIGNALS = ("true",)
#: the keys every estimator takes (its own settings: its class's ``settings`` schema)
_COMMON_KEYS = {
    "kind",
    "name",
    "tuners",
    "design_point",
    *SCREENING,
    "diverge_persist_s",
    "prior_std",
    "onboard_effects",
    "sensors",
}
_COMMON = {
    **SCREENING,
    "diverge_persist_s": Setting("float", 0.0, 10.0, "s", default=1.0),
}


@dataclass(frozen=True)
class EstimatorConfig:
    """One tracking filter of a scenario (see the module docstring for the fields)."""

    kind: str
    name: str
    mode: str = "indirect"
    design: str = "continuous"
    q: float | None = None
    r: float | None = None
    bounds: tuple = (-0.1, 0.1)
    tuners: tuple = ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff")
    design_point: str = "design"
    fault_limit: float = SCREENING_DEFAULTS["fault_limit"]
    fault_persist_s: float = SCREENING_DEFAULTS["fault_persist_s"]
    fault_sigma: float = SCREENING_DEFAULTS["fault_sigma"]
    fault_arm_s: float | None = SCREENING_DEFAULTS["fault_arm_s"]
    fault_window_s: float = SCREENING_DEFAULTS["fault_window_s"]
    fault_readmit_s: float = SCREENING_DEFAULTS["fault_readmit_s"]
    fault_lag_s: float = SCREENING_DEFAULTS["fault_lag_s"]
    fault_soak_s: float = SCREENING_DEFAULTS["fault_soak_s"]
    fault_soak_frac: float = SCREENING_DEFAULTS["fault_soak_frac"]
    diverge_persist_s: float = 1.0
    prior_std: float = 0.02
    onboard_effects: object = None  # this estimator's onboard model's effects (None: [onboard])
    state: str = "internal"  # CTF: what its Kx term acts on (CTFCore)
    relin_s: float = 1.0  # EKF: gain redesign interval [s] (0: the gain of its design point)
    options: tuple = ()  # a plug-in's own settings: ((key, value), ...), passed through
    sensors: tuple | None = None  # its sensor names (None: the paper's, the control signals)

    def settings(self) -> dict:
        """Keyword arguments of the estimator's constructor: the common ones, then those of its
        class's settings schema (kept in this record's fields), then a plug-in's own options."""
        kw = {
            "tuners": self.tuners,
            "name": self.name,
            **{k: getattr(self, k) for k in SCREENING},
            "diverge_persist_s": self.diverge_persist_s,
        }
        schema = schema_of(estimator_class(self.kind))
        kw.update(
            arguments(schema, {k: getattr(self, s.field) for k, s in schema.items() if s.field})
        )
        kw.update(_thaw(self.options))
        if self.sensors is not None:
            kw["sensors"] = self.sensors
        return kw


_PLUGIN = re.compile(r"[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*:[A-Za-z_][\w]*")


def is_plugin(kind: str) -> bool:
    """A user's estimator named by import path, ``"package.module:ClassName"``."""
    return bool(_PLUGIN.fullmatch(kind))


def _freeze(v):
    if isinstance(v, dict):
        return ("__dict__", tuple((k, _freeze(x)) for k, x in v.items()))
    if isinstance(v, list):
        return ("__list__", tuple(_freeze(x) for x in v))
    return v


def _thaw_value(v):
    if isinstance(v, tuple) and len(v) == 2 and v[0] == "__dict__":
        return {k: _thaw_value(x) for k, x in v[1]}
    if isinstance(v, tuple) and len(v) == 2 and v[0] == "__list__":
        return [_thaw_value(x) for x in v[1]]
    return v


def _thaw(options) -> dict:
    return {k: _thaw_value(v) for k, v in options}


def _estimators(est, health_names) -> tuple:
    if not isinstance(est, list) or not all(isinstance(e, dict) for e in est):
        raise ScenarioError("estimators must be an array of tables ([[estimators]])")
    out, names = [], set()
    for i, e in enumerate(est):
        out.append(_estimator(e, f"estimators[{i}]", health_names, names))
    return tuple(out)


def _estimator(e, where, health_names, names) -> EstimatorConfig:
    """One [[estimators]] table: the kind (registered, or a class by import path), the common
    keys, then the settings its class declares (checked from the schema); a plug-in that
    declares none gets its other keys passed through to its constructor."""
    cls = _kind_class(e, where)
    kind = e["kind"]
    schema = schema_of(cls)
    plugin = is_plugin(kind)
    if not plugin or schema:
        _unknown_setting(e, schema, where, kind)
    default = kind.rsplit(":", 1)[1] if plugin else kind
    name = _string(e.get("name", default), f"{where}.name")
    if name in names or name == "true":
        raise ScenarioError(f"{where}.name = {name!r} is not unique")
    names.add(name)
    kw = {"kind": kind, "name": name, **_common(e, where, health_names, cls)}
    own = {}
    for k, st in schema.items():
        v = st.check(e[k], f"{where}.{k}", ScenarioError) if k in e else st.default
        if st.field:
            if v is not None:
                kw[st.field] = v
        elif k in e:
            own[k] = v
    rest = own if schema or not plugin else {k: v for k, v in e.items() if k not in _COMMON_KEYS}
    kw["options"] = tuple((k, _freeze(v)) for k, v in rest.items())
    return EstimatorConfig(**kw)


def _kind_class(e, where):
    """The estimator class of the table's kind (a plug-in's imported now: a clear error if it
    cannot be)."""
    known = ", ".join(estimator_names())
    if "kind" not in e:
        raise ScenarioError(
            f"{where}.kind is missing (one of {known}, "
            "or a class by import path, 'package.module:ClassName')"
        )
    kind = e["kind"]
    if not isinstance(kind, str) or not (is_plugin(kind) or kind in estimator_names()):
        raise ScenarioError(
            f"{where}.kind = {kind!r} is not one of {known} nor a class by import path "
            "('package.module:ClassName')"
        )
    try:
        return estimator_class(kind)
    except TurbotrackError as exc:
        raise ScenarioError(f"{where}.kind: {exc}") from None


def _unknown_setting(e, schema, where, kind):
    """A key that is neither common nor this kind's: whose setting it is, or unknown."""
    for k in e:
        if k in _COMMON_KEYS or k in schema:
            continue
        who = [o for o in owners(k, registered_classes()) if o != kind]
        if who:
            art = "an" if who[0][0] in "AEFHILMNORSX" else "a"
            raise ScenarioError(
                f"{where}.{k} is {art} {' and '.join(who)} setting, not a {kind} one"
            )
        allowed = sorted(_COMMON_KEYS | set(schema))
        raise ScenarioError(f"unknown key {where}.{k} (allowed: {', '.join(allowed)})")


def _common(e, where, health_names, cls) -> dict:
    """The keys every estimator takes: tuners (or 'optimal' with prior_std), design point,
    screening and divergence times, onboard effects."""
    kw = {}
    if e.get("tuners") == "optimal":
        if not getattr(cls, "takes_optimal_tuners", False):
            raise ScenarioError(f"{where}.tuners = 'optimal' is for the KTF and the CTF")
        kw["tuners"] = ("optimal",)
        kw["prior_std"] = _number(
            e.get("prior_std", 0.02), f"{where}.prior_std", 0.0, 0.2, lo_open=True
        )
    elif "prior_std" in e:
        raise ScenarioError(f"{where}.prior_std needs tuners = 'optimal'")
    elif "tuners" in e:
        t = e["tuners"]
        if not isinstance(t, list) or not t:
            raise ScenarioError(
                f"{where}.tuners must be 'optimal' or a non-empty list of health names"
            )
        for j, n in enumerate(t):
            _string(n, f"{where}.tuners[{j}]", health_names)
        kw["tuners"] = tuple(t)
    kw["design_point"] = _string(
        e.get("design_point", "design"), f"{where}.design_point", ("design", "initial")
    )
    for k, st in _COMMON.items():
        v = e.get(k, st.default)  # None: derived by the estimator (screening.AUTO)
        kw[k] = None if v is None and k in AUTO else st.check(v, f"{where}.{k}", ScenarioError)
    if "onboard_effects" in e:
        kw["onboard_effects"] = _effects(e["onboard_effects"], f"{where}.onboard_effects")
    if "sensors" in e:
        v = e["sensors"]
        if not (isinstance(v, str) or (isinstance(v, list) and v)):
            raise ScenarioError(
                f"{where}.sensors must be a suite (paper, production) or a non-empty list of names"
            )
        kw["sensors"] = v if isinstance(v, str) else tuple(v)
    return kw


_SAFE_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,99}")
_TOP = {
    "name",
    "description",
    "engine",
    "duration_s",
    "dt_s",
    "substeps",
    "control",
    "profiles",
    "health",
    "sensors",
    "estimators",
    "real_engine",
    "onboard",
    "inputs",
}
_REAL = {"effects", "scatter_seed", "map_shape", "soak_scatter"}
_MAP_SHAPE = {"seed", "flow_std", "eff_std"}
_SOAK_SCATTER = {"seed", "tau_std", "clip_sigma"}
_ONBOARD = {"engine", "effects"}
_CONTROL = {"mode", "thrust_signal", "law"}
_PROFILES = {
    "pla_deg": (20.0, 115.0),
    "alt_m": ALT_RANGE,
    "mach": MACH_RANGE,
    "dT_K": (-80.0, 80.0),
    "wf_kg_s": (1e-4, 20.0),
    "a8_m2": (1e-3, 10.0),
}
#: [inputs]: the runtime demands (the customer bleed compressor's flow, the offtake shaft's power)
_INPUTS = {"bleed_kg_s": (0.0, 1000.0), "offtake_kW": (0.0, 1e5)}
_HEALTH = {"initial", "events"}
_EVENT = {"name", "kind", "t_s", "delta", "duration_s"}
_SENSORS = {"names", "noise", "amplitude", "seed", "lag_s", "quantum", "faults", "bias"}
_FAULT = {"sensor", "kind", "t_s", "value", "duration_s"}


@dataclass(frozen=True)
class Profile:
    """A piecewise linear signal: breakpoint times [s] and values; held outside."""

    t: tuple
    v: tuple

    def __call__(self, t: float) -> float:
        if len(self.t) == 1:
            return self.v[0]
        return float(np.interp(t, self.t, self.v))

    @classmethod
    def constant(cls, v: float) -> "Profile":
        return cls((0.0,), (float(v),))


@dataclass(frozen=True)
class SensorConfig:
    names: tuple = DEFAULT_SENSORS
    noise: str = "none"
    amplitude: float = 0.0
    seed: int = 0
    lag_s: float = 0.0
    quantum: dict = field(default_factory=dict)
    faults: tuple = ()  # SensorFault
    bias: dict = field(default_factory=dict)  # sensor -> the real engine's fixed bias [-]


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module for the file format)."""

    name: str
    duration_s: float
    dt_s: float = 0.02
    substeps: int = 1
    description: str = ""
    mode: str = "speed"
    thrust_signal: str = "true"
    law: str = "paper"
    pla: Profile = Profile.constant(70.0)
    alt: Profile = Profile.constant(0.0)
    mach: Profile = Profile.constant(0.0)
    dT_K: float = 0.0
    wf: Profile | None = None
    a8: Profile | None = None
    health: HealthProfile = HealthProfile()
    sensors: SensorConfig = SensorConfig()
    estimators: tuple = ()
    source: str = ""
    engine: str | None = None  # packaged engine name or definition path (None: reference)
    real_effects: object = "all"  # the real engine's effects on ("all", "none", "lean", names)
    scatter_seed: int | None = None  # overrides the definition's [scatter] seed
    # the real engine's map-shape error over the definition's: {seed, flow_std, eff_std} or None
    map_shape: dict | None = None
    # the real engine's thermal scatter: {seed, tau_std, clip_sigma} or None (the definition's)
    soak_scatter: dict | None = None
    onboard_engine: str | None = None  # the onboard models' definition (None: the engine's)
    onboard_effects: object = "lean"
    bleed: Profile | None = None  # [inputs] customer bleed demand [kg/s] (None: nominal)
    offtake: Profile | None = None  # [inputs] power offtake demand [kW] (None: nominal)

    def demands(self, t: float) -> tuple:
        """The runtime demands at t [s]: (customer bleed [kg/s], power offtake [W]), -1 where
        the scenario gives none (the definitions' nominal values)."""
        b = NOMINAL if self.bleed is None else float(self.bleed(t))
        o = NOMINAL if self.offtake is None else 1e3 * float(self.offtake(t))
        return b, o

    def real_engine(self):
        """The real engine: an :class:`~turbotrack.engine.model.EngineModel` of ``engine`` with
        ``real_effects`` and the run's map-shape error (:meth:`real_map_shape`)."""

        m = EngineModel(self.engine, effects=self.real_effects)
        shape = self.real_map_shape(m.arch)
        if shape is not None:
            m.set_map_shape(*shape)
        return m

    def real_map_shape(self, arch):
        """(seed, flow_std, eff_std) of the real engine's map-shape error in a run: the
        scenario's ``[real_engine.map_shape]``, else the definition's ``[map_shape]`` where that
        effect is on (``arch``: the real engine's architecture), else None."""
        if self.map_shape is not None:
            return tuple(self.map_shape[k] for k in ("seed", "flow_std", "eff_std"))
        return definition_draw(arch)

    def real_soak_factors(self, arch):
        """{element: factor of its soak_tau_s} of the real engine's thermal scatter in a run: the
        scenario's ``[real_engine.soak_scatter]``, else the definition's serial
        (``[scatter]``, its seed or ``scatter_seed``) where effect ``soak_scatter`` is on, else
        None (``arch``: the real engine's architecture)."""
        if self.soak_scatter is not None:
            t = self.soak_scatter
            return soak_tau_factors(arch, t["seed"], t["tau_std"], t["clip_sigma"])
        return definition_soak_factors(arch, self.scatter_seed)

    def onboard_model(self, real=None):
        """The estimators' onboard model (the real engine itself when the two definitions and
        their effects are the same)."""

        same = self.onboard_engine is None or self.onboard_engine == self.engine
        m = EngineModel(self.engine if same else self.onboard_engine, effects=self.onboard_effects)
        if (
            real is not None
            and m.definition.sha256 == real.definition.sha256
            and m.map_shape == real.map_shape
        ):
            return real
        return m

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.dt_s))

    def with_changes(self, **kw) -> "Scenario":
        """A copy with some fields replaced (re-validated through :func:`parse_scenario` is not
        done: use for programmatic variants such as a different seed or step)."""

        return replace(self, **kw)


# ---------------------------------------------------------------------- validation helpers
def _unknown(table: dict, allowed: set, where: str):
    extra = sorted(set(table) - allowed)
    if extra:
        loc = f"{where}." if where else ""
        raise ScenarioError(f"unknown key {loc}{extra[0]} (allowed: {', '.join(sorted(allowed))})")


def _table(d, key, where):
    v = d.get(key, {})
    if not isinstance(v, dict):
        raise ScenarioError(f"{where} must be a table, got {type(v).__name__}")
    return v


def _number(v, where, lo=-math.inf, hi=math.inf, lo_open=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ScenarioError(f"{where} must be a number, got {v!r}")
    try:
        v = float(v)
    except OverflowError:  # an integer beyond any float
        raise ScenarioError(f"{where} is outside the allowed range [{lo:g}, {hi:g}]") from None
    if not math.isfinite(v) or v > hi or v < lo or (lo_open and v == lo):
        lb = "(" if lo_open else "["
        raise ScenarioError(f"{where} = {v!r} is outside the allowed range {lb}{lo:g}, {hi:g}]")
    return v


def _string(v, where, choices=None):
    if not isinstance(v, str):
        raise ScenarioError(f"{where} must be a string, got {v!r}")
    if choices is not None and v not in choices:
        raise ScenarioError(f"{where} = {v!r} is not one of {', '.join(choices)}")
    return v


def _profile(v, where, lo, hi, duration):
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return Profile.constant(_number(v, where, lo, hi))
    if not isinstance(v, list) or not v:
        raise ScenarioError(f"{where} must be a number or a non-empty list of [t_s, value] pairs")
    ts, vs = [], []
    for i, pair in enumerate(v):
        w = f"{where}[{i}]"
        if not isinstance(pair, list) or len(pair) != 2:
            raise ScenarioError(f"{w} must be a [t_s, value] pair, got {pair!r}")
        t = _number(pair[0], f"{w} time", 0.0, duration)
        if ts and t < ts[-1]:
            raise ScenarioError(
                f"{w} time {t:g} s is before the previous breakpoint "
                f"{ts[-1]:g} s (times must not decrease)"
            )
        ts.append(t)
        vs.append(_number(pair[1], f"{w} value", lo, hi))
    return Profile(tuple(ts), tuple(vs))


# ---------------------------------------------------------------------- parsing
def parse_scenario(d: dict, source: str = "<table>") -> Scenario:
    """A :class:`Scenario` from a parsed TOML table; raises :class:`ScenarioError`."""
    if not isinstance(d, dict):
        raise ScenarioError("a scenario must be a table")
    _unknown(d, _TOP, "")
    if "duration_s" not in d:
        raise ScenarioError("duration_s is required")
    duration, dt, sub = _timing(d)
    name = _scenario_name(d, source)
    desc = _string(d.get("description", ""), "description")
    eng = _engines(d, source)
    arch = eng.pop("arch")
    mode, signal, law = _control(d)
    p = _profiles(d, mode, duration)
    inputs = _inputs(d, arch, duration)
    hprof = _health(d, arch.health_names, duration)
    scfg = _sensors(d, arch, duration)
    est = _estimator_sensors(_estimators(d.get("estimators", []), arch.health_names), scfg, arch)
    _check_thrust_signal(signal, mode, est)
    return Scenario(
        name=name,
        duration_s=duration,
        dt_s=dt,
        substeps=sub,
        description=desc,
        mode=mode,
        thrust_signal=signal,
        law=law,
        pla=p.get("pla_deg", Profile.constant(70.0)),
        alt=p.get("alt_m", Profile.constant(0.0)),
        mach=p.get("mach", Profile.constant(0.0)),
        dT_K=p["dT_K"].v[0] if "dT_K" in p else 0.0,
        wf=p.get("wf_kg_s"),
        a8=p.get("a8_m2"),
        health=hprof,
        sensors=scfg,
        estimators=tuple(est),
        source=source,
        bleed=inputs.get("bleed_kg_s"),
        offtake=inputs.get("offtake_kW"),
        **eng,
    )


def parse_engine_tables(d: dict, arch, duration_s: float, source: str = "<table>") -> dict:
    """What of the scenario table ``d`` describes its one engine, parsed and checked as
    :func:`parse_scenario` does: ``name`` (from ``source`` where the table has none), ``source``,
    ``health`` ([health]), ``sensors`` ([sensors]) and ``map_shape`` ([real_engine.map_shape]),
    the fields of :meth:`Scenario.with_changes`. ``arch`` is the real engine's architecture
    (what :func:`parse_scenario` loads from the table's engine and ``real_engine.effects``) and
    ``duration_s`` the scenario's duration. A benchmark that runs one scenario on many engines
    parses it in full once and each engine's tables with this (without reloading the engine
    definitions): ``sc.with_changes(**parse_engine_tables(d, arch, sc.duration_s, src))``
    equals ``parse_scenario(d, src)`` where only these tables differ. Raises
    :class:`ScenarioError`."""
    if not isinstance(d, dict):
        raise ScenarioError("a scenario must be a table")
    real = _table(d, "real_engine", "real_engine")
    _unknown(real, _REAL, "real_engine")
    return {
        "name": _scenario_name(d, source),
        "source": source,
        "health": _health(d, arch.health_names, duration_s),
        "sensors": _sensors(d, arch, duration_s),
        "map_shape": _map_shape(_table(real, "map_shape", "real_engine.map_shape"), arch),
        "soak_scatter": _soak_scatter(
            _table(real, "soak_scatter", "real_engine.soak_scatter"), arch
        ),
    }


def _estimator_sensors(est, scfg, arch) -> tuple:
    """The estimators' sensor suites resolved on the engine; each name must be a sensor of the
    scenario (``[sensors] names`` or a control signal)."""
    have = {}
    for n in tuple(control_signals(arch)) + scfg.names:
        have[resolve(n, arch)[0]] = n  # the scenario's spelling of each sensor (T25 / Tt25)
    out = []
    for i, e in enumerate(est):
        if e.sensors is None:
            out.append(e)
            continue
        try:
            names = resolve_sensors(arch, e.sensors)
        except SensorError as exc:
            raise ScenarioError(f"estimators[{i}].sensors: {exc}") from None
        for n in names:
            if resolve(n, arch)[0] not in have:
                raise ScenarioError(
                    f"estimators[{i}].sensors: {n!r} is not a sensor of this scenario "
                    '(add it to [sensors] names, or use names = "production")'
                )
        out.append(replace(e, sensors=tuple(have[resolve(n, arch)[0]] for n in names)))
    return tuple(out)


def _timing(d) -> tuple:
    """duration_s, dt_s, substeps."""
    duration = _number(d["duration_s"], "duration_s", 0.0, 3600.0, lo_open=True)
    dt = _number(d.get("dt_s", 0.02), "dt_s", 0.0, 0.1, lo_open=True)
    if duration < dt:
        raise ScenarioError(f"duration_s = {duration:g} is shorter than dt_s = {dt:g}")
    if duration / dt > MAX_SAMPLES:
        raise ScenarioError(
            f"duration_s / dt_s = {duration / dt:.3g} samples is above the limit "
            f"{MAX_SAMPLES} (the results are held in memory): raise dt_s or "
            "shorten the run"
        )
    sub = d.get("substeps", 1)
    if isinstance(sub, bool) or not isinstance(sub, int) or not 1 <= sub <= 50:
        raise ScenarioError(f"substeps must be an integer in [1, 50], got {sub!r}")
    return duration, dt, sub


def _scenario_name(d, source) -> str:
    if "name" in d:
        name = _string(d["name"], "name")
    else:  # from the file name, made safe for output file names
        name = re.sub(r"[^A-Za-z0-9_.-]", "_", Path(source).stem).lstrip(".")[:100] or "scenario"
    if not _SAFE_NAME.fullmatch(name):
        raise ScenarioError(
            f"name = {name!r}: a scenario name names its output files: 1-100 "
            "letters, digits, '_', '-' or '.', not starting with '.'"
        )
    return name


def _engines(d, source) -> dict:
    """The real engine (definition path, effects, scatter seed) and the onboard model's, with
    the real engine's architecture (``arch``)."""
    engine = None
    if "engine" in d:
        engine = _engine_path(_string(d["engine"], "engine"), source)
    real = _table(d, "real_engine", "real_engine")
    _unknown(real, _REAL, "real_engine")
    real_fx = _effects(real.get("effects", "all"), "real_engine.effects")
    serial = real.get("scatter_seed")
    if serial is not None and (
        isinstance(serial, bool) or not isinstance(serial, int) or not 0 <= serial < 2**63
    ):
        raise ScenarioError(
            f"real_engine.scatter_seed must be an integer in [0, 2^63), got {serial!r}"
        )
    onb = _table(d, "onboard", "onboard")
    _unknown(onb, _ONBOARD, "onboard")
    onboard_fx = _effects(onb.get("effects", "lean"), "onboard.effects")
    onboard = None
    if "engine" in onb:
        onboard = _engine_path(_string(onb["engine"], "onboard.engine"), source)
    try:
        arch = load_engine(engine, effects=real_fx).arch
    except EngineDefinitionError as exc:
        raise ScenarioError(f"engine: {exc}") from None
    if serial is not None and "scatter" not in arch.effects:
        raise ScenarioError(
            "real_engine.scatter_seed: the real engine has no [scatter] on (its definition "
            "configures none, or real_engine.effects leaves it out)"
        )
    shape = _map_shape(_table(real, "map_shape", "real_engine.map_shape"), arch)
    soak = _soak_scatter(_table(real, "soak_scatter", "real_engine.soak_scatter"), arch)
    try:
        onboard_arch = load_engine(onboard or engine, effects=onboard_fx).arch
    except EngineDefinitionError as exc:
        raise ScenarioError(f"onboard.engine: {exc}") from None
    if onboard_arch.health_names != arch.health_names:
        raise ScenarioError(
            f"onboard.engine: its health modifiers ({', '.join(onboard_arch.health_names)}) "
            f"are not the real engine's ({', '.join(arch.health_names)})"
        )
    return {
        "engine": engine,
        "real_effects": real_fx,
        "scatter_seed": serial,
        "map_shape": shape,
        "soak_scatter": soak,
        "onboard_engine": onboard,
        "onboard_effects": onboard_fx,
        "arch": arch,
    }


def _map_shape(t, arch) -> dict | None:
    """[real_engine.map_shape]: {seed, flow_std, eff_std} (the amplitudes default to the
    definition's [map_shape]), or None where the table is not given."""
    if not t:
        return None
    _unknown(t, _MAP_SHAPE, "real_engine.map_shape")
    if "seed" not in t:
        raise ScenarioError("real_engine.map_shape.seed (the engine's serial) is missing")
    own = arch.effect_tables.get("map_shape", {})
    vals = {}
    for k in ("flow_std", "eff_std"):
        if k not in t and k not in own:
            raise ScenarioError(
                f"real_engine.map_shape.{k} is missing (the definition has no [map_shape] "
                "to take it from)"
            )
        vals[k] = t.get(k, own.get(k))
    seed, fs, es = check_amplitudes(
        t["seed"], vals["flow_std"], vals["eff_std"], "real_engine.map_shape", ScenarioError
    )
    return {"seed": seed, "flow_std": fs, "eff_std": es}


def _soak_scatter(t, arch) -> dict | None:
    """[real_engine.soak_scatter]: {seed, tau_std, clip_sigma} (clip_sigma default 3), checked
    (:func:`~turbotrack.engine.effects.soak_tau_factors`), or None where the table is not
    given."""
    if not t:
        return None
    _unknown(t, _SOAK_SCATTER, "real_engine.soak_scatter")
    for k in ("seed", "tau_std"):
        if k not in t:
            raise ScenarioError(f"real_engine.soak_scatter.{k} is missing")
    if "heat_soak" not in arch.effects:
        raise ScenarioError(
            "real_engine.soak_scatter: the real engine has no heat soak on (its definition "
            "configures none, or real_engine.effects leaves it out)"
        )
    out = {"seed": t["seed"], "tau_std": t["tau_std"], "clip_sigma": t.get("clip_sigma", 3.0)}
    try:
        soak_tau_factors(arch, **out, where="real_engine.soak_scatter")
    except EngineDefinitionError as exc:
        raise ScenarioError(str(exc)) from None
    out["seed"] = int(out["seed"])
    out["tau_std"], out["clip_sigma"] = float(out["tau_std"]), float(out["clip_sigma"])
    return out


def _control(d) -> tuple:
    """control.mode, control.thrust_signal, control.law."""
    ctl = _table(d, "control", "control")
    _unknown(ctl, _CONTROL, "control")
    mode = _string(ctl.get("mode", "speed"), "control.mode", MODES)
    signal = _string(ctl.get("thrust_signal", "true"), "control.thrust_signal")
    law = _string(ctl.get("law", "paper"), "control.law", LAWS)
    if mode == "fuel" and "law" in ctl:
        raise ScenarioError(
            "control.law is a setting of the speed and thrust modes; mode 'fuel' has no control law"
        )

    return mode, signal, law


def _profiles(d, mode, duration) -> dict:
    prof = _table(d, "profiles", "profiles")
    _unknown(prof, set(_PROFILES), "profiles")
    p = {
        k: _profile(prof[k], f"profiles.{k}", *_PROFILES[k], duration)
        for k in _PROFILES
        if k in prof
    }
    if "dT_K" in p and len(p["dT_K"].t) > 1:
        raise ScenarioError("profiles.dT_K must be a constant number")
    if mode == "fuel":
        if "wf_kg_s" not in p:
            raise ScenarioError("profiles.wf_kg_s is required with control.mode = 'fuel'")
    else:
        for k in ("wf_kg_s", "a8_m2"):
            if k in p:
                raise ScenarioError(f"profiles.{k} is only allowed with control.mode = 'fuel'")

    return p


def _inputs(d, arch, duration) -> dict:
    """[inputs]: the runtime demand profiles, each one the real engine must read (effect
    ``demands``: a compressor with customer bleed, a shaft with offtake)."""
    t = _table(d, "inputs", "inputs")
    _unknown(t, set(_INPUTS), "inputs")
    out = {k: _profile(t[k], f"inputs.{k}", *_INPUTS[k], duration) for k in _INPUTS if k in t}
    comp, shaft = arch.demand_targets
    for k, target, what in (
        (
            "bleed_kg_s",
            comp,
            "a compressor with customer bleed (bleed_kg_s or bleed_frac, effect 'bleed')",
        ),
        ("offtake_kW", shaft, "a shaft with power offtake (offtake_kW, effect 'offtake')"),
    ):
        if k in out and target is None:
            raise ScenarioError(
                f"inputs.{k}: the real engine {arch.name!r} reads no such demand: it needs "
                f"{what} and effect 'demands' on (real_engine.effects)"
            )
    return out


def _health(d, HEALTH_NAMES, duration) -> HealthProfile:
    ht = _table(d, "health", "health")
    _unknown(ht, _HEALTH, "health")
    initial = _table(ht, "initial", "health.initial")
    for k, v in initial.items():
        if k not in HEALTH_NAMES:
            raise ScenarioError(
                f"health.initial.{k}: unknown health parameter (allowed: {', '.join(HEALTH_NAMES)})"
            )
        _number(v, f"health.initial.{k}", -HEALTH_LIMIT, HEALTH_LIMIT)
    events = ht.get("events", [])
    if not isinstance(events, list):
        raise ScenarioError("health.events must be an array of tables ([[health.events]])")
    evs = [_event(e, i, HEALTH_NAMES, duration) for i, e in enumerate(events)]
    hprof = HealthProfile({k: float(v) for k, v in initial.items()}, tuple(evs), HEALTH_NAMES)
    # the cumulative health must stay in range over the run
    total = dict(hprof.initial)
    for e in evs:
        total[e.name] = total.get(e.name, 0.0) + e.delta
        if abs(total[e.name]) > HEALTH_LIMIT:
            raise ScenarioError(
                f"health: cumulative {e.name} reaches {total[e.name]:g}, outside "
                f"[{-HEALTH_LIMIT}, {HEALTH_LIMIT}]"
            )

    return hprof


def _event(e, i, HEALTH_NAMES, duration) -> HealthEvent:
    w = f"health.events[{i}]"
    if not isinstance(e, dict):
        raise ScenarioError(f"{w} must be a table")
    _unknown(e, _EVENT, w)
    for req in ("name", "t_s", "delta"):
        if req not in e:
            raise ScenarioError(f"{w}.{req} is required")
    nm = _string(e["name"], f"{w}.name", HEALTH_NAMES)
    kind = _string(e.get("kind", "step"), f"{w}.kind", EVENT_KINDS)
    t = _number(e["t_s"], f"{w}.t_s", 0.0, duration)
    delta = _number(e["delta"], f"{w}.delta", -HEALTH_LIMIT, HEALTH_LIMIT)
    dur = _number(e.get("duration_s", 0.0), f"{w}.duration_s", 0.0, 3600.0)
    if kind == "ramp" and dur <= 0:
        raise ScenarioError(f"{w}.duration_s must be > 0 for a ramp")
    if kind == "step" and dur != 0:
        raise ScenarioError(f"{w}.duration_s is only meaningful for a ramp")
    return HealthEvent(nm, kind, t, delta, dur)


def _sensors(d, arch, duration) -> SensorConfig:
    st = _table(d, "sensors", "sensors")
    _unknown(st, _SENSORS, "sensors")
    ctrl_sensors = list(dict.fromkeys(control_signals(arch)))
    names = st.get("names", ctrl_sensors)
    if isinstance(names, str):
        try:
            names = list(sensor_suite(arch, names))
        except SensorError as exc:
            raise ScenarioError(f"sensors.names: {exc}") from None
    if not isinstance(names, list) or not names:
        raise ScenarioError(
            "sensors.names must be a suite (paper, production) or a non-empty list of sensor names"
        )
    slots = {}
    for i, n in enumerate(names):
        try:
            slot = resolve(n, arch)[0]
        except SensorError as exc:
            raise ScenarioError(f"sensors.names[{i}]: {exc}") from None
        if slot in slots:  # the aliases of one sensor (T5, T46, Tt5) are one sensor
            same = (
                "given twice"
                if names[slots[slot]] == n
                else f"the same sensor as {names[slots[slot]]!r}"
            )
            raise ScenarioError(f"sensors.names[{i}] = {n!r} is {same}: give each sensor once")
        slots[slot] = i
    noise = _string(st.get("noise", "none"), "sensors.noise", NOISE_KINDS)
    amp = _number(st.get("amplitude", 0.0), "sensors.amplitude", 0.0, 0.5)
    seed = st.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"sensors.seed must be a non-negative integer, got {seed!r}")
    lag = _number(st.get("lag_s", 0.0), "sensors.lag_s", 0.0, 10.0)
    quantum = _table(st, "quantum", "sensors.quantum")
    for k, v in quantum.items():
        if k not in names and k not in ctrl_sensors:
            raise ScenarioError(f"sensors.quantum.{k}: not a sensor of this scenario")
        _number(v, f"sensors.quantum.{k}", 0.0, QUANTUM_MAX)
    faults = st.get("faults", [])
    if not isinstance(faults, list) or not all(isinstance(f, dict) for f in faults):
        raise ScenarioError("sensors.faults must be an array of tables ([[sensors.faults]])")
    fl = [_fault(f, i, names, ctrl_sensors, duration) for i, f in enumerate(faults)]
    bias = _table(st, "bias", "sensors.bias")
    for k, v in bias.items():
        if k not in names and k not in ctrl_sensors:
            raise ScenarioError(f"sensors.bias.{k}: not a sensor of this scenario")
        _number(v, f"sensors.bias.{k}", -BIAS_MAX, BIAS_MAX)
    scfg = SensorConfig(
        tuple(names),
        noise,
        amp,
        seed,
        lag,
        {k: float(v) for k, v in quantum.items()},
        tuple(fl),
        {k: float(v) for k, v in bias.items()},
    )

    return scfg


def _fault(f, i, names, ctrl_sensors, duration) -> SensorFault:
    where = f"sensors.faults[{i}]"
    _unknown(f, _FAULT, where)
    for key in ("sensor", "kind", "t_s"):
        if key not in f:
            raise ScenarioError(f"{where}.{key} is missing")
    sname = _string(f["sensor"], f"{where}.sensor")
    if sname not in names and sname not in ctrl_sensors:
        raise ScenarioError(f"{where}.sensor = {sname!r}: not a sensor of this scenario")
    kind = _string(f["kind"], f"{where}.kind", FAULT_KINDS)
    t_s = _number(f["t_s"], f"{where}.t_s", 0.0, duration)
    value = _number(f.get("value", 0.0), f"{where}.value", -1.0, 1.0)
    dur = _number(f.get("duration_s", 0.0), f"{where}.duration_s", 0.0, duration)
    return SensorFault(sname, kind, t_s, value, dur)


def _check_thrust_signal(signal, mode, est) -> None:
    if signal != "true" and signal not in {e.name for e in est}:
        raise ScenarioError(
            f"control.thrust_signal = {signal!r}: use 'true' or the name of one of "
            f"the scenario's estimators ({', '.join(e.name for e in est) or 'none'})"
        )
    if signal != "true" and mode != "thrust":
        raise ScenarioError(
            "control.thrust_signal names an estimator: that needs control.mode = 'thrust'"
        )


def _engine_path(engine: str, source: str) -> str:
    """A packaged engine's name, or a definition path relative to the scenario file."""
    if (
        engine not in PACKAGED_ENGINES
        and not Path(engine).is_absolute()
        and source
        and Path(source).parent != Path("")
    ):
        return str(Path(source).parent / engine)
    return engine


def _effects(v, where):
    """An effects selection: "all", "none", a fidelity level ("lean", "informed", "full") or a
    list of effect names."""

    if isinstance(v, str) and v in SELECTIONS:
        return v
    if isinstance(v, list) and all(isinstance(x, str) for x in v):
        bad = [x for x in v if x not in EFFECTS]
        if bad:
            raise ScenarioError(
                f"{where}: unknown effect {bad[0]!r} (effects: {', '.join(EFFECTS)})"
            )
        return tuple(v)
    raise ScenarioError(
        f"{where} = {v!r}: give one of {', '.join(SELECTIONS)} or a list of effect names"
    )


MAX_FILE_BYTES = 1_000_000  # a scenario file larger than this is refused
MAX_SAMPLES = 1_000_000  # duration_s / dt_s (the results are held in memory)


def load_scenario(path) -> Scenario:
    """Load and validate a scenario file; ``path`` a file path or the name of a packaged scenario
    (``'P1'``, ``'P2'``, ``'P5'``). Raises :class:`ScenarioError`."""
    text, source = _read(path)
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(
            f"{source}: {len(text)} characters: a scenario file is at most "
            f"{MAX_FILE_BYTES} (is this a scenario?)"
        )
    try:
        d = loads_toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    except ValueError as exc:  # nested too deeply, an integer over 4300 digits
        raise ScenarioError(f"{source}: not a scenario: {exc}") from None
    try:
        return parse_scenario(d, source)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None


def packaged_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    root = resources.files("turbotrack") / "scenarios"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def _read(path):
    p = Path(str(path))
    if p.exists() and not p.is_dir():  # a FIFO or a device too: read_text refuses it
        try:
            return read_text(p, limit=4 * MAX_FILE_BYTES), str(p)
        except UnicodeDecodeError as exc:
            raise ScenarioError(
                f"{p}: not a UTF-8 text file (byte {exc.start}: {exc.reason})"
            ) from None
        except OSError as exc:
            raise ScenarioError(f"{p}: cannot read the scenario file: {exc.strerror}") from None
    name = str(path)
    if name.endswith(".toml"):
        name = name[:-5]
    res = resources.files("turbotrack") / "scenarios" / f"{name}.toml"
    if "/" not in name and res.is_file():
        return res.read_text(encoding="utf-8"), f"{name}.toml (packaged)"
    raise ScenarioError(
        f"scenario file {path!s} not found (packaged scenarios: {', '.join(packaged_scenarios())})"
    )


def retarget(sc: Scenario, engine) -> Scenario:
    """The scenario ``sc`` run on another ``engine`` (an :class:`EngineModel`; its ``engine``
    field is not changed: the caller passes the engine to :func:`run_scenario`).

    Health events and initial values on modifiers the engine does not have are moved, in order of
    first appearance, to the engine's efficiency modifiers it has not used yet (``fan_eff`` ->
    ``comp_eff``, ``lpt_eff`` -> ``turb_eff`` on the turbojet); the rest are dropped. Sensors that
    the engine does not have are replaced by its control signals; estimator tuners it does not have
    by its default (every efficiency, at most as many as sensors)."""
    names = tuple(engine.health_names)
    sensors = _retarget_sensors(sc.sensors, engine)
    effs = tuple(n for n in names if n.endswith("_eff"))[: len(sensors.names)]
    ests = tuple(
        e
        if all(t in names for t in e.tuners) or e.tuners == ("optimal",)
        else dataclasses.replace(e, tuners=effs)
        for e in sc.estimators
    )
    # an estimator's own sensors that the engine does not measure: the paper's (its default)
    ests = tuple(
        e
        if e.sensors is None or all(n in sensors.names for n in e.sensors)
        else dataclasses.replace(e, sensors=None)
        for e in ests
    )
    health = _retarget_health(sc.health, names)
    return dataclasses.replace(sc, health=health, sensors=sensors, estimators=ests)


def _retarget_health(h: HealthProfile, names: tuple) -> HealthProfile:
    """The health profile on the modifiers ``names`` (see :func:`retarget`)."""
    seen = list(h.initial) + [e.name for e in h.events]
    used = [n for n in seen if n in names]
    free = [n for n in names if n.endswith("_eff") and n not in used]
    mapping = {}
    for n in seen:
        if n not in names and n not in mapping:
            mapping[n] = free.pop(0) if free else None

    def move(n):
        return n if n in names else mapping.get(n)

    initial = {move(k): v for k, v in h.initial.items() if move(k)}
    events = tuple(dataclasses.replace(e, name=move(e.name)) for e in h.events if move(e.name))
    return HealthProfile(initial, events, names)


def _retarget_sensors(cfg: SensorConfig, engine) -> SensorConfig:
    """The sensors the engine has, completed by its control signals where some are missing."""
    sens = []
    for n in cfg.names:
        try:
            resolve(n, engine.arch)
            sens.append(n)
        except SensorError:
            pass
    if len(sens) < len(cfg.names):
        sens += [n for n in dict.fromkeys(control_signals(engine)) if n not in sens]
    return dataclasses.replace(
        cfg,
        names=tuple(sens),
        faults=tuple(f for f in cfg.faults if f.sensor in sens),
        quantum={k: v for k, v in cfg.quantum.items() if k in sens},
        bias={k: v for k, v in cfg.bias.items() if k in sens},
    )


__all__ = [
    "Scenario",
    "ScenarioError",
    "Profile",
    "SensorConfig",
    "load_scenario",
    "parse_scenario",
    "parse_engine_tables",
    "packaged_scenarios",
    "MODES",
    "retarget",
]
