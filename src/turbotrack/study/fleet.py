"""Study B7: a fleet of engines across flight conditions, on a Dask cluster.

Each run is one engine of a fleet at one flight condition:

- the flight condition: one of :data:`CONDITIONS` (altitude, Mach, PLA), in turn;
- the engine: an initial health deviation of every modifier, normal with ``scatter`` (1 sigma,
  clipped to 3 sigma: manufacturing scatter), then at :data:`WEAR_T` a step of wear, a uniform
  fraction of study B1's wear pattern (efficiencies and flow capacities of all four
  turbomachines: the flows lie outside the filters' efficiency tuners);
- the sensors: Gaussian noise of an amplitude drawn from :data:`NOISE_AMPLITUDES`, its own seed;
- (realistic) its thermal scatter: each soaking element's ``soak_tau_s`` times ``1 + s z`` with
  ``s`` the definition's ``[scatter] soak_tau_std`` and the run's ``soak_seed`` (drawn last;
  :func:`fleet_soak_factors`); the onboard model keeps the nominal soak (``full``: the serial's).

The KTF and the CTF (designed at the design point, onboard models started from the healthy
engine at the run's initial point, no thrust-std calibration: :data:`FILTER_SETTINGS`) run side
by side under speed control. Setting ``realistic``
(the default): every engine of the fleet is the real engine reference-real (every effect on but
its own fixed ``[scatter]``: the fleet draws each engine's scatter) and the filters' onboard
models are its model of fidelity ``onboard`` (default ``informed``); ``ideal``: the real
engine is the onboard model. Per run: the final thrust error (mean over the last 2 s) and the
peak error after the start-up. Per flight condition: the percentiles of |final| and of the
peak error over the fleet, and a figure.

Run i draws from the i-th child of ``SeedSequence(seed)`` (same rows for any number of
workers); the runs are written as they finish (the dataset of :mod:`turbotrack.batch.dataset`)
and ``--resume`` finishes an interrupted study.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..errors import Interrupted, TurbotrackError
from ..engine.definition import load_engine
from ..engine.effects import EFFECTS, FIDELITY, UNKNOWNS, soak_elements, soak_tau_factors
from ..errors import ScenarioError
from ..simulation.files import atomic_path, output_folder, save_and_close, write_text
from ..simulation.progress import ProgressBar
from ..simulation.runner import SimulationError, run_scenario
from ..simulation.scenario import parse_scenario
from .beyond import WEAR
from .metrics import STARTUP_S, finite_or_none
from .paper import FILTERS, _engine_on_worker, realistic_pair

_log = logging.getLogger(__name__)

#: flight conditions of the fleet (altitude [m], Mach [-], PLA [deg]), from study B2's grid
CONDITIONS = ((0.0, 0.0, 70.0), (4000.0, 0.5, 70.0), (8000.0, 1.0, 55.0), (12000.0, 1.5, 70.0))
NOISE_AMPLITUDES = (0.0, 0.002, 0.005)
#: the filters' settings beyond their defaults: the study reads their thrust estimates only, so
#: they calibrate no thrust std (``Fn_std``: the KTF's own design covariance, none for the CTF)
#: instead of the fleet calibration at each run's start (a linearization there and the noise
#: variances: about 4 ms of a 70 ms run); the estimates are the same to the bit
FILTER_SETTINGS = {"KTF": {"thrust_std": "design"}, "CTF": {"thrust_std": "none"}}
WEAR_T = 4.0  # s
FINAL_WINDOW_S = 2.0


@dataclass(frozen=True)
class FleetSpec:
    """B7's settings: runs, master seed, scatter [1 sigma], the largest wear (a multiple of
    B1's), run length [s], workers, engine (None: the reference)."""

    runs: int = 40
    seed: int = 0
    scatter: float = 0.005
    wear_max: float = 1.0
    duration_s: float = 16.0
    workers: int = 2
    engine: str | None = None
    setting: str = "realistic"
    onboard: str = "informed"  # the realistic setting's onboard fidelity (effects.FIDELITY)

    def validate(self):

        if not isinstance(self.runs, int) or not 1 <= self.runs <= 1_000_000:
            raise ScenarioError(f"runs = {self.runs!r} must be an integer in [1, 1000000]")
        if not isinstance(self.seed, int) or not 0 <= self.seed < 2**63:
            raise ScenarioError(f"seed = {self.seed!r} must be an integer in [0, 2^63)")
        if not 0.0 <= self.scatter <= 0.05:
            raise ScenarioError(f"scatter = {self.scatter!r} must be in [0, 0.05] (1 sigma)")
        if not 0.0 <= self.wear_max <= 1.5:
            raise ScenarioError(f"wear_max = {self.wear_max!r} must be in [0, 1.5] (x B1's wear)")
        if not WEAR_T + FINAL_WINDOW_S < self.duration_s <= 600.0:
            raise ScenarioError(
                f"duration_s = {self.duration_s!r} must be in ({WEAR_T + FINAL_WINDOW_S:g}, 600] s"
            )
        if not isinstance(self.workers, int) or not 1 <= self.workers <= 256:
            raise ScenarioError(f"workers = {self.workers!r} must be an integer in [1, 256]")
        if self.setting not in ("realistic", "ideal"):
            raise ScenarioError(f"setting = {self.setting!r} must be 'realistic' or 'ideal'")
        if self.onboard not in FIDELITY:
            raise ScenarioError(f"onboard = {self.onboard!r} must be one of {', '.join(FIDELITY)}")


