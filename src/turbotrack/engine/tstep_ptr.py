"""The compiled step :func:`turbotrack.engine.tstep.tstep` behind a C function pointer.

Compiled code that calls ``tstep`` directly links and re-optimizes its whole call tree (the cycle
interpreter, the maps, the gas properties) into itself: about a minute of compile time for the
compiled sample loop. Called through this C callback instead (a ``numba.cfunc``, compiled and
cached once), the caller compiles in a fraction of a second and the step runs the same machine
code. Arguments: the data addresses and sizes of ``fb``, ``mb``, ``tab``, ``ix``, then ``dt``,
``substeps``, ``tol``, ``maxit`` and the address of an int64[2] that receives the iterations and
evaluations; the return value is tstep's status.

The cfunc is registered with LLVM under the name :data:`SYMBOL`, and :func:`step` (what
:class:`turbotrack.engine.transient.TransientEngine` and the compiled sample loop call) reaches
it through that name: the step's machine code exists once, compiled once on a cold cache.
"""

from __future__ import annotations

import numba

from ..compile_workers import STEP_SYMBOL
from .c_calls import STEP_SCALARS, c_signature, call_tstep, compile_part, report, step_buffers
from .tstep import tstep


SIGNATURE = c_signature(4, STEP_SCALARS)  # int64(fb, mb, tab, ix as address and length, the
# scalars, the address of the int64[2] that receives the iterations and evaluations)


def tstep_cfunc(pfb, nfb, pmb, nmb, ptab, ntab, pix, nix, dt, substeps, tol, maxit, pinfo):
    fb, mb, tab, ix = step_buffers(pfb, nfb, pmb, nmb, ptab, ntab, pix, nix)
    st, it, nev = tstep(fb, mb, tab, ix, dt, substeps, tol, maxit)
    return report(pinfo, st, it, nev)


SYMBOL = STEP_SYMBOL  # named once, in compile_workers (which a worker reads before this module)
# compiled (or loaded from numba's cache) here; in a compile worker of the loop
# (turbotrack.compile_workers) the symbol is a stub, and nothing is compiled
tstep_cfunc = compile_part(SYMBOL, SIGNATURE, tstep_cfunc)


@numba.njit(cache=True, inline="always")
def step(fb, mb, tab, ix, dt, substeps, tol, maxit, info):
    """:func:`turbotrack.engine.tstep.tstep` through the C symbol; ``info`` (int64[2]) receives
    the iterations and evaluations. Returns the status. Inlined into its caller
    (:func:`turbotrack.engine.stepping.eng_step`): the call of the symbol is all it does."""
    st, its, nevs = call_tstep(fb, mb, tab, ix, float(dt), int(substeps), float(tol), int(maxit))
    info[0] = its
    info[1] = nevs
    return st
