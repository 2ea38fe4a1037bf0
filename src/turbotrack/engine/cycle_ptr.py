"""The cycle evaluation :func:`turbotrack.engine.cycle.evaluate` compiled once, behind a C symbol.

Every compiled caller of ``evaluate`` (the Newton solver of the trims, the transient step, the
step behind :mod:`turbotrack.engine.tstep_ptr`) used to link and re-optimize its whole call
tree (the element interpreter, the maps, the gas properties) into itself: the same ~20 s of
compile time, three times over, on a cold cache. Here it is one ``numba.cfunc`` (compiled and
cached once) registered with LLVM under the name :data:`SYMBOL`; :func:`call_evaluate` is an
intrinsic that calls that symbol, so its callers compile in seconds. The machine code of the
evaluation is the one of the cfunc in every caller (an indirect call of a few ns against an
evaluation of about 5 us); no fast-math anywhere, so the arithmetic is the same as when it was
inlined (results equal to the last bit; tested against the golden data).

Arguments of the C function: the data address and length of ``x, fc, hp, prm, tab, mb, out``.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, types
from numba.core import cgutils
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic

from ..compile_workers import CYCLE_SYMBOL, stubbed
from .cycle import evaluate

SYMBOL = CYCLE_SYMBOL  # named once, in compile_workers (which a worker reads before this module)

P, N = types.uintp, types.int64
SIGNATURE = types.void(P, N, P, N, P, N, P, N, P, N, P, N, P, N)


@intrinsic
def address_as_pointer(typingctx, src):
    """An integer address as a void pointer (for numba.carray)."""
    sig = types.voidptr(src)

    def codegen(cgctx, builder, sig, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


@intrinsic
def readonly(typingctx, a):
    """The array ``a`` typed read-only (the same array, no copy). The engine's constants (``prm``,
    ``tab``, ``mb``, index lists) are read-only numpy arrays where Python passes them and
    writable ``carray`` views inside the C callbacks: numba compiles a function once per
    argument type, so every function beneath was compiled twice on a cold cache (the maps, the
    element kernels, the Newton). The callbacks and :func:`turbotrack.engine.solver.newton` make
    them read-only, so both reach the same compiled code."""
    if not isinstance(a, types.Array):
        raise TypeError(f"readonly needs an array, got {a}")
    sig = a.copy(readonly=True)(a)

    def codegen(cgctx, builder, sig, args):
        return impl_ret_borrowed(cgctx, builder, sig.return_type, args[0])

    return sig, codegen


@intrinsic
def unowned(typingctx, a):
    """The array ``a`` without its owner: the same data, shape and type, its meminfo and parent
    pointers null, as a ``numba.carray`` of its data has them; a tuple of arrays: each of them
    so. Numba counts the references of an array with an owner atomically (NRT_incref /
    NRT_decref, a ``lock`` instruction each) wherever it copies the array (a tuple unpacked, an
    argument kept, a view made); of one without, it only tests the null pointer. For arrays the
    caller keeps alive across the call (the compiled sample loop's tables:
    :func:`turbotrack.simulation.loop_kernel.run_block`)."""
    members = a.types if isinstance(a, types.BaseTuple) else None
    arrays = members if members is not None else (a,)
    if not arrays or not all(isinstance(t, types.Array) for t in arrays):
        raise TypeError(f"unowned needs an array or a tuple of arrays, got {a}")
    sig = a(a)

    def strip(cgctx, builder, ty, value):
        ary = cgctx.make_array(ty)(cgctx, builder, value=value)
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()

    def codegen(cgctx, builder, sig, args):
        if members is None:
            return strip(cgctx, builder, sig.args[0], args[0])
        tup = args[0]
        for k, ty in enumerate(members):
            item = builder.extract_value(tup, k)
            tup = builder.insert_value(tup, strip(cgctx, builder, ty, item), k)
        return tup

    return sig, codegen


def check_arrays(who: str, *arrays) -> None:
    """Typing of an intrinsic that passes arrays to a C symbol: contiguous 1-d arrays only."""
    for a in arrays:
        if not (isinstance(a, types.Array) and a.ndim == 1 and a.layout == "C"):
            raise TypeError(f"{who} needs contiguous 1-d arrays, got {a}")


def array_args(cgctx, builder, ty, val) -> list:
    """The (data address, length) of array ``val`` of type ``ty`` as C arguments (uintp, i64)."""
    ary = cgctx.make_array(ty)(cgctx, builder, val)
    n = ary.nitems
    i64 = ir.IntType(64)
    return [
        builder.ptrtoint(ary.data, cgctx.get_value_type(types.uintp)),
        n if n.type == i64 else builder.sext(n, i64),
    ]


def evaluate_cfunc(px, nx, pfc, nfc, php, nhp, pprm, nprm, ptab, ntab, pmb, nmb, pout, nout):
    x = carray(address_as_pointer(px), (nx,), np.float64)
    fc = carray(address_as_pointer(pfc), (nfc,), np.float64)
    hp = carray(address_as_pointer(php), (nhp,), np.float64)
    prm = readonly(carray(address_as_pointer(pprm), (nprm,), np.float64))
    tab = readonly(carray(address_as_pointer(ptab), (ntab,), np.int64))
    mb = readonly(carray(address_as_pointer(pmb), (nmb,), np.float64))
    out = carray(address_as_pointer(pout), (nout,), np.float64)
    evaluate(x, fc, hp, prm, tab, mb, out)


# the process-wide name the callers' machine code (cached or not) is linked against; in a compile
# worker of the step or the loop (turbotrack.compile_workers) a stub, and nothing compiled here
if stubbed(SYMBOL):
    evaluate_cfunc = None
else:
    evaluate_cfunc = cfunc(SIGNATURE, cache=True)(evaluate_cfunc)
    llvm.add_symbol(SYMBOL, evaluate_cfunc.address)


@intrinsic
def call_evaluate(typingctx, x, fc, hp, prm, tab, mb, out):
    """``evaluate(x, fc, hp, prm, tab, mb, out)`` through the C symbol (contiguous 1-d arrays)."""
    arrays = (x, fc, hp, prm, tab, mb, out)
    check_arrays("call_evaluate", *arrays)
    sig = types.void(*arrays)

    def codegen(cgctx, builder, sig, args):
        intp = cgctx.get_value_type(types.uintp)
        fnty = ir.FunctionType(ir.VoidType(), [intp, ir.IntType(64)] * 7)
        fn = cgutils.get_or_insert_function(builder.module, fnty, SYMBOL)
        cargs = []
        for ty, val in zip(sig.args, args):
            cargs += array_args(cgctx, builder, ty, val)
        builder.call(fn, cargs)
        return cgctx.get_dummy_value()

    return sig, codegen
