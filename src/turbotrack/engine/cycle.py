"""One pass through any engine: the compiled element interpreter.

:func:`evaluate` walks the element table ``tab`` built from the engine's graph
(:mod:`turbotrack.engine.arch`) in flow order. Each element reads its inlet station(s) from ``out``,
its unknown and actuator from ``x``, its parameters from ``prm`` and its health modifiers from
``hp``, calls its pure kernel (:mod:`turbotrack.engine.components`) and writes its outlet
station(s), its outputs and its residual into ``out``. The shafts then close the power balances.

Why an interpreter and not generated code: one compiled function serves every architecture (one
compile, one on-disk cache, no code generation at run time), and the dispatch on a dozen element
types costs a few branches per element against the microseconds of gas properties and map reads
in the kernels (measured in the benchmark against the hand-wired 0.1 cycle).

Residuals (normalised by design values):

=============  ===================================================  ==========================
element         residual                                             normalised by
=============  ===================================================  ==========================
compressor      map flow - flow arriving (not the flow-setting one)  design inlet flow
turbine         map flow - flow arriving                             design inlet flow
mixer           bypass static pressure - core static pressure        design core Ps
nozzle          throat capacity - flow arriving                      design flow
shaft           turbine power x mech. eff. - compressor power        design compressor power
                - offtake
=============  ===================================================  ==========================

A subsonic mixer entry that the flow cannot reach adds its excess to the mixer residual so the
solver still sees a continuous residual that points back to the physical branch.

To add an element type: its kernel in :mod:`~turbotrack.engine.components`, one ``elif`` branch
below that calls its branch function, and its registration in :mod:`~turbotrack.engine.elements`.
"""

from __future__ import annotations

import math

import numba

from . import layout as L
from .components import (
    T_STD,
    burner,
    compressor,
    inlet_recovery,
    mix_streams,
    mixer_h,
    nozzle_cd,
    nozzle_convergent,
    subsonic_static_ht,
    turbine,
)
from .effects import corrected_health
from .map_shape import deviation
from .soak import soak_exchange
from ..gas.thermo import T_MAX, T_MIN, T_from_h, T_from_phi, gas_R, h, phi

_jit = numba.njit(cache=True)
# the element handlers (one call each, from evaluate's loop) and their small helpers, inlined into
# evaluate (numba's inline="always", at the IR: the same arithmetic): a compiled call passes its
# arrays as their fields (4-7 arrays of 7 machine words a call, about 15 calls an evaluation)
_inl = numba.njit(cache=True, inline="always")


@_inl
def _set(out, st0, s, W, Pt, Tt, far):
    base = st0 + s * L.N_SV
    out[base + L.SW] = W
    out[base + L.SPT] = Pt
    out[base + L.STT] = Tt
    out[base + L.SFAR] = far


@_inl
def _soak(out, o, x, so, Tg, W, far, hA_d, mc, W_d):
    """Heat soak of an element's exit gas (turbotrack.engine.soak): writes Tgas, Tmetal, Qsoak,
    soak_tau at out[o:o+4] and returns the exit temperature after the exchange."""
    Tm = x[so] if so >= 0 else 0.0
    Q, hA = soak_exchange(Tg, Tm, W, hA_d, W_d)
    out[o] = Tg
    out[o + 1] = Tm if Tm > 0.0 else Tg
    out[o + 2] = Q
    out[o + 3] = mc / hA if hA > 0.0 else 0.0
    if Q == 0.0:
        return Tg
    return T_from_h(h(Tg, far) - Q / W, far, Tg)


@_jit
def _table_recovery(mach, prm, po):
    """The inlet recovery of its table (prm: mode, n, Ma[8], rec[8]); held beyond the ends."""
    n = int(prm[po + 1])
    ma = po + 2
    rc = po + 10
    if mach <= prm[ma]:
        return prm[rc]
    for k in range(1, n):
        if mach <= prm[ma + k]:
            f = (mach - prm[ma + k - 1]) / (prm[ma + k] - prm[ma + k - 1])
            return prm[rc + k - 1] + f * (prm[rc + k] - prm[rc + k - 1])
    return prm[rc + n - 1]


