"""The paper study (``turbotrack paper``): the experiments P1-P6 of ../shared/spec/experiments.md,
each open loop (the baseline speed control, both filters side by side on one engine) and closed
loop (one run per filter, each closing the thrust loop on its own estimate), their metrics, the
paper's five claims with verdicts, the figures and one HTML report.

Runs (P3 and P4 are views of the P1 runs): P1, P2, P5, P6 x (open, closed KTF, closed CTF) = 12
runs per setting, 540 simulated seconds per setting in the full study, 150 in ``--quick``.

Three settings (``SETTINGS``), the same experiments in each:

- ``ideal``: the paper's own assumption: the real engine is the onboard model, and the only faults
  are the four efficiency steps, all inside the tuner space;
- ``realistic``: the real engine is ``reference-real`` (``REAL_ENGINES``: the reference engine with
  every effect of :mod:`turbotrack.engine.effects` on, its manufacturing scatter included), the
  estimators' onboard models are its ``informed`` model (``ONBOARD``: what a FADEC knows: the
  customer bleed and offtake, the Reynolds corrections, the nominal actuator and sensor dynamics;
  :data:`turbotrack.engine.effects.FIDELITY`), and the efficiency steps come with flow-capacity
  wear outside the tuner space (``FLOW_WEAR``: fan and HPC flow -0.2 % with their efficiency
  steps). Its claim 5 runs the ideal setting's matched weights (the filters are tuned on the
  model, as an engineer would);
- ``realistic_lean``: the realistic setting with the ``lean`` onboard model (no Reynolds
  corrections, customer bleed, heat soak, actuator or sensor dynamics): what the onboard model's
  fidelity is worth.
"""

from __future__ import annotations

import logging
import json
import os
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..atmosphere import flight_condition
from ..engine.definition import PACKAGED_ENGINES, load_engine
from ..engine.effects import FIDELITY
from ..engine.layout import HEALTH_NAMES
from ..engine.model import EngineModel
from ..errors import EnvelopeError, Interrupted, TurbotrackError
from ..estimation import make_estimator
from ..sensors import SensorError, resolve
from ..provenance import commit_id
from ..simulation.files import output_folder, write_csv, write_text
from ..simulation.health_profiles import HealthEvent, HealthProfile
from ..simulation.progress import ProgressBar
from ..simulation.runner import SimulationError, run_scenario
from ..simulation.scenario import Profile, Scenario, SensorConfig, load_scenario, retarget
from ..simulation.warnlog import WarningLog
from . import matched as MT
from . import metrics as M
from .claims import CONTROL_LOOPS, combine_settings, evaluate_claims
from .forkpool import ForkPool
from .forkpool import available as fork_available

_log = logging.getLogger(__name__)

FILTERS = ("KTF", "CTF")
SENSORS = ("N1", "N2", "P3", "T5")
DEFAULT_OUT = Path("turbotrack-out") / "paper"
NOISE_KIND = "uniform"  # P6: uniform in +- amplitude * value
NOISE_AMPLITUDE = 0.005  # 0.5 % of each measured value (the paper's Fig. 12)
CONTROL_LAW = "realistic"  # the study's control law (turbotrack.control.baseline.LAWS)
SEEDS = {"P1": 1, "P2": 1, "P5": 1, "P6": 6}  # sensor-noise seeds (only P6 has noise on)
SETTINGS = ("ideal", "realistic", "realistic_lean")
#: the onboard fidelity (turbotrack.engine.effects.FIDELITY) of each realistic setting
ONBOARD = {"realistic": "informed", "realistic_lean": "lean"}
REALISTIC = tuple(ONBOARD)
REAL_ENGINES = {None: "reference-real", "reference": "reference-real"}  # realistic real engines
# flow-capacity wear outside the tuner space, with the efficiency step of the same component
FLOW_WEAR = {"fan_eff": ("fan_flow", -0.002), "hpc_eff": ("hpc_flow", -0.002)}
_ORDER = ("fan_eff", "lpt_eff", "hpc_eff", "hpt_eff")  # the paper's degradation order
_SHORT = {"fan_eff": "fan", "lpt_eff": "LPT", "hpc_eff": "HPC", "hpt_eff": "HPT"}


@dataclass
class Experiment:
    """One run set: ``scenario`` (open loop, both filters), the event times cutting its plateaus,
    labels for the events and plateaus, and what the paper compares."""

    id: str
    figure: str
    title: str
    scenario: Scenario
    events: tuple
    event_labels: tuple
    plateau_labels: tuple
    transient: bool = False
    views: tuple = ()  # P3, P4 (views of this run)
    runs: dict = field(default_factory=dict)  # loop -> Results (open) / {filter: Results}


# ---------------------------------------------------------------------------- scenarios
def _degradation(t0: float, step: float) -> HealthProfile:
    return HealthProfile(
        {}, tuple(HealthEvent(n, "step", t0 + i * step, -0.001) for i, n in enumerate(_ORDER))
    )


