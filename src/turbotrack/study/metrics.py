"""Metrics of the experiments spec (../shared/spec/experiments.md), as pure functions on arrays.

All errors are in percent. ``t`` is the sample time [s] (increasing), ``e`` an error series in
percent (see :func:`thrust_error_pct`). A *plateau* is the interval between two events (or between
the start and the first event, or the last event and the end of the run); its steady window is the
last ``window_s`` (1 s) before it ends.
"""

from __future__ import annotations

import math

import numpy as np

from ..simulation.run_metrics import STARTUP_S  # one definition: the first 1 s of start-up

STEADY_WINDOW_S = 1.0  # steady-state error: mean over the last 1 s before the next event

SETTLING_BAND_PCT = 0.02  # settling time: |e - final| stays within 0.02 %

_EPS = 1e-9


def thrust_error_pct(f_est, f_true) -> np.ndarray:
    """e_F = (F_est - F_e) / F_e in percent."""
    f_est = np.asarray(f_est, float)
    f_true = np.asarray(f_true, float)
    return 100.0 * (f_est - f_true) / f_true


def plateaus(events, t_end: float, t_start: float = 0.0) -> list[tuple[float, float]]:
    """The plateaus [(start, end), ...] cut by the event times (sorted, duplicates and times
    outside (t_start, t_end) dropped)."""
    cuts = sorted({float(x) for x in events if t_start < float(x) < t_end})
    edges = [float(t_start)] + cuts + [float(t_end)]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:])]


def _window(t, t0, t1, include_end=False):
    t = np.asarray(t, float)
    m = (t >= t0 - _EPS) & (t < t1 - _EPS)
    if include_end:
        m |= np.abs(t - t1) <= _EPS
    return m


def steady_errors(t, e, events, t_end=None, window_s: float = STEADY_WINDOW_S) -> list[float]:
    """Steady-state error of each plateau: the mean of e over [end - window_s, end) (the plateau
    ending at the run's end includes its last sample). One value per plateau, NaN where the window
    holds no sample."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    out = []
    for a, b in plateaus(events, t_end, float(t[0])):
        m = _window(t, max(a, b - window_s), b, include_end=abs(b - t_end) <= _EPS)
        out.append(float(np.mean(e[m])) if m.any() else math.nan)
    return out


SETTLED_TAUS = 5.0  # a plateau is settled when it lasts this many slowest time constants


def settled(events, t_end, tau: float, t_start: float = 0.0) -> list[bool]:
    """Per plateau: whether it lasts at least SETTLED_TAUS slowest time constants ``tau`` of the
    filter [s] (if not, its "steady" error is still a transient)."""
    return [bool(b - a >= SETTLED_TAUS * tau) for a, b in plateaus(events, t_end, t_start)]


def drift(t, e, events, t_end=None, fraction: float = 0.5) -> list[float]:
    """Per plateau: the slope of e [%/s] over its last ``fraction`` (a least-squares line), the
    remaining drift of an error that has not settled."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    out = []
    for a, b in plateaus(events, t_end, float(t[0])):
        m = _window(t, b - fraction * (b - a), b, include_end=abs(b - t_end) <= _EPS)
        out.append(float(np.polyfit(t[m], e[m], 1)[0]) if m.sum() > 2 else math.nan)
    return out


def peak_error(t, e, t0: float = STARTUP_S, t1: float | None = None) -> float:
    """max |e| over t0 <= t <= t1 (default: after the first 1 s to the end)."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    t1 = float(t[-1]) if t1 is None else t1
    m = (t >= t0 - _EPS) & (t <= t1 + _EPS)
    return float(np.max(np.abs(e[m]))) if m.any() else math.nan


def settling_time(
    t, e, t_event: float, t_next: float, final: float | None = None, band: float = SETTLING_BAND_PCT
) -> float:
    """Seconds after ``t_event`` until |e - final| stays within ``band`` up to ``t_next``
    (``final`` defaults to the mean over the last 1 s before ``t_next``). 0 when it never leaves
    the band; NaN when it is still outside at the last sample before ``t_next``."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    m = (t >= t_event - _EPS) & (t <= t_next + _EPS)
    if not m.any():
        return math.nan
    tt, ee = t[m], e[m]
    if final is None:
        w = tt >= t_next - STEADY_WINDOW_S - _EPS
        final = float(np.mean(ee[w]))
    out = np.abs(ee - final) > band
    if not out.any():
        return 0.0
    last = int(np.nonzero(out)[0][-1])
    if last == tt.size - 1:
        return math.nan
    return float(tt[last + 1] - t_event)


