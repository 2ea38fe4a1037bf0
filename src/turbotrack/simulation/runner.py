"""The closed-loop runner: scenario -> engine + sensors + controller -> :class:`Results`.

At every sample t_k = k dt (dt the scenario's, 0.02 s by default): the sensors read the engine,
the controller computes Wf, A8, Wfab from the measurements (plus air data and, in thrust mode, the
thrust signal), the row is recorded, and the engine is advanced to t_k+1 under those inputs and the
flight condition and health of t_k. The run starts from a trim of the engine (with the health of
t = 0) at the scenario's initial flight condition and PLA, so a constant scenario stays put.

A failed matching solve (or a non-finite sensor) stops the run with :class:`SimulationError`,
whose ``results`` keep everything up to that point and record the error.
"""

from __future__ import annotations

import copy
import logging
import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np

from ..engine.layout import FC_BLEED, FC_OFFTAKE, FC_TT
from ..engine.effects import scatter_deltas, sensor_biases
from ..engine.model import EngineModel
from .actuators import ActuatorDynamics
from .compiled import LOOPS, CompiledRun, why_python
from ..engine.transient import TransientEngine, TransientError
from ..errors import EngineDefinitionError, Interrupted, MatchingError, TurbotrackError
from ..errors import SimulationError
from ..health import health_dict
from ..sensors import Sensor, SensorError, SensorSet, nominal_dynamics
from ..control.baseline import SpeedController, ThrustController
from ..control.schedules import pla_to_n1c, theta2
from ..atmosphere import flight_condition
from .progress import ProgressBar
from .warnlog import WarningLog
from ..warmup import compile_timer
from .results import Results
from .row import ROW_CTL, ROW_HEAD, ROW_SOLVER, RowLayout, truth_signals  # noqa: F401 - truth_signals re-exported
from .scenario import Scenario, ScenarioError, load_scenario
from ..estimation import make_estimator
from ..estimation import optimal_tuners
from ..estimation.base import TrackingFilter
from ..control.baseline import control_signals
from ..engine.definition import load_engine
from ..control.schedules import ab_fraction
from ..control.baseline import N1_MAX
import signal
import sys
from .files import FolderLock, prepare_folder
from .files import atomic_path
from .run_metrics import format_thrust_errors

_log = logging.getLogger(__name__)


def _build_estimators(engine, sc, p0):
    """The scenario's estimators on the onboard model ``engine`` (or, for an estimator with its
    own ``onboard_effects``, that definition's model with those effects): designed at its design
    point (or the run's initial point), their onboard models started from the healthy model at the
    run's initial inputs."""
    if not sc.estimators:
        return []
    groups = {}
    for cfg in sc.estimators:
        m = engine if cfg.onboard_effects is None else _model(engine, cfg.onboard_effects)
        groups.setdefault(id(m), (m, []))[1].append(cfg)
    built = {}
    for m, cfgs in groups.values():
        for cfg, est in zip(cfgs, _build_on(m, cfgs, sc, p0)):
            built[cfg.name] = est
    return [built[cfg.name] for cfg in sc.estimators]


def _model(onboard, effects):
    """The model of ``onboard``'s definition with ``effects`` (``onboard`` itself when that is
    the same engine)."""
    d = onboard.definition.with_effects(effects)
    return onboard if d.sha256 == onboard.definition.sha256 else _cached(d)


def _cached(d):
    """The sized model of definition ``d``, kept for the next runs (the 8 most recent)."""
    if d.sha256 not in _ONBOARD:
        if len(_ONBOARD) >= 8:
            _ONBOARD.pop(next(iter(_ONBOARD)))
        _ONBOARD[d.sha256] = EngineModel(d)
    return _ONBOARD[d.sha256]


