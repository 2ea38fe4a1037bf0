"""One compiled copy of each shared compiled function (issue 22: the cold compile of a first
``make run``). Numba compiles a function once per argument type, and a literal argument (the
constant 0 against a run-time index, -1 against a target slot) or a read-only array against a
writable one made two to four copies of the transient solve, the Newton beneath it and the maps
on a cold cache (264 compilations of ``turbotrack paper``, 200 after). After a short run of each
kind (what ``turbotrack warmup`` compiles: a trim, P1 in both loops, the filters' design), numba's
on-disk cache index of each of these functions holds exactly one signature."""

from __future__ import annotations

import importlib

import pytest

# the solve's and the substep's entry points (tstep._solve_twice, tstep._lin_substep) are inlined
# into their C functions (engine.c_calls), one signature each by construction; what they call is
# held here
ONE_SIGNATURE = [
    ("turbotrack.engine.tstep_solve", "_solve"),
    ("turbotrack.engine.tstep_solve", "_first_evaluation"),
    ("turbotrack.engine.tstep_solve", "_ix"),
    ("turbotrack.engine.tstep", "_lin_start"),
    ("turbotrack.engine.tstep", "_settle"),
    ("turbotrack.engine.solver", "newton"),
    ("turbotrack.engine.solver", "newton_iterate"),
    ("turbotrack.engine.solver", "newton_jacobians"),
    ("turbotrack.engine.solver", "_residuals"),
    ("turbotrack.maps.interp", "compressor_read_f"),
    ("turbotrack.maps.interp", "turbine_read_f"),
    ("turbotrack.engine.components", "compressor"),
    ("turbotrack.engine.components", "turbine"),
    ("turbotrack.engine.stepping", "eng_step"),
    ("turbotrack.engine.stepping", "set_flight"),
]


def _saved_signatures(module: str, func: str) -> set:
    """The signatures in numba's on-disk cache index of ``module.func`` (its keys: signature,
    codegen, source stamp)."""
    disp = getattr(importlib.import_module(module), func)
    index = disp._cache._cache_file._load_index()
    return {key[0] for key in index}


@pytest.fixture(scope="module")
def compiled():
    from turbotrack import warmup

    warmup._compile_engine()
    warmup._compile_loop()
    warmup._compile_python_loop()
    from turbotrack import EngineModel
    from turbotrack.linear import linearize

    engine = EngineModel()
    linearize(engine, engine.trim(0.0, 0.0, n1=0.9))


@pytest.mark.parametrize("module, func", ONE_SIGNATURE)
def test_one_compiled_signature(compiled, module, func):
    sigs = _saved_signatures(module, func)
    assert len(sigs) == 1, f"{module}.{func}: {len(sigs)} compiled signatures: {sigs}"


def test_step_constants_are_not_literals():
    """The constants the step's functions pass to each other are int64 scalars, not Python ints
    (which numba types as literals, one compiled copy per value)."""
    import numpy as np

    from turbotrack.engine import solver, tstep_solve
    from turbotrack.simulation import loop_kernel

    for v in (solver.NO_TARGET, solver.JAC_BROYDEN, tstep_solve.SOLVE_START, tstep_solve.IX_FREE):
        assert isinstance(v, np.int64)
    assert isinstance(loop_kernel.REAL, np.int64)
