"""Layout of the arrays the compiled sample loop reads and writes (shared by the packer,
:mod:`turbotrack.simulation.compiled`, and the kernels, :mod:`loop_kernel` and
:mod:`loop_estimators`): column indices, offsets and return codes."""

# ------------------------------------------------------------------ return codes
OK = 0
ERR_SENSOR_TRUE = 1  # info: sensor, value
ERR_SENSOR_OUT = 2  # info: sensor
ERR_EST_MODEL = 3  # info: estimator, engine, status (tstep status, 6 surge: compressor)
ERR_EST_NONFINITE = 4  # info: estimator
ERR_EST_DIVERGED = 5  # info: estimator, sensor, worst
ERR_THRUST_SIGNAL = 6  # info: value
ERR_INPUT = 7  # info: which (0 wf, 1 a8, 2 wfab), value, kind (0 bad value, 1 no such actuator)
ERR_HEALTH = 8
ERR_ENGINE = 9  # info: status (6 surge: compressor index in info[2])

# ------------------------------------------------------------------ engine table (int64, per engine)
# EN_FB, EN_NFB, EN_MB, EN_NMB, EN_TAB, EN_NTAB, EN_IX, EN_NIX, EN_SUBSTEPS, EN_MAXIT,
# EN_SOAK (offset into ETAB of (so, tg, tau) triples), EN_NSOAK, EN_SURGE (offset into ETAB of
# Rline out slots; stall lines in ESTALL at the same offset), EN_NSURGE, EN_FN (out slot of Fn)
EN_W = 16
# engine floats (per engine): dt, tol, t, key alt, key mach, key dT
EF_W = 6

# ------------------------------------------------------------------ estimator int table
KIND_KTF, KIND_CTF, KIND_EKF = 1, 2, 3
(
    EI_KIND,
    EI_M,
    EI_P,
    EI_NA,  # KTF: augmented state size; CTF: n (design model states); EKF: shafts + tuners
    EI_N,  # design model states (KTF, CTF); EKF: shafts
    EI_ENG_A,  # KTF: the nominal model; CTF, EKF: the onboard model
    EI_ENG_B,  # KTF indirect: the onboard model; else -1
    EI_MODE,  # KTF 0 indirect 1 direct; CTF 0 internal 1 model
    EI_DESIGN,  # KTF 0 continuous 1 discrete
    EI_NHP,
    EI_SENS,  # offset in ESN of the m meas indices, then the m out slots of the model
) = range(11)
# estimator float parameters: offsets of each block in EP (absolute), at these EI columns
(
    EP_SCAL,  # dt, diverge_limit, fault_limit, fault_persist_s, lo, hi, relin_s (EKF),
    # diverge_persist_s
    EP_PHI,  # KTF Phi / Phi_p [na, na]; CTF Phi [n, n]
    EP_GAM,  # KTF Gamma [na, m]; CTF Gam [n, p]
    EP_CBAR,  # KTF Cbar [m, na]
    EP_CZ,  # KTF Czbar row 0 [na]
    EP_K,  # KTF discrete K [na, m]; CTF Ke [p, m]; EKF L [na, m]
    EP_KX,  # CTF Kx [p, n]
    EP_TM,  # tuners matrix [nhp, p]
    EP_X0,  # CTF model state: x0 [n]
) = range(11, 20)
# estimator state (float, absolute offsets in ES at these EI columns): scalars (t, thrust,
# any_failed, any_held, any_over, xi_prev set, time since the EKF's last redesign, time beyond
# the divergence limit), tuners [p],
# innovation [m], failed [m], held [m], over_s [m], xhat / eta / [N, eta] [na], xi [n],
# xi_prev [n], scratch
(ES_SCAL, ES_TUN, ES_INN, ES_FAIL, ES_HELD, ES_OVER, ES_X, ES_XI, ES_XIP, ES_SCR) = range(20, 30)
EI_COLS = 30

# ------------------------------------------------------------------ control
# CP (floats): mode (0 open loop, 1 speed, 2 thrust), realistic (1/0), kp, ki, kp_lim, ki_lim,
# kp_t5, N1d, N2d, T5d, Fnd, n2_max, t5_max, wf_floor, e_clip, lim_band, k_dec, k_acc,
# scale gain min(1, dt / SCALE_TAU), dt, then the Wf/P3 schedule's n grid points and n ratios
C_MODE, C_REAL, C_KP, C_KI, C_KPL, C_KIL, C_KPT5, C_N1D, C_N2D, C_T5D, C_FND = range(11)
C_N2MAX, C_T5MAX, C_FLOOR, C_ECLIP, C_BAND, C_KDEC, C_KACC, C_SGAIN, C_DT, C_NS = range(11, 21)
C_XS = 21
# CS (floats): wf, scale, e, e2, e5, have_prev, N1c_demand, N1c, Fn_demand, active code
CS_WF, CS_SCALE, CS_E, CS_E2, CS_E5, CS_HAVE, CS_DEM, CS_N1C, CS_FND, CS_ACTIVE = range(10)
# per-sample time tables (TT columns): t, pla, alt, mach, theta, n1c demand, n1 cap, Fn demand,
# a8 command (nan: none), ab * r_ab, open-loop wf, open-loop a8
T_T, T_PLA, T_ALT, T_MACH, T_TH, T_DEM, T_CAP, T_FND, T_A8, T_ABR, T_WF, T_OA8 = range(12)
TT_W = 12
# per-sample ints (KT columns): flight key row set on the real engine, health row (-1 unchanged)
K_KEY, K_HP = range(2)

# ------------------------------------------------------------------ sensors
# SP (floats, per sensor row): slot, lag_s, flow slot (-1), flow ref, exponent, noise code
# (0 none, 1 gaussian, 2 uniform), amplitude, quantum
SP_W = 8
# faults (floats, per row): sensor, kind (0 bias, 1 drift, 2 stuck, 3 dropout), t_s, value,
# duration, stuck set (state), stuck value (state)
SF_W = 7
# the run's misc ints (RI): fn_true out slot (truth[0]), thrust source estimator (-1: true),
# meas index of the control signals n1, n2, p3, t5, the number of actuators, has A8, has Wfab,
# actuator dynamics on; at RI_ACTS + w the actuator slot of command w (0 Wf, 1 A8, 2 Wfab; -1
# none), at RI_ACTS + 3 + w whether that actuator may be 0 (not predicted)
RI_FN, RI_SRC, RI_N1, RI_N2, RI_P3, RI_T5, RI_NACT, RI_HASA8, RI_HASWFAB, RI_ACTDYN = range(10)
RI_ACTS = 10
# actuator dynamics (AD floats): fuel tau, fuel rate (nan: none), Wf design, a8 tau, a8 rate,
# A8 design (0: none), wf position, a8 position (nan: none)
ACTIVE_OPEN = 6
