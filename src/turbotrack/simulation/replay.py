"""A run's real engine driven again, open loop, by the commands its run recorded.

In closed loop the control reads the engine's sensors, so a step's error goes round the loop and
comes back as a different fuel command; where the control switches (a limiter taking over, a
schedule's corner) an error of 1e-6 can pick the other branch, and the two runs part by far
more than the step's own error. :func:`replay_engine` feeds the engine the run's own inputs
instead (each sample's recorded actuator commands through the same actuator dynamics, its
flight condition, demands and health, held over the step: zero-order hold), so comparing a
replay at a fine step with the run measures the integration alone. With the run's own step the
replay is the run again, bit for bit (tests/test_replay.py)."""

from __future__ import annotations

import numpy as np

from ..engine.transient import TransientEngine
from . import runner as _runner


def replay_engine(
    sc, engine, results, *, onboard=None, method: str | None = None, substeps: int = 1
) -> dict:
    """The real engine ``engine`` of scenario ``sc``'s run ``results`` (its estimators do not
    act on the engine and are left out) from the run's initial trim, stepped with ``method`` at
    ``substeps`` per sample through the run's recorded inputs. Returns {"t", "Fn" and each
    shaft's speed}: arrays over the run's samples, the outputs as the results record them."""
    r = _runner._build_run(sc, engine, None, [], onboard)
    r.sim = TransientEngine(r.engine, r.p0, dt=sc.dt_s, substeps=substeps, method=method)
    arch = r.engine.arch
    acts, health = arch.actuator_names, arch.health_names
    speeds = [sh.speed for sh in arch.shafts]
    cmd_cols = {n: results[n] for n in acts}
    hp_cols = np.column_stack([results[n] for n in health])
    t, alt, mach = results["t"], results["alt"], results["Mach"]
    n = len(t)
    fn = np.empty(n)
    spd = np.empty((n, len(speeds)))
    # the speeds as the results hold them: the outputs of the step's last evaluation (which
    # can differ from the integrated state by up to tstep.SETTLE)
    fn[0], spd[0] = r.sim.output("Fn"), [r.sim.output(s) for s in speeds]
    for k in range(n - 1):
        cmd = {a: float(cmd_cols[a][k]) for a in acts}
        cmd.setdefault("Wfab", 0.0)
        cmd.setdefault("A8", None)
        _runner._advance(r, alt[k], mach[k], sc.demands(t[k]), hp_cols[k], cmd)
        fn[k + 1], spd[k + 1] = r.sim.output("Fn"), [r.sim.output(s) for s in speeds]
    out = {"t": np.asarray(t, float), "Fn": fn}
    out.update({s: spd[:, i] for i, s in enumerate(speeds)})
    return out


__all__ = ["replay_engine"]