def build_experiments(quick: bool = False, engine=None) -> dict[str, Experiment]:
    """The run sets P1, P2, P5, P6 (open-loop scenarios with both filters). ``quick``: the
    degradation interval 2 s instead of 5 / 10 s (10 s runs) and a 20 s P5. ``engine`` (an
    EngineModel, default the reference engine): the scenarios retargeted to it
    (:func:`~turbotrack.simulation.scenario.retarget`)."""
    p1 = load_scenario("P1")
    ests = p1.estimators
    if {e.name for e in ests} != set(FILTERS):
        raise RuntimeError("packaged P1 must carry the KTF and CTF estimators")
    p2 = load_scenario("P2")
    p5 = load_scenario("P5")
    if not p2.estimators:
        p2 = p2.with_changes(estimators=ests)
    if not p5.estimators:
        p5 = p5.with_changes(estimators=ests)
    if quick:
        p1 = p1.with_changes(duration_s=10.0, health=_degradation(2.0, 2.0))
        p2 = p2.with_changes(duration_s=10.0, health=_degradation(2.0, 2.0))
        p5 = p5.with_changes(
            duration_s=20.0,
            pla=Profile((0.0, 2.0, 3.0, 6.0, 7.0), (70.0, 70.0, 40.0, 40.0, 70.0)),
            mach=Profile((0.0, 9.0, 13.0), (0.0, 0.0, 1.0)),
            alt=Profile((0.0, 13.0, 17.0), (0.0, 0.0, 5000.0)),
        )
        p5_events = (2.0, 6.0, 9.0, 13.0)
    else:
        p5_events = (5.0, 17.0, 30.0, 44.0)
    p1 = p1.with_changes(sensors=_sensors(p1.sensors, SEEDS["P1"]))
    p2 = p2.with_changes(sensors=_sensors(p2.sensors, SEEDS["P2"]))
    p5 = p5.with_changes(sensors=_sensors(p5.sensors, SEEDS["P5"]))
    p6 = p1.with_changes(
        name="P6",
        sensors=_sensors(p1.sensors, SEEDS["P6"], NOISE_KIND, NOISE_AMPLITUDE),
        description=p1.description + " With uniform sensor noise of amplitude "
        "0.5 % of each measured value.",
    )

    if engine is not None:
        p1, p2, p5, p6 = (retarget(sc, engine) for sc in (p1, p2, p5, p6))
    # the realistic control law (physical N1 <= 100 %, T5 <= design): at H 5 km, Ma 1 the engine
    # runs below the design corrected speed, as a real one does, so P2 is truly off design
    p1, p2, p5, p6 = (sc.with_changes(law=CONTROL_LAW) for sc in (p1, p2, p5, p6))

    def deg_events(sc):
        return tuple(e.t_s for e in sc.health.events)

    ev_lab = tuple(f"{_SHORT.get(e.name, e.name[:-4])} -0.1 %" for e in p1.health.events)
    pl_lab = ("healthy",) + tuple(f"+{_SHORT.get(e.name, e.name[:-4])}" for e in p1.health.events)
    if len(pl_lab) == 5:
        pl_lab = pl_lab[:4] + (pl_lab[4] + " (all four)",)
    p5_ev_lab = ("PLA 70->40", "PLA 40->70", "Ma 0->1", "H 0->5 km")
    p5_pl_lab = ("PLA 70", "PLA 40", "PLA 70", "end of Ma ramp (H 0, Ma 1)", "H 5 km, Ma 1")
    return {
        "P1": Experiment(
            "P1",
            "Fig. 7",
            "design point (H 0, Ma 0, PLA 70 deg)",
            p1,
            deg_events(p1),
            ev_lab,
            pl_lab,
            views=("P3", "P4"),
        ),
        "P2": Experiment(
            "P2",
            "Fig. 8",
            "off design (H 5 km, Ma 1, PLA 70 deg)",
            p2,
            deg_events(p2),
            ev_lab,
            pl_lab,
        ),
        "P5": Experiment(
            "P5",
            "Fig. 11",
            "transients, all four efficiencies -0.1 %",
            p5,
            p5_events,
            p5_ev_lab,
            p5_pl_lab,
            transient=True,
        ),
        "P6": Experiment(
            "P6",
            "Fig. 12",
            "design point with 0.5 % sensor noise",
            p6,
            deg_events(p6),
            ev_lab,
            pl_lab,
        ),
    }


def realistic_experiments(exps: dict, real_engine: str, onboard: str = "informed") -> dict:
    """The realistic setting's copies of ``exps``: the real engine ``real_engine`` with every
    effect on, onboard models of fidelity ``onboard`` (``"lean"``, ``"informed"``, ``"full"``),
    and ``FLOW_WEAR`` with the efficiency steps (and with the initial efficiency deltas of P5)."""
    out = {}
    for k, ex in exps.items():
        sc = ex.scenario
        hp = sc.health
        events = list(hp.events)
        for e in hp.events:
            if e.name in FLOW_WEAR and FLOW_WEAR[e.name][0] in hp.names:
                n, d = FLOW_WEAR[e.name]
                events.append(HealthEvent(n, e.kind, e.t_s, d, e.duration_s))
        events.sort(key=lambda e: e.t_s)
        initial = dict(hp.initial)
        for eff, (n, d) in FLOW_WEAR.items():
            if initial.get(eff) and n in hp.names:
                initial[n] = initial.get(n, 0.0) + d
        sc = sc.with_changes(
            engine=real_engine,
            real_effects="all",
            onboard_effects=onboard,
            health=HealthProfile(initial, tuple(events), hp.names),
            description=sc.description + " Realistic setting: the real engine "
            f"{real_engine} (every effect on), {onboard} onboard models, flow wear.",
        )
        out[k] = replace(ex, scenario=sc, runs={})
    return out


def _sensors(cfg: SensorConfig, seed, noise=None, amplitude=None) -> SensorConfig:
    return replace(
        cfg,
        noise=noise if noise is not None else cfg.noise,
        seed=seed,
        amplitude=amplitude if amplitude is not None else cfg.amplitude,
    )


def closed_loop(sc: Scenario, name: str) -> Scenario:
    """The scenario with the thrust loop closed on the estimator ``name`` (the only one run)."""
    est = tuple(e for e in sc.estimators if e.name == name)
    return sc.with_changes(mode="thrust", thrust_signal=name, estimators=est)


# ---------------------------------------------------------------------------- metrics
def filter_metrics(
    res, name: str, exp: Experiment, y_design: dict, noise: bool, tau: float | None = None
) -> dict:
    """The metrics of one filter in one run; ``tau`` its slowest design time constant [s] (a
    plateau shorter than 5 tau is flagged not settled, with its remaining drift)."""
    t = res["t"]
    t_end = float(exp.scenario.duration_s)
    e = M.thrust_error_pct(res[f"Fn_{name}"], res["Fn"])
    out = {
        "steady_error_pct": M.steady_errors(t, e, exp.events, t_end),
        "slowest_tau_s": tau,
        "steady_settled": M.settled(exp.events, t_end, tau) if tau else None,
        "steady_drift_pct_per_s": M.drift(t, e, exp.events, t_end),
        "peak_error_pct": M.peak_error(t, e),
        "settling_time_s": M.settling_times(t, e, exp.events, t_end),
        # sensors the filter's fault screening declared failed (and then ignored)
        "sensor_faults_declared": list(res.meta.get("sensor_faults_declared", {}).get(name, [])),
    }
    if exp.transient:
        out["transient_peak_error_pct"] = M.peak_error(t, e, exp.events[0])
        # claim 3: the sensors' tracking residual through the transients (from the first event)
        res_pct = {
            s: 100.0 * (res[f"meas_{s}"] - res[f"{name}_y_{s}"]) / y_design[s] for s in SENSORS
        }
        out["transient_tracking_rms_pct"] = {
            s: M.tracking_rms_pct(
                res[f"meas_{s}"], res[f"{name}_y_{s}"], y_design[s], t, exp.events[0]
            )
            for s in SENSORS
        }
        out["transient_tracking_peak_pct"] = {
            s: M.peak_error(t, r, exp.events[0]) for s, r in res_pct.items()
        }
    if noise:
        per = M.noise_std(t, e, exp.events, t_end)
        out["noise_std_per_plateau_pct"] = per
        out["noise_std_pct"] = float(np.nanmean(per))
    out["tracking_rms_pct"] = {
        s: M.tracking_rms_pct(res[f"meas_{s}"], res[f"{name}_y_{s}"], y_design[s], t)
        for s in SENSORS
    }
    tun = {}
    for h in ("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff"):
        est, true = res[f"{name}_{h}"], res[h]
        tun[h] = {
            "final_pct": 100.0 * float(np.mean(est[t >= t_end - M.STEADY_WINDOW_S - 1e-9])),
            "true_final_pct": 100.0 * float(true[-1]),
            "rms_error_pct": 100.0 * float(np.sqrt(np.mean((est - true)[t >= 1.0] ** 2))),
            "reversals": M.oscillation_count(est, tol=1e-7),
            "overshoot_pct": M.overshoot_pct(est, true, t, exp.events, t_end),
        }
    out["tuners"] = tun
    return out


