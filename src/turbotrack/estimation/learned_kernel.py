"""The compiled part of the learned estimators (``hybrid``, ``direct``): their features and the
evaluation of a quantile tree ensemble from its arrays (numba), one sample at a time.

A learned model is one flat float array ``P`` (:data:`LEARN` header, then the ridge
coefficients, the tree roots and the nodes; :mod:`turbotrack.estimation.learned_model` builds
it from scikit-learn's fitted trees and saves it as .npz). Its state ``st`` is
``[started, yf (m), x (nf), q (3), out (2)]``: the low-passed measurements, the last feature
vector, quantiles and estimate (thrust, std).

Features of a sample (``nf`` of them), from the flight condition of the step (altitude H [m],
Mach, dT [K], inlet total temperature Tt [K] and pressure Pt [Pa]; theta = Tt / 288.15, delta =
Pt / 101325), the measurements y low-passed with ``alpha`` (yf += alpha (y - yf); a sensor
declared failed keeps its last value) and corrected (yf / (theta^a delta^b), a and b per
sensor), and, for the hybrid, its tracking filter's tuners and thrust::

    [H, Ma, dT, theta, delta, yc (m), tuners (p), Fm / delta]     (hybrid, mode 0)
    [H, Ma, dT, theta, delta, yc (m)]                              (direct, mode 1)

The estimate: a base B (the hybrid: its filter's thrust Fm; the direct: delta times a ridge
regression of the corrected thrust on the features), the three quantiles q_lo, q_50, q_hi of
the relative residual F / B - 1 (gradient-boosted trees with quantile loss), and a conformal
scale k (fitted on held-out engines): F = B (1 + q_50), std = k |B| (q_hi - q_lo) / (2 z95).
The trees compare float32 features, as scikit-learn does, so that the compiled evaluation
equals ``predict`` to the last bit of the sum.
"""

from __future__ import annotations

import numba
import numpy as np

from ..layouts import declare

#: the header of a learned model's parameter array (then ridge[nf], roots[nt], nodes 5 x nn:
#: feature, threshold, left, right, value)
LEARN = declare(
    "LEARN",
    "mode nf m p alpha k_scale ridge0 nt0 nt1 nt2 init0 init1 init2 lr0 lr1 lr2 nn "
    "exp_theta:16 exp_delta:16",
)
MAX_SENSORS = 16
MODE_HYBRID, MODE_DIRECT = 0, 1
Z95 = 1.959963984540054
THETA_REF, DELTA_REF = 288.15, 101325.0
N_FLIGHT = 5  # H, Ma, dT, theta, delta
_jit = numba.njit(cache=True)


def n_features(mode: int, m: int, p: int) -> int:
    """The number of features of a model of ``mode`` on m sensors and p tuners."""
    return N_FLIGHT + m + (p + 1 if mode == MODE_HYBRID else 0)


@_jit
def state_width(m, nf):
    """The width of a learned model's state: started, yf (m), x (nf), q (3), out (2)."""
    return 1 + m + nf + 5


@_jit
def feature_step(P, st, y, failed, h, ma, dtk, tt, pt, tun, fm):
    """One sample's features into st[1 + m:] (see the module); ``failed[r]`` != 0 keeps sensor
    r's filtered value."""
    mode, nf, m = int(P[LEARN.mode]), int(P[LEARN.nf]), int(P[LEARN.m])
    alpha = P[LEARN.alpha]
    theta, delta = tt / THETA_REF, pt / DELTA_REF
    if st[0] == 0.0:
        for r in range(m):
            st[1 + r] = y[r]
        st[0] = 1.0
    else:
        for r in range(m):
            if failed[r] == 0.0:
                st[1 + r] += alpha * (y[r] - st[1 + r])
    x = 1 + m
    st[x], st[x + 1], st[x + 2], st[x + 3], st[x + 4] = h, ma, dtk, theta, delta
    for r in range(m):
        c = theta ** P[LEARN.exp_theta + r] * delta ** P[LEARN.exp_delta + r]
        st[x + N_FLIGHT + r] = st[1 + r] / c
    if mode == MODE_HYBRID:
        p = int(P[LEARN.p])
        for j in range(p):
            st[x + N_FLIGHT + m + j] = tun[j]
        st[x + nf - 1] = fm / delta
    return delta


