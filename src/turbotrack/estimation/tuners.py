"""Tuners: what a tracking filter adjusts in its onboard model.

A :class:`Tuners` set is a matrix T [8 x p] that maps the p tuner values to the 8 health modifiers
of the onboard model (health = T tuners): the paper's tuners are 4 columns of the identity (the
fan, HPC, LPT and HPT efficiencies); *optimal* tuners (:func:`optimal_tuners`, study B5) are 4
combinations of all 8 health parameters.

Optimal tuner selection, steady state (after Litt 2008 and Simon and Garg 2010): with the DC
sensitivities of the sensors ``Sy = H - C A^-1 G`` and of thrust ``Sz = M - Cz A^-1 G`` to the 8
health parameters, a prior covariance ``Ph`` of the health deviations and sensor noise ``R``, the
minimum-mean-square linear estimate of thrust from the sensors is
``z* = Sz Ph Sy' (Sy Ph Sy' + R)^-1 y``. A 4-tuner filter that fits the sensors exactly
(``q = (Sy T)^-1 y``) reproduces it in the noise-free limit when ``T = Ph Sy'``: then
``Sz T (Sy T)^-1 = Sz Ph Sy' (Sy Ph Sy')^-1``. Those are the optimal tuners here (columns scaled
to a largest entry of 1). The paper's efficiency tuners are the special case where the prior puts
all its weight on the four efficiencies.

**From the fleet prior** (:func:`fleet_optimal_tuners`, the kinds ``KTF-opt`` and ``CTF-opt``): the
prior is the benchmark's (:func:`~turbotrack.benchmark.prior.load_prior`, see
:func:`fleet_prior_design`), and the sensor errors are not zero: R = the fleet's sensor biases plus
its noise averaged over a settled window. A filter whose tuners fit the informative sensors
exactly (as many tuners as sensors that see the health) estimates thrust as ``k_T y`` with
``k_T = Sz T (Sy T)^-1``; any gain k can be reached that way, since it only asks the tuners' span
to lie in the null space of the row ``w = Sz - k Sy`` (nh - 1 dimensions) and ``Sy T`` to be
invertible. The tuners here reach the linear minimum-mean-square gain itself,
``k* = Sz M2 Sy' (Sy M2 Sy' + R)^-1``, with ``T = (I - M2 w' w / (w M2 w')) M2 Sy'`` (w for k*:
the noise-free optimum ``M2 Sy'`` projected, in the prior's metric, onto that null space; it is
``M2 Sy'`` itself when R = 0). M2 = P + mu mu' is the prior's second moment about the healthy
engine: the tracking filters start from a healthy onboard model and their steady estimate has
no offset, so the best of them minimizes E[e^2] about zero, the fleet's mean wear included.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from ..engine.layout import HEALTH_NAMES
from ..control.baseline import control_signals
from ..linear.linearize import linearize
from ..errors import InputError
from ..memo import Memo, engine_alive, point_key


@dataclass(frozen=True)
class Tuners:
    """names [p] and matrix [nh x p]: health modifiers = matrix @ tuner values; ``health`` the
    engine's health names (the rows)."""

    names: tuple
    matrix: np.ndarray
    health: tuple = HEALTH_NAMES

    @classmethod
    def named(cls, names, health=HEALTH_NAMES) -> "Tuners":
        """The tuners that are health parameters themselves (e.g. the paper's efficiencies)."""
        names = tuple(names)
        health = tuple(health)
        T = np.zeros((len(health), len(names)))
        for j, n in enumerate(names):
            T[health.index(n), j] = 1.0
        return cls(names, T, health)

    @property
    def is_named(self) -> bool:
        return all(n in self.health for n in self.names) and np.array_equal(
            self.matrix, Tuners.named(self.names, self.health).matrix
        )


