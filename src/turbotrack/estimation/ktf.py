"""The Kalman tracking filter (paper section 2).

Designed once at an operating point (the design point by default) from our own linearization:
the augmented model of eq. (3) with the tuners as constant states, the continuous steady-state
Kalman gain from Q, R (the paper's Q = 0.002^2 I6, R = 0.002^2 I4 by default), discretized by the
zero-order hold for the sample (``design="continuous"``, see
:func:`~turbotrack.estimation.design.discretize_filter`) or designed in discrete time
(``design="discrete"``).

A nominal (healthy) nonlinear model runs with the engine's inputs; the filter is driven by the
normalized difference r = (y_engine - y_nominal) / y_nominal. Estimation modes:

- ``"indirect"`` (default, the paper's simulations): the estimated tuners set the health of an
  onboard nonlinear model, whose thrust is the estimate (two models run: nominal and onboard);
- ``"direct"``: thrust from the augmented model's unmeasured-output rows,
  F = F_nominal (1 + Cz_bar xhat).

Its thrust standard deviation (``Fn_std_<name>``): by default (``thrust_std = "fleet"``) the
calibrated one of :mod:`turbotrack.estimation.calibration` (the steady error of its tuners under the
fleet prior plus its response to the sensor noise, and the model-form term measured on the
benchmark's dev split); ``"prior"``: without the model-form term; ``"design"``: that of its
design covariance, sqrt(cz P cz') from Q and R (release 0.3's, not calibrated).

``kind = "KTF-opt"`` (:class:`OptimalKTF`): the same filter with the optimal tuners of the fleet
prior (:func:`~turbotrack.estimation.tuners.fleet_optimal_tuners`) designed at its ``point``.
"""

from __future__ import annotations

import numpy as np

from . import layout as L
from .schema import Setting
from .base import DEFAULT_TUNERS, OnboardModel, TrackingFilter, register
from .tuners import (
    Tuners,
    fleet_optimal_tuners,
    fleet_prior_design,
    linear_model_for,
    start_design,
)
from . import calibration
from .design import discretize_filter, ktf_augmented, ktf_gain, ktf_gain_discrete
from ..sensors import DEFAULT_SENSORS
from ..errors import EstimatorError, InputError

PAPER_Q = 0.002**2
PAPER_R = 0.002**2
#: where the KTF's thrust std comes from: the fleet prior (calibrated) or its design covariance
KTF_THRUST_STD = ("fleet", "design", "prior")


class KTFCore:
    """The linear part of the KTF, independent of what produces the residual.

    xhat[k+1] = Phi xhat[k] + Gamma r[k]  (continuous design, ZOH) or the discrete
    predictor-corrector (discrete design). State [dx (n), eta (p)], normalized units.
    """

    def __init__(self, A, G, C, H, Cz, M, Q, R, dt, design="continuous", gain=None):
        self.Abar, self.Cbar = ktf_augmented(A, G, C, H)
        self.Czbar = np.hstack([np.atleast_2d(Cz), np.atleast_2d(M)])
        self.n = np.atleast_2d(A).shape[0]
        self.design = design
        if design not in ("continuous", "discrete"):
            raise InputError(f"design = {design!r}: use 'continuous' or 'discrete'")
        if gain is not None:
            self._given_gain(gain, dt)
        elif design == "continuous":
            self.K, self.P, self.eig_c = ktf_gain(self.Abar, self.Cbar, Q, R)
            self.Phi, self.Gamma = discretize_filter(self.Abar, self.Cbar, self.K, dt)
        else:
            self.K, self.Phi_p, self.P, _ = ktf_gain_discrete(self.Abar, self.Cbar, Q, R, dt)
            self.eig_c = None
        self.xhat = np.zeros(self.Abar.shape[0])
        self.innovation = np.zeros(self.Cbar.shape[0])

    def _given_gain(self, gain, dt):
        """Use a given gain (e.g. exported to MATLAB, redesigned there, read back): the
        continuous Kalman gain Kf (``design="continuous"``) or the discrete a posteriori gain L
        (``design="discrete"``), shape [states + tuners, sensors]."""
        from scipy.linalg import expm

        shape = (self.Abar.shape[0], self.Cbar.shape[0])
        try:
            K = np.array(gain, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"gain: expected a {shape[0]}x{shape[1]} matrix of numbers") from None
        if K.shape != shape or not np.isfinite(K).all():
            raise InputError(
                f"gain: expected a finite {shape[0]}x{shape[1]} matrix (states + tuners by "
                f"sensors), got shape {K.shape}"
            )
        self.K, self.P = K, None
        if self.design == "continuous":
            self.eig_c = np.linalg.eigvals(self.Abar - K @ self.Cbar)
            self.Phi, self.Gamma = discretize_filter(self.Abar, self.Cbar, K, dt)
        else:
            self.Phi_p, self.eig_c = expm(self.Abar * dt), None

    @property
    def eig_discrete(self):
        if self.design == "continuous":
            return np.linalg.eigvals(self.Phi)
        n = self.Abar.shape[0]
        return np.linalg.eigvals((np.eye(n) - self.K @ self.Cbar) @ self.Phi_p)

    def update(self, r):
        """One sample with the normalized residual r; returns xhat after the update."""
        self.innovation = r - self.Cbar @ self.xhat
        if self.design == "continuous":
            self.xhat = self.Phi @ self.xhat + self.Gamma @ r
        else:
            xpost = self.xhat + self.K @ self.innovation
            self.xhat = self.Phi_p @ xpost
        return self.xhat

    @property
    def tuners(self):
        return self.xhat[self.n :]

    @property
    def z(self):
        """Normalized unmeasured outputs (thrust first) of the augmented model."""
        return self.Czbar @ self.xhat


