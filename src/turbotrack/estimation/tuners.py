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
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..engine import layout as L


@dataclass(frozen=True)
class Tuners:
    """names [p] and matrix [8 x p]: health modifiers = matrix @ tuner values."""

    names: tuple
    matrix: np.ndarray

    @classmethod
    def named(cls, names) -> "Tuners":
        """The tuners that are health parameters themselves (e.g. the paper's efficiencies)."""
        names = tuple(names)
        T = np.zeros((L.N_HEALTH, len(names)))
        for j, n in enumerate(names):
            T[L.HEALTH_NAMES.index(n), j] = 1.0
        return cls(names, T)

    @property
    def is_named(self) -> bool:
        return all(n in L.HEALTH_NAMES for n in self.names) and np.array_equal(
            self.matrix, Tuners.named(self.names).matrix)


def linear_model_for(engine, point, tuners: Tuners, sensors, unmeasured=("Fn",)):
    """The normalized linear model of ``engine`` at ``point`` with the health matrices G, H, M
    taken with respect to ``tuners`` (projected from all 8 health parameters if they are not
    plain health parameters)."""
    from ..linear import linearize
    if tuners.is_named:
        return linearize(engine, point, tuners=tuners.names, outputs=sensors,
                         unmeasured=unmeasured)
    lm = linearize(engine, point, tuners=L.HEALTH_NAMES, outputs=sensors, unmeasured=unmeasured)
    T = tuners.matrix
    return replace(lm, G=lm.G @ T, H=lm.H @ T, M=lm.M @ T, tuners=tuners.names,
                   h0=np.zeros(T.shape[1]))


def dc_sensitivities(lm):
    """(Sy, Sz): steady-state sensor and unmeasured-output sensitivities to the health
    parameters of a linear model (the states settled)."""
    Ai = np.linalg.inv(lm.A)
    return lm.H - lm.C @ Ai @ lm.G, lm.M - lm.Cz @ Ai @ lm.G


def optimal_tuners(engine, point=None, prior_std=0.02, sensors=("N1", "N2", "P3", "T5")):
    """The steady-state optimal tuners (see the module docstring) for a prior standard deviation
    ``prior_std`` [fraction] of each health parameter (a scalar or 8 values), designed at
    ``point`` (default the design point). Returns a :class:`Tuners` with names q1..qm."""
    from ..linear import linearize
    point = engine.design_point if point is None else point
    lm = linearize(engine, point, tuners=L.HEALTH_NAMES, outputs=sensors)
    Sy, _ = dc_sensitivities(lm)
    sd = np.broadcast_to(np.asarray(prior_std, float), (L.N_HEALTH,))
    if np.any(sd <= 0) or not np.all(np.isfinite(sd)):
        raise ValueError(f"prior_std = {prior_std!r} must be positive")
    T = np.diag(sd ** 2) @ Sy.T
    T = T / np.max(np.abs(T), axis=0)
    return Tuners(tuple(f"q{j + 1}" for j in range(T.shape[1])), T)


def thrust_estimate_map(lm_full, tuners: Tuners):
    """The steady-state map from sensor deviations to the thrust deviation of a filter with these
    tuners that fits the sensors exactly: Sz T (Sy T)^-1 (normalized units)."""
    Sy, Sz = dc_sensitivities(lm_full)
    T = tuners.matrix
    return Sz @ T @ np.linalg.inv(Sy @ T)
