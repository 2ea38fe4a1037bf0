"""The synthetic screening set-up of the screening tests (test_screening_moves.py,
test_screening_paper.py): an estimator on the paper's sensors, armed, with the innovation
variances of a noise-free engine, and a feed of readings through the compiled screening."""

from __future__ import annotations

import numpy as np

from turbotrack.engine.model import EngineModel
from turbotrack.estimation import kernels as K
from turbotrack.estimation import layout as L
from turbotrack.estimation import make_estimator


def armed(kind: str = "CTF", t: float = 2.0):
    """An estimator ``kind`` on the paper's sensors (N1, N2, P3, T5), armed at ``t``, its
    innovation variances tiny (every threshold at the 0.5 % floor). Returns (est, S, dt, events):
    the kernel's arrays, the sample time and the fault-event buffer."""
    est = make_estimator(kind, EngineModel())
    assert list(est.sensor_names) == ["N1", "N2", "P3", "T5"]
    est.t = t
    est._set_scalar("armed", 1.0)
    S = (est.table, est.sensor_table, est.params, est.state)
    sig = int(est.table[0, L.ES_SIG])
    est.state[sig : sig + len(est.sensor_names)] = 1e-10
    dt = float(est.params[int(est.table[0, L.EP_SCAL]) + L.EST_PARAMS.dt])
    events = (np.zeros((16, L.FAULT_EVENT.width)), np.zeros(1))
    return est, S, dt, events


def feed(est, S, dt, events, ys, ym) -> list[tuple[float, int, float]]:
    """Screen the readings ``ys`` (one row a sample) against the model outputs ``ym``; returns
    every recorded event as (reading time, sensor index, gross flag)."""
    for y in ys:
        K.screen(S, 0, np.asarray(y, float), ym, *events)
        est.t = est.t + dt
    ev, n = events
    return [
        (
            float(ev[k, L.FAULT_EVENT.time]),
            int(ev[k, L.FAULT_EVENT.sensor]),
            float(ev[k, L.FAULT_EVENT.gross]),
        )
        for k in range(int(n[0]))
    ]