def linear_model_for(engine, point, tuners: Tuners, sensors, unmeasured=("Fn",)):
    """The normalized linear model of ``engine`` at ``point`` with the health matrices G, H, M
    taken with respect to ``tuners`` (projected from all 8 health parameters if they are not
    plain health parameters).

    Kept per engine and point object (the objects held with the key, as :func:`fleet_prior_design`
    keeps its designs): the KTF and the CTF of a run are designed at the same point, and every run
    of a scenario on one engine at its design point, from the same model. Measured on P1 (KTF
    and CTF at the design point): 11.0 and 13.8 ms of a run's set-up, wall, on a loaded 2-core
    machine. Each call returns its own copy (:func:`_copied`: an estimator's ``linear_model``
    is public); a linearization that warned is not kept (the next run warns again)."""
    key = (
        id(engine),
        id(point),
        tuple(tuners.names),
        np.asarray(tuners.matrix, float).tobytes(),
        tuple(tuners.health),
        tuple(sensors),
        tuple(unmeasured),
    )
    hit = _MODELS.get(key)
    if hit is not None and hit[0] is engine and hit[1] is point:
        return _copied(hit[2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lm = _linear_model_for(engine, point, tuners, sensors, unmeasured)
    for w in caught:  # given on as they were raised
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
    if not caught:
        if len(_MODELS) >= 16:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = (engine, point, _copied(lm))
    return lm


_MODELS: dict = {}  # (engine, point, tuners, sensors) -> (engine, point, model): objects kept


def _copied(lm):
    """``lm`` anew: its arrays are read-only copies (LinearModel's ``__post_init__`` copies them
    again), its units and health new dicts."""
    return replace(lm, units=dict(lm.units), health=dict(lm.health))


def _linear_model_for(engine, point, tuners, sensors, unmeasured):
    if tuners.is_named:
        return linearize(engine, point, tuners=tuners.names, outputs=sensors, unmeasured=unmeasured)
    lm = linearize(
        engine, point, tuners=engine.health_names, outputs=sensors, unmeasured=unmeasured
    )
    T = tuners.matrix
    return replace(
        lm, G=lm.G @ T, H=lm.H @ T, M=lm.M @ T, tuners=tuners.names, h0=np.zeros(T.shape[1])
    )


def dc_sensitivities(lm):
    """(Sy, Sz): steady-state sensor and unmeasured-output sensitivities to the health
    parameters of a linear model (the states settled)."""
    Ai = np.linalg.inv(lm.A)
    return lm.H - lm.C @ Ai @ lm.G, lm.M - lm.Cz @ Ai @ lm.G


def optimal_tuners(engine, point=None, prior_std=0.02, sensors=None):
    """The steady-state optimal tuners (see the module docstring) for a prior standard deviation
    ``prior_std`` [fraction] of each health parameter (a scalar or one value per modifier),
    designed at ``point`` (default the design point) for ``sensors`` (default the control
    signals: N1, N2, P3, T5 on the reference engine). Returns a :class:`Tuners` with names q1..qm."""

    point = engine.design_point if point is None else point
    sensors = tuple(dict.fromkeys(control_signals(engine))) if sensors is None else sensors
    nh = len(engine.health_names)
    lm = linearize(engine, point, tuners=engine.health_names, outputs=sensors)
    Sy, _ = dc_sensitivities(lm)
    sd = np.broadcast_to(np.asarray(prior_std, float), (nh,))
    if np.any(sd <= 0) or not np.all(np.isfinite(sd)):
        raise InputError(f"prior_std = {prior_std!r} must be positive and finite")
    T = np.diag(sd**2) @ Sy.T
    T = T / np.max(np.abs(T), axis=0)
    return Tuners(tuple(f"q{j + 1}" for j in range(T.shape[1])), T, tuple(engine.health_names))


@dataclass(frozen=True, eq=False)
class FleetPriorDesign:
    """The steady linear model of one operating point and the fleet prior, normalized: ``Sy``
    [m x nh], ``Sz`` [nh] the sensors' and thrust's steady gains to the health modifiers
    ``health`` (inputs fixed), ``mean`` [nh] and ``P`` [nh x nh] the prior's mean and covariance
    of the health deviations (scatter, wear, map shape as equivalent health), ``bias`` [m] the
    sensors' bias std, ``noise`` [m] their per-sample noise std, ``window`` the samples a settled
    estimate averages the noise over (the tuner design's R)."""

    Sy: np.ndarray
    Sz: np.ndarray
    mean: np.ndarray
    P: np.ndarray
    bias: np.ndarray
    noise: np.ndarray
    window: int
    sensors: tuple
    health: tuple

    @property
    def M2(self) -> np.ndarray:
        """The prior's second moment about the healthy engine, P + mean mean'."""
        return self.P + np.outer(self.mean, self.mean)

    @property
    def R(self) -> np.ndarray:
        """The steady sensor error covariance: bias^2 + noise^2 / window (diagonal)."""
        return np.diag(self.bias**2 + self.noise**2 / self.window)

    @property
    def informative(self) -> np.ndarray:
        """Indices of the sensors whose steady reading depends on the health (not, e.g., the
        metered fuel flow at a known fuel input)."""
        a = np.max(np.abs(self.Sy), axis=1)
        return np.flatnonzero(a > 1e-9 * max(float(np.max(a)), 1e-300))

    def mmse_gain(self) -> np.ndarray:
        """k* [m]: the linear minimum-mean-square estimate of thrust, k* y (no offset)."""
        M2, Sy = self.M2, self.Sy
        return np.linalg.solve(Sy @ M2 @ Sy.T + self.R, Sy @ M2 @ self.Sz)

    def steady_error_moments(self, k) -> tuple:
        """(mean, variance) over the fleet of the constant error ``(k Sy - Sz) dh + k b`` of
        the steady estimate k y (the noise left out): mean a mu, variance a P a' + k Rb k'."""
        k = np.asarray(k, float)
        a = k @ self.Sy - self.Sz
        return float(a @ self.mean), float(a @ self.P @ a + k @ (self.bias**2 * k))

    def steady_error_variance(self, k, noise: bool = True) -> float:
        """E[e^2] of the steady thrust estimate k y (normalized): a M2 a' + k R k' with
        a = k Sy - Sz; ``noise=False``: the bias part of R only (the constant errors of one
        engine, the noise counted elsewhere)."""
        k = np.asarray(k, float)
        a = k @ self.Sy - self.Sz
        Rk = self.R if noise else np.diag(self.bias**2)
        return float(a @ self.M2 @ a + k @ Rk @ k)


def fleet_prior_design(
    engine,
    point=None,
    sensors=None,
    prior=None,
    *,
    map_shape: str = "local",
    noise_std: float | None = None,
    window_s: float = 2.0,
    dt: float = 0.02,
    step: float | None = None,
) -> FleetPriorDesign:
    """The :class:`FleetPriorDesign` of ``engine`` at ``point`` (default the design point) for
    ``sensors`` (default the control signals) and the fleet ``prior`` (a dict of
    :func:`~turbotrack.benchmark.prior.load_prior`, a path, or None: the packaged one).

    The prior: scatter (clipped normal, its exact variance), the wear pattern times a U(lo, hi)
    fraction (mean and rank-one covariance), and the map-shape error, which has no health
    parameter of its own: at one operating point a smooth distortion of a map is an offset of its
    flow and efficiency, so it enters as extra independent variance of those modifiers, with the
    local 1 sigma at ``point`` (``map_shape="local"``, :func:`turbotrack.engine.map_shape.
    local_std`, as the benchmark's limit does) or not at all (``"ignore"``). Sensor errors: each
    sensor's bias of its class and white noise of ``noise_std`` (default: the RMS of the prior's
    noise amplitudes), averaged over ``window_s`` [s] at ``dt`` for the tuner design. ``step``:
    the linearization's relative finite-difference step (None: chosen by its sweep; see
    :func:`start_design`)."""

    point = engine.design_point if point is None else point
    key = None
    if prior is None:  # the packaged prior: equal start points (every run of a fleet at one
        # flight condition, the filters of one run) share one design
        key = (
            point_key(point),
            None if sensors is None else tuple(sensors),
            map_shape,
            noise_std,
            window_s,
            dt,
            step,
        )
        hit = _DESIGNS.get(key, engine_alive(engine))
        if hit is not None:
            return hit
    d = _fleet_prior_design(engine, point, sensors, prior, map_shape, noise_std, window_s, dt, step)
    if key is not None:
        _DESIGNS.put(key, engine_alive(engine), d)
    return d


#: (point content, sensors, settings) of an engine -> its design (turbotrack.memo)
_DESIGNS = Memo(32)


def start_design(engine, start, sensors=None, prior=None) -> FleetPriorDesign:
    """The :class:`FleetPriorDesign` at a run's ``start`` point (a filter's calibrated thrust
    std), linearized with the finite-difference step that the step sweep chooses at the engine's
    design point (:func:`design_step`): one Jacobian instead of the sweep's seven, a run's
    largest set-up cost in the fleet studies (13 of 120 ms a B7 run). At the design point itself
    the sweep's own design."""
    if start is engine.design_point:
        return fleet_prior_design(engine, start, sensors, prior)
    step = design_step(engine, sensors)
    return fleet_prior_design(engine, start, sensors, prior, step=step)


def design_step(engine, sensors=None) -> float:
    """The relative finite-difference step that the step sweep of :func:`linearize` chooses
    at ``engine``'s design point for the fleet design's linear model (all health parameters,
    ``sensors`` measured, Fn unmeasured); one sweep per engine object and sensor set."""
    sensors = tuple(dict.fromkeys(control_signals(engine))) if sensors is None else tuple(sensors)
    hit = _STEPS.get(sensors, engine_alive(engine))
    if hit is not None:
        return hit
    lm = linearize(
        engine,
        engine.design_point,
        tuners=tuple(engine.health_names),
        outputs=sensors,
        unmeasured=("Fn",),
    )
    return _STEPS.put(sensors, engine_alive(engine), float(lm.step))


_STEPS = Memo(16)  # sensors of an engine -> the step (turbotrack.memo)


def _fleet_prior_design(
    engine, point, sensors, prior, map_shape, noise_std, window_s, dt, step=None
):
    from ..benchmark.limit import clipped_normal_variance
    from ..benchmark.prior import load_prior, sensor_kind

    if map_shape not in ("local", "ignore"):
        raise InputError(f"map_shape = {map_shape!r} is not one of local, ignore")
    if not (isinstance(window_s, (int, float)) and 0.0 <= window_s <= 3600.0):
        raise InputError(f"window_s = {window_s!r} must be in [0, 3600] s")
    if not isinstance(prior, dict):
        prior = _packaged() if prior is None else load_prior(prior)
    sensors = tuple(dict.fromkeys(control_signals(engine))) if sensors is None else tuple(sensors)
    health = tuple(engine.health_names)
    lm = linearize(engine, point, tuners=health, outputs=sensors, unmeasured=("Fn",), step=step)
    Sy, Sz = dc_sensitivities(lm)
    sc, w, ms = prior["scatter"], prior["wear"], prior["map_shape"]
    sd = np.array([sc["eff_std"] if h.endswith("_eff") else sc["flow_std"] for h in health])
    var = sd**2 * clipped_normal_variance(float(sc["clip_sigma"]))
    if map_shape == "local":
        from ..engine.map_shape import local_std

        loc = local_std(engine, point, float(ms["flow_std"]), float(ms["eff_std"]))
        var = var + np.array([float(loc.get(h, 0.0)) ** 2 for h in health])
    pattern = np.array([float(w["pattern"].get(h, 0.0)) for h in health])
    lo, hi = float(w["fraction_lo"]), float(w["fraction_hi"])
    P = np.diag(var) + (hi - lo) ** 2 / 12.0 * np.outer(pattern, pattern)
    if noise_std is None:
        amps = np.asarray(prior["noise"]["amplitudes"], float)
        noise_std = float(np.sqrt(np.mean(amps**2)))
    elif not (isinstance(noise_std, (int, float)) and 0.0 <= noise_std <= 0.05):
        raise InputError(f"noise_std = {noise_std!r} must be in [0, 0.05]")
    bias = np.array([float(prior["sensor_bias"][sensor_kind(s)]) for s in sensors])
    return FleetPriorDesign(
        Sy=np.asarray(Sy, float),
        Sz=np.asarray(Sz, float)[0],
        mean=0.5 * (lo + hi) * pattern,
        P=P,
        bias=bias,
        noise=np.full(len(sensors), float(noise_std)),
        window=max(1, int(round(window_s / dt))),
        sensors=sensors,
        health=health,
    )


def _packaged() -> dict:
    """The packaged fleet prior, parsed once per process (read here, never changed: every run's
    start design read it, 1 ms of TOML a B7 run)."""
    from ..benchmark.prior import load_prior

    hit = _PRIOR.get(None)
    return hit if hit is not None else _PRIOR.put(None, (), load_prior(None))


_PRIOR = Memo(1)


def fleet_optimal_tuners(design: FleetPriorDesign) -> Tuners:
    """The optimal tuners of a :class:`FleetPriorDesign` (see the module docstring): one per
    informative sensor, whose exact fit of those sensors gives the linear MMSE estimate of
    thrust, ``k* y``. Where no exact fit reaches k* (thrust itself a combination of the sensors'
    gains, ``Sz`` in the row space of ``Sy``, as with the production suite on the reference
    engine: every exact fit then gives the same unbiased gain; or as many informative sensors as
    health parameters), the noise-free optimum ``M2 Sy'``. Names q1..qp. The estimate depends on
    the tuners' span only; the basis is the decoupled one, ``Sy T = I`` on the informative
    sensors: settled, tuner j is the relative deviation of informative sensor j that the health
    explains (a natural unit, and no tuner value is a small difference of large ones)."""

    d = design
    idx = d.informative
    if idx.size == 0:
        raise InputError(f"sensors {list(d.sensors)}: none of them sees the health parameters")
    Sy, M2 = d.Sy[idx], d.M2
    sv = np.linalg.svd(Sy, compute_uv=False)
    if sv[-1] <= 1e-8 * sv[0] or idx.size > len(d.health):
        raise InputError(
            f"sensors {[d.sensors[i] for i in idx]}: their steady gains to the health parameters "
            "are not independent; one tuner per independent sensor cannot be fitted"
        )
    sub = replace(d, Sy=Sy, bias=d.bias[idx], noise=d.noise[idx])
    T0 = M2 @ Sy.T
    w = d.Sz - sub.mmse_gain() @ Sy
    den = float(w @ M2 @ w)
    T = T0
    if den > 1e-300:
        Tw = T0 - np.outer(M2 @ w, w @ T0) / den
        if np.linalg.cond(Sy @ Tw) < 1e8 * np.linalg.cond(Sy @ T0):
            T = Tw
    T = T @ np.linalg.inv(Sy @ T)  # decoupled: settled, tuner j explains sensor j alone
    return Tuners(tuple(f"q{j + 1}" for j in range(T.shape[1])), T, d.health)


def thrust_estimate_map(lm_full, tuners: Tuners):
    """The steady-state map from sensor deviations to the thrust deviation of a filter with these
    tuners that fits the sensors exactly: Sz T (Sy T)^-1 (normalized units)."""
    Sy, Sz = dc_sensitivities(lm_full)
    T = tuners.matrix
    return Sz @ T @ np.linalg.inv(Sy @ T)
