"""Errors raised by the physics, shared by both FMU bundles and the master."""

from __future__ import annotations


class ModelError(ValueError):
    """A parameter or input that the model cannot accept."""


class ConvergenceError(RuntimeError):
    """A Newton iteration that did not reach its tolerance; names the time."""

    def __init__(self, message: str, time: float | None = None):
        super().__init__(message)
        self.time = time
