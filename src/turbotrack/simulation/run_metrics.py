"""Each estimator's thrust error in one run, where the truth is known (a simulation): what a user
asks of their own run. Used by :meth:`Results.thrust_errors`, ``simulate``'s summary and printout
and the figure's error panel.

The error is ``100 (Fn_est - Fn) / Fn`` [%], with ``Fn`` the true net thrust. Over the run after
the start-up (``startup_s``, default 1 s: the filters start from the design-point health and
converge within about 0.6 s on the packaged engines):

- ``steady_pct``: the mean error over the second half of the last plateau, the stretch at the end
  of the run where PLA, altitude, Mach and every health modifier stay constant (the estimate has
  had half the plateau to settle); ``steady_window_s`` gives that window;
- ``peak_pct``: the error of largest magnitude (signed) and ``peak_t_s`` its time;
- ``rms_pct``: the root mean square of the error.
"""

from __future__ import annotations

import numpy as np

STARTUP_S = 1.0
METRICS = ("steady_pct", "peak_pct", "peak_t_s", "rms_pct", "steady_window_s")


def results_estimators(res) -> list[str]:
    """The estimators whose thrust estimate the run holds (``Fn_<name>`` columns)."""
    return [
        n[3:]
        for n, s in res.signals.items()
        if n.startswith("Fn_") and s.description.startswith("net thrust estimated by")
    ]


def thrust_error(res, name: str) -> np.ndarray:
    """The relative thrust error of estimator ``name`` [%] at every row."""
    fn = res["Fn"]
    with np.errstate(divide="ignore", invalid="ignore"):
        return 100.0 * (res[f"Fn_{name}"] - fn) / fn


def _plateau_start(res) -> int:
    """First row of the last stretch where the run's inputs stay constant."""
    cols = ["PLA", "alt", "Mach"] + [
        n for n, s in res.signals.items() if s.description.startswith("health modifier")
    ]
    start = 0
    for c in cols:
        y = res[c]
        changed = np.flatnonzero(np.abs(np.diff(y)) > 1e-12 * max(1.0, float(np.nanmax(np.abs(y)))))
        if changed.size:
            start = max(start, int(changed[-1]) + 1)
    return start


def thrust_errors(res, startup_s: float = STARTUP_S) -> dict:
    """name -> {steady_pct, peak_pct, peak_t_s, rms_pct, steady_window_s} for every estimator of
    the run (empty without one, or without the true thrust)."""
    if res.n < 2 or "Fn" not in res.signals:
        return {}
    t = res["t"]
    after = t >= t[0] + startup_s - 1e-9
    if not after.any():
        after = np.ones_like(t, dtype=bool)
    k0 = _plateau_start(res)
    k_steady = k0 + (res.n - k0) // 2
    k_steady = min(k_steady, res.n - 1)
    out = {}
    for name in results_estimators(res):
        e = thrust_error(res, name)
        ea = e[after & np.isfinite(e)]
        if ea.size == 0:
            continue
        i = int(np.argmax(np.abs(ea)))
        es = e[k_steady:]
        es = es[np.isfinite(es)]
        out[name] = {
            "steady_pct": float(np.mean(es)) if es.size else float("nan"),
            "peak_pct": float(ea[i]),
            "peak_t_s": float(t[after & np.isfinite(e)][i]),
            "rms_pct": float(np.sqrt(np.mean(ea**2))),
            "steady_window_s": [float(t[k_steady]), float(t[-1])],
        }
    return out


def format_thrust_errors(errors: dict) -> str:
    """The printout of :func:`thrust_errors`: one line per estimator."""
    if not errors:
        return ""
    lines = ["  thrust error [%]   steady      peak (at t)       RMS after start-up"]
    for name, m in errors.items():
        lines.append(
            f"  {name:14s} {m['steady_pct']:+9.4f} {m['peak_pct']:+9.4f} "
            f"({m['peak_t_s']:6.2f} s) {m['rms_pct']:9.4f}"
        )
    return "\n".join(lines)


__all__ = ["thrust_error", "thrust_errors", "format_thrust_errors", "results_estimators"]
