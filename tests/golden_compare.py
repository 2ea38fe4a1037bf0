"""Comparing a run with the golden data of release 0.1 (tests/data/golden, make_golden.py).

The same code gives the same numbers to the last bit only on the same platform: numpy and
OpenBLAS choose their kernels by the CPU's vector extensions, and a last-bit difference in a
filter's gain or a matrix product can flip whether a Newton solve of an onboard model stops
after k or k + 1 iterations (tolerance 1e-8 on the normalised residuals), which moves that
solve's solution by up to about the tolerance. The CTF's integral action then carries such
differences into its tuners along their weakly observable directions.

Measured between the two platforms of this project's machines (release 0.1 on an AMD EPYC with
AVX2 against the same release on the machine of the earlier golden data, P1/P2/P5): the real
engine and the control equal to the last bit; estimated thrust within 3.7e-8 relative; the
KTF's tuners within 1e-12 of their range, the CTF's within 4.9e-5 of their range (its
innovations 1.2e-7).

So: on the golden data's platform, every compared column to ``SAME_PLATFORM`` (the issue's
1e-9; measured: equal); on another, the real engine and control to ``SAME_PLATFORM`` as well,
estimated thrust and sensors to ``THRUST_XPLATFORM`` (ten times the Newton tolerance) and the
filters' tuners and innovations to ``STATE_XPLATFORM`` of each column's largest magnitude (ten
times the largest measured spread). A change of the model or a filter moves these by 1e-4
relative or more.

Release 0.3 judges the transient step by its error against a reference solution
(turbotrack.engine.step_accuracy: max |Fn error| and |N error| <= BUDGET = 1e-4 relative, steady
states on the trim to 1e-7, open loop and closed loop), not by identity with an implementation,
and its default step is the linearly implicit one (``lintrap``). So there are two sets of golden
data:

* release 0.1's (``GOLDEN``, ``GOLDEN_COMMIT``): the design point (no integrator in it: every
  value to 1e-8) and the runs of Heun's step, the reference integrator, kept by name
  (``method="heun"``). Up to the gas-property first guesses of release 0.3 (the sonic
  temperature's exact-slope Newton, the turbomachines' exit temperatures from the constant-cp
  guess: an inversion converged to its tolerance from another guess ends elsewhere inside that
  tolerance) a Heun run equalled them (measured equal); with them it differs by about 1e-8 of
  thrust (P2 1.7e-8), and that is identity with an old implementation, not accuracy: a Heun run
  is now compared with 0.1's by :func:`compare_heun_01`, the budget-derived bounds below;
* release 0.3's (``GOLDEN_03``, ``GOLDEN_03_COMMIT``): the runs of the default step, written by
  make_golden.py from the Python loop. On their platform every column to ``SAME_PLATFORM``
  (the same code gives the same bits; measured equal, compiled loop included). Elsewhere only
  what the budget bounds is compared, by :func:`compare_budget`: the real engine's thrust and
  shaft speeds to ``ENGINE_BUDGET`` = 2 x BUDGET and the filters' estimated thrust to
  ``THRUST_BUDGET`` = 2 x BUDGET + 2e-5.

The derivation: two integrations a and b, each within BUDGET of the same reference solution r
(relative, at every step instant), differ by |a - b| <= |a - r| + |r - b| <= 2 x BUDGET: a
platform's last-bit differences, which can flip the step's decisions (iterate where one
evaluation leaves a residual above LOOSE, evaluate again where the corrector moved the speeds
by more than SETTLE), and any other step inside the budget (Heun against lintrap), pass; a
change of the model beyond the budget does not. An estimated thrust is the onboard model's
thrust, which follows the engine's through the sensors: its difference is the engine's (2 x
BUDGET) plus the change of the estimation error, which the issue limits to 0.002 percentage
points (2e-5 of thrust). Measured between Heun and lintrap (the widest pair: two different
integrators): P1 Fn 2.3e-7, N 2.2e-7, estimated thrust 4.5e-7; P5 (speed control, PLA chops,
Mach and altitude sweeps) Fn 1.22e-4, N 2.9e-5, estimated thrust 1.25e-4 (each against the
reference, the real engine at dt / 16: Heun 7.0e-5 / 1.8e-5 / 3.4e-5, lintrap 5.4e-5 / 2.1e-5
/ 1.0e-4). The other columns (sensors, control, tuners: the budget does not bound them; the
tuners move along weakly observable directions, 0.12 of their range between the two
integrators in P5, 0.14 between Heun and the reference) are held by the same-platform check
only.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).parent / "data" / "golden"
GOLDEN_COMMIT = "994afb6a0ddf7881cbf2c24c215bc4294455bf18"  # release 0.1
GOLDEN_03 = GOLDEN / "0.3"  # release 0.3: the default step (lintrap)
# rewritten at 6480cba (the cycle's first guesses without pow: Sutherland's t ** 1.5 as t sqrt(t),
# the static temperatures' ** 0.25 as two square roots, the constant-gamma Mach guess's powers as
# exp(log); inversions converged to their tolerances from other starts): against the data of
# 30cb6e4 P1 thrust 2.5e-8, N1 1.4e-10, estimated thrust 2.9e-10 (KTF) / 7.4e-10 (CTF); P2 thrust
# 8e-11, estimated 1.5e-9 / 6.8e-12; P5 thrust 1.1e-6, N1 4.9e-7, N2 8.7e-8, estimated 7.7e-7 /
# 8.5e-7; the bounds 2e-4 and 2.2e-4; the tuners 1.6e-5 (KTF) / 6.5e-4 (CTF) of their largest
# magnitude. Before:
# rewritten at 30cb6e4 (tstep.JUMP_TOL 1e-4 again: input jumps solved only to it, with stop 35's
# fixes inside the budget on benchmark runs against their reference): against the data of
# 12fb940 P1 and P2 equal; P5 thrust 3.6e-6, N1 1.4e-6, N2 6.1e-7, estimated thrust 6.2e-6 (KTF)
# / 4.4e-6 (CTF); the bounds 2e-4 and 2.2e-4; the tuners 6.5e-5 (KTF) / 2.8e-3 (CTF) of their
# largest magnitude. Before:
# rewritten at 12fb940 (tstep.JUMP_TOL 0: input jumps solved to tol again, rejected at 1e-4 on
# benchmark runs against their reference): against the data of 6e328b9 P1 and P2 equal; P5
# thrust 3.6e-6, N1 1.4e-6, N2 6.1e-7, estimated thrust 6.2e-6 (KTF) / 4.4e-6 (CTF); the bounds
# 2e-4 and 2.2e-4; the tuners 2.8e-3 of their largest magnitude. Before:
# rewritten at 6e328b9 (the mixer's static-temperature Newtons stopped on the error predicted from
# quadratic convergence, 1e-12 of Ts as before; the turbomachines' isentropic first guesses at the
# inlet's cp: inversions converged to their tolerances from other starts): against the data of
# 7ca5cff P1 thrust 4.6e-11, N1 6.9e-13, estimated thrust 2.0e-10 (KTF) / 1.4e-11 (CTF); P2
# thrust 3.5e-11, N1 4.5e-13, estimated 1.5e-9 / 8.5e-12; P5 thrust 1.1e-6, N1 4.4e-7, N2
# 8.3e-8, estimated 1.0e-6 / 9.3e-7; the bounds 2e-4 and 2.2e-4; the tuners 7.7e-7 / 5.4e-6 /
# 6.9e-4 of their largest magnitude. Before:
# rewritten at 7ca5cff (an input jump solved at the current speeds only to tstep.JUMP_TOL, and the
# prediction error's trend in lintrap's prediction): against the data of d657305 P1 thrust 2.0e-7,
# N1 4.4e-9, estimated thrust 1.0e-8 (KTF) / 3.7e-8 (CTF); P2 thrust 3.6e-7, N1 1.1e-8, estimated
# 3.1e-8 / 3.0e-8; P5 thrust 3.6e-6, N1 1.4e-6, N2 6.1e-7, estimated 6.2e-6 / 4.0e-6; the bounds
# 2e-4 and 2.2e-4; the tuners 1.2e-4 / 1.4e-4 / 2.8e-3 of their largest magnitude. Before:
# rewritten at d657305 (a change of health alone of at most tstep.HEALTH_LIN moved by the kept
# health Jacobian dR/dh, not evaluated): against the data of 602c226 the real engine equal (P1,
# P2, P5), estimated thrust P1 / P2 / P5 1.7e-7 / 2.8e-7 / 2.8e-6 (KTF) and 2.7e-7 / 3.7e-7 /
# 3.6e-6 (CTF), the bound 2.2e-4; the tuners 1.4e-4 / 1.4e-4 / 5.2e-4 of their largest magnitude.
# Before: at 602c226 (a change of health alone evaluated, not solved: tstep.HEALTH_SOFT; the
# filters' products without BLAS) against 878c878 P1 / P2 thrust 1.7e-7 / 3.6e-7, estimated thrust
# 2.2e-7 / 3.2e-7, P5 thrust equal and estimated thrust 1.3e-5
GOLDEN_03_COMMIT = "6480cba180471fe47fce07718b766361a4ce946e"
BUDGET = 1e-4  # turbotrack.engine.step_accuracy.BUDGET["fn"] and ["n"]
ENGINE_BUDGET = 2 * BUDGET
THRUST_BUDGET = 2 * BUDGET + 2e-5
BUDGET_COLUMNS = ("Fn", "N1", "N2")
SAME_PLATFORM = 1e-9
THRUST_XPLATFORM = 1e-7
STATE_XPLATFORM = 5e-4
FILTERS = ("KTF", "CTF")


def _maker():
    spec = importlib.util.spec_from_file_location("make_golden", GOLDEN / "make_golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def same_platform(recorded) -> bool:
    """Whether the golden data were computed on this platform (``recorded``: the fingerprint
    dict, or its JSON as stored in a Parquet file's attrs)."""
    if isinstance(recorded, str):
        recorded = json.loads(recorded)
    return recorded == json.loads(json.dumps(_maker().platform_fingerprint()))


def _kind(column: str) -> str:
    for f in FILTERS:
        if column == f"Fn_{f}" or column.startswith(f"{f}_y_"):
            return "thrust"
        if column.startswith(f"{f}_"):
            return "state"
    return "engine"


def compare(new, old, renamed=None) -> tuple[bool, list]:
    """Compare the numeric columns of ``old`` (golden DataFrame) with ``new`` (anything indexable
    by column name); returns (same platform, failures as (column, measure, bound))."""
    renamed = renamed or {}
    same = same_platform(old.attrs["platform"])
    bad = []
    for c in old.columns:
        if old[c].dtype.kind not in "fiu":
            continue
        x = np.asarray(new[renamed.get(c, c)], dtype=float)
        y = old[c].to_numpy(float)
        fin = np.isfinite(y)
        if not np.array_equal(np.isfinite(x), fin):
            bad.append((c, "finite where the golden is not (or back)", None))
            continue
        if not fin.any():
            continue
        d = np.abs(x[fin] - y[fin])
        rel = d / np.maximum(np.abs(y[fin]), 1e-300)
        kind = "engine" if same else _kind(c)
        if kind == "state":
            measure, bound = d.max() / max(np.abs(y[fin]).max(), 1e-300), STATE_XPLATFORM
        else:
            measure = rel.max()
            bound = THRUST_XPLATFORM if kind == "thrust" else SAME_PLATFORM
        if measure > bound:
            bad.append((c, float(measure), bound))
    return same, bad


def _finite_pair(new, old, c, bad):
    """Column ``c`` of ``new`` and of the golden ``old`` as floats, and where the golden is
    finite; (.., None) with a failure in ``bad`` if ``new`` is finite elsewhere."""
    x = np.asarray(new[c], dtype=float)
    y = old[c].to_numpy(float)
    fin = np.isfinite(y)
    if not np.array_equal(np.isfinite(x), fin):
        bad.append((c, "finite where the golden is not (or back)", None))
        return x, y, None
    return x, y, fin


def compare_budget(new, old) -> list:
    """The budget-derived comparison (see the module's docstring) of ``new`` with ``old``: the
    real engine's Fn, N1, N2 to ``ENGINE_BUDGET``, every estimated thrust (``Fn_<filter>``) to
    ``THRUST_BUDGET``, relative, element by element; returns the failures as (column, measure,
    bound)."""
    bad = []
    for c in old.columns:
        if c in BUDGET_COLUMNS:
            bound = ENGINE_BUDGET
        elif c.startswith("Fn_") and _kind(c) == "thrust":
            bound = THRUST_BUDGET
        else:
            continue
        x, y, fin = _finite_pair(new, old, c, bad)
        if fin is not None and fin.any():
            measure = float((np.abs(x[fin] - y[fin]) / np.abs(y[fin])).max())
            if measure > bound:
                bad.append((c, measure, bound))
    return bad


def compare_heun_01(new, old, renamed=None) -> list:
    """A Heun run ``new`` against release 0.1's golden ``old`` (Heun's too): :func:`compare_budget`
    (the real engine's Fn, N1, N2 to ``ENGINE_BUDGET``, estimated thrust to ``THRUST_BUDGET``)
    with 0.1's column names mapped by ``renamed`` (old -> new); returns the failures."""
    renamed = renamed or {}
    cols = [c for c in old.columns if c in BUDGET_COLUMNS or c.startswith("Fn_")]
    return compare_budget({c: new[renamed.get(c, c)] for c in cols}, old[cols])


def compare_03(new, old) -> tuple[bool, list]:
    """``new`` against release 0.3's golden ``old``: every numeric column to ``SAME_PLATFORM``
    (difference over the column's largest magnitude) on the golden data's platform,
    :func:`compare_budget` elsewhere; returns (same platform, failures)."""
    same = same_platform(old.attrs["platform"])
    if not same:
        return same, compare_budget(new, old)
    bad = []
    for c in old.columns:
        if old[c].dtype.kind not in "fiu":
            continue
        x, y, fin = _finite_pair(new, old, c, bad)
        if fin is not None and fin.any():
            scale = max(float(np.abs(y[fin]).max()), 1e-300)
            measure = float(np.abs(x[fin] - y[fin]).max()) / scale
            if measure > SAME_PLATFORM:
                bad.append((c, measure, SAME_PLATFORM))
    return same, bad
