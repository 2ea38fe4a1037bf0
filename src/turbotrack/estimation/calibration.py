"""The calibrated thrust standard deviation of the KTF and the CTF (their ``Fn_std_<name>``).

A tracking filter with p tuners cannot see the health parameters outside them: whatever the
sensors read of those, and the sensors' biases, its tuners absorb, and its thrust is off by a
constant for the whole run. Its own covariance (the KTF's design P, from the paper's Q and R) knows
nothing of that. The calibrated variance is the filter's error as a linear estimator under the
fleet prior (:func:`~turbotrack.estimation.tuners.fleet_prior_design`), two independent parts:

- **steady**: settled, the filter's tuners are a linear function of the sensor residuals,
  ``eta = G r`` (the KTF: the fixed point of its design, ``G = [0 I] (-(Abar - K Cbar)^-1 K)``,
  the exact fit of its design model when it has as many tuners as informative sensors; the CTF:
  ``G = (S Sy T)^-1 S``, its integral action nulls S e at the operating point's own gains), so its
  thrust is ``k r`` with ``k = Sz T G`` and its error ``(k Sy - Sz) dh + k b``: mean
  ``a mu`` (the error at the fleet's mean wear: the filters start from a healthy model) and
  variance ``a P a' + k Rb k'`` (Rb the biases);
- **noise**: the filter's response to the sensors' white noise (the prior's RMS amplitude per
  sample), the stationary variance of its discrete closed loop (a Lyapunov equation): the KTF's
  ``delta[k+1] = Phi delta + Gamma n`` (with, in ``indirect`` mode, the onboard model's speeds
  driven by the tuners), the CTF's loop of
  :func:`~turbotrack.estimation.design.ctf_discrete_closed_loop` with the noise entering as
  ``dt Ke n``.

The error over the fleet is then N(a mu, steady + noise); the std reported is the one whose
interval +- 1.96 std covers 95 % of it (:func:`interval_std`: the error's std where its mean is 0,
a little more than it where the mean wear leaves a mean error; the root mean square would
over-cover, 97 % for the paper's KTF).

Both are computed once, at the filter's ``start`` operating point (the run's initial condition:
one linearization of the onboard model over every health parameter there), and compiled as the
constant relative std ``fn_std_rel`` (the per-sample step reports |F| x it).

What neither part holds is **model form**: the onboard model is not the real engine beyond the
prior's unknowns (heat soak the informed model lacks, the map shape beyond its local linear
term, the nonlinearity over the fleet's health spread, the filter still converging from its
healthy start in a short run, transients). That part is measured, not derived: a third,
independent, zero-mean term of std ``s_mf``, so that the std reported is
``sqrt(s95^2 + s_mf^2)`` (s95 the prior's interval std). ``s_mf`` is data
(``estimation/data/model_form.toml``, :func:`model_form_table`), fitted on the benchmark's
``dev`` split (never ``test``: :mod:`.model_form`) as the smallest std that makes the 95 %
interval cover 95 % of the dev runs' samples after the start-up, per estimator kind, sensor
set, onboard fidelity and flight regime, with its provenance (split, seed, engines, cases).
It is looked up by the onboard model's fidelity (:func:`onboard_fidelity`): an onboard model that
leaves nothing of its definition out (the ideal setting, the linear toy) has no model-form
error and gets 0; a fidelity, kind or sensor set the table does not hold gets 0 too, and says
so (``std_parts["model_form_source"]``). ``thrust_std = "prior"`` leaves the term out.

The EKF (:mod:`.ekf`) has no fleet-prior part: its own gain design's covariance gives its
std, which it combines with its entries' term the same way, ``sqrt(cz P+ cz' + s_mf^2)``
(:func:`model_form_std` with kind ``EKF``; measured on that covariance's std).
"""

from __future__ import annotations

import math
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from ..errors import ScenarioError
from ..memo import Memo, array_key
from .design import ctf_discrete_closed_loop, zoh
from .learned_kernel import Z95  # the 97.5 % normal quantile, defined once