@_inl
def _schedule(prm, o, nc_map, rline):
    """A port's flow fraction from its schedule on the owner's corrected speed (a fraction of
    its design value) or on its map R-line: linear between rows, held beyond the ends."""
    n = int(prm[o + L.PORT_NS])
    xs = o + L.PORT_X0
    ys = o + L.PORT_Y0
    x = rline if prm[o + L.PORT_VAR] == 1.0 else nc_map / prm[o + L.PORT_NC]
    if x <= prm[xs]:
        return prm[ys]
    for k in range(1, n):
        if x <= prm[xs + k]:
            f = (x - prm[xs + k - 1]) / (prm[xs + k] - prm[xs + k - 1])
            return prm[ys + k - 1] + f * (prm[ys + k] - prm[ys + k - 1])
    return prm[ys + n - 1]


@_inl
def _ports(prm, tab, out, r, st0, W, Pt, Pt_o, h_in, dh, Tt_o, far, nc_map, rline):
    """The bleed ports of an element (turbotrack.engine.bleeds): writes their stations from the
    inlet flow W, inlet and exit Pt, inlet enthalpy h_in, specific work dh, exit Tt_o, map
    corrected speed nc_map and map R-line rline (a schedule's variables); returns (the flow they
    take, the power their air does not absorb)."""
    p0 = tab[r + L.E_P0]
    xo = tab[r + L.E_XPO]
    taken = 0.0
    saved = 0.0
    for k in range(tab[r + L.E_NP]):
        o = xo + L.N_PORT_PRM * k
        fw = prm[o + L.PORT_FH]
        frac = prm[o + L.PORT_FW] if prm[o + L.PORT_NS] == 0.0 else _schedule(prm, o, nc_map, rline)
        Wb = frac * W
        Pb = Pt + prm[o + L.PORT_FP] * (Pt_o - Pt)
        Tb = Tt_o if fw == 1.0 else T_from_h(h_in + fw * dh, far, Tt_o)
        _set(out, st0, tab[p0 + k], Wb, Pb, Tb, far)
        taken += Wb
        saved += Wb * (1.0 - fw) * dh
    return taken, saved


@_inl
def _mix_inflows(tab, out, r, st0, si):
    """The inlet stream of an element with its ports' air mixed in at its total pressure, written
    to the element's mix station; returns that station's offset in out."""
    W = out[si + L.SW]
    Tt = out[si + L.STT]
    far = out[si + L.SFAR]
    fuel = W * far / (1.0 + far)
    H = W * h(Tt, far)
    c0 = tab[r + L.E_C0]
    for k in range(tab[r + L.E_NC]):
        sc = st0 + tab[c0 + k] * L.N_SV
        Wc = out[sc + L.SW]
        fc = out[sc + L.SFAR]
        W += Wc
        fuel += Wc * fc / (1.0 + fc)
        H += Wc * h(out[sc + L.STT], fc)
    far_m = fuel / (W - fuel)
    sm = tab[r + L.E_MIX]
    _set(out, st0, sm, W, out[si + L.SPT], T_from_h(H / W, far_m, Tt), far_m)
    return st0 + sm * L.N_SV


@_inl
def _cooling(prm, tab, out, r, st0, W, Pt, Pt_o, Tt_o, far, eff):
    """A turbine's cooling flows (its inflows): each enters where the fraction ``enters`` of its
    pressure drop is ahead and expands from there to the exit at the turbine's efficiency.
    Returns (exit W, Tt, FAR with them mixed in, the power they deliver, their flow)."""
    fuel = W * far / (1.0 + far)
    H = W * h(Tt_o, far)
    P = 0.0
    Wc_all = 0.0
    c0 = tab[r + L.E_C0]
    xo = tab[r + L.E_XPO] + L.N_PORT_PRM * tab[r + L.E_NP]
    for k in range(tab[r + L.E_NC]):
        sc = st0 + tab[c0 + k] * L.N_SV
        Wc = out[sc + L.SW]
        Tc = out[sc + L.STT]
        fc = out[sc + L.SFAR]
        P_at = Pt_o + prm[xo + k] * (Pt - Pt_o)
        hc = h(Tc, fc)
        dhc = 0.0
        if P_at > Pt_o:
            T_is = T_from_phi(phi(Tc, fc) - gas_R(fc) * math.log(P_at / Pt_o), fc, Tc)
            dhc = eff * (hc - h(T_is, fc))
        P += Wc * dhc
        Wc_all += Wc
        fuel += Wc * fc / (1.0 + fc)
        H += Wc * (hc - dhc)
    W_o = W + Wc_all
    far_o = fuel / (W_o - fuel)
    return W_o, T_from_h(H / W_o, far_o, Tt_o), far_o, P, Wc_all


