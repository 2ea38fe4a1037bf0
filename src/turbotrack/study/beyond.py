"""Studies beyond the paper (../spec/experiments.md, B1-B3): what users of the toolkit need next.

- **B1, realistic wear**: 1-3 % drops of the efficiencies AND flow capacities of all four
  turbomachines (8 health parameters), tracked with the paper's 4 efficiency tuners: the
  underdetermined case of a real engine. The tuners absorb what they can; the thrust error that is
  left is the figure of merit.
- **B2, an off-design grid**: H x Ma x PLA across the envelope, all four efficiencies -0.1 %,
  filters designed at the design point (the paper's) next to filters designed at the local
  operating point (what a gain schedule gives there). Maps the KTF's bias against the distance
  from the design point and shows what scheduling buys.
- **B3, an abrupt single-component fault**: a 2 % step of one efficiency; the delay of each
  filter and how the fault smears across the other tuners.
- **B5, the state of the art**: an extended Kalman filter on the nonlinear onboard model, on the
  paper's experiments next to the KTF and the CTF; and optimal tuners
  (:func:`~turbotrack.estimation.optimal_tuners`, combinations of all 8 health parameters), run in
  B1 next to the paper's efficiency tuners.
- **B6, sensor faults** (bias, drift, stuck, dropout): each filter's sensor-fault screening on
  and off; an estimator that feeds a thrust loop must not follow a failed sensor silently.

Each study runs scenarios through :func:`turbotrack.simulation.run_scenario` (speed control, so
every filter watches the same engine) and writes ``<id>.json`` and ``<id>.csv`` (and a figure for
B2) into the output folder. ``quick`` shortens them for the tests.
"""

from __future__ import annotations

import contextlib
import logging
import json
import time
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..atmosphere import flight_condition
from ..engine.definition import load_engine
from ..engine.effects import EFFECTS, FIDELITY
from ..engine.model import EngineModel
from ..errors import InputError, Interrupted, TurbotrackError
from ..simulation.scenario import retarget
from ..simulation.runner import SimulationError, run_scenario
from ..simulation.files import output_folder, save_and_close, write_csv, write_text
from ..simulation.scenario import EstimatorConfig
from ..simulation.scenario import parse_scenario
from ..benchmark.suites import stuck_pla_profile
from .metrics import noise_std, settling_time, steady_errors, thrust_error_pct
from .paper import _engine_doc, _engine_on_worker, build_experiments, check_paper_engine
from .paper import paper_workers, realistic_engine, realistic_experiments, realistic_pair

_log = logging.getLogger(__name__)

TUNERS = ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff")
#: B1's wear [fraction]: within the 1-3 % of the spec, flows included
WEAR = {
    "fan_eff": -0.02,
    "fan_flow": -0.02,
    "hpc_eff": -0.02,
    "hpc_flow": -0.03,
    "hpt_eff": -0.015,
    "hpt_flow": -0.01,
    "lpt_eff": -0.01,
    "lpt_flow": -0.01,
}
B3_FAULT = 0.02


def _final_error(res, name, window_s=1.0):
    t = res["t"]
    e = thrust_error_pct(res["Fn_" + name], res["Fn"])
    return float(np.mean(e[t >= t[-1] - window_s + 1e-9]))


#: the studies' settings (the paper study's realistic_lean is ``setting="realistic"`` with
#: ``onboard="lean"`` here)
STUDY_SETTINGS = ("realistic", "ideal")


def setting_engines(setting: str, engine=None, onboard: str = "informed") -> tuple:
    """(real engine, onboard model) of a study setting: ``ideal`` the study's engine (default
    the reference) as both; ``realistic`` its real-engine counterpart
    (:func:`turbotrack.study.paper.realistic_engine`: reference-real for the reference engine)
    with every effect on, and that definition's model of fidelity ``onboard`` (``"lean"``,
    ``"informed"``, ``"full"``: :data:`turbotrack.engine.effects.FIDELITY`) onboard."""
    if setting not in STUDY_SETTINGS:
        raise InputError(f"unknown setting {setting!r} (allowed: {', '.join(STUDY_SETTINGS)})")
    _check_onboard(onboard)
    if isinstance(engine, tuple):
        return engine
    if setting == "ideal":
        e = engine if engine is not None else EngineModel()
        return e, e
    return realistic_pair(engine, onboard=onboard)