def operating_point(res, exp: Experiment) -> list:
    """Where the engine runs at the end of each plateau (the open-loop run): corrected fan speed
    N1c [-], T2 [K] and the control loop that is active (the most frequent in the last 1 s)."""

    t = res["t"]
    out = []
    for _, b in M.plateaus(exp.events, float(exp.scenario.duration_s), float(t[0])):
        k = max(int(np.searchsorted(t, b - 1e-9)) - 1, 0)
        m = (t >= b - M.STEADY_WINDOW_S - 1e-9) & (t <= b + 1e-9)
        fc = flight_condition(float(res["alt"][k]), float(res["Mach"][k]))
        active = Counter(str(a) for a in res["active"][m]).most_common(1)
        out.append(
            {
                "t_s": float(t[k]),
                "N1c": float(res["N1c"][k]),
                "T2_K": fc.Tt_K,
                "active_limiter": active[0][0] if active else "",
            }
        )
    return out


def run_metrics(res, exp: Experiment) -> dict:
    """Quantities of a run that do not depend on a filter: the true thrust per plateau."""
    t = res["t"]
    fn = M.steady_errors(t, res["Fn"], exp.events, exp.scenario.duration_s)
    return {
        "true_thrust_kN": [v / 1e3 for v in fn],
        "true_thrust_change_pct": [100.0 * (v - fn[0]) / fn[0] for v in fn],
        "wall_s": res.meta.get("wall_s"),
        "realtime_factor": res.meta.get("realtime_factor"),
    }


def slowest_tau(setup: dict) -> dict:
    """Each filter's slowest design time constant [s], from the set-up's eigenvalues."""
    g = setup["gains"]
    return {
        f: 1.0 / min(abs(re) for re, _ in g[key] if abs(re) > 0)
        for f, key in (("KTF", "ktf_filter_eigenvalues"), ("CTF", "ctf_loop_eigenvalues"))
    }


def experiment_metrics(exp: Experiment, y_design: dict, tau: dict | None = None) -> dict:
    """metrics[loop][filter] of one run set, plus the per-run quantities under loop['runs'];
    ``tau`` the filters' slowest time constants (see :func:`slowest_tau`)."""
    tau = tau or {}
    noise = exp.scenario.sensors.noise != "none" and exp.scenario.sensors.amplitude > 0
    d = {
        "figure": exp.figure,
        "title": exp.title,
        "events_s": list(exp.events),
        "event_labels": list(exp.event_labels),
        "plateaus": list(exp.plateau_labels),
        "duration_s": exp.scenario.duration_s,
        "seed": exp.scenario.sensors.seed,
        "noise": {"kind": exp.scenario.sensors.noise, "amplitude": exp.scenario.sensors.amplitude},
        "control_law": exp.scenario.law,  # the claims name it (claim 2's operating point)
    }
    op = exp.runs["open_loop"]
    d["operating_point"] = operating_point(op, exp)
    d["open_loop"] = {f: filter_metrics(op, f, exp, y_design, noise, tau.get(f)) for f in FILTERS}
    d["open_loop"]["run"] = run_metrics(op, exp)
    cl = exp.runs["closed_loop"]
    d["closed_loop"] = {
        f: filter_metrics(cl[f], f, exp, y_design, noise, tau.get(f)) for f in FILTERS
    }
    d["closed_loop"]["run"] = {f: run_metrics(cl[f], exp) for f in FILTERS}
    if noise:
        for loop in CONTROL_LOOPS:
            d[loop]["noise_ratio_ctf_ktf"] = M.noise_ratio(
                d[loop]["CTF"]["noise_std_per_plateau_pct"],
                d[loop]["KTF"]["noise_std_per_plateau_pct"],
            )
    return d


def health_observable(exp: Experiment, real, onboard) -> bool:
    """Whether the tuners can find the true health of ``exp``'s run (claim 3): the onboard model
    is the real engine (no effect it leaves out) and every health change of the run is one of
    the paper's four tuners, which its four sensors determine in steady state."""
    hp = exp.scenario.health
    changed = {e.name for e in hp.events} | {k for k, v in hp.initial.items() if v}
    return bool(onboard is real and changed <= set(_ORDER))


def view_metrics(src: dict, which: str) -> dict:
    """P3 (tuners) and P4 (tracking) as views of the P1 metrics."""
    d = {
        "figure": "Fig. 9" if which == "P3" else "Fig. 10",
        "title": (
            "CTF tuner estimates vs the true efficiency deltas (view of P1)"
            if which == "P3"
            else "measured outputs of the engine and the onboard model (view of P1)"
        ),
        "view_of": "P1",
        "events_s": src["events_s"],
        "plateaus": src["plateaus"],
        "duration_s": src["duration_s"],
        "seed": src["seed"],
    }
    for loop in CONTROL_LOOPS:
        d[loop] = {}
        for f in FILTERS:
            m = src[loop][f]
            v = {"steady_error_pct": m["steady_error_pct"], "peak_error_pct": m["peak_error_pct"]}
            if which == "P3":
                v["tuners"] = m["tuners"]
            else:
                v["tracking_rms_pct"] = m["tracking_rms_pct"]
            d[loop][f] = v
    return d


