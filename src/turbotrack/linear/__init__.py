"""Linear models: normalized small-perturbation state-space models of the engine (the paper's
eq. 1-3), the paper's printed reference model, and schedules of linear models over the envelope."""

from .linearize import (
    DEFAULT_TUNERS,
    OUTPUT_NAMES,
    SWEEP_STEPS,
    LinearModel,
    linearize,
    linearize_function,
    linearize_report,
    n1c_to_n1,
    observability,
    pla_to_n1c_checked,
)
from .interop import load_model_file, save_model, state_space
from .paper_model import PaperModel, paper_model
from .schedule import LinearSchedule, linear_schedule

__all__ = [
    "LinearModel",
    "linearize",
    "linearize_function",
    "linearize_report",
    "observability",
    "pla_to_n1c_checked",
    "n1c_to_n1",
    "paper_model",
    "PaperModel",
    "LinearSchedule",
    "linear_schedule",
    "OUTPUT_NAMES",
    "DEFAULT_TUNERS",
    "SWEEP_STEPS",
    "state_space",
    "save_model",
    "load_model_file",
]
