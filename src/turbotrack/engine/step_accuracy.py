"""Accuracy of the transient step against a reference solution (issue 22).

The step is judged by its integration error, not by identity with an earlier implementation: each
reference transient is run with the step under test and with the reference solution, the same
model at the step size / :data:`REF_SUBSTEPS` (Heun, Newton tolerance :data:`REF_TOL`), with the
same zero-order-hold inputs (held over each 0.02 s step: what the sample loop gives an engine),
and compared at the step instants. The budget (:data:`BUDGET`):

* ``fn``: max over the transient of |Fn - Fn_ref| / |Fn_ref| <= 1e-4,
* ``n``: max over the transient and the shafts of |N - N_ref| / N_ref <= 1e-4,
* ``steady``: a trimmed point held 2 s at its inputs stays on the trim: |N / N_trim - 1| and
  |Fn / Fn_trim - 1| <= 1e-7.

The transients (:func:`cases`): a fuel staircase on each packaged engine (reference,
reference-real, turbojet, hbtf, pycycle-hbtf), an open-loop throttle chop (fuel cut to 60 % in 0.2 s), Mach and
altitude sweeps at fixed fuel flow, and a fuel step on reference-real with heat soak (its metal
temperatures are states). ``short`` cases (the test's) last 2 s, the full ones (the benchmark's) 6 s.

Closed loop (:func:`closed_loop_error`): a scenario run by the runner (its control on the real
engine, no estimators) with the step under test against the same run at dt / 16 (the control
still samples at dt): the control's fuel flow follows the engine, so a step error feeds back.
Scenario P5 (speed control; PLA 70 -> 40 deg at 5-6 s, back at 17-18 s, Mach and altitude
sweeps): the worst thrust error of the whole 70 s is in the first PLA chop (t = 6.4-6.5 s), so
the test's 8 s hold it. On reference-real (heat soak, sensor lags, bleed, cooling) the hardest
stretch is the re-acceleration (PLA back to 70 deg at 17-18 s): the maps' curvature at
t = 18.7-19.5 s (Heun's solves take 9-12 iterations there); the test's 20 s hold it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BUDGET = {"fn": 1e-4, "n": 1e-4, "steady": 1e-7}
REF_SUBSTEPS = 16
REF_TOL = 1e-11
DT = 0.02
ENGINES = ("reference", "reference-real", "turbojet", "hbtf", "pycycle-hbtf")


@dataclass(frozen=True)
class Case:
    """A reference transient: engine name, start (alt [m], Mach, N1 fraction), duration [s] and
    the schedule kind (see :func:`_inputs`); ``dt`` the step [s] (inputs held over each)."""

    name: str
    engine: str
    start: tuple
    duration: float
    kind: str
    dt: float = DT


def cases(short: bool = True) -> list:
    """The reference transients (2 s each with ``short``, else 6 s)."""
    d = 2.0 if short else 6.0
    out = [Case(f"staircase_{e}", e, (0.0, 0.0, 0.95), d, "staircase") for e in ENGINES]
    out += [
        Case("chop", "reference", (0.0, 0.0, 1.0), d, "chop"),
        Case("mach_sweep", "reference", (3000.0, 0.3, 0.95), d, "mach"),
        Case("alt_sweep", "reference", (0.0, 0.5, 0.95), d, "alt"),
        Case("heat_soak", "reference-real", (0.0, 0.0, 0.9), d, "soak"),
    ]
    return out


def _inputs(case, p, t):
    """(fuel flow [kg/s], (alt, Mach)) held over the step that starts at t [s]."""
    wf0 = p.WF
    alt, mach = case.start[0], case.start[1]
    f = t / case.duration
    if case.kind == "staircase":
        stairs = (1.0, 1.06, 0.93, 1.03)
        wf = wf0 * stairs[min(int(4 * f), 3)]
    elif case.kind == "chop":
        wf = wf0 * (1.0 - 0.4 * min(max((t - 0.1) / 0.2, 0.0), 1.0))
    elif case.kind == "soak":
        wf = wf0 * (1.08 if t >= 0.1 else 1.0)
    else:
        wf = wf0
        if case.kind == "mach":
            mach += 0.4 * f
        else:
            alt += 3000.0 * f
    return wf, (alt, mach)


_ENGINES: dict = {}


def _engine(name):
    from .model import EngineModel

    if name not in _ENGINES:
        _ENGINES[name] = EngineModel(name)
    return _ENGINES[name]


def run_case(case: Case, **step) -> tuple:
    """Run ``case`` with the TransientEngine settings ``step`` (method, substeps, tol).
    Returns (t [s], Fn [N], N [rpm, steps x shafts]) at the step instants, the start included."""
    from .transient import TransientEngine

    engine = _engine(case.engine)
    alt, mach, n1 = case.start
    p = engine.trim(alt, mach, n1=n1)
    dt = case.dt
    sim = TransientEngine(engine, p, dt=dt, **step)
    n = int(round(case.duration / dt))
    t = np.zeros(n + 1)
    fn = np.zeros(n + 1)
    speeds = np.zeros((n + 1, sim.N.size))
    fn[0], speeds[0] = sim.output("Fn"), sim.N
    for k in range(n):
        wf, (a, m) = _inputs(case, p, k * dt)
        sim.set_inputs(wf=wf)
        sim.set_flight_condition(a, m)
        sim.advance()
        t[k + 1], fn[k + 1], speeds[k + 1] = sim.t, sim.output("Fn"), sim.N
    return t, fn, speeds


def reference(case: Case) -> tuple:
    """The reference solution of ``case`` (cached per process)."""
    key = case
    if key not in _REFS:
        _REFS[key] = run_case(case, method="heun", substeps=REF_SUBSTEPS, tol=REF_TOL)
    return _REFS[key]


_REFS: dict = {}


def case_error(case: Case, **step) -> dict:
    """The errors of the step ``step`` on ``case``: max relative Fn and speed errors."""
    _, fn_r, n_r = reference(case)
    _, fn, n = run_case(case, **step)
    return {
        "fn": float(np.max(np.abs(fn - fn_r) / np.abs(fn_r))),
        "n": float(np.max(np.abs(n - n_r) / n_r)),
    }


def steady_error(engine_name: str = "reference", seconds: float = 2.0, **step) -> float:
    """The largest relative departure of N and Fn from a trim held at its inputs for
    ``seconds`` (every packaged engine's n1 = 0.9 point, the step ``step``)."""
    from .transient import TransientEngine

    engine = _engine(engine_name)
    p = engine.trim(0.0, 0.0, n1=0.9)
    sim = TransientEngine(engine, p, dt=DT, **step)
    worst = 0.0
    for _ in range(int(round(seconds / DT))):
        sim.advance()
        worst = max(
            worst,
            float(np.max(np.abs(sim.N / p.x[engine.arch.speed_slots] - 1.0))),
            abs(sim.output("Fn") / p.Fn - 1.0),
        )
    return worst


def measure_errors(short: bool = True, **step) -> dict:
    """Every case's errors and the steady-state departure of every engine, with the worst of each
    kind (``max_fn``, ``max_n``, ``max_steady``) and ``within_budget``."""
    res = {c.name: case_error(c, **step) for c in cases(short)}
    steady = {e: steady_error(e, **step) for e in ENGINES}
    worst = {
        "max_fn": max(r["fn"] for r in res.values()),
        "max_n": max(r["n"] for r in res.values()),
        "max_steady": max(steady.values()),
    }
    worst["within_budget"] = bool(
        worst["max_fn"] <= BUDGET["fn"]
        and worst["max_n"] <= BUDGET["n"]
        and worst["max_steady"] <= BUDGET["steady"]
    )
    return {"cases": res, "steady": steady, **worst}


def _closed_run(scenario, duration, method, substeps=1, engine="reference"):
    """(Fn, N1, N2) of ``scenario``'s first ``duration`` s with the real engine ``engine`` (a
    packaged name), its step ``method`` at ``substeps`` (the estimators left out: they do not
    act on the engine)."""
    from . import tstep
    from ..simulation import load_scenario, run_scenario

    sc = load_scenario(scenario)
    sc = sc.with_changes(duration_s=float(duration), substeps=substeps, estimators=())
    keep = tstep.DEFAULT_METHOD
    tstep.DEFAULT_METHOD = method  # read when the runner makes the engine
    try:
        res = run_scenario(sc, _engine(engine))
    finally:
        tstep.DEFAULT_METHOD = keep
    return tuple(np.asarray(res[k], dtype=float) for k in ("Fn", "N1", "N2"))


def closed_loop_error(
    scenario: str = "P5", duration: float = 8.0, method: str = "heun", engine: str = "reference"
) -> dict:
    """The closed-loop errors of the step ``method``: max relative Fn and speed errors of
    ``scenario``'s first ``duration`` s on the packaged ``engine`` against the same run with Heun
    at dt / REF_SUBSTEPS (Newton tolerance the engine's default, 1e-8: its error is far below
    the budget)."""
    key = ("closed", scenario, float(duration), engine)
    if key not in _REFS:
        _REFS[key] = _closed_run(scenario, duration, "heun", REF_SUBSTEPS, engine)
    ref = _REFS[key]
    new = _closed_run(scenario, duration, method, 1, engine)
    return {
        "fn": float(np.max(np.abs(new[0] - ref[0]) / np.abs(ref[0]))),
        "n": float(max(np.max(np.abs(a - b) / b) for a, b in zip(new[1:], ref[1:]))),
    }


def order(case: Case, **step) -> float:
    """The observed order of the step on ``case``: log2 of the Fn error ratio at dt and dt/2
    (both against the reference)."""
    e1 = case_error(case, **step)["fn"]
    _, fn_r, _ = reference(case)
    half = dict(step, substeps=2 * step.get("substeps", 1))
    _, fn, _ = run_case(case, **half)
    e2 = float(np.max(np.abs(fn - fn_r) / np.abs(fn_r)))
    return math.log2(e1 / e2) if e2 > 0 else math.inf