MODEL_FORM_FILE = "model_form.toml"  # the packaged model-form table (estimation/data)
MODEL_FORM_FORMAT = "turbotrack-model-form-1"


def _stationary_var(Acl, B, c, noise_var) -> float:
    """c Sigma c' with Sigma = Acl Sigma Acl' + B diag(noise_var) B'; NaN where the discrete
    closed loop is not stable (no stationary variance: the filter reports no std, and its run
    meets the divergence guard, which is what a user who gives such gains asks to see)."""
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if not rho < 1.0:
        return math.nan
    Q = (B * np.asarray(noise_var, float)[None, :]) @ B.T
    S = solve_discrete_lyapunov(Acl, 0.5 * (Q + Q.T))
    return float(max(c @ S @ c, 0.0))


def ktf_steady_gain(core) -> np.ndarray:
    """G [p x m]: the KTF's settled tuners per constant residual (its design model's fixed
    point), for the continuous or the discrete design."""
    na, n = core.Abar.shape[0], core.n
    if core.design == "continuous":
        x = -np.linalg.solve(core.Abar - core.K @ core.Cbar, core.K)
    else:
        A = np.eye(na) - core.Phi_p @ (np.eye(na) - core.K @ core.Cbar)
        x = np.linalg.solve(A, core.Phi_p @ core.K)
    return x[n:]


def ktf_noise_variance(core, lm, noise_std, dt, mode="indirect") -> float:
    """The stationary variance of the KTF's normalized thrust under white sensor noise of
    ``noise_std`` (per sample, one per sensor or a scalar); ``lm`` its design linear model
    (tuner-projected). ``indirect``: thrust from the onboard model, its speeds driven by the
    tuners (ZOH of (A, G)); ``direct``: from the augmented model's thrust row. Computed once per
    process for equal inputs (:mod:`turbotrack.memo`: every run of a fleet at one noise level)."""
    key = ("ktf", core.design, int(core.n), mode, float(dt)) + array_key(
        np.asarray(noise_std, float),
        core.Abar,
        core.Cbar,
        core.K,
        core.Czbar[0],
        getattr(core, "Phi", None),
        getattr(core, "Gamma", None),
        getattr(core, "Phi_p", None),
        lm.A,
        lm.G,
        lm.M[0],
        lm.Cz[0],
    )
    hit = _VARIANCES.get(key)
    if hit is None:
        hit = _VARIANCES.put(key, (), _ktf_noise_variance(core, lm, noise_std, dt, mode))
    return hit


def _ktf_noise_variance(core, lm, noise_std, dt, mode):
    m = core.Cbar.shape[0]
    nv = np.broadcast_to(np.asarray(noise_std, float) ** 2, (m,))
    na, n = core.Abar.shape[0], core.n
    if core.design == "continuous":
        Acl, B = core.Phi, core.Gamma
    else:
        Acl = core.Phi_p @ (np.eye(na) - core.K @ core.Cbar)
        B = core.Phi_p @ core.K
    if mode == "direct":
        return _stationary_var(Acl, B, np.asarray(core.Czbar[0], float), nv)
    # [delta (na), x_onboard (n)]: x_o[k+1] = Po x_o + Go eta[k+1], eta[k+1] = E delta[k+1]
    Po, Go = zoh(lm.A, lm.G, dt)
    E = np.zeros((na - n, na))
    E[:, n:] = np.eye(na - n)
    Aa = np.block([[Acl, np.zeros((na, n))], [Go @ E @ Acl, Po]])
    Ba = np.vstack([B, Go @ E @ B])
    c = np.concatenate([np.asarray(lm.M[0], float) @ E, np.asarray(lm.Cz[0], float)])
    return _stationary_var(Aa, Ba, c, nv)


