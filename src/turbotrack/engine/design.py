"""Design-point sizing: map scalars, areas, design fuel flow and nozzle throat area.

At the design point every map is read at its own design point and scaled to the cycle's design
values (pressure ratio, efficiency, corrected flow, corrected speed); the mixer entry areas follow
from the core entry Mach number and equal static pressures, the nozzle throat area A8 from the flow
it must pass. The result is the parameter vector ``prm`` of the compiled cycle, the design unknowns
and the design evaluation, which :class:`~turbotrack.engine.model.EngineModel` keeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from . import layout as L
from .components import (
    P_STD, T_STD, burner, compressor, inlet_recovery, nozzle_convergent, static_from_total,
    subsonic_static, mixer, turbine,
)
from .cycle import evaluate
from .definition import EngineDefinition
from ..atmosphere import flight_condition
from ..gas.thermo import T_from_h, T_from_phi, gas_R, h, phi
from ..maps import load_map
from ..maps.interp import compressor_read, turbine_read
from ..errors import EngineDefinitionError


@dataclass(frozen=True)
class DesignData:
    """What sizing produces (read-only arrays; units in :mod:`~turbotrack.engine.layout`)."""

    prm: np.ndarray          # engine parameters
    x: np.ndarray            # design matching unknowns [8]
    u: np.ndarray            # design inputs [Wf, A8, Wfab]
    fc: np.ndarray           # design flight condition [6]
    out: np.ndarray          # design evaluation
    maps: tuple              # (fan, hpc, hpt, lpt) numba map tuples
    map_objects: tuple       # the loaded map objects, for diagnostics


def fc_array(fc) -> np.ndarray:
    """Flight condition object -> the compiled loop's vector [Ts, Ps, Tt, Pt, V, Mach]."""
    return np.array([fc.Ts_K, fc.Ps_Pa, fc.Tt_K, fc.Pt_Pa, fc.V_m_s, fc.mach], dtype=np.float64)


