"""Calls of the transient step's large parts through C symbols (issue 22, the cold compile).

Numba compiles every function into a library of its own and links a callee's library into each
caller's, where LLVM optimizes it again: each level of a call tree re-optimizes everything
beneath it. The step's large parts are therefore compiled once as ``numba.cfunc`` s, registered
under the symbol names of :mod:`turbotrack.compile_workers`, and called through those names (as
the cycle, :mod:`turbotrack.engine.cycle_ptr`): measured in the step's compile worker, cold,
60 s of compile with the solve and the linearly implicit substep linked into their callers, 45 s
with the solve behind :data:`~turbotrack.compile_workers.SOLVE_SYMBOL`, 37 s with the substep
behind :data:`~turbotrack.compile_workers.LIN_SUBSTEP_SYMBOL` too (each part inlined into its C
function; the steps of that descent in :mod:`turbotrack.engine.tstep`). The machine code that runs is
the same (no fast-math: the same arithmetic); a call passes each array as its data address and
length, the scalars as they are, and an int64[2] on the caller's stack that receives the
iterations and evaluations; it returns the status.

The C functions themselves are defined in :mod:`turbotrack.engine.tstep` (and the step's own in
:mod:`turbotrack.engine.tstep_ptr`), after the functions they wrap, with :func:`step_buffers`,
:func:`report` and :func:`compile_part`; the intrinsics here only name them.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numba
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, types
from numba.core import cgutils
from numba.extending import intrinsic

from ..compile_workers import LIN_SUBSTEP_SYMBOL, SOLVE_SYMBOL, STEP_SYMBOL, stubbed
from .cycle_ptr import address_as_pointer, array_args, check_arrays, readonly

_P, _N, _F = types.uintp, types.int64, types.float64


def c_signature(n_arrays: int, scalars) -> types.Signature:
    """The C signature of a part: ``n_arrays`` (address, length) pairs, ``scalars`` (numba
    types: float64 or int64), the address of the int64[2] that receives the iterations and
    evaluations; int64 status."""
    return types.int64(*([_P, _N] * n_arrays), *scalars, _P)


def _codegen(symbol: str, n_arrays: int, scalars):
    irs = [ir.DoubleType() if s == _F else ir.IntType(64) for s in scalars]

    def codegen(cgctx, builder, sig, args):
        intp = cgctx.get_value_type(types.uintp)
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(i64, [intp, i64] * n_arrays + irs + [intp])
        fn = cgutils.get_or_insert_function(builder.module, fnty, symbol)
        info = cgutils.alloca_once(builder, i64, size=2)  # in the entry block
        cargs = []
        for k in range(n_arrays):
            cargs += array_args(cgctx, builder, sig.args[k], args[k])
        cargs += [*args[n_arrays:], builder.ptrtoint(info, intp)]
        st = builder.call(fn, cargs)
        its = builder.load(info)
        nevs = builder.load(builder.gep(info, [ir.Constant(i64, 1)]))
        return cgctx.make_tuple(builder, sig.return_type, [st, its, nevs])

    return codegen


_STATUS = types.UniTuple(types.int64, 3)  # (status, iterations, evaluations)
SOLVE_SCALARS = (_F, _N, _N)  # tol, maxit, kind
LIN_SUBSTEP_SCALARS = (_F, _F, _N, _F, _N)  # h, tol, maxit, loose, retake
STEP_SCALARS = (_F, _N, _F, _N)  # dt, substeps, tol, maxit


@intrinsic
def call_solve_twice(typingctx, Nt, fb, mb, tab, ix, tol, maxit, kind):
    """``tstep._solve_twice(Nt, fb, prm_view(mb), tab, mb, ix, tol, maxit, kind)`` through
    :data:`~turbotrack.compile_workers.SOLVE_SYMBOL` (tol float64, maxit and kind int64)."""
    check_arrays("the solve", Nt, fb, mb, tab, ix)
    sig = _STATUS(Nt, fb, mb, tab, ix, *SOLVE_SCALARS)
    return sig, _codegen(SOLVE_SYMBOL, 5, SOLVE_SCALARS)


@intrinsic
def call_lin_substep(typingctx, fb, mb, tab, ix, h, tol, maxit, loose, retake):
    """``tstep._lin_substep(fb, prm_view(mb), tab, mb, ix, h, tol, maxit, loose, retake)``
    through :data:`~turbotrack.compile_workers.LIN_SUBSTEP_SYMBOL` (retake int64 0/1)."""
    check_arrays("the linearly implicit substep", fb, mb, tab, ix)
    sig = _STATUS(fb, mb, tab, ix, *LIN_SUBSTEP_SCALARS)
    return sig, _codegen(LIN_SUBSTEP_SYMBOL, 4, LIN_SUBSTEP_SCALARS)


@intrinsic
def call_tstep(typingctx, fb, mb, tab, ix, dt, substeps, tol, maxit):
    """``tstep.tstep(fb, mb, tab, ix, dt, substeps, tol, maxit)`` through
    :data:`~turbotrack.compile_workers.STEP_SYMBOL` (:mod:`turbotrack.engine.tstep_ptr`)."""
    check_arrays("the step", fb, mb, tab, ix)
    sig = _STATUS(fb, mb, tab, ix, *STEP_SCALARS)
    return sig, _codegen(STEP_SYMBOL, 4, STEP_SCALARS)


# ---------------------------------------------------------------------- in the C functions
_inl = numba.njit(cache=True, inline="always")


@_inl
def step_buffers(pfb, nfb, pmb, nmb, ptab, ntab, pix, nix):
    """The step's buffers from their C arguments: ``fb`` (writable), ``mb``, ``tab`` and ``ix``
    (read-only, the types of the step's callers: :func:`~turbotrack.engine.cycle_ptr.readonly`)."""
    fb = carray(address_as_pointer(pfb), (nfb,), np.float64)
    mb = readonly(carray(address_as_pointer(pmb), (nmb,), np.float64))
    tab = readonly(carray(address_as_pointer(ptab), (ntab,), np.int64))
    ix = readonly(carray(address_as_pointer(pix), (nix,), np.int64))
    return fb, mb, tab, ix


@_inl
def report(pinfo, st, its, nevs):
    """Write the iterations and evaluations to the caller's int64[2] at ``pinfo``; the status."""
    info = carray(address_as_pointer(pinfo), (2,), np.int64)
    info[0] = its
    info[1] = nevs
    return st


def compile_part(symbol: str, signature, pyfunc):
    """``pyfunc`` compiled (or loaded from numba's cache) as a C function of ``signature`` and
    registered with LLVM under ``symbol``; None in a compile worker where ``symbol`` is another
    unit's (a stub there: :func:`turbotrack.compile_workers.stubbed`)."""
    if stubbed(symbol):
        return None
    compiled = cfunc(signature, cache=True)(pyfunc)
    llvm.add_symbol(symbol, compiled.address)
    return compiled