def _build_on(engine, cfgs, sc, p0):

    own = p0.arch is None or p0.arch.x_names == engine.arch.x_names
    dem = any(v >= 0.0 for v in _point_demands(p0, raw=True))
    if any(abs(v) > 0 for v in p0.health.values()) or not own or dem:
        # the onboard model (healthy) at the real engine's initial inputs
        acts = {
            n: v
            for n, v in zip(engine.arch.actuator_names, p0.u)
            if n != engine.arch.variables[engine.fuel_slot].name
        }
        start = engine.trim(
            p0.alt_m,
            p0.mach,
            p0.dT_K,
            wf=p0.output("Wf"),
            inputs=acts,
            guess=p0 if own else None,
            **_point_demands(p0),
        )
    else:
        start = p0
    ests = []
    for cfg in cfgs:
        point = engine.design_point if cfg.design_point == "design" else start
        kw = cfg.settings()
        if cfg.tuners == ("optimal",):
            kw["tuners"] = optimal_tuners(engine, point, cfg.prior_std)
        ests.append(make_estimator(cfg.kind, engine, point, start=start, dt=sc.dt_s, **kw))
    return ests


def _point_demands(p, raw=False):
    """The demands a point was trimmed at: trim arguments, or (``raw``) the fc entries."""
    b, o = float(p.fc[FC_BLEED]), float(p.fc[FC_OFFTAKE])
    if raw:
        return b, o
    return {"bleed_kg_s": b if b >= 0.0 else None, "offtake_kW": o / 1e3 if o >= 0.0 else None}


def _check_objects(objs, sc, engine):

    names = {e.name for e in sc.estimators}
    for i, e in enumerate(objs):
        if not isinstance(e, TrackingFilter):
            raise ScenarioError(
                f"estimators[{i}] passed to run_scenario is a "
                f"{type(e).__name__}, not a TrackingFilter"
            )
        if e.engine is not engine:
            raise ScenarioError(
                f"estimator {e.name!r} was built on another EngineModel than the "
                "run's (pass the same engine to both)"
            )
        if abs(e.dt - sc.dt_s) > 1e-12:
            raise ScenarioError(
                f"estimator {e.name!r} has dt = {e.dt} s; the scenario's dt_s is {sc.dt_s} s"
            )
        if e.name in names or e.name == "true":
            raise ScenarioError(f"estimator name {e.name!r} is already used in the scenario")
        names.add(e.name)


def _sensor_set(cfg, engine) -> SensorSet:
    """The sensors of the real engine ``engine``: the scenario's, with the lags of the engine's
    ``[sensor_dynamics]`` where that effect is on."""

    ctrl = list(dict.fromkeys(control_signals(engine)))
    names = list(cfg.names) + [n for n in ctrl if n not in cfg.names]
    faults = getattr(cfg, "faults", ())
    dyn = {}
    if "sensor_dynamics" in engine.arch.effects:
        dyn = engine.arch.effect_tables["sensor_dynamics"]
        if cfg.lag_s > 0.0 and any(n in dyn for n in names):
            raise ScenarioError(
                f"sensors.lag_s = {cfg.lag_s:g}: the real engine's [sensor_dynamics] already "
                f"lags {', '.join(n for n in names if n in dyn)} (set lag_s = 0, or switch "
                "the effect off with real_engine.effects)"
            )
    # the real engine's fixed sensor biases: the definition's draw, the scenario's over it
    bias = sensor_biases(engine.arch, names) | {
        k: v for k, v in getattr(cfg, "bias", {}).items() if k in names
    }
    sens = []
    for n in names:
        # the engine's own sensor dynamics (the onboard models predict with the same)
        kw = {"lag_s": cfg.lag_s, "bias": bias.get(n, 0.0)} | nominal_dynamics(engine, n)
        sens.append(
            Sensor(
                n,
                noise=cfg.noise,
                amplitude=cfg.amplitude,
                quantum=cfg.quantum.get(n, 0.0),
                arch=engine.arch,
                faults=tuple(f for f in faults if f.sensor == n),
                **kw,
            )
        )
    return SensorSet(sens, seed=cfg.seed, arch=engine.arch)


_ONBOARD = {}  # sha256 -> EngineModel: the onboard models of recent runs (sized once)