def _check_onboard(onboard):
    if onboard not in FIDELITY:
        raise InputError(f"onboard = {onboard!r} is not one of {', '.join(FIDELITY)}")


def _setting_doc(setting, pair, onboard="informed") -> dict:
    fid = onboard if setting == "realistic" else None
    return {"setting": setting, "onboard": fid, **_engine_doc(*pair, fid)}


class _Batch:
    """The runs of a study on a Dask cluster (:func:`run_on_cluster`): the study function runs
    twice. The first pass only records its scenarios (each run answers ``(None, "collecting")``
    and that pass's document is thrown away); the workers run them; the second pass gets each
    run's real result in the same order, checked by scenario name (a study's runs do not depend
    on each other's results; a study that asked for other runs the second time fails loudly)."""

    mode = None  # None: in process; "collect"; "replay"
    jobs: list = []
    results: list = []


def _run(d, engine):
    """Run a scenario table on ``engine`` = (real, onboard); (results, None) or (partial
    results, error text)."""
    try:
        sc = parse_scenario(d, d["name"])
    except TurbotrackError as exc:
        return None, str(exc)
    return _run_scenario_obj(sc, engine)


def _study_task(real_def, onboard_def, sc):
    """One run of a study on a worker: (results, error text)."""
    real = _engine_on_worker(real_def)
    onboard = _engine_on_worker(onboard_def) if onboard_def is not None else real
    return _run_scenario_obj(sc, (real, onboard), batch=False)


def _checked(fut, sc, engines):
    """A study task's answer (results or None, error text or None), decoded from plain data
    and checked against its scenario and real engine (:mod:`turbotrack.batch.plain`)."""
    from ..batch.plain import answer, check_results
    from ..errors import ResultRefused

    what = f"run {sc.name}"
    ans = answer(fut, what)
    if not (isinstance(ans, tuple) and len(ans) == 2 and isinstance(ans[1], (str, type(None)))):
        raise ResultRefused(f"{what}: not (results, error text)")
    res, err = ans
    if res is not None:
        check_results(res, sc, engines[0], what)
    return res, err


def run_on_cluster(study, client, **kw) -> dict:
    """Run ``study(**kw)`` with its runs as tasks on the Dask ``client`` (largest first); the
    document equals the in-process one."""
    _Batch.mode, _Batch.jobs = "collect", []
    try:
        study(**kw)
        jobs = list(_Batch.jobs)
    finally:
        _Batch.mode = None
    from ..batch.plain import plain_call  # deferred: batch pulls in pandas and pyarrow

    order = sorted(range(len(jobs)), key=lambda i: -jobs[i][0].duration_s)
    futs = {}
    for i in order:
        sc, (real, onboard) = jobs[i]
        ob = None if onboard is real else onboard.definition
        futs[i] = client.submit(plain_call, _study_task, real.definition, ob, sc, pure=False)
    results = [(jobs[i][0].name, _checked(futs[i], *jobs[i])) for i in range(len(jobs))]
    _Batch.mode, _Batch.results = "replay", results[::-1]
    try:
        doc = study(**kw)
        if _Batch.results:
            raise RuntimeError(f"study replay: {len(_Batch.results)} runs were not asked again")
        return doc
    finally:
        _Batch.mode, _Batch.results = None, []


