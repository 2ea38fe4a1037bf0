"""Tracking filters: the Kalman tracking filter (KTF) and the controller tracking filter (CTF),
behind one interface, with their design routines."""

from .base import (
    DEFAULT_TUNERS, EstimatorError, OnboardModel, TrackingFilter, estimator_names, make_estimator,
)
from .ctf import CTFCore, ControllerTrackingFilter
from .design import (
    ctf_augmented, ctf_discrete_closed_loop, ctf_gains, discretize_filter, ktf_augmented, ktf_gain,
    ktf_gain_discrete,
)
from .ekf import ExtendedKalmanFilter
from .ktf import KalmanTrackingFilter, KTFCore
from .tuners import Tuners, optimal_tuners

__all__ = [
    "TrackingFilter", "KalmanTrackingFilter", "ControllerTrackingFilter", "ExtendedKalmanFilter", "KTFCore", "CTFCore",
    "OnboardModel", "EstimatorError", "make_estimator", "estimator_names", "DEFAULT_TUNERS",
    "ktf_augmented", "ktf_gain", "ktf_gain_discrete", "discretize_filter", "ctf_augmented",
    "ctf_gains", "ctf_discrete_closed_loop", "Tuners", "optimal_tuners",
]
