"""``turbotrack evaluate`` / :func:`evaluate_benchmark` (``turbotrack.evaluate``): score
estimators side by side on the benchmark's suites, on a Dask cluster like ``montecarlo``.

Every case of the suites (:mod:`.suites`) runs on every engine of the fleet split (fleet and
faults cases; paper and effects cases on their one nominal engine), all estimators on the same
run (:mod:`.runs`). Run ``r`` is case ``r // engines``'s engine ``r % engines`` (cases with one
engine take one id each, in order): its draw depends only on the split, the seed and the engine
index (:mod:`.splits`, :mod:`.draw`), never on the workers or the order of completion. Every
finished run is one atomic Parquet part under ``OUT/runs`` (:mod:`turbotrack.batch.dataset`);
``--resume`` runs only the missing ones and a resumed evaluation equals an uninterrupted one.
A Dask task runs up to :data:`RUNS_PER_TASK` consecutive missing runs (:func:`runs_per_task`),
each still checked and written as its own part.
The leaderboard (:mod:`.leaderboard`) is rebuilt from the dataset at the end.

The limit of each fleet case (:func:`.runs.condition_limit`) and the estimators' cost are
tasks on the same cluster. Cost per sample: before the runs, one calibration task runs a 3 s
sea-level case (2 s with ``quick``) with no estimator and with each estimator alone, on a
worker; an estimator's cost is its added wall time per sample (the best of 3; 2 with
``quick``; null where it is below the timing noise), with the loop that ran it.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..engine.effects import EFFECTS, FIDELITY
from ..errors import Interrupted, ScenarioError
from .splits import DEFAULT_SEED, check_split, check_training
from .suites import CASE_SUITES, suite_cases

_log = logging.getLogger(__name__)

#: the packaged estimators (every one scored without --estimator): (kind, name)
PACKAGED = (
    ("KTF", "KTF"),
    ("CTF", "CTF"),
    ("KTF-opt", "KTF-opt"),
    ("CTF-opt", "CTF-opt"),
    ("EKF", "EKF"),
    ("prior_ekf", "prior_ekf"),
    ("turbotrack.estimation.open_model:OpenModel", "OpenModel"),
)
#: what the benchmark sets on a packaged estimator, by name (recorded in the leaderboard's
#: ``estimators`` tables): the EKF keeps the gain of its design point (``relin_s`` 0) instead
#: of redesigning it every second, which cost two thirds of its share of a run (measured: 0.25
#: against 0.08 CPU s for a 6 s fleet run with the EKF alone) for steady errors within a few
#: hundredths of a percent either way on the dev fleet; the prior EKF linearizes at the run's
#: initial point (a FADEC schedules its Jacobians with the operating point) instead of the
#: design point, measured on 20 dev engines (production sensors): the low-power descent's
#: coverage95 0.55 -> 0.93 and steady p95 1.39 -> 1.17 %, the other holds within a few
#: hundredths either way
BENCHMARK_SETTINGS = {"EKF": {"relin_s": 0.0}, "prior_ekf": {"design_point": "initial"}}
SENSOR_SUITES = ("paper", "production")
DEFAULT_ENGINES = 1000  # the test split of the leaderboard
#: the most runs one Dask task runs (consecutive run ids, mostly one case): the cluster's own
#: cost per task (scheduling, the result's round trip; measured about 15-20 ms of CPU a task
#: on the 2-core machine, against about 0.3 s a run) is paid once for them; each run keeps its
#: own part (:func:`turbotrack.batch.montecarlo.drive_batch`)
RUNS_PER_TASK = 8
QUICK_ENGINES = 2
_DEFAULT_OUT = Path("turbotrack-out") / "evaluate"


@dataclass(frozen=True)
class EvaluationSpec:
    """What an evaluation runs (see :func:`evaluate`)."""

    suites: tuple = ("fleet",)
    split: str = "test"
    seed: int = DEFAULT_SEED
    engines: int | None = None
    estimators: tuple = ()
    onboard: str = "informed"
    sensors: str = "paper"
    quick: bool = False
    workers: int = 2
    prior: str | None = None
    tables: tuple = field(default=(), compare=False)

    def n_engines(self) -> int:
        if self.engines is not None:
            return self.engines
        return QUICK_ENGINES if self.quick else DEFAULT_ENGINES


def estimator_tables(kinds) -> tuple:
    """The [[estimators]] tables of ``kinds`` (registered kinds or import paths; none: every
    packaged estimator), named by kind or class name (unique)."""
    from ..simulation.scenario import is_plugin

    if not kinds:
        return tuple({"kind": k, "name": n, **BENCHMARK_SETTINGS.get(n, {})} for k, n in PACKAGED)
    out, seen = [], set()
    packaged = dict(PACKAGED)
    for k in kinds:
        if not isinstance(k, str) or not k:
            raise ScenarioError(f"estimator {k!r}: give a kind (KTF, CTF, EKF) or pkg.mod:Class")
        name = packaged.get(k, k.rsplit(":", 1)[1] if is_plugin(k) else k)
        if name in seen:
            raise ScenarioError(f"estimator {k!r} is given twice")
        seen.add(name)
        out.append({"kind": k, "name": name, **BENCHMARK_SETTINGS.get(name, {})})
    return tuple(out)


def _validate(spec: EvaluationSpec):
    if not spec.suites or not isinstance(spec.suites, tuple):
        raise ScenarioError(
            f"suites = {spec.suites!r}: give one or more of {', '.join(CASE_SUITES)}"
        )
    for s in spec.suites:
        if s not in CASE_SUITES:
            raise ScenarioError(f"suite = {s!r} must be one of {', '.join(CASE_SUITES)}")
    if len(set(spec.suites)) != len(spec.suites):
        raise ScenarioError(f"suites = {list(spec.suites)}: a suite is given twice")
    check_split(spec.split, spec.seed, spec.n_engines())
    check_world(spec.onboard, spec.sensors)
    if isinstance(spec.workers, bool) or not isinstance(spec.workers, int):
        raise ScenarioError(f"workers = {spec.workers!r} must be an integer in [1, 256]")
    if not 1 <= spec.workers <= 256:
        raise ScenarioError(f"workers = {spec.workers!r} must be an integer in [1, 256]")


def sensor_names(suite: str) -> tuple:
    """The sensors of a sensor suite on the fleet's real engine (:mod:`.sensor_suites`)."""
    from ..engine.definition import load_engine
    from .runs import REAL_ENGINE
    from .sensor_suites import sensor_suite

    return sensor_suite(load_engine(REAL_ENGINE).arch, suite)