# ------------------------------------------------------------------ B1
def study_b1(engine=None, quick=False, setting="realistic", onboard="informed") -> dict:
    """Realistic wear ramped in over 10 s (2 s quick), at the design point and at H 5 km, Ma 1."""
    engine = setting_engines(setting, engine, onboard)
    t0, ramp, dur = (1.0, 2.0, 12.0) if quick else (2.0, 10.0, 60.0)
    rows = []
    for alt, mach in ((0.0, 0.0), (5000.0, 1.0)):
        d = {
            "name": f"B1_H{alt:.0f}_M{mach:.1f}",
            "duration_s": dur,
            "profiles": {"pla_deg": 70.0, "alt_m": alt, "mach": mach},
            "health": {
                "events": [
                    {"name": n, "kind": "ramp", "t_s": t0, "delta": v, "duration_s": ramp}
                    for n, v in WEAR.items()
                ]
            },
            "estimators": [
                {"kind": "KTF"},
                {"kind": "CTF"},
                {"kind": "CTF", "name": "CTF_wide", "bounds": [-0.3, 0.3]},
                {"kind": "KTF", "name": "KTF_opt", "tuners": "optimal"},
                {"kind": "CTF", "name": "CTF_opt", "tuners": "optimal", "bounds": [-0.3, 0.3]},
            ],
        }
        res, err = _run(d, engine)
        row = {"alt_m": alt, "mach": mach, "error": err}
        if res is not None and err is None:
            for f in ("KTF", "CTF", "CTF_wide", "KTF_opt", "CTF_opt"):
                row[f"{f}_final_error_pct"] = _final_error(res, f)
                names = TUNERS if not f.endswith("_opt") else ("q1", "q2", "q3", "q4")
                for tn in names:
                    row[f"{f}_{tn}_pct"] = 100.0 * float(res[f"{f}_{tn}"][-1])
                row[f"{f}_max_residual_pct"] = 100.0 * max(
                    abs(float(res[f"{f}_e_{s}"][-1])) for s in ("N1", "N2", "P3", "T5")
                )
            row["true_thrust_change_pct"] = 100.0 * (res["Fn"][-1] / res["Fn"][0] - 1.0)
        rows.append(row)
    return {
        "id": "B1",
        **_setting_doc(setting, engine, onboard),
        "wear": WEAR,
        "filters": {
            "KTF": "paper's Q, R",
            "CTF": "tuner bounds +-10 %",
            "CTF_wide": "tuner bounds +-30 %",
            "KTF_opt": "optimal tuners (prior std 2 % on all 8 parameters)",
            "CTF_opt": "optimal tuners, bounds +-30 %",
        },
        "ramp_s": [t0, t0 + ramp],
        "duration_s": dur,
        "tuners": TUNERS,
        "rows": rows,
    }


# ------------------------------------------------------------------ B2
def _grid(quick):
    if quick:
        return [(0.0, 0.0, 70.0), (8000.0, 1.0, 55.0)]
    return [
        (alt, mach, pla)
        for alt in (0.0, 4000.0, 8000.0, 12000.0)
        for mach in (0.0, 0.5, 1.0, 1.5)
        for pla in (45.0, 70.0)
    ]


def study_b2(engine=None, quick=False, setting="realistic", onboard="informed") -> dict:
    """The off-design grid with design-point and locally designed filters."""
    engine = setting_engines(setting, engine, onboard)
    t0, dur = (1.0, 8.0) if quick else (2.0, 40.0)
    rows = []
    for alt, mach, pla in _grid(quick):
        d = {
            "name": f"B2_H{alt:.0f}_M{mach:.1f}_P{pla:.0f}",
            "duration_s": dur,
            "profiles": {"pla_deg": pla, "alt_m": alt, "mach": mach},
            "health": {"events": [{"name": n, "t_s": t0, "delta": -0.001} for n in TUNERS]},
            "estimators": [
                {"kind": "KTF"},
                {"kind": "CTF"},
                {"kind": "KTF", "name": "KTF_local", "design_point": "initial"},
                {"kind": "CTF", "name": "CTF_local", "design_point": "initial"},
            ],
        }
        res, err = _run(d, engine)
        row = {"alt_m": alt, "mach": mach, "pla_deg": pla, "error": err}
        if res is not None and err is None:
            row["N1c"] = float(res["N1c"][-1])
            row["T2_over_design"] = flight_condition(alt, mach).Tt_K / 288.15
            for f in ("KTF", "CTF", "KTF_local", "CTF_local"):
                row[f"{f}_final_error_pct"] = _final_error(res, f)
        rows.append(row)
    return {
        "id": "B2",
        **_setting_doc(setting, engine, onboard),
        "duration_s": dur,
        "degradation": {n: -0.001 for n in TUNERS},
        "filters": {
            "KTF": "designed at the design point",
            "CTF": "designed at the design point",
            "KTF_local": "designed at the run's operating point",
            "CTF_local": "designed at the run's operating point",
        },
        "rows": rows,
    }


