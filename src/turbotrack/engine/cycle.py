"""The two-spool mixed-flow afterburning turbofan, wired station to station (compiled).

:func:`evaluate` takes one full guess of the matching unknowns and fills ``out`` (layout in
:mod:`turbotrack.engine.layout`) with every station, the performance figures and the seven
normalised residuals of the matching problem:

=============  ===================================================  ==========================
residual        meaning                                              normalised by
=============  ===================================================  ==========================
hpc_flow        HPC map flow - core flow leaving the splitter         design core flow
hpt_flow        HPT map flow - flow arriving at the HPT               design W4
lpt_flow        LPT map flow - flow arriving at the LPT               design W45
mixer_ps        bypass static pressure - core static pressure         design core Ps at mixer
nozzle_flow     nozzle throat capacity - flow arriving at the nozzle  design W7
lp_power        LPT power x mech. eff. - fan power                    design fan power
hp_power        HPT power x mech. eff. - HPC power                    design HPC power
=============  ===================================================  ==========================

A subsonic mixer entry that the flow cannot reach adds its excess to ``mixer_ps`` so the solver
still sees a continuous residual that points back to the physical branch.
"""

from __future__ import annotations

import math

import numba

from . import layout as L
from .components import (
    burner, compressor, inlet_recovery, mixer, nozzle_convergent, subsonic_static, turbine,
)
from ..gas.thermo import T_MAX, T_MIN

_jit = numba.njit(cache=True)


@_jit
def _station(out, s, W, Pt, Tt, far):
    base = L.O_STATIONS + s * L.N_SV
    out[base + L.SW] = W
    out[base + L.SPT] = Pt
    out[base + L.STT] = Tt
    out[base + L.SFAR] = far


