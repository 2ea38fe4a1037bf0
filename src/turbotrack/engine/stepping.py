"""The engines of compiled loops: one engine's step (the transient step, heat soak, surge check)
on a table of engines, the code :meth:`TransientEngine.advance
<turbotrack.engine.transient.TransientEngine.advance>` and the compiled sample loop both run.

An engine is a slice of the concatenated buffers ``FB``, ``MB``, ``TAB``, ``IX``, stepped in
place by :func:`turbotrack.engine.tstep_ptr.step` (the step's one compiled copy, behind its C
symbol); ``G = (its, EN, EF, FB, MB, TAB, IX, ETAB, ESTALL)`` bundles them (the int64[2] of a
step's iterations and evaluations, the engine table (layout :data:`EN`), the engines' floats
(:data:`EF`), the buffers, the heat-soak and surge tables).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import carray

from ..layouts import declare
from .cycle_ptr import address_as_pointer
from .tstep import H_NACT, H_NF, H_NHP, H_NOUT, H_NP, H_NSH, H_NX, offsets, retake
from .tstep_ptr import step
from .layout import FC_BLEED, FC_OFFTAKE, N_FC

_jit = numba.njit(cache=True)
# one-line views, inlined (not one copy per literal; a view returned by a separately compiled
# function is reference-counted across the call: _fb, _fb_of, _out_of, _out too)
_inl = numba.njit(cache=True, inline="always")

__all__ = [
    "H_NACT",
    "H_NHP",
    "FBO",
    "FB_FLAGS",
    "EN",
    "EF",
    "INFO",
    "eng_step",
    "eng_step_at",
    "step_at_entry",
    "table_addresses",
    "set_flight",
]

#: the fields of :func:`turbotrack.engine.tstep.offsets`' tuple: where each array of the
#: transient buffer starts (``offsets(...)[FBO.N]`` the shaft speeds)
FBO = declare(
    "FBO",
    "N x u fc hp out J G xscale xlo xhi pscale fcc hpc save_N save_x save_out flags corr scr "
    "k1 k2 n0 nt end",
)
#: the buffer's flags (at ``FBO.flags``): Jacobian valid, parameter Jacobian valid, x/out a
#: converged solution
FB_FLAGS = declare("FB_FLAGS", "jacobian params converged")
#: a table of engines stepped by compiled code (one row each): offsets and sizes of the
#: engine's slices of the concatenated FB, MB, TAB, IX; substeps and iteration limit; soak: the
#: offset into ETAB of (so, tg, tau) triples; surge: the offset into ETAB of R-line out slots
#: (the stall lines in ESTALL at the same offset); fn: the out slot of Fn
EN = declare("EN", "fb nfb mb nmb tab ntab ix nix substeps maxit soak nsoak surge nsurge fn spare")
#: the engines' floats: step, tolerance, time, flight key (alt, mach, dT)
EF = declare("EF", "dt tol t alt mach dT")
#: an error's details (which ones: see the callers' return codes) and the last step's solver
#: counts, as compiled loops report them (eng_step: the surging compressor in ``extra``)
INFO = declare("INFO", "who detail extra status spare iterations evaluations spare2")
#: a row of a flight-condition table: the key (alt [m], mach, dT [K]) and the 6-value fc vector
FC_ROW = declare("FC_ROW", "alt mach dT fc:8")  # fc: the N_FC values (engine.layout)
#: a heat-soaked element in ETAB: the x slot of its metal temperature, the out slots of its gas
#: temperature and of its time constant
SOAK = declare("SOAK", "x_slot gas_slot tau_slot")
#: what tstep_ptr.step reports in its int64 array: iterations, evaluations
ITS = declare("ITS", "iterations evaluations")
SURGE = 6  # eng_step's status for a compressor beyond its surge line


@_inl
def _fb(FB, ENT, e):
    return FB[ENT[e, EN.fb] : ENT[e, EN.fb] + ENT[e, EN.nfb]]


@_jit
def _offs0(fb):
    """tstep.offsets of the buffer fb (read from its head; fields FBO). Compiled once, not
    inlined: numba copied offsets' 29 sums into every caller at 44 places (the estimators'
    step alone 14), typed and lowered each copy; LLVM still inlines the compiled one where it
    pays (a tuple of integers, no view to count references of)."""
    return offsets(
        int(fb[H_NX]),
        int(fb[H_NF]),
        int(fb[H_NP]),
        int(fb[H_NOUT]),
        int(fb[H_NHP]),
        int(fb[H_NSH]),
        int(fb[H_NACT]),
    )


@_inl
def _fb_of(G, e):
    """Engine e's buffer in the table G."""
    _, ENT, _, FB, _, _, _, _, _ = G
    return _fb(FB, ENT, e)


