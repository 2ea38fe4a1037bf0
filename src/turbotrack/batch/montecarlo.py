"""Monte Carlo runs of a scenario over sensor-noise seeds and fleet-to-fleet health scatter (B4).

Run i draws, from its own child of one ``numpy.random.SeedSequence(seed)``:

- a sensor-noise seed (the scenario's noise kind and amplitude, or ``noise``/``amplitude``);
- an initial health deviation of the "real" engine: each of the 8 modifiers normal with standard
  deviation ``scatter`` (a fleet of engines that left the factory slightly different), clipped to
  +-3 sigma. The estimators start from the healthy model, as they would on a new engine.

The runs are spread over ``workers`` processes (each builds its engine model once) and their
summaries are streamed to ``OUT/runs.csv`` as they finish, so a run of 10 000 never holds its
results in memory; ``OUT/summary.json`` gets the seeds, the settings and the distribution of the
final thrust errors. A run that fails is recorded with its error and the batch goes on.
"""

from __future__ import annotations

import logging
import csv
import json
import math
import os
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ..engine.definition import load_engine
from ..errors import EngineDefinitionError, TurbotrackError
from ..simulation.health_profiles import HealthProfile
from ..simulation.scenario import ScenarioError, load_scenario, retarget

_log = logging.getLogger(__name__)

_WORKER = {}


@dataclass(frozen=True)
class MonteCarloSpec:
    """What to run: a scenario (path or packaged name), how many runs, the master seed, the health
    scatter [fraction, 1 sigma], the sensor noise (None keeps the scenario's), worker processes."""

    scenario: str
    runs: int = 100
    seed: int = 0
    scatter: float = 0.0
    noise: str | None = None
    amplitude: float | None = None
    workers: int = 2
    engine: str | None = None  # packaged engine or definition file (None: the scenario's)

    def validate(self):
        if not isinstance(self.runs, int) or not 1 <= self.runs <= 1_000_000:
            raise ScenarioError(f"runs = {self.runs!r} must be an integer in [1, 1000000]")
        if not (isinstance(self.scatter, (int, float)) and 0.0 <= self.scatter <= 0.05):
            raise ScenarioError(f"scatter = {self.scatter!r} must be in [0, 0.05] (1 sigma)")
        if not isinstance(self.workers, int) or not 1 <= self.workers <= 256:
            raise ScenarioError(f"workers = {self.workers!r} must be an integer in [1, 256]")
        if self.amplitude is not None and not 0.0 <= self.amplitude <= 0.5:
            raise ScenarioError(f"amplitude = {self.amplitude!r} must be in [0, 0.5]")
        if (
            not isinstance(self.seed, int)
            or isinstance(self.seed, bool)
            or not 0 <= self.seed < 2**63
        ):
            raise ScenarioError(f"seed = {self.seed!r} must be an integer in [0, 2^63)")
        if self.noise == "none" and self.amplitude:
            raise ScenarioError(
                f"amplitude = {self.amplitude!r} with noise = 'none' would be "
                "ignored: drop one of them"
            )
        sc = load_scenario(self.scenario)  # rejects an invalid scenario before anything runs
        try:
            load_engine(self.engine if self.engine is not None else sc.engine)
        except EngineDefinitionError as exc:
            raise ScenarioError(f"engine: {exc}") from None

    def health_names(self) -> tuple:
        sc = load_scenario(self.scenario)
        return load_engine(self.engine if self.engine is not None else sc.engine).arch.health_names


def _draws(spec: MonteCarloSpec):
    """Per run: (index, noise seed, initial health dict) from the master seed."""
    names = spec.health_names()
    for i, child in enumerate(np.random.SeedSequence(spec.seed).spawn(spec.runs)):
        rng = np.random.default_rng(child)
        noise_seed = int(rng.integers(0, 2**31 - 1))
        h = {}
        if spec.scatter > 0:
            d = np.clip(
                rng.normal(0.0, spec.scatter, len(names)), -3 * spec.scatter, 3 * spec.scatter
            )
            h = {n: float(v) for n, v in zip(names, d)}
        yield i, noise_seed, h


def _init_worker(scenario, engine=None):
    from ..engine.model import EngineModel

    sc = load_scenario(scenario)
    model = EngineModel(engine if engine is not None else sc.engine)
    _WORKER["engine"] = model
    _WORKER["scenario"] = retarget(sc, model) if engine is not None else sc