# ------------------------------------------------------------------ B3
def study_b3(engine=None, quick=False, setting="realistic", onboard="informed") -> dict:
    """A 2 % step of one efficiency at a time, at the design point."""
    engine = setting_engines(setting, engine, onboard)
    t0, dur = (1.0, 10.0) if quick else (5.0, 40.0)
    faults = TUNERS[:1] if quick else TUNERS
    rows = []
    for fault in faults:
        d = {
            "name": f"B3_{fault}",
            "duration_s": dur,
            "profiles": {"pla_deg": 70.0},
            "health": {"events": [{"name": fault, "t_s": t0, "delta": -B3_FAULT}]},
            "estimators": [{"kind": "KTF"}, {"kind": "CTF"}],
        }
        res, err = _run(d, engine)
        row = {"fault": fault, "size_pct": -100.0 * B3_FAULT, "error": err}
        if res is not None and err is None:
            t = res["t"]
            for f in ("KTF", "CTF"):
                e = thrust_error_pct(res["Fn_" + f], res["Fn"])
                row[f"{f}_final_error_pct"] = _final_error(res, f)
                row[f"{f}_peak_error_pct"] = float(np.max(np.abs(e[t >= t0])))
                row[f"{f}_delay_s"] = settling_time(t, e, t0, float(t[-1]))
                est = {tn: float(res[f"{f}_{tn}"][-1]) for tn in TUNERS}
                own = est[fault]
                row[f"{f}_own_tuner_pct"] = 100.0 * own
                # smearing: the largest excursion of another tuner after the fault, relative to
                # the fault size
                others = [tn for tn in TUNERS if tn != fault]
                row[f"{f}_smear_peak_pct_of_fault"] = (
                    100.0
                    * max(float(np.max(np.abs(res[f"{f}_{tn}"][t >= t0]))) for tn in others)
                    / B3_FAULT
                )
                row[f"{f}_smear_final_pct_of_fault"] = (
                    100.0 * max(abs(est[tn]) for tn in others) / B3_FAULT
                )
        rows.append(row)
    return {
        "id": "B3",
        **_setting_doc(setting, engine, onboard),
        "duration_s": dur,
        "fault_at_s": t0,
        "rows": rows,
    }


# ------------------------------------------------------------------ B6
B6_FAULTS = (
    ("T5", "bias", 0.03),
    ("P3", "bias", -0.025),
    ("P3", "bias", 0.01),
    ("P3", "drift", 0.005),
    ("N2", "stuck", 0.0),
    ("T5", "dropout", 0.0),
    ("N1", "dropout", 0.0),
)


def study_b6(engine=None, quick=False, setting="realistic", onboard="informed") -> dict:
    """Sensor faults at the design point (after a -0.2 % HPC efficiency step at 2 s, the fault at
    15 s), each run with the filters' fault screening on and, as the reference, off. A stuck
    sensor is followed by the benchmark's throttle pull-back (PLA -10 deg, from 0.5 s after
    the onset: :func:`turbotrack.benchmark.suites.stuck_pla_profile`): stuck in a steady
    hold it reads what it would have read, which no screening can tell from a sound sensor."""
    engine = setting_engines(setting, engine, onboard)
    dur, t_f = (20.0, 15.0) if not quick else (8.0, 4.0)
    faults = B6_FAULTS if not quick else B6_FAULTS[:1] + B6_FAULTS[5:6]
    rows = []
    for sensor, kind, value in faults:
        for screening in (True, False):
            # screening on: the estimators' defaults (estimation/screening.py); off: limit 0
            fl = {} if screening else {"fault_limit": 0.0}
            d = {
                "name": f"B6_{sensor}_{kind}",
                "duration_s": dur,
                "profiles": {"pla_deg": stuck_pla_profile(70.0, t_f) if kind == "stuck" else 70.0},
                "health": {"events": [{"name": "hpc_eff", "t_s": 2.0, "delta": -0.002}]},
                "sensors": {
                    "faults": [{"sensor": sensor, "kind": kind, "t_s": t_f, "value": value}]
                },
                "estimators": [
                    {"kind": "KTF", **fl},
                    {"kind": "CTF", **fl},
                ],
            }
            res, err = _run(d, engine)
            row = {
                "sensor": sensor,
                "fault": kind,
                "value": value,
                "screening": screening,
                "error": err,
            }
            if res is not None and err is None:
                t = res["t"]
                for f in ("KTF", "CTF"):
                    e = thrust_error_pct(res["Fn_" + f], res["Fn"])
                    row[f"{f}_final_error_pct"] = _final_error(res, f)
                    row[f"{f}_peak_error_after_fault_pct"] = float(np.max(np.abs(e[t >= t_f])))
                    ev = res.meta["sensor_faults_declared"][f]
                    row[f"{f}_declared"] = ";".join(f"{x['sensor']}@{x['time_s']:.2f}s" for x in ev)
            rows.append(row)
    return {
        "id": "B6",
        **_setting_doc(setting, engine, onboard),
        "duration_s": dur,
        "fault_at_s": t_f,
        "rows": rows,
    }


