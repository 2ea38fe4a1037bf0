"""Monte Carlo runs of a scenario over sensor-noise seeds and fleet-to-fleet health scatter (B4).

Run i draws, from the i-th child of one ``numpy.random.SeedSequence(seed)``:

- a sensor-noise seed (the scenario's noise kind and amplitude, or ``noise``/``amplitude``);
- an initial health deviation of the "real" engine: each modifier normal with standard
  deviation ``scatter`` (a fleet of engines that left the factory slightly different), clipped to
  +-3 sigma. The estimators start from the healthy model, as they would on a new engine.

The runs are tasks on a Dask cluster (:mod:`.cluster`); each worker builds its engine model once.
Every finished run is written at once to the dataset under ``OUT/runs`` (:mod:`.dataset`);
``OUT/runs.csv`` and ``OUT/summary.json`` (the settings, the counts and the distribution of the
final thrust errors) are rebuilt from it. A run that fails is recorded with its error and the
batch goes on; ``OUT/batch.json`` records what the batch is, so ``--resume`` finishes that batch
and no other.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ..engine.definition import load_engine
from ..errors import EngineDefinitionError, TurbotrackError
from ..simulation.health_profiles import HealthProfile
from ..simulation.scenario import ScenarioError, load_scenario, retarget
from ..study.metrics import finite_or_none
from .dataset import RunDataset
from .results import MAX_ERROR_CHARS, RefusedResults
from ..engine.model import EngineModel
from ..simulation.runner import SimulationError, run_scenario
from .identity import engine_sha256, scenario_sha256
from ..safe_io import loads_json, read_text
from .identity import batch_id
from ..simulation.files import write_text
from ..errors import Interrupted
from ..simulation.files import output_folder
from .cluster import check_scheduler
from .cluster import dask_client, interrupt_on_sigterm
from dask.distributed import as_completed
from .results import MAX_RESULT_BYTES, ResultRefused, check_row, plain_task, refusal, unpack
from .plain import encode
from .series import MAX_SERIES_BYTES, SERIES_KEY, SeriesStore, series_keeper
from ..simulation.files import atomic_path
from ..simulation.progress import ProgressBar
from .cluster import ClusterError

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
    series: bool = False  # keep each run's time series too (OUT/series, :mod:`.series`)

    def validate(self):
        if not isinstance(self.runs, int) or not 1 <= self.runs <= 1_000_000:
            raise ScenarioError(f"runs = {self.runs!r} must be an integer in [1, 1000000]")
        if not (isinstance(self.scatter, (int, float)) and 0.0 <= self.scatter <= 0.05):
            raise ScenarioError(f"scatter = {self.scatter!r} must be in [0, 0.05] (1 sigma)")
        if not isinstance(self.series, bool):
            raise ScenarioError(f"series = {self.series!r} must be true or false")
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


def draw(spec: MonteCarloSpec, i: int, names) -> tuple:
    """Run ``i``'s (noise seed, initial health dict): from the i-th child of
    ``SeedSequence(seed)`` (the child ``spawn`` would give), so a run's draw does not depend on
    which runs are done, in what order, or on how many workers."""
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(i,)))
    noise_seed = int(rng.integers(0, 2**31 - 1))
    h = {}
    if spec.scatter > 0:
        d = np.clip(rng.normal(0.0, spec.scatter, len(names)), -3 * spec.scatter, 3 * spec.scatter)
        h = {n: float(v) for n, v in zip(names, d)}
    return noise_seed, h


def _worker_state(scenario, engine):
    """The engine model and scenario of this worker process, built once per (scenario, engine)."""
    key = (scenario, engine)
    if key not in _WORKER:
        sc = load_scenario(scenario)
        model = (
            EngineModel(engine)
            if engine is not None
            else EngineModel(sc.engine, effects=sc.real_effects)  # the scenario's real engine
        )
        _WORKER[key] = (model, retarget(sc, model) if engine is not None else sc)
    return _WORKER[key]


def run_one(scenario, engine, i, noise_seed, health, noise, amplitude, series=False) -> dict:
    """One run of the batch (a task on a worker): its summary row (with ``series``, the run's
    time series too, as plain data under :data:`.series.SERIES_KEY`). A run that fails is a row
    with its error; it does not raise."""

    model, sc = _worker_state(scenario, engine)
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
        res = run_scenario(sc, model)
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
    row["status"] = "failed" if row["error"] else "ok"
    if series and res is not None and res.n:
        row[SERIES_KEY] = encode(res)
    return row


def _columns(sc, names):
    cols = ["run", "noise_seed", "status", "error", "wall_s", "Fn_true_N"]
    cols += [f"h_{n}" for n in names]
    for est in sc.estimators:
        cols += [f"{est.name}_final_error_pct", f"{est.name}_peak_error_pct"]
    return cols


# what must agree between a batch and its resumption (workers and scheduler may differ)
_BATCH_KEYS = ("scenario", "runs", "seed", "scatter", "noise", "amplitude", "engine")


def batch_description(spec: MonteCarloSpec, sc) -> dict:
    """What batch.json records: the settings that make the batch and the sha256 of its
    scenario and engine definitions (content, not paths)."""

    mine = {k: getattr(spec, k) for k in _BATCH_KEYS}
    if spec.series:  # recorded only when on: a batch of 0.2 resumes as it was
        mine["series"] = True
    mine["scenario_sha256"] = scenario_sha256(spec.scenario)
    mine["engine_sha256"] = engine_sha256(spec.engine if spec.engine is not None else sc.engine)
    return mine


def check_batch(out: Path, mine: dict, resume: bool, ds: RunDataset, runs: int | None = None):
    """The run ids already done in ``out`` for the batch described by ``mine`` (what must agree
    between a batch and its resumption, the hashes of its definitions included), and sets the
    dataset's identity. A folder that holds another batch (the changed hashes named), finished
    runs without ``resume``, or ``resume`` with no batch, is an error naming what to do. On
    ``resume`` every part is verified (:meth:`.RunDataset.verify`, ``runs`` the batch's size):
    a bad one is moved aside and its run counted missing, a stray one reported and ignored.
    Writes nothing else (see :func:`claim_batch`)."""

    meta = out / "batch.json"
    ds.identity = batch_id(mine)
    done = ds.done()
    if meta.exists():
        try:
            theirs = loads_json(read_text(meta, limit=1_000_000))
        except (OSError, ValueError) as exc:
            raise ScenarioError(
                f"{meta}: not a batch description ({getattr(exc, 'strerror', None) or exc}): "
                "choose another --out"
            ) from None
        if theirs != mine:
            theirs = theirs if isinstance(theirs, dict) else {}
            diff = [k for k in mine if theirs.get(k) != mine[k]]
            hashes = [
                f"{k[:-7]} definition changed (sha256 {str(theirs.get(k))[:16]} in batch.json, "
                f"{mine[k][:16]} now)"
                for k in diff
                if k.endswith("_sha256")
            ]
            raise ScenarioError(
                f"{out} holds another batch (it differs in {', '.join(diff) or 'its keys'}"
                + (f"; {'; '.join(hashes)}" if hashes else "")
                + "): choose another --out, or run that batch's command with --resume"
            )
    if done and not resume:
        raise ScenarioError(
            f"{out} already holds {len(done)} finished runs of this batch: add --resume to run "
            "only the missing ones, or choose another --out"
        )
    if resume and not meta.is_file():
        raise ScenarioError(f"--resume: {out} holds no batch to resume (no batch.json)")
    if resume:
        done, rejected, stray = ds.verify(runs if runs is not None else mine["runs"])
        for name, why in rejected:
            _log.warning(f"--resume: {name}: {why}: moved to runs/rejected/, its run is redone")
        for name, why in stray:
            _log.warning(f"--resume: {name}: {why}: ignored")
    return done


def claim_batch(out: Path, mine: dict, ds: RunDataset) -> None:
    """Write ``batch.json`` and create the dataset folder (once the cluster is up)."""

    ds.prepare()
    write_text(out / "batch.json", json.dumps(mine, indent=2) + "\n")


def batch_command(label: str, bar, fn):
    """Run ``fn()`` for a batch command: (result, 0); (None, 130) when interrupted (what
    finished is kept; the message says how to resume); (None, 2) for bad input. The progress
    bar is closed in every case."""

    try:
        return fn(), 0
    except Interrupted as exc:
        _log.error(f"turbotrack {label}: {exc}")
        return None, 130
    except (ScenarioError, RefusedResults) as exc:
        _log.error(f"turbotrack {label}: error: {exc}")
        return None, 2
    finally:
        bar.close()


def run_montecarlo(
    spec: MonteCarloSpec,
    out_dir,
    progress=None,
    *,
    resume: bool = False,
    scheduler=None,
    tls=None,
) -> dict:
    """Run the batch on a Dask cluster (a LocalCluster of ``spec.workers`` processes, or the
    scheduler at ``scheduler``); every finished run goes to the dataset under ``out_dir`` at
    once; ``runs.csv`` and ``summary.json`` are rebuilt from it at the end. ``resume`` runs only
    the missing run ids. An interrupt (SIGINT, SIGTERM) cancels what runs, keeps what finished,
    writes the summary (``completed: false``) and raises
    :class:`~turbotrack.errors.Interrupted`. Results a worker sends that are not valid rows are
    refused (not written; the summary lists them) and raise :class:`.results.RefusedResults`
    once the outputs are written. ``scheduler`` is checked first (``tls``: its certificate
    files, :class:`.cluster.TLSFiles`)."""

    check_scheduler(scheduler, tls)
    spec.validate()
    with output_folder(out_dir) as out:
        return _run(spec, out, progress, resume, scheduler, tls)


def _run(spec, out, progress, resume, scheduler, tls=None):

    sc = load_scenario(spec.scenario)
    names = spec.health_names()
    ds = RunDataset(out, _columns(sc, names))
    mine = batch_description(spec, sc)
    done = check_batch(out, mine, resume, ds, spec.runs)
    store = SeriesStore(out, ds.identity) if spec.series else None
    if store is not None:
        for i in sorted(done):
            why = store.check(i)
            if why is not None:  # its summary row stands alone: the run is done again
                ds.reject(i, why)
                done.discard(i)
    missing = (i for i in range(spec.runs) if i not in done)
    n_done0 = len(done)
    ok = 0
    t0 = time.perf_counter()
    interrupted = None
    refused = []
    if progress is not None:
        progress(n_done0)
    with interrupt_on_sigterm():
        try:
            with dask_client(spec.workers, scheduler, plain=True, tls=tls) as client:
                claim_batch(out, mine, ds)  # nothing is written before the cluster is up
                keep = None
                if store is not None:
                    store.prepare()
                    keep = series_keeper(store, *_worker_state(spec.scenario, spec.engine))
                window = 4 * max(spec.workers, len(client.scheduler_info()["workers"]) or 1)
                ok, _ = _drive(
                    client, spec, names, missing, window, ds, progress, n_done0, refused, keep
                )
        except KeyboardInterrupt:
            interrupted = Interrupted("interrupted")
    wall = time.perf_counter() - t0
    df = ds.read(spec.runs)
    summary = _summary(spec, sc, df, wall, ok, interrupted is None and len(df) == spec.runs)
    summary["refused"] = refused
    _write_outputs(out, df, summary)
    if refused and interrupted is None:
        raise RefusedResults(refused, spec.runs, out / "summary.json")
    if interrupted is not None:
        raise Interrupted(
            f"interrupted: {len(df)} of {spec.runs} runs kept in {out}; run the same command "
            "with --resume to finish the batch"
        )
    return summary


def _drive(client, spec, names, missing, window, ds, progress, n_done0, refused=None, keep=None):
    def task(i):
        noise_seed, h = draw(spec, i, names)
        base = {"run": i, "noise_seed": noise_seed, **{f"h_{k}": v for k, v in h.items()}}
        args = (spec.scenario, spec.engine, i, noise_seed, h, spec.noise, spec.amplitude)
        return run_one, args + ((True,) if keep is not None else ()), base

    return drive_batch(
        client,
        (task(i) for i in missing),
        window,
        ds,
        progress,
        n_done0,
        key=f"mc-{spec.seed}",
        refused=refused,
        keep=keep,
    )


def drive_batch(
    client, tasks, window, ds, progress=None, n_done0=0, key="run", refused=None, keep=None
):
    """Submit ``tasks`` ((function, args, base row) per run, base['run'] the run id) to
    ``client`` in a sliding window of ``window`` futures, and write each result row to the
    dataset ``ds`` as it comes back. Each task returns its row as msgpack bytes
    (:func:`.results.plain_task`); a row that is not plain data or not a valid result of the
    run asked (:func:`.results.check_row`) is refused: not written, logged with its reason and
    appended to ``refused`` as {"run", "reason"}. ``keep`` (:func:`.series.series_keeper`):
    the rows carry their run's time series, checked and written before the row. A task that
    fails (its worker lost too often) becomes a failed row from its base row. Returns (ok,
    failed) counts. On any exception (an interrupt, an output error) the outstanding futures
    are cancelled and it re-raises.

    A task may run several runs (``base`` a list of base rows, one per run, and its function
    returning ``{"rows": [row, ...]}`` in that order: :func:`run_several`), which saves the
    cluster's overhead per task; each row is still checked against its own base and written
    as its run's own part."""

    pending = {}
    ac = as_completed()
    refused = [] if refused is None else refused

    def submit(item):
        fn, args, base = item
        first = base[0]["run"] if isinstance(base, list) else base["run"]
        f = client.submit(plain_task, fn, *args, key=f"turbotrack-{key}-{first}", pure=False)
        pending[f.key] = base
        ac.add(f)

    def results(fut, bases):
        """[(base, row, exception)] of the task ``fut``'s runs."""
        many = isinstance(bases, list)
        limit = MAX_SERIES_BYTES if keep is not None else MAX_RESULT_BYTES
        try:
            raw = unpack(fut.result(), limit * len(bases) if many else limit)
            if not many:
                return [(bases, raw, None)]
            rows = raw.get("rows")
            if set(raw) != {"rows"} or not isinstance(rows, list) or len(rows) != len(bases):
                raise ResultRefused(f"not the rows of the {len(bases)} runs asked")
            bad = next((r for r in rows if not isinstance(r, dict)), None)
            if bad is not None:
                raise ResultRefused(f"a {type(bad).__name__}, not a row")
            return list(zip(bases, rows, [None] * len(rows)))
        except Exception as exc:  # noqa: BLE001 - checked per run below
            return [(b, None, exc) for b in (bases if many else [bases])]

    tasks = iter(tasks)
    for _ in range(window):
        item = next(tasks, None)
        if item is None:
            break
        submit(item)
    ok = failed = 0
    n = n_done0
    try:
        for fut in ac:
            for base, raw, exc in results(fut, pending.pop(fut.key)):
                row = None
                try:
                    if exc is not None:
                        raise exc
                    sent = raw.pop(SERIES_KEY, None)
                    row = check_row(raw, base, ds)
                    if keep is not None:
                        keep(base["run"], sent, row["status"] == "ok")
                except ResultRefused as exc2:
                    refused.append({"run": base["run"], "reason": str(exc2)})
                except Exception as exc2:  # noqa: BLE001 - a task that died (worker lost 3 times)
                    why = refusal(exc2)
                    if why is not None:
                        refused.append({"run": base["run"], "reason": why})
                    else:
                        msg = f"task failed: {type(exc2).__name__}: {exc2}"
                        row = {**base, "status": "failed", "error": msg[:MAX_ERROR_CHARS]}
                if row is None:
                    _log.error(
                        f"run {base['run']}: result refused: {refused[-1]['reason']} (not "
                        "written; --resume runs it again)"
                    )
                else:
                    ds.write(row)
                    if row.get("status") == "ok":
                        ok += 1
                    else:
                        failed += 1
                    n += 1
                    if progress is not None:
                        progress(n)
            item = next(tasks, None)
            if item is not None:
                submit(item)
    except BaseException:
        for f in list(ac.futures):
            f.cancel()
        raise
    return ok, failed


def run_several(items) -> dict:
    """The rows of several runs in one task (see :func:`drive_batch`): ``items`` a list of
    (function, args) whose results are the runs' rows, run in order on the worker."""
    return {"rows": [fn(*args) for fn, args in items]}


def _summary(spec, sc, df, wall, ok_now, completed) -> dict:
    okm = df["status"] == "ok"
    finals = {
        est.name: _stats(df.loc[okm, f"{est.name}_final_error_pct"].dropna().to_numpy())
        for est in sc.estimators
    }
    return {
        "spec": asdict(spec),
        "scenario": sc.name,
        "duration_s": sc.duration_s,
        "runs": spec.runs,
        "finished": int(len(df)),
        "failed": int((~okm).sum()),
        "completed": bool(completed),
        "wall_s": wall,
        "runs_this_session_ok": int(ok_now),
        "runs_per_min": 60.0 * ok_now / wall if wall > 0 else math.nan,
        "final_error_pct": finals,
    }


def _write_outputs(out, df, summary):

    with atomic_path(out / "runs.csv") as tmp:
        df.to_csv(tmp, index=False, float_format="%.10g")
    write_text(out / "summary.json", json.dumps(finite_or_none(summary), indent=2) + "\n")


def _stats(v):
    a = np.asarray(v, dtype=float)
    if a.size == 0:
        return {}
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
    engine=None,
    resume=False,
    scheduler=None,
    tls=None,
    series=False,
) -> int:
    """What ``turbotrack montecarlo SCENARIO --runs N ...`` does: 0 when every run finished,
    2 for bad input or an output that cannot be written, 130 when interrupted (what finished
    is kept; the message says how to resume). ``series``: keep each run's time series."""

    spec = MonteCarloSpec(
        scenario, runs, seed, scatter, noise, amplitude, workers, engine, series=series
    )
    try:
        check_scheduler(scheduler, tls)
        spec.validate()
    except (ScenarioError, ClusterError) as exc:
        _log.error(f"turbotrack montecarlo: error: {exc}")
        return 2
    out = Path(out_dir) if out_dir else Path("turbotrack-out") / "montecarlo"
    bar = ProgressBar(runs, "montecarlo", enabled=progress)
    s, code = batch_command(
        "montecarlo",
        bar,
        lambda: run_montecarlo(spec, out, bar.update, resume=resume, scheduler=scheduler, tls=tls),
    )
    if code:
        return code
    for name, st in s["final_error_pct"].items():
        if st:
            _log.info(
                f"  {name}: final thrust error mean {st['mean']:+.4f} %, std {st['std']:.4f} %, "
                f"5-95 % [{st['p05']:+.4f}, {st['p95']:+.4f}] %"
            )
    _log.info(
        f"turbotrack montecarlo: {s['finished']} runs ({s['failed']} failed) in "
        f"{s['wall_s']:.1f} s ({s['runs_per_min']:.0f} successful runs/min); wrote {out}"
    )
    return 0