@_jit
def _forest(P, k, x, t0, nt):
    """Quantile model k: init + sum of lr * leaf value over its trees t0 .. t0 + nt - 1."""
    nf = int(P[LEARN.nf])
    ntot = int(P[LEARN.nt0] + P[LEARN.nt1] + P[LEARN.nt2])
    nn = int(P[LEARN.nn])
    roots = LEARN.width + nf
    feat = roots + ntot
    thr, left, right, val = feat + nn, feat + 2 * nn, feat + 3 * nn, feat + 4 * nn
    lr = P[LEARN.lr0 + k]
    out = P[LEARN.init0 + k]
    for t in range(t0, t0 + nt):
        node = int(P[roots + t])
        while P[left + node] >= 0.0:
            xv = np.float64(np.float32(x[int(P[feat + node])]))
            if xv <= P[thr + node]:
                node = int(P[left + node])
            else:
                node = int(P[right + node])
        out += lr * P[val + node]
    return out


@_jit
def predict_one(P, x, delta, fm, q):
    """The base B and the three quantiles q[0:3] of the relative residual at the features x;
    returns B (the hybrid: fm; the direct: delta times the ridge)."""
    nf = int(P[LEARN.nf])
    if int(P[LEARN.mode]) == MODE_HYBRID:
        base = fm
    else:
        b = P[LEARN.ridge0]
        for j in range(nf):
            b += P[LEARN.width + j] * x[j]
        base = delta * b
    t0 = np.int64(0)  # not the literal 0: one compiled _forest
    for k in range(3):
        nt = int(P[LEARN.nt0 + k])
        q[k] = _forest(P, k, x, t0, nt)
        t0 += nt
    return base


@_jit
def estimate(P, base, q):
    """(thrust [N], its standard deviation [N]) from the base and the quantiles."""
    f = base * (1.0 + q[1])
    hw = P[LEARN.k_scale] * abs(base) * max(q[2] - q[0], 0.0) * 0.5
    return f, hw / Z95


@_jit
def correct(EP, lp, ES, ls, fct, row, y, failed, tun, fm):
    """A learned estimator's sample in the compiled step (nothing allocated): features, trees,
    the estimate (thrust [N], its std [N]) returned and kept in the state's ``out``. ``fct``
    the flight table, ``row`` the step's row (H, Ma, dT, then Ts, Ps, Tt, Pt, ...); ``fm`` the
    filter's thrust (hybrid)."""
    P = EP[lp:]
    m, nf = int(P[LEARN.m]), int(P[LEARN.nf])
    st = ES[ls : ls + state_width(m, nf)]
    delta = feature_step(
        P, st, y, failed, fct[row, 0], fct[row, 1], fct[row, 2], fct[row, 5], fct[row, 6], tun, fm
    )
    xo = 1 + m
    q = st[xo + nf : xo + nf + 3]
    base = predict_one(P, st[xo : xo + nf], delta, fm, q)
    f, s = estimate(P, base, q)
    st[xo + nf + 3] = f
    st[xo + nf + 4] = s
    return f, s


@_jit
def features_series(P, Y, FAILED, FL, TUN, FM):
    """The features of a whole run (rows of Y [n, m], FAILED [n, m], FL [n, 5] = H, Ma, dT, Tt,
    Pt, TUN [n, p], FM [n]) as the compiled step computes them sample by sample: X [n, nf] and
    delta [n]."""
    n = Y.shape[0]
    m, nf = int(P[LEARN.m]), int(P[LEARN.nf])
    st = np.zeros(state_width(m, nf))
    X = np.empty((n, nf))
    D = np.empty(n)
    for k in range(n):
        D[k] = feature_step(
            P, st, Y[k], FAILED[k], FL[k, 0], FL[k, 1], FL[k, 2], FL[k, 3], FL[k, 4], TUN[k], FM[k]
        )
        X[k] = st[1 + m : 1 + m + nf]
    return X, D


@_jit
def predict_series(P, X, D, FM):
    """(thrust [n], std [n], base [n], quantiles [n, 3]) of the features X (rows), delta D and
    filter thrust FM, as the compiled step computes them."""
    n = X.shape[0]
    F, S, B = np.empty(n), np.empty(n), np.empty(n)
    Q = np.empty((n, 3))
    q = np.empty(3)
    for k in range(n):
        B[k] = predict_one(P, X[k], D[k], FM[k], q)
        F[k], S[k] = estimate(P, B[k], q)
        Q[k] = q
    return F, S, B, Q


__all__ = [
    "LEARN",
    "MODE_HYBRID",
    "MODE_DIRECT",
    "n_features",
    "state_width",
    "feature_step",
    "predict_one",
    "estimate",
    "correct",
    "features_series",
    "predict_series",
]
