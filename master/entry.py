"""The ``cbv`` program's entry point (pyproject.toml's ``[project.scripts]``).

Loading the CLI imports numpy, scipy, fmpy and matplotlib, which takes a good part
of a second: a Ctrl-C or SIGTERM in that time must end the program as one at any
other moment does (one line, status 130). An interrupt inside an extension
module's initialization would break the module ("ImportError: initialization
failed", then an abort when the interpreter finalizes), so this module, which
imports nothing heavy, holds the signals back while it imports the CLI.
"""

from __future__ import annotations

import signal
import sys

from cbv_cosim.interrupts import deferred_signals

EXIT_INTERRUPTED = 130


def _interrupt(signum, frame):  # noqa: ARG001 (signal handler signature)
    raise KeyboardInterrupt


def main() -> None:
    signal.signal(signal.SIGTERM, _interrupt)
    with deferred_signals() as received:
        from cbv_cosim.cli import main as cli_main  # the heavy import
    if received:
        sys.stderr.write("cbv: interrupted\n")
        sys.exit(EXIT_INTERRUPTED)
    try:
        cli_main()
    finally:
        # The command is done (its files written or not): a signal during the
        # interpreter's teardown must not turn a finished command into a death by it.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


__all__ = ["main"]
