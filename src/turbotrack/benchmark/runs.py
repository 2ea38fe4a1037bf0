"""One run of an evaluation on a worker: one case on one engine, every estimator on it.

:func:`run_case` builds the case's scenario (the engine's draw: its initial health, sensor
biases, noise; the case's profiles, health step and fault), runs it with every estimator side by
side (one run: the same true engine for all) and returns the run's row of per-estimator metrics
(:mod:`.metrics`). An estimator that diverges stops the run (the runner's guard): the run is
done again without it, and its row marks it ``diverged`` (1) with no metrics.

What does not depend on the drawn engine is made once per worker process (:func:`_models`,
:func:`_design_configs`): the real engine's and the onboard model's sized models per case kind,
and the linear model every filter designed at the onboard model's design point is designed from
(the KTF's, the CTF's and the untuned model's: the same one for a given onboard model, tuners
and sensors, whatever the flight condition or the engine). A filter's gains are still computed
from it in its constructor, and its onboard models started from the run's own initial point.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..engine.definition import load_engine
from ..engine.effects import EFFECTS
from ..errors import EstimatorError, TurbotrackError
from ..simulation.runner import SimulationError, run_scenario
from ..simulation.scenario import parse_scenario
from . import metrics as M
from ..simulation.run_metrics import STARTUP_S
from .suites import STEP_FRACTION, BenchmarkCase
from .traces import trace_values, traced

REAL_ENGINE = "reference-real"
#: the fleet's real engine: every effect of reference-real but its own fixed draws of scatter
#: and sensor bias (each fleet engine draws its own; its map-shape and thermal-scatter serials
#: too: ``[real_engine.map_shape]``, ``[real_engine.soak_scatter]``)
FLEET_EFFECTS = tuple(x for x in EFFECTS if x not in ("scatter", "sensor_bias"))
IDEAL_ENGINE = "reference"
#: the per-estimator columns of a run's row (suffixes of ``<estimator>_``)
RUN_METRICS = (
    "steady_pct",
    "peak_pct",
    "iae_pct_s",
    "t90_s",
    "t90_missed",
    "noise_pct",
    "false_alarms",
    "missed",
    "latency_s",
    "coverage",
    "width_pct",
    "nll",
    "diverged",
)


_MODELS = {}  # (case kind, effect, onboard fidelity) -> (real engine, onboard model)


def _models(case: BenchmarkCase, onboard: str):
    """(real engine, onboard model) of ``case``, once per process (the sized models by
    definition, :func:`turbotrack.study.paper._engine_on_worker`).

    A paper case of the ideal setting runs the reference engine as its own model; a fleet or
    paper case the fleet's real engine (:data:`FLEET_EFFECTS`; a paper case every effect) and
    the model of fidelity ``onboard``; an effects case (study B8's comparison, against the
    model of fidelity ``onboard``) the real engine with the model's effects and the case's one
    effect, which the model does not know (:func:`effects_known`)."""
    key = (
        "ideal" if case.paper is not None and case.paper[0] == "ideal" else case.suite,
        case.effect,
        onboard,
    )
    if key not in _MODELS:
        _MODELS[key] = _build_models(case, onboard)
    return _MODELS[key]


def effects_known(onboard: str) -> tuple:
    """The effects of the real engine that the onboard model of fidelity ``onboard`` has (the
    effects suite adds each of the others alone to these)."""
    return tuple(sorted(load_engine(REAL_ENGINE, effects=onboard).arch.effects))


def _build_models(case: BenchmarkCase, onboard: str):
    from ..study.paper import _engine_on_worker

    if case.paper is not None and case.paper[0] == "ideal":
        e = _engine_on_worker(load_engine(IDEAL_ENGINE))
        return e, e
    if case.effect is not None:
        known = effects_known(onboard)
        real = load_engine(REAL_ENGINE, effects=sorted(set(known) | {case.effect}))
        return _engine_on_worker(real), _engine_on_worker(real.with_effects(list(known)))
    real = load_engine(REAL_ENGINE, effects="all" if case.paper is not None else FLEET_EFFECTS)
    return _engine_on_worker(real), _engine_on_worker(real.with_effects(onboard))


_DESIGNS = {}  # (onboard model id, tuners, sensors) -> (onboard model, its linear model)
#: the kinds whose constructor takes the ``linear_model`` it is designed from
LINEAR_MODEL_KINDS = ("KTF", "CTF", "turbotrack.estimation.open_model:OpenModel")


def design_model(onb, tuners: tuple, sensors: tuple):
    """The linear model of the onboard model ``onb`` at its design point for ``tuners`` and
    ``sensors`` (:func:`turbotrack.estimation.tuners.linear_model_for`, with thrust as the
    unmeasured output), once per process; its arrays are read-only (shared by every filter
    designed from it)."""
    from ..estimation.tuners import Tuners, linear_model_for

    key = (id(onb), tuple(tuners), tuple(sensors))
    hit = _DESIGNS.get(key)
    if hit is None or hit[0] is not onb:
        lm = linear_model_for(
            onb, onb.design_point, Tuners.named(tuners, onb.health_names), tuple(sensors)
        )
        for v in vars(lm).values():
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
        hit = _DESIGNS[key] = (onb, lm)
    return hit[1]


#: the kinds whose tuners are the fleet prior's optimal ones at their design point
#: (:func:`turbotrack.estimation.ktf.fleet_tuner_setup`), designed from the linear model of
#: those tuners there (:func:`opt_design_model`)
OPT_KINDS = ("KTF-opt", "CTF-opt")


def opt_design_model(onb, kind: str, sensors: tuple, map_shape: str):
    """The linear model an ``*-opt`` filter of ``kind`` on the onboard model ``onb`` designs
    itself from at its design point: its optimal tuners of the packaged fleet prior there
    (:func:`~turbotrack.estimation.ktf.fleet_tuner_setup`, as its constructor chooses them; the
    same every run) and :func:`~turbotrack.estimation.tuners.linear_model_for` of them, once
    per process, read-only like :func:`design_model`'s."""
    from ..estimation.ktf import fleet_tuner_setup
    from ..estimation.tuners import linear_model_for

    key = ("opt", id(onb), kind, tuple(sensors), map_shape)
    hit = _DESIGNS.get(key)
    if hit is None or hit[0] is not onb:
        p = onb.design_point
        _, sens, opt = fleet_tuner_setup(kind, onb, p, None, sensors, None, map_shape)
        lm = linear_model_for(onb, p, opt, sens)
        for v in vars(lm).values():
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
        hit = _DESIGNS[key] = (onb, lm)
    return hit[1]


