"""The controller tracking filter (paper section 3).

Tracking as output regulation: the tuners are the control inputs of the onboard model, the
sensor errors e = (y_engine - y_model) / y_model are regulated to zero by an augmented LQR with
integral action, designed from our own linearization at an operating point (the design point by
default): the plant (Ap, Bp, Cp, Dp) = (A, G, C, H) of the normalized linear model, the augmented
system on [d(dx_m)/dt; e] with Bbar = [Bp; -Dp], and ``d_eta = Ke int(e) + Kx dx_m`` (eq. 13).

Implementation at the sample dt (velocity form, so the Kx term acts on the change of the model
state and the integral holds the steady state):

    eta[k+1] = clip(eta[k] + dt Ke e[k] + Kx (xi[k] - xi[k-1]), bounds)

with xi the tuner-driven model state (see :class:`CTFCore` for why not the onboard model's raw
speeds). Clipping the tuner state itself is the anti-windup: the integral cannot run past a bound.

Choosing Q and R: Q weights [d(dx_m)/dt (n), e (m)], R the tuner rates. The error weight sets how
fast the onboard model is pulled onto the engine: the default ``Q = diag(1e-6 I2, 2e3 I4)``,
``R = I4`` gives a slowest closed-loop time constant of about 0.6 s (the paper's printed gains:
about 0.5 s) while the fastest pole stays below 40 rad/s, a small fraction of the 0.02 s sample's
Nyquist rate (see ``discrete_closed_loop_max_eig``). Raise q_e for faster tracking and more noise,
lower it for smoother tuners.

CTF-opt's weights: designed for the sensor noise
(:func:`~turbotrack.estimation.design.ctf_kalman_weights`): ``Qe = Rv^-1`` on the projected
errors (Rv the intensity of the sensor noise the filter expects) and ``R = Qw^-1`` (Qw its
tuners' prior covariance over ``health_s``), whose LQR is, quasi-static, the Kalman-Bucy filter
of the tuners as random walks: each tuner direction as fast as its signal-to-noise ratio allows.
The paper's one error weight made every direction fast (slowest time constant 0.5 s) and the
thrust estimate followed the noise.

Its thrust standard deviation (``Fn_std_<name>``; ``thrust_std = "fleet"``, the default): the CTF
has no covariance, but settled it is a linear estimator like the KTF (its integral action nulls
the errors its tuners can explain: ``S e = 0``), so its error under the fleet prior is known in
the same way, the steady part at the operating point's own gains plus its closed loop's response
to the sensor noise (:mod:`turbotrack.estimation.calibration`), and the model-form term measured
on the benchmark's dev split; ``"prior"``: without that term; ``"none"``: NaN (release 0.3's).
The untuned :class:`~turbotrack.estimation.open_model.OpenModel` reports none.

``kind = "CTF-opt"`` (:class:`OptimalCTF`): the same filter with the optimal tuners of the fleet
prior (:func:`~turbotrack.estimation.tuners.fleet_optimal_tuners`) designed at its ``point``.
"""

from __future__ import annotations

import numpy as np

from . import layout as L
from .schema import Setting
from .base import DEFAULT_TUNERS, OnboardModel, TrackingFilter, register
from .tuners import linear_model_for, start_design
from . import calibration
from .ktf import MAP_SHAPE_SETTING, fleet_tuner_setup
from .design import ctf_discrete_closed_loop, ctf_gains, ctf_kalman_weights, zoh
from ..sensors import DEFAULT_SENSORS
from ..errors import InputError
from ..benchmark.sensor_suites import sensor_error_std

DEFAULT_QE = 2.0e3
DEFAULT_QX = 1.0e-6
#: CTF-opt's error weight: its decoupled tuners (``Sy T = I``) move the sensors about 4 times as
#: much per unit as the paper's efficiencies, so 1/16 of the CTF's q_e gives the paper CTF's loop
#: speed (slowest time constant 0.48 s against 0.54 s, fastest pole 43 rad/s, reference engine)
OPT_QE = DEFAULT_QE / 16.0
#: CTF-opt's tuners' random walk: the time [s] in which it spreads over their prior covariance
HEALTH_S = 30.0
#: the CTF's thrust std: from the fleet prior (calibrated) or none (NaN)
CTF_THRUST_STD = ("fleet", "none", "prior")