@_inl
def _inlet(fc, prm, tab, out, r, st0, po, oo):
    rec = 1.0
    if prm[po] == 0.0:
        rec = inlet_recovery(fc[L.FC_MACH])
    elif prm[po] == 2.0:
        rec = _table_recovery(fc[L.FC_MACH], prm, po)
    _set(out, st0, tab[r + L.E_IN], 0.0, fc[L.FC_PT], fc[L.FC_TT], 0.0)
    _set(out, st0, tab[r + L.E_OUT], 0.0, fc[L.FC_PT] * rec, fc[L.FC_TT], 0.0)
    out[oo] = rec


@_inl
def _compressor(x, fc, hp, prm, tab, mb, out, r, st0, po, oo, si):
    W = out[si + L.SW]
    Pt = out[si + L.SPT]
    Tt = out[si + L.STT]
    far = out[si + L.SFAR]
    sh = tab[r + L.E_SHAFT]
    rline = x[tab[r + L.E_XO]]
    d_eff, d_flow, ri = corrected_health(hp, tab[r + L.E_HO], Tt, Pt, prm, po + 9)
    N = out[sh + L.SO_SPEED]
    mk = int(mb[L.MB_MAPS + tab[r + L.E_MAP]])
    # the map-shape error at the map's corrected speed and R-line (engine.map_shape)
    dw, de = deviation(mb, mk, prm, po + 15, prm[po] * N / math.sqrt(Tt / T_STD), rline)
    Wm, Tt_o, Pt_o, dh, pr, eff, nc, wc, sm, off = compressor(
        Tt,
        Pt,
        N,
        rline,
        prm[po],
        prm[po + 1],
        prm[po + 2],
        prm[po + 3],
        d_eff,
        d_flow + dw,
        mb,
        mk,
        prm[po + 4],
        de,
    )
    if tab[r + L.E_FLAG] != 0:
        W = Wm
        out[si + L.SW] = W
    else:
        out[tab[r + L.E_RO]] = (Wm - W) / prm[po + 5]
    P = W * dh
    # customer bleed (at most half the flow) and cooling air leave at the exit; the customer
    # bleed compressor's constant flow follows the runtime demand where one is given
    bleed_W = prm[po + 7]
    if r == tab[L.TB_BLEED_EL] and fc[L.FC_BLEED] >= 0.0:
        bleed_W = fc[L.FC_BLEED]
    bleed = min(prm[po + 6] * W + bleed_W, 0.5 * W)
    wcool = prm[po + 8] * W
    W_x = W - bleed - wcool
    if tab[r + L.E_NP] > 0:  # bleed ports between stages
        taken, saved = _ports(
            prm, tab, out, r, st0, W, Pt, Pt_o, h(Tt, far), dh, Tt_o, far, nc, rline
        )
        W_x -= taken
        P -= saved
    out[sh + L.SO_COMP] += P
    Tt_o = _soak(
        out, oo + 12, x, tab[r + L.E_SO], Tt_o, W, far, prm[po + 13], prm[po + 14], prm[po + 5]
    )
    _set(out, st0, tab[r + L.E_OUT], W_x, Pt_o, Tt_o, far)
    out[oo + 9] = bleed
    out[oo + 10] = wcool
    out[oo + 11] = ri
    out[oo] = pr
    out[oo + 1] = eff
    out[oo + 2] = nc
    out[oo + 3] = rline
    out[oo + 4] = sm
    out[oo + 5] = wc
    out[oo + 6] = P
    out[oo + 7] = Wm
    out[oo + 8] = off


@_inl
def _splitter(x, tab, out, r, st0, oo, si):
    W = out[si + L.SW]
    bpr = x[tab[r + L.E_XO]]
    W_core = W / (1.0 + bpr)
    Pt, Tt, far = out[si + L.SPT], out[si + L.STT], out[si + L.SFAR]
    _set(out, st0, tab[r + L.E_OUT], W_core, Pt, Tt, far)
    _set(out, st0, tab[r + L.E_OUT2], W - W_core, Pt, Tt, far)
    out[oo] = bpr


@_inl
def _duct(prm, tab, out, r, st0, po, si):
    W, Pt, Tt, far = out[si + L.SW], out[si + L.SPT], out[si + L.STT], out[si + L.SFAR]
    Pt_o = Pt * (1.0 - prm[po])
    if tab[r + L.E_NP] > 0:  # bleed ports at its exit state
        W -= _ports(prm, tab, out, r, st0, W, Pt_o, Pt_o, h(Tt, far), 0.0, Tt, far, 0.0, 0.0)[0]
    _set(out, st0, tab[r + L.E_OUT], W, Pt_o, Tt, far)