def _design_configs(ests, onb) -> tuple:
    """The estimator configurations ``ests`` with the shared linear model of
    :func:`design_model` given to those designed from it at the onboard model's design point
    (the kinds of :data:`LINEAR_MODEL_KINDS` on the run's onboard model, with named tuners and
    sensors it has) and that of :func:`opt_design_model` to the :data:`OPT_KINDS` (with the
    packaged prior); the others as they are (they design themselves)."""
    from ..estimation.base import DEFAULT_TUNERS
    from ..sensors import DEFAULT_SENSORS

    out = []
    for e in ests:
        sensors = tuple(e.sensors) if e.sensors is not None else DEFAULT_SENSORS
        opts = dict(e.options)
        mine = (
            e.design_point == "design"
            and e.onboard_effects is None
            and "linear_model" not in opts
            and all(s in onb.arch.outputs or s in onb.arch.aliases for s in sensors)
        )
        lm = None
        if mine and e.kind in LINEAR_MODEL_KINDS and all(t in onb.health_names for t in e.tuners):
            lm = design_model(onb, tuple(e.tuners), sensors)
        elif (
            mine
            and e.kind in OPT_KINDS
            and tuple(e.tuners) == DEFAULT_TUNERS  # the unset default (they refuse others)
            and opts.get("prior") is None
            and opts.get("map_shape", "local") in ("local", "ignore")
        ):
            lm = opt_design_model(onb, e.kind, sensors, opts.get("map_shape", "local"))
        if lm is not None:
            e = replace(e, options=tuple(e.options) + (("linear_model", lm),))
        out.append(e)
    return tuple(out)


