"""Batch runs that scale out: Monte Carlo over sensor-noise seeds and fleet health scatter."""

__all__ = ["MonteCarloSpec", "run_montecarlo", "montecarlo_command", "read_series"]


def __getattr__(name):
    # on first use: montecarlo imports dask.distributed (a third of a second), which a module
    # of this package imported for itself (the paper study's run record, plain answers) needs not
    if name == "read_series":
        from .series import read_series

        return read_series
    if name in __all__:
        from . import montecarlo

        return getattr(montecarlo, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