def fleet_draw(spec: FleetSpec, i: int, names) -> dict:
    """Run i's engine, condition and sensors (see the module docstring)."""
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(i,)))
    k = i % len(CONDITIONS)
    amp = float(NOISE_AMPLITUDES[int(rng.integers(0, len(NOISE_AMPLITUDES)))])
    noise_seed = int(rng.integers(0, 2**31 - 1))
    d = np.clip(rng.normal(0.0, spec.scatter, len(names)), -3 * spec.scatter, 3 * spec.scatter)
    wear = float(rng.uniform(0.0, spec.wear_max))
    soak_seed = int(rng.integers(0, 2**63 - 1))  # drawn last: the draws above are unchanged
    return {
        "run": i,
        "condition": k,
        "noise_amplitude": amp,
        "noise_seed": noise_seed,
        "wear_scale": wear,
        "soak_seed": soak_seed,
        **{f"h_{n}": float(v) for n, v in zip(names, d)},
    }


_ENGINES = {}  # (engine name, setting, onboard) -> (real engine, onboard model), per process


def fleet_engines(engine_name, setting="realistic", onboard="informed") -> tuple:
    """(real engine, onboard model of fidelity ``onboard``) of the fleet (see the module
    docstring), made once per process (the definitions are parsed once, not every run)."""

    key = (engine_name, setting, onboard)
    if key not in _ENGINES:
        if setting == "ideal":
            e = _engine_on_worker(load_engine(engine_name))
            _ENGINES[key] = (e, e)
        else:
            # the fleet draws each engine's scatter: the definition's fixed serial (its
            # scatter, map-shape error and sensor biases) stays off
            fx = [x for x in EFFECTS if x not in UNKNOWNS]
            _ENGINES[key] = realistic_pair(engine_name, effects=fx, onboard=onboard)
    return _ENGINES[key]


def fleet_soak_factors(engine, soak_seed):
    """The thermal scatter of a fleet engine: the serial ``soak_seed``'s factors of every
    soaking element's ``soak_tau_s`` with the definition's ``[scatter] soak_tau_std``
    (:func:`turbotrack.engine.effects.soak_tau_factors`), or None where the engine has no heat
    soak or its definition no thermal scatter (the ideal setting's engine, a lean one)."""

    tau_std = engine.arch.effect_tables.get("scatter", {}).get("soak_tau_std", 0.0)
    if "heat_soak" not in engine.arch.effects or not tau_std or not soak_elements(engine.arch):
        return None
    return soak_tau_factors(engine.arch, int(soak_seed), tau_std, where="B7 soak_seed")


