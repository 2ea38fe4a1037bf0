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

import logging
import dataclasses
import math
import os
import time
from pathlib import Path

import numpy as np

from ..engine.layout import FC_TT
from ..engine.effects import scatter_deltas
from ..engine.model import EngineModel
from .actuators import ActuatorDynamics
from .compiled import LOOPS, CompiledRun, why_python
from ..engine.transient import TransientEngine, TransientError
from ..errors import EngineDefinitionError, Interrupted, MatchingError, TurbotrackError
from ..health import health_dict
from ..sensors import Sensor, SensorError, SensorSet
from ..control.baseline import SpeedController, ThrustController
from ..control.schedules import pla_to_n1c, theta2
from ..atmosphere import flight_condition
from .progress import ProgressBar
from .warnlog import WarningLog
from .results import Results, Signal
from .scenario import Scenario, ScenarioError, load_scenario

_log = logging.getLogger(__name__)


class SimulationError(TurbotrackError, RuntimeError):
    """A run stopped early; ``results`` hold the rows up to the failure, ``cause`` the error."""

    def __init__(self, message, results, cause=None):
        super().__init__(message)
        self.results = results
        self.cause = cause


def truth_signals(engine) -> list:
    """The true-engine columns of the results: (column, registry output, unit, description):
    net thrust, the shaft speeds, the burner exit and station-5 temperatures, the burner inlet
    pressure, each compressor's surge margin and its map coordinates (speed, R-line)."""
    a = engine.arch
    burner = a.elements_of("burner")[0]
    cols = [("Fn", "Fn", "N", "true net thrust")]
    cols += [(sh.speed, sh.speed, "rpm", f"true speed of shaft {sh.name}") for sh in a.shafts]
    cols += [("T4", f"Tt{burner.st_out[0]}", "K", "true burner exit total temperature")]
    if "5" in a.stations:
        cols += [("T5", "Tt5", "K", "true station-5 (LPT exit, T46) total temperature")]
    cols += [
        (
            f"P{burner.st_in[0]}",
            f"Pt{burner.st_in[0]}",
            "Pa",
            "true burner inlet (compressor exit) total pressure",
        )
    ]
    cols += [
        (f"{e.name}_SM", f"{e.name}_SM", "-", f"{e.name} surge margin")
        for e in a.elements_of("compressor")
    ]
    for e in a.elements_of("compressor"):  # where it runs on its map (turbotrack map --run)
        cols += [
            (f"{e.name}_Nc", f"{e.name}_Nc", "-", f"{e.name} map corrected speed (unscaled)"),
            (f"{e.name}_Rline", f"{e.name}_Rline", "-", f"{e.name} map R-line"),
        ]
    return cols


def _signals(sensors: SensorSet, engine):
    a = engine.arch
    units = {v.name: v.unit for v in a.variables}
    s = [
        Signal("t", "s", "time"),
        Signal("PLA", "deg", "power lever angle"),
        Signal("alt", "m", "altitude"),
        Signal("Mach", "-", "flight Mach number"),
    ]
    s += [
        Signal(n, units[n], f"actuator {n} (command over the next step)") for n in a.actuator_names
    ]
    s += [Signal(n, "-", f"health modifier {n} (fraction)") for n in a.health_names]
    s += [Signal(c, unit, desc) for c, _, unit, desc in truth_signals(engine)]
    s += [
        Signal("N1c_demand", "-", "corrected fan speed demand (fraction of design)"),
        Signal("N1c", "-", "measured corrected fan speed (fraction of design)"),
        Signal("Fn_demand", "N", "thrust demand (thrust mode)"),
        Signal("thrust_signal", "N", "thrust signal given to the thrust loop"),
    ]
    s += [
        Signal(f"meas_{sn.name}", sn.unit, f"sensor {sn.name} (measured)") for sn in sensors.sensors
    ]
    s += [
        Signal("iterations", "-", "Newton iterations of the step that reached t"),
        Signal("evaluations", "-", "cycle evaluations of the step that reached t"),
    ]
    return s


def _estimator_signals(est):
    s = [Signal(f"Fn_{est.name}", "N", f"net thrust estimated by {est.name}")]
    s += [
        Signal(f"{est.name}_{t}", "-", f"{est.name} tuner estimate {t} (fraction)")
        for t in est.tuner_names
    ]
    s += [
        Signal(
            f"{est.name}_e_{n}", "-", f"{est.name} normalized innovation / tracking error of {n}"
        )
        for n in est.sensor_names
    ]
    s += [
        Signal(f"{est.name}_y_{n}", _unit(n, est.engine), f"{est.name} model output {n}")
        for n in est.sensor_names
    ]
    s += [
        Signal(f"{est.name}_failed_{n}", "-", f"{est.name} has declared sensor {n} failed (1)")
        for n in est.sensor_names
    ]
    return s


