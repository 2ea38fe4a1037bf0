"""An extended Kalman filter on the nonlinear onboard model (study B5: a state-of-the-art
comparison for the paper's two filters).

The state is the onboard model's own: its spool speeds N1, N2 and the tuners (random walks). The
nonlinear model propagates it over the sample with the engine's inputs and predicts the sensors;
the normalized innovation e = (y - y_model) / y_model corrects it with the a-posteriori gain L of
a discrete Kalman filter (:func:`~turbotrack.estimation.design.ktf_gain_discrete`, the paper's
Q and R) designed on the model linearized at the filter's current operating point (its inputs,
flight condition and tuner estimates), redesigned every ``relin_s`` seconds: a constant-gain EKF
between redesigns (after Kobayashi, Simon and Litt 2005, the paper's reference [3]). Because it
corrects the nonlinear model with its own innovation, a persistent sensor error keeps moving the
tuners (as the CTF's integral does) and no design-point bias is left; because of the paper's
small Q it is about as slow as the KTF.

Its thrust std (``Fn_std_<name>``): by default (``thrust_std = "fleet"``) its gain design's
covariance, ``sqrt(cz P+ cz')`` (the a-posteriori covariance of [dN, tuners] from the paper's Q
and R, cz the thrust's row of the linear model), combined in quadrature with the model-form term
measured on the benchmark's dev split (:func:`.calibration.model_form_std`, the KTF's and CTF's
term, its entry of kind ``EKF``): ``sqrt(cz P+ cz' + s_mf^2)``; both are recomputed at each gain
redesign (the term by the regime of the redesign's operating point) and compiled as the constant
relative std ``fn_std_rel`` the per-sample step reports |F| x. ``"prior"``: the covariance's
alone (release 0.3's; the name the other filters use for leaving the term out).
"""

from __future__ import annotations


import numpy as np

from . import calibration
from . import layout as L
from .schema import Setting
from .base import DEFAULT_TUNERS, OnboardModel, TrackingFilter, register
from .design import ktf_augmented, ktf_gain_discrete
from ..errors import InputError, TurbotrackError
from ..sensors import DEFAULT_SENSORS
from ..linear import linearize

PAPER_Q = 0.002**2
PAPER_R = 0.002**2
#: where the EKF's thrust std comes from: its covariance plus the model-form term, or the
#: covariance alone
EKF_THRUST_STD = ("fleet", "prior")