def _onboard(sc, real):
    """The estimators' onboard model for the real engine ``real`` (the same object where the
    scenario's onboard definition and effects give the same engine)."""
    if sc.onboard_engine is None or sc.onboard_engine == sc.engine:
        return _model(real, sc.onboard_effects)

    return _cached(load_engine(sc.onboard_engine, effects=sc.onboard_effects))


def _initial_point(engine, sc: Scenario, ctrl, hp):
    dem = _trim_demands(sc)
    pla0, alt0, m0 = sc.pla(0.0), sc.alt(0.0), sc.mach(0.0)
    h = health_dict(hp, engine.health_names)
    if sc.mode == "fuel":
        a8 = sc.a8(0.0) if sc.a8 is not None else None
        return engine.trim(alt0, m0, sc.dT_K, wf=sc.wf(0.0), a8=a8, health=h, **dem)
    th = theta2(flight_condition(alt0, m0, sc.dT_K).Tt_K)

    ab = ab_fraction(pla0)
    a8 = ctrl.a8_demand(pla0, ab)
    if sc.mode == "thrust" and ab == 0.0:
        fn = ctrl.demand(pla0, alt0, m0)
        return engine.trim(alt0, m0, sc.dT_K, fn=fn, a8=a8, health=h, **dem)
    n1 = pla_to_n1c(pla0) * th
    if getattr(ctrl, "law", "paper") == "realistic":
        n1 = min(n1, N1_MAX)  # the physical fan speed cap of the realistic law
    p = engine.trim(alt0, m0, sc.dT_K, n1=n1, a8=a8, health=h, **dem)
    p = _respect_limits(engine, ctrl, p, alt0, m0, sc.dT_K, a8, h, dem)
    for _ in range(3 if ab > 0 and ctrl.has_ab else 0):
        wfab = ab * ctrl.r_ab * p.output(ctrl.sig_p3)
        p = engine.trim(alt0, m0, sc.dT_K, n1=n1, a8=a8, wfab=wfab, health=h, guess=p, **dem)
    return p


def _respect_limits(engine, ctrl, p, alt, mach, dT, a8, h, dem):
    """The steady point the speed control settles on: the scheduled-speed trim ``p``, or, where
    that exceeds the N2 or T5 limit, the trim on the limit that needs the least fuel."""
    if ctrl is None:
        return p
    cands = [p]
    if p.output(ctrl.sig_n2) > ctrl.n2_max:
        if len(engine.arch.shafts) > 1:
            cands.append(
                engine.trim(
                    alt, mach, dT, n2=ctrl.n2_max / ctrl.N2d, a8=a8, health=h, guess=p, **dem
                )
            )
        else:
            cands.append(
                engine.trim(
                    alt, mach, dT, n1=ctrl.n2_max / ctrl.N2d, a8=a8, health=h, guess=p, **dem
                )
            )
    if p.output(ctrl.sig_t5) > ctrl.t5_max and ctrl.sig_t5 == "T5":
        cands.append(engine.trim(alt, mach, dT, t5=ctrl.t5_max, a8=a8, health=h, guess=p, **dem))
    return min(cands, key=lambda q: q.output("Wf"))


def _trim_demands(sc) -> dict:
    """The trim's demand arguments at t = 0 (None: nominal)."""
    b, o = sc.demands(0.0)
    return {"bleed_kg_s": b if b >= 0.0 else None, "offtake_kW": o / 1e3 if o >= 0.0 else None}