def _estimator_configs(tables) -> tuple:
    d = {"name": "estimators", "duration_s": 1.0, "estimators": [dict(t) for t in tables]}
    return parse_scenario(d, "estimators").estimators


def scenario_doc(case: BenchmarkCase, draw, sensors, tables, health_names, prior=None) -> dict:
    """The scenario table of ``case`` on the engine ``draw`` (None: the nominal engine, no
    noise), with the sensors ``sensors`` and the estimator tables ``tables``; ``prior``: the
    fleet prior (the map-shape amplitudes and the thermal scatter of a drawn engine)."""
    from ..study.beyond import WEAR

    faults = []
    initial, events = {}, []
    noise = {"noise": "none"}
    bias = {}
    real = {}
    if draw is not None:
        initial = {n: draw[f"h_{n}"] for n in health_names}
        bias = {s: draw[f"bias_{s}"] for s in sensors if f"bias_{s}" in draw}
        ms = prior["map_shape"]
        real = {
            "effects": list(FLEET_EFFECTS),
            "map_shape": {
                "seed": int(draw["map_seed"]),
                "flow_std": ms["flow_std"],
                "eff_std": ms["eff_std"],
            },
            "soak_scatter": {
                "seed": int(draw["soak_seed"]),
                "tau_std": prior["heat_soak"]["tau_std"],
                "clip_sigma": prior["scatter"]["clip_sigma"],
            },
        }
        if draw["noise_amplitude"] > 0:
            noise = {
                "noise": "gaussian",
                "amplitude": draw["noise_amplitude"],
                "seed": int(draw["noise_seed"]),
            }
    if case.step_t is not None and (case.fault is None or "health" not in case.fault):
        events = [
            {"name": n, "t_s": case.step_t, "delta": STEP_FRACTION * v}
            for n, v in WEAR.items()
            if n in health_names
        ]
    if case.fault is not None and "health" in case.fault:
        events.append(
            {"name": case.fault["health"], "t_s": case.step_t, "delta": case.fault["delta"]}
        )
    elif case.fault is not None:
        faults.append(dict(case.fault))
    d = {
        "name": case.id if draw is None else f"{case.id}_e{int(draw['engine'])}",
        "duration_s": case.duration_s,
        "control": {"law": "realistic"},
        "profiles": dict(case.profiles),
        "health": {"initial": initial, "events": events},
        "sensors": {"names": list(sensors), **noise, "faults": faults, "bias": bias},
        "estimators": [dict(t) for t in tables],
    }
    if real:
        d["engine"] = REAL_ENGINE
        d["real_engine"] = real
    return d


_TEMPLATES = {}  # (case id, sensors, estimator tables) -> the case's scenario, parsed once


def fleet_scenario(case: BenchmarkCase, draw, sensors, tables, real, prior):
    """The scenario of the fleet or faults case ``case`` on the engine ``draw``
    (:func:`scenario_doc`; ``real`` the fleet's real engine). The case's scenario is parsed in
    full once per process; for the next engines only what the draw changes (the name, the
    initial health, the sensors' bias and noise, the map-shape and thermal serials) is parsed
    and checked,
    by :func:`turbotrack.simulation.scenario.parse_engine_tables`, which skips reloading the
    two engine definitions a full parse reads. Equal to ``parse_scenario(scenario_doc(...))``."""
    from ..simulation import scenario as S

    d = scenario_doc(case, draw, sensors, tables, real.arch.health_names, prior)
    key = (case.id, tuple(sensors), repr(tables))
    sc = _TEMPLATES.get(key)
    if sc is None or d.get("engine") != REAL_ENGINE:
        sc = _TEMPLATES[key] = S.parse_scenario(d, d["name"])
        return sc
    return sc.with_changes(**S.parse_engine_tables(d, real.arch, sc.duration_s, d["name"]))


