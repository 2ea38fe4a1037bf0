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

from ..engine.layout import HEALTH_NAMES
from ..control.baseline import control_signals
from ..linear.linearize import linearize
from ..errors import InputError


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
    plain health parameters)."""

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


def thrust_estimate_map(lm_full, tuners: Tuners):
    """The steady-state map from sensor deviations to the thrust deviation of a filter with these
    tuners that fits the sensors exactly: Sz T (Sy T)^-1 (normalized units)."""
    Sy, Sz = dc_sensitivities(lm_full)
    T = tuners.matrix
    return Sz @ T @ np.linalg.inv(Sy @ T)