def size_engine(d: EngineDefinition) -> DesignData:
    """Size the engine of definition ``d`` at its design point."""
    fan_o, hpc_o, hpt_o, lpt_o = (_load(d, name, kind) for name, kind in (
        (d.fan_map, "compressor"), (d.hpc_map, "compressor"), (d.hpt_map, "turbine"),
        (d.lpt_map, "turbine")))
    fan_m, hpc_m, hpt_m, lpt_m = (o.arrays() for o in (fan_o, hpc_o, hpt_o, lpt_o))
    prm = np.zeros(L.N_PRM)
    fc = fc_array(flight_condition(d.alt_m, d.mach, d.dT_K))
    Tt2 = fc[L.FC_TT]
    Pt2 = fc[L.FC_PT] * inlet_recovery(fc[L.FC_MACH])

    # ---- fan
    s = _compressor_scalars(fan_o, fan_m, d.fan_pr, d.fan_eff, d.W2, Tt2, Pt2, d.N1)
    prm[[L.P_FAN_SNC, L.P_FAN_SWC, L.P_FAN_SPR, L.P_FAN_SEFF]] = s
    prm[L.P_FAN_RSTALL] = fan_o.rline_stall
    W2, Tt21, Pt21, dh_fan, *_ = compressor(Tt2, Pt2, d.N1, fan_o.rline_design, *s, 0.0, 0.0,
                                            fan_m, fan_o.rline_stall)
    W_core = W2 / (1.0 + d.BPR)
    W13 = W2 - W_core

    # ---- HPC
    s = _compressor_scalars(hpc_o, hpc_m, d.hpc_pr, d.hpc_eff, W_core, Tt21, Pt21, d.N2)
    prm[[L.P_HPC_SNC, L.P_HPC_SWC, L.P_HPC_SPR, L.P_HPC_SEFF]] = s
    prm[L.P_HPC_RSTALL] = hpc_o.rline_stall
    _, Tt3, Pt3, dh_hpc, *_ = compressor(Tt21, Pt21, d.N2, hpc_o.rline_design, *s, 0.0, 0.0,
                                         hpc_m, hpc_o.rline_stall)

    # ---- main burner: the fuel flow that gives T4
    def t4_err(wf):
        return burner(W_core, Tt3, 0.0, wf, d.burner_eff, d.LHV)[1] - d.T4
    Wf = brentq(t4_err, 1e-6 * W_core, 0.07 * W_core, xtol=1e-14, rtol=1e-15)
    W4, Tt4, far4 = burner(W_core, Tt3, 0.0, Wf, d.burner_eff, d.LHV)
    Pt4 = Pt3 * (1.0 - d.burner_dp)

    # ---- turbines: pressure ratios from the shaft power balances
    P_fan = W2 * dh_fan
    P_hpc = W_core * dh_hpc
    pr_hpt, s = _turbine_design(hpt_o, hpt_m, Tt4, Pt4, far4, W4, d.N2, P_hpc / d.mech_hp, d.hpt_eff)
    prm[[L.P_HPT_SNP, L.P_HPT_SWP, L.P_HPT_SPR, L.P_HPT_SEFF]] = s
    _, Tt45, Pt45, *_ = turbine(Tt4, Pt4, far4, d.N2, pr_hpt, *s, 0.0, 0.0, hpt_m)
    pr_lpt, s = _turbine_design(lpt_o, lpt_m, Tt45, Pt45, far4, W4, d.N1, P_fan / d.mech_lp, d.lpt_eff)
    prm[[L.P_LPT_SNP, L.P_LPT_SWP, L.P_LPT_SPR, L.P_LPT_SEFF]] = s
    _, Tt5, Pt5, *_ = turbine(Tt45, Pt45, far4, d.N1, pr_lpt, *s, 0.0, 0.0, lpt_m)

    # ---- mixer entry areas: core at its design Mach, bypass at the same static pressure
    Pt6c = Pt5 * (1.0 - d.core_dp)
    Pt16 = Pt21 * (1.0 - d.bypass_dp)

    def mach_err(ts):
        return static_from_total(Tt5, Pt6c, far4, ts)[3] - d.mixer_core_mach
    Ts6c = brentq(mach_err, 0.5 * Tt5, Tt5 * (1.0 - 1e-9), xtol=1e-12, rtol=1e-15)
    Ps6c, V6c, flux6c, _ = static_from_total(Tt5, Pt6c, far4, Ts6c)
    A6c = W4 / flux6c
    if Ps6c >= Pt16:
        raise EngineDefinitionError(
            f"{d.source}: [mixer] core_mach = {d.mixer_core_mach}: the core static pressure at the "
            f"mixer ({Ps6c:.0f} Pa) is not below the bypass total pressure ({Pt16:.0f} Pa); the "
            "streams cannot be matched (lower the fan pressure ratio or raise core_mach)")
    R = gas_R(0.0)
    Ts16 = T_from_phi(phi(Tt21, 0.0) + R * math.log(Ps6c / Pt16), 0.0, Tt21)
    Ps16, V16, flux16, M16 = static_from_total(Tt21, Pt16, 0.0, Ts16)
    if M16 >= 1.0:
        raise EngineDefinitionError(f"{d.source}: the bypass stream at the mixer would be supersonic")
    A16 = W13 / flux16

    prm[L.P_BURN_EFF] = d.burner_eff
    prm[L.P_BURN_DP] = d.burner_dp
    prm[L.P_LHV] = d.LHV
    prm[L.P_MECH_LP] = d.mech_lp
    prm[L.P_MECH_HP] = d.mech_hp
    prm[L.P_BYP_DP] = d.bypass_dp
    prm[L.P_CORE_DP] = d.core_dp
    prm[L.P_AB_DP] = d.ab_dp
    prm[L.P_AB_EFF] = d.ab_eff
    prm[L.P_NOZ_CV] = d.nozzle_cv
    prm[L.P_A6C] = A6c
    prm[L.P_A16] = A16
    prm[L.P_A6] = A6c + A16
    prm[L.P_J_LP] = d.J_lp
    prm[L.P_J_HP] = d.J_hp

    # ---- mixed stream and nozzle throat
    W6, Tt6, Pt6, far6, *_ = mixer(W4, Tt5, far4, Ps6c, V6c, A6c, W13, Tt21, 0.0, Ps16, V16, A16)
    Pt7 = Pt6 * (1.0 - d.ab_dp)
    w_per_a8 = nozzle_convergent(Tt6, Pt7, far6, 1.0, fc[L.FC_PS], d.nozzle_cv)[0]
    A8 = W6 / w_per_a8

    # ---- normalisation scales = design values
    prm[L.P_D_N1] = d.N1
    prm[L.P_D_N2] = d.N2
    prm[L.P_D_W2] = W2
    prm[L.P_D_WCORE] = W_core
    prm[L.P_D_W4] = W4
    prm[L.P_D_W45] = W4
    prm[L.P_D_W7] = W6
    prm[L.P_D_PFAN] = P_fan
    prm[L.P_D_PHPC] = P_hpc
    prm[L.P_D_PS6C] = Ps6c
    prm[L.P_D_T4] = Tt4
    prm[L.P_D_WF] = Wf
    prm[L.P_D_A8] = A8
    prm[L.P_D_BPR] = d.BPR
    prm[L.P_D_RFAN] = fan_o.rline_design
    prm[L.P_D_RHPC] = hpc_o.rline_design
    prm[L.P_D_PRHPT] = pr_hpt
    prm[L.P_D_PRLPT] = pr_lpt

    x = np.array([d.N1, d.N2, fan_o.rline_design, d.BPR, hpc_o.rline_design, pr_hpt, pr_lpt, Wf])
    u = np.array([Wf, A8, 0.0])
    out = np.zeros(L.N_OUT)
    evaluate(x, u, fc, np.zeros(L.N_HEALTH), prm, fan_m, hpc_m, hpt_m, lpt_m, out)
    prm[L.P_D_FN] = out[L.O_FN]
    for a in (prm, x, u, fc, out):
        a.setflags(write=False)
    return DesignData(prm, x, u, fc, out, (fan_m, hpc_m, hpt_m, lpt_m), (fan_o, hpc_o, hpt_o, lpt_o))


