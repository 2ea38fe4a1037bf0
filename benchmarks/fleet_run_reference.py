"""One fleet run of the benchmark against its reference solutions (Heun at dt / 16):
:func:`turbotrack.benchmark.reference_run.reference_error` (the whole closed loop again) and
:func:`~turbotrack.benchmark.reference_run.replay_error` (the engine driven open loop by the
run's own inputs: the integration alone); issue 22's budget is 1e-4 of thrust and speeds.

    python benchmarks/fleet_run_reference.py CASE_INDEX ENGINE [METHOD [SUBSTEPS]]

e.g. ``9 383`` (the altitude sweep, test engine 383: 1.8e-2 of thrust in both before
tstep.STATUS_RETAKE, 1.4e-6 after) or ``7 19`` (the PLA transient: 1.3e-2 in closed loop, where
the control takes another branch, 3.4e-5 replayed open loop)."""

import sys

from turbotrack.benchmark.reference_run import reference_error, replay_error

if __name__ == "__main__":
    ci, eng = int(sys.argv[1]), int(sys.argv[2])
    step = {}
    if len(sys.argv) > 3 and sys.argv[3] != "default":
        step["method"] = sys.argv[3]
    if len(sys.argv) > 4:
        step["substeps"] = int(sys.argv[4])
    print(f"case {ci} engine {eng} {step or 'default step'}:")
    print(f"  closed loop at dt / 16: {reference_error(ci, eng, **step)}")
    if "substeps" not in step:
        print(f"  open-loop replay at dt / 16: {replay_error(ci, eng, **step)}")