def fleet_run(
    engine_name, duration_s, base: dict, setting: str = "realistic", onboard="informed"
) -> dict:
    """One engine of the fleet (a task on a worker): its row."""
    from ..benchmark.runs import _design_configs

    engine, onboard = fleet_engines(engine_name, setting, onboard)
    if setting == "realistic" and base.get("soak_seed") is not None:
        soak = fleet_soak_factors(engine, base["soak_seed"])
        if soak is not None:  # the serial's own soak time constants (informed: nominal onboard)
            engine = engine.with_soak_factors(soak)
            if "soak_scatter" in onboard.arch.effects:  # the ``full`` fidelity's oracle
                onboard = onboard.with_soak_factors(soak)
    alt, mach, pla = CONDITIONS[base["condition"]]
    initial = {n: base[f"h_{n}"] for n in engine.health_names}
    d = {
        "name": f"B7_{base['run']}",
        "duration_s": duration_s,
        "profiles": {"pla_deg": pla, "alt_m": alt, "mach": mach},
        "health": {
            "initial": initial,
            "events": [
                {"name": n, "t_s": WEAR_T, "delta": base["wear_scale"] * v}
                for n, v in WEAR.items()
                if n in engine.health_names
            ],
        },
        "sensors": {
            "noise": "gaussian" if base["noise_amplitude"] > 0 else "none",
            "amplitude": base["noise_amplitude"],
            "seed": base["noise_seed"],
        },
        "estimators": [dict(kind=f, design_point="design", **FILTER_SETTINGS[f]) for f in FILTERS],
    }
    row = dict(base)
    t0 = time.perf_counter()
    try:
        sc = parse_scenario(d, d["name"])
        # the filters designed at the onboard model's design point: one linear model per
        # process for every run (the benchmark's shared design; the gains are the same)
        sc = sc.with_changes(estimators=_design_configs(sc.estimators, onboard))
        res = run_scenario(sc, engine, onboard=onboard)
        row["error"] = ""
    except SimulationError as exc:
        res, row["error"] = None, str(exc)
    except TurbotrackError as exc:
        res, row["error"] = None, str(exc)
    row["wall_s"] = time.perf_counter() - t0
    if res is not None:
        t = res["t"]
        last, after = t >= t[-1] - FINAL_WINDOW_S + 1e-9, t >= STARTUP_S
        row["Fn_true_N"] = float(np.mean(res["Fn"][last]))
        for f in FILTERS:
            e = 100.0 * (res["Fn_" + f] - res["Fn"]) / res["Fn"]
            row[f"{f}_final_error_pct"] = float(np.mean(e[last]))
            row[f"{f}_peak_error_pct"] = float(np.max(np.abs(e[after])))
    row["status"] = "failed" if row["error"] else "ok"
    return row


def _columns(names):
    cols = [
        "run",
        "noise_seed",
        "status",
        "error",
        "wall_s",
        "condition",
        "noise_amplitude",
        "wear_scale",
        "soak_seed",
        "Fn_true_N",
    ]
    cols += [f"h_{n}" for n in names]
    for f in FILTERS:
        cols += [f"{f}_final_error_pct", f"{f}_peak_error_pct"]
    return cols


def _percentiles(v):
    a = np.asarray(v, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"n": 0}
    return {
        "n": int(a.size),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max": float(np.max(a)),
    }


def _table(df) -> list:
    rows = []
    ok = df[df["status"] == "ok"]
    for k, (alt, mach, pla) in enumerate(CONDITIONS):
        sub = ok[ok["condition"] == k]
        r = {
            "condition": k,
            "alt_m": alt,
            "mach": mach,
            "pla_deg": pla,
            "runs": int(len(sub)),
            "failed": int(((df["condition"] == k) & (df["status"] != "ok")).sum()),
        }
        for f in FILTERS:
            r[f] = {
                "abs_final_error_pct": _percentiles(np.abs(sub[f"{f}_final_error_pct"])),
                "peak_error_pct": _percentiles(sub[f"{f}_peak_error_pct"]),
            }
        rows.append(r)
    return rows