@_inl
def _burner(x, prm, tab, out, r, st0, po, oo, si):
    W, Pt, Tt, far = out[si + L.SW], out[si + L.SPT], out[si + L.STT], out[si + L.SFAR]
    Wf = x[tab[r + L.E_AO]]
    W4, Tt4, far4 = burner(W, Tt, far, Wf, prm[po], prm[po + 2])
    Tt4 = _soak(
        out, oo + 2, x, tab[r + L.E_SO], Tt4, W4, far4, prm[po + 4], prm[po + 5], prm[po + 3]
    )
    _set(out, st0, tab[r + L.E_OUT], W4, Pt * (1.0 - prm[po + 1]), Tt4, far4)
    if Tt4 > T_MAX or Tt4 < T_MIN:
        out[L.G_T_RANGE] = Tt4
    out[L.G_WFUEL] += Wf
    out[oo] = Wf
    out[oo + 1] = far4


@_inl
def _turbine(x, hp, prm, tab, mb, out, r, st0, e0, po, oo, si):
    W, Pt, Tt, far = out[si + L.SW], out[si + L.SPT], out[si + L.STT], out[si + L.SFAR]
    sh = tab[r + L.E_SHAFT]
    pr = x[tab[r + L.E_XO]]
    d_eff, d_flow, ri = corrected_health(hp, tab[r + L.E_HO], Tt, Pt, prm, po + 6)
    N = out[sh + L.SO_SPEED]
    mk = int(mb[L.MB_MAPS + tab[r + L.E_MAP]])
    # the map-shape error at the map's speed and pressure ratio (engine.map_shape)
    x_m = prm[po] * N / math.sqrt(Tt)
    dw, de = deviation(mb, mk, prm, po + 12, x_m, 1.0 + prm[po + 2] * (pr - 1.0))
    Wm, Tt_o, Pt_o, dh, eff, np_, off = turbine(
        Tt,
        Pt,
        far,
        N,
        pr,
        prm[po],
        prm[po + 1],
        prm[po + 2],
        prm[po + 3],
        d_eff,
        d_flow + dw,
        mb,
        mk,
        de,
    )
    P = W * dh
    out[tab[r + L.E_RO]] = (Wm - W) / prm[po + 4]
    Tt_o = _soak(
        out, oo + 8, x, tab[r + L.E_SO], Tt_o, W, far, prm[po + 10], prm[po + 11], prm[po + 4]
    )
    W_o = W
    far_o = far
    wcool = 0.0
    src = tab[r + L.E_FLAG]
    if src > 0 and prm[po + 5] > 0.0:  # cooling air mixed in at the exit
        rs = e0 + (src - 1) * L.NE
        sc_in = st0 + tab[rs + L.E_IN] * L.N_SV
        sc_out = st0 + tab[rs + L.E_OUT] * L.N_SV
        wcool = prm[po + 5] * out[sc_in + L.SW]
        W_o, Tt_o, far_o = mix_streams(
            W, Tt_o, far, wcool, out[sc_out + L.STT], out[sc_out + L.SFAR]
        )
    if tab[r + L.E_NC] > 0:  # cooling air from bleed ports
        W_o, Tt_o, far_o, Pc, Wc = _cooling(prm, tab, out, r, st0, W_o, Pt, Pt_o, Tt_o, far_o, eff)
        P += Pc
        wcool += Wc
    out[sh + L.SO_TURB] += P
    _set(out, st0, tab[r + L.E_OUT], W_o, Pt_o, Tt_o, far_o)
    out[oo + 6] = wcool
    out[oo + 7] = ri
    out[oo] = pr
    out[oo + 1] = eff
    out[oo + 2] = np_
    out[oo + 3] = P
    out[oo + 4] = Wm
    out[oo + 5] = off