class CTFCore:
    """The linear law of the CTF, independent of what produces the tracking error.

    ``eta[k+1] = clip(eta[k] + dt Ke e[k] + Kx (xi[k] - xi[k-1]), bounds)``. What ``xi`` is, the
    state deviation the Kx term acts on, is the ``state`` option:

    - ``"internal"`` (default): the tuner-driven part of the model state, from the design model
      itself, ``xi[k+1] = Phi xi[k] + Gam eta[k+1]`` (ZOH of (Ap, Bp)). This is what the LQR was
      designed on (eq. 8 has the tuners as its only input); the engine inputs, which move the
      onboard model's speeds by tens of percent in a throttle or flight transient, do not leak
      into the tuners.
    - ``"model"``: the onboard model's own speed deviation (the literal reading of eq. 13), passed
      to :meth:`update` as ``dx``. In a transient its input-driven part drives the tuners to their
      bounds (measured on P5: thrust errors of about 2 %); kept for comparison.
    """

    def __init__(self, Ke, Kx, dt, bounds, Ap=None, Bp=None, state="internal"):
        self.Ke = np.asarray(Ke, float)
        self.Kx = np.asarray(Kx, float)
        self.dt = float(dt)
        self.lo, self.hi = bounds
        self.eta = np.zeros(self.Ke.shape[0])
        if state not in ("internal", "model"):
            raise InputError(f"state = {state!r}: use 'internal' or 'model'")
        self.state = state
        n = self.Kx.shape[1]
        if state == "internal":
            if Ap is None or Bp is None:
                raise InputError("state = 'internal' needs the design model's Ap, Bp")
            self.Phi, self.Gam = zoh(np.asarray(Ap, float), np.asarray(Bp, float), self.dt)
        self.xi = np.zeros(n)
        self._xi_prev = None

    def update(self, e, dx=None):
        """One sample: tracking error e [m] (normalized); ``dx`` [n] the model state deviation
        (``state='model'`` only). Returns the new tuners."""
        if self.state == "model":
            self.xi = np.array(dx, float)
        if self._xi_prev is None:
            self._xi_prev = self.xi.copy()
        eta = self.eta + self.dt * (self.Ke @ e) + self.Kx @ (self.xi - self._xi_prev)
        self.eta = np.minimum(np.maximum(eta, self.lo), self.hi)
        self._xi_prev = self.xi.copy()
        if self.state == "internal":
            self.xi = self.Phi @ self.xi + self.Gam @ self.eta
        return self.eta


def weighted_error_projection(Sy, sensor_std):
    """(S [p x m], Qe [p x p]): what the CTF's integral action acts on, and its LQR weight.

    With as many sensors as tuners, S = I (the paper's design, unchanged) and Qe = I. With more
    sensors m than tuners p the tuners cannot null every error; an integral on each error would
    fight itself. The integral acts instead on the p combinations ``e_r = S e`` with
    ``S = (Sy' W Sy)^-1 Sy' W``, W = diag(sensor_std^-2): the weighted least-squares
    (Gauss-Markov) fit of the tuners to the errors, each sensor weighted by its steady error
    variance (a temperature of 0.5 % bias counts 1/100 of a speed of 0.05 %). Since S Sy = I,
    the settled filter (S e = 0) sits at the tuners that best explain the sensors given their
    accuracy, the best linear unbiased estimate without a prior on the health (the prior enters
    through the tuner choice, :func:`~turbotrack.estimation.tuners.optimal_tuners`). A sensor
    that no tuner moves (a zero row of Sy, e.g. the metered fuel flow at a known fuel input)
    gets no weight. Qe = Sy' W Sy (the quadratic form e' W e of the errors the tuners explain,
    in the tuners' coordinates) scaled to trace p, so that ``q_e`` sets the same loop speed as
    in the paper's case."""

    Sy = np.atleast_2d(np.asarray(Sy, float))
    m, p = Sy.shape
    if m == p:
        return np.eye(p), np.eye(p)
    w = 1.0 / np.asarray(sensor_std, float) ** 2
    F = Sy.T @ (w[:, None] * Sy)
    S = np.linalg.solve(F, Sy.T * w[None, :])
    return S, F * (p / np.trace(F))


