"""Measuring the model-form term of the calibrated thrust std (:mod:`.calibration`) on the
benchmark's ``dev`` split (or ``train``; never ``test``).

:func:`measure_settled_errors` runs the ``fleet`` suite's cases on engines 0..N-1 of the split, as the
benchmark runs them (the fleet's real engine, the onboard model of the fidelity asked, the
sensor suite, every filter of ``kinds`` side by side, each with ``thrust_std = "prior"``: the
prior's calibrated std without the model-form term), and keeps per run the relative thrust
error of each filter and its prior std at every sample from the start-up on (the samples the
benchmark's coverage counts). :func:`fit` then gives, per filter and flight regime (a group of
the cases, named by the bounds of their start points), the smallest model-form std
:func:`.calibration.fit_model_form_std` with which the 95 % intervals cover 95 % of those
samples, and :func:`table_toml` writes the table (with its provenance: split, seed, engines,
cases, onboard, sensors) that :func:`.calibration.model_form_std` reads.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import ScenarioError
from .calibration import MODEL_FORM_FORMAT, fit_model_form_std

#: the filters whose calibrated std has the term (the EKF's and the prior EKF's: their own
#: covariance's and the term, :mod:`.ekf`, :mod:`.prior_ekf`); :func:`measure_settled_errors`
#: runs them all side by side by default
FILTER_KINDS = ("KTF", "CTF", "KTF-opt", "CTF-opt", "EKF", "prior_ekf")
#: the flight regimes of the packaged table: the fleet suite's cases pooled by what the start
#: point tells (bounds on its attributes: altitude, the fan's corrected speed, 1 at design)
REGIMES = {
    "part power": {"cases": ["descent_6km"], "bounds": {"fan_Nc": [0.0, 0.85]}},
    "sea level": {
        "cases": ["sl_hot_day", "sl_takeoff"],
        "bounds": {"alt_m": [-1000.0, 1000.0], "fan_Nc": [0.85, 2.0]},
    },
    "altitude": {
        "cases": [
            "climb_4km",
            "cruise_8km",
            "cruise_11km",
            "super_12km",
            "mach_sweep",
            "alt_sweep",
        ],
        "bounds": {"alt_m": [1000.0, 20000.0], "fan_Nc": [0.85, 2.0]},
    },
}
#: the regimes of the fit by current point (``fit(samples="current")``, the prior EKF's term looked
#: up at each sample): :data:`REGIMES` after a first one, sea-level part power (below 90 % of the
#: fan's design corrected speed at sea level: in the fleet suite the PLA transient's chop, low
#: hold and re-acceleration, where the onboard model is in a thermal transient whose heat-soak
#: rates are the drawing's and the serial's are not, and its health errors from the 70-degree
#: hold map into thrust with other gains than at the descent's part power, 6 km, that the
#: "part power" regime pools); the altitude regime in two bands)
CURRENT_REGIMES = {
    "sea-level part power": {
        "cases": [],
        "bounds": {"alt_m": [-1000.0, 1000.0], "fan_Nc": [0.0, 0.9]},
    },
    "part power": REGIMES["part power"],
    "sea level": REGIMES["sea level"],
    # REGIMES' altitude in two bands: the climb's 4 km and the altitude sweep's 5-6 km below
    # 7 km, the cruises, 12 km and the Mach sweep's 8 km above (pooled, the climb's interval
    # covered 0.925 on 100 dev engines, the Mach sweep's 0.966)
    "climb altitude": {
        "cases": ["climb_4km", "alt_sweep"],
        "bounds": {"alt_m": [1000.0, 7000.0], "fan_Nc": [0.85, 2.0]},
    },
    "cruise altitude": {
        "cases": ["cruise_8km", "cruise_11km", "super_12km", "mach_sweep"],
        "bounds": {"alt_m": [7000.0, 20000.0], "fan_Nc": [0.85, 2.0]},
    },
}
#: measured, not fitted: a throttle transient from a sea-level hold (a std fixed at the start
#: point cannot tell it from the hold)
EXCLUDE = ("pla_transient",)
HEADER = (
    "The model-form term of the calibrated thrust std (turbotrack.estimation.calibration):\n"
    "std_pct per filter kind, sensor set, onboard fidelity and flight regime, measured on the\n"
    "benchmark's dev split (never test): turbotrack.estimation.model_form.measure_settled_errors, build."
)


def measure_settled_errors(
    engines: int,
    *,
    split: str = "dev",
    seed: int | None = None,
    sensors: str = "paper",
    onboard: str = "informed",
    kinds=FILTER_KINDS,
    progress=None,
) -> dict:
    """The runs of the fleet suite on engines 0..engines-1 of ``split`` (dev or train):
    {"runs": [{"case", "engine", "alt_m", "mach", "err": {kind: [n]}, "std": {kind: [n]}}],
    "spec": {...}, "sensors": (...)}; a run a filter diverged in is left out for that filter."""
    from ..benchmark.draw import draw_engine
    from ..benchmark.evaluate import check_world, estimator_tables, sensor_names
    from ..benchmark.prior import load_prior
    from ..benchmark.runs import _design_configs, _models, fleet_scenario
    from ..benchmark.splits import DEFAULT_SEED, check_split
    from ..benchmark.suites import suite_cases
    from ..simulation.run_metrics import STARTUP_S
    from ..simulation.runner import SimulationError, run_scenario

    seed = DEFAULT_SEED if seed is None else seed
    if split not in ("dev", "train"):
        raise ScenarioError(
            f"split = {split!r}: the model-form term is measured on the dev or train split "
            "(never test)"
        )
    check_split(split, seed, engines)
    check_world(onboard, sensors)
    kinds = tuple(kinds)
    bad = [k for k in kinds if k not in FILTER_KINDS]
    if not kinds or bad:
        raise ScenarioError(f"kinds = {kinds!r}: give one or more of {', '.join(FILTER_KINDS)}")
    # as the benchmark runs them (its settings: the EKF's relin_s), named by kind
    tables = [dict(t, thrust_std="prior") for t in estimator_tables(kinds)]
    if sensors != "paper":
        tables = [dict(t, sensors=sensors) for t in tables]
    prior = load_prior()
    sens = sensor_names(sensors)
    cases = suite_cases("fleet")
    runs, t0 = [], time.perf_counter()
    total, done = len(cases) * engines, 0
    for case in cases:
        real, onb = _models(case, onboard)
        names = real.arch.health_names
        for i in range(engines):
            draw = draw_engine(prior, split, seed, i, names)
            sc = fleet_scenario(case, draw, sens, tables, real, prior)
            ests = list(_design_configs(sc.estimators, onb))
            res = None
            while ests:
                try:
                    res = run_scenario(sc.with_changes(estimators=tuple(ests)), real, onboard=onb)
                    break
                except SimulationError as exc:  # a diverged filter: the run again without it
                    bad = getattr(getattr(exc, "cause", None), "estimator", None)
                    if bad not in {e.name for e in ests}:
                        raise
                    ests = [e for e in ests if e.name != bad]
            done += 1
            if res is None:
                continue
            t, F = res["t"], res["Fn"]
            m = t >= STARTUP_S - 1e-9
            run = {
                "case": case.id,
                "engine": i,
                "alt_m": _first(case.profiles.get("alt_m", 0.0)),
                "mach": _first(case.profiles.get("mach", 0.0)),
                "err": {},
                "std": {},
                # each sample's operating point (the regimes' attributes: the real engine's
                # outputs, within a few tenths of a percent of the model's): fit(samples=
                # "current") pools the samples by the regime they are in
                "at": {a: _attribute(res, a)[m] for a in _ATTRIBUTES},
            }
            for e in ests:
                run["err"][e.name] = (res["Fn_" + e.name][m] - F[m]) / F[m]
                run["std"][e.name] = res["Fn_std_" + e.name][m] / np.abs(F[m])
            runs.append(run)
            if progress is not None:
                progress(done, total)
    spec = {
        "split": split,
        "seed": seed,
        "engines": engines,
        "onboard": onboard,
        "sensor_suite": sensors,
        "cases": [c.id for c in cases],
        "real_engine": "reference-real",
        "kinds": list(kinds),
        "measure_s": round(time.perf_counter() - t0, 1),
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
    }
    return {"runs": runs, "spec": spec, "sensors": tuple(sens), "kinds": tuple(kinds)}


#: the operating-point attributes kept per sample (those of :data:`REGIMES`' bounds)
_ATTRIBUTES = ("alt_m", "mach", "fan_Nc")


def _attribute(res, name):
    """The samples of a regime attribute in the results ``res`` (alt_m and mach: the flight
    condition's columns ``alt`` and ``Mach``; an engine output by its name)."""
    return np.asarray(res[{"alt_m": "alt", "mach": "Mach"}.get(name, name)], dtype=float)


def _regime_mask(run, bounds, n):
    """The samples of ``run`` whose operating point is inside ``bounds`` (all of them)."""
    at = run.get("at")
    if at is None:
        raise ScenarioError("fit(samples='current'): the runs have no per-sample 'at' attributes")
    m = np.ones(n, dtype=bool)
    for a, (lo, hi) in bounds.items():
        if a not in at:
            raise ScenarioError(f"fit(samples='current'): attribute {a!r} was not kept")
        x = np.asarray(at[a], dtype=float)
        m &= (x >= lo) & (x <= hi)
    return m


def _first(v) -> float:
    return float(v[0][1]) if isinstance(v, list) else float(v)


def fit(data: dict, regimes: dict, exclude=(), samples: str = "case") -> list:
    """The table's entries of the measured ``data`` (:func:`measure_settled_errors`): per kind, per regime of
    ``regimes`` ({name: {"cases": [...], "bounds": {attribute: [lo, hi]}}}, the cases pooled,
    every case in exactly one regime or in ``exclude``: cases a std fixed at the start point
    cannot tell, e.g. a throttle transient that starts from a sea-level hold) the model-form
    std [%] and the coverage before/after.

    ``samples = "current"`` (a filter that looks the term up at each sample's operating
    point: the prior EKF's ``model_form = "current"``): every sample of every run (no case
    excluded) is pooled in the first regime whose bounds hold its operating point (the compiled
    step's order); a regime's ``cases`` are then those with samples in it."""
    if samples == "current":
        return _fit_current(data, regimes)
    if samples != "case":
        raise ScenarioError(f"samples = {samples!r}: use 'case' or 'current'")
    cases = {r["case"] for r in data["runs"]}
    named = [c for g in regimes.values() for c in g["cases"]] + list(exclude)
    if sorted(named) != sorted(cases):
        raise ScenarioError(
            f"regimes: name each measured case once, in a regime or excluded ({sorted(cases)})"
        )
    entries = []
    for k in data["kinds"]:
        regs = []
        for name, g in regimes.items():
            rr = [r for r in data["runs"] if r["case"] in g["cases"] and k in r["err"]]
            if not rr:
                continue
            e = np.concatenate([r["err"][k] for r in rr])
            s = np.concatenate([r["std"][k] for r in rr])
            regs.append(_regime_fit(name, list(g["cases"]), g["bounds"], len(rr), e, s))
        entries.append(_entry(data, k, regs))
    return entries


def _regime_fit(name, cases, bounds, runs, e, s, **extra) -> dict:
    """A regime's fitted entry: its model-form std from the pooled errors e and stds s, and the
    95 % coverage without and with it."""
    mf = fit_model_form_std(e, s)
    return {
        "name": name,
        "cases": cases,
        "bounds": bounds,
        "std_pct": round(100.0 * mf, 4),
        "runs": runs,
        **extra,
        "coverage_prior": round(float(np.mean(np.abs(e) <= 1.96 * s)), 4),
        "coverage": round(float(np.mean(np.abs(e) <= 1.96 * np.sqrt(s * s + mf * mf))), 4),
    }


def _entry(data, kind, regs) -> dict:
    """One estimator kind's entry of the measured table."""
    return {
        "definition": data["spec"]["real_engine"],
        "onboard": data["spec"]["onboard"],
        "kind": kind,
        "sensors": list(data["sensors"]),
        "regimes": regs,
    }


def _fit_current(data: dict, regimes: dict) -> list:
    entries = []
    for k in data["kinds"]:
        rr = [r for r in data["runs"] if k in r["err"]]
        pools = {name: ([], [], set(), []) for name in regimes}
        for r in rr:
            e, s = np.asarray(r["err"][k]), np.asarray(r["std"][k])
            left = np.ones(e.size, dtype=bool)
            for name, g in regimes.items():
                m = left & _regime_mask(r, g["bounds"], e.size)
                left &= ~m
                if m.any():
                    pe, ps, pc, pr = pools[name]
                    pe.append(e[m])
                    ps.append(s[m])
                    pc.add(r["case"])
                    pr.append(1)
        regs = []
        for name, g in regimes.items():
            pe, ps, pc, pr = pools[name]
            if not pe:
                continue
            e, s = np.concatenate(pe), np.concatenate(ps)
            regs.append(
                _regime_fit(name, sorted(pc), g["bounds"], len(pr), e, s, samples="current")
            )
        entries.append(_entry(data, k, regs))
    return entries


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            raise ScenarioError(f"table: a non-finite number {v!r}")
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise ScenarioError(f"table: cannot write {type(v).__name__}")


def table_toml(provenance: list, entries: list, header: str = "") -> str:
    """The model-form table as TOML text (:func:`.calibration.check_model_form_table`):
    ``provenance`` one dict per measurement (the first is the table's ``[provenance]``, the
    others kept as ``[[measurements]]``)."""
    out = [f"# {line}" for line in header.splitlines()] + [
        f"format = {_toml_value(MODEL_FORM_FORMAT)}",
        "",
    ]
    first = provenance[0]
    out.append("[provenance]")
    out += [f"{k} = {_toml_value(v)}" for k, v in first.items()]
    for p in provenance:
        out += ["", "[[measurements]]"] + [f"{k} = {_toml_value(v)}" for k, v in p.items()]
    for e in entries:
        out += ["", "[[entries]]"]
        out += [f"{k} = {_toml_value(v)}" for k, v in e.items() if k != "regimes"]
        for r in e["regimes"]:
            out += ["", "[[entries.regimes]]"] + [f"{k} = {_toml_value(v)}" for k, v in r.items()]
    return "\n".join(out) + "\n"


def regimes_of(engine, kind: str, sensors, table=None) -> list:
    """The regimes [(bounds {attribute: (lo, hi)}, std [-]), ...] of the table's entry for the
    filter ``kind`` on the onboard model ``engine`` with ``sensors`` (the entry
    :func:`.calibration.model_form_std` reads, in its order: the first whose bounds hold an
    operating point applies; the largest std outside them all); [] where no entry applies.
    What a filter needs to look the term up at its current operating point (the prior EKF's
    compiled step: ``model_form = "current"``)."""
    from .calibration import model_form_entry

    e = model_form_entry(engine, kind, sensors, table)
    if e is None:
        return []
    return [
        ({a: (float(lo), float(hi)) for a, (lo, hi) in r["bounds"].items()}, r["std_pct"] / 100.0)
        for r in e["regimes"]
    ]


def _key(e) -> tuple:
    return (e["definition"], e["onboard"], e["kind"], tuple(e["sensors"]))


def build(datasets, regimes=None, exclude=EXCLUDE, header=HEADER, keep=None, samples="case") -> str:
    """The model-form table (TOML text) of the measurements ``datasets`` (:func:`measure_settled_errors`'s,
    e.g. one per sensor suite): :func:`fit` of each with ``regimes`` (default
    :data:`REGIMES`; :data:`CURRENT_REGIMES` with ``samples = "current"``), each
    measurement's spec as its provenance. ``keep``: a table
    (:func:`.calibration.model_form_table`) whose entries the new measurements do not replace
    (same definition, onboard, kind and sensors) stay, with its measurements' provenance first
    (less those whose every kind is measured again on the same sensor suite), e.g. one kind
    measured again or added: ``kinds = ("EKF",)``; none: only the new ones. ``samples``: see
    :func:`fit` ("current" for a filter whose term follows the operating point)."""
    import tomllib

    from .calibration import check_model_form_table

    if regimes is None:
        regimes = CURRENT_REGIMES if samples == "current" else REGIMES
    prov, entries = [], []
    for d in datasets:
        cur = samples == "current"
        entries += fit(d, regimes, () if cur else exclude, samples)
        prov.append(
            {
                **d["spec"],
                "runs": len(d["runs"]),
                "not_fitted": [] if cur else list(exclude),
                "samples": "every sample from STARTUP_S (1 s) on"
                + (", pooled by its operating point's regime" if cur else ""),
                "thrust_std": "prior (the term left out while measuring)",
            }
        )
    if keep:
        new = {_key(e) for e in entries}
        # a kept measurement whose every kind this one measures again (same sensor suite) goes
        redone = {(k, d["spec"].get("sensor_suite")) for d in datasets for k in d["kinds"]}
        old = [
            p
            for p in keep.get("measurements") or [keep["provenance"]]
            if not ("kinds" in p and {(k, p.get("sensor_suite")) for k in p["kinds"]} <= redone)
        ]
        prov = [dict(p) for p in old] + prov
        entries = [e for e in keep["entries"] if _key(e) not in new] + entries
    text = table_toml(prov, entries, header)
    check_model_form_table(tomllib.loads(text), "the table built")
    return text


__all__ = [
    "measure_settled_errors",
    "regimes_of",
    "fit",
    "build",
    "table_toml",
    "FILTER_KINDS",
    "REGIMES",
    "CURRENT_REGIMES",
    "EXCLUDE",
]