def ctf_noise_variance(lm, Ke, Kx, S, noise_std, dt) -> float:
    """The stationary variance of the CTF's normalized thrust (the onboard model's, state
    ``internal``) under white sensor noise; ``S`` its error projection (I with as many sensors
    as tuners), ``Ke`` [p x m] = Ke_r S its integral gain. Once per process for equal inputs, as
    :func:`ktf_noise_variance`."""
    key = ("ctf", float(dt)) + array_key(
        np.asarray(noise_std, float), Ke, Kx, S, lm.A, lm.G, lm.C, lm.H, lm.M[0], lm.Cz[0]
    )
    hit = _VARIANCES.get(key)
    if hit is None:
        hit = _VARIANCES.put(key, (), _ctf_noise_variance(lm, Ke, Kx, S, noise_std, dt))
    return hit


#: the filters' stationary noise variances by the content of their inputs (turbotrack.memo)
_VARIANCES = Memo(64)


def _ctf_noise_variance(lm, Ke, Kx, S, noise_std, dt):
    Ke, S = np.asarray(Ke, float), np.asarray(S, float)
    m, n = Ke.shape[1], lm.A.shape[0]
    nv = np.broadcast_to(np.asarray(noise_std, float) ** 2, (m,))
    Ke_r = Ke if S.shape[0] == S.shape[1] and np.allclose(S, np.eye(m)) else Ke @ np.linalg.pinv(S)
    Acl = ctf_discrete_closed_loop(lm.A, lm.G, S @ lm.C, S @ lm.H, Ke_r, Kx, dt)
    _, Gam = zoh(lm.A, lm.G, dt)
    p = Ke.shape[0]
    B = np.vstack([Gam @ (dt * Ke), np.zeros((n, m)), dt * Ke])
    c = np.concatenate([np.asarray(lm.Cz[0], float), np.zeros(n), np.asarray(lm.M[0], float)])
    assert c.size == 2 * n + p
    return _stationary_var(Acl, B, c, nv)


def steady_moments(design, T, G) -> tuple:
    """(mean, variance) of the steady part (see the module docstring) of a filter whose settled
    tuners are ``G r`` and whose onboard model's health is ``T eta``, under the
    :class:`~turbotrack.estimation.tuners.FleetPriorDesign` ``design`` (of the operating point
    where it is computed)."""
    k = design.Sz @ np.asarray(T, float) @ np.asarray(G, float)
    return design.steady_error_moments(k)


def interval_std(mean: float, var: float, level: float = 0.95) -> float:
    """The std s95 whose interval +- z s95 (z the normal quantile of ``level``, 1.96) covers
    ``level`` of an error N(mean, var): the error's own std when its mean is 0, more when the
    fleet's mean wear leaves the filter a mean error (found by bisection)."""
    from math import erf, sqrt

    if not (math.isfinite(var) and math.isfinite(mean)):  # no stationary variance: no std
        return math.nan
    sd = sqrt(max(var, 0.0))
    if mean == 0.0 or sd == 0.0:
        return sd if mean == 0.0 else abs(mean) / Z95
    z = Z95

    def cover(s):
        lo, hi = (-z * s - mean) / sd, (z * s - mean) / sd
        return 0.5 * (erf(hi / sqrt(2.0)) - erf(lo / sqrt(2.0)))

    a, b = 0.0, (abs(mean) + 5.0 * sd) / z
    for _ in range(100):
        m = 0.5 * (a + b)
        a, b = (m, b) if cover(m) < level else (a, m)
    return 0.5 * (a + b)


def thrust_std(design, T, G, noise_var, model_form_std: float = 0.0) -> tuple:
    """(the calibrated relative std, its parts {mean, steady, noise, rms, prior95, model_form}):
    the error over the fleet is N(mean, steady^2 + noise^2) (normalized thrust), reported as
    :func:`interval_std` (so that F +- 1.96 std covers 95 % of it: ``prior95``), combined in
    quadrature with the measured model-form std (:func:`model_form_std`); ``rms`` the prior
    part's root mean square."""
    mu, var = steady_moments(design, T, G)
    tot = var + noise_var
    s95 = interval_std(mu, tot)
    mf = float(model_form_std)
    parts = {
        "mean": mu,
        "steady": float(np.sqrt(var)),
        "noise": float(np.sqrt(noise_var)),
        "rms": float(np.sqrt(mu * mu + tot)),
        "prior95": s95,
        "model_form": mf,
    }
    return (float(np.hypot(s95, mf)) if mf > 0.0 else s95), parts