@register("EKF")
class ExtendedKalmanFilter(TrackingFilter):
    """EKF on the nonlinear onboard model (one model).

    Parameters (besides those of :class:`TrackingFilter`): ``Q`` (scalar times I, or a matrix
    over [N1, N2, tuners]), ``R`` (scalar or matrix), ``relin_s`` [s] the redesign interval
    (0: keep the gain of ``point``), ``bounds`` of the tuners, ``thrust_std`` "fleet" |
    "prior" (see the module docstring).
    """

    settings = {
        "bounds": Setting("bounds", -0.5, 0.5, "-", default=(-0.2, 0.2), field="bounds"),
        "relin_s": Setting("float", 0.0, 3600.0, "s", field="relin_s", doc="gain redesigns"),
        "q": Setting("float", 0.0, 1e12, "-", lo_open=True, arg="Q", field="q"),
        "r": Setting("float", 0.0, 1e12, "-", lo_open=True, arg="R", field="r"),
        "thrust_std": Setting("choice", choices=EKF_THRUST_STD, doc="Fn_std from"),
    }

    def __init__(
        self,
        engine,
        point=None,
        *,
        tuners=DEFAULT_TUNERS,
        sensors=DEFAULT_SENSORS,
        Q=PAPER_Q,
        R=PAPER_R,
        relin_s=1.0,
        bounds=(-0.2, 0.2),
        thrust_std="fleet",
        dt=0.02,
        diverge_limit=0.05,
        name=None,
        start=None,
        **faults,
    ):
        if thrust_std not in EKF_THRUST_STD:
            raise InputError(f"thrust_std = {thrust_std!r}: use {' or '.join(EKF_THRUST_STD)}")
        super().__init__(
            engine,
            point,
            tuners=tuners,
            sensors=sensors,
            dt=dt,
            diverge_limit=diverge_limit,
            name=name,
            start=start,
            **faults,
        )
        if not self.tuner_set.is_named:
            raise InputError("the EKF takes named tuners (health parameters) only")
        n, p, m = len(engine.arch.shafts), len(self.tuner_names), len(self.sensor_names)
        self.Q = np.eye(n + p) * Q if np.isscalar(Q) else np.asarray(Q, float)
        self.R = np.eye(m) * R if np.isscalar(R) else np.asarray(R, float)
        if not (isinstance(relin_s, (int, float)) and 0.0 <= relin_s <= 3600.0):
            raise InputError(f"relin_s = {relin_s!r} must be in [0, 3600] s")
        self.relin_s = float(relin_s)
        self.lo, self.hi = bounds
        self.onboard = OnboardModel(engine, self.start, self.tuner_set, self.sensor_names, dt)
        self.redesigns = 0
        self.redesign_failures = 0
        self.thrust_std_source = thrust_std
        self._design(self.point, self.start)
        self._pack(
            L.KIND_EKF,
            ints={L.EI_NA: n + p, L.EI_N: n, L.EI_ENG_A: 0, L.EI_NHP: len(self.onboard.sim.hp)},
            params={L.EP_K: self.L, L.EP_TM: self.onboard.tuners.matrix},
            state={L.ES_X: np.zeros(n + p)},
            models=[self.onboard.sim],
            slots=self.onboard.sensor_slots,
        )
        P = L.EST_PARAMS
        sc = self.table[0, L.EP_SCAL]
        self.params[sc + P.lo], self.params[sc + P.hi] = self.lo, self.hi
        self.params[sc + P.relin_s] = self.relin_s

    compiled_kind = L.KIND_EKF

    @property
    def eta(self) -> np.ndarray:
        """The tuner estimates of the filter's state (a view)."""
        n = int(self.table[0, L.EI_N])
        return self._block(L.ES_X, n + len(self.tuner_names))[n:]

    def redesign(self, u, flight) -> None:
        """The gain redesign the compiled update asked for, written where it reads the gain."""
        self._redesign(u, flight)
        L_ = np.asarray(self.L, dtype=np.float64)
        self._block(L.EP_K, L_.size, of=self.params)[:] = L_.ravel()
        self.params[self.table[0, L.EP_SCAL] + L.EST_PARAMS.fn_std_rel] = self._fn_std_rel

    def thrust_std_rel(self) -> float:
        """The thrust's relative std [-]: the gain design's covariance (the paper's Q, R) and,
        with ``thrust_std = "fleet"``, the model-form term, in quadrature (``std_parts``)."""
        return getattr(self, "_fn_std_rel", 0.0)

    def _design(self, point, at=None):
        """The gain and the thrust std designed at ``point``; ``at`` the operating point whose
        flight regime selects the model-form term (default ``point``)."""

        lm = linearize(
            self.engine,
            point,
            tuners=self.tuner_names,
            outputs=self.sensor_names,
            unmeasured=("Fn",),
            step=3e-5,
        )
        Abar, Cbar = ktf_augmented(lm.A, lm.G, lm.C, lm.H)
        self.L, _, Pp, self.eig_d = ktf_gain_discrete(Abar, Cbar, self.Q, self.R, self.dt)
        self.linear_model = lm
        # the a posteriori covariance of [dN, tuners], the thrust's relative std from it
        Ppost = Pp - self.L @ Cbar @ Pp
        cz = np.concatenate([lm.Cz[0], lm.M[0]])
        cov = float(np.sqrt(max(cz @ Ppost @ cz, 0.0)))
        if self.thrust_std_source == "prior":
            mf, src = 0.0, "left out (thrust_std = prior)"
        else:
            mf, src = calibration.model_form_std(
                self.engine, self.kind, self.sensor_names, point if at is None else at
            )
        self._fn_std_rel = float(np.hypot(cov, mf))
        self.std_parts = {"covariance": cov, "model_form": mf, "model_form_source": src}

    def _redesign(self, u, flight):
        """Redesign the gain at the current inputs, flight condition and tuner estimates."""
        health = {t: float(v) for t, v in zip(self.tuner_names, self.eta)}
        try:
            acts = dict(zip(self.engine.arch.actuator_names, u))
            wf = acts.pop(self.engine.arch.variables[self.engine.fuel_slot].name)
            p = self.engine.trim(flight[0], flight[1], flight[2], wf=wf, inputs=acts, health=health)
            self._design(p)
            self.redesigns += 1
        except (TurbotrackError, ValueError, np.linalg.LinAlgError):
            self.redesign_failures += 1  # keep the last gain

    @property
    def gains(self) -> dict:
        return {"L": self.L.copy()}