@register("CTF")
class ControllerTrackingFilter(TrackingFilter):
    """CTF on the nonlinear onboard model (one model only).

    Parameters (besides those of :class:`TrackingFilter`): ``Q`` [(n+m) x (n+m)], or None for
    diag(1e-6 I_n, q_e I_m) with ``q_e`` the error weight, ``R`` [p x p] or scalar,
    ``bounds`` (lo, hi) of each tuner [-], ``linear_model`` to
    design from, or ``gains=(Ke, Kx)`` to use given gains (e.g. the paper's printed ones; ``gains=0``: both
    zero, the untuned onboard model of :class:`~turbotrack.estimation.open_model.OpenModel`),
    ``state`` what the Kx term acts on (see :class:`CTFCore`), ``sensor_std`` [fraction, one
    per sensor] each sensor's steady error standard deviation, the weights of the integral
    action with more sensors than tuners (default: the fleet prior's bias of the sensor's class,
    :func:`~turbotrack.benchmark.sensor_suites.sensor_error_std`; see
    :func:`weighted_error_projection`), ``thrust_std`` "fleet" | "prior" | "none" and ``prior`` (the
    fleet prior of the calibrated std: a dict, a path or None, the packaged one; see the module
    docstring).
    """

    settings = {
        "bounds": Setting("bounds", -0.5, 0.5, "-", default=(-0.1, 0.1), field="bounds"),
        "state": Setting("choice", choices=("internal", "model"), field="state"),
        "q": Setting("float", 0.0, 1e12, "-", lo_open=True, arg="q_e", field="q"),
        "r": Setting("float", 0.0, 1e12, "-", lo_open=True, arg="R", field="r"),
        "thrust_std": Setting("choice", choices=CTF_THRUST_STD, doc="Fn_std from"),
    }
    takes_optimal_tuners = True

    def __init__(
        self,
        engine,
        point=None,
        *,
        tuners=DEFAULT_TUNERS,
        sensors=DEFAULT_SENSORS,
        Q=None,
        q_e=DEFAULT_QE,
        R=1.0,
        bounds=(-0.1, 0.1),
        linear_model=None,
        gains=None,
        state="internal",
        sensor_std=None,
        thrust_std="fleet",
        prior=None,
        dt=0.02,
        diverge_limit=0.05,
        name=None,
        start=None,
        **faults,
    ):
        if thrust_std not in CTF_THRUST_STD:
            raise InputError(f"thrust_std = {thrust_std!r}: use {' or '.join(CTF_THRUST_STD)}")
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
        lm = linear_model or linear_model_for(engine, self.point, self.tuner_set, self.sensor_names)
        self.linear_model = lm
        n, p, m = lm.A.shape[0], len(self.tuner_names), len(self.sensor_names)
        if m < p:
            raise InputError(f"{self.name}: {p} tuners need at least as many sensors (got {m})")
        # more sensors than tuners: see weighted_error_projection (the integral action on the
        # weighted least-squares combination S e of the errors; Ke = Ke_r S keeps the filter's
        # form d_eta = Ke int(e) + ...)
        if sensor_std is None:  # only weights with more sensors than tuners
            sensor_std = sensor_error_std(self.sensor_names) if m > p else 1.0
        try:
            self.sensor_std = np.broadcast_to(np.asarray(sensor_std, float), (m,)).copy()
        except ValueError:
            raise InputError(f"sensor_std = {sensor_std!r}: one value per sensor ({m})") from None
        if not (np.all(np.isfinite(self.sensor_std)) and np.all(self.sensor_std > 0)):
            raise InputError(f"sensor_std = {sensor_std!r}: one positive value per sensor")
        Sy = lm.H - lm.C @ np.linalg.solve(lm.A, lm.G)
        S, Qe_shape = weighted_error_projection(Sy, self.sensor_std)
        self.error_projection = S
        Cr, Hr = S @ lm.C, S @ lm.H
        if Q is None:
            Q, R = self._weights(lm, S, Qe_shape, q_e, R)
        R = np.eye(p) * R if np.isscalar(R) else np.asarray(R, float)
        self.Q, self.R = np.asarray(Q, float), R
        if gains is None:
            Ke_r, Kx, _, self.eig_c = ctf_gains(lm.A, lm.G, Cr, Hr, self.Q, R)
            Ke = Ke_r @ S if m > p else Ke_r
        elif isinstance(gains, (int, float)) and gains == 0:  # no tracking: OpenModel
            Ke, Kx, Ke_r, self.eig_c = np.zeros((p, m)), np.zeros((p, n)), np.zeros((p, p)), None
        else:
            Ke, Kx = (np.asarray(g, float) for g in gains)
            Ke_r = Ke if m == p else Ke @ np.linalg.pinv(S)
            self.eig_c = None
        lo, hi = bounds
        if not (lo < 0 < hi):
            raise InputError(f"bounds = {bounds!r}: need lo < 0 < hi")
        self.core = CTFCore(Ke, Kx, dt, (lo, hi), lm.A, lm.G, state)
        self.onboard = OnboardModel(engine, self.start, self.tuner_set, self.sensor_names, dt)
        self._x0 = np.array(lm.x0, float)
        self.discrete_closed_loop_max_eig = float(
            np.max(
                np.abs(
                    np.linalg.eigvals(ctf_discrete_closed_loop(lm.A, lm.G, Cr, Hr, Ke_r, Kx, dt))
                )
            )
        )

        untuned = isinstance(gains, (int, float)) and gains == 0
        self.thrust_std_source = "none" if untuned else thrust_std
        self._std_rel = (
            self._calibrated_std(prior) if self.thrust_std_source in ("fleet", "prior") else 0.0
        )

        c = self.core
        internal = c.state == "internal"
        self._pack(
            L.KIND_CTF,
            ints={
                L.EI_NA: n,
                L.EI_N: n,
                L.EI_MODE: int(not internal),
                L.EI_ENG_A: 0,
                L.EI_NHP: len(self.onboard.sim.hp),
            },
            params={
                L.EP_PHI: c.Phi if internal else [0.0],
                L.EP_GAM: c.Gam if internal else [0.0],
                L.EP_K: c.Ke,
                L.EP_KX: c.Kx,
                L.EP_X0: self._x0,
                L.EP_TM: self.onboard.tuners.matrix,
            },
            state={L.ES_X: c.eta, L.ES_XI: c.xi, L.ES_XIP: np.zeros(n)},
            models=[self.onboard.sim],
            slots=self.onboard.sensor_slots,
        )
        self.params[self.table[0, L.EP_SCAL] + L.EST_PARAMS.lo] = c.lo
        self.params[self.table[0, L.EP_SCAL] + L.EST_PARAMS.hi] = c.hi

    compiled_kind = L.KIND_CTF

    def _bind(self):
        """The core's tuners and model state are views of the compiled state."""
        if hasattr(self, "core") and self.table[0, L.EI_KIND] == L.KIND_CTF:
            self.core.eta = self._block(L.ES_X, len(self.tuner_names))
            self.core.xi = self._block(L.ES_XI, int(self.table[0, L.EI_N]))

    def _weights(self, lm, S, Qe_shape, q_e, R) -> tuple:
        """The LQR weights (Q, R) when no Q is given: the paper's, ``Q = diag(1e-6 I_n, q_e
        Qe_shape)`` (see :func:`weighted_error_projection`) with the given R."""
        n, p = lm.A.shape[0], S.shape[0]
        Qe = float(q_e) * Qe_shape
        Q = np.block([[DEFAULT_QX * np.eye(n), np.zeros((n, p))], [np.zeros((p, n)), Qe]])
        return Q, R

    def _calibrated_std(self, prior, design=None) -> float:
        """The calibrated relative thrust std at ``start`` (module docstring); ``design``: the
        fleet design of ``start`` if already made."""
        fd = getattr(self, "fleet_design", None)  # an *-opt filter's, made at ``point``
        if design is None and fd is not None and self.start is self.point and self._fd_local:
            design = fd
        d = design or start_design(self.engine, self.start, self.sensor_names, prior)
        T, S = self.tuner_set.matrix, self.error_projection
        G = np.linalg.solve(S @ d.Sy @ T, S)  # settled tuners per residual: S (r - Sy T eta) = 0
        noise = calibration.ctf_noise_variance(
            self.linear_model, self.core.Ke, self.core.Kx, S, d.noise, self.dt
        )
        if self.thrust_std_source == "prior":
            mf, src = 0.0, "left out (thrust_std = prior)"
        else:
            mf, src = calibration.model_form_std(
                self.engine, self.kind, self.sensor_names, self.start
            )
        rel, self.std_parts = calibration.thrust_std(d, T, G, noise, mf)
        self.std_parts["model_form_source"] = src
        return rel

    def thrust_std_rel(self) -> float:
        """The calibrated relative thrust std (0: none, NaN in the outputs)."""
        return float(getattr(self, "_std_rel", 0.0))

    @property
    def gains(self) -> dict:
        return {"Ke": self.core.Ke.copy(), "Kx": self.core.Kx.copy()}

    # model_outputs (TrackingFilter's, compiled): the onboard model's sensor values


