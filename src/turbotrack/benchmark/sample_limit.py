"""The limit on the engines evaluated: the limit's own estimator run on the drawn engines.

:func:`.limit.thrust_limit` gives the limit's spread over the whole prior. An evaluation scores
a finite sample of engines: on 10 engines the p95 of any estimator's error is the p95 of 10
draws, which can fall well below (or above) the prior's p95, so a ratio to the prior's limit
below 1 is sampling, not an estimator better than the limit. This module applies the limit's
estimator, the posterior mean of :class:`.limit.LimitModel` (``F = f mean + k r``), to the very
unknowns the benchmark drew for each engine (:func:`.draw.draw_engine`): its scatter and wear
``h_*``, its map shape's local deviation at the condition's point
(:func:`turbotrack.engine.map_shape.local_deviation` of the engine with its ``map_seed``) and its
sensor biases ``bias_*``. Its error on engine i is

    e_i = -(f - k C)(theta_i - mean) + k b_i + k n_i,

a known part ``d_i`` plus the window-averaged noise ``k n_i``, zero-mean normal with the std
``s_i`` of the engine's noise amplitude (the noise realisation of the run is not reproduced, so
it is integrated out). The p95 of |e| over the sample is the x with
``mean_i P(|d_i + s_i Z| > x) = 0.05``: the steady p95 the limit would have scored on those
engines (``limit_here_p95_pct`` of the leaderboard; a ratio to it takes the sampling out).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .limit import _condition, _engine, _sensitivities, limit_model, resolve_sensors


def engine_errors(
    engine, condition, prior, sensors, draws, *, control="realistic", window_s=2.0, dt=0.02
) -> dict:
    """The limit's estimator on the engines ``draws`` (dicts of :func:`.draw.draw_engine`) at
    ``condition`` (see the module docstring; the fuel flow known from the valve position, as the
    benchmark's world): ``d`` [n] the known part of each engine's thrust error and ``s`` [n] the
    std of its noise part, both normalized (fraction of thrust)."""

    e = _engine(engine)
    c = _condition(condition)
    names = resolve_sensors(e, sensors)
    draws = list(draws)
    if not draws:
        raise InputError("draws: at least one engine is needed")
    s = _sensitivities(e, c, names, control)
    point, health = s["point"], s["health"]
    ms = prior["map_shape"]
    from ..engine.map_shape import local_deviation

    models, d, sd = {}, np.empty(len(draws)), np.empty(len(draws))
    for i, dr in enumerate(draws):
        a = float(dr["noise_amplitude"])
        if a not in models:
            m = limit_model(
                e, c, prior, names, noise_amplitude=a, control=control, window_s=window_s, dt=dt
            )
            k = m.gain()
            models[a] = (m, k, m.f - k @ m.C, math.sqrt(float(k**2 @ m.noise_sd**2)))
        m, k, row, noise = models[a]
        try:
            h = np.array([float(dr[f"h_{n}"]) for n in health])
        except KeyError as exc:
            raise InputError(f"draws[{i}]: no health deviation {exc.args[0]!r}") from None
        dev = local_deviation(
            e.with_map_shape(int(dr["map_seed"]), float(ms["flow_std"]), float(ms["eff_std"])),
            point,
        )
        theta = h + np.array([dev.get(n, 0.0) for n in health])
        b = np.array([float(dr.get(f"bias_{n}", 0.0)) for n in m.sensors])
        d[i] = -float(row @ (theta - m.mean)) + float(k @ b)
        sd[i] = noise
    return {"d": d, "s": sd}


def sample_p95(d, s) -> float:
    """The 95th percentile of |d_i + s_i Z| over the engines i in equal shares (Z standard
    normal; bisection on the mixture's distribution); same units as ``d`` and ``s``."""
    d, s = np.abs(np.asarray(d, float)), np.asarray(s, float)
    if d.size == 0 or d.shape != s.shape or not (np.all(np.isfinite(d)) and np.all(s >= 0)):
        raise InputError("sample_p95: d and s must be finite arrays of one size, s >= 0")
    lo, hi = 0.0, float(np.max(d + 6.0 * s)) + 1e-300

    from scipy.special import erf

    pos = s > 0
    sq = s[pos] * math.sqrt(2.0)

    def inside(x):  # mean_i P(|d_i + s_i Z| <= x)
        out = (d <= x).astype(float)  # a point mass where s_i = 0
        out[pos] = 0.5 * (erf((x - d[pos]) / sq) + erf((x + d[pos]) / sq))
        return float(np.mean(out))

    for _ in range(100):
        x = 0.5 * (lo + hi)
        lo, hi = (x, hi) if inside(x) < 0.95 else (lo, x)
    return hi


__all__ = ["engine_errors", "sample_p95"]
