"""Layout of an estimator's compiled tables (:mod:`turbotrack.estimation.kernels`): its row of
the estimator table EI (int64; kind, sizes, the offsets of its blocks in the parameter array EP
and the state array ES), the scalar blocks, the return codes and the details of an error."""

from ..engine.stepping import INFO  # noqa: F401 - an error's details, re-exported
from ..layouts import declare

OK = 0
ERR_EST_MODEL = 3  # info: estimator, engine, status (tstep status, 6 surge: compressor)
ERR_EST_NONFINITE = 4  # info: estimator
ERR_EST_DIVERGED = 5  # info: estimator, sensor, worst
ERR_EST_KIND = (
    10  # an estimator of a kind the compiled copy leaves out (kind_flags); info: estimator
)
GROSS = 5.0  # an innovation beyond GROSS * diverge_limit stops the filter at once

# ------------------------------------------------------------------ estimator int table
KIND_KTF, KIND_CTF, KIND_EKF, KIND_LAW = 1, 2, 3, 4  # LAW: a plug-in's compiled law
KIND_PRIOR = 5  # the prior Kalman filter over all health parameters (estimation/prior_ekf.py)
KIND_LEARNED = 6  # the hybrid (a CTF + a learned correction) and the direct learned estimator
# (estimation/hybrid.py, direct.py; their model in the EP_LAW / ES_LAW blocks,
# estimation/learned_kernel.py)
#: the kinds kernels.est_step compiles only where asked (its ekf, prior, learned, law arguments)
OPTIONAL_KINDS = (KIND_EKF, KIND_PRIOR, KIND_LEARNED, KIND_LAW)


def kind_flags(kinds) -> tuple:
    """est_step's (ekf, prior, learned, law) arguments for estimators of ``kinds``: 1 for each
    kind among them, None for the others (numba then leaves their updates out of the compiled
    copy; one copy per set of those kinds, the KTF and the CTF in all)."""
    kinds = {int(k) for k in kinds}
    return tuple(1 if k in kinds else None for k in OPTIONAL_KINDS)


#: the kind flags of an estimator of one kind (the Python path's est_step, every sample)
KIND_FLAGS = {k: kind_flags((k,)) for k in (KIND_KTF, KIND_CTF) + OPTIONAL_KINDS}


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
    EP_LAW,  # a compiled law's own parameters [EI_NLP]
) = range(11, 21)
# estimator state (float, absolute offsets in ES at these EI columns): scalars (t, thrust,
# any_failed, any_held, any_over, xi_prev set, time since the EKF's last redesign, time beyond
# the divergence limit), tuners [p],
# innovation [m], failed [m], held [m], over_s [m], xhat / eta / [N, eta] [na], xi [n],
# xi_prev [n], scratch
# a compiled law's own state [EI_NLS]
(ES_SCAL, ES_TUN, ES_INN, ES_FAIL, ES_HELD, ES_OVER, ES_X, ES_XI, ES_XIP, ES_SCR, ES_LAW) = range(
    21, 32
)
EI_NLP, EI_NLS, EI_LAW = 32, 33, 34  # a law's parameter and state sizes, its cfunc's address
# the screening's blocks (every kind): EP_DROP [m] the tuner held when sensor r is declared
# failed (-1: none), ES_SIG [12m + 5] the innovation variances it measures, the transient
# allowances and lagged model outputs (sensor lag, heat soak), the divergence guard's
# sensor-lag allowance from the measurements and their lagged values, the engine-move
# detection's last readings, model outputs, the variances of d's sample-to-sample change and
# the end of the window after the last move, a jump awaiting confirmation and a pending
# one-reading move (its sensor, time, response, the deviations and model outputs before it;
# kernels._moves), ES_AGR [m] how long a failed sensor has agreed again [s], ES_FRZ [p] the
# values of held tuners (NaN: free); the prior filter's covariance ES_COV [nz, nz]
EP_DROP, ES_SIG, ES_AGR, ES_FRZ, ES_COV = 35, 36, 37, 38, 39
# the onboard sensor models (every kind): EP_SLAG [m, SENSOR] the nominal sensors (their lags:
# sensors.nominal_table), ES_LAGY [2m] their lag states (sensors.SENSOR_STATE; NaN: unlagged
# or not started) on the model at EI_ENG_A, then on the one at EI_ENG_B
EP_SLAG, ES_LAGY = 40, 41
# the screening's per-sensor heat-soak fractions: EP_SOAK [m] (screening.soak_fractions)
EP_SOAK = 42
EI_COLS = 43
#: the columns of EI holding offsets into EP, into ES, into the engine list, into ESN
EP_COLS = (
    EP_SCAL,
    EP_PHI,
    EP_GAM,
    EP_CBAR,
    EP_CZ,
    EP_K,
    EP_KX,
    EP_TM,
    EP_X0,
    EP_LAW,
    EP_DROP,
    EP_SLAG,
    EP_SOAK,
)
ES_COLS = (
    ES_SCAL,
    ES_TUN,
    ES_INN,
    ES_FAIL,
    ES_HELD,
    ES_OVER,
    ES_X,
    ES_XI,
    ES_XIP,
    ES_SCR,
    ES_LAW,
    ES_SIG,
    ES_AGR,
    ES_FRZ,
    ES_COV,
    ES_LAGY,
)
ENG_COLS = (EI_ENG_A, EI_ENG_B)
#: an estimator's scalar parameters (at EP_SCAL)
#: (the screening's, estimation/screening.py: fault_limit [-] 0 disables it, else the smallest
#: threshold; fault_sigma k; fault_persist_s; fault_arm_s the earliest arming; fault_window_s
#: the time constant of the measured innovation variance and how long the innovations must stay
#: within their thresholds before arming; fault_readmit_s how long a failed sensor must agree
#: again, 0 never; fault_lag_s, fault_soak_s the unknown dynamics the transient allowances
#: cover (the soak's fraction per sensor: the EP_SOAK block); fn_std_rel
#: a constant relative thrust std (KTF, EKF: their design covariance; 0 none))
EST_PARAMS = declare(
    "EST_PARAMS",
    "dt diverge_limit fault_limit fault_persist_s lo hi relin_s diverge_persist_s "
    "fault_sigma fault_arm_s fault_window_s fault_readmit_s fault_lag_s fault_soak_s "
    "fn_std_rel",
)
#: its scalar state (at ES_SCAL): ... fn_std the thrust std [N] (NaN: none), armed (1: the
#: screening is armed), settled_s how long every innovation has been within its threshold
EST_SCALARS = declare(
    "EST_SCALARS",
    "t thrust any_failed any_held any_over xi_set since diverge_s fn_std armed settled_s "
    "diverge_raw_s",
)


#: an EKF's request for a gain redesign: asked (1/0), the flight-key row, the inputs u
REDESIGN = declare("REDESIGN", "asked flight_row u")
#: a sensor declared failed or re-admitted (the EVENTS rows): estimator, time [s], sensor,
#: deviation, gross (EVENT_PERSISTENT, EVENT_GROSS, EVENT_READMITTED)
FAULT_EVENT = declare("FAULT_EVENT", "estimator time sensor deviation gross")
EVENT_PERSISTENT, EVENT_GROSS, EVENT_READMITTED = 0.0, 1.0, 2.0
SCREENING_EVENTS = ("persistent", "gross", "readmitted")
