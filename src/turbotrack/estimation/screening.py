"""The sensor-fault screening's settings, as data (every estimator takes them; the step is
:func:`turbotrack.estimation.kernels.screen`, compiled, one for every kind).

A sensor's deviation d = y / y_model - 1 is compared with its threshold, ``fault_sigma`` times
its innovation standard deviation (the variance the screening measures on the innovations, or
the filter's own S_rr where it has a covariance, whichever is larger), never below
``fault_limit``, plus a transient allowance: the error a sensor lag of ``fault_lag_s`` that the
onboard model does not know would make, ``|y_model - lag(y_model)| / y_model`` (a shorter lag
errs less, after a step or along a ramp). A throttle transient does not declare the
thermocouple failed, nor stop the filter (held out of the update, it has no innovation for the divergence guard); a
fault at a steady condition meets the bare threshold; a reading beyond its bare threshold but
within its allowance is held out of that update (not counted towards a fault). The screening
arms only once the filter has converged: at ``fault_arm_s`` at the earliest, and after every
|d| has stayed within ``fault_sigma * fault_limit`` for ``fault_window_s`` (the time constant
of the measured variance before arming; ten times it after). One sensor alone beyond its
threshold (every other within half of its own) is held out of the update and declared failed
after ``fault_persist_s`` (at once beyond the divergence limit); the tuner least observable
without it is then held at its value (fewer tuners: ``TrackingFilter.degrade_table``; the prior
filter holds none, its prior carries the estimate on the other sensors). A failed sensor within
its threshold for ``fault_readmit_s`` is re-admitted (0: never). For
:data:`~turbotrack.estimation.kernels.SHARE_S` after an engine move (the readings of two sensors
or more jumping in one sample against a model that stays steady, as after a health step) a
sensor alone beyond its threshold is not counted (the filter following the engine) and every
reading teaches the variances (the filter's misfit after the move is a new one). With the
paper's four sensors a health step jumps P3 alone; one reading jumping is a pending move for
:data:`~turbotrack.estimation.kernels.CONFIRM_S` (held out, not declared), confirmed once another
sensor's deviation responds beyond its noise and its model's own change (the engine's response),
else counted as a fault.

Two allowances: ``fault_lag_s`` (default 2 s: a thermocouple's lag, 0.5 s at design on
``reference-real`` and slower at low flow, with the actuator lags and the fast part of the soak
the onboard model leaves out) holds a reading out of the update in a fast transient;
``fault_soak_s`` (default 40 s: ``reference-real``'s slowest heat soak, which the lean and
informed onboard models leave out; ``fault_soak_frac`` of the change, per sensor, see below)
only widens the declaration threshold, so the tuners absorb the soak as they absorb any model
error, and a fault is declared at steady conditions. With an onboard model that has the heat soak (``full``),
``fault_soak_s = 0``. ``fault_arm_s = None`` (the constructor's) arms at the filter's own time
constant (:mod:`turbotrack.estimation.arming`; see :data:`AUTO` for why it is not the
default).

The allowances are not derived from what the onboard model leaves out (0 where it has every
dynamics of its definition): measured on the paper study, the ideal P5 (the real engine is the
model) then declares P3 and T5 failed in its PLA steps (KTF and CTF, open and closed loop,
from t = 6.1 s): the lag allowance also covers the filters' own transient errors (the KTF's
linear model, the CTF's tracking), which no onboard sensor model removes.

The heat-soak fraction is per sensor (:data:`SOAK_FRAC`; ``fault_soak_frac`` a number sets
every sensor's). Calibration (issue 21): realistic P5, quick and full, KTF and CTF, the real
engine ``reference-real`` with and without its ``heat_soak``; per sensor the largest, over
t >= 2.5 s, of (|d| - fault_limit - lag allowance) / base, base = |y_model - lag_40s(y_model)|
/ y_model (the soak allowance per unit fraction, from 2 s): the part of the residual d that
the bare threshold's floor and the sensor-lag allowance do not already cover. With the
informed onboard model and d the part the heat soak adds (d with the soak minus d without):
N1 0.020, N2 0.030, P3 0.005, T5 0.027 (the pressure soaks far less than the thermocouple per
unit of its change). With the lean onboard model and d itself (its model-form error after a
throttle step, which the lean model leaves to this allowance too; with or without the real
engine's soak it declares T5 failed below about 0.2): N1 0.035, N2 0.030, P3 0.027, T5 0.219.
The defaults: the larger of twice the first and the second, rounded up to 0.01 (N1 0.04, N2
0.06, P3 0.03), T5 the former single fraction 0.25 (above its 0.22). A sensor not in the
table keeps 0.25 (:data:`SOAK_FRAC_OTHER`). Since the informed onboard model has the nominal
heat soak, an onboard model with the effect ``heat_soak`` (informed, full) takes
:data:`SOAK_FRAC_SOAKED` instead: what is left is the serial's thermal scatter. Measured the
same way on 6 dev-split fleet engines (0-5, noise-free, sea level, PLA 70 -> 45 -> 70 -> 55 ->
70 over 24 s; KTF, CTF, CTF-opt, prior_ekf), d the part the thermal scatter adds (d with the
engine's soak scatter minus d with its nominal soak): no sensor needs any beyond the floor and
the sensor-lag allowance but the CTF's T5 (0.008): T5 0.02 (twice, rounded up), the others
0.01. Its effect is small (20 dev engines, faults suite, paper sensors; before: the lean
table, with the learning gate of kernels.LEARN_GATE still without its transient
exception): T5 +3 % bias missed by prior_ekf on 6 + 9 of 20 (sea level +
cruise; 6 + 10 before), the CTF 5 + 6 (6 + 6), CTF-opt 4 + 2 (5 + 2); no sensor declared in
the quick paper study. The misses left are mostly the noisiest engines' (0.5 % noise: a 3 %
bias is 6 noise stds, at a threshold of 5 plus the model's own misfit). With 0.25 for P3 a 4 % P3 bias 1.5 s after a
throttle step (tests/test_screening_sensors.py; informed onboard model, noise) is not declared
(its threshold is above 4 %); with P3's 0.03 (0.01 to 0.03; not 0.05) the CTF declares it in
0.02 s; the KTF (slower: it absorbs less of the step) only with neither allowance
(fault_lag_s 0 too).
"""