@register("KTF")
class KalmanTrackingFilter(TrackingFilter):
    """KTF on the nonlinear onboard model.

    Parameters (besides those of :class:`TrackingFilter`): ``Q`` [6x6] or scalar (times I),
    ``R`` [4x4] or scalar, ``mode`` 'indirect' | 'direct', ``design`` 'continuous' | 'discrete',
    ``linear_model`` a :class:`~turbotrack.linear.LinearModel` to design from (default: our own
    linearization at ``point``, with the chosen tuners and sensors), ``gain`` a given filter
    gain instead of the design from Q and R (the continuous Kalman gain, or with
    ``design="discrete"`` the discrete one; [states + tuners, sensors], e.g. ``K`` of a .mat
    file written by :func:`turbotrack.linear.interop.save_filter_gains`), ``thrust_std``
    "fleet" | "design" (see the module docstring), ``prior`` the fleet prior of the calibrated
    std (a dict of :func:`~turbotrack.benchmark.prior.load_prior`, a path, or None: the
    packaged one).
    """

    settings = {
        "mode": Setting("choice", choices=("indirect", "direct"), field="mode", doc="thrust from"),
        "design": Setting("choice", choices=("continuous", "discrete"), field="design"),
        "q": Setting("float", 0.0, 1e12, "-", lo_open=True, arg="Q", field="q"),
        "r": Setting("float", 0.0, 1e12, "-", lo_open=True, arg="R", field="r"),
        "thrust_std": Setting("choice", choices=KTF_THRUST_STD, doc="Fn_std from"),
    }
    takes_optimal_tuners = True

    def __init__(
        self,
        engine,
        point=None,
        *,
        tuners=DEFAULT_TUNERS,
        sensors=DEFAULT_SENSORS,
        Q=PAPER_Q,
        R=PAPER_R,
        mode="indirect",
        design="continuous",
        linear_model=None,
        gain=None,
        thrust_std="fleet",
        prior=None,
        dt=0.02,
        diverge_limit=0.05,
        name=None,
        start=None,
        **faults,
    ):
        if thrust_std not in KTF_THRUST_STD:
            raise InputError(f"thrust_std = {thrust_std!r}: use {' or '.join(KTF_THRUST_STD)}")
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
        if mode not in ("indirect", "direct"):
            raise InputError(f"mode = {mode!r}: use 'indirect' or 'direct'")
        lm = linear_model or linear_model_for(engine, self.point, self.tuner_set, self.sensor_names)
        self.linear_model = lm
        n, p, m = lm.A.shape[0], len(self.tuner_names), len(self.sensor_names)
        Q = np.eye(n + p) * Q if np.isscalar(Q) else np.asarray(Q, float)
        R = np.eye(m) * R if np.isscalar(R) else np.asarray(R, float)
        self.Q, self.R = Q, R
        self.core = KTFCore(lm.A, lm.G, lm.C, lm.H, lm.Cz[:1], lm.M[:1], Q, R, dt, design, gain)
        self.mode = mode
        self.nominal = OnboardModel(engine, self.start, self.tuner_set, self.sensor_names, dt)
        self.onboard = (
            OnboardModel(engine, self.start, self.tuner_set, self.sensor_names, dt)
            if mode == "indirect"
            else None
        )
        self.thrust_std_source = thrust_std
        self._std_rel = self._calibrated_std(prior) if thrust_std in ("fleet", "prior") else None

        c = self.core
        na = c.Abar.shape[0]
        models = [self.nominal.sim] + ([self.onboard.sim] if self.onboard is not None else [])
        discrete = c.design == "discrete"
        self._pack(
            L.KIND_KTF,
            ints={
                L.EI_NA: na,
                L.EI_N: c.n,
                L.EI_MODE: int(mode == "direct"),
                L.EI_DESIGN: int(discrete),
                L.EI_ENG_A: 0,
                L.EI_ENG_B: 1 if self.onboard is not None else -1,
                L.EI_NHP: len(self.nominal.sim.hp),
            },
            params={
                L.EP_PHI: c.Phi_p if discrete else c.Phi,
                L.EP_GAM: [0.0] if discrete else c.Gamma,
                L.EP_CBAR: c.Cbar,
                L.EP_CZ: c.Czbar[0],
                L.EP_K: c.K,
                L.EP_TM: (self.onboard or self.nominal).tuners.matrix,
            },
            state={L.ES_X: c.xhat},
            models=models,
            slots=self.nominal.sensor_slots,
        )

    compiled_kind = L.KIND_KTF

    def _bind(self):
        """The core's state and innovation are views of the compiled state."""
        if hasattr(self, "core") and self.table[0, L.EI_KIND] == L.KIND_KTF:
            self.core.xhat = self._block(L.ES_X, int(self.table[0, L.EI_NA]))
            self.core.innovation = self._innovation

    def _calibrated_std(self, prior, design=None) -> float:
        """The calibrated relative thrust std at ``start`` (see
        :mod:`turbotrack.estimation.calibration`); ``design``: the fleet design of ``start``
        if already made."""
        fd = getattr(self, "fleet_design", None)  # an *-opt filter's, made at ``point``
        if design is None and fd is not None and self.start is self.point and self._fd_local:
            design = fd
        d = design or start_design(self.engine, self.start, self.sensor_names, prior)
        noise = calibration.ktf_noise_variance(
            self.core, self.linear_model, d.noise, self.dt, self.mode
        )
        G = calibration.ktf_steady_gain(self.core)
        mf, src = self._model_form()
        rel, self.std_parts = calibration.thrust_std(d, self.tuner_set.matrix, G, noise, mf)
        self.std_parts["model_form_source"] = src
        return rel

    def _model_form(self) -> tuple:
        """(std, source) of the measured model-form term (:func:`.calibration.model_form_std`;
        none with ``thrust_std = "prior"``)."""
        if self.thrust_std_source == "prior":
            return 0.0, "left out (thrust_std = prior)"
        return calibration.model_form_std(self.engine, self.kind, self.sensor_names, self.start)

    def thrust_std_rel(self) -> float:
        """The calibrated relative thrust std (``thrust_std = "fleet"``) or the design
        covariance's."""
        rel = getattr(self, "_std_rel", None)
        return super().thrust_std_rel() if rel is None else rel

    @property
    def gains(self) -> dict:
        g = {
            "K": self.core.K,
            "Phi": getattr(self.core, "Phi", None),
            "Gamma": getattr(self.core, "Gamma", None),
        }
        return {k: v.copy() for k, v in g.items() if v is not None}

    # model_outputs (TrackingFilter's, compiled): the onboard model's outputs (indirect), or
    # the nominal model's corrected by the augmented model, y_nom (1 + Cbar xhat) (direct)