# ------------------------------------------------------------------ B5
def study_b5(engine=None, quick=False, setting="realistic", onboard="informed") -> dict:
    """The paper's experiments P1, P2, P5, P6 (open loop) with an extended Kalman filter on the
    nonlinear onboard model (gain redesigned every 1 s) next to the KTF and the CTF."""

    engine = setting_engines(setting, engine, onboard)
    exps = build_experiments(quick)
    if setting == "realistic":  # the paper study's realistic experiments (flow wear included)
        exps = realistic_experiments(exps, engine[0].definition.source, onboard)
    rows = []
    for exp_id, exp in exps.items():
        sc = exp.scenario
        ekf = EstimatorConfig(kind="EKF", name="EKF", bounds=(-0.2, 0.2))
        sc = replace(sc, estimators=tuple(sc.estimators) + (ekf,))
        res, err = _run_scenario_obj(sc, engine)
        row = {"experiment": exp_id, "error": err}
        if res is not None and err is None:
            t = res["t"]
            for f in ("KTF", "CTF", "EKF"):
                e = thrust_error_pct(res["Fn_" + f], res["Fn"])
                row[f"{f}_steady_error_pct"] = [
                    round(v, 6) for v in steady_errors(t, e, exp.events)
                ]
                row[f"{f}_peak_error_pct"] = float(np.max(np.abs(e[t >= 1.0])))
                if exp_id == "P6":
                    row[f"{f}_noise_std_pct"] = float(np.nanmean(noise_std(t, e, exp.events)))
        rows.append(row)
    return {
        "id": "B5",
        **_setting_doc(setting, engine, onboard),
        "filters": {
            "KTF": "paper's, designed at the design point",
            "CTF": "ours, designed at the design point",
            "EKF": "nonlinear onboard model, discrete Kalman gain "
            "redesigned every 1 s at the current point",
        },
        "rows": rows,
    }


def _run_scenario_obj(sc, engine, batch=True):
    """Run a scenario (retargeted to ``engine`` if its health modifiers are another engine's);
    (results, None) or (partial results or None, error text)."""
    real, onboard = engine
    if batch and _Batch.mode == "collect":
        _Batch.jobs.append((sc, engine))
        return None, "collecting"
    if batch and _Batch.mode == "replay":
        name, result = _Batch.results.pop() if _Batch.results else (None, None)
        if name != sc.name:
            raise RuntimeError(
                f"study replay: run {sc.name!r} where the first pass ran {name!r} (a study's "
                "runs must not depend on each other's results)"
            )
        return result
    try:
        if tuple(sc.health.names) != tuple(real.health_names):
            sc = retarget(sc, real)
        return run_scenario(sc, real, onboard=onboard), None
    except SimulationError as exc:
        if isinstance(exc.cause, Interrupted):  # SIGINT/SIGTERM ends the study, not one run
            raise exc.cause from None
        return exc.results, str(exc)
    except TurbotrackError as exc:
        return None, str(exc)


