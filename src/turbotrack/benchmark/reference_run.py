"""A benchmark run's real engine against its reference solution (issue 22's budget on the
benchmark's own runs, not only on the reference transients of
:mod:`turbotrack.engine.step_accuracy`): the run's scenario (fleet case, drawn engine,
production sensors, informed onboard models) without its estimators (they do not act on the
engine), with the given step, against Heun at dt / REF_SUBSTEPS.

Two references. :func:`reference_error`: the whole closed loop run again at the fine step; the
control then sees the fine step's sensors, so where it switches (a limiter, a schedule's
corner) the two runs can part far beyond the step's own error. :func:`replay_error`: the same
engine driven open loop by the run's own recorded inputs at the fine step
(:func:`turbotrack.simulation.replay.replay_engine`): the integration's error alone. Measured on
test engines 0-499, all ten fleet cases (5000 runs, release 0.3 after tstep.STATUS_RETAKE and
the refresh's base at x): 4 runs over the budget in closed loop (77 before those two changes),
the worst the PLA transient's engine 19 (1.3e-2 of thrust) and the Mach sweep's 407 (1.7e-2);
replayed open loop they are 3.4e-5 and 4.1e-6 (the control's branch, not the step), and 154
replayed runs (those four and 150 drawn at random) stay below 4.5e-5."""

from __future__ import annotations

import numpy as np

from ..engine import step_accuracy as A
from ..engine import tstep
from ..engine.definition import load_engine
from ..simulation.replay import replay_engine
from . import evaluate as E
from . import runs as R
from .draw import draw_engine
from .prior import load_prior
from .suites import suite_cases


def _scenario(case_index: int, engine: int, split: str, substeps: int = 1):
    """(scenario without estimators, real engine, onboard model, case) of the fleet run."""
    pri = load_prior(None)
    case = suite_cases("fleet")[case_index]
    names = load_engine("reference-real").arch.health_names
    draw = draw_engine(pri, split, E.DEFAULT_SEED, engine, names)
    real, onb = R._models(case, "informed")
    sc = R.fleet_scenario(
        case, draw, E.sensor_names("production"), E.estimator_tables(("CTF",)), real, pri
    )
    return sc.with_changes(estimators=(), substeps=substeps), real, onb, case


def _results(sc, real, onb, case, engine: int, method: str | None):
    """The run's results with the real engine's step ``method`` (default the step's default)."""
    keep = tstep.DEFAULT_METHOD
    tstep.DEFAULT_METHOD = method or keep  # read when the runner makes the engine
    try:
        res, err = R._run(sc, real, onb)
    finally:
        tstep.DEFAULT_METHOD = keep
    if res is None or isinstance(res, Exception):
        raise RuntimeError(f"fleet case {case.id}, engine {engine}: {err}")
    return res


def _worst(run: dict, ref: dict) -> dict:
    """The worst relative errors of Fn, N1, N2 (fn, n1, n2) and the time of the thrust's (t_fn)."""
    out = {}
    for k in ("Fn", "N1", "N2"):
        d = np.abs(np.asarray(run[k], float) - ref[k]) / np.abs(ref[k])
        out[k.lower()] = float(np.max(d))
        if k == "Fn":
            out["t_fn"] = float(np.asarray(run["t"], float)[int(np.argmax(d))])
    return out


def engine_trajectory(
    case_index: int, engine: int, split: str = "test", method: str | None = None, substeps: int = 1
) -> dict:
    """t, Fn, N1, N2 and evaluations of fleet case ``case_index``'s run on ``split`` engine
    ``engine``, the real engine's step ``method`` (default the step's default) at ``substeps``."""
    sc, real, onb, case = _scenario(case_index, engine, split, substeps)
    res = _results(sc, real, onb, case, engine, method)
    return {k: np.asarray(res[k], float) for k in ("t", "Fn", "N1", "N2", "evaluations")}


def reference_error(case_index: int, engine: int, split: str = "test", **step) -> dict:
    """The worst relative errors (fn, n1, n2) of the run against the whole closed loop run with
    Heun at dt / REF_SUBSTEPS, and the time of the worst thrust error (t_fn)."""
    run = engine_trajectory(case_index, engine, split, **step)
    ref = engine_trajectory(case_index, engine, split, method="heun", substeps=A.REF_SUBSTEPS)
    return _worst(run, ref)


def replay_error(
    case_index: int, engine: int, split: str = "test", method: str | None = None
) -> dict:
    """The worst relative errors (fn, n1, n2; t_fn) of the run (the real engine's step
    ``method``, default the step's default) against the same engine driven open loop by the
    run's own inputs with Heun at dt / REF_SUBSTEPS: the integration's error alone."""
    sc, real, onb, case = _scenario(case_index, engine, split)
    res = _results(sc, real, onb, case, engine, method)
    ref = replay_engine(sc, real, res, onboard=onb, method="heun", substeps=A.REF_SUBSTEPS)
    return _worst({k: res[k] for k in ("t", "Fn", "N1", "N2")}, ref)


__all__ = ["engine_trajectory", "reference_error", "replay_error"]