def _load(d, name, kind):
    m = load_map(name)
    if m.kind != kind:
        raise EngineDefinitionError(f"{d.source}: map {name!r} is a {m.kind} map, a {kind} map is needed")
    return m


def _compressor_scalars(mo, m, pr, eff, W, Tt, Pt, N):
    """Scalars (s_nc, s_wc, s_pr, s_eff) that put the map's design point on the cycle's."""
    theta, delta = Tt / T_STD, Pt / P_STD
    nc = N / math.sqrt(theta)
    wc = W * math.sqrt(theta) / delta
    wc_m, pr_m, eff_m, _ = compressor_read(m, mo.nc_map_design, mo.rline_design)
    return (mo.nc_map_design / nc, wc / wc_m, (pr - 1.0) / (pr_m - 1.0), eff / eff_m)


def _turbine_design(mo, m, Tt, Pt, far, W, N, power, eff):
    """Pressure ratio that delivers ``power`` [W] at efficiency ``eff``, and the map scalars
    (s_np, s_wp, s_pr, s_eff)."""
    dh = power / W
    R = gas_R(far)
    h_in = h(Tt, far)
    h_is = h_in - dh / eff
    T_is = T_from_h(h_is, far, Tt * 0.8)
    pr = math.exp((phi(Tt, far) - phi(T_is, far)) / R)
    wp_m, eff_m, _ = turbine_read(m, mo.np_map_design, mo.pr_map_design)
    s_np = mo.np_map_design * math.sqrt(Tt) / N
    s_wp = W * math.sqrt(Tt) / Pt / wp_m
    s_pr = (mo.pr_map_design - 1.0) / (pr - 1.0)
    return pr, (s_np, s_wp, s_pr, eff / eff_m)
