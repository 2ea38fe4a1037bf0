"""Index layout of the flat float64 arrays that cross into the compiled inner loop.

The compiled kernels take plain arrays; these module-level integers (frozen as constants by numba)
name their slots. Three arrays:

- ``prm``: engine parameters fixed at design (map scalars, areas, losses, design values);
- ``out``: everything one cycle evaluation produces (residuals, performance, stations);
- the unknown vector of the matching problem (see :mod:`turbotrack.engine.solver`).

Labelled Python objects (:class:`~turbotrack.engine.model.OperatingPoint`) are built from ``out``
outside the compiled loop.
"""

from __future__ import annotations

# ---------------------------------------------------------------- health modifiers (8)
HEALTH_NAMES = (
    "fan_eff", "fan_flow", "hpc_eff", "hpc_flow", "hpt_eff", "hpt_flow", "lpt_eff", "lpt_flow",
)
H_FAN_EFF, H_FAN_FLOW, H_HPC_EFF, H_HPC_FLOW, H_HPT_EFF, H_HPT_FLOW, H_LPT_EFF, H_LPT_FLOW = range(8)
N_HEALTH = 8

# ---------------------------------------------------------------- flight condition vector
FC_TS, FC_PS, FC_TT, FC_PT, FC_V, FC_MACH = range(6)
N_FC = 6

# ---------------------------------------------------------------- engine parameters (prm)
_P = [
    # fan map scalars and design corrected speed
    "FAN_SNC", "FAN_SWC", "FAN_SPR", "FAN_SEFF",
    "HPC_SNC", "HPC_SWC", "HPC_SPR", "HPC_SEFF",
    "HPT_SNP", "HPT_SWP", "HPT_SPR", "HPT_SEFF",
    "LPT_SNP", "LPT_SWP", "LPT_SPR", "LPT_SEFF",
    # losses and efficiencies
    "BURN_EFF", "BURN_DP", "LHV", "MECH_LP", "MECH_HP", "BYP_DP", "CORE_DP",
    "AB_DP", "AB_EFF", "NOZ_CV",
    # areas fixed at design [m^2]
    "A6C", "A16", "A6",
    # design values used to normalise residuals and unknowns
    "D_N1", "D_N2", "D_W2", "D_WCORE", "D_W4", "D_W45", "D_W7", "D_PFAN", "D_PHPC",
    "D_PS6C", "D_T4", "D_FN", "D_WF", "D_A8", "D_BPR", "D_RFAN", "D_RHPC", "D_PRHPT", "D_PRLPT",
    # rotor inertias [kg m^2]
    "J_LP", "J_HP",
    # map stall lines
    "FAN_RSTALL", "HPC_RSTALL",
]
for _i, _n in enumerate(_P):
    globals()["P_" + _n] = _i
N_PRM = len(_P)
PRM_NAMES = tuple(_P)

# ---------------------------------------------------------------- stations in ``out``
STATIONS = ("0", "2", "21", "13", "16", "3", "4", "45", "5", "6c", "6", "7", "8")
(S0, S2, S21, S13, S16, S3, S4, S45, S5, S6C, S6, S7, S8) = range(len(STATIONS))
N_STATIONS = len(STATIONS)
# per station: W [kg/s], Pt [Pa], Tt [K], FAR [-]
SW, SPT, STT, SFAR = range(4)
N_SV = 4

# ---------------------------------------------------------------- scalar outputs in ``out``
# residuals first (normalised), in this order
RESIDUAL_NAMES = ("hpc_flow", "hpt_flow", "lpt_flow", "mixer_ps", "nozzle_flow", "lp_power", "hp_power")
N_RES = 7
_O = list("R_" + n.upper() for n in RESIDUAL_NAMES) + [
    "FN", "FG", "RAM_DRAG", "WF", "A8", "WFAB", "TSFC", "BPR", "N1", "N2",
    "FAN_PR", "FAN_EFF", "FAN_NC", "FAN_RLINE", "FAN_SM", "FAN_WC", "FAN_PWR",
    "HPC_PR", "HPC_EFF", "HPC_NC", "HPC_RLINE", "HPC_SM", "HPC_WC", "HPC_PWR",
    "HPT_PR", "HPT_EFF", "HPT_NP", "HPT_PWR", "HPT_WMAP",
    "LPT_PR", "LPT_EFF", "LPT_NP", "LPT_PWR", "LPT_WMAP",
    "LP_NET_PWR", "HP_NET_PWR", "LP_TORQUE", "HP_TORQUE",
    "PS6C", "PS16", "M6C", "M16", "M6", "PS6", "V6C", "V16", "V6", "PS8", "V8", "NOZ_CHOKED",
    "W8_CAP",
    "OFF_FAN", "OFF_HPC", "OFF_HPT", "OFF_LPT", "OFF_MIX", "T_RANGE",
]
for _i, _n in enumerate(_O):
    globals()["O_" + _n] = _i
O_STATIONS = len(_O)
N_OUT = O_STATIONS + N_STATIONS * N_SV
OUT_NAMES = tuple(_O)


def station_slot(station: int, var: int) -> int:
    """Index in ``out`` of variable ``var`` (SW, SPT, STT, SFAR) of station index ``station``."""
    return O_STATIONS + station * N_SV + var


def station_dict(out, s: str) -> dict:
    """Pt [Pa], Tt [K], W [kg/s], FAR [-] of station ``s`` ('2', '21', ..., '6c', '8') of an
    output vector."""
    if s not in STATIONS:
        raise KeyError(f"unknown station {s!r} (stations: {', '.join(STATIONS)})")
    i = STATIONS.index(s)
    return {"Pt_Pa": float(out[station_slot(i, SPT)]), "Tt_K": float(out[station_slot(i, STT)]),
            "W_kg_s": float(out[station_slot(i, SW)]), "FAR": float(out[station_slot(i, SFAR)])}


# ---------------------------------------------------------------- matching unknowns (full set)
UNKNOWN_NAMES = ("N1", "N2", "fan_rline", "BPR", "hpc_rline", "hpt_pr", "lpt_pr", "Wf")
X_N1, X_N2, X_RFAN, X_BPR, X_RHPC, X_PRHPT, X_PRLPT, X_WF = range(8)
N_X = 8

# engine inputs vector
U_WF, U_A8, U_WFAB = range(3)
N_U = 3