def _figure(df, path):
    import matplotlib  # matplotlib: heavy, only for figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: heavy, only for figures

    ok = df[df["status"] == "ok"]
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.5))
    labels = [f"H {a / 1000:.0f} km\nMa {m:.1f}, PLA {p:.0f}" for a, m, p in CONDITIONS]
    for ax, what, title in (
        (axs[0], "final", "|final thrust error| [%]"),
        (axs[1], "peak", "peak thrust error after start-up [%]"),
    ):
        for j, f in enumerate(FILTERS):
            data = []
            for k in range(len(CONDITIONS)):
                v = ok.loc[ok["condition"] == k, f"{f}_{what}_error_pct"].to_numpy(float)
                data.append(np.abs(v[np.isfinite(v)]) if v.size else np.array([np.nan]))
            pos = np.arange(len(CONDITIONS)) + (j - 0.5) * 0.35
            bp = ax.boxplot(
                data, positions=pos, widths=0.3, patch_artist=True, whis=(5, 95), showfliers=True
            )
            for b in bp["boxes"]:
                b.set_facecolor("tab:blue" if f == "KTF" else "tab:red")
                b.set_alpha(0.5)
            ax.plot([], [], "s", color="tab:blue" if f == "KTF" else "tab:red", alpha=0.5, label=f)
        ax.set_xticks(np.arange(len(CONDITIONS)), labels, fontsize=8)
        ax.set_ylabel(title)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"B7: a fleet of {len(df)} engines (scatter, wear, sensor noise) per flight "
        "condition; boxes: quartiles, whiskers: 5-95 %",
        fontsize=10,
    )
    fig.tight_layout()
    save_and_close(fig, path, dpi=100)