def _own_tuners(kind, tuners):
    """An ``*-opt`` filter chooses its tuners: only the unset default is taken."""
    if tuners is None or (not isinstance(tuners, Tuners) and tuple(tuners) == DEFAULT_TUNERS):
        return
    raise EstimatorError(
        f"{kind}: its tuners are the fleet prior's optimal ones; do not set tuners"
    )


#: how the map-shape error enters the fleet prior of the optimal tuners (KTF-opt, CTF-opt)
MAP_SHAPE_SETTING = Setting("choice", choices=("local", "ignore"), doc="map shape in the prior")


@register("KTF-opt")
class OptimalKTF(KalmanTrackingFilter):
    """The KTF with the optimal tuners of the fleet prior at its ``point`` (one per sensor that
    sees the health: 4 with the paper's sensors, 7 with the production suite on the reference
    engines), :func:`~turbotrack.estimation.tuners.fleet_optimal_tuners`; ``prior`` as for
    the KTF, ``map_shape`` "local" | "ignore" (how the map-shape error enters the prior:
    :func:`~turbotrack.estimation.tuners.fleet_prior_design`). Everything else is the KTF's."""

    settings = {
        **KalmanTrackingFilter.settings,
        "map_shape": MAP_SHAPE_SETTING,
    }
    takes_optimal_tuners = False

    def __init__(
        self,
        engine,
        point=None,
        *,
        tuners=None,
        sensors=DEFAULT_SENSORS,
        prior=None,
        map_shape="local",
        **kw,
    ):
        self.fleet_design, sensors, opt = fleet_tuner_setup(
            self.kind, engine, point, tuners, sensors, prior, map_shape
        )
        self._fd_local = map_shape == "local"
        super().__init__(engine, point, tuners=opt, sensors=sensors, prior=prior, **kw)


def fleet_tuner_setup(kind, engine, point, tuners, sensors, prior, map_shape) -> tuple:
    """What an ``*-opt`` filter (KTF-opt, CTF-opt) is built from: (the fleet-prior design at
    ``point``, the sensor names, its optimal :class:`Tuners`); given tuners are refused."""
    _own_tuners(kind, tuners)
    p = engine.design_point if point is None else point
    sensors = _sensors_on(engine, sensors)
    design = fleet_prior_design(engine, p, sensors, prior, map_shape=map_shape)
    return design, sensors, fleet_optimal_tuners(design)


def _sensors_on(engine, sensors):
    """The sensor names as :class:`TrackingFilter` takes them (the defaults adapted to an
    engine that lacks them: its control signals)."""
    from ..control.baseline import control_signals

    sensors = tuple(sensors)
    if sensors == DEFAULT_SENSORS and not all(
        s in engine.arch.outputs or s in engine.arch.aliases for s in sensors
    ):
        return tuple(dict.fromkeys(control_signals(engine)))
    return sensors
