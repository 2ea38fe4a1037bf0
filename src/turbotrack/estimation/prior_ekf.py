"""A Kalman filter over all health parameters with the fleet prior (``kind = "prior_ekf"``).

More unknowns than sensors: the state is z = [dN (the shafts), h (every health modifier of the
engine: on the reference engine the efficiency and flow capacity of fan, HPC, HPT and LPT),
b (a bias per sensor)], with four sensors fourteen unknowns. What makes it well posed is the
prior, from the fleet (:func:`turbotrack.benchmark.prior.load_prior`): the health parameters
start at the fleet's mean wear (``prior_mean = "fleet"``, or 0 for a new engine: ``"zero"``) with
the covariance of the manufacturing scatter, of the wear pattern's fraction and the map shape's
local 1-sigma at the linearization point (``map_shape = "local"``, as extra variance of the same
modifiers: a per-engine distortion of the maps is, at one operating point, a health
offset); the sensor biases start at 0 with the fleet's bias variances. A sensor whose onboard
sensor model lags (the informed model's T5 thermocouple and P3 line) has its lag state's error
in z too (``sensor_lags = "state"``, :meth:`PriorKalmanFilter._design`). Wear is a slow random
walk (``wear_rate``); the biases are constants. Directions the sensors do not see stay at the
prior; the filter's thrust std follows from its covariance,
``Fn_std = F sqrt(cz P cz' + s_mf^2)`` (cz the thrust's row of the linear model: ``[Cz, M, 0]``)
with, by default (``thrust_std = "fleet"``), the model-form term s_mf of the onboard model's
fidelity, the sensors and the flight regime of the run's start, measured on the benchmark's dev
split as the other filters' (:func:`turbotrack.estimation.calibration.model_form_std`: what the
prior does not describe, the onboard model's own errors); ``"prior"``: the covariance alone.

Why an EKF and not a UKF: the nonlinear onboard model already propagates the state (the speeds
through the transient step, health through the maps); what the filter needs besides is the
covariance, and over one 0.02 s sample with health a random walk the linearization error is
negligible, while a UKF would step the onboard model 2 nz + 1 = 29 times a sample (29 Newton
solves: some ms) instead of once. The Jacobians (Phi, the sensors' H and the thrust row) come
from our linearization at the design point (or the run's initial point) and are refreshed every
``jacobian_s`` seconds at the filter's own estimate (0: kept), like the EKF's gain; the covariance
itself is propagated and updated every sample (the gain is not a constant).

Per sample, compiled (:func:`turbotrack.estimation.kernels._update_prior`, the same function in
both loops): the onboard model advanced at the health estimate, P = Phi P Phi' + Qd, the
innovation nu = (y / y_model) / (1 + b) - 1, sequential scalar updates over the sensors not
masked by the screening, the correction of the speeds, health (clipped to ``bounds``) and biases,
the thrust and its std. A declared sensor fault simply removes that sensor: the prior carries the
estimate on the others (no tuner is held).

The sensors' noise is measured (``noise_adapt_s`` > 0): each sensor's R is the larger of
``noise_std^2`` and the variance of its innovation's second difference / 6 (white noise), so that
an engine with noisier sensors than ``noise_std`` is not over-trusted (its thrust estimate would
jitter: most of the benchmark's transient peaks on the 0.5 % engines were that); with
``wear_follows_noise`` the health's random walk grows with R / R0, keeping the health's gain
(the time to follow a wear step) as designed. The model-form term is looked up at each sample's
operating point (``model_form = "current"``: the regimes of
:func:`turbotrack.estimation.model_form.regimes_of` in the compiled step), not only at the start.
In a thermal transient the temperatures behind a soaking element read the serial's unknown soak
rate (the fleet prior's ``[heat_soak] tau_std``): its share of their R (``soak_noise =
"colored"``, :meth:`PriorKalmanFilter._soak_block`, :func:`kernels._prior_soak`) keeps that
error out of the health estimate.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from . import calibration
from . import layout as L
from .base import OnboardModel, TrackingFilter, register
from .ekf import EKF_THRUST_STD
from .model_form import regimes_of
from .schema import Setting
from ..errors import EstimatorError, TurbotrackError
from ..sensors import DEFAULT_SENSORS, SENSOR, lag_step
from ..linear import linearize
from .kernels import (
    PRIOR_ATTR_ALT,
    PRIOR_ATTR_MACH,
    PRIOR_GAM,
    PRIOR_REGIME,
    PRIOR_SOAK,
    PRIOR_XI,
)

#: where the model-form term is looked up: the run's start point, or the current operating
#: point every sample (the compiled step reads the regime table)
MODEL_FORM_AT = ("current", "start")
#: the lagged sensors (a lag in the onboard sensor model, e.g. T5's thermocouple): their lag
#: states in the filter's state ("state"), or read as if instantaneous ("ignore": before 0.3's
#: lag states; the gain then over-corrects the health on a lagged sensor's slow innovation)
SENSOR_LAGS = ("state", "ignore")
#: the map-shape variance of the health prior: the local 1-sigma at the linearization point
#: ("local", as the benchmark's limit) or the prior's amplitudes at the maps' corners ("edge":
#: an upper bound, before 0.3's local prior)
MAP_SHAPE_AT = ("local", "edge")
#: the heat soak's share of R (:meth:`PriorKalmanFilter._soak_block`): "colored" (a temperature
#: sensor behind a soaking element reads the serial's unknown soak rate as an error correlated
#: over the soak's time constant) or "off" (before 0.3's term)
SOAK_NOISE = ("colored", "off")
#: the speeds' random walk [1/sqrt(s)] by default (``speed_rate = None``): an onboard model with
#: the nominal actuator dynamics (effect ``actuators``, the informed one) follows the engine's
#: speeds closely, and a larger walk only lets the N1 / N2 noise into the thrust (dev split,
#: PLA transient, 0.5 %-noise engines: the thrust's jitter 0.077 % at 2e-3, 0.039 % at 1e-3);
#: one without (lean: its fuel reaches the burner at once) leads the speeds in every transient
#: and keeps 2e-3 (dev, lean: 1e-3 raised its steady p95 by 0.02-0.6 points)
SPEED_RATE = {True: 1e-3, False: 2e-3}


def prior_moments(
    health_names, prior: dict, prior_mean: str = "fleet", map_weight: float = 1.0, map_std=None
):
    """(mean, covariance) of the health modifiers ``health_names`` under the fleet ``prior``
    (the tables of :func:`~turbotrack.benchmark.prior.load_prior`): scatter (``eff_std`` /
    ``flow_std`` by the name's suffix), the wear pattern times a U(lo, hi) fraction (mean
    (lo + hi) / 2 times the pattern; covariance (hi - lo)^2 / 12 times pattern pattern'), and
    ``map_weight`` times the map-shape variances: the prior's amplitudes (``eff_std`` /
    ``flow_std``: the maps' corners), or ``map_std`` [-] (one per name, e.g. the local 1-sigma
    at an operating point, :func:`turbotrack.engine.map_shape.local_std`) where given.
    ``prior_mean`` "zero": mean 0 (a new engine;
    the covariance is the same)."""
    names = tuple(health_names)
    sc, mp, w = prior["scatter"], prior["map_shape"], prior["wear"]

    def by_kind(table, n):
        return table["eff_std"] if n.endswith("_eff") else table["flow_std"]

    ms = [by_kind(mp, n) for n in names] if map_std is None else list(map_std)
    if len(ms) != len(names):
        raise EstimatorError(f"map_std: one value per health name ({len(names)}), not {len(ms)}")
    var = np.array([by_kind(sc, n) ** 2 + map_weight * s**2 for n, s in zip(names, ms)])
    pattern = np.array([float(w["pattern"].get(n, 0.0)) for n in names])
    lo, hi = float(w["fraction_lo"]), float(w["fraction_hi"])
    cov = np.diag(var) + (hi - lo) ** 2 / 12.0 * np.outer(pattern, pattern)
    mean = 0.5 * (lo + hi) * pattern if prior_mean == "fleet" else np.zeros(len(names))
    return mean, cov


def sensor_bias_std(sensor_names, prior: dict) -> np.ndarray:
    """The fleet's bias std [-] of each sensor (its class: speed, pressure, temperature, fuel)."""
    from ..benchmark.prior import sensor_kind

    return np.array([float(prior["sensor_bias"][sensor_kind(s)]) for s in sensor_names])


