"""One fleet run of the benchmark against its reference solution (Heun at dt / 16):
:func:`turbotrack.benchmark.reference_run.reference_error`; issue 22's budget is 1e-4 of thrust
and speeds.

    python benchmarks/fleet_run_reference.py CASE_INDEX ENGINE [METHOD [SUBSTEPS]]

e.g. ``9 383`` (the altitude sweep, test engine 383: both linearly implicit steps, lintrap and
lin1, leave ~1 % of N2 at 4.74 s; Heun at dt and lintrap at dt / 2 stay below 1e-6)."""

import sys

from turbotrack.benchmark.reference_run import reference_error

if __name__ == "__main__":
    ci, eng = int(sys.argv[1]), int(sys.argv[2])
    step = {}
    if len(sys.argv) > 3 and sys.argv[3] != "default":
        step["method"] = sys.argv[3]
    if len(sys.argv) > 4:
        step["substeps"] = int(sys.argv[4])
    print(f"case {ci} engine {eng} {step or 'default step'}: {reference_error(ci, eng, **step)}")
