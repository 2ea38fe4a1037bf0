"""Layout of the arrays the compiled sample loop reads and writes (shared by the packer,
:mod:`turbotrack.simulation.compiled`, and the kernel, :mod:`loop_kernel`): column indices,
offsets and return codes. The components' own arrays
are declared with their steps (sensors, control, actuators, the results row, the transient
buffer's offsets :data:`FBO`)."""

from ..control.baseline import ACTIVE_NAMES
from ..engine.transient import EF, EN, FBO  # noqa: F401 - re-exported
from ..estimation.layout import *  # noqa: F403 - the estimators' tables, re-exported
from ..estimation.layout import OK
from ..layouts import declare

# ------------------------------------------------------------------ return codes
# (OK and the estimators' ERR_EST_MODEL 3, ERR_EST_NONFINITE 4, ERR_EST_DIVERGED 5,
# ERR_EST_KIND 10: estimation)
ERR_SENSOR_TRUE = 1  # info: sensor, value
ERR_SENSOR_OUT = 2  # info: sensor
ERR_THRUST_SIGNAL = 6  # info: value
ERR_INPUT = 7  # info: which (0 wf, 1 a8, 2 wfab), value, kind (0 bad value, 1 no such actuator)
ERR_HEALTH = 8
ERR_ENGINE = 9  # info: status (6 surge: compressor index in info[2])

# ------------------------------------------------------------------ per-sample tables
# per-sample time tables (TT columns): t, pla, alt, mach, theta, n1c demand, n1 cap, Fn demand,
# a8 command (nan: none), ab * r_ab, open-loop wf, open-loop a8
T_T, T_PLA, T_ALT, T_MACH, T_TH, T_DEM, T_CAP, T_FND, T_A8, T_ABR, T_WF, T_OA8 = range(12)
TT_W = 12
# per-sample ints (KT columns): flight key row set on the real engine, health row (-1 unchanged)
K_KEY, K_HP = range(2)

# ------------------------------------------------------------------ the run's misc ints (RI)
# fn_true out slot (truth[0]), thrust source estimator (-1: true), meas index of the control
# signals n1, n2, p3, t5, the number of actuators, has A8, has Wfab, actuator dynamics on; at
# RI_ACTS + w the actuator slot of command w (0 Wf, 1 A8, 2 Wfab; -1 none), at RI_ACTS + 3 + w
# whether that actuator may be 0 (not predicted)
RI_FN, RI_SRC, RI_N1, RI_N2, RI_P3, RI_T5, RI_NACT, RI_HASA8, RI_HASWFAB, RI_ACTDYN = range(10)
RI_ACTS = 10
RI_NONNEG = RI_ACTS + 3  # + w: whether actuator w may be 0
ACTIVE_OPEN = ACTIVE_NAMES.index("open loop")
assert OK == 0

# ------------------------------------------------------------------ what carries over, details
#: what carries over between blocks: the last step's iterations and evaluations, the flight-key
#: row of the real engine's last step, the rows recorded
RUN = declare("RUN", "iterations evaluations flight_row rows")