def _unit(name, engine):
    from ..sensors import resolve

    return resolve(name, engine.arch)[1]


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
    from ..estimation import make_estimator

    own = p0.arch is None or p0.arch.x_names == engine.arch.x_names
    if any(abs(v) > 0 for v in p0.health.values()) or not own:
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
        )
    else:
        start = p0
    ests = []
    for cfg in cfgs:
        point = engine.design_point if cfg.design_point == "design" else start
        kw = cfg.settings()
        if cfg.tuners == ("optimal",):
            from ..estimation import optimal_tuners

            kw["tuners"] = optimal_tuners(engine, point, cfg.prior_std)
        ests.append(make_estimator(cfg.kind, engine, point, start=start, dt=sc.dt_s, **kw))
    return ests


def _check_objects(objs, sc, engine):
    from ..estimation.base import TrackingFilter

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
    from ..control.baseline import control_signals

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
    sens = []
    for n in names:
        kw = {"lag_s": cfg.lag_s}
        if n in dyn:
            d = dyn[n]
            kw = {"lag_s": d["tau_s"]}
            if "flow" in d:
                kw |= {
                    "lag_flow": d["flow"],
                    "lag_flow_ref": float(engine.design_point.output(d["flow"])),
                    "lag_exponent": d["exponent"],
                }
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
    from ..engine.definition import load_engine

    return _cached(load_engine(sc.onboard_engine, effects=sc.onboard_effects))


def _initial_point(engine, sc: Scenario, ctrl, hp):
    pla0, alt0, m0 = sc.pla(0.0), sc.alt(0.0), sc.mach(0.0)
    h = health_dict(hp, engine.health_names)
    if sc.mode == "fuel":
        a8 = sc.a8(0.0) if sc.a8 is not None else None
        return engine.trim(alt0, m0, sc.dT_K, wf=sc.wf(0.0), a8=a8, health=h)
    th = theta2(flight_condition(alt0, m0, sc.dT_K).Tt_K)
    from ..control.schedules import ab_fraction

    ab = ab_fraction(pla0)
    a8 = ctrl.a8_demand(pla0, ab)
    if sc.mode == "thrust" and ab == 0.0:
        fn = ctrl.demand(pla0, alt0, m0)
        return engine.trim(alt0, m0, sc.dT_K, fn=fn, a8=a8, health=h)
    n1 = pla_to_n1c(pla0) * th
    if getattr(ctrl, "law", "paper") == "realistic":
        from ..control.baseline import N1_MAX

        n1 = min(n1, N1_MAX)  # the physical fan speed cap of the realistic law
    p = engine.trim(alt0, m0, sc.dT_K, n1=n1, a8=a8, health=h)
    p = _respect_limits(engine, ctrl, p, alt0, m0, sc.dT_K, a8, h)
    for _ in range(3 if ab > 0 and ctrl.has_ab else 0):
        wfab = ab * ctrl.r_ab * p.output(ctrl.sig_p3)
        p = engine.trim(alt0, m0, sc.dT_K, n1=n1, a8=a8, wfab=wfab, health=h, guess=p)
    return p


def _respect_limits(engine, ctrl, p, alt, mach, dT, a8, h):
    """The steady point the speed control settles on: the scheduled-speed trim ``p``, or, where
    that exceeds the N2 or T5 limit, the trim on the limit that needs the least fuel."""
    if ctrl is None:
        return p
    cands = [p]
    if p.output(ctrl.sig_n2) > ctrl.n2_max:
        if len(engine.arch.shafts) > 1:
            cands.append(
                engine.trim(alt, mach, dT, n2=ctrl.n2_max / ctrl.N2d, a8=a8, health=h, guess=p)
            )
        else:
            cands.append(
                engine.trim(alt, mach, dT, n1=ctrl.n2_max / ctrl.N2d, a8=a8, health=h, guess=p)
            )
    if p.output(ctrl.sig_t5) > ctrl.t5_max and ctrl.sig_t5 == "T5":
        cands.append(engine.trim(alt, mach, dT, t5=ctrl.t5_max, a8=a8, health=h, guess=p))
    return min(cands, key=lambda q: q.output("Wf"))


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