@register("CTF-opt")
class OptimalCTF(ControllerTrackingFilter):
    """The CTF with the optimal tuners of the fleet prior at its ``point`` (see
    :class:`~turbotrack.estimation.ktf.OptimalKTF`); ``prior``, ``map_shape`` as there.

    Its LQR weights are designed for its sensors' noise (module docstring, *CTF-opt's
    weights*): :func:`~turbotrack.estimation.design.ctf_kalman_weights` with ``noise_std``
    [fraction, 1 sigma per sample] the sensor noise it expects (default: the fleet prior's, the
    RMS of its per-engine amplitudes, as its tuners are designed for) and ``health_s`` [s] the
    time in which its tuners' random walk spreads over their prior (default
    :data:`HEALTH_S`). Given an error weight ``q_e`` (setting ``q``) it has the paper CTF's
    weights instead, ``q_e`` times the error shape with R (the release-0.3 CTF-opt: ``q_e =``
    :data:`OPT_QE`, R = 1). Everything else is the CTF's."""

    settings = {
        **ControllerTrackingFilter.settings,
        "map_shape": MAP_SHAPE_SETTING,
        "noise_std": Setting("float", 0.0, 0.05, "-", lo_open=True, doc="design sensor noise"),
        "health_s": Setting("float", 0.01, 1e6, "s", doc="tuners' random walk: prior in"),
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
        noise_std=None,
        health_s=None,
        q_e=None,
        **kw,
    ):
        self.fleet_design, sensors, opt = fleet_tuner_setup(
            self.kind, engine, point, tuners, sensors, prior, map_shape
        )
        self._fd_local = map_shape == "local"
        self.weights = "paper" if q_e is not None else "noise"
        if q_e is not None and (noise_std is not None or health_s is not None):
            raise InputError(
                f"{self.kind}: q_e sets the paper's weights; noise_std and health_s the "
                "noise design's: give one or the other"
            )
        d = self.fleet_design
        self.design_noise_std = d.noise.copy() if noise_std is None else noise_std
        self.health_s = HEALTH_S if health_s is None else health_s
        super().__init__(
            engine,
            point,
            tuners=opt,
            sensors=sensors,
            prior=prior,
            q_e=OPT_QE if q_e is None else q_e,
            **kw,
        )

    def _weights(self, lm, S, Qe_shape, q_e, R) -> tuple:
        """The noise design's weights (class docstring); the paper's with ``q_e`` given."""
        if self.weights == "paper":
            return super()._weights(lm, S, Qe_shape, q_e, R)
        d = self.fleet_design
        Sy = S @ d.Sy  # the projected errors' steady gains to the health
        G = np.linalg.solve(Sy @ self.tuner_set.matrix, Sy)  # settled tuners = G dh
        return ctf_kalman_weights(
            lm.A.shape[0],
            S,
            self.design_noise_std,
            G @ d.M2 @ G.T,
            self.health_s,
            self.dt,
            DEFAULT_QX,
        )