def _paper_scenario(case: BenchmarkCase, quick: bool, onboard: str, tables):
    from ..study.paper import build_experiments, realistic_experiments

    setting, pid = case.paper
    exps = build_experiments(quick)
    if setting == "realistic":
        exps = realistic_experiments(exps, REAL_ENGINE)
    sc = exps[pid].scenario.with_changes(estimators=_estimator_configs(tables))
    if setting == "realistic":
        sc = sc.with_changes(onboard_effects=onboard)
    return sc


def _run(sc, real, onboard):
    """(results, None) or (None, error text), dropping nothing."""
    try:
        return run_scenario(sc, real, onboard=onboard), None
    except SimulationError as exc:
        return exc, str(exc)
    except TurbotrackError as exc:
        return None, str(exc)


def run_benchmark_case(
    case: BenchmarkCase,
    draw,
    base: dict,
    sensors,
    tables,
    quick=False,
    onboard="informed",
    prior=None,
):
    """One run (a task on a worker): ``base`` (run id, case, the engine's draw) completed with
    the run's metrics (see the module docstring)."""
    real, onb = _models(case, onboard)
    row = dict(base)
    t0, c0 = time.perf_counter(), time.process_time()
    if case.paper is not None:
        sc_all = _paper_scenario(case, quick, onboard, tables)
    else:
        try:
            sc_all = fleet_scenario(case, draw, sensors, tables, real, prior)
        except TurbotrackError as exc:
            row.update(
                status="failed",
                error=str(exc)[:4000],
                wall_s=time.perf_counter() - t0,
                cpu_s=time.process_time() - c0,
            )
            return row
    ests = list(_design_configs(sc_all.estimators, onb))
    diverged = []
    res, err = None, None
    while True:
        res, err = _run(sc_all.with_changes(estimators=tuple(ests)), real, onb)
        cause = getattr(res, "cause", None)
        if isinstance(res, SimulationError) and isinstance(cause, EstimatorError):
            bad = cause.estimator
            if bad in {e.name for e in ests}:
                diverged.append(bad)
                ests = [e for e in ests if e.name != bad]
                continue
        if isinstance(res, SimulationError):
            res = None
        break
    row["wall_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.process_time() - c0  # the run's CPU time (wall_s grows with the load)
    if res is None:
        row.update(status="failed", error=(err or "no results")[:4000])
        return row
    row.update(status="ok", error="")
    row["loop_compiled"] = 1.0 if res.meta.get("loop") == "compiled" else 0.0
    row["samples"] = float(res.n)
    t, F = res["t"], res["Fn"]
    win = case.steady_window
    row["Fn_true_N"] = float(np.mean(F[(t >= win[0] - 1e-9)]))
    declared = res.meta.get("sensor_faults_declared", {})
    sensor_fault = case.fault if case.fault is not None and "sensor" in case.fault else None
    for e in ests:
        row.update(_estimator_metrics(case, res, e.name, declared.get(e.name, []), sensor_fault))
    if traced(case):  # the transient error envelopes' data (.traces)
        row.update(trace_values(case, res, [e.name for e in ests]))
    for name in diverged:
        row[f"{name}_diverged"] = 1.0
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()
    }