@_inl
def _mixer(prm, tab, out, r, st0, po, oo, si):
    W, Pt, Tt, far = out[si + L.SW], out[si + L.SPT], out[si + L.STT], out[si + L.SFAR]
    sb = st0 + tab[r + L.E_IN2] * L.N_SV
    Wb = out[sb + L.SW]
    Ptb = out[sb + L.SPT]
    Ttb = out[sb + L.STT]
    farb = out[sb + L.SFAR]
    A1 = prm[po]
    A2 = prm[po + 1]
    Ps1, V1, M1, x1, h1 = subsonic_static_ht(W, A1, Tt, Pt, far)
    if Wb > 0.0:
        Ps2, V2, M2, x2, h2 = subsonic_static_ht(Wb, A2, Ttb, Ptb, farb)
    else:
        Ps2, V2, M2, x2, h2 = Ptb, 0.0, 0.0, 0.0, h(Ttb, farb)
    W6, Tt6, Pt6, far6, Ps6, V6, M6, x6 = mixer_h(
        W, Tt, far, Ps1, V1, A1, Wb, Ttb, farb, Ps2, V2, A2, h1, h2
    )
    _set(out, st0, tab[r + L.E_OUT], W6, Pt6, Tt6, far6)
    out[tab[r + L.E_RO]] = (Ps2 - Ps1) / prm[po + 2] + x2 - x1 + x6
    if x1 > 0.0 or x2 > 0.0 or x6 > 0.0:
        out[L.G_OFF_MIX] = 1.0
    out[oo] = Ps1
    out[oo + 1] = Ps2
    out[oo + 2] = M1
    out[oo + 3] = M2
    out[oo + 4] = M6
    out[oo + 5] = Ps6
    out[oo + 6] = V1
    out[oo + 7] = V2
    out[oo + 8] = V6


@_inl
def _afterburner(x, prm, tab, out, r, st0, po, oo, si):
    W, Pt, Tt, far = out[si + L.SW], out[si + L.SPT], out[si + L.STT], out[si + L.SFAR]
    Wfab = x[tab[r + L.E_AO]]
    if Wfab > 0.0:
        W7, Tt7, far7 = burner(W, Tt, far, Wfab, prm[po + 1], prm[po + 2])
        # dry loss plus the fundamental (Rayleigh, low Mach) heat-addition loss
        mi = tab[r + L.E_FLAG]
        Mi = out[mi] if mi >= 0 else 0.0
        rayleigh = 0.5 * 1.3 * Mi * Mi * (Tt7 / Tt - 1.0)
        Pt7 = Pt * (1.0 - prm[po]) * (1.0 - rayleigh)
        if Tt7 > T_MAX:
            out[L.G_T_RANGE] = Tt7
    else:
        W7, Tt7, far7 = W, Tt, far
        Pt7 = Pt * (1.0 - prm[po])
    _set(out, st0, tab[r + L.E_OUT], W7, Pt7, Tt7, far7)
    out[L.G_WFUEL] += Wfab
    out[oo] = Wfab


@_inl
def _nozzle(x, prm, tab, out, r, st0, po, oo, si, Pamb):
    W, Pt, Tt, far = out[si + L.SW], out[si + L.SPT], out[si + L.STT], out[si + L.SFAR]
    ao = tab[r + L.E_AO]
    A8 = x[ao] if ao >= 0 else prm[po + 2]
    if tab[r + L.E_FLAG] == 1:
        Wcap, Fg, Ps8, V8, choked, Ps9, V9, M9 = nozzle_cd(
            Tt, Pt, far, A8, prm[po + 3], Pamb, prm[po]
        )
    else:
        Wcap, Fg, Ps8, V8, choked = nozzle_convergent(Tt, Pt, far, A8, Pamb, prm[po])
        Ps9, V9, M9 = Ps8, V8, 0.0
    _set(out, st0, tab[r + L.E_OUT], W, Pt, Tt, far)
    out[tab[r + L.E_RO]] = (Wcap - W) / prm[po + 1]
    out[L.G_FG] += Fg
    out[oo] = A8
    out[oo + 1] = Ps8
    out[oo + 2] = V8
    out[oo + 3] = choked
    out[oo + 4] = Wcap
    out[oo + 5] = Fg
    out[oo + 6] = Ps9
    out[oo + 7] = V9
    out[oo + 8] = M9


@_inl
def _reset(x, tab, out, nsh, s0):
    out[L.G_FG] = 0.0
    out[L.G_RAM] = 0.0
    out[L.G_WFUEL] = 0.0
    out[L.G_T_RANGE] = 0.0
    out[L.G_OFF_MIX] = 0.0
    for k in range(nsh):
        so = tab[s0 + k * L.NSH + L.SH_OO]
        out[so + L.SO_COMP] = 0.0
        out[so + L.SO_TURB] = 0.0
        out[so + L.SO_SPEED] = x[tab[s0 + k * L.NSH + L.SH_XO]]