# -- the model-form term: data measured on the dev split (see the module docstring) ----------


def onboard_fidelity(engine) -> str | None:
    """The onboard fidelity level (:data:`~turbotrack.engine.effects.FIDELITY`) of ``engine``
    (an :class:`~turbotrack.engine.model.EngineModel`): the level whose left-out effects are the
    ones this model leaves out of its definition's; None where it leaves none out (the model is
    its definition: no model-form error), ``"custom"`` for another selection."""
    from ..engine.effects import FIDELITY

    arch = engine.arch
    configured = set(arch.configured)
    left = configured - set(arch.effects)
    if not left:
        return None
    for level, off in FIDELITY.items():
        if left == configured & set(off):
            return level
    return "custom"


def _num(v, where, lo=-math.inf, hi=math.inf):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
        raise ScenarioError(f"{where} = {v!r} must be a number in [{lo}, {hi}]")
    return float(v)


def check_model_form_table(doc: dict, src: str) -> dict:
    """Check a model-form table (the TOML document): ``format``, ``[provenance]`` (split dev or
    train, seed, engines, cases, onboard), ``[[entries]]`` each with ``definition``,
    ``onboard``, ``kind``, ``sensors`` and ``[[entries.regimes]]`` (``name``, ``std_pct`` in
    [0, 5], ``bounds``: {start-point attribute: [lo, hi]}). Returns it."""
    if not isinstance(doc, dict) or doc.get("format") != MODEL_FORM_FORMAT:
        raise ScenarioError(f"{src}: format must be {MODEL_FORM_FORMAT!r}")
    prov = doc.get("provenance")
    if not isinstance(prov, dict) or prov.get("split") not in ("train", "dev"):
        raise ScenarioError(
            f"{src}: [provenance] split must be 'train' or 'dev' (never the test split)"
        )
    for k in ("seed", "engines"):
        _num(prov.get(k), f"{src}: [provenance] {k}", 0)
    entries = doc.get("entries")
    if not isinstance(entries, list) or not entries:
        raise ScenarioError(f"{src}: [[entries]] must be a non-empty list")
    for i, e in enumerate(entries):
        w = f"{src}: entries[{i}]"
        for k in ("definition", "onboard", "kind"):
            if not isinstance(e.get(k), str) or not e[k]:
                raise ScenarioError(f"{w}.{k} must be a non-empty string")
        if not isinstance(e.get("sensors"), list) or not all(
            isinstance(s, str) for s in e["sensors"]
        ):
            raise ScenarioError(f"{w}.sensors must be a list of sensor names")
        regs = e.get("regimes")
        if not isinstance(regs, list) or not regs:
            raise ScenarioError(f"{w}.regimes must be a non-empty list")
        for j, r in enumerate(regs):
            wr = f"{w}.regimes[{j}]"
            _num(r.get("std_pct"), f"{wr}.std_pct", 0.0, 5.0)
            b = r.get("bounds", {})
            if not isinstance(b, dict):
                raise ScenarioError(f"{wr}.bounds must be a table of [lo, hi]")
            for name, v in b.items():
                if not (isinstance(v, list) and len(v) == 2):
                    raise ScenarioError(f"{wr}.bounds.{name} must be [lo, hi]")
                lo, hi = (_num(x, f"{wr}.bounds.{name}") for x in v)
                if not lo <= hi:
                    raise ScenarioError(f"{wr}.bounds.{name} = {v!r}: need lo <= hi")
    return doc