@register("prior_ekf")
class PriorKalmanFilter(TrackingFilter):
    """The prior Kalman filter (see the module docstring).

    Parameters (besides those of :class:`TrackingFilter`; ``tuners`` are ignored unless
    ``states = "tuners"``): ``prior`` the fleet prior (a dict of :func:`load_prior`'s tables, a
    path to such a TOML file, or None: the packaged one), ``prior_mean`` "fleet" | "zero",
    ``map_weight`` [-] the weight of the map-shape variances in the health prior,
    ``wear_rate`` [1/sqrt(s)] the random walk of every health modifier, ``speed_rate``
    [1/sqrt(s)] that of the speeds (the model's speed error; None: :data:`SPEED_RATE`),
    ``noise_std`` [-] the sensors'
    white noise (1 sigma, a fraction of the reading), ``sensor_bias`` "estimate" (bias states
    with the fleet's variances) | "ignore", ``jacobian_s`` [s] the Jacobian refresh (0: those
    of ``point``), ``health_bounds`` of the health estimates, ``states`` "all" (every health modifier) |
    "tuners" (the given tuners only), ``noise_adapt_s`` [s] the averaging time of the measured
    sensor noise (0: R = noise_std^2), ``wear_follows_noise`` [-] w: the health's random walk
    times 1 + w (R / R0 - 1), ``model_form`` "current" | "start" where the model-form term is
    looked up, ``map_shape`` "local" | "edge" the map-shape variance at the linearization point
    or the maps' corners', ``sensor_lags`` "state" | "ignore" the lagged sensors' lag states in
    z (:meth:`_design`) or their readings taken as instantaneous.
    """

    settings = {
        "prior_mean": Setting("choice", choices=("fleet", "zero"), doc="health prior mean"),
        "map_weight": Setting("float", 0.0, 10.0, "-", doc="map-shape variance weight"),
        "map_shape": Setting("choice", choices=MAP_SHAPE_AT, doc="map-shape std at"),
        "wear_rate": Setting("float", 0.0, 0.01, "1/sqrt(s)", doc="health random walk"),
        "speed_rate": Setting("float", 0.0, 0.1, "1/sqrt(s)", doc="speed random walk"),
        "noise_std": Setting("float", 0.0, 0.05, "-", lo_open=True, doc="sensor noise, 1 sigma"),
        "sensor_bias": Setting("choice", choices=("estimate", "ignore"), doc="bias states"),
        "jacobian_s": Setting("float", 0.0, 3600.0, "s", doc="Jacobian refresh"),
        "states": Setting("choice", choices=("all", "tuners"), doc="health states"),
        "health_bounds": Setting("bounds", -0.5, 0.5, "-", doc="health clip"),
        "thrust_std": Setting("choice", choices=EKF_THRUST_STD, doc="Fn_std from"),
        "noise_adapt_s": Setting("float", 0.0, 60.0, "s", doc="measured noise (0: R0)"),
        "wear_follows_noise": Setting("float", 0.0, 1.0, "-", doc="health walk x R / R0"),
        "model_form": Setting("choice", choices=MODEL_FORM_AT, doc="model-form term at"),
        "sensor_lags": Setting("choice", choices=SENSOR_LAGS, doc="lagged sensors' states"),
        "soak_noise": Setting("choice", choices=SOAK_NOISE, doc="heat soak's share of R"),
        "soak_memory_s": Setting(
            "float", 0.0, 600.0, "s", lo_open=True, doc="its longest correlation"
        ),
    }
    degrades = False  # a failed sensor is dropped; the prior carries the estimate on

    def __init__(
        self,
        engine,
        point=None,
        *,
        tuners=None,
        sensors=DEFAULT_SENSORS,
        prior=None,
        prior_mean="fleet",
        map_weight=1.0,
        map_shape="local",
        wear_rate=2e-4,
        speed_rate=None,
        noise_std=0.002,
        sensor_bias="estimate",
        jacobian_s=0.0,
        health_bounds=(-0.2, 0.2),
        states="all",
        thrust_std="fleet",
        noise_adapt_s=1.0,
        wear_follows_noise=1.0,
        model_form="current",
        sensor_lags="state",
        soak_noise="colored",
        soak_memory_s=1.0,
        dt=0.02,
        diverge_limit=0.05,
        name=None,
        start=None,
        **faults,
    ):
        if states not in ("all", "tuners"):
            raise EstimatorError(f"states = {states!r}: use 'all' or 'tuners'")
        if states == "all" or tuners is None:
            tuners = tuple(engine.health_names)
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
            raise EstimatorError(f"{self.name}: the prior filter's states are health parameters")
        checks = {
            "prior_mean": (prior_mean, self.settings["prior_mean"]),
            "map_weight": (map_weight, self.settings["map_weight"]),
            "map_shape": (map_shape, self.settings["map_shape"]),
            "wear_rate": (wear_rate, self.settings["wear_rate"]),
            "speed_rate": (_speed_rate(engine, speed_rate), self.settings["speed_rate"]),
            "noise_std": (noise_std, self.settings["noise_std"]),
            "sensor_bias": (sensor_bias, self.settings["sensor_bias"]),
            "relin_s": (jacobian_s, self.settings["jacobian_s"]),
            "bounds": (health_bounds, self.settings["health_bounds"]),
            "thrust_std": (thrust_std, self.settings["thrust_std"]),
            "noise_adapt_s": (noise_adapt_s, self.settings["noise_adapt_s"]),
            "wear_follows_noise": (wear_follows_noise, self.settings["wear_follows_noise"]),
            "model_form": (model_form, self.settings["model_form"]),
            "sensor_lags": (sensor_lags, self.settings["sensor_lags"]),
            "soak_noise": (soak_noise, self.settings["soak_noise"]),
            "soak_memory_s": (soak_memory_s, self.settings["soak_memory_s"]),
        }
        v = {k: st.check(x, f"{self.name}: {k}", EstimatorError) for k, (x, st) in checks.items()}
        self.prior = _prior(prior)
        self.prior_mean, self.map_weight = v["prior_mean"], v["map_weight"]
        self.wear_rate, self.speed_rate = v["wear_rate"], v["speed_rate"]
        self.noise_std, self.sensor_bias = v["noise_std"], v["sensor_bias"]
        self.relin_s, (self.lo, self.hi) = v["relin_s"], v["bounds"]
        self.thrust_std_source = v["thrust_std"]
        self.noise_adapt_s, self.model_form_at = v["noise_adapt_s"], v["model_form"]
        self.wear_follows_noise = v["wear_follows_noise"]
        self.sensor_lags = v["sensor_lags"]
        self.soak_noise, self.soak_memory_s = v["soak_noise"], v["soak_memory_s"]
        self.soak_elements = 0  # the soaking elements of the heat soak's share of R
        self.regimes = []
        if self.thrust_std_source == "prior":
            mf, src = 0.0, "left out (thrust_std = prior)"
        else:
            mf, src = calibration.model_form_std(engine, self.kind, self.sensor_names, self.start)
            if self.model_form_at == "current":
                self.regimes = regimes_of(engine, self.kind, self.sensor_names)
                src += " (at the start; each sample: the current point's regime)"
        self._model_form_rel = float(mf)
        self.std_parts = {"covariance": "per sample", "model_form": mf, "model_form_source": src}
        n, p, m = len(engine.arch.shafts), len(self.tuner_names), len(self.sensor_names)
        nb = m if self.sensor_bias == "estimate" else 0
        # the sensors whose onboard sensor model lags (kernels._lag_known: lag_s > 0), in order
        lagged = self.sensor_models()[:, SENSOR.lag_s] > 0.0
        self.lag_sensors = (
            tuple(int(r) for r in np.flatnonzero(lagged)) if self.sensor_lags == "state" else ()
        )
        nl = len(self.lag_sensors)
        self.n_shafts, self.n_bias, self.n_lag = n, nb, nl
        nz = n + p + nb + nl
        self.onboard = OnboardModel(engine, self.start, self.tuner_set, self.sensor_names, dt)
        self.redesigns = 0
        self.redesign_failures = 0
        self._design(self.point)
        self.map_shape = v["map_shape"]
        self.h_mean, Ph = prior_moments(
            self.tuner_names, self.prior, self.prior_mean, map_weight, self._map_std()
        )
        nx = n + p + nb
        P0 = np.zeros((nx, nx))
        P0[:n, :n] = np.eye(n) * 0.01**2  # the speeds: measured, settled within the second
        P0[n : n + p, n : n + p] = Ph
        if nb:
            P0[n + p :, n + p :] = np.diag(sensor_bias_std(self.sensor_names, self.prior) ** 2)
        # a lag state starts at its sensor's first model output (sensors.lag_step): its error
        # is that output's, dl = Hx z
        T0 = np.vstack([np.eye(nx), self._hx_lag])
        self.P0 = T0 @ P0 @ T0.T
        self.Qd = self._process_noise()
        self.Rd = np.full(m, self.noise_std**2)
        x0 = np.concatenate(
            [np.zeros(n), np.clip(self.h_mean, self.lo, self.hi), np.zeros(nb + nl)]
        )
        self._pack(
            L.KIND_PRIOR,
            ints={
                L.EI_NA: nz,
                L.EI_N: n,
                L.EI_MODE: int(nb > 0),
                L.EI_ENG_A: 0,
                L.EI_NHP: len(self.onboard.sim.hp),
            },
            params={
                L.EP_PHI: self.Phi,
                L.EP_CBAR: self.Hz,
                L.EP_CZ: self.cz,
                L.EP_K: self.Qd,
                L.EP_GAM: self._noise_block(),
                L.EP_TM: self.onboard.tuners.matrix,
            },
            # ES_XI: S_rr, the measured noise (kernels.PRIOR_XI blocks); ES_XIP: scratch
            state={
                L.ES_X: x0,
                L.ES_XI: np.zeros(PRIOR_XI * m),
                L.ES_XIP: np.zeros(nz * nz),
                L.ES_COV: self.P0,
            },
            models=[self.onboard.sim],
            slots=self.onboard.sensor_slots,
        )
        P = L.EST_PARAMS
        sc = self.table[0, L.EP_SCAL]
        self.params[sc + P.lo], self.params[sc + P.hi] = self.lo, self.hi
        self.params[sc + P.relin_s] = self.relin_s
        self._tuners = x0[n : n + p]

    compiled_kind = L.KIND_PRIOR

    def thrust_std_rel(self) -> float:
        """The model-form term s_mf [-] (the compiled update adds it in quadrature to its
        covariance's thrust variance every sample)."""
        return getattr(self, "_model_form_rel", 0.0)

    def _noise_block(self) -> np.ndarray:
        """EP_GAM: R0 (noise_std^2 per sensor), noise_adapt_s, the model-form regimes (count,
        the largest std, then per regime (attribute, lo, hi) x 2 and its std; attribute
        kernels.PRIOR_ATTR_ALT / _MACH or an output slot of the onboard model)."""
        rows = []
        for bounds, std in self.regimes:
            if not 1 <= len(bounds) <= 2:
                raise EstimatorError(
                    f"{self.name}: a model-form regime bounds 1 or 2 attributes, not {bounds}"
                )
            row = []
            for a, (lo, hi) in list(bounds.items()) + [("alt_m", (-np.inf, np.inf))] * (
                2 - len(bounds)
            ):
                row += [self._attribute(a), lo, hi]
            rows.append(row + [std])
        assert all(len(r) == PRIOR_REGIME for r in rows) and PRIOR_GAM == 2
        big = max((std for _, std in self.regimes), default=0.0)
        return np.concatenate(
            [
                self.Rd,
                [self.noise_adapt_s, self.wear_follows_noise],  # kernels.PRIOR_GAM of them
                [len(rows), big],
                np.ravel(rows),
                self._soak_block(),
            ]
        )

    def _soak_block(self) -> np.ndarray:
        """The heat soak's share of R (``soak_noise = "colored"``; kernels._prior_soak): count,
        then per soaking element of the onboard model (heat soak on, its serial's soak rates
        unknown: effect ``soak_scatter`` off) the output slots of its Qsoak, exit-station flow,
        Tgas and soak_tau, the fleet prior's soak-rate std (``[heat_soak] tau_std``) and one
        flag per sensor: a total temperature at or behind the element's exit station (stations
        by the SAE numbering: 25 is 2.5, 45 is 4.5; the bypass's 1x ahead of the core)."""
        a = self.engine.arch
        std = float(self.prior.get("heat_soak", {}).get("tau_std", 0.0))
        if (
            self.soak_noise == "off"
            or "heat_soak" not in a.effects
            or "soak_scatter" in a.effects
            or not std > 0.0
        ):
            return np.zeros(2)
        names = {a.slot(n): n for n in a.outputs}
        stations = [
            names.get(int(r[SENSOR.slot]), "") for r in self.sensor_models()
        ]  # the output each sensor reads
        rows = []
        for el in a.elements:
            if el.p.get("soak_mass_kg") is None or not el.st_out:
                continue
            ex = _station_rank(el.st_out[0])
            flags = [
                1.0
                if n.startswith("Tt") and ex is not None and (_station_rank(n[2:]) or -1.0) >= ex
                else 0.0
                for n in stations
            ]
            if not any(flags):
                continue
            slots = [
                a.slot(f"{el.name}_Qsoak"),
                a.slot(f"W{el.st_out[0]}"),
                a.slot(f"{el.name}_Tgas"),
                a.slot(f"{el.name}_soak_tau"),
            ]
            rows.append(slots + [std] + flags)
        assert all(len(r) == PRIOR_SOAK + len(stations) for r in rows)
        self.soak_elements = len(rows)
        return np.concatenate([[len(rows), self.soak_memory_s], np.ravel(rows)])

    def _attribute(self, name) -> float:
        """A regime attribute's code for the compiled step (see :meth:`_noise_block`)."""
        if name == "alt_m":
            return PRIOR_ATTR_ALT
        if name == "mach":
            return PRIOR_ATTR_MACH
        try:
            return float(self.engine.arch.slot(name))
        except (KeyError, ValueError, TurbotrackError):
            raise EstimatorError(
                f"{self.name}: model-form regime attribute {name!r}: use alt_m, mach or an "
                "output of the onboard model"
            ) from None

    # ------------------------------------------------------------------ design
    def _design(self, point):
        """The Jacobians at ``point``: Phi = expm([[A, G, 0], [0, 0, 0], [0, 0, 0]] dt), the
        sensors' rows [C, H, I] (I: the biases), the thrust's row [Cz, M, 0] (normalized); with
        lagged sensors (``sensor_lags = "state"``) z gains their lag states' errors dl, advanced
        as the onboard sensor model advances them (:func:`turbotrack.sensors.lag_step`: dl' =
        (1 - a) dl + a Hx z' with z' = Phi z, a = 1 - exp(-dt / tau) at ``point``'s flow), and
        a lagged sensor's row reads dl (and its bias) instead of the instantaneous Hx z."""
        lm = linearize(
            self.engine,
            point,
            tuners=self.tuner_names,
            outputs=self.sensor_names,
            unmeasured=("Fn",),
            step=3e-5,
        )
        n, p, nb, m = self.n_shafts, len(self.tuner_names), self.n_bias, len(self.sensor_names)
        nl, lag = self.n_lag, list(self.lag_sensors)
        nx = n + p + nb
        Ac = np.zeros((nx, nx))
        Ac[:n, :n], Ac[:n, n : n + p] = lm.A, lm.G
        Phi = expm(Ac * self.dt)
        Hx = np.hstack([lm.C, lm.H, np.zeros((m, nb))])  # the model's outputs, unlagged
        Hz = np.zeros((m, nx + nl))
        Hz[:, :nx] = Hx
        Hz[:, n + p : nx] = np.eye(m)[:, :nb]  # the biases
        self._hx_lag = Hx[lag]
        self._alpha = self._lag_factors(point)
        if nl:
            a = self._alpha
            Phi = np.block(
                [[Phi, np.zeros((nx, nl))], [a[:, None] * (Hx[lag] @ Phi), np.diag(1 - a)]]
            )
            Hz[lag, : n + p] = 0.0
            Hz[lag, nx:] = np.eye(nl)
        self.Phi, self.Hz = Phi, Hz
        self.cz = np.concatenate([lm.Cz[0], lm.M[0], np.zeros(nb + nl)])
        self.linear_model = lm

    def _process_noise(self) -> np.ndarray:
        """Qd: the speeds' and the health's random walks over one sample (the biases' 0), and
        their share in the lag states (this sample's walk reaches them through a Hx)."""
        n, p, nb = self.n_shafts, len(self.tuner_names), self.n_bias
        rates = np.concatenate([np.full(n, self.speed_rate**2), np.full(p, self.wear_rate**2)])
        Q = np.pad(np.diag(rates), (0, nb)) * self.dt
        G = np.vstack([np.eye(n + p + nb), self._alpha[:, None] * self._hx_lag])
        return G @ Q @ G.T

    def _map_std(self):
        """The map-shape 1-sigma of each health state (``map_shape = "local"``: at the
        linearization point's map coordinates, :func:`turbotrack.engine.map_shape.local_std`, as
        the benchmark's limit has it; "edge": None, the prior's amplitudes at the corners)."""
        if self.map_shape == "edge":
            return None
        from ..engine.map_shape import local_std

        ms = self.prior["map_shape"]
        loc = local_std(self.engine, self.point, float(ms["flow_std"]), float(ms["eff_std"]))
        return [float(loc.get(n, 0.0)) for n in self.tuner_names]

    def _lag_factors(self, point) -> np.ndarray:
        """a = 1 - exp(-dt / tau) of each lagged sensor at ``point`` (the onboard sensor
        model's own step, :func:`turbotrack.sensors.lag_step`, from a zero state to 1)."""
        tab = self.sensor_models()
        out = np.asarray(point.out, dtype=np.float64)
        return np.array(
            [lag_step(tab[r], np.zeros(1), out, 1.0, self.dt) for r in self.lag_sensors],
            dtype=np.float64,
        )

    def redesign(self, u, flight) -> None:
        """The Jacobian refresh the compiled update asked for (every ``jacobian_s``): trim at the
        inputs u, the flight condition and the health estimate, relinearize, write Phi, H, cz
        where the kernel reads them (a failed trim keeps the last ones)."""
        health = {t: float(v) for t, v in zip(self.tuner_names, self.tuners)}
        try:
            acts = dict(zip(self.engine.arch.actuator_names, u))
            wf = acts.pop(self.engine.arch.variables[self.engine.fuel_slot].name)
            p = self.engine.trim(flight[0], flight[1], flight[2], wf=wf, inputs=acts, health=health)
            self._design(p)
            self.redesigns += 1
        except (TurbotrackError, ValueError, np.linalg.LinAlgError):
            self.redesign_failures += 1
            return
        if self.n_lag:  # the lag states' share of the walk follows the new a and Hx
            self.Qd = self._process_noise()
        for col, arr in (
            (L.EP_PHI, self.Phi),
            (L.EP_CBAR, self.Hz),
            (L.EP_CZ, self.cz),
            (L.EP_K, self.Qd),
        ):
            self._block(col, arr.size, of=self.params)[:] = np.ravel(arr)

    # ------------------------------------------------------------------ views
    @property
    def covariance(self) -> np.ndarray:
        """The filter's covariance of z = [dN, h, b] after the last sample (a copy)."""
        nz = int(self.table[0, L.EI_NA])
        return self._block(L.ES_COV, nz * nz).reshape(nz, nz).copy()

    @property
    def health_std(self) -> np.ndarray:
        """The std of each health estimate [-] (in the order of ``tuner_names``)."""
        n, p = self.n_shafts, len(self.tuner_names)
        return np.sqrt(np.diag(self.covariance)[n : n + p])

    @property
    def bias(self) -> np.ndarray:
        """The sensor-bias estimates [-] (empty with ``sensor_bias = "ignore"``)."""
        o = int(self.table[0, L.ES_X]) + self.n_shafts + len(self.tuner_names)
        return self.state[o : o + self.n_bias].copy()

    @property
    def innovation_variance(self) -> np.ndarray:
        """S_rr of each sensor's normalized innovation at the last update [-]."""
        return self._block(L.ES_XI, len(self.sensor_names)).copy()

    @property
    def noise_variance(self) -> np.ndarray:
        """The R [-] of each sensor at the last update: noise_std^2, or the measured noise
        variance where that is larger (``noise_adapt_s`` > 0), plus the heat soak's share
        (``soak_noise``: :meth:`_soak_block`)."""
        m = len(self.sensor_names)
        return self._block(L.ES_XI, PRIOR_XI * m)[5 * m :].copy()

    @property
    def gains(self) -> dict:
        return {"Phi": self.Phi.copy(), "H": self.Hz.copy(), "cz": self.cz.copy()}


def _station_rank(st: str):
    """A station's place along the gas path by the SAE numbering (``"25"`` 2.5, ``"45"`` 4.5,
    ``"3"`` 3, the bypass's ``"13"`` 1.3); None for a name that is not a number."""
    if not st.isdigit():
        return None
    return float(st[0] + "." + st[1:]) if len(st) > 1 else float(st)


def _speed_rate(engine, speed_rate):
    """``speed_rate`` as given, or by default :data:`SPEED_RATE` of the onboard model's
    actuator dynamics."""
    if speed_rate is not None:
        return speed_rate
    return SPEED_RATE["actuators" in engine.arch.effects]


def _prior(prior) -> dict:
    """The fleet prior: a dict of tables as given, a path, or the packaged one."""
    from ..benchmark.prior import load_prior

    if isinstance(prior, dict):
        return prior
    return load_prior(prior)


__all__ = ["PriorKalmanFilter", "prior_moments", "sensor_bias_std"]