from __future__ import annotations

import numpy as np

from ..sensors import SensorError, resolve
from .schema import Setting

#: the screening's settings: key -> Setting (range, unit, default)
SCREENING = {
    "fault_limit": Setting(
        "float", 0.0, 0.5, "-", default=0.005, doc="smallest threshold (0: no screening)"
    ),
    "fault_sigma": Setting("float", 1.0, 50.0, "-", default=5.0, doc="threshold / innovation std"),
    "fault_persist_s": Setting("float", 0.0, 10.0, "s", default=0.06, doc="time to declare"),
    "fault_arm_s": Setting("float", 0.0, 600.0, "s", default=2.0, doc="earliest arming"),
    "fault_window_s": Setting(
        "float", 0.02, 60.0, "s", lo_open=False, default=0.5, doc="settling time, variance"
    ),
    "fault_readmit_s": Setting(
        "float", 0.0, 600.0, "s", default=2.0, doc="agreement to re-admit (0: never)"
    ),
    "fault_lag_s": Setting("float", 0.0, 10.0, "s", default=2.0, doc="sensor-lag allowance"),
    "fault_soak_s": Setting("float", 0.0, 300.0, "s", default=40.0, doc="heat-soak allowance"),
    "fault_soak_frac": Setting(
        "float", 0.0, 1.0, "-", default=None, doc="heat-soak fraction (default: per sensor)"
    ),
}

#: each sensor's default heat-soak fraction [-] (``fault_soak_frac`` not given): how much of a
#: reading's change the heat soak the onboard model lacks leaves in its residual, by sensor
#: name (aliases resolve: T46 is T5); measured on the realistic P5 (see the module)
SOAK_FRAC = {"N1": 0.04, "N2": 0.06, "P3": 0.03, "T5": 0.25}
#: each sensor's default heat-soak fraction [-] where the onboard model has the nominal heat
#: soak (effect ``heat_soak``: the informed and full models): what is left is the serial's
#: thermal scatter (``soak_scatter``, the soak constants +-20 %), measured on 6 dev-split fleet
#: engines (module docstring); a sensor not in it keeps SOAK_FRAC's
SOAK_FRAC_SOAKED = {"N1": 0.01, "N2": 0.01, "P3": 0.01, "T5": 0.02}
#: the fraction of a sensor not in SOAK_FRAC (not measured: the former single fraction)
SOAK_FRAC_OTHER = 0.25

#: the defaults, by key (None: derived from the filter, see AUTO)
SCREENING_DEFAULTS = {k: s.default for k, s in SCREENING.items()}
#: the settings that may be given as None (the estimator's constructor) to be derived:
#: fault_soak_frac (the default) per sensor from SOAK_FRAC (:func:`soak_fractions`);
#: fault_arm_s from the filter, the time constant of its innovation
#: (:func:`turbotrack.estimation.arming.arm_time_s`). Not the default: measured on the paper
#: study (issue 21), the lean KTF (arming at 11 s instead of 2 s) is then unarmed through P5's
#: first PLA steps, its lagged thermocouple readings are not held out, and its steady error
#: grows from 1.37 to 8.19 % (transient peak 5.3 to 17.7 %)
AUTO = ("fault_arm_s", "fault_soak_frac")
#: the earliest arming [s] of a filter without a linear innovation map (the prior filter, a
#: plug-in): the previous fixed default
ARM_FALLBACK_S = 2.0


def soak_fractions(names, arch=None, given=None) -> np.ndarray:
    """The heat-soak fraction [-] of each sensor of ``names`` (on the onboard engine of
    ``arch``, an Architecture; default the reference engine's): ``given`` (a number: every
    sensor) or, None, each sensor's default (:data:`SOAK_FRAC` by the sensor's output, or
    :data:`SOAK_FRAC_SOAKED` where ``arch`` has the effect ``heat_soak``;
    :data:`SOAK_FRAC_OTHER` for one neither names; a name of the table the engine lacks is
    skipped)."""
    if given is not None:
        return np.full(len(names), float(given))
    table = dict(SOAK_FRAC)
    if arch is not None and "heat_soak" in getattr(arch, "effects", ()):
        table.update(SOAK_FRAC_SOAKED)
    slots = {}
    for k, v in table.items():  # the table's sensors this engine has (a turbojet: no N1)
        try:
            slots[resolve(k, arch)[0]] = v
        except SensorError:
            continue
    return np.array([slots.get(resolve(n, arch)[0], SOAK_FRAC_OTHER) for n in names], float)


__all__ = [
    "SCREENING",
    "SCREENING_DEFAULTS",
    "AUTO",
    "ARM_FALLBACK_S",
    "SOAK_FRAC",
    "SOAK_FRAC_SOAKED",
    "SOAK_FRAC_OTHER",
    "soak_fractions",
]
