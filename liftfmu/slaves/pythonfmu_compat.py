"""Every workaround of a pythonfmu 0.7 bug, in one place, each guarded by the version it fixes.

Standard library only: this module travels inside the FMUs with the slaves (the slave
base uses :func:`fmi_entry`). Each workaround names the test that shows the bug it
works around; when pythonfmu is upgraded past :data:`FIXED_IN`-less versions, run those
tests without the workaround to see whether it is still needed.
"""

from __future__ import annotations

import os
import sys

AFFECTED = ("0.7.0",)  # the pythonfmu versions whose bugs these work around (pyproject pins 0.7.0)


def _installed_version() -> str:
    try:  # inside an FMU: the vendored copy, which the build stamps with its version
        from .._pythonfmu import __version__  # type: ignore
    except ImportError:
        try:
            from pythonfmu import __version__
        except ImportError:  # a host without pythonfmu (the command line's exit path)
            return ""
    return __version__


VERSION = _installed_version()
NEEDED = VERSION in AFFECTED


def exit_without_finalization(code: int) -> None:
    """End the process now, skipping the interpreter's finalization, once FMUs were loaded.

    pythonfmu 0.7 runs the embedded interpreter's setup on a thread of its own and its
    FMU binaries, like Ecos's library, tear down native state from library destructors
    and ``__del__`` methods while the interpreter is being finalized. That teardown has
    been seen to abort the process ("corrupted double-linked list") after all the work
    was done and reported, turning a success into exit code 134. Everything the command
    writes is written atomically and flushed before this point, so nothing is lost.
    Shown by: tests/scenarios/test_cli_commands.py (every command's exit status).
    """
    if "fmpy" in sys.modules or "ecospy" in sys.modules:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):  # a closed pipe or stream: nothing more to say there
                pass
        os._exit(code)


def is_generic_error_line(message: str) -> bool:
    """pythonfmu 0.7 logs, after the message of the exception a slave raised, a second
    line of its own ("Fatal py exception encountered ... unknown error") that says
    nothing about it: a run's error report should show the slave's message instead.
    The master takes this as its log classifier. Shown by:
    tests/scenarios/test_failing_fmu.py (the FMU's own message in the error).
    """
    return NEEDED and message.startswith("Fatal py exception encountered") and message.rstrip().endswith("unknown error")
