"""A compiled plug-in estimator in one file (see docs/guide/estimators.md).

``CompiledIntegralTracker`` is the tracker of ``my_filters.IntegralTracker`` (its tuners
integrate the normalized tracking errors through the pseudo-inverse of the steady-state
sensitivity of the sensors to the tuners, ``d eta / dt = gain * pinv(Sy) e``, clipped to
``bounds``) written as a compiled law: it runs in the compiled loop, at the speed of the packaged
filters. What the file declares:

- ``settings``: its own scenario keys with types, ranges and units (checked by the scenario
  parser, passed to the constructor);
- ``PARAMS`` and ``STATE``: the layouts of its flat parameter and state arrays;
- ``law``: the compiled step (plain Python numba compiles), called every sample with the
  tracking errors ``e`` of its sensors; everything else (the onboard model at the tuners, the
  errors, sensor screening, the divergence guard) is the packaged code.

Name it in a scenario as ``kind = "compiled_filter:CompiledIntegralTracker"`` (with this
folder on ``sys.path``); the results' ``meta["loop"]`` is ``"compiled"``.
"""

import numpy as np

from turbotrack.estimation import CompiledLawFilter, Setting, linear_model_for
from turbotrack.layouts import declare

#: parameters: the tuner bounds, then the gain matrix K = gain pinv(Sy) [p, m], row-major
PARAMS = declare("PARAMS", "lo hi K")
#: state: the number of updates so far (a law may keep what it likes here)
STATE = declare("STATE", "updates")


def law(prm, st, e, tuners, dt):
    """tuners += dt K e, clipped to [lo, hi]."""
    p, m = tuners.size, e.size
    for j in range(p):
        v = tuners[j]
        for r in range(m):
            v += dt * prm[PARAMS.K + j * m + r] * e[r]
        tuners[j] = min(max(v, prm[PARAMS.lo]), prm[PARAMS.hi])
    st[STATE.updates] += 1.0


class CompiledIntegralTracker(CompiledLawFilter):
    settings = {
        "gain": Setting("float", 0.0, 50.0, "1/s", default=2.0, lo_open=True, doc="integral gain"),
        "bounds": Setting("bounds", -0.5, 0.5, "-", default=(-0.1, 0.1), doc="tuner bounds"),
    }
    law = law

    def __init__(self, engine, point=None, *, gain=2.0, bounds=(-0.1, 0.1), **common):
        super().__init__(engine, point, **common)
        lm = linear_model_for(engine, self.point, self.tuner_set, self.sensor_names)
        Sy = lm.H - lm.C @ np.linalg.solve(lm.A, lm.G)  # steady sensor change per tuner
        K = float(gain) * np.linalg.pinv(Sy)
        prm = np.concatenate([[bounds[0], bounds[1]], K.ravel()])
        self.set_law_arrays(prm, np.zeros(STATE.width))
