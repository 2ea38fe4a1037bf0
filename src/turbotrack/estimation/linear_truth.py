"""Run the tracking filters against a linear 'engine' (a normalized linear model with a constant
health deviation): the check that a design is right before it meets the nonlinear engine.

The truth is the model discretized by the zero-order hold at the sample dt. The KTF sees the
normalized measured deviation directly (its nominal model is the healthy linear model, whose
deviation is zero); the CTF tracks the truth with a linear onboard copy whose tuners it sets.
"""

from __future__ import annotations

import numpy as np

from .ctf import CTFCore
from .design import zoh
from .ktf import KTFCore


def run_ktf_linear(core: KTFCore, A, G, C, H, Cz, M, eta, dt, steps):
    """Truth with health ``eta`` from t = 0; returns (tuner history [steps, p],
    thrust error history [steps] = zhat - z in normalized units)."""
    A, G, C, H, Cz, M = (np.atleast_2d(np.asarray(a, float)) for a in (A, G, C, H, Cz, M))
    Phi, Gam = zoh(A, G, dt)
    x = np.zeros(A.shape[0])
    tun, err = np.zeros((steps, G.shape[1])), np.zeros(steps)
    for k in range(steps):
        x = Phi @ x + Gam @ eta
        y = C @ x + H @ eta
        core.update(y)
        tun[k] = core.tuners
        err[k] = core.z[0] - (Cz @ x + M @ eta)[0]
    return tun, err


def run_ctf_linear(core: CTFCore, A, G, C, H, Cz, M, eta, dt, steps):
    """Truth with health ``eta`` and a linear onboard model driven by the CTF's tuners; returns
    (tuner history, thrust error history, tracking error history [steps, m])."""
    A, G, C, H, Cz, M = (np.atleast_2d(np.asarray(a, float)) for a in (A, G, C, H, Cz, M))
    Phi, Gam = zoh(A, G, dt)
    x = np.zeros(A.shape[0])
    xm = np.zeros(A.shape[0])
    p, m = G.shape[1], C.shape[0]
    tun, err, trk = np.zeros((steps, p)), np.zeros(steps), np.zeros((steps, m))
    for k in range(steps):
        x = Phi @ x + Gam @ eta
        xm = Phi @ xm + Gam @ core.eta
        y = C @ x + H @ eta
        ym = C @ xm + H @ core.eta
        e = y - ym
        err[k] = (Cz @ xm + M @ core.eta)[0] - (Cz @ x + M @ eta)[0]
        trk[k] = e
        core.update(e, xm if core.state == "model" else None)
        tun[k] = core.eta
    return tun, err, trk