@_inl
def _out_of(G, e):
    """Engine e's outputs in the table G."""
    _, ENT, _, FB, _, _, _, _, _ = G
    return _out(FB, ENT, e)


@_inl
def _out(FB, ENT, e):
    fb = _fb(FB, ENT, e)
    o = _offs0(fb)[FBO.out]
    return fb[o : o + int(fb[H_NOUT])]


@_jit
def eng_step(G, e, info):
    """TransientEngine.advance of engine e (the step; heat soak; the surge
    check): 0 or an error status (tstep's, or 6 for a surge, the compressor's index in
    info[INFO.extra]); the step's iterations and evaluations in info. A step that ends beyond a
    surge line is taken once more from its start, solved there to tol with fresh matrices
    (:func:`turbotrack.engine.tstep.retake`): only a surge found again is reported."""
    its, ENT, EFT, FB, MB, TAB, IX, ETAB, ESTALL = G
    fb = _fb(FB, ENT, e)
    mb = MB[ENT[e, EN.mb] : ENT[e, EN.mb] + ENT[e, EN.nmb]]
    tab = TAB[ENT[e, EN.tab] : ENT[e, EN.tab] + ENT[e, EN.ntab]]
    ix = IX[ENT[e, EN.ix] : ENT[e, EN.ix] + ENT[e, EN.nix]]
    h = EFT[e, EF.dt]
    info[INFO.iterations] = 0
    info[INFO.evaluations] = 0
    for attempt in range(2):
        st = step(fb, mb, tab, ix, h, ENT[e, EN.substeps], EFT[e, EF.tol], ENT[e, EN.maxit], its)
        info[INFO.iterations] += its[ITS.iterations]
        info[INFO.evaluations] += its[ITS.evaluations]
        if st != 0:
            return st
        _soak(fb, ENT, ETAB, e, h)
        j = _surging(fb, ENT, ETAB, ESTALL, e)
        if j < 0:
            break
        if attempt == 1:
            info[INFO.extra] = j
            return SURGE
        retake(fb)
    EFT[e, EF.t] += h
    return 0


@_jit
def _soak(fb, ENT, ETAB, e, h):
    """The heat-soaked elements' metal temperatures advanced over the step h."""
    o = _offs0(fb)
    o_x, o_out = o[FBO.x], o[FBO.out]
    s0 = ENT[e, EN.soak]
    for j in range(ENT[e, EN.nsoak]):
        q = s0 + SOAK.width * j
        so = ETAB[q + SOAK.x_slot]
        tg = fb[o_out + ETAB[q + SOAK.gas_slot]]
        tau = fb[o_out + ETAB[q + SOAK.tau_slot]]
        if tau <= 0.0:
            fb[o_x + so] = tg
        else:
            tm = fb[o_x + so]
            fb[o_x + so] = tm + (1.0 - math.exp(-h / tau)) * (tg - tm)


@_jit
def _surging(fb, ENT, ETAB, ESTALL, e):
    """The index of the first compressor beyond its surge line (R-line below its stall line's),
    or -1."""
    o_out = _offs0(fb)[FBO.out]
    s0 = ENT[e, EN.surge]
    for j in range(ENT[e, EN.nsurge]):
        if fb[o_out + ETAB[s0 + j]] < ESTALL[s0 + j]:
            return j
    return -1


