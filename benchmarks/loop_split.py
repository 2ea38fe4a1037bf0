"""What P1's estimators cost a sample in the compiled loop, apart from the run's set-up.

    python benchmarks/loop_split.py [REPS]

P1 (30 s at 0.02 s: real engine, sensors, speed control) with none, the KTF, the CTF and both of
its estimators: the CPU of the sample loop alone (the kernel ``run_block``, timed around
``CompiledRun._block``) per sample, and the whole ``run_scenario``'s CPU (the trims, the filters'
design and the results too) as a real-time factor; medians of REPS runs (default 5) after one
to warm up. An estimator's cost a sample is its row's loop time less the ``none`` row's. Run it
with another tree's ``src`` on PYTHONPATH to compare, alternating, on the same machine.
"""

import statistics
import sys
import time

from turbotrack import EngineModel
from turbotrack.simulation import compiled, run_scenario
from turbotrack.simulation.scenario import load_scenario

LOOP = [0.0]
_block = compiled.CompiledRun._block


def _timed(self, k0, k1):
    t = time.process_time()
    r = _block(self, k0, k1)
    LOOP[0] += time.process_time() - t
    return r


def main():
    reps = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    compiled.CompiledRun._block = _timed
    e = EngineModel()
    sc = load_scenario("P1")
    full = sc.estimators
    n = round(sc.duration_s / sc.dt_s)
    sets = {"none": (), "KTF": full[:1], "CTF": full[1:], "both": full}
    for name, est in sets.items():
        s = sc.with_changes(estimators=est)
        run_scenario(s, e, loop="compiled")
        tot, loop = [], []
        for _ in range(reps):
            LOOP[0] = 0.0
            t = time.process_time()
            run_scenario(s, e, loop="compiled")
            tot.append(time.process_time() - t)
            loop.append(LOOP[0])
        T, Lp = statistics.median(tot), statistics.median(loop)
        print(
            f"{name:5s} loop {Lp / n * 1e6:6.1f} us/sample  run {T * 1e3:6.1f} ms "
            f"(rtf {sc.duration_s / T:4.0f})",
            flush=True,
        )


if __name__ == "__main__":
    main()