# ------------------------------------------------------------------ B8
B8_CONDITIONS = ((0.0, 0.0), (5000.0, 1.0))
OPEN_MODEL = "turbotrack.estimation.open_model:OpenModel"


def study_b8(engine=None, quick=False, setting="realistic", onboard="informed") -> dict:
    """Each effect of a real engine alone, against an onboard model: with ``onboard`` a fidelity
    (``"informed"``, the default, ``"lean"``, ``"full"``) the onboard model is the definition's
    model of that fidelity and each effect it leaves out is added alone to what it knows (the
    real engine: the model's effects and that one); with ``onboard`` None the onboard model is
    the definition with no effect and the real engine that with the one effect on (the first
    B8). The thrust error of the untuned model (the mismatch itself), the KTF and the CTF, at
    the design point and at H 5 km, Ma 1, through a PLA 70 -> 50 -> 70 excursion (steady before
    it, peak through it, final after it). ``setting`` is not used (B8 is its own comparison);
    ``engine`` a definition with effects (default reference-real)."""

    name = realistic_engine(engine)
    if onboard is not None:
        _check_onboard(onboard)
    model = _engine_on_worker(load_engine(name, effects=onboard or "none"))
    known = set(model.arch.effects)
    t1, t2, dur = (4.0, 7.0, 10.0) if quick else (10.0, 20.0, 35.0)
    effects = [e for e in EFFECTS if e in load_engine(name).arch.configured and e not in known]
    if quick:
        effects = [e for e in effects if e in ("bleed", "heat_soak", "sensor_dynamics")]
    rows = []
    for fx in effects:
        real = _engine_on_worker(load_engine(name, effects=sorted(known | {fx})))
        for alt, mach in B8_CONDITIONS:
            d = {
                "name": f"B8_{fx}_H{alt:.0f}_M{mach:.1f}",
                "duration_s": dur,
                "control": {"law": "realistic"},
                "profiles": {
                    "pla_deg": [
                        [0.0, 70.0],
                        [t1, 70.0],
                        [t1 + 1, 50.0],
                        [t2, 50.0],
                        [t2 + 1, 70.0],
                    ],
                    "alt_m": alt,
                    "mach": mach,
                },
                "estimators": [
                    {"kind": OPEN_MODEL, "name": "MODEL", "fault_limit": 0.0},
                    {"kind": "KTF"},
                    {"kind": "CTF"},
                ],
            }
            res, err = _run(d, (real, model))
            row = {"effect": fx, "alt_m": alt, "mach": mach, "error": err}
            if res is not None and err is None:
                t = res["t"]
                for f in ("MODEL", "KTF", "CTF"):
                    e = thrust_error_pct(res["Fn_" + f], res["Fn"])
                    before = (t >= t1 - 1.0 - 1e-9) & (t < t1 - 1e-9)
                    row[f"{f}_steady_error_pct"] = float(np.mean(e[before]))
                    row[f"{f}_peak_error_pct"] = float(np.max(np.abs(e[t >= t1])))
                    row[f"{f}_final_error_pct"] = _final_error(res, f)
                # what the filters see: the untuned model's sensor residuals (the thrust
                # mismatch alone misses sensor effects: a lagged thermocouple leaves the
                # model's thrust right and its T5 wrong)
                before = (t >= t1 - 1.0 - 1e-9) & (t < t1 - 1e-9)
                inn = {s_: 100.0 * res[f"MODEL_e_{s_}"] for s_ in ("N1", "N2", "P3", "T5")}
                row["mismatch_sensors_steady_pct"] = max(
                    abs(float(np.mean(v[before]))) for v in inn.values()
                )
                row["mismatch_sensors_peak_pct"] = max(
                    float(np.max(np.abs(v[t >= t1]))) for v in inn.values()
                )
            rows.append(row)
    return {
        "id": "B8",
        "real_engine": name,
        "onboard": onboard,
        "onboard_model": f"{name}, every effect off"
        if onboard is None
        else f"{name}, {onboard}: {', '.join(sorted(known)) or 'no effects'}",
        "filters": {
            "MODEL": "the onboard model alone, untuned: the model-truth mismatch",
            "KTF": "paper's, designed at the design point",
            "CTF": "ours, designed at the design point",
        },
        "pla_profile": {"70_to_50_s": [t1, t1 + 1], "50_to_70_s": [t2, t2 + 1]},
        "duration_s": dur,
        "definitions": {
            "steady_error_pct": "mean e_F over the 1 s before the PLA excursion",
            "peak_error_pct": "max |e_F| from the excursion on",
            "final_error_pct": "mean e_F over the last 1 s",
            "MODEL_*": "the untuned model: its e_F is the thrust mismatch",
            "mismatch_sensors_steady_pct": "the untuned model's largest |mean sensor residual| "
            "(y - y_model) / y over the 1 s before the excursion",
            "mismatch_sensors_peak_pct": "its largest |sensor residual| from the excursion on",
        },
        "rows": rows,
    }