def check_world(onboard: str, sensors: str) -> None:
    """Refuse an onboard fidelity that is not one of ``FIDELITY`` or a sensor suite that is not
    one of :data:`SENSOR_SUITES` (the evaluation, the model-form measurement and the learned
    estimators' training take the same two choices)."""
    if onboard not in FIDELITY:
        raise ScenarioError(f"onboard = {onboard!r} must be one of {', '.join(FIDELITY)}")
    if sensors not in SENSOR_SUITES:
        raise ScenarioError(f"sensors = {sensors!r} must be one of {', '.join(SENSOR_SUITES)}")


def runs_per_task(missing: int, workers: int) -> int:
    """How many runs one task runs: :data:`RUNS_PER_TASK` where there are enough runs for every
    worker to have at least 16 tasks, fewer (down to one) in a small evaluation, so that the
    last tasks still spread over the workers."""
    return max(1, min(RUNS_PER_TASK, missing // (16 * max(1, workers))))


def plan(spec: EvaluationSpec):
    """(cases, [(case index, engine index)] in run order, health names, the real engine's
    configured effects)."""
    from ..engine.definition import load_engine
    from .runs import REAL_ENGINE, effects_known

    arch = load_engine(REAL_ENGINE).arch
    known = effects_known(spec.onboard)
    effects = [e for e in EFFECTS if e in arch.configured and e != "scatter" and e not in known]
    cases = []
    for s in spec.suites:
        cases += suite_cases(s, spec.quick, effects)
    n = spec.n_engines()
    runs = []
    for ci, c in enumerate(cases):
        runs += [(ci, i) for i in range(n if c.fleet else 1)]
    return cases, runs, arch.health_names


def calibrate(tables, onboard: str, sensors, quick: bool = False) -> dict:
    """The cost per sample [us] of each estimator alone and the loop that ran it (a task on a
    worker: see the module docstring)."""
    from .runs import _estimator_configs, _models, scenario_doc
    from .suites import BenchmarkCase
    from ..simulation.runner import run_scenario
    from ..simulation.scenario import parse_scenario

    dur, reps = (2.0, 2) if quick else (3.0, 3)
    case = BenchmarkCase("calibration", "fleet", "", duration_s=dur, profiles={"pla_deg": 70.0})
    real, onb = _models(case, onboard)
    sc = parse_scenario(scenario_doc(case, None, sensors, (), real.arch.health_names), "cal")

    def best(ests):
        walls = []
        loop = None
        for _ in range(reps):
            r = run_scenario(sc.with_changes(estimators=ests), real, onboard=onb)
            walls.append(r.meta["wall_s"] - r.meta.get("compile_s", 0.0))
            loop = r.meta["loop"]
        return min(walls), r.n, loop

    base, n, _ = best(())
    out = {}
    for cfg in _estimator_configs(tables):
        w, n, loop = best((cfg,))
        cost = 1e6 * (w - base) / n
        # below the timing noise of the run with none (a loaded machine): not resolved
        out[cfg.name] = {"cost_us_per_sample": cost if cost > 0 else None, "loop": loop}
    return out


def _check_calibration(raw, names) -> dict:
    from ..batch.results import unpack

    doc = unpack(raw)
    out = {}
    for n in names:
        v = doc.get(n)
        if not isinstance(v, dict) or v.get("loop") not in ("compiled", "python"):
            raise ScenarioError(f"calibration: no valid cost for estimator {n}")
        c = v.get("cost_us_per_sample")
        if c is not None and (
            isinstance(c, bool) or not isinstance(c, (int, float)) or not 0 < c < 1e9
        ):
            raise ScenarioError(f"calibration: cost of {n} is not a number")
        out[n] = {"cost_us_per_sample": None if c is None else float(c), "loop": v["loop"]}
    return out


def _check_limit(raw, cid) -> dict:
    """A limit task's answer checked: {"p95_pct": the prior's, "here_p95_pct": on the engines
    evaluated (None where not computed)}."""
    from ..batch.results import unpack

    d = unpack(raw)
    out = {}
    for k in ("p95_pct", "here_p95_pct"):
        v = d.get(k)
        if v is None and k == "here_p95_pct":
            out[k] = None
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < 100:
            raise ScenarioError(f"limit of {cid}: {k} is not a number in (0, 100) %")
        out[k] = float(v)
    return out


def evaluate_benchmark(
    suites=("fleet",),
    *,
    split: str = "test",
    seed: int = DEFAULT_SEED,
    engines: int | None = None,
    estimators=(),
    onboard: str = "informed",
    sensors: str = "paper",
    quick: bool = False,
    out=None,
    workers: int = 2,
    scheduler: str | None = None,
    resume: bool = False,
    progress=None,
    prior=None,
) -> dict:
    """Run the benchmark (see the module docstring) and return the leaderboard document (also
    written to ``out``: ``leaderboard.json``, ``.md``, ``.html``, ``runs/``, ``runs.csv``).

    ``suites``: names of :data:`.suites.CASE_SUITES`; ``split``: train | dev | test; ``seed``: the
    fleet's master seed; ``engines``: the fleet size (default 1000, ``quick`` 2);
    ``estimators``: kinds (KTF, CTF, EKF) or import paths ``pkg.mod:Class`` (none: every
    packaged estimator); ``onboard``: the onboard fidelity (lean | informed | full);
    ``sensors``: paper | production; ``quick``: a subset of each suite's cases;
    ``workers``/``scheduler``: the Dask cluster; ``resume``: finish the evaluation in ``out``;
    ``prior``: a fleet prior file (default the packaged one).

    Raises :class:`ScenarioError` for bad input (before anything runs) and
    :class:`~turbotrack.errors.Interrupted` when interrupted (what finished is kept)."""
    from ..batch.cluster import check_scheduler
    from ..plugins import allow
    from ..simulation.files import output_folder
    from ..simulation.scenario import is_plugin
    from ..estimation.base import estimator_class
    from .prior import load_prior

    if isinstance(suites, str):
        suites = (suites,)
    tables = estimator_tables(tuple(estimators or ()))
    spec = EvaluationSpec(
        tuple(suites),
        split,
        seed,
        engines,
        tuple(t["kind"] for t in tables),
        onboard,
        sensors,
        bool(quick),
        workers,
        None if prior is None else str(prior),
        tables,
    )
    _validate(spec)
    check_scheduler(scheduler)
    plugins = [t["kind"] for t in tables if is_plugin(t["kind"])]
    if plugins:  # named by the user in this call: allowed (here and on the local workers)
        allow(*plugins)
    for t in tables:
        try:
            cls = estimator_class(t["kind"])
        except Exception as exc:  # noqa: BLE001 - a plug-in's import error, one line
            raise ScenarioError(f"estimator {t['kind']!r}: {exc}") from None
        if {"fleet", "faults"} & set(spec.suites):
            check_training(cls, spec.split, spec.seed, spec.n_engines())
    pri = load_prior(prior)
    out_dir = Path(out) if out is not None else _DEFAULT_OUT
    with output_folder(out_dir) as folder:
        return _evaluate(spec, pri, folder, scheduler, resume, progress)


def _description(spec, pri) -> dict:
    from ..batch.identity import engine_sha256
    from .runs import REAL_ENGINE

    mine = {k: v for k, v in asdict(spec).items() if k not in ("workers", "tables")}
    mine.update(
        command="evaluate",
        suites=list(spec.suites),
        estimators=[dict(t) for t in spec.tables],
        engines=spec.n_engines(),
        prior=pri,
        engine_sha256=engine_sha256(REAL_ENGINE),
    )
    return json.loads(json.dumps(mine))


def _evaluate(spec, pri, out, scheduler, resume, progress):
    from ..batch.cluster import dask_client, interrupt_on_sigterm
    from ..batch.montecarlo import check_batch, claim_batch, drive_batch, run_several
    from ..batch.results import plain_task
    from ..simulation.files import atomic_path
    from .draw import draw_columns, draw_engine
    from .leaderboard import build_leaderboard, write_leaderboard
    from .runs import columns, condition_limit, run_benchmark_case
    from .traces import TracedDataset, envelopes, trace_columns

    cases, runs, names = plan(spec)
    n_runs = len(runs)
    est_names = [t["name"] for t in spec.tables]
    ds = TracedDataset(
        out, columns(est_names, draw_columns(names)), trace_columns(est_names, cases)
    )
    mine = _description(spec, pri)
    done = check_batch(out, mine, resume, ds, n_runs)
    sensors = __import__(__name__, fromlist=["x"]).sensor_names(spec.sensors)

    def task(r):
        ci, i = runs[r]
        case = cases[ci]
        draw = draw_engine(pri, spec.split, spec.seed, i, names) if case.fleet else None
        base = {"run": r, "case": ci, **(draw or {})}
        tables = spec.tables
        if spec.sensors != "paper" and case.paper is None:  # the estimators read the suite
            tables = tuple(dict(t, sensors=spec.sensors) for t in tables)
        args = (case, draw, base, sensors, tables, spec.quick, spec.onboard, pri)
        return run_benchmark_case, args, base

    missing = [r for r in range(n_runs) if r not in done]
    k = runs_per_task(len(missing), spec.workers)

    def group(rs):
        items = [task(r) for r in rs]
        if len(items) == 1:
            return items[0]
        return run_several, ([(fn, args) for fn, args, _ in items],), [b for _, _, b in items]

    tasks = (group(missing[j : j + k]) for j in range(0, len(missing), k))
    t0 = time.perf_counter()
    interrupted = False
    ok = 0
    refused = []
    cost, limits = {}, {}
    if progress is not None:
        progress(len(done))
    with interrupt_on_sigterm():
        try:
            with dask_client(spec.workers, scheduler, plain=True) as client:
                claim_batch(out, mine, ds)
                fut = client.submit(
                    plain_task,
                    calibrate,
                    spec.tables,
                    spec.onboard,
                    sensors,
                    spec.quick,
                    pure=False,
                )
                # the limit over the prior, and the limit's estimator on the engines evaluated
                # (the sample's own p95: a ratio to it takes the sampling out)
                draws = [
                    draw_engine(pri, spec.split, spec.seed, i, names)
                    for i in range(spec.n_engines())
                ]
                lim_futs = {
                    c.id: client.submit(
                        plain_task, condition_limit, c, sensors, pri, draws, pure=False
                    )
                    for c in cases
                    if c.suite == "fleet"
                }
                t_runs = time.perf_counter()
                window = 4 * max(spec.workers, len(client.scheduler_info()["workers"]) or 1)
                ok, _ = drive_batch(
                    client,
                    tasks,
                    window,
                    ds,
                    progress,
                    len(done),
                    key=f"evaluate-{spec.split}-{spec.seed}",
                    refused=refused,
                )
                runs_wall = time.perf_counter() - t_runs
                cost = _check_calibration(fut.result(), est_names)
                limits = {k: _check_limit(f.result(), k) for k, f in lim_futs.items()}
        except KeyboardInterrupt:
            interrupted = True
            runs_wall = time.perf_counter() - t0
    wall = time.perf_counter() - t0
    df = ds.read(n_runs)
    cpu = df.loc[df["status"] == "ok", "cpu_s"].to_numpy(float) if len(df) else []
    timing = {
        "wall_s": wall,
        "runs_this_session": int(ok),
        "runs_per_s": ok / runs_wall if runs_wall > 0 and ok else None,
        "workers": spec.workers,
        # CPU seconds of a run on its worker (every finished run: what the machine's load
        # does not inflate, unlike the wall times)
        "cpu_s_per_run": float(np.mean(cpu)) if len(cpu) else None,
    }
    doc = build_leaderboard(spec, pri, cases, df, est_names, cost, sensors, timing, limits)
    doc["envelopes"] = envelopes(cases, df, ds.read_traces(n_runs), est_names)
    doc["completed"] = bool(not interrupted and len(df) == n_runs)
    doc["refused"] = refused
    with atomic_path(out / "runs.csv") as tmp:
        df.to_csv(tmp, index=False, float_format="%.10g")
    write_leaderboard(out, doc, df, cases)
    if refused and not interrupted:
        from ..batch.results import RefusedResults

        raise RefusedResults(refused, n_runs, out / "leaderboard.json")
    if interrupted:
        raise Interrupted(
            f"interrupted: {len(df)} of {n_runs} runs kept in {out}; run the same command "
            "with --resume to finish the evaluation"
        )
    return doc


def evaluate_command(args_suites, **kw) -> int:
    """What ``turbotrack evaluate ...`` does: 0, 2 for bad input, 130 when interrupted."""
    from ..batch.montecarlo import batch_command
    from ..errors import ClusterError, PluginError
    from ..simulation.progress import ProgressBar

    progress = kw.pop("progress", True)
    out = Path(kw.pop("out", None) or _DEFAULT_OUT)
    holder = {}

    def run():
        bar = holder["bar"]
        return evaluate_benchmark(
            tuple(args_suites or ("fleet",)), out=out, progress=bar.update, **kw
        )

    try:
        spec = EvaluationSpec(
            tuple(args_suites or ("fleet",)),
            kw.get("split", "test"),
            kw.get("seed", DEFAULT_SEED),
            kw.get("engines"),
            (),
            kw.get("onboard", "informed"),
            kw.get("sensors", "paper"),
            kw.get("quick", False),
            kw.get("workers", 2),
        )
        _validate(spec)
        total = len(plan(spec)[1])
    except (ScenarioError, ClusterError, PluginError) as exc:
        _log.error(f"turbotrack evaluate: error: {exc}")
        return 2
    holder["bar"] = bar = ProgressBar(total, "evaluate", enabled=progress)
    try:
        doc, code = batch_command("evaluate", bar, run)
    except (ClusterError, PluginError) as exc:
        _log.error(f"turbotrack evaluate: error: {exc}")
        return 2
    if code:
        return code
    from .leaderboard import summary_lines

    for line in summary_lines(doc):
        _log.info(line)
    rps = doc["timing"]["runs_per_s"]
    _log.info(
        f"turbotrack evaluate: {doc['runs']} runs ({doc['failed']} failed) in "
        f"{doc['timing']['wall_s']:.1f} s"
        + (f" ({rps:.2f} runs/s)" if rps else "")
        + f"; wrote {out}"
    )
    return 0


__all__ = ["evaluate_benchmark", "evaluate_command", "EvaluationSpec", "PACKAGED", "calibrate"]
