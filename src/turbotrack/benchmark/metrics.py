"""The benchmark's metrics: per run (one estimator on one engine in one case) from its time
series, and per estimator and condition over the fleet.

Per run (thrust error ``e = 100 (F_est - F) / F`` [%], time ``t`` [s]):

- ``steady``: the mean of ``e`` over the case's settled steady window (its last second);
- ``peak``: the largest ``|e|`` after the start-up; ``iae``: the integral of ``|e|`` after the
  start-up [% s] (trapezoidal);
- ``t90``: after a health step at ``t_step``, the time [s] the estimate takes to follow 90 % of
  the true thrust change (the change between the second before the step and the settled
  window; the estimate's change on a 0.1 s trailing mean; NaN when the change is below 0.05 %
  of thrust or is never followed);
- ``noise``: the standard deviation of ``e`` over the settled window;
- sensor faults (from the estimator's declarations, each stamped with the time of the reading
  it judged; a re-admission is not one): ``false_alarms`` (declarations of a sensor that has no
  fault, or before its fault), ``missed`` (1 when the faulted sensor is never declared at or
  after the onset), ``latency`` [s] (from the onset to the first declaration: 0 for a fault
  caught on its first reading);
- with a thrust standard deviation ``s`` [N]: ``coverage`` (the fraction of samples after the
  start-up with ``|F_est - F| <= 1.96 s``), ``width`` (the mean 95 % interval width, % of
  thrust) and ``nll`` (the mean Gaussian negative log-likelihood of the true thrust, in units of
  % of thrust).
"""

from __future__ import annotations

import math

import numpy as np

from ..estimation.learned_kernel import Z95  # the 97.5 % normal quantile, defined once
from ..study.metrics import peak_error, thrust_error_pct  # noqa: F401 - one definition each

T90_SMOOTH_S = 0.1
T90_MIN_CHANGE_PCT = 0.05


def _win(t, t0, t1):
    return (t >= t0 - 1e-9) & (t <= t1 + 1e-9)


def window_mean(t, e, window) -> float:
    """The mean of ``e`` over ``window`` (t0, t1) [s]."""
    m = _win(t, *window)
    return float(np.mean(e[m])) if m.any() else math.nan


def iae(t, e, t0) -> float:
    """The integral of ``|e|`` dt from t0 (trapezoidal) [unit of e x s]."""
    m = t >= t0 - 1e-9
    if m.sum() < 2:
        return 0.0
    a = np.abs(e[m])
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * np.diff(t[m])))


def window_std(t, e, window) -> float:
    """The sample standard deviation of ``e`` over ``window``."""
    m = _win(t, *window)
    return float(np.std(e[m], ddof=1)) if m.sum() > 1 else math.nan


def thrust_change_defined(t, f_true, t_step, window) -> bool:
    """Whether the true thrust changes by at least :data:`T90_MIN_CHANGE_PCT` % between the
    second before ``t_step`` and ``window`` (where a t90 is defined)."""
    t, f_true = np.asarray(t, float), np.asarray(f_true, float)
    before, after = _win(t, t_step - 1.0, t_step - 1e-6), _win(t, *window)
    if not before.any() or not after.any():
        return False
    f0 = float(np.mean(f_true[before]))
    return abs(float(np.mean(f_true[after])) - f0) >= T90_MIN_CHANGE_PCT / 100.0 * abs(f0)


def time_to_90(t, f_est, f_true, t_step, window, smooth_s=T90_SMOOTH_S) -> float:
    """The time from ``t_step`` until the estimate has followed 90 % of the true thrust change
    (see the module docstring) [s]; NaN when not defined or not reached."""
    t = np.asarray(t, float)
    f_est, f_true = np.asarray(f_est, float), np.asarray(f_true, float)
    before = _win(t, t_step - 1.0, t_step - 1e-6)
    after = _win(t, *window)
    if not before.any() or not after.any():
        return math.nan
    if not thrust_change_defined(t, f_true, t_step, window):
        return math.nan
    d_true = float(np.mean(f_true[after])) - float(np.mean(f_true[before]))
    e0 = float(np.mean(f_est[before]))
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    k = max(1, int(round(smooth_s / dt)))
    c = np.cumsum(np.concatenate([[0.0], f_est - e0]))
    idx = np.arange(t.size)
    lo = np.maximum(idx + 1 - k, 0)
    trailing = (c[idx + 1] - c[lo]) / (idx + 1 - lo)
    hit = (t >= t_step - 1e-9) & (trailing / d_true >= 0.9)
    if not hit.any():
        return math.nan
    return float(t[np.argmax(hit)] - t_step)