def run_scenario(
    scenario,
    engine: EngineModel | None = None,
    *,
    progress: bool = False,
    controller=None,
    estimators=(),
    onboard: EngineModel | None = None,
    loop: str | None = None,
) -> Results:
    """Run a scenario (a :class:`Scenario` or a path / packaged name) and return its results.

    ``engine``: the real engine (default the scenario's ``engine`` with its
    ``real_engine.effects``); ``onboard``: the estimators' onboard model and the control's nominal
    engine (default the scenario's ``[onboard]``: the real engine's definition, lean; the real
    engine itself where that is the same engine).

    ``estimators``: estimator objects (:class:`~turbotrack.estimation.TrackingFilter`
    subclasses, built on the onboard model with the scenario's ``dt_s``) run next to the
    scenario's own; their names must differ from those.

    Raises :class:`ScenarioError` for an invalid scenario (before anything runs) and
    :class:`SimulationError` (with ``.results``) when the run stops early.

    ``loop``: "auto" (default; the environment variable ``TURBOTRACK_LOOP`` overrides it) runs
    the compiled loop where every part of the run has a compiled step
    (:mod:`turbotrack.simulation.compiled`), else the Python loop; "compiled" requires the
    compiled loop (a :class:`ScenarioError` says why it cannot); "python" the Python loop. The
    results' ``meta["loop"]`` says which ran.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    loop = loop or os.environ.get("TURBOTRACK_LOOP", "auto")
    if loop not in LOOPS:
        raise ScenarioError(f"loop = {loop!r} is not one of {', '.join(LOOPS)}")
    log = WarningLog()
    try:
        with log:
            res = _run(sc, engine, progress, controller, list(estimators), onboard, loop)
    except SimulationError as exc:
        if exc.results is not None:
            exc.results.meta["warnings"] = log.to_list()
        raise
    res.meta["warnings"] = log.to_list()
    return res


def _python_reason(loop, sc, controller, estimators, extra, engine):
    """None where the run takes the compiled loop, else why it takes the Python loop."""
    if loop == "python":
        return "loop = 'python'"
    reason = why_python(sc, controller, estimators, extra, engine)
    if reason is not None and loop == "compiled":
        raise ScenarioError(f"scenario {sc.name}: loop = 'compiled' is not possible: {reason}")
    return reason


class _Run:
    """The parts of one run (built by :func:`_build_run`): the real engine ``sim`` and its
    sensors, actuators and control, the estimators (``extra``: those passed in as objects), the
    results and their row layout."""

    def __init__(self, **parts):
        self.__dict__.update(parts)


def _engines(sc, engine, estimators, onboard):
    """The real engine and the onboard model of the run (defaults: see :func:`run_scenario`)."""
    if engine is None:
        engine = (
            estimators[0].engine
            if estimators and sc.engine is None
            else EngineModel(sc.engine, effects=sc.real_effects)
        )
    if onboard is None:
        onboard = estimators[0].engine if estimators else _onboard(sc, engine)
    # the real engine's map-shape error (the scenario's, else its definition's): like its
    # scatter a property of the serial, given to a copy of the real engine (the onboard model,
    # which may be the same object, and an engine passed in stay as they are)
    shape = sc.real_map_shape(engine.arch)
    if shape is not None and shape != engine.map_shape:
        engine = engine.with_map_shape(*shape)
    # its thermal scatter (effect soak_scatter) likewise; an onboard model with that effect on
    # (the ``full`` fidelity, an oracle) is given the same soak time constants
    soak = sc.real_soak_factors(engine.arch)
    if soak is not None and soak != engine.soak_factors:
        engine = engine.with_soak_factors(soak)
    if soak is not None and "soak_scatter" in onboard.arch.effects and soak != onboard.soak_factors:
        onboard = onboard.with_soak_factors(soak)
    if tuple(sc.health.names) != tuple(engine.health_names):
        raise ScenarioError(
            f"scenario {sc.name}: its health modifiers ({', '.join(sc.health.names)}) "
            f"are not those of engine {engine.name!r} "
            f"({', '.join(engine.health_names)}); name the engine in the scenario"
        )
    return engine, onboard


def _setup_failed(sc, sensors, engine, what, exc):
    """The SimulationError of a run that could not start (no rows)."""
    res = Results(RowLayout(sensors, engine).signals, 0, sc.name)
    res.error = {"type": type(exc).__name__, "message": f"{what} failed: {exc}", "time_s": 0.0}
    return SimulationError(f"scenario {sc.name}: {what} failed: {exc}", res, exc)


def _actuators(engine, p0, dt):
    """The real engine's actuator dynamics (effect ``actuators``), at rest at p0; else None."""
    if "actuators" not in engine.arch.effects:
        return None
    acts = engine.arch.actuator_names
    d = engine.design_point
    act_dyn = ActuatorDynamics(
        engine.arch.effect_tables["actuators"],
        float(d.output("Wf")),
        float(d.output("A8")) if "A8" in acts else None,
        dt,
    )
    act_dyn.reset(float(p0.output("Wf")), float(p0.output("A8")) if "A8" in acts else None)
    return act_dyn


