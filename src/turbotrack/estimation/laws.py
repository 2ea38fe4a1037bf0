"""Compiled tracking laws: how a user's estimator joins the compiled loop.

A *law* is the part of a tracker that a plug-in writes: given its own parameters and state
(flat float arrays of the layouts it declares), the normalized tracking errors ``e`` of its
sensors this sample (0 for a sensor declared failed or held out) and the sample time ``dt``
[s], it updates the tuner estimates ``tuners`` in place::

    def law(prm, st, e, tuners, dt):
        for j in range(tuners.size):
            ...

Everything around it is the packaged code: the onboard model advanced with the health of the
current tuners (its thrust the estimate), the tracking errors, the sensor screening, the
divergence guard (:mod:`turbotrack.estimation.kernels`). :func:`compile_law` compiles the
function once (numba, ``nopython``) behind a C function pointer of one fixed signature, so the
compiled sample loop calls any law without being compiled again for it
(:func:`call_law`); the Python driver loop calls the same machine code through the same
kernel. A plug-in uses it through :class:`turbotrack.estimation.base.CompiledLawFilter`.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import carray, cfunc, types
from numba.core import cgutils
from numba.extending import intrinsic

from ..engine.cycle_ptr import address_as_pointer, array_args, check_arrays

P, N, F = types.uintp, types.int64, types.float64
#: law(prm, nprm, st, nst, e, m, tuners, p, dt) as C sees it
SIGNATURE = types.void(P, N, P, N, P, N, P, N, F)


def compile_law(fn):
    """The C function (a numba cfunc) calling ``fn(prm, st, e, tuners, dt)`` (see the module);
    its ``address`` is what the kernels call."""
    jfn = numba.njit(fn)

    @cfunc(SIGNATURE)
    def law_cfunc(pprm, nprm, pst, nst, pe, m, ptun, p, dt):
        prm = carray(address_as_pointer(pprm), (nprm,), np.float64)
        st = carray(address_as_pointer(pst), (nst,), np.float64)
        e = carray(address_as_pointer(pe), (m,), np.float64)
        tun = carray(address_as_pointer(ptun), (p,), np.float64)
        jfn(prm, st, e, tun, dt)

    return law_cfunc


@intrinsic
def _call(typingctx, addr, prm, st, e, tun, dt):
    check_arrays("call_law", prm, st, e, tun)
    sig = types.void(types.int64, prm, st, e, tun, types.float64)

    def codegen(cgctx, builder, sig, args):
        intp = cgctx.get_value_type(types.uintp)
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [intp, i64] * 4 + [ir.DoubleType()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        cargs = []
        for k in range(1, 5):
            cargs += array_args(cgctx, builder, sig.args[k], args[k])
        builder.call(fn, [*cargs, args[5]])
        return cgutils.get_null_value(cgctx.get_value_type(types.none))

    return sig, codegen


@numba.njit(cache=True)
def call_law(addr, prm, st, e, tun, dt):
    """Call the law whose C function is at ``addr`` (:func:`compile_law`)."""
    _call(addr, prm, st, e, tun, float(dt))


__all__ = ["compile_law", "call_law", "SIGNATURE"]