def table_addresses(G, info) -> np.ndarray:
    """The data addresses and sizes of the arrays of the table ``G`` and then of the float64
    array ``info`` (layout :data:`INFO`; layout: address, size per array, in that order) for
    :func:`eng_step_at`. The caller keeps ``G`` and ``info`` alive (the addresses are their
    arrays')."""
    if info.dtype != np.float64 or not info.flags.c_contiguous or info.size < INFO.width:
        raise ValueError("info must be a contiguous float64 array of at least INFO.width")
    a = np.zeros(2 * len(G) + 2, dtype=np.int64)
    for k, arr in enumerate(tuple(G) + (info,)):
        a[2 * k] = arr.ctypes.data
        a[2 * k + 1] = arr.size
    return a


@_inl
def _i64(A, k, shape):
    return carray(address_as_pointer(A[2 * k]), shape, np.int64)


@_inl
def _f64(A, k, shape):
    return carray(address_as_pointer(A[2 * k]), shape, np.float64)


@_jit
def eng_step_at(A, e):
    """:func:`eng_step` of the table whose arrays' addresses and sizes are ``A``
    (:func:`table_addresses`: the table's nine arrays, then the info array): what
    :meth:`TransientEngine.advance` calls from Python, one array to unbox instead of the
    table's nine and the info (measured: about 1.9 us of a held step's 11 us from Python went
    to unboxing the tuple)."""
    ne = A[3] // EN.width
    G = (
        _i64(A, 0, (A[1],)),
        _i64(A, 1, (ne, EN.width)),
        _f64(A, 2, (ne, EF.width)),
        _f64(A, 3, (A[7],)),
        _f64(A, 4, (A[9],)),
        _i64(A, 5, (A[11],)),
        _i64(A, 6, (A[13],)),
        _i64(A, 7, (A[15],)),
        _f64(A, 8, (A[17],)),
    )
    return eng_step(G, e, _f64(A, 9, (A[19],)))


#: :func:`eng_step_at`'s compiled entry point (:func:`step_at_entry`), None before its first call
STEP_AT = None


def step_at_entry():
    """:func:`eng_step_at`'s compiled entry point for the types :meth:`TransientEngine.advance`
    passes (the int64 addresses, an int64 engine row), called without the dispatcher's type
    resolution: a numba dispatcher call of three arguments (two arrays) costs about 0.72 us
    from Python, its entry point 0.40 us (measured on a trivial function, loaded machine), of a
    held step's 8.6 us. Compiled (or loaded from the cache) on the first call."""
    global STEP_AT
    if STEP_AT is None:
        sig = (numba.types.int64[::1], numba.types.int64)
        eng_step_at.compile(sig)
        STEP_AT = eng_step_at.overloads[sig].entry_point
    return STEP_AT


@_jit
def set_flight(G, e, FCT, row):
    """set_flight_condition (and set_demands): the fc vector rebuilt only when the key (alt,
    mach, dT) or the demands (customer bleed, power offtake) change."""
    _, ENT, EFT, FB, _, _, _, _, _ = G
    alt, mach, dT = FCT[row, FC_ROW.alt], FCT[row, FC_ROW.mach], FCT[row, FC_ROW.dT]
    fb = _fb(FB, ENT, e)
    o_fc = _offs0(fb)[FBO.fc]
    if (
        alt != EFT[e, EF.alt]
        or mach != EFT[e, EF.mach]
        or dT != EFT[e, EF.dT]
        or fb[o_fc + FC_BLEED] != FCT[row, FC_ROW.fc + FC_BLEED]
        or fb[o_fc + FC_OFFTAKE] != FCT[row, FC_ROW.fc + FC_OFFTAKE]
    ):
        for j in range(N_FC):
            fb[o_fc + j] = FCT[row, FC_ROW.fc + j]
        EFT[e, EF.alt] = alt
        EFT[e, EF.mach] = mach
        EFT[e, EF.dT] = dT
