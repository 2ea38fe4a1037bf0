"""The numba signature of :func:`loop_kernel.run_block` for a run of the compiled loop, built from
the packing of :class:`turbotrack.simulation.compiled.CompiledRun` without running anything: a
compile worker (:mod:`turbotrack.compile_workers`) compiles the loop with it in a process where
the engine cannot run (its cycle and step are stubs there), and the parent loads that copy from
numba's cache when its first run calls run_block with the same types. ``tests/
test_compile_workers.py`` holds it equal to the signature a real run (P1, KTF and CTF) compiles:
a change of the packing that changes a type fails there, not silently in a worker that would
compile a copy no run uses.

Every array the loop takes is C-contiguous, writable and aligned (numba's defaults for
``types.Array``): the packing makes or concatenates each of them (``np.zeros``, ``np.full``,
``np.concatenate``, ``np.array``), and the objects' own arrays (sensors, control, actuators,
estimators' slices) are their fresh allocations or contiguous 1-d slices of one.
"""

from __future__ import annotations

from numba import typeof, types

from ..estimation import layout as L

F1 = types.Array(types.float64, 1, "C")
F2 = types.Array(types.float64, 2, "C")
I1 = types.Array(types.int64, 1, "C")
I2 = types.Array(types.int64, 2, "C")


def _tuple(*items):
    """A numba tuple type as ``typeof`` gives it for a tuple of values of these types (a
    UniTuple where they are all the same)."""
    return types.Tuple(items)  # numba's Tuple is a UniTuple when the items are one type


#: the arguments of run_block after (k0, k1, n, dt), named as in CompiledRun._block
PACKED = {
    "TIME": _tuple(F2, I2, F2, F2, F2),  # TT, KT, HP, FCT, NZ
    "SEN": _tuple(F2, F2, F2, I1),  # the sensor set's params, state, fault_table, fault_rows
    "CTL": _tuple(F1, F1, F1),  # the control's params, state, inputs
    "ACTR": _tuple(F1, F1),  # the actuators' params, state
    "RI": I1,
    "ACTM": I1,
    # engine.transient.engine_tables: its, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL
    "G": _tuple(I1, I2, F2, F1, F1, I1, I1, I1, F1),
    "S": _tuple(I2, I1, F1, F1),  # EI, ESN, EP, ES
    "OUT": _tuple(F2, I1, F2, F1, F2, F1, F1),  # TABLE, ACT, EVENTS, NEV, RD, RS, HPC
    "ROWL": _tuple(I1, I2, I1),  # RowLayout's blocks, estimators, truth
    "W": _tuple(F1, F1, F1, F1, F1, F1),  # meas, y, ym, u, cmd, info
}


def run_block_signature(kinds=()) -> tuple:
    """run_block's argument types for a compiled run whose estimators' optional kinds are
    ``kinds`` (the kind flags, :func:`turbotrack.estimation.layout.kind_flags`; none for the
    KTF and the CTF of P1, what ``turbotrack warmup`` and a first ``turbotrack paper`` run)."""
    head = (types.int64, types.int64, types.int64, types.float64)
    return head + tuple(PACKED.values()) + (typeof(L.kind_flags(kinds)),)