def _b8_figure(path, doc):
    import matplotlib  # matplotlib: heavy, only for figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: heavy, only for figures

    rows = [r for r in doc["rows"] if r.get("error") is None]
    fig, axs = plt.subplots(1, 2, figsize=(12.5, 5.0), sharex=True, sharey=True)
    for ax, key, mkey, what in (
        (
            axs[0],
            "steady_error_pct",
            "mismatch_sensors_steady_pct",
            "steady (before the excursion)",
        ),
        (axs[1], "peak_error_pct", "mismatch_sensors_peak_pct", "peak through the PLA excursion"),
    ):
        for f, m, c in (("KTF", "o", "tab:blue"), ("CTF", "^", "tab:red")):
            for cond, fill in zip(B8_CONDITIONS, (True, False)):
                sel = [r for r in rows if (r["alt_m"], r["mach"]) == cond]
                x = [max(abs(r[mkey]), 1e-5) for r in sel]
                y = [max(abs(r[f"{f}_{key}"]), 1e-5) for r in sel]
                ax.scatter(
                    x,
                    y,
                    marker=m,
                    s=40,
                    facecolors=c if fill else "none",
                    edgecolors=c,
                    label=f"{f}, H {cond[0] / 1000:.0f} km Ma {cond[1]:.1f}",
                )
                for r, xi, yi in zip(sel, x, y):
                    if f == "CTF" and fill:
                        ax.annotate(
                            r["effect"],
                            (xi, yi),
                            fontsize=7,
                            xytext=(3, 3),
                            textcoords="offset points",
                        )
        lim = [1e-5, 10.0]
        ax.plot(lim, lim, color="0.6", lw=0.8, ls="--", label="thrust error = sensor mismatch")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(
            "model-truth mismatch: largest sensor residual of the untuned model [%] "
            "(below 1e-5 shown at 1e-5)"
        )
        ax.set_title(f"B8: {what}", fontsize=10)
        ax.grid(alpha=0.3, which="both")
    axs[0].set_ylabel("|e_F| of the filter [%]")
    axs[0].legend(fontsize=7.5, loc="upper left")
    fig.suptitle(
        "B8: thrust error of each filter against the size of the model-truth mismatch "
        "(one effect of the real engine at a time)",
        fontsize=11,
    )
    fig.tight_layout()

    save_and_close(fig, path, dpi=110)


STUDIES = {
    "B1": study_b1,
    "B2": study_b2,
    "B3": study_b3,
    "B5": study_b5,
    "B6": study_b6,
    "B8": study_b8,
}


def _write(out: Path, doc: dict):
    """The study's files, each atomic, the JSON (the record of completion) last."""

    sid = doc["id"]
    keys = sorted({k for r in doc["rows"] for k in r})
    write_csv(out / f"{sid}.csv", keys, [[r.get(k, "") for k in keys] for r in doc["rows"]])
    if sid == "B2":
        _b2_figure(out / "B2.png", doc)
    if sid == "B8":
        _b8_figure(out / "B8.png", doc)
    write_text(out / f"{sid}.json", json.dumps(doc, indent=2) + "\n")