def _run(sc, engine, progress, controller, estimators, onboard=None, loop="auto"):
    if engine is None:
        engine = (
            estimators[0].engine
            if estimators and sc.engine is None
            else EngineModel(sc.engine, effects=sc.real_effects)
        )
    if onboard is None:
        onboard = estimators[0].engine if estimators else _onboard(sc, engine)
    dt = sc.dt_s
    if controller is None and sc.mode != "fuel":
        cls = ThrustController if sc.mode == "thrust" else SpeedController
        controller = cls(onboard, dt, law=sc.law)  # the FADEC knows the nominal engine
    sensors = _sensor_set(sc.sensors, engine)
    scatter = scatter_deltas(engine.arch, sc.scatter_seed)
    act_dyn = None
    if tuple(sc.health.names) != tuple(engine.health_names):
        raise ScenarioError(
            f"scenario {sc.name}: its health modifiers ({', '.join(sc.health.names)}) "
            f"are not those of engine {engine.name!r} "
            f"({', '.join(engine.health_names)}); name the engine in the scenario"
        )
    hp0 = sc.health.value(0.0) + scatter
    try:
        p0 = _initial_point(engine, sc, controller, hp0)
    except MatchingError as exc:
        res = Results(_signals(sensors, engine), 0, sc.name)
        res.error = {
            "type": type(exc).__name__,
            "message": f"initial trim failed: {exc}",
            "time_s": 0.0,
        }
        raise SimulationError(f"scenario {sc.name}: initial trim failed: {exc}", res, exc) from exc
    sim = TransientEngine(engine, p0, dt=dt, substeps=sc.substeps)
    if controller is not None:
        controller.reset(p0.output("Wf"))
    extra = estimators
    _check_objects(extra, sc, onboard)
    try:
        estimators = _build_estimators(onboard, sc, p0) + extra
    except MatchingError as exc:
        res = Results(_signals(sensors, engine), 0, sc.name)
        res.error = {
            "type": type(exc).__name__,
            "message": f"estimator set-up failed: {exc}",
            "time_s": 0.0,
        }
        raise SimulationError(
            f"scenario {sc.name}: estimator set-up failed: {exc}", res, exc
        ) from exc
    by_name = {e.name: e for e in estimators}
    signal_source = by_name.get(sc.thrust_signal)
    n = sc.n_steps
    signals = _signals(sensors, engine)
    for e in estimators:
        signals += _estimator_signals(e)
    res = Results(
        signals,
        n + 1,
        sc.name,
        meta={
            "mode": sc.mode,
            "dt_s": dt,
            "substeps": sc.substeps,
            "duration_s": sc.duration_s,
            "seed": sc.sensors.seed,
            "noise": sc.sensors.noise,
            "amplitude": sc.sensors.amplitude,
            "source": sc.source,
            "estimators": [dataclasses.asdict(e) for e in sc.estimators]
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
            },
            "onboard_model": {
                "name": onboard.name,
                "sha256": onboard.definition.sha256,
                "effects": sorted(onboard.arch.effects),
                "is_real_engine": onboard is engine,
            },
        },
    )
    bar = ProgressBar(n, f"{sc.name}", enabled=progress)
    sensor_names = sensors.names
    truth = [engine.arch.slot(o) for _, o, _, _ in truth_signals(engine)]
    truth_idx = np.array(truth, dtype=np.int64)
    est_idx = [[sensor_names.index(nm) for nm in e.sensor_names] for e in estimators]
    health_until = -math.inf  # the health is constant until this time (HealthProfile.steady_until)
    acts = engine.arch.actuator_names
    a8_design = float(p0.output("A8")) if "A8" in acts else None
    if "actuators" in engine.arch.effects:
        d_acts = engine.design_point
        act_dyn = ActuatorDynamics(
            engine.arch.effect_tables["actuators"],
            float(d_acts.output("Wf")),
            float(d_acts.output("A8")) if "A8" in acts else None,
            dt,
        )
        act_dyn.reset(float(p0.output("Wf")), a8_design)
    _log.debug(f"scenario {sc.name}: initial point trimmed, filters built; running {n} steps")
    from ..warmup import compile_timer

    jit = compile_timer().start()  # numba's compile time: not part of the real-time factor
    wall0 = time.perf_counter()
    it = nev = 0
    err = None
    compiled = None
    t = 0.0
    reason = _python_reason(loop, sc, controller, estimators, extra, engine)
    if reason is None:
        try:
            compiled = CompiledRun(
                sc, sim, controller, estimators, sensors, act_dyn, scatter, res, p0
            )
        except (TurbotrackError, ValueError) as exc:  # a thrust-demand trim, say: in Python
            if loop == "compiled":
                jit.stop()
                raise
            reason = f"packing the compiled loop failed: {exc}"
        except KeyboardInterrupt:
            err, n = Interrupted("interrupted at t = 0.00 s (before the first sample)"), -1
            reason = "interrupted while packing the compiled loop"
    res.meta["loop"] = "compiled" if compiled is not None else "python"
    if reason is not None:
        res.meta["loop_python_reason"] = reason
    if compiled is not None:
        err, t = compiled.run(bar)
        n = -1  # the Python loop below has nothing left to do
    u_prev = tuple(float(v) for v in p0.u)
    flight_prev = sim.flight
    try:
        for k in range(n + 1):  # the Python loop (see simulation/compiled.py for when)
            t = k * dt
            pla, alt, mach = sc.pla(t), sc.alt(t), sc.mach(t)
            hp_new = t >= health_until
            if hp_new:
                hp = sc.health.value(t) + scatter
                hp_row = hp.tolist()
                health_until = sc.health.steady_until(t)
            out = sim.out
            try:
                meas_l = sensors.measure(out, dt, t).tolist()
            except SensorError as exc:
                err = exc
                break
            meas = dict(zip(sensor_names, meas_l))
            fc = sim.flight
            air = {"alt_m": fc[0], "mach": fc[1], "T2": float(sim.fc[FC_TT])}
            fn_true = float(out[truth[0]])
            if k > 0:
                try:
                    for est, ix in zip(estimators, est_idx):
                        est.step([meas_l[i] for i in ix], u_prev, flight_prev)
                except TurbotrackError as exc:
                    err = exc
                    break
            fn_signal = signal_source.thrust if signal_source is not None else fn_true
            if controller is not None:
                wf, a8, wfab = controller.step(pla, meas, air, fn_signal)
                last = controller.last
                active = last.get("active", "")
            else:
                wf = sc.wf(t)
                a8 = sc.a8(t) if sc.a8 is not None else a8_design
                wfab, last, active = 0.0, {}, "open loop"
            cmd = {"Wf": wf, "A8": a8, "Wfab": wfab}
            # one row, in the order of _signals() then _estimator_signals()
            row = [
                t,
                pla,
                alt,
                mach,
                *(cmd[n] for n in acts),
                *hp_row,
                *out[truth_idx].tolist(),
                last.get("N1c_demand", math.nan),
                last.get("N1c", math.nan),
                last.get("Fn_demand", math.nan),
                fn_signal if sc.mode == "thrust" else math.nan,
                *meas_l,
                it,
                nev,
            ]
            for est in estimators:
                row.append(est.thrust)
                row += est.tuners.tolist()
                row += est.innovation.tolist()
                row += np.asarray(est.model_outputs, dtype=float).tolist()
                row += est.failed_sensors.tolist()
            res.append_values(row, active)
            if k == n:
                break
            try:
                sim.set_flight_condition(alt, mach, sc.dT_K)
                if hp_new and not np.array_equal(hp, sim.hp):
                    sim.set_health(hp)
                if act_dyn is not None:  # the real actuators follow the commands
                    wf_a, a8_a = act_dyn.step(wf, a8)
                    sim.set_inputs(wf_a, a8_a, wfab)
                else:
                    sim.set_inputs(wf, a8, wfab)
                sim.advance()
                # the onboard models are driven by the actuator positions (a FADEC measures
                # its metering valve and nozzle actuator), not by the commands
                u_prev = tuple(float(v) for v in sim.u)
                flight_prev = sim.flight
            except (TransientError, TurbotrackError) as exc:
                err = exc
                break
            it, nev = sim.last_iterations, sim.last_evaluations
            bar.update(k + 1)
    except KeyboardInterrupt:
        err = Interrupted(f"interrupted at t = {t:.2f} s")
    bar.close()
    wall = time.perf_counter() - wall0
    jit.stop()
    res.meta["sensor_faults_declared"] = {e.name: list(e.fault_events) for e in estimators}
    res.meta["wall_s"] = wall
    res.meta["compile_s"] = jit.seconds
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


class _deferred_interrupts:
    """A context in which SIGINT and SIGTERM are recorded (the list it yields) instead of acted
    on; outside the main thread it changes nothing."""

    def __enter__(self):
        import signal

        self.got, self.old = [], {}
        try:
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.old[sig] = signal.signal(sig, lambda signum, frame: self.got.append(signum))
        except ValueError:  # not the main thread: signals are the main thread's business
            self.old = {}
        return self.got

    def __exit__(self, *exc):
        import signal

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
    import sys

    stream = stream or sys.stderr
    try:
        sc = load_scenario(scenario_path)
    except ScenarioError as exc:
        _log.error(f"turbotrack simulate: invalid scenario: {exc}")
        return 2
    out = Path(out_dir) if out_dir is not None else Path("turbotrack-out") / sc.name
    import signal
    from .files import FolderLock, prepare_folder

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
                from .files import atomic_path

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
        from .run_metrics import format_thrust_errors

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
