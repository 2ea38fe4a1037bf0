"""Exceptions and warnings of turbotrack. Each subclasses a built-in so callers can catch broadly."""

from __future__ import annotations


class TurbotrackError(Exception):
    """Base class of every turbotrack error."""


class EngineDefinitionError(TurbotrackError, ValueError):
    """An engine definition file is malformed or incomplete (the message names the field)."""


class EnvelopeError(TurbotrackError, ValueError):
    """An operating point or input outside the supported range (the message names it and the range)."""


class MatchingError(TurbotrackError, RuntimeError):
    """The Newton-Raphson matching did not converge; ``result`` holds the solver diagnostics."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class SurgeError(MatchingError):
    """The matched operating point lies beyond a compressor's surge line."""


class OffMapWarning(UserWarning):
    """A converged operating point reads a component map outside its tabulated range."""


class OutputError(TurbotrackError, OSError):
    """An output file or folder cannot be written, or the folder is in use by another run (the
    message names the file and the reason)."""


class Interrupted(TurbotrackError):
    """A run was interrupted (SIGINT / SIGTERM); what it had computed is kept."""


class OffMapError(MatchingError):
    """A converged operating point reads a component map further beyond its table than the
    documented margin (:data:`turbotrack.engine.model.OFFMAP_MARGIN`); the message names the
    component, the axis and how far."""
