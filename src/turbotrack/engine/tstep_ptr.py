"""The compiled step :func:`turbotrack.engine.tstep.tstep` behind a C function pointer.

Compiled code that calls ``tstep`` directly links and re-optimizes its whole call tree (the cycle
interpreter, the maps, the gas properties) into itself: about a minute of compile time for the
compiled sample loop. Called through this C callback instead (a ``numba.cfunc``, compiled and
cached once), the caller compiles in a fraction of a second and the step runs the same machine
code. Arguments: the data addresses and sizes of ``fb``, ``mb``, ``tab``, ``ix``, then ``dt``,
``substeps``, ``tol``, ``maxit`` and the address of an int64[2] that receives the iterations and
evaluations; the return value is tstep's status.
"""

from __future__ import annotations

import numpy as np
from numba import carray, cfunc, types
from numba.core import cgutils
from numba.extending import intrinsic

from .tstep import tstep


@intrinsic
def address_as_pointer(typingctx, src):
    """An integer address as a void pointer (for numba.carray)."""
    sig = types.voidptr(src)

    def codegen(cgctx, builder, sig, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)

    return sig, codegen


P, N, F = types.uintp, types.int64, types.float64
SIGNATURE = types.int64(P, N, P, N, P, N, P, N, F, N, F, N, P)


@cfunc(SIGNATURE, cache=True)
def tstep_cfunc(pfb, nfb, pmb, nmb, ptab, ntab, pix, nix, dt, substeps, tol, maxit, pinfo):
    fb = carray(address_as_pointer(pfb), (nfb,), np.float64)
    mb = carray(address_as_pointer(pmb), (nmb,), np.float64)
    tab = carray(address_as_pointer(ptab), (ntab,), np.int64)
    ix = carray(address_as_pointer(pix), (nix,), np.int64)
    info = carray(address_as_pointer(pinfo), (2,), np.int64)
    st, it, nev = tstep(fb, mb, tab, ix, dt, substeps, tol, maxit)
    info[0] = it
    info[1] = nev
    return st