def fault_metrics(declared, sensor=None, t_fault=None) -> dict:
    """``declared``: the estimator's screening events [(time [s], sensor)] or [(time [s],
    sensor, kind)] (a ``readmitted`` event, a sensor taken back, is neither an alarm nor a
    detection); ``sensor``, ``t_fault``: the injected sensor fault (None: none). Returns
    false_alarms, missed (None without a fault) and latency [s] (None when not detected)."""
    fa = 0
    first = None
    for ev in declared:
        tt, s = ev[0], ev[1]
        if len(ev) > 2 and ev[2] == "readmitted":
            continue
        if sensor is not None and s == sensor and tt >= t_fault - 1e-9:
            first = tt if first is None else min(first, tt)
        else:
            fa += 1
    if sensor is None:
        return {"false_alarms": fa, "missed": None, "latency": None}
    return {
        "false_alarms": fa,
        "missed": 0 if first is not None else 1,
        "latency": None if first is None else float(first - t_fault),
    }


def interval_metrics(t, f_est, f_true, std, t0) -> dict:
    """Coverage of the 95 % interval, its mean width [% of thrust] and the mean negative
    log-likelihood (errors in % of thrust) at t >= t0 (see the module docstring)."""
    t = np.asarray(t, float)
    m = (t >= t0 - 1e-9) & np.isfinite(std) & (np.asarray(std, float) > 0)
    if not m.any():
        return {"coverage": math.nan, "width": math.nan, "nll": math.nan}
    f = np.asarray(f_true, float)[m]
    e = 100.0 * (np.asarray(f_est, float)[m] - f) / f
    s = 100.0 * np.asarray(std, float)[m] / f
    return {
        "coverage": float(np.mean(np.abs(e) <= Z95 * s)),
        "width": float(np.mean(2.0 * Z95 * s)),
        "nll": float(np.mean(0.5 * np.log(2.0 * np.pi * s * s) + 0.5 * (e / s) ** 2)),
    }


# ---------------------------------------------------------------------------- over the fleet
def percentiles(v) -> dict:
    """n, p50, p95, max of the finite values of ``v`` (None where there are none)."""
    a = np.asarray(v, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"n": 0, "p50": None, "p95": None, "max": None}
    return {
        "n": int(a.size),
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "max": float(np.max(a)),
    }


def _mean(v):
    a = np.asarray(v, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else None


def condition_metrics(rows: dict) -> dict:
    """The metrics of one estimator in one condition over the fleet from its runs' per-run
    columns ``rows`` (name -> array, one value per run: steady, peak, iae, t90, noise,
    t90_missed, false_alarms, missed, latency, coverage, width, nll; NaN where not
    defined)."""
    st = percentiles(np.abs(rows["steady"]))
    pk = percentiles(rows["peak"])
    ia = percentiles(rows["iae"])
    t9 = percentiles(rows["t90"])
    nz = percentiles(rows["noise"])
    lat = percentiles(rows["latency"])
    missed = np.asarray(rows["missed"], float)
    faulted = np.isfinite(missed)
    return {
        "runs": int(len(np.asarray(rows["steady"]))),
        "steady_p50_pct": st["p50"],
        "steady_p95_pct": st["p95"],
        "steady_max_pct": st["max"],
        "transient_peak_p50_pct": pk["p50"],
        "transient_peak_p95_pct": pk["p95"],
        "transient_peak_max_pct": pk["max"],
        "iae_p50_pct_s": ia["p50"],
        "iae_p95_pct_s": ia["p95"],
        "t90_p50_s": t9["p50"],
        "t90_p95_s": t9["p95"],
        "t90_not_reached": int(np.nansum(np.asarray(rows["t90_missed"], float))),
        "noise_std_p50_pct": nz["p50"],
        "false_alarms": int(np.nansum(np.asarray(rows["false_alarms"], float))),
        "missed_detections": int(np.nansum(missed[faulted])) if faulted.any() else None,
        "detection_latency_p50_s": lat["p50"],
        "coverage95": _mean(rows["coverage"]),
        "interval_width_pct": _mean(rows["width"]),
        "nll": _mean(rows["nll"]),
    }


__all__ = [
    "window_mean",
    "iae",
    "window_std",
    "time_to_90",
    "fault_metrics",
    "interval_metrics",
    "percentiles",
    "condition_metrics",
]