# ---------------------------------------------------------------------------- set-up
def setup_info(engine) -> dict:
    """Engine, design-point linear model (A, B, C, D, eigenvalues) and the filters' gains."""

    with WarningLog() as log:
        ktf = make_estimator("KTF", engine, engine.design_point, dt=0.02)
        ctf = make_estimator("CTF", engine, engine.design_point, dt=0.02)
    lm = ctf.linear_model
    d = engine.design_point
    ev = np.linalg.eigvals(np.asarray(lm.A))
    return {
        "engine": {
            "name": engine.definition.name,
            "sha256": engine.definition.sha256,
            "Fn_kN": d.FN / 1e3,
            "Wf_kg_s": d.WF,
            "A8_m2": d.A8 if "A8" in engine.arch.actuator_names else None,
            "T4_K": d.T4,
            "N1_rpm": float(lm.x0[0]),
            "N2_rpm": float(lm.x0[-1]),
            "architecture": engine.arch.describe(),
        },
        "linear_model": {
            "states": list(lm.states),
            "inputs": list(lm.inputs),
            "outputs": list(lm.outputs),
            "tuners": list(lm.tuners),
            "A": np.asarray(lm.A).tolist(),
            "B": np.asarray(lm.B).tolist(),
            "C": np.asarray(lm.C).tolist(),
            "D": np.asarray(lm.D).tolist(),
            "eigenvalues": [[float(v.real), float(v.imag)] for v in ev],
            "y_design": dict(zip(lm.outputs, map(float, lm.y0))),
        },
        "gains": {
            "Kf": np.asarray(ktf.gains["K"]).tolist(),
            "Ke": np.asarray(ctf.gains["Ke"]).tolist(),
            "Kx": np.asarray(ctf.gains["Kx"]).tolist(),
            "ktf_filter_eigenvalues": [
                [float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(ktf.core.eig_c)
            ],
            "ctf_loop_eigenvalues": [
                [float(np.real(v)), float(np.imag(v))] for v in np.atleast_1d(ctf.eig_c)
            ],
            "ktf_rows": list(lm.states) + list(lm.tuners),
            "ktf_cols": list(lm.outputs),
            "Q_ktf": float(ktf.Q[0, 0]),
            "R_ktf": float(ktf.R[0, 0]),
        },
        "warnings": log.to_list(),
    }


# ---------------------------------------------------------------------------- the study
def _write_csv(path: Path, doc: dict):
    rows = []
    for setting in SETTINGS:
        rows += [(setting,) + r for r in _csv_rows(doc[setting])]

    write_csv(
        path,
        ["setting", "experiment", "loop", "filter", "metric", "plateau", "value", "text"],
        [list(r[:-1]) + _value_text(r[-1]) for r in rows],
    )


def _value_text(v) -> list:
    """A tidy cell pair: ``value`` numeric (empty where there is none) and ``text`` for the rest
    (a verdict, a fault declaration, a limiter's name), never both."""
    if v is None:
        return ["", ""]
    if isinstance(v, bool):
        return [int(v), ""]
    if isinstance(v, (int, float)):
        return [f"{float(v):.8g}", ""]
    return ["", str(v)]


def _csv_rows(metrics: dict) -> list:
    rows = []
    for ex in ("P1", "P2", "P3", "P4", "P5", "P6"):
        for loop in CONTROL_LOOPS:
            for f in FILTERS:
                m = metrics[ex][loop][f]
                for k, v in m.items():
                    if k == "sensor_faults_declared":
                        v = [f"{x['sensor']}@{x['time_s']:g}s" for x in v]
                    if isinstance(v, list):
                        rows += [(ex, loop, f, k, i, x) for i, x in enumerate(v)]
                    elif isinstance(v, dict):
                        for kk, vv in v.items():
                            if isinstance(vv, dict):
                                rows += [
                                    (ex, loop, f, f"{k}.{kk}.{k3}", "", v3) for k3, v3 in vv.items()
                                ]
                            else:
                                rows.append((ex, loop, f, f"{k}.{kk}", "", vv))
                    else:
                        rows.append((ex, loop, f, k, "", v))
    m = metrics["P6"].get("matched") or {}
    pts = [("sweep", p) for ps in (m.get("sweep") or {}).values() for p in ps]
    pts += [("matched", m[k]) for k in ("reference_CTF", "matched_KTF") if m.get(k)]
    for what, p in pts:
        for k in ("weight", "t90_s", "tau_slow_s", "window_s", "noise_std_pct"):
            rows.append(("P6", f"matched.{what}", p["kind"], k, f"{p['weight']:.6g}", p.get(k)))
    return rows


def run_study(
    out_dir=None,
    quick: bool = False,
    progress: bool = True,
    stream=None,
    figures: bool = True,
    report: bool = True,
    engine=None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> dict:
    """Run the whole study into ``out_dir``; returns {'metrics', 'claims', 'paths', 'timing'}.
    ``engine``: a packaged engine name or a definition file (default the reference engine).
    ``workers``: worker processes, forks of this one (:mod:`.forkpool`; default
    :func:`paper_workers`; 1: in this process); ``scheduler``: the address of an existing Dask
    cluster to run on instead (its workers run the runs and the sweep; the figures are drawn
    here, where the folder is).
    The folder is held for the run (a second run into it refuses); every file is written
    atomically (complete or absent)."""
    # deferred: batch imports pandas and pyarrow (heavy), and study.metrics (a cycle)
    from ..batch.cluster import optional_client
    from ..batch.record import run_record  # deferred: batch pulls in pandas and pyarrow

    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    args = (out, quick, progress, stream or sys.stderr, figures, report, engine)
    workers = paper_workers() if workers is None else workers
    # the cluster first: nothing is written if it is not up; paper_summary.json says whether
    # the folder is complete (an interrupt leaves it completed: false, batch.record)
    if workers > 1 and not scheduler and fork_available():  # forks, not a local Dask cluster
        with ForkPool(workers) as pool, output_folder(out), run_record(out, "paper", PAPER_RECORDS):
            return _study(*args, workers, pool)
    with (
        optional_client(workers, scheduler) as (client, workers),
        output_folder(out),
        run_record(out, "paper", PAPER_RECORDS),
    ):
        return _study(*args, workers, client, remote=bool(scheduler))


PAPER_RECORDS = ("metrics.json", "claims.json", "metrics.csv", "report.html")


def realistic_engine(engine) -> str:
    """The realistic setting's real engine for the study's ``engine`` (a packaged name or a
    definition file): ``reference-real`` for the reference engine, else the file itself with
    every effect it configures on."""

    name = engine.definition.source if hasattr(engine, "definition") else engine
    key = None if name is None else str(name)
    if key is not None and key.endswith(".toml") and Path(key).stem in PACKAGED_ENGINES:
        if Path(key).name == key:  # a packaged engine's source is "<name>.toml"
            key = Path(key).stem
    return REAL_ENGINES.get(key, key)


def realistic_pair(engine=None, effects="all", onboard: str = "informed") -> tuple:
    """(real engine, onboard model) of the realistic setting for the study's ``engine``: the
    :func:`realistic_engine` with ``effects`` on, and its definition's model of fidelity
    ``onboard`` (``"lean"``, ``"informed"``, ``"full"``) onboard (the real engine itself where the
    two are the same engine). Models are cached by definition."""

    if onboard not in FIDELITY:
        raise EnvelopeError(f"onboard = {onboard!r} is not one of {', '.join(FIDELITY)}")
    real = _engine_on_worker(load_engine(realistic_engine(engine), effects=effects))
    onboard = _engine_on_worker(real.definition.with_effects(onboard))
    return real, (real if onboard is real else onboard)


def _engine_doc(real, onboard, fidelity=None) -> dict:
    return {
        "real_engine": {
            "name": real.name,
            "sha256": real.definition.sha256,
            "effects": sorted(real.arch.effects),
        },
        "onboard_model": {
            "name": onboard.name,
            "sha256": onboard.definition.sha256,
            "effects": sorted(onboard.arch.effects),
            "is_real_engine": onboard is real,
            "fidelity": fidelity,
        },
    }


@dataclass
class _Plan:
    """What a study runs: the engines of each setting, the experiments, the transient runs
    (``jobs``: setting, experiment, loop, filter or None, scenario) and the matched-filter sweep
    points (``points``: setting, filter, weight)."""

    engine: object
    real: object
    real_name: str
    pairs: dict
    setups: dict
    exps: dict
    jobs: list
    points: list
    kw: dict
    defs: dict


def _plan(engine, quick) -> _Plan:
    engine = EngineModel(engine)
    check_paper_engine(engine)
    real_name = realistic_engine(engine)
    pairs = {"ideal": (engine, engine)}
    pairs.update({st: realistic_pair(engine, onboard=ONBOARD[st]) for st in REALISTIC})
    real = pairs["realistic"][0]
    check_paper_engine(real)
    setups = {st: setup_info(o) for st, (_, o) in pairs.items()}
    retgt = engine if engine.arch.health_names != HEALTH_NAMES else None
    exps = {"ideal": build_experiments(quick, retgt)}
    for st in REALISTIC:
        exps[st] = realistic_experiments(build_experiments(quick, retgt), real_name, ONBOARD[st])
    jobs = []
    for setting in SETTINGS:
        for ex in exps[setting].values():
            jobs.append((setting, ex, "open_loop", None, ex.scenario))
            for f in FILTERS:
                jobs.append((setting, ex, "closed_loop", f, closed_loop(ex.scenario, f)))
    # the claim-5 sweep under the control law of the experiment it stands for (P6)
    law = exps["ideal"]["P6"].scenario.law
    kw = MT.point_kwargs(quick, NOISE_AMPLITUDE, SEEDS["P6"], NOISE_KIND, law)
    # the ideal setting's sweep, and the realistic settings' reference CTF
    points = [("ideal", k, w) for k, ws in MT.sweep_weights(quick).items() for w in ws]
    points += [(st, "CTF", MT.DEFAULT["CTF"]) for st in REALISTIC]
    defs = {k: (r.definition, None if o is r else o.definition) for k, (r, o) in pairs.items()}
    return _Plan(engine, real, real_name, pairs, setups, exps, jobs, points, kw, defs)


def _ideal_sweep(pts, quick) -> dict:
    return {k: [pts[("ideal", k, w)] for w in ws] for k, ws in MT.sweep_weights(quick).items()}


def _run_in_process(plan: _Plan, quick, bar):
    """Every run and sweep point in this process: (results, points, ideal matched doc, the
    realistic settings' points at the matched KTF weight: {setting: point}, empty where none)."""
    results, pts, realistic_ktf = {}, {}, {}
    for n, j in enumerate(plan.jobs):
        r, o = plan.pairs[j[0]]
        results[n] = run_scenario(j[4], r, onboard=o)
        bar.update(n + 1)
    for i, (st, k, w) in enumerate(plan.points):
        r, o = plan.pairs[st]
        pts[(st, k, w)] = MT.point(r, k, w, onboard=o, **plan.kw)
        bar.update(len(plan.jobs) + i + 1)

    def matched_point(q):
        for st in REALISTIC:
            r, o = plan.pairs[st]
            realistic_ktf[st] = MT.point(r, "KTF", q, onboard=o, **plan.kw)
        return MT.point(plan.engine, "KTF", q, **plan.kw)

    ideal_doc = MT.assemble(_ideal_sweep(pts, quick), matched_point, plan.kw)
    return results, pts, ideal_doc, realistic_ktf


class _ClusterRun:
    """The study's tasks on a Dask client or a :class:`ForkPool`: the sweep's points first (the
    slow KTF ones), the matched points as soon as the sweep allows, the runs the figures need
    first, each figure as soon as the runs it draws are in, before the tasks still queued (not
    with ``draw`` False), the runs no figure draws last: the workers finish together."""

    def __init__(self, plan: _Plan, client, quick, out, draw, bar):
        self.plan, self.client, self.quick = plan, client, quick
        self.out, self.draw, self.bar = out, draw, bar
        self.results, self.pts, self.matched = {}, {}, {}
        self.futs, self.fig_futs, self.fig_done, self.scattered = {}, [], set(), {}
        self.left = {  # runs still to come of each (setting, experiment, loop)
            (st, ex.id, lp): 1 if lp == "open_loop" else len(FILTERS)
            for st in SETTINGS
            for ex in plan.exps[st].values()
            for lp in CONTROL_LOOPS
        }

    def run(self):
        """(results, points, ideal matched doc, the realistic settings' KTF points at the matched
        weight: {setting: point})."""
        from ..batch.plain import plain_call  # batch pulls in pandas and pyarrow

        plan, client = self.plan, self.client
        if isinstance(client, ForkPool):
            as_completed = client.as_completed
        else:
            from dask.distributed import as_completed  # dask: heavy, only for a cluster run
        points = plan.points
        for i in sorted(range(len(points)), key=lambda i: (points[i][1] != "KTF", points[i][2])):
            st, k, w = points[i]
            f = client.submit(
                plain_call, _task_point, *plan.defs[st], k, w, plan.kw, pure=False, priority=3
            )
            self.futs[f] = ("point", (st, k, w))
        for n in sorted(range(len(plan.jobs)), key=self._run_order):
            job = plan.jobs[n]
            f = client.submit(
                plain_call, _task_run, *plan.defs[job[0]], job[4], pure=False, priority=2
            )
            self.futs[f] = ("run", n)
        n_total = len(self.futs)
        pending = as_completed(list(self.futs))
        for i, fut in enumerate(pending, start=1):
            self._received(*self.futs[fut], self._checked(*self.futs[fut], fut))
            self.bar.update(min(i, n_total))
            self._submit_matched(pending)
            if self.draw:
                self._submit_figures()
        self.bar.update(n_total)
        ktf = {st: self.matched[st] for st in REALISTIC if st in self.matched}
        return self.results, self.pts, self.matched.get("ideal_doc"), ktf

    def _run_order(self, n):
        """The runs the figures draw first, their open-loop runs before their closed-loop ones
        (the tuner, tracking, map and settings figures need only the open loops; every figure
        then starts early and draws beside the later runs), each group in the order of
        FIGURE_NEEDS, the longest first; the runs no figure draws last (the gap fillers at the
        end)."""
        from ..report.figures import FIGURE_NEEDS  # report imports this package: a cycle

        setting, ex, loop, _, sc = self.plan.jobs[n]
        needed = [r for need in FIGURE_NEEDS.values() for r in need if r != "matched"]
        key = (setting, ex.id, loop)
        if key not in needed:
            return (2, 0, -sc.duration_s)
        return (int(loop != "open_loop"), needed.index(key), -sc.duration_s)

    def _checked(self, what, key, fut):
        """The answer of a task's future ``fut``, decoded from plain data and checked against
        what was asked (a run's scenario and engine, a point's filter and weight)."""
        from ..batch.plain import answer, check_results  # batch pulls in pandas and pyarrow

        if what == "run":
            setting, ex, loop, f, sc = self.plan.jobs[key]
            name = f"run {setting} {ex.id} {loop}" + (f" {f}" if f else "")
            real = self.plan.pairs[setting][0]
            return check_results(answer(fut, name), sc, real, name)
        st, k, w = key if what == "point" else (key, "KTF", self.matched["q"])
        name = f"{what} {st} {k} {w:g}"
        return MT.check_point(answer(fut, name), k, w, self.plan.kw["law"], name)

    def _received(self, what, key, res):
        if what == "run":
            self.results[key] = res
            setting, ex, loop, f, _ = self.plan.jobs[key]
            if f is None:
                ex.runs[loop] = res
            else:
                ex.runs.setdefault(loop, {})[f] = res
            self.left[(setting, ex.id, loop)] -= 1
        elif what == "point":
            self.pts[key] = res
        elif what == "matched":
            self.matched[key] = res
            if key == "ideal":
                sweep = _ideal_sweep(self.pts, self.quick)
                self.matched["ideal_doc"] = MT.assemble(
                    sweep, lambda q: self.matched["ideal"], self.plan.kw
                )

    def _submit_matched(self, pending):
        """The matched KTF points, once the ideal sweep is in."""
        if "q" in self.matched or not all(
            p in self.pts for p in self.plan.points if p[0] == "ideal"
        ):
            return
        sweep = _ideal_sweep(self.pts, self.quick)
        q = MT.matched_weight(sweep)
        self.matched["q"] = q
        if q is None:
            self.matched["ideal_doc"] = MT.assemble(sweep, lambda q: None, self.plan.kw)
            return
        for st in SETTINGS:
            from ..batch.plain import plain_call  # batch pulls in pandas and pyarrow

            f = self.client.submit(
                plain_call,
                _task_point,
                *self.plan.defs[st],
                "KTF",
                q,
                self.plan.kw,
                pure=False,
                priority=4,
            )
            self.futs[f] = ("matched", st)
            pending.add(f)

    def _ready(self, need):
        return all(
            (self.matched.get("ideal_doc") is not None) if n == "matched" else self.left[n] == 0
            for n in need
        )

    def _submit_figures(self):
        from ..report import figures as FG  # report imports this package's metrics: a cycle

        exps, new = self.plan.exps, []
        for k, need in FG.FIGURE_NEEDS.items():
            if k in self.fig_done or not self._ready(need):
                continue
            self.fig_done.add(k)
            for job in FG.figure_jobs(
                exps["ideal"],
                self.out,
                self.plan.engine if k == "maps" else None,
                self.matched.get("ideal_doc") if k == "fig_p6_tradeoff" else None,
                exps["realistic"] if k in ("fig_p2_realistic", "fig_settings") else None,
                lean=exps["realistic_lean"] if k == "fig_settings" else None,
            ):
                if FG.figure_keys(job[0]) == k:
                    new.append(job)
        # before the runs still queued: the figures of the first experiments draw beside the
        # last runs instead of after them all
        self.fig_futs += FG.submit_figure_jobs(self.client, new, self.scattered, priority=5)


def _record_runs(plan: _Plan, results) -> tuple:
    """Each run's result into its experiment; (wall time per run, warnings per run)."""
    run_wall, run_warnings = {}, {}
    for n, (setting, ex, loop, f, _sc) in enumerate(plan.jobs):
        key = f"{setting} {ex.id} {loop}" + (f" {f}" if f else "")
        res = results[n]
        run_wall[key] = res.meta.get("wall_s")
        if res.meta.get("warnings"):
            run_warnings[key] = res.meta["warnings"]
        if f is None:
            ex.runs[loop] = res
        else:
            ex.runs.setdefault(loop, {})[f] = res
    return run_wall, run_warnings


def _setting_docs(plan: _Plan, matched: dict) -> tuple:
    """(metrics document of each setting, claims of each setting)."""
    docs, claims = {}, {}
    for setting in SETTINGS:
        setup = plan.setups[setting]
        tau = slowest_tau(setup)
        y_design = setup["linear_model"]["y_design"]
        m = {k: experiment_metrics(ex, y_design, tau) for k, ex in plan.exps[setting].items()}
        m["P3"] = view_metrics(m["P1"], "P3")
        m["P4"] = view_metrics(m["P1"], "P4")
        m = {k: m[k] for k in ("P1", "P2", "P3", "P4", "P5", "P6")}
        m["P6"]["matched"] = matched[setting]
        m["P3"]["health_observable"] = health_observable(
            plan.exps[setting]["P1"], *plan.pairs[setting]
        )
        claims[setting] = evaluate_claims(m)
        docs[setting] = {
            "setting": setting,
            **_engine_doc(*plan.pairs[setting], ONBOARD.get(setting)),
        }
        if setting in REALISTIC:
            docs[setting]["flow_wear"] = {
                n: {"with": eff, "delta": d} for eff, (n, d) in FLOW_WEAR.items()
            }
            docs[setting]["scatter"] = (
                plan.exps[setting]["P1"].runs["open_loop"].meta["real_engine"]["scatter"]
            )
        docs[setting].update(m)
    return docs, claims


def _metrics_doc(plan: _Plan, quick, timing, run_warnings, docs) -> dict:
    """The metrics.json document (finite numbers or null)."""
    setups, exps = plan.setups, plan.exps
    doc = {
        "version": __version__,
        "settings": {
            "ideal": "the real engine is the onboard model; only the four efficiency steps "
            "(inside the tuner space)",
            **{
                st: f"the real engine {plan.real_name} with every effect on (its scatter "
                f"included), {ONBOARD[st]} onboard models, the efficiency steps with "
                "flow-capacity wear outside the tuner space; claim 5 at the ideal setting's "
                "matched weights"
                for st in REALISTIC
            },
        },
        "onboard_fidelity": dict(ONBOARD),
        "control_law": CONTROL_LAW,
        "commit": commit_id(),
        "engine": {
            "name": setups["ideal"]["engine"]["name"],
            "sha256": setups["ideal"]["engine"]["sha256"],
        },
        "quick": bool(quick),
        "seeds": {k: exps["ideal"][k].scenario.sensors.seed for k in exps["ideal"]},
        "sensor_noise_P6": {"kind": NOISE_KIND, "amplitude": NOISE_AMPLITUDE},
        "definitions": {
            "e_F": "(F_est - F_e) / F_e in percent",
            "steady_error_pct": f"mean of e_F over the last {M.STEADY_WINDOW_S:g} s "
            "of each plateau (one per plateau, the first the "
            "healthy engine before the first event)",
            "peak_error_pct": f"max |e_F| for t >= {M.STARTUP_S:g} s",
            "settling_time_s": f"after each event, until |e_F - steady| stays within "
            f"{M.SETTLING_BAND_PCT:g} % (null: never)",
            "noise_std_pct": "std of e_F over the last half of each plateau, mean over plateaus",
            "tracking_rms_pct": "RMS of (y_sensor - y_model) / y_design for "
            f"t >= {M.STARTUP_S:g} s",
            "loops": "open_loop: speed control, both filters on one engine; "
            "closed_loop: one run per filter, the thrust loop closed on "
            "its own estimate",
        },
        "timing": timing,
        "warnings": {
            "setup": setups["ideal"]["warnings"],
            **{f"setup {st}": setups[st]["warnings"] for st in REALISTIC},
            **run_warnings,
        },
    }
    doc.update(docs)
    return M.finite_or_none(doc)


def _study(out, quick, progress, stream, figures, report, engine, workers, client, remote=False):
    """The study on ``client`` (a :class:`ForkPool` or a Dask client: runs, sweep points and
    figures are its tasks; with ``remote``, a cluster whose workers may not see this folder:
    the figures are drawn here) or, with None, in this process."""
    t_start = time.perf_counter()
    plan = _plan(engine, quick)
    if isinstance(client, ForkPool):  # before the progress bar (tqdm's thread) too
        _before_fork(plan, figures)
        client.start()
    n_tasks = len(plan.jobs) + len(plan.points) + 1
    bar = ProgressBar(n_tasks, "paper", enabled=progress, delay_s=0.0, stream=stream)
    t_runs = time.perf_counter()
    on_cluster = None
    if client is not None:
        on_cluster = _ClusterRun(plan, client, quick, out, figures and not remote, bar)
        results, pts, ideal_doc, b = on_cluster.run()
    else:
        results, pts, ideal_doc, b = _run_in_process(plan, quick, bar)
    matched = {"ideal": ideal_doc}
    for st in REALISTIC:
        matched[st] = MT.at_weights(
            pts[(st, "CTF", MT.DEFAULT["CTF"])],
            b.get(st),
            plan.kw,
            "the ideal setting's matched weights",
        )
    bar.update(n_tasks)
    bar.close()
    run_wall, run_warnings = _record_runs(plan, results)
    paths = {}
    timing = {}
    if on_cluster is not None and on_cluster.draw:  # the tail: the figures still drawing
        from ..report.figures import figure_results  # report imports this package: a cycle

        t_fig = time.perf_counter()
        # drawn on the cluster while the last runs went on; figures_s is the wait after them
        paths["figures"] = figure_results(on_cluster.fig_futs, out)
        timing["figures_s"] = time.perf_counter() - t_fig
    runs_s = time.perf_counter() - t_runs

    docs, claims = _setting_docs(plan, matched)
    claims_doc = combine_settings(claims)
    timing = {
        "runs_s": runs_s,
        "per_run_s": run_wall,
        "simulated_s": sum(j[4].duration_s for j in plan.jobs),
        "workers": workers,
        "scheduler": "remote" if remote else ("local" if client is not None else None),
        **timing,
    }
    if figures and "figures" not in paths:
        from ..report.figures import make_figures  # report imports this package: a cycle

        t0 = time.perf_counter()
        paths["figures"] = make_figures(
            plan.exps["ideal"],
            out,
            plan.engine,
            matched["ideal"],
            None,
            realistic=plan.exps["realistic"],
            lean=plan.exps["realistic_lean"],
        )
        timing["figures_s"] = time.perf_counter() - t0
    timing["study_s"] = time.perf_counter() - t_start
    doc = _metrics_doc(plan, quick, timing, run_warnings, docs)
    _write_csv(out / "metrics.csv", doc)
    paths["metrics_csv"] = out / "metrics.csv"
    paths["claims_json"] = write_text(
        out / "claims.json", json.dumps(M.finite_or_none(claims_doc), indent=2) + "\n"
    )
    paths["metrics_json"] = write_text(out / "metrics.json", json.dumps(doc, indent=2) + "\n")
    if report:
        from ..report.html import write_report  # report imports this package: a cycle

        timing["study_s"] = time.perf_counter() - t_start
        paths["report"] = write_report(
            out / "report.html", doc, claims_doc, plan.setups, paths.get("figures", {}), timing
        )
    timing["study_s"] = time.perf_counter() - t_start
    return {
        "metrics": doc,
        "claims": claims_doc,
        "paths": paths,
        "timing": timing,
        "setup": plan.setups,
    }


def _before_fork(plan: _Plan, figures: bool) -> None:
    """What every forked worker would otherwise do again: the study's sized engine in the
    engine caches of the runs and of the map figures, and the figures' modules imported."""
    from ..batch.plain import plain_call  # noqa: F401 - the answers' msgpack

    _ENGINES.setdefault(plan.engine.definition.sha256, plan.engine)
    if figures:
        import pandas  # noqa: F401 - the figures' data tables (Parquet)
        import pyarrow.parquet  # noqa: F401

        from ..report import figures as FG  # report imports this package: a cycle

        FG._ENGINES.setdefault(plan.engine.definition.sha256, plan.engine)
        FG._plt()


def paper_workers() -> int:
    """Worker processes of the study (forks of this one): ``TURBOTRACK_WORKERS`` or the
    machine's cores, at most 4 (1: every run in this process)."""
    v = os.environ.get("TURBOTRACK_WORKERS")
    if v is not None:
        if not v.isdigit() or not 1 <= int(v) <= 256:
            raise EnvelopeError(f"TURBOTRACK_WORKERS = {v!r} must be an integer in [1, 256]")
        return int(v)
    return max(1, min(4, os.cpu_count() or 1))


_ENGINES = {}


def _engine_on_worker(definition):
    """The sized model of ``definition``, once per process (by its sha256)."""

    if definition.sha256 not in _ENGINES:
        _ENGINES[definition.sha256] = EngineModel(definition)
    return _ENGINES[definition.sha256]


def _task_run(definition, onboard, sc):
    """One run of the study on a worker (``onboard`` None: the real engine is the model)."""

    real = _engine_on_worker(definition)
    return run_scenario(sc, real, onboard=_engine_on_worker(onboard) if onboard else real)


def _task_point(definition, onboard, kind, w, kw):
    """One point of the matched-response sweep on a worker."""

    real = _engine_on_worker(definition)
    return MT.point(real, kind, w, onboard=_engine_on_worker(onboard) if onboard else real, **kw)


def check_paper_engine(engine) -> None:
    """The paper study measures the paper's four sensors and four efficiency tuners: raise
    :class:`~turbotrack.errors.EnvelopeError` naming what an engine lacks."""

    missing = []
    for s in SENSORS:
        try:
            resolve(s, engine.arch)
        except SensorError:
            missing.append(f"sensor {s}")
    missing += [f"tuner {t}" for t in _ORDER if t not in engine.health_names]
    if missing:
        raise EnvelopeError(
            f"the paper study needs the paper's sensors {', '.join(SENSORS)} and "
            f"tuners {', '.join(_ORDER)}; engine {engine.name!r} lacks "
            f"{', '.join(missing)} (run its own scenarios with simulate)"
        )


def paper_command(
    out_dir=None,
    quick: bool = False,
    progress: bool = True,
    stream=None,
    engine=None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> int:
    """What ``turbotrack paper [--out DIR] [--quick] [--engine NAME|FILE] [--workers N]
    [--scheduler ADDRESS]`` does. Returns 0 on success, 1 when a run stopped early (the message
    says which), 2 on bad input or an unreachable cluster."""
    stream = stream or sys.stderr
    try:
        r = run_study(
            out_dir,
            quick=quick,
            progress=progress,
            stream=stream,
            engine=engine,
            workers=workers,
            scheduler=scheduler,
        )
    except SimulationError as exc:
        _log.error(f"turbotrack paper: a run stopped: {exc}")
        return 1
    except Interrupted as exc:  # SIGINT/SIGTERM: paper_summary.json says completed: false
        _log.error(f"turbotrack paper: {exc}")
        return 130
    except TurbotrackError as exc:
        _log.error(f"turbotrack paper: error: {exc}")
        return 2
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    m = r["metrics"]
    _log.info(
        f"turbotrack paper{' --quick' if quick else ''}: {r['timing']['study_s']:.1f} s, "
        f"{r['timing']['simulated_s']:.0f} simulated s in {len(SETTINGS) * 12} runs "
        f"({len(SETTINGS)} settings); "
        f"wrote {out}"
    )
    for setting in SETTINGS:
        for ex in ("P1", "P2", "P5", "P6"):
            for loop in CONTROL_LOOPS:
                s = "  ".join(
                    f"{f} "
                    + " ".join(
                        f"{v:+.4f}" if v is not None else "n/a"
                        for v in m[setting][ex][loop][f]["steady_error_pct"]
                    )
                    for f in FILTERS
                )
                _log.info(f"  {setting:14s} {ex} {loop:11s} steady e_F [%]: {s}")
    from ..report.html import headline

    for line in headline(m):
        _log.info(f"  headline: {line}")
    for c in r["claims"]["claims"]:
        v = "  ".join(f"{st}: {c['verdicts'][st]:14s}" for st in SETTINGS)
        _log.info(f"  claim {c['id']}: {v} {c['claim']}")
    return 0


def bench_paper() -> float:
    """Wall seconds of the full study (runs, metrics, figures, report) into a temporary folder,
    after a warm-up that compiles (or loads) the engine."""

    EngineModel().trim(0.0, 0.0, n1=0.9)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        run_study(tmp, quick=False, progress=False)
        return time.perf_counter() - t


__all__ = [
    "build_experiments",
    "closed_loop",
    "run_study",
    "paper_command",
    "bench_paper",
    "setup_info",
    "Experiment",
    "FILTERS",
    "CONTROL_LOOPS",
    "SEEDS",
    "NOISE_AMPLITUDE",
]
