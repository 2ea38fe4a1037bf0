"""Benchmark runs against their reference solutions, many at once: how many of the fleet's runs
(production sensors, informed) leave more than issue 22's budget (1e-4 of thrust or speed).

    python benchmarks/fleet_reference_scan.py CASES ENGINES [replay]

CASES and ENGINES are ranges of fleet case indices and test engines, e.g. ``0-9 0-499`` (5000
runs, about 12 min on 2 cores for the closed-loop reference). Each run is compared with
:func:`turbotrack.benchmark.reference_run.reference_error` (the whole closed loop again with
Heun at dt / 16) or, with ``replay``, :func:`~turbotrack.benchmark.reference_run.replay_error`
(the engine driven open loop by the run's own inputs: the integration alone). Prints the runs
over the budget (the worst first), the median and 99th percentile of the thrust error, and the
worst per case. Measured on release 0.3 (docs/api/transient.md): 77 of 5000 closed-loop runs
over the budget before tstep.STATUS_RETAKE and the refresh's base at x, 4 after (the control's
branch: replayed, 3.4e-5 and 4.1e-6 for the two worst)."""

import sys
import time

import numpy as np

from turbotrack.benchmark.reference_run import reference_error, replay_error
from turbotrack.engine.step_accuracy import BUDGET


def _range(text: str) -> range:
    lo, _, hi = text.partition("-")
    return range(int(lo), int(hi or lo) + 1)


def scan(cases, engines, replay: bool = False) -> dict:
    """{(case, engine): the worst relative errors} of every run."""
    measure = replay_error if replay else reference_error
    return {(c, e): measure(c, e) for c in cases for e in engines}


def report(errs: dict) -> None:
    over = {
        k: v
        for k, v in errs.items()
        if v["fn"] > BUDGET["fn"] or max(v["n1"], v["n2"]) > BUDGET["n"]
    }
    fn = np.array([v["fn"] for v in errs.values()])
    print(
        f"{len(errs)} runs, {len(over)} over the budget; thrust error p50 {np.median(fn):.2e}, "
        f"p99 {np.quantile(fn, 0.99):.2e}, max {fn.max():.2e}"
    )
    for (c, e), v in sorted(over.items(), key=lambda kv: -kv[1]["fn"]):
        print(
            f"  case {c} engine {e}: fn {v['fn']:.2e} at {v['t_fn']:.2f} s, n1 {v['n1']:.2e}, n2 {v['n2']:.2e}"
        )
    for c in sorted({c for c, _ in errs}):
        worst = max((v["fn"], e) for (cc, e), v in errs.items() if cc == c)
        print(f"  case {c}: worst fn {worst[0]:.2e} (engine {worst[1]})")


if __name__ == "__main__":
    t0 = time.perf_counter()
    errs = scan(_range(sys.argv[1]), _range(sys.argv[2]), replay=sys.argv[3:4] == ["replay"])
    report(errs)
    print(f"{time.perf_counter() - t0:.0f} s")