_PLAIN = {}  # id -> (a frozen dataclass, held, its _plain dict): the shared linear models


def _plain(obj):
    """:func:`dataclasses.asdict`'s conversion of ``obj`` (dataclasses to dicts, containers
    rebuilt, other values deep-copied) except that NumPy arrays are not copied but read-only
    views: an estimator's options may hold the shared linear model it is designed from (the
    benchmark's per-worker one), whose conversion cost about 6 ms a run (profiled) for a
    record nobody writes to; a frozen dataclass's conversion is kept (the object held) and
    given again as a new top-level dict of the same read-only values."""
    if isinstance(obj, np.ndarray):
        view = obj.view()
        view.flags.writeable = False
        return view
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        frozen = obj.__dataclass_params__.frozen
        hit = _PLAIN.get(id(obj)) if frozen else None
        if hit is not None and hit[0] is obj:  # the object is held: its id is not reused
            return dict(hit[1])
        out = {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        if frozen:
            if len(_PLAIN) >= 64:
                _PLAIN.clear()
            _PLAIN[id(obj)] = (obj, out)
            out = dict(out)
        return out
    if isinstance(obj, tuple) and hasattr(obj, "_fields"):
        return type(obj)(*[_plain(v) for v in obj])
    if isinstance(obj, (list, tuple)):
        return type(obj)(_plain(v) for v in obj)
    if isinstance(obj, dict):
        return type(obj)((_plain(k), _plain(v)) for k, v in obj.items())
    return copy.deepcopy(obj)


def _meta(sc, engine, onboard, scatter, extra, sensors) -> dict:
    return {
        "mode": sc.mode,
        "dt_s": sc.dt_s,
        "substeps": sc.substeps,
        "duration_s": sc.duration_s,
        "seed": sc.sensors.seed,
        "noise": sc.sensors.noise,
        "amplitude": sc.sensors.amplitude,
        "source": sc.source,
        "estimators": [_plain(e) for e in sc.estimators]
        + [
            {
                "kind": type(e).__module__ + ":" + type(e).__qualname__,
                "name": e.name,
                "object": True,
            }
            for e in extra
        ],
        "thrust_signal": sc.thrust_signal,
        "real_engine": {
            "name": engine.name,
            "sha256": engine.definition.sha256,
            "effects": sorted(engine.arch.effects),
            "scatter": dict(zip(engine.health_names, map(float, scatter))),
            "map_shape": dict(zip(("seed", "flow_std", "eff_std"), engine.map_shape or ())) or None,
            "soak_factors": engine.soak_factors,
            "sensor_bias": {s.name: float(s.bias) for s in sensors.sensors if s.bias != 0.0},
        },
        "onboard_model": {
            "name": onboard.name,
            "sha256": onboard.definition.sha256,
            "effects": sorted(onboard.arch.effects),
            "soak_factors": onboard.soak_factors,
            "is_real_engine": onboard is engine,
        },
    }


def _build_run(sc, engine, controller, extra, onboard) -> _Run:
    """Everything a run needs, from the initial trim to the empty results."""
    engine, onboard = _engines(sc, engine, extra, onboard)
    dt = sc.dt_s
    if controller is None and sc.mode != "fuel":
        cls = ThrustController if sc.mode == "thrust" else SpeedController
        controller = cls(onboard, dt, law=sc.law)  # the FADEC knows the nominal engine
    sensors = _sensor_set(sc.sensors, engine)
    scatter = scatter_deltas(engine.arch, sc.scatter_seed)
    try:
        p0 = _initial_point(engine, sc, controller, sc.health.value(0.0) + scatter)
    except MatchingError as exc:
        raise _setup_failed(sc, sensors, engine, "initial trim", exc) from exc
    sim = TransientEngine(engine, p0, dt=dt, substeps=sc.substeps)
    if controller is not None:
        controller.reset(p0.output("Wf"))
    _check_objects(extra, sc, onboard)
    try:
        estimators = _build_estimators(onboard, sc, p0) + extra
    except MatchingError as exc:
        raise _setup_failed(sc, sensors, engine, "estimator set-up", exc) from exc
    row = RowLayout(sensors, engine, estimators)
    res = Results(
        row.signals,
        sc.n_steps + 1,
        sc.name,
        meta=_meta(sc, engine, onboard, scatter, extra, sensors),
    )
    return _Run(
        sc=sc,
        engine=engine,
        sim=sim,
        p0=p0,
        controller=controller,
        sensors=sensors,
        scatter=scatter,
        act_dyn=_actuators(engine, p0, dt),
        estimators=estimators,
        extra=extra,
        row=row,
        res=res,
    )


def _run(sc, engine, progress, controller, estimators, onboard=None, loop="auto"):
    r = _build_run(sc, engine, controller, list(estimators), onboard)
    res = r.res
    _log.debug(
        f"scenario {sc.name}: initial point trimmed, filters built; running {sc.n_steps} steps"
    )
    bar = ProgressBar(sc.n_steps, f"{sc.name}", enabled=progress)
    jit = compile_timer().start()  # numba's compile time: not part of the real-time factor
    wall0 = time.perf_counter()
    err, t, compiled = None, 0.0, None
    reason = _python_reason(loop, sc, r.controller, r.estimators, r.extra, r.engine)
    if reason is None:
        try:
            compiled = CompiledRun(r)
        except (TurbotrackError, ValueError) as exc:  # a thrust-demand trim, say: in Python
            if loop == "compiled":
                jit.stop()
                raise
            reason = f"packing the compiled loop failed: {exc}"
        except KeyboardInterrupt:
            err = Interrupted("interrupted at t = 0.00 s (before the first sample)")
            reason = "interrupted while packing the compiled loop"
    res.meta["loop"] = "compiled" if compiled is not None else "python"
    if reason is not None:
        res.meta["loop_python_reason"] = reason
    if compiled is not None:
        err, t = compiled.run(bar)
    elif err is None:
        err, t = _python_loop(r, bar)
    bar.close()
    wall = time.perf_counter() - wall0
    jit.stop()
    res.meta["sensor_faults_declared"] = {e.name: list(e.fault_events) for e in r.estimators}
    res.meta["wall_s"] = wall
    res.meta["compile_s"] = jit.seconds
    dt = sc.dt_s
    run_wall = wall - jit.seconds
    res.meta["realtime_factor"] = (
        (res.n - 1) * dt / run_wall if run_wall > 0 and res.n > 1 else None
    )
    if err is not None:
        if isinstance(err, TransientError):
            res.error = err.to_dict()
        else:
            res.error = {"type": type(err).__name__, "message": str(err), "time_s": t}
        raise SimulationError(f"scenario {sc.name} stopped: {err}", res, err) from err
    return res


def _record(r, k, t, pla, alt, mach, cmd, hp, fn_signal, meas, solver):
    """Row k of the Python driver loop (the layout of :class:`RowLayout`)."""
    row = np.full(r.row.width, np.nan)
    L, acts = r.row, r.engine.arch.actuator_names
    row[L.block("head", ROW_HEAD.width)] = (t, pla, alt, mach)
    row[L.block("act", len(acts))] = [cmd[n] for n in acts]
    row[L.block("hp", len(hp))] = hp
    row[L.block("truth", L.truth.size)] = r.sim.out[L.truth]
    last = r.controller.last if r.controller is not None else {}
    row[L.block("ctl", ROW_CTL.width)] = (
        last.get("N1c_demand", math.nan),
        last.get("N1c", math.nan),
        last.get("Fn_demand", math.nan),
        fn_signal if r.sc.mode == "thrust" else math.nan,
    )
    row[L.block("meas", len(meas))] = meas
    row[L.block("solver", ROW_SOLVER.width)] = solver
    for i, est in enumerate(r.estimators):
        m, p = len(est.sensor_names), len(est.tuner_names)
        row[L.estimator(i, "thrust")] = est.thrust
        row[L.estimator(i, "tuners", p)] = est.tuners
        row[L.estimator(i, "innovation", m)] = est.innovation
        row[L.estimator(i, "model", m)] = np.asarray(est.model_outputs, dtype=float)
        row[L.estimator(i, "failed", m)] = est.failed_sensors
        row[L.estimator(i, "fn_std")] = est.thrust_std
    active = last.get("active", "") if r.controller is not None else "open loop"
    r.res.append_values(row, active)


def _commands(r, t, pla, meas, fn_signal):
    """The control's commands of sample t: {'Wf', 'A8', 'Wfab'} (the open loop's profiles)."""
    sim, sc = r.sim, r.sc
    if r.controller is not None:
        air = {"alt_m": sim.flight[0], "mach": sim.flight[1], "T2": float(sim.fc[FC_TT])}
        wf, a8, wfab = r.controller.step(pla, meas, air, fn_signal)
    else:
        acts = r.engine.arch.actuator_names
        a8_design = float(r.p0.output("A8")) if "A8" in acts else None
        wf = sc.wf(t)
        a8 = sc.a8(t) if sc.a8 is not None else a8_design
        wfab = 0.0
    return {"Wf": wf, "A8": a8, "Wfab": wfab}


def _advance(r, alt, mach, dem, hp, cmd):
    """The real engine over the next step under the commands (through its actuators)."""
    sim = r.sim
    sim.set_flight_condition(alt, mach, r.sc.dT_K)
    sim.set_demands(*dem)
    if hp is not None and not np.array_equal(hp, sim.hp):
        sim.set_health(hp)
    wf, a8 = cmd["Wf"], cmd["A8"]
    if r.act_dyn is not None:  # the real actuators follow the commands
        wf, a8 = r.act_dyn.step(wf, a8)
    sim.set_inputs(wf, a8, cmd["Wfab"])
    sim.advance()


def _python_loop(r, bar):
    """The Python driver loop (Python plug-ins, debugging): the same compiled steps of the
    sensors, control, actuators and engines as the compiled loop, one sample at a time.
    Returns (error or None, t reached)."""
    sc, sim, sensors = r.sc, r.sim, r.sensors
    dt, n = sc.dt_s, sc.n_steps
    names = sensors.names
    est_idx = [[names.index(nm) for nm in e.sensor_names] for e in r.estimators]
    source = {e.name: e for e in r.estimators}.get(sc.thrust_signal)
    health_until = -math.inf  # the health is constant until this time (steady_until)
    u_prev, flight_prev = tuple(float(v) for v in r.p0.u), sim.flight + sim.demands
    solver = (0, 0)
    t = 0.0
    try:
        for k in range(n + 1):
            t = k * dt
            pla, alt, mach = sc.pla(t), sc.alt(t), sc.mach(t)
            hp = None
            if t >= health_until:
                hp = sc.health.value(t) + r.scatter
                hp_row = hp
                health_until = sc.health.steady_until(t)
            try:
                meas_l = sensors.measure(sim.out, dt, t).tolist()
            except SensorError as exc:
                return exc, t
            fn_true = float(sim.out[r.row.truth[0]])
            if k > 0:
                try:
                    for est, ix in zip(r.estimators, est_idx):
                        est.step([meas_l[i] for i in ix], u_prev, flight_prev)
                except TurbotrackError as exc:
                    return exc, t
            fn_signal = source.thrust if source is not None else fn_true
            cmd = _commands(r, t, pla, dict(zip(names, meas_l)), fn_signal)
            _record(r, k, t, pla, alt, mach, cmd, hp_row, fn_signal, meas_l, solver)
            if k == n:
                break
            try:
                _advance(r, alt, mach, sc.demands(t), hp, cmd)
            except (TransientError, TurbotrackError) as exc:
                return exc, t
            # the onboard models are driven by the actuator positions (a FADEC measures
            # its metering valve and nozzle actuator), not by the commands
            u_prev, flight_prev = tuple(float(v) for v in sim.u), sim.flight + sim.demands
            solver = (sim.last_iterations, sim.last_evaluations)
            bar.update(k + 1)
    except KeyboardInterrupt:
        return Interrupted(f"interrupted at t = {t:.2f} s"), t
    return None, t


class _deferred_interrupts:
    """A context in which SIGINT and SIGTERM are recorded (the list it yields) instead of acted
    on; outside the main thread it changes nothing."""

    def __enter__(self):

        self.got, self.old = [], {}
        try:
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.old[sig] = signal.signal(sig, lambda signum, frame: self.got.append(signum))
        except ValueError:  # not the main thread: signals are the main thread's business
            self.old = {}
        return self.got

    def __exit__(self, *exc):

        for sig, h in self.old.items():
            signal.signal(sig, h)
        return False


def simulate_command(
    scenario_path, out_dir=None, *, progress: bool = True, stream=None, engine=None, loop=None
) -> int:
    """What ``turbotrack simulate SCENARIO [--out DIR]`` does: run the scenario, write
    ``<name>.csv``, ``<name>.parquet``, ``<name>.png`` and ``<name>_summary.json`` in ``out_dir``
    (default ``turbotrack-out/<name>``); ``engine`` (a packaged name or a definition file)
    replaces the scenario's own. Returns 0 on success, 1 when the run stopped early (the
    partial results and the error are written), 2 for an invalid scenario (nothing runs)."""

    stream = stream or sys.stderr
    try:
        sc = load_scenario(scenario_path)
    except ScenarioError as exc:
        _log.error(f"turbotrack simulate: invalid scenario: {exc}")
        return 2
    out = Path(out_dir) if out_dir is not None else Path("turbotrack-out") / sc.name

    def _term(signum, frame):
        raise KeyboardInterrupt

    try:
        prepare_folder(out)
        lock = FolderLock(out).__enter__()
    except TurbotrackError as exc:
        _log.error(f"turbotrack simulate: error: {exc}")
        return 2
    old_term = signal.signal(signal.SIGTERM, _term)
    code = 0
    try:
        try:
            model = EngineModel(engine) if engine is not None else None
            res = run_scenario(sc, model, progress=progress, loop=loop)
        except (ScenarioError, EngineDefinitionError) as exc:
            _log.error(f"turbotrack simulate: invalid scenario or engine: {exc}")
            return 2
        except SimulationError as exc:
            res = exc.results
            code = 130 if isinstance(exc.cause, Interrupted) else 1
            _log.error(f"turbotrack simulate: {exc}")
        # the files of one run, each complete or absent; the summary last. An interrupt that
        # arrives now waits until they are written (the rows are in memory: nothing to stop)
        with _deferred_interrupts() as late:
            paths = res.write(out, sc.name, summary=False)
            if res.n > 1:
                png = out / f"{sc.name}.png"
                with atomic_path(png) as tmp:
                    res.plot(tmp)
                paths["png"] = png
            paths["summary"] = res.write_summary(out, sc.name, paths)
        if late and code == 0:
            code = 130
            _log.error(
                f"turbotrack simulate: interrupted while writing the results: the run was "
                f"complete and its files are written in {out}"
            )
            return code
    except TurbotrackError as exc:
        _log.error(f"turbotrack simulate: error: {exc}")
        return 2
    finally:
        signal.signal(signal.SIGTERM, old_term)
        lock.__exit__(None, None, None)
    if code == 0:
        rt = res.meta.get("realtime_factor")
        _log.info(
            f"turbotrack simulate: {sc.name}: {res.n} samples, t_end {res['t'][-1]:.2f} s, "
            f"real-time factor {rt:.1f}; wrote {out}"
        )
    if code in (0, 1) and res.n > 1:
        table = format_thrust_errors(res.thrust_errors())
        if table:
            _log.info(table)
    elif code == 130:
        _log.info(
            f"turbotrack simulate: kept the {res.n} samples up to the interrupt in {out} "
            "(summary: completed false)"
        )
    return code


__all__ = ["run_scenario", "simulate_command", "SimulationError"]