def study_b7(spec: FleetSpec, out_dir, progress=None, *, resume=False, scheduler=None) -> dict:
    """Run (or finish, with ``resume``) the fleet study into ``out_dir``: ``runs/`` (the
    dataset), ``runs.csv``, ``B7.json`` (settings, counts, the percentile table) and
    ``B7.png``. Raises :class:`Interrupted` after keeping what finished."""
    # deferred: batch imports pandas and pyarrow (heavy), and study.metrics (a cycle)
    from ..batch.cluster import dask_client, interrupt_on_sigterm
    from ..batch.dataset import RunDataset
    from ..batch.identity import engine_sha256
    from ..batch.montecarlo import check_batch, claim_batch, drive_batch, run_several
    from ..benchmark.evaluate import runs_per_task

    spec.validate()
    engine = spec.engine or "reference"
    names = load_engine(engine).arch.health_names
    with output_folder(out_dir) as out:
        ds = RunDataset(out, _columns(names))
        mine = {k: v for k, v in asdict(spec).items() if k != "workers"}
        mine["study"] = "B7"
        mine["engine_sha256"] = engine_sha256(engine)  # the definition's content, not its name
        done = check_batch(out, mine, resume, ds, spec.runs)
        missing = [i for i in range(spec.runs) if i not in done]
        # several runs a task where there are many (the cluster's overhead per task), as the
        # benchmark's evaluate does; each row is still checked and written as its own part
        k = runs_per_task(len(missing), spec.workers)

        def group(ids):
            items = [
                (fleet_run, (engine, spec.duration_s, b, spec.setting, spec.onboard), b)
                for b in (fleet_draw(spec, i, names) for i in ids)
            ]
            if len(items) == 1:
                return items[0]
            return run_several, ([(fn, args) for fn, args, _ in items],), [b for *_, b in items]

        tasks = (group(missing[j : j + k]) for j in range(0, len(missing), k))
        t0 = time.perf_counter()
        interrupted = False
        ok = 0
        refused = []  # results the cluster sent that are not valid rows (batch.results)
        with interrupt_on_sigterm():
            try:
                with dask_client(spec.workers, scheduler, plain=True) as client:
                    claim_batch(out, mine, ds)  # nothing is written before the cluster is up
                    ok, _ = drive_batch(
                        client,
                        tasks,
                        4 * spec.workers,
                        ds,
                        progress,
                        len(done),
                        key=f"b7-{spec.seed}",
                        refused=refused,
                    )
            except KeyboardInterrupt:
                interrupted = True
        wall = time.perf_counter() - t0
        df = ds.read(spec.runs)
        doc = {
            "id": "B7",
            "spec": asdict(spec),
            "engine": engine,
            "setting": spec.setting,
            "onboard": spec.onboard if spec.setting == "realistic" else None,
            "real_engine_effects": sorted(fleet_engines(engine, spec.setting)[0].arch.effects),
            "conditions": [list(c) for c in CONDITIONS],
            "noise_amplitudes": list(NOISE_AMPLITUDES),
            "wear_at_s": WEAR_T,
            "wear": WEAR,
            "filter_settings": FILTER_SETTINGS,
            "finished": int(len(df)),
            "failed": int((df["status"] != "ok").sum()),
            "completed": bool(not interrupted and len(df) == spec.runs),
            "wall_s": wall,
            "runs_per_min": 60.0 * ok / wall if wall > 0 else None,
            "table": _table(df),
            "refused": refused,
        }
        with atomic_path(out / "runs.csv") as tmp:
            df.to_csv(tmp, index=False, float_format="%.10g")
        if len(df):
            _figure(df, out / "B7.png")
        write_text(out / "B7.json", json.dumps(finite_or_none(doc), indent=2) + "\n")
        if refused and not interrupted:
            from ..batch.results import RefusedResults

            raise RefusedResults(refused, spec.runs, out / "B7.json")
        if interrupted:
            raise Interrupted(
                f"interrupted: {len(df)} of {spec.runs} runs kept in {out}; run "
                "the same command with --resume to finish the study"
            )
        return doc


def b7_command(
    runs,
    out_dir=None,
    *,
    seed=0,
    workers=2,
    scheduler=None,
    resume=False,
    quick=False,
    progress=True,
    engine=None,
    setting="realistic",
    onboard="informed",
) -> int:
    """What ``turbotrack study B7 [--runs N] ...`` does."""
    # deferred: batch imports pandas and pyarrow (heavy), and study.metrics (a cycle)
    from ..batch.montecarlo import batch_command

    spec = FleetSpec(
        runs=runs,
        seed=seed,
        workers=workers,
        engine=engine,
        duration_s=8.0 if quick else FleetSpec.duration_s,
        setting=setting,
        onboard=onboard,
    )
    out = Path(out_dir) if out_dir else Path("turbotrack-out") / "studies" / "B7"
    bar = ProgressBar(runs, "B7", enabled=progress)
    doc, code = batch_command(
        "study B7",
        bar,
        lambda: study_b7(spec, out, bar.update, resume=resume, scheduler=scheduler),
    )
    if code:
        return code
    for r in doc["table"]:
        txt = "  ".join(
            f"{f} |final| p50 {r[f]['abs_final_error_pct'].get('p50', math.nan):.4f} "
            f"p95 {r[f]['abs_final_error_pct'].get('p95', math.nan):.4f} %"
            for f in FILTERS
        )
        _log.info(
            f"  H {r['alt_m']:.0f} m Ma {r['mach']:.1f} PLA {r['pla_deg']:.0f} "
            f"({r['runs']} runs, {r['failed']} failed): {txt}"
        )
    _log.info(
        f"turbotrack study B7: {doc['finished']} runs ({doc['failed']} failed) in "
        f"{doc['wall_s']:.1f} s; wrote {out}"
    )
    return 0


__all__ = ["FleetSpec", "study_b7", "b7_command", "fleet_draw", "fleet_run", "CONDITIONS"]