@_jit
def evaluate(x, u, fc, hp, prm, fan_m, hpc_m, hpt_m, lpt_m, out):
    """One pass through the engine.

    x [8]: N1 [rpm], N2 [rpm], fan R-line [-], BPR [-], HPC R-line [-], HPT PR [-], LPT PR [-],
    Wf [kg/s] (the last is used instead of u[U_WF] so that fuel can be an unknown).
    u [3]: Wf [kg/s] (ignored, see x), A8 [m^2], afterburner fuel [kg/s].
    fc [6]: flight condition Ts [K], Ps [Pa], Tt [K], Pt [Pa], V [m/s], Mach [-].
    hp [8]: health modifiers (fan_eff, fan_flow, hpc_eff, hpc_flow, hpt_eff, hpt_flow, lpt_eff,
    lpt_flow) [-]. prm: engine parameters. *_m: map tuples. out: filled in place.
    """
    N1 = x[L.X_N1]
    N2 = x[L.X_N2]
    bpr = x[L.X_BPR]
    Wf = x[L.X_WF]
    A8 = u[L.U_A8]
    Wfab = u[L.U_WFAB]
    t_bad = 0.0

    # ---- free stream and inlet
    Tt0 = fc[L.FC_TT]
    Pt0 = fc[L.FC_PT]
    Pamb = fc[L.FC_PS]
    V0 = fc[L.FC_V]
    Tt2 = Tt0
    Pt2 = Pt0 * inlet_recovery(fc[L.FC_MACH])

    # ---- fan
    W2, Tt21, Pt21, dh_fan, pr_f, eff_f, nc_f, wc_f, sm_f, off_f = compressor(
        Tt2, Pt2, N1, x[L.X_RFAN], prm[L.P_FAN_SNC], prm[L.P_FAN_SWC], prm[L.P_FAN_SPR],
        prm[L.P_FAN_SEFF], hp[L.H_FAN_EFF], hp[L.H_FAN_FLOW], fan_m, prm[L.P_FAN_RSTALL])
    P_fan = W2 * dh_fan
    _station(out, L.S0, W2, Pt0, Tt0, 0.0)
    _station(out, L.S2, W2, Pt2, Tt2, 0.0)
    _station(out, L.S21, W2, Pt21, Tt21, 0.0)

    # ---- splitter
    W_core = W2 / (1.0 + bpr)
    W13 = W2 - W_core
    _station(out, L.S13, W13, Pt21, Tt21, 0.0)

    # ---- HPC
    W25, Tt3, Pt3, dh_hpc, pr_c, eff_c, nc_c, wc_c, sm_c, off_c = compressor(
        Tt21, Pt21, N2, x[L.X_RHPC], prm[L.P_HPC_SNC], prm[L.P_HPC_SWC], prm[L.P_HPC_SPR],
        prm[L.P_HPC_SEFF], hp[L.H_HPC_EFF], hp[L.H_HPC_FLOW], hpc_m, prm[L.P_HPC_RSTALL])
    P_hpc = W_core * dh_hpc
    _station(out, L.S3, W_core, Pt3, Tt3, 0.0)

    # ---- main burner
    W4, Tt4, far4 = burner(W_core, Tt3, 0.0, Wf, prm[L.P_BURN_EFF], prm[L.P_LHV])
    Pt4 = Pt3 * (1.0 - prm[L.P_BURN_DP])
    _station(out, L.S4, W4, Pt4, Tt4, far4)
    if Tt4 > T_MAX or Tt4 < T_MIN:
        t_bad = Tt4

    # ---- HPT
    W4m, Tt45, Pt45, dh_hpt, eff_ht, np_ht, off_ht = turbine(
        Tt4, Pt4, far4, N2, x[L.X_PRHPT], prm[L.P_HPT_SNP], prm[L.P_HPT_SWP], prm[L.P_HPT_SPR],
        prm[L.P_HPT_SEFF], hp[L.H_HPT_EFF], hp[L.H_HPT_FLOW], hpt_m)
    P_hpt = W4 * dh_hpt
    _station(out, L.S45, W4, Pt45, Tt45, far4)

    # ---- LPT
    W45m, Tt5, Pt5, dh_lpt, eff_lt, np_lt, off_lt = turbine(
        Tt45, Pt45, far4, N1, x[L.X_PRLPT], prm[L.P_LPT_SNP], prm[L.P_LPT_SWP], prm[L.P_LPT_SPR],
        prm[L.P_LPT_SEFF], hp[L.H_LPT_EFF], hp[L.H_LPT_FLOW], lpt_m)
    P_lpt = W4 * dh_lpt
    _station(out, L.S5, W4, Pt5, Tt5, far4)

    # ---- ducts
    Pt6c = Pt5 * (1.0 - prm[L.P_CORE_DP])
    Pt16 = Pt21 * (1.0 - prm[L.P_BYP_DP])
    _station(out, L.S6C, W4, Pt6c, Tt5, far4)
    _station(out, L.S16, W13, Pt16, Tt21, 0.0)

    # ---- mixer
    Ps6c, V6c, M6c, x6c = subsonic_static(W4, prm[L.P_A6C], Tt5, Pt6c, far4)
    if W13 > 0.0:
        Ps16, V16, M16, x16 = subsonic_static(W13, prm[L.P_A16], Tt21, Pt16, 0.0)
    else:
        Ps16, V16, M16, x16 = Pt16, 0.0, 0.0, 0.0
    W6, Tt6, Pt6, far6, Ps6, V6, M6, x6 = mixer(
        W4, Tt5, far4, Ps6c, V6c, prm[L.P_A6C], W13, Tt21, 0.0, Ps16, V16, prm[L.P_A16])
    _station(out, L.S6, W6, Pt6, Tt6, far6)

    # ---- afterburner: dry loss plus the fundamental (Rayleigh, low Mach) heat-addition loss
    if Wfab > 0.0:
        W7, Tt7, far7 = burner(W6, Tt6, far6, Wfab, prm[L.P_AB_EFF], prm[L.P_LHV])
        rayleigh = 0.5 * 1.3 * M6 * M6 * (Tt7 / Tt6 - 1.0)
        Pt7 = Pt6 * (1.0 - prm[L.P_AB_DP]) * (1.0 - rayleigh)
        if Tt7 > T_MAX:
            t_bad = Tt7
    else:
        W7, Tt7, far7 = W6, Tt6, far6
        Pt7 = Pt6 * (1.0 - prm[L.P_AB_DP])
    _station(out, L.S7, W7, Pt7, Tt7, far7)

    # ---- nozzle and thrust
    W8cap, Fg, Ps8, V8, choked = nozzle_convergent(Tt7, Pt7, far7, A8, Pamb, prm[L.P_NOZ_CV])
    _station(out, L.S8, W7, Pt7, Tt7, far7)
    ram = W2 * V0
    Fn = Fg - ram

    # ---- residuals
    out[L.O_R_HPC_FLOW] = (W25 - W_core) / prm[L.P_D_WCORE]
    out[L.O_R_HPT_FLOW] = (W4m - W4) / prm[L.P_D_W4]
    out[L.O_R_LPT_FLOW] = (W45m - W4) / prm[L.P_D_W45]
    out[L.O_R_MIXER_PS] = (Ps16 - Ps6c) / prm[L.P_D_PS6C] + x16 - x6c + x6
    out[L.O_R_NOZZLE_FLOW] = (W8cap - W7) / prm[L.P_D_W7]
    lp_net = P_lpt * prm[L.P_MECH_LP] - P_fan
    hp_net = P_hpt * prm[L.P_MECH_HP] - P_hpc
    out[L.O_R_LP_POWER] = lp_net / prm[L.P_D_PFAN]
    out[L.O_R_HP_POWER] = hp_net / prm[L.P_D_PHPC]

    # ---- performance
    out[L.O_FN] = Fn
    out[L.O_FG] = Fg
    out[L.O_RAM_DRAG] = ram
    out[L.O_WF] = Wf
    out[L.O_A8] = A8
    out[L.O_WFAB] = Wfab
    out[L.O_TSFC] = (Wf + Wfab) / Fn if Fn > 0.0 else math.inf
    out[L.O_BPR] = bpr
    out[L.O_N1] = N1
    out[L.O_N2] = N2
    out[L.O_FAN_PR] = pr_f
    out[L.O_FAN_EFF] = eff_f
    out[L.O_FAN_NC] = nc_f
    out[L.O_FAN_RLINE] = x[L.X_RFAN]
    out[L.O_FAN_SM] = sm_f
    out[L.O_FAN_WC] = wc_f
    out[L.O_FAN_PWR] = P_fan
    out[L.O_HPC_PR] = pr_c
    out[L.O_HPC_EFF] = eff_c
    out[L.O_HPC_NC] = nc_c
    out[L.O_HPC_RLINE] = x[L.X_RHPC]
    out[L.O_HPC_SM] = sm_c
    out[L.O_HPC_WC] = wc_c
    out[L.O_HPC_PWR] = P_hpc
    out[L.O_HPT_PR] = x[L.X_PRHPT]
    out[L.O_HPT_EFF] = eff_ht
    out[L.O_HPT_NP] = np_ht
    out[L.O_HPT_PWR] = P_hpt
    out[L.O_HPT_WMAP] = W4m
    out[L.O_LPT_PR] = x[L.X_PRLPT]
    out[L.O_LPT_EFF] = eff_lt
    out[L.O_LPT_NP] = np_lt
    out[L.O_LPT_PWR] = P_lpt
    out[L.O_LPT_WMAP] = W45m
    out[L.O_LP_NET_PWR] = lp_net
    out[L.O_HP_NET_PWR] = hp_net
    w1 = N1 * math.pi / 30.0
    w2 = N2 * math.pi / 30.0
    out[L.O_LP_TORQUE] = lp_net / w1 if w1 > 0.0 else 0.0
    out[L.O_HP_TORQUE] = hp_net / w2 if w2 > 0.0 else 0.0
    out[L.O_PS6C] = Ps6c
    out[L.O_PS16] = Ps16
    out[L.O_M6C] = M6c
    out[L.O_M16] = M16
    out[L.O_M6] = M6
    out[L.O_PS6] = Ps6
    out[L.O_V6C] = V6c
    out[L.O_V16] = V16
    out[L.O_V6] = V6
    out[L.O_PS8] = Ps8
    out[L.O_V8] = V8
    out[L.O_NOZ_CHOKED] = choked
    out[L.O_W8_CAP] = W8cap
    out[L.O_OFF_FAN] = off_f
    out[L.O_OFF_HPC] = off_c
    out[L.O_OFF_HPT] = off_ht
    out[L.O_OFF_LPT] = off_lt
    out[L.O_OFF_MIX] = 1.0 if (x6c > 0.0 or x16 > 0.0 or x6 > 0.0) else 0.0
    out[L.O_T_RANGE] = t_bad
