"""The benchmark command (``turbotrack bench``): speed figures of ../spec/performance.md.

Each figure is the median of ``repeats`` repeats on one core after a warm-up that excludes the
just-in-time compile (the trim and step figures in this process's CPU time: on a shared machine
wall time counts what the neighbours take; the loop's real-time factors are the runs' own, wall).
The compile is measured on its own, in a fresh interpreter with an empty numba cache directory:
``compile_s`` building the engine and trimming one point (the figure of release 0.1),
``compile_loop_s`` running one second of scenario P1 in the compiled loop (what the first
``turbotrack simulate`` of a new installation waits for: the cycle, the transient step, the
filters' design and the loop kernel).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

from .engine.model import EngineModel
from .engine.transient import TransientEngine
from .simulation.runner import run_scenario
from .simulation.warnlog import WarningLog
from .study import paper as study_paper

_COLD_POINTS = [
    (0.0, 0.0, 1.0),
    (0.0, 0.0, 0.8),
    (5000.0, 1.0, 0.95),
    (11000.0, 0.9, 0.9),
    (15000.0, 1.6, 1.0),
    (3000.0, 0.5, 0.7),
    (8000.0, 1.2, 0.85),
    (0.0, 0.9, 0.9),
]


def _median_time(fn, repeats, inner=1):
    """The median CPU time [s] of this process over ``repeats`` calls of ``fn`` (``inner`` a
    repeat)."""
    times = []
    for _ in range(repeats):
        t = time.process_time()
        for _ in range(inner):
            fn()
        times.append((time.process_time() - t) / inner)
    return statistics.median(times)


_LOOP_CODE = (
    "from turbotrack.simulation import load_scenario, run_scenario; "
    "r = run_scenario(load_scenario('P1').with_changes(duration_s=1.0), loop='compiled'); "
    "assert r.meta['loop'] == 'compiled'"
)


def bench_compile(loop: bool = False) -> float:
    """Seconds to import, size the engine and trim one point with an empty numba cache (with
    ``loop``: to run one second of P1 in the compiled loop)."""
    code = "from turbotrack import EngineModel; e = EngineModel(); e.trim(5000.0, 0.8, n1=0.9)"
    if loop:
        code = _LOOP_CODE
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], env=env, check=True)
        return time.perf_counter() - t


def bench_trim(repeats: int = 5) -> dict:

    engine = EngineModel()

    with WarningLog():  # the off-map warnings of the cold points are not the figure
        for alt, mach, n1 in _COLD_POINTS:  # warm-up (compile or load from cache)
            engine.trim(alt, mach, n1=n1)

        def cold():
            for alt, mach, n1 in _COLD_POINTS:
                engine.trim(alt, mach, n1=n1)

        cold_s = _median_time(cold, repeats) / len(_COLD_POINTS)
        base = engine.trim(5000.0, 0.8, n1=0.9)
        neighbours = [0.9 + 0.002 * k for k in range(1, 11)]

        def warm():
            for n1 in neighbours:
                engine.trim(5000.0, 0.8, n1=n1, guess=base)

        warm_s = _median_time(warm, repeats) / len(neighbours)
    return {"trim_cold_ms": round(cold_s * 1e3, 4), "trim_warm_us": round(warm_s * 1e6, 2)}


def bench_transient(
    repeats: int = 5, steps: int = 2000, engine: str | None = None, method: str | None = None
) -> dict:
    """One 0.02 s step of the engine model alone, during a throttle transient (fuel stepping
    between two levels every 1 s so the matching always has work to do). ``engine``: a packaged
    name (default the reference engine, the onboard model's cost); ``method`` the integrator
    (default the step's default, :data:`turbotrack.engine.tstep.DEFAULT_METHOD`)."""
    engine = EngineModel(engine)
    p = engine.trim(0.0, 0.0, n1=0.95)
    sim = TransientEngine(engine, p, **({"method": method} if method else {}))
    wf_lo, wf_hi = p.WF, 1.1 * p.WF
    for _ in range(100):
        sim.advance()

    def run(count=False):
        nev = 0
        for k in range(steps):
            if k % 50 == 0:
                sim.set_inputs(wf=wf_hi if (k // 50) % 2 == 0 else wf_lo)
            sim.advance()
            if count:
                nev += sim.last_evaluations
        return nev

    per_step = _median_time(run, repeats) / steps
    # the evaluations counted in one more pass of the same staircase, outside the timed ones
    # (reading them inside added about 0.25 us, 3 %, to a step: the read and the sum, timed in a
    # function call, 0.30 us)
    return {
        "step_us": round(per_step * 1e6, 2),
        "engine_realtime_factor": round(sim.dt / per_step, 1),
        "step_evaluations": round(run(count=True) / steps, 3),
    }


def bench_accuracy(short: bool = False) -> dict:
    """The step's integration error next to its speed: the worst relative Fn and N errors over
    the reference transients of :mod:`turbotrack.engine.step_accuracy` (against the same model at
    dt / 16) and the worst departure of a held trim, with the default integrator; and the worst
    relative Fn error of the closed loop (scenario P5's first 8 s under its speed control)."""
    from .engine import step_accuracy
    from .engine.tstep import DEFAULT_METHOD

    r = step_accuracy.measure_errors(short=short)
    closed = step_accuracy.closed_loop_error("P5", 8.0, method=DEFAULT_METHOD)
    budget = step_accuracy.BUDGET
    return {
        "step_error_fn": float(f"{r['max_fn']:.3g}"),
        "step_error_n": float(f"{r['max_n']:.3g}"),
        "step_error_steady": float(f"{r['max_steady']:.3g}"),
        "step_error_closed_loop_fn": float(f"{closed['fn']:.3g}"),
        "step_within_budget": r["within_budget"]
        and closed["fn"] <= budget["fn"]
        and closed["n"] <= budget["n"],
    }


def bench_loop(repeats: int = 3) -> dict:
    """The whole loop of scenario P1: the real engine, sensors, the baseline control, and both
    filters side by side (KTF: nominal + onboard model; CTF: onboard model), 30 simulated s;
    in the compiled loop (the figure) and in the Python loop (what a plug-in estimator runs in:
    ``loop_realtime_factor_python``)."""

    engine = EngineModel()
    res = {}
    for loop, key in (
        ("compiled", "loop_realtime_factor"),
        ("python", "loop_realtime_factor_python"),
    ):
        for _ in range(3):  # warm-up (loads, caches, first calls)
            run_scenario("P1", engine, loop=loop)
        rts = [
            run_scenario("P1", engine, loop=loop).meta["realtime_factor"] for _ in range(repeats)
        ]
        res[key] = round(statistics.median(rts), 1)
    return res


def bench_montecarlo(runs: int = 8, workers: int = 2) -> dict:
    """60 s scenario runs per minute with the batch engine: scenario B4 (both filters, 0.5 %
    sensor noise) over ``runs`` seeds on ``workers`` processes (their start-up included)."""
    from .batch import MonteCarloSpec, run_montecarlo  # batch: pandas and pyarrow, heavy

    with tempfile.TemporaryDirectory() as tmp:
        s = run_montecarlo(
            MonteCarloSpec("B4", runs=runs, seed=1, scatter=0.005, workers=workers), tmp
        )
    return {"montecarlo_runs_per_min": round(s["runs_per_min"], 1)}


def run_benchmarks(repeats: int = 5, compile_time: bool = True, paper: bool = True) -> dict:
    """All benchmark figures as a dict (units in the key names)."""
    res = {}
    if compile_time:
        res["compile_s"] = round(bench_compile(), 3)
        res["compile_loop_s"] = round(bench_compile(loop=True), 3)
    res.update(bench_trim(repeats))
    res.update(bench_transient(repeats))
    res.update(bench_accuracy())
    # the reference integrator (Heun, by name) next to the default's cost
    ref = bench_transient(repeats, method="heun")
    res["step_us_heun"] = ref["step_us"]
    res["step_evaluations_heun"] = ref["step_evaluations"]
    # the one-evaluation step (lin1, by name: inside the error budget, not the default)
    one = bench_transient(repeats, method="lin1")
    res["step_us_lin1"] = one["step_us"]
    res["step_evaluations_lin1"] = one["step_evaluations"]
    # the real engine with every effect on (heat-soak states, Reynolds, bleed, cooling ...)
    res["real_engine_step_us"] = bench_transient(repeats, engine="reference-real")["step_us"]
    res.update(bench_loop(max(1, repeats)))
    res.update(bench_montecarlo())
    if paper:
        res["paper_study_s"] = round(study_paper.bench_paper(), 2)
    return res