def _one(args):
    """Run one draw in a worker; returns its summary row."""
    from ..simulation.runner import SimulationError, run_scenario

    i, noise_seed, health, noise, amplitude = args
    sc = _WORKER["scenario"]
    sens = sc.sensors
    sens = replace(
        sens,
        noise=noise or sens.noise,
        seed=noise_seed,
        amplitude=sens.amplitude if amplitude is None else amplitude,
    )
    init = dict(sc.health.initial)
    for k, v in health.items():
        init[k] = init.get(k, 0.0) + v
    sc = sc.with_changes(
        sensors=sens, health=HealthProfile(init, sc.health.events, sc.health.names)
    )
    row = {"run": i, "noise_seed": noise_seed, **{f"h_{k}": v for k, v in health.items()}}
    t = time.perf_counter()
    try:
        res = run_scenario(sc, _WORKER["engine"])
        row["error"] = ""
    except SimulationError as exc:
        res, row["error"] = exc.results, str(exc)
    except TurbotrackError as exc:
        row["error"], res = str(exc), None
    row["wall_s"] = time.perf_counter() - t
    if res is not None and res.n > 50 and not row["error"]:
        tt = res["t"]
        last = tt >= tt[-1] - 1.0 + 1e-9
        row["Fn_true_N"] = float(np.mean(res["Fn"][last]))
        for est in sc.estimators:
            e = 100.0 * (res["Fn_" + est.name] - res["Fn"]) / res["Fn"]
            row[f"{est.name}_final_error_pct"] = float(np.mean(e[last]))
            row[f"{est.name}_peak_error_pct"] = float(np.max(np.abs(e[tt >= 1.0])))
    return row


def _columns(sc, names):
    cols = ["run", "noise_seed", "error", "wall_s", "Fn_true_N"]
    cols += [f"h_{n}" for n in names]
    for est in sc.estimators:
        cols += [f"{est.name}_final_error_pct", f"{est.name}_peak_error_pct"]
    return cols


def run_montecarlo(spec: MonteCarloSpec, out_dir, progress=None) -> dict:
    """Run the batch; stream ``runs.csv`` into ``out_dir``; return (and write) the summary."""
    spec.validate()
    from ..simulation.files import output_folder

    with output_folder(out_dir) as out:
        return _run(spec, out, progress)


def _run(spec, out, progress):
    from ..simulation.files import write_text

    sc = load_scenario(spec.scenario)
    cols = _columns(sc, spec.health_names())
    jobs = ((i, s, h, spec.noise, spec.amplitude) for i, s, h in _draws(spec))
    finals = {est.name: [] for est in sc.estimators}
    failed = 0
    t0 = time.perf_counter()
    with open(out / "runs.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        if spec.workers == 1:
            _init_worker(spec.scenario, spec.engine)
            rows = map(_one, jobs)
            pool = None
        else:
            import multiprocessing as mp

            pool = mp.get_context("spawn" if os.name == "nt" else "fork").Pool(
                spec.workers, initializer=_init_worker, initargs=(spec.scenario, spec.engine)
            )
            rows = pool.imap_unordered(_one, jobs, chunksize=1)
        try:
            for k, row in enumerate(rows, 1):
                w.writerow(row)
                if row["error"]:
                    failed += 1
                for name in finals:
                    v = row.get(f"{name}_final_error_pct")
                    if v is not None:
                        finals[name].append(v)
                if progress is not None:
                    progress(k)
        finally:
            if pool is not None:
                pool.close()
                pool.join()
    wall = time.perf_counter() - t0
    summary = {
        "spec": asdict(spec),
        "scenario": sc.name,
        "duration_s": sc.duration_s,
        "runs": spec.runs,
        "failed": failed,
        "wall_s": wall,
        "runs_per_min": 60.0 * spec.runs / wall if wall > 0 else math.nan,
        "final_error_pct": {name: _stats(v) for name, v in finals.items()},
    }
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


def _stats(v):
    if not v:
        return {}
    a = np.asarray(v)
    return {
        "n": int(a.size),
        "mean": float(a.mean()),
        "std": float(a.std(ddof=1)) if a.size > 1 else 0.0,
        "p05": float(np.percentile(a, 5)),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max_abs": float(np.max(np.abs(a))),
    }


def montecarlo_command(
    scenario,
    runs,
    seed=0,
    scatter=0.0,
    noise=None,
    amplitude=None,
    workers=2,
    out_dir=None,
    progress=True,
    stream=None,
    engine=None,
) -> int:
    """What ``turbotrack montecarlo SCENARIO --runs N ...`` does."""
    import sys
    from ..simulation.progress import ProgressBar

    stream = stream or sys.stderr
    spec = MonteCarloSpec(scenario, runs, seed, scatter, noise, amplitude, workers, engine)
    try:
        spec.validate()
    except ScenarioError as exc:
        _log.error(f"turbotrack montecarlo: error: {exc}")
        return 2
    out = Path(out_dir) if out_dir else Path("turbotrack-out") / "montecarlo"
    bar = ProgressBar(runs, "montecarlo", enabled=progress)
    s = run_montecarlo(spec, out, bar.update)
    bar.close()
    for name, st in s["final_error_pct"].items():
        if st:
            _log.error(
                f"  {name}: final thrust error mean {st['mean']:+.4f} %, std {st['std']:.4f} %, "
                f"5-95 % [{st['p05']:+.4f}, {st['p95']:+.4f}] %"
            )
    _log.info(
        f"turbotrack montecarlo: {runs} runs ({s['failed']} failed) in {s['wall_s']:.1f} s "
        f"({s['runs_per_min']:.0f} runs/min); wrote {out}"
    )
    return 0