def _estimator_metrics(case, res, name, declared, sensor_fault) -> dict:
    t, F, Fe = res["t"], res["Fn"], res["Fn_" + name]
    e = M.thrust_error_pct(Fe, F)
    win = case.steady_window
    out = {
        "steady_pct": M.window_mean(t, e, win),
        "peak_pct": M.peak_error(t, e, STARTUP_S),
        "iae_pct_s": M.iae(t, e, STARTUP_S),
        "noise_pct": M.window_std(t, e, win),
        "diverged": 0.0,
    }
    if case.step_t is not None:
        v = M.time_to_90(t, Fe, F, case.step_t, win)
        defined = M.thrust_change_defined(t, F, case.step_t, win)
        out["t90_s"] = v
        out["t90_missed"] = (1.0 if not math.isfinite(v) else 0.0) if defined else math.nan
    fm = M.fault_metrics(
        [(d["time_s"], d["sensor"], d.get("kind", "persistent")) for d in declared],
        sensor_fault["sensor"] if sensor_fault else None,
        sensor_fault["t_s"] if sensor_fault else None,
    )
    out["false_alarms"] = float(fm["false_alarms"])
    if fm["missed"] is not None:
        out["missed"] = float(fm["missed"])
    if fm["latency"] is not None:
        out["latency_s"] = fm["latency"]
    std_col = f"Fn_std_{name}"  # the estimator's thrust standard deviation [N], where it has one
    if std_col in res.names:
        im = M.interval_metrics(t, Fe, F, res[std_col], STARTUP_S)
        out.update(coverage=im["coverage"], width_pct=im["width"], nll=im["nll"])
    return {f"{name}_{k}": float(v) for k, v in out.items()}


def columns(names, health_cols) -> list:
    """The dataset columns of an evaluation of the estimators ``names``."""
    cols = ["run", "noise_seed", "status", "error", "wall_s", "cpu_s", "case", "loop_compiled"]
    cols += ["samples"]
    cols += [c for c in health_cols if c != "noise_seed"] + ["Fn_true_N"]
    for n in names:
        cols += [f"{n}_{m}" for m in RUN_METRICS]
    return cols


__all__ = ["run_benchmark_case", "scenario_doc", "columns", "RUN_METRICS", "condition_limit"]


def _final(v) -> float:
    return float(v[-1][1]) if isinstance(v, list) else float(v)


def fleet_p95(stds) -> float:
    """The 95th percentile of |e| over a fleet whose engines split evenly between zero-mean
    Gaussians of the standard deviations ``stds``: :func:`.sample_limit.sample_p95` with no
    offsets."""
    from .sample_limit import sample_p95

    s = np.asarray([float(x) for x in stds])
    return sample_p95(np.zeros(s.size), s)


def condition_limit(case: BenchmarkCase, sensors, prior, draws=None) -> dict:
    """The limit of a fleet case (a task on a worker): :func:`.limit.thrust_limit` at the
    case's final flight condition (its settled window's), the fleet's real engine, the realistic
    control and the settled window's length, at each noise amplitude of the prior; ``p95_pct``
    the 95th percentile of |e_F| of the fleet (the amplitudes in equal shares). With ``draws``
    (the evaluated engines' :func:`.draw.draw_engine` dicts) also ``here_p95_pct``: the p95 the
    limit's estimator has on those engines (:mod:`.sample_limit`)."""
    from .limit import thrust_limit

    p = case.profiles
    cond = (_final(p["alt_m"]), _final(p["mach"]), _final(p["pla_deg"]), float(p.get("dT_K", 0.0)))
    window = case.steady_window[1] - case.steady_window[0]
    stds = {}
    for a in prior["noise"]["amplitudes"]:
        r = thrust_limit(
            REAL_ENGINE,
            cond,
            prior,
            tuple(sensors),
            noise_amplitude=float(a),
            control="realistic",
            window_s=window,
        )
        stds[str(a)] = r["std_pct"]
    out = {"p95_pct": fleet_p95(list(stds.values())), "std_pct": stds}
    if draws:
        from .sample_limit import engine_errors, sample_p95

        e = engine_errors(REAL_ENGINE, cond, prior, tuple(sensors), draws, window_s=window)
        out["here_p95_pct"] = 100.0 * sample_p95(e["d"], e["s"])
        out["here_engines"] = len(e["d"])
    return out