@_inl
def _close(fc, prm, tab, out, nel, nsh, e0, s0, st0):
    """Inlets (the flow set downstream, its ram drag), shaft power balances, thrust, TSFC."""
    for e in range(nel):
        r = e0 + e * L.NE
        if tab[r + L.E_TYPE] == L.T_INLET:
            W = out[st0 + tab[r + L.E_OUT] * L.N_SV + L.SW]
            out[st0 + tab[r + L.E_IN] * L.N_SV + L.SW] = W
            out[L.G_RAM] += W * fc[L.FC_V]
    for k in range(nsh):
        b = s0 + k * L.NSH
        so = tab[b + L.SH_OO]
        sp = tab[b + L.SH_PO]
        offtake = prm[sp + L.SP_OFFTAKE]
        if k == tab[L.TB_OFFTAKE_SH] and fc[L.FC_OFFTAKE] >= 0.0:
            offtake = fc[L.FC_OFFTAKE]  # the runtime demand of the offtake shaft
        net = out[so + L.SO_TURB] * prm[sp + L.SP_MECH] - out[so + L.SO_COMP] - offtake
        out[so + L.SO_NET] = net
        out[tab[b + L.SH_RO]] = net / prm[sp + L.SP_SCALE]
        w = out[so + L.SO_SPEED] * math.pi / 30.0
        out[so + L.SO_TORQUE] = net / w if w > 0.0 else 0.0
    Fn = out[L.G_FG] - out[L.G_RAM]
    out[L.G_FN] = Fn
    out[L.G_TSFC] = out[L.G_WFUEL] / Fn if Fn > 0.0 else math.inf


@_jit
def evaluate(x, fc, hp, prm, tab, mb, out):
    """One pass through the engine.

    x: the full unknown vector (shaft speeds [rpm], algebraic unknowns, actuators: fuel flows
    [kg/s], nozzle areas [m^2]; order and names from the architecture). fc [N_FC]: flight
    condition Ts [K], Ps [Pa], Tt [K], Pt [Pa], V [m/s], Mach [-], then the runtime demands:
    customer bleed [kg/s] of the compressor at ``tab[TB_BLEED_EL]`` and power offtake [W] of
    the shaft ``tab[TB_OFFTAKE_SH]`` (below 0, or no such element: the parameters'). hp:
    health modifiers [-]. prm: engine parameters. tab: the element and shaft table. mb: the
    packed buffer holding the maps (:func:`turbotrack.engine.design.pack_constants`). out: filled in place.
    """
    nel = tab[L.TB_NEL]
    nsh = tab[L.TB_NSH]
    st0 = tab[L.TB_ST0]
    e0 = tab[L.TB_EL0]
    s0 = e0 + nel * L.NE
    _reset(x, tab, out, nsh, s0)
    for e in range(nel):
        r = e0 + e * L.NE
        typ = tab[r + L.E_TYPE]
        po = tab[r + L.E_PO]
        oo = tab[r + L.E_OO]
        si = st0 + tab[r + L.E_IN] * L.N_SV
        if tab[r + L.E_MIX] >= 0:
            si = _mix_inflows(tab, out, r, st0, si)
        if typ == L.T_INLET:
            _inlet(fc, prm, tab, out, r, st0, po, oo)
        elif typ == L.T_COMPRESSOR:
            _compressor(x, fc, hp, prm, tab, mb, out, r, st0, po, oo, si)
        elif typ == L.T_SPLITTER:
            _splitter(x, tab, out, r, st0, oo, si)
        elif typ == L.T_DUCT:
            _duct(prm, tab, out, r, st0, po, si)
        elif typ == L.T_BURNER:
            _burner(x, prm, tab, out, r, st0, po, oo, si)
        elif typ == L.T_TURBINE:
            _turbine(x, hp, prm, tab, mb, out, r, st0, e0, po, oo, si)
        elif typ == L.T_MIXER:
            _mixer(prm, tab, out, r, st0, po, oo, si)
        elif typ == L.T_AFTERBURNER:
            _afterburner(x, prm, tab, out, r, st0, po, oo, si)
        elif typ == L.T_NOZZLE:
            _nozzle(x, prm, tab, out, r, st0, po, oo, si, fc[L.FC_PS])
    _close(fc, prm, tab, out, nel, nsh, e0, s0, st0)