@lru_cache(maxsize=8)
def _load_table(path: str | None) -> dict:
    import tomllib

    if path is None:
        res = resources.files("turbotrack.estimation").joinpath("data", MODEL_FORM_FILE)
        if not res.is_file():
            return {}
        text, src = res.read_text(encoding="utf-8"), f"estimation/data/{MODEL_FORM_FILE}"
    else:
        text, src = Path(path).read_text(encoding="utf-8"), str(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{src}: not a valid TOML file ({exc})") from None
    return check_model_form_table(doc, src)


def model_form_table(path=None) -> dict:
    """The model-form table (``path``, or the packaged one; {} where none is packaged)."""
    return _load_table(None if path is None else str(path))


def model_form_std(engine, kind: str, sensors, point, table=None) -> tuple:
    """(relative std, source) of the model-form term for the filter ``kind`` on the onboard
    model ``engine`` with ``sensors``, started at ``point``: the table's entry of the engine's
    definition (its file's name: ``reference-real``), fidelity (:func:`onboard_fidelity`),
    kind and sensors, its first regime whose bounds hold ``point`` (the largest regime's std
    where none does: outside the measured envelope the term is not smaller than inside it).
    (0.0, why) where no entry applies."""
    level = onboard_fidelity(engine)
    if level is None:
        return 0.0, "none: the onboard model is its definition (no model-form error)"
    name = Path(engine.definition.source).stem  # the packaged definition's name
    e = model_form_entry(engine, kind, sensors, table)
    if e is None:
        return 0.0, f"not measured for {name}/{level}/{kind} on {','.join(sensors)}"
    for r in e["regimes"]:
        if all(lo <= float(getattr(point, a)) <= hi for a, (lo, hi) in r["bounds"].items()):
            return r["std_pct"] / 100.0, f"{name}/{level}/{kind}: {r['name']}"
    big = max(e["regimes"], key=lambda r: r["std_pct"])
    return big["std_pct"] / 100.0, f"{name}/{level}/{kind}: outside, {big['name']}"


def model_form_entry(engine, kind: str, sensors, table=None):
    """The model-form table's entry (a dict with its ``regimes``) of the onboard model
    ``engine``'s definition (its file's name) and fidelity (:func:`onboard_fidelity`), the filter
    ``kind`` and ``sensors``, or None (no entry, or the onboard model is its definition)."""
    level = onboard_fidelity(engine)
    if level is None:
        return None
    tab = model_form_table() if table is None else table
    name = Path(engine.definition.source).stem
    for e in tab.get("entries", ()):
        if (e["definition"], e["onboard"], e["kind"]) == (name, level, kind) and tuple(
            e["sensors"]
        ) == tuple(sensors):
            return e
    return None


def fit_model_form_std(err, std, level: float = 0.95) -> float:
    """The smallest s >= 0 with which the intervals +- z sqrt(std^2 + s^2) (z the normal
    quantile of ``level``) cover ``level`` of the errors ``err`` (relative, any shape; ``std``
    the prior's interval stds of the same samples): 0 where they already do (bisection)."""
    from scipy.stats import norm

    z = float(norm.ppf(0.5 + level / 2.0))
    e, s = np.abs(np.ravel(err)), np.ravel(np.broadcast_to(std, np.shape(err)))
    ok = np.isfinite(e) & np.isfinite(s)
    e, s = e[ok], s[ok]
    if e.size == 0:
        raise ScenarioError("fit_model_form_std: no finite samples")

    def cover(x):
        return float(np.mean(e <= z * np.sqrt(s * s + x * x)))

    if cover(0.0) >= level:
        return 0.0
    lo, hi = 0.0, float(np.max(e)) / z + 1e-12
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cover(mid) < level else (lo, mid)
    return hi


__all__ = [
    "ktf_steady_gain",
    "ktf_noise_variance",
    "ctf_noise_variance",
    "steady_moments",
    "interval_std",
    "thrust_std",
    "onboard_fidelity",
    "model_form_table",
    "check_model_form_table",
    "model_form_std",
    "fit_model_form_std",
]
