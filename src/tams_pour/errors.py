"""The package's errors: one family, so that callers catch what the package raises on purpose
and nothing else (a bug stays a traceback).

Each is also the built-in error its callers expect (``ValueError`` for bad input, files and
configuration; ``RuntimeError`` for a plan or a motion that could not be made), and every
message names the input and the reason.
"""
from __future__ import annotations

__all__ = ['PourError', 'ConfigError', 'ExtractionError', 'RequestRefused', 'PlanningError',
           'ExecutionError', 'TrajectoryRefused', 'Canceled']


class PourError(Exception):
    """Anything tams_pour refuses or cannot do, with the reason."""


class ConfigError(PourError, ValueError):
    """A configuration file or parameter that cannot be used."""


class ExtractionError(PourError, ValueError):
    """A recording or a bag of motions that cannot be read or cut."""


class RequestRefused(PourError, ValueError):
    """A request that is bad or would spill, drop the bottle or collide."""


class PlanningError(PourError, RuntimeError):
    """No plan; ``attempts`` says what was tried and why each failed."""

    def __init__(self, message: str, attempts: list | None = None) -> None:
        super().__init__(message)
        self.attempts = attempts or []


class ExecutionError(PourError, RuntimeError):
    """The arm could not be used: no driver, no joint states, the driver went away."""


class TrajectoryRefused(ExecutionError):
    """A trajectory that was not sent because it breaks a limit (the reason names it)."""


class Canceled(PourError):
    """The caller cancelled the work under way (planning stops at its next check)."""
