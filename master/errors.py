"""The errors a user is shown, in two branches, and the one line that shows them.

- :class:`InputError`: the input cannot be accepted (a bad scenario, sweep file,
  road file, FMU or output folder). Nothing ran; ``cbv`` exits with status 2.
  The physics' own :class:`~cbv_cosim.common.errors.ModelError` (a parameter the
  model rejects) is input too.
- :class:`RunError`: a run started and failed (a coupling that did not converge,
  an FMU that returned an error); ``time`` is the simulated time when known, and
  ``cbv`` exits with status 1. The physics'
  :class:`~cbv_cosim.common.errors.ConvergenceError` (a Newton iteration that did
  not converge) is a run error too, and so is an ``OSError`` while writing.

:func:`describe` gives the one-line message and the exit status of any exception;
the CLI, the sweep's error rows and the paper's run failures all use it.
"""

from __future__ import annotations

from cbv_cosim.common.errors import ConvergenceError, ModelError

EXIT_FAILED = 1  # a run (or build, or bench) failed
EXIT_INPUT = 2  # the command line or the input is wrong: nothing was run


class InputError(ModelError):
    """Input that cannot be accepted; the message is one line naming the file or key.

    A kind of the physics' ModelError (a ValueError): whatever the model or the
    tool cannot accept is input."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


class RunError(RuntimeError):
    """A run that failed while running; ``time`` is the simulated time, if known."""

    def __init__(self, message: str, time: float | None = None):
        super().__init__(message)
        self.time = time


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM stopped a run between two steps; ``time`` is the simulated
    time reached. A KeyboardInterrupt, so that ``except Exception`` lets it pass."""

    def __init__(self, time: float | None = None):
        super().__init__("interrupted" if time is None else f"interrupted at t = {time:.6g} s")
        self.time = time


# Errors whose message is written for the user as it is; anything else is shown
# with its class name, which is then the most useful single word.
INPUT_ERRORS: tuple[type[BaseException], ...] = (ModelError,)  # InputError among them
RUN_ERRORS: tuple[type[BaseException], ...] = (RunError, ConvergenceError, OSError)


def one_line(text: object) -> str:
    """``text`` with every run of white space (newlines included) made one space."""
    return " ".join(str(text).split())


def describe(exc: BaseException) -> tuple[str, int]:
    """The one-line message of ``exc`` and the exit status it ends a command with."""
    text = one_line(exc)
    if isinstance(exc, INPUT_ERRORS):
        return text or type(exc).__name__, EXIT_INPUT
    if isinstance(exc, RUN_ERRORS):
        return text or type(exc).__name__, EXIT_FAILED
    return (f"{type(exc).__name__}: {text}" if text else type(exc).__name__), EXIT_FAILED


__all__ = ["EXIT_FAILED", "EXIT_INPUT", "InputError", "Interrupted", "RunError", "describe",
           "one_line"]
