"""The compiled estimator step holds only the kinds a run has (issue 22: the cold compile of a
first ``make run``). ``kernels.est_step`` takes a flag per optional kind (EKF, prior, learned,
compiled law: ``layout.kind_flags``), None where the run has none of that kind; numba prunes the
branch on an argument typed none before type inference, so that kind's update is never typed
nor compiled. The paper study (KTF and CTF only) compiled all six kinds' updates before: this
alone took ``benchmarks/compile_profile.py``'s cold compile from 193 to 142 s of CPU (2 cores).

These tests run numba's own front end and branch pruning on est_step (what its compile does
first, without compiling anything) and look at which functions the pruned code still calls."""

from __future__ import annotations

import inspect

import pytest
from numba.core import compiler, ir, types
from numba.core.analysis import compute_cfg_from_blocks, dead_branch_prune

from turbotrack.estimation import kernels
from turbotrack.estimation import layout as L

# the optional kinds' updates, in kind_flags' order
UPDATES = ("_update_ekf", "_update_prior", "_update_learned", "_update_law")
FLAGS = ("ekf", "prior", "learned", "law")


def _called(flags) -> set:
    """The names of the module-level functions the live code of est_step refers to after numba's
    branch pruning on these argument types (int64 for the tables and indices: the pruning only
    reads the flags' types)."""
    params = list(inspect.signature(kernels.est_step.py_func).parameters)
    assert params[-4:] == list(FLAGS)
    func_ir = compiler.run_frontend(kernels.est_step.py_func)
    args = [types.int64] * (len(params) - 4)
    args += [types.none if f is None else types.int64 for f in flags]
    dead_branch_prune(func_ir, args)
    dead = compute_cfg_from_blocks(func_ir.blocks).dead_nodes()
    names = set()
    for label, block in func_ir.blocks.items():
        if label in dead:
            continue
        for stmt in block.body:
            if isinstance(stmt, ir.Assign) and isinstance(stmt.value, (ir.Global, ir.FreeVar)):
                names.add(stmt.value.name)
    return names


def test_a_run_of_ktf_and_ctf_compiles_no_other_update():
    flags = L.kind_flags([L.KIND_KTF, L.KIND_CTF])
    assert flags == (None, None, None, None)
    called = _called(flags)
    assert {"_update_ktf", "_update_ctf", "guard"} <= called
    assert not called & set(UPDATES), called & set(UPDATES)


@pytest.mark.parametrize("kind, update", list(zip(L.OPTIONAL_KINDS, UPDATES)))
def test_each_optional_kind_compiles_its_own_update_only(kind, update):
    flags = L.kind_flags([L.KIND_KTF, kind])
    called = _called(flags)
    assert {"_update_ktf", "_update_ctf", update} <= called
    assert not called & (set(UPDATES) - {update})


def test_every_kind_together():
    assert set(UPDATES) <= _called(L.kind_flags(L.OPTIONAL_KINDS))


def test_p1_runs_the_loop_compiled_without_the_optional_kinds():
    """P1 (KTF and CTF) calls the sample loop with every optional kind's flag None: its
    compiled copy (the dispatcher's signatures after the run, compiled or loaded from the
    cache) has no EKF, prior, learned or law update."""
    from turbotrack.simulation import load_scenario, loop_kernel, run_scenario

    run_scenario(load_scenario("P1").with_changes(duration_s=0.2), loop="compiled")
    last = [sig[-1] for sig in loop_kernel.run_block.signatures]
    assert types.UniTuple(types.none, 4) in last, last


def test_a_run_takes_the_smallest_compiled_copy_that_has_its_kinds(monkeypatch):
    """A run of fewer optional kinds than a compiled copy has takes that copy (nothing to
    compile); a run of a kind no copy has compiles its own kinds only."""
    from turbotrack.simulation import loop_kinds

    E, P, LR, LW = L.KIND_EKF, L.KIND_PRIOR, L.KIND_LEARNED, L.KIND_LAW
    copies = {frozenset(), frozenset({E, P, LR}), frozenset({E, P})}
    monkeypatch.setattr(loop_kinds, "compiled_kind_sets", lambda: copies)
    monkeypatch.setattr(loop_kinds, "_CHOSEN", {})
    assert loop_kinds.loop_flags([L.KIND_KTF, L.KIND_CTF]) == (None, None, None, None)
    assert loop_kinds.loop_flags([L.KIND_KTF, E]) == (1, 1, None, None)
    assert loop_kinds.loop_flags([LR]) == (1, 1, 1, None)
    assert loop_kinds.loop_flags([E, LW]) == (1, None, None, 1)


def test_the_compiled_copies_are_read_from_the_dispatcher():
    """After P1 the all-None copy is among the compiled ones (run_block's own signatures and
    its on-disk index)."""
    from turbotrack.simulation import load_scenario, loop_kinds, run_scenario

    run_scenario(load_scenario("P1").with_changes(duration_s=0.2), loop="compiled")
    assert frozenset() in loop_kinds.compiled_kind_sets()


def test_a_copy_to_compile_is_announced(monkeypatch):
    """A kind set no compiled copy holds is announced before it compiles (one line, the
    turbotrack logger); one a copy holds is not."""
    import logging

    from turbotrack.simulation import loop_kinds

    monkeypatch.setattr(loop_kinds, "compiled_kind_sets", lambda: {frozenset({L.KIND_EKF})})
    monkeypatch.setattr(loop_kinds, "_CHOSEN", {})
    said = []

    class _Said(logging.Handler):
        def emit(self, record):
            said.append(record.getMessage())

    lg = logging.getLogger("turbotrack")
    handler, level = _Said(logging.INFO), lg.level
    lg.addHandler(handler)
    lg.setLevel(logging.INFO)
    try:
        loop_kinds.loop_flags([L.KIND_KTF, L.KIND_EKF])
        assert not said
        loop_kinds.loop_flags([L.KIND_PRIOR])
    finally:
        lg.removeHandler(handler)
        lg.setLevel(level)
    assert len(said) == 1, said
    assert "prior EKF" in said[0] and f"about {loop_kinds.COPY_ABOUT_S} s" in said[0], said