def settling_times(t, e, events, t_end=None, band: float = SETTLING_BAND_PCT) -> list[float]:
    """Settling time after each event (to within ``band`` of that plateau's steady error)."""
    t = np.asarray(t, float)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    ps = plateaus(events, t_end, float(t[0]))
    finals = steady_errors(t, e, events, t_end)
    return [settling_time(t, e, a, b, f, band) for (a, b), f in zip(ps[1:], finals[1:])]


def noise_std(t, e, events, t_end=None, fraction: float = 0.5) -> list[float]:
    """Standard deviation of e over the last ``fraction`` of each plateau (after the transient of
    the event, where e is noise about its steady value). One value per plateau."""
    t = np.asarray(t, float)
    e = np.asarray(e, float)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    out = []
    for a, b in plateaus(events, t_end, float(t[0])):
        m = _window(t, b - fraction * (b - a), b, include_end=abs(b - t_end) <= _EPS)
        out.append(float(np.std(e[m], ddof=1)) if m.sum() > 1 else math.nan)
    return out


def noise_ratio(std_ctf, std_ktf) -> float:
    """The CTF's noise over the KTF's (means over plateaus)."""
    a = float(np.nanmean(np.asarray(std_ctf, float)))
    b = float(np.nanmean(np.asarray(std_ktf, float)))
    return a / b if b > 0 else math.nan


def tracking_rms_pct(y_engine, y_model, y_design, t=None, t0: float = STARTUP_S) -> float:
    """RMS of (y_engine - y_model) / y_design in percent (over t >= t0 when t is given)."""
    r = 100.0 * (np.asarray(y_engine, float) - np.asarray(y_model, float)) / float(y_design)
    if t is not None:
        r = r[np.asarray(t, float) >= t0 - _EPS]
    return float(np.sqrt(np.mean(r * r))) if r.size else math.nan


def oscillation_count(x, tol: float = 0.0) -> int:
    """Number of reversals of direction of x (sign changes of its increments larger than tol)."""
    d = np.diff(np.asarray(x, float))
    d = d[np.abs(d) > tol]
    if d.size < 2:
        return 0
    return int(np.sum(np.sign(d[1:]) != np.sign(d[:-1])))


def overshoot_pct(est, true, t, events, t_end=None) -> float:
    """Largest excursion of est beyond the value true settles to on each plateau, as a percentage
    of that plateau's step of true (0 when est never passes it). NaN if no step changes true."""
    est = np.asarray(est, float)
    true = np.asarray(true, float)
    t = np.asarray(t, float)
    t_end = float(t[-1]) if t_end is None else float(t_end)
    worst = math.nan
    ps = plateaus(events, t_end, float(t[0]))
    for (a, b), (pa, _) in zip(ps[1:], ps[:-1]):
        m = _window(t, a, b, include_end=abs(b - t_end) <= _EPS)
        before = true[_window(t, pa, a)]
        if not m.any() or not before.size:
            continue
        step = float(true[m][-1] - before[-1])
        if abs(step) < 1e-12:
            continue
        beyond = (est[m] - true[m][-1]) * math.copysign(1.0, step)
        ov = max(float(np.max(beyond)), 0.0) / abs(step) * 100.0
        worst = ov if math.isnan(worst) else max(worst, ov)
    return worst


def finite_or_none(v):
    """JSON-ready: floats, None for NaN / inf, lists and dicts recursively."""
    if isinstance(v, dict):
        return {str(k): finite_or_none(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [finite_or_none(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    return v


__all__ = [
    "thrust_error_pct",
    "plateaus",
    "steady_errors",
    "peak_error",
    "settling_time",
    "settling_times",
    "noise_std",
    "noise_ratio",
    "tracking_rms_pct",
    "oscillation_count",
    "overshoot_pct",
    "finite_or_none",
    "STEADY_WINDOW_S",
    "STARTUP_S",
    "SETTLING_BAND_PCT",
]