def _b2_figure(path, doc):
    import matplotlib  # matplotlib: heavy, only for figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: heavy, only for figures

    rows = [r for r in doc["rows"] if r.get("error") is None]
    labels = [f"H{r['alt_m'] / 1000:.0f} Ma{r['mach']:.1f} P{r['pla_deg']:.0f}" for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.35 * len(rows) + 2), 4.2))
    for f, style in (("KTF", "o"), ("KTF_local", "s"), ("CTF", "^"), ("CTF_local", "v")):
        ax.plot(x, [abs(r[f + "_final_error_pct"]) for r in rows], style, label=f, ms=5)
    ax.set_yscale("symlog", linthresh=1e-4)
    ax.set_xticks(x, labels, rotation=70, fontsize=7)
    ax.set_ylabel("|steady thrust error| [%]")
    ax.set_title("B2: thrust estimation error across the envelope (all efficiencies -0.1 %)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()

    save_and_close(fig, path, dpi=110)


def study_command(
    name: str,
    out_dir=None,
    quick: bool = False,
    stream=None,
    engine=None,
    setting: str = "realistic",
    workers: int | None = None,
    scheduler: str | None = None,
    onboard: str | None = None,
) -> int:
    """What ``turbotrack study NAME [--out DIR] [--quick] [--engine NAME|FILE] [--setting
    realistic|ideal] [--onboard lean|informed|full] [--workers N] [--scheduler ADDRESS]``
    does (``onboard`` None: informed); the studies measure the
    paper's sensors and tuners: the engine must have them). ``workers``: processes of the local
    Dask cluster (default :func:`~turbotrack.study.paper.paper_workers`; 1: in this process);
    ``scheduler``: run on the existing cluster at that address instead."""

    stream = stream or sys.stderr
    if name not in STUDIES:
        _log.error(f"turbotrack study: unknown study {name!r} (known: {', '.join(STUDIES)})")
        return 2
    out = Path(out_dir) if out_dir else Path("turbotrack-out") / "studies"
    t = time.perf_counter()
    model = None
    if engine is not None:
        try:
            model = EngineModel(engine)
            check_paper_engine(model)
        except TurbotrackError as exc:
            _log.error(f"turbotrack study: error: {exc}")
            return 2
    # deferred: batch imports pandas and pyarrow (heavy), and study.metrics (a cycle)
    from ..batch.cluster import optional_client
    from ..batch.record import run_record  # deferred: batch pulls in pandas and pyarrow

    with contextlib.ExitStack() as stack:
        try:
            kw = {"engine": model, "quick": quick, "setting": setting}
            kw["onboard"] = onboard or "informed"
            workers = paper_workers() if workers is None else workers
            # the cluster first: nothing is written if it is not up
            client, workers = stack.enter_context(optional_client(workers, scheduler))
            stack.enter_context(output_folder(out))
            # <name>_summary.json: completed false until the end (an interrupt: Interrupted)
            stack.enter_context(run_record(out, name, (f"{name}.json", f"{name}.csv")))
            if client is not None:  # the study's runs as tasks on the cluster
                doc = run_on_cluster(STUDIES[name], client, **kw)
            else:
                doc = STUDIES[name](**kw)
            doc["workers"] = workers
            doc["scheduler"] = "remote" if scheduler else ("local" if client is not None else None)
        except TurbotrackError as exc:
            _log.error(f"turbotrack study: error: {exc}")
            return 2
        doc["wall_s"] = time.perf_counter() - t
        _write(out, doc)
    failed = [r for r in doc["rows"] if r.get("error")]
    for r in doc["rows"]:
        _log.info(
            "  "
            + ", ".join(
                f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                for k, v in r.items()
                if v is not None
            )
        )
    _log.info(
        f"turbotrack study {name}: {len(doc['rows'])} runs ({len(failed)} failed) in "
        f"{doc['wall_s']:.1f} s; wrote {out / (name + '.json')}"
    )
    return 0


__all__ = [
    "study_b1",
    "study_b2",
    "study_b3",
    "study_b5",
    "study_b6",
    "study_b8",
    "setting_engines",
    "run_on_cluster",
    "study_command",
    "STUDIES",
    "WEAR",
]
