"""Training the learned estimators (``turbotrack train``, :func:`train`) on the benchmark's
``train`` split only.

The training data are the benchmark's own runs (:mod:`turbotrack.benchmark.runs`): every case
of the ``fleet`` suite on engines 0..N-1 of the ``train`` split (their draws from the fleet
prior: :mod:`turbotrack.benchmark.draw`), the realistic setting, the onboard fidelity and sensor
suite asked, with the CTF (the hybrid's filter, the same settings) on them. Each run's samples
from :data:`~turbotrack.simulation.run_metrics.STARTUP_S` on (every ``stride``-th) give a row:
the features computed exactly as the compiled step computes them
(:func:`~turbotrack.estimation.learned_kernel.features_series` on the measurements, the CTF's
tuners, failed sensors and thrust, the flight condition of the step) and the true thrust. A run
in which the CTF stopped is left out (the hybrid would have stopped with it). The model file
records the split, seed and engines, the sha256 of the training arrays and the fit
(:mod:`.learned_model`). Any other split is refused: the benchmark's ``dev`` and ``test``
engines are never trained on.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ..errors import ScenarioError
from .learned_kernel import MODE_DIRECT, MODE_HYBRID, features_series
from .learned_model import data_sha256, feature_names, feature_params, fit_model

_log = logging.getLogger(__name__)
LEARNED_KINDS = {"hybrid": MODE_HYBRID, "direct": MODE_DIRECT}
FEATURE_TAU_S = 0.5  # the measurements' low-pass time constant [s]
BASE = "base"  # the name of the training runs' CTF


def _check(kind, split, seed, engines, sensors, onboard, stride):
    from ..benchmark.evaluate import check_world
    from ..benchmark.splits import check_split

    if kind not in LEARNED_KINDS:
        raise ScenarioError(f"estimator = {kind!r} must be one of {', '.join(LEARNED_KINDS)}")
    if split != "train":
        raise ScenarioError(
            f"split = {split!r}: a learned estimator is trained on the train split only "
            "(dev and test are the benchmark's)"
        )
    check_split(split, seed, engines)
    check_world(onboard, sensors)
    if isinstance(stride, bool) or not isinstance(stride, int) or not 1 <= stride <= 100:
        raise ScenarioError(f"stride = {stride!r} must be an integer in [1, 100]")


def training_runs(
    engines: int,
    *,
    seed: int | None = None,
    split: str = "train",
    sensors: str = "paper",
    onboard: str = "informed",
    quick: bool = False,
    stride: int = 5,
    progress=None,
) -> dict:
    """The raw training series of the fleet cases on engines 0..engines-1 of ``split`` (only
    ``train``): {"runs": [per run: {"engine", "case", "t", "Y", "FAILED", "FL", "TUN", "FM",
    "F"}], "sensors", "tuners", "dt", "skipped"} (rows k >= 1, the samples the estimators step
    at; FL = H, Ma, dT, Tt, Pt of the step)."""
    from ..atmosphere import flight_condition
    from ..benchmark.draw import draw_engine
    from ..benchmark.prior import load_prior
    from ..benchmark.runs import _models, scenario_doc
    from ..benchmark.splits import DEFAULT_SEED
    from ..benchmark.suites import suite_cases
    from ..simulation.runner import SimulationError, run_scenario
    from ..simulation.scenario import parse_scenario

    seed = DEFAULT_SEED if seed is None else seed
    _check("hybrid", split, seed, engines, sensors, onboard, stride)
    prior = load_prior()
    cases = suite_cases("fleet", quick)
    table = {"kind": "CTF", "name": BASE}
    if sensors != "paper":
        table["sensors"] = sensors
    runs, skipped = [], 0
    names = tuners = sens = None
    dt = None
    total = len(cases) * engines
    done = 0
    for case in cases:
        real, onb = _models(case, onboard)
        if names is None:
            names = real.arch.health_names
        suite_sensors = _suite_sensors(sensors)
        dT = float(case.profiles.get("dT_K", 0.0))
        for i in range(engines):
            draw = draw_engine(prior, split, seed, i, names)
            doc = scenario_doc(case, draw, suite_sensors, [table], names, prior)
            sc = parse_scenario(doc, doc["name"])
            try:
                res = run_scenario(sc, real, onboard=onb)
            except SimulationError as exc:
                _log.info("training run %s skipped: %s", doc["name"], exc)
                skipped += 1
                done += 1
                continue
            cols = res.names
            if tuners is None:  # the CTF's tuners and sensors, in its order
                tuners = tuple(c[len(BASE) + 1 :] for c in _tuner_cols(cols, names))
                fl_ = f"{BASE}_failed_"
                sens = tuple(c[len(fl_) :] for c in cols if c.startswith(fl_))
                dt = float(res["t"][1] - res["t"][0])
            t = res["t"]
            alt, mach = res["alt"], res["Mach"]
            fl = np.empty((t.size, 5))
            cache = {}
            for k in range(1, t.size):  # the step that reached t_k: the flight of row k - 1
                key = (float(alt[k - 1]), float(mach[k - 1]))
                if key not in cache:
                    fc = flight_condition(key[0], key[1], dT)
                    cache[key] = (key[0], key[1], dT, fc.Tt_K, fc.Pt_Pa)
                fl[k] = cache[key]
            sl = slice(1, t.size)
            runs.append(
                {
                    "engine": i,
                    "case": case.id,
                    "t": t[sl],
                    "Y": np.column_stack([res[f"meas_{s}"] for s in sens])[sl],
                    "FAILED": np.column_stack([res[f"{BASE}_failed_{s}"] for s in sens])[sl],
                    "FL": fl[sl],
                    "TUN": np.column_stack([res[f"{BASE}_{n}"] for n in tuners])[sl],
                    "FM": res[f"Fn_{BASE}"][sl],
                    "F": res["Fn"][sl],
                }
            )
            done += 1
            if progress is not None:
                progress(done, total)
    if not runs:
        raise ScenarioError("training: every run stopped the CTF (no training data)")
    return {"runs": runs, "sensors": sens, "tuners": tuners, "dt": dt, "skipped": skipped}


def _suite_sensors(suite):
    from ..benchmark.evaluate import sensor_names

    return sensor_names(suite)


def _tuner_cols(cols, health_names):
    return [c for c in cols if c.startswith(BASE + "_") and c[len(BASE) + 1 :] in health_names]


def training_arrays(data: dict, kind: str, tau_s: float = FEATURE_TAU_S, stride: int = 5):
    """(header, X, F, delta, FM, groups) of the raw series for a model of ``kind``: the
    features as the compiled step computes them, rows at t >= STARTUP_S every ``stride``."""
    from ..simulation.run_metrics import STARTUP_S

    mode = LEARNED_KINDS[kind]
    P = feature_params(mode, data["sensors"], len(data["tuners"]), tau_s, data["dt"])
    Xs, Fs, Ds, FMs, Gs = [], [], [], [], []
    for r in data["runs"]:
        X, D = features_series(
            P,
            np.ascontiguousarray(r["Y"]),
            np.ascontiguousarray(r["FAILED"]),
            np.ascontiguousarray(r["FL"]),
            np.ascontiguousarray(r["TUN"]),
            np.ascontiguousarray(r["FM"]),
        )
        keep = np.flatnonzero(r["t"] >= STARTUP_S - 1e-9)[::stride]
        Xs.append(X[keep])
        Ds.append(D[keep])
        Fs.append(r["F"][keep])
        FMs.append(r["FM"][keep])
        Gs.append(np.full(keep.size, r["engine"]))
    return (
        P,
        np.vstack(Xs),
        np.concatenate(Fs),
        np.concatenate(Ds),
        np.concatenate(FMs),
        np.concatenate(Gs),
    )


def train(
    kind: str,
    engines: int,
    out=None,
    *,
    seed: int | None = None,
    sensors: str = "paper",
    onboard: str = "informed",
    quick: bool = False,
    stride: int = 5,
    split: str = "train",
    progress=None,
    **fit,
):
    """Train a ``kind`` (hybrid | direct) model on engines 0..engines-1 of the train split
    (:func:`training_runs`), fit it (:func:`.learned_model.fit_model`; ``fit`` overrides its
    settings) and save it to ``out`` (when given). Returns the :class:`LearnedModel`."""
    from ..benchmark.splits import DEFAULT_SEED

    seed = DEFAULT_SEED if seed is None else seed
    _check(kind, split, seed, engines, sensors, onboard, stride)
    t0 = time.perf_counter()
    data = training_runs(
        engines,
        seed=seed,
        split=split,
        sensors=sensors,
        onboard=onboard,
        quick=quick,
        stride=stride,
        progress=progress,
    )
    t_runs = time.perf_counter() - t0
    return fit_from_runs(
        data,
        kind,
        out,
        spec={
            "split": split,
            "seed": seed,
            "engines": engines,
            "sensor_suite": sensors,
            "onboard": onboard,
            "quick": quick,
            "stride": stride,
        },
        timing={"runs_s": t_runs},
        **fit,
    )


def fit_from_runs(data, kind, out=None, *, spec, timing=None, **fit):
    """Fit and (``out``) save a model of ``kind`` on the raw series ``data`` of the training
    runs described by ``spec`` (split, seed, engines, ...)."""
    if spec["split"] != "train":
        raise ScenarioError(f"split = {spec['split']!r}: training uses the train split only")
    t0 = time.perf_counter()
    P, X, F, D, FM, G = training_arrays(data, kind, stride=spec.get("stride", 5))
    meta = {
        "kind": kind,
        "sensors": list(data["sensors"]),
        "tuners": list(data["tuners"]),
        "dt": data["dt"],
        "feature_tau_s": FEATURE_TAU_S,
        "features": feature_names(LEARNED_KINDS[kind], data["sensors"], data["tuners"]),
        "training_data": [
            {"split": spec["split"], "seed": spec["seed"], "engines": spec["engines"]}
        ],
        "training": {**spec, "runs": len(data["runs"]), "skipped_runs": data["skipped"]},
        "data_sha256": data_sha256(X, F, D, FM, G),
        "rows": int(X.shape[0]),
    }
    model = fit_model(X, F, D, FM, G, P, meta, **fit)
    model.meta["timing_s"] = {**(timing or {}), "fit_s": time.perf_counter() - t0}
    if out is not None:
        model.save(out)
    return model


def train_command(kind, engines, out, *, n_estimators=120, **kw) -> int:
    """``turbotrack train``: train, save, print what was trained on and the calibration."""
    if isinstance(n_estimators, bool) or not isinstance(n_estimators, int):
        raise ScenarioError(f"trees = {n_estimators!r} must be an integer in [1, 5000]")
    if not 1 <= n_estimators <= 5000:
        raise ScenarioError(f"trees = {n_estimators!r} must be an integer in [1, 5000]")
    trees = n_estimators
    model = train(kind, engines, out, n_estimators=trees, **kw)
    m = model.meta
    print(
        f"{kind} model -> {out}: {m['rows']} rows from {m['training']['runs']} runs "
        f"(train split, seed {m['training']['seed']}, engines 0..{engines - 1}; "
        f"{m['training']['skipped_runs']} skipped), sha256 {m['data_sha256'][:16]}..., "
        f"calibration coverage95 {m['calibration_coverage95']:.3f} "
        f"(conformal scale {m['conformal_scale']:.3f})"
    )
    return 0


__all__ = [
    "train",
    "train_command",
    "training_runs",
    "training_arrays",
    "fit_from_runs",
    "LEARNED_KINDS",
]
