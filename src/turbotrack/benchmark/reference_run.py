"""A benchmark run's real engine against its reference solution (issue 22's budget on the
benchmark's own runs, not only on the reference transients of
:mod:`turbotrack.engine.step_accuracy`): the run's scenario (fleet case, drawn engine,
production sensors, informed onboard models) without its estimators (they do not act on the
engine), once with the given step and once with Heun at dt / REF_SUBSTEPS."""

from __future__ import annotations

import numpy as np

from ..engine import step_accuracy as A
from ..engine import tstep
from ..engine.definition import load_engine
from . import evaluate as E
from . import runs as R
from .draw import draw_engine
from .prior import load_prior
from .suites import suite_cases


def engine_trajectory(
    case_index: int, engine: int, split: str = "test", method: str | None = None, substeps: int = 1
) -> dict:
    """t, Fn, N1, N2 and evaluations of fleet case ``case_index``'s run on ``split`` engine
    ``engine``, the real engine's step ``method`` (default the step's default) at ``substeps``."""
    pri = load_prior(None)
    case = suite_cases("fleet")[case_index]
    names = load_engine("reference-real").arch.health_names
    draw = draw_engine(pri, split, E.DEFAULT_SEED, engine, names)
    real, onb = R._models(case, "informed")
    sc = R.fleet_scenario(
        case, draw, E.sensor_names("production"), E.estimator_tables(("CTF",)), real, pri
    )
    sc = sc.with_changes(estimators=(), substeps=substeps)
    keep = tstep.DEFAULT_METHOD
    tstep.DEFAULT_METHOD = method or keep  # read when the runner makes the engine
    try:
        res, err = R._run(sc, real, onb)
    finally:
        tstep.DEFAULT_METHOD = keep
    if res is None or isinstance(res, Exception):
        raise RuntimeError(f"fleet case {case.id}, engine {engine}: {err}")
    return {k: np.asarray(res[k], float) for k in ("t", "Fn", "N1", "N2", "evaluations")}


def reference_error(case_index: int, engine: int, split: str = "test", **step) -> dict:
    """The worst relative errors (fn, n1, n2) of the run against Heun at dt / REF_SUBSTEPS, and
    the time of the worst thrust error (t_fn)."""
    run = engine_trajectory(case_index, engine, split, **step)
    ref = engine_trajectory(case_index, engine, split, method="heun", substeps=A.REF_SUBSTEPS)
    out = {}
    for k in ("Fn", "N1", "N2"):
        d = np.abs(run[k] - ref[k]) / np.abs(ref[k])
        out[k.lower()] = float(np.max(d))
        if k == "Fn":
            out["t_fn"] = float(run["t"][int(np.argmax(d))])
    return out


__all__ = ["engine_trajectory", "reference_error"]
