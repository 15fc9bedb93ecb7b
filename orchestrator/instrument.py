"""Instruments for an ``Execution``: where a step's time goes.

An instrument's ``wrap(instance, function, fn)`` returns the callable the loop calls
instead of each fmi2Set*/fmi2Get*/fmi2DoStep it makes (``fn``, bound by the instance).

- ``CallTimer`` times every call. Give it as the execution's ``instrument`` and as one
  of its observers: the counts start when the loop starts (the observers' ``start``),
  so initialisation is not counted. A timed call includes ctypes' call into the FMU's
  library and back (the cost of the call as the master makes it); the timer's own cost
  (a pair of perf_counter reads, measured when the timer is made) is subtracted per call.
  The wrappers slow the loop down: the wall time of a timed run is not the master's.
- ``NoopCalls`` replaces every call by a call of the same prototype to a C function
  that does nothing and returns fmi2OK: the loop then costs what the master itself
  costs, ctypes' calls included, and nothing of the FMUs' code (the values read back
  are the start values; the run's results mean nothing).
"""

from __future__ import annotations

import ctypes
import time
from collections import defaultdict
from pathlib import Path
from typing import Callable, Dict, Tuple


def timer_overhead(samples: int = 100_000) -> float:
    """Seconds between two back-to-back perf_counter reads, on average."""
    pc = time.perf_counter
    total = 0.0
    for _ in range(samples):
        t0 = pc()
        total += pc() - t0
    return total / samples


class CallTimer:
    """Seconds and calls per (instance, FMI function) of a timed run."""

    def __init__(self):
        self.overhead = timer_overhead()
        self.seconds: Dict[Tuple[str, str], float] = defaultdict(float)
        self.calls: Dict[Tuple[str, str], int] = defaultdict(int)

    def wrap(self, instance: str, function: str, fn: Callable) -> Callable:
        key = (instance, function)
        seconds, calls, pc = self.seconds, self.calls, time.perf_counter

        def timed(*args):
            t0 = pc()
            status = fn(*args)
            seconds[key] += pc() - t0
            calls[key] += 1
            return status

        return timed

    def start(self, names) -> None:
        """The loop starts: count from here."""
        self.seconds.clear()
        self.calls.clear()

    def per_step_us(self, n_steps: int) -> Dict[Tuple[str, str], float]:
        """Microseconds per base step in each (instance, function), the timer's cost subtracted."""
        return {key: max(0.0, self.seconds[key] - self.overhead * self.calls[key]) / n_steps * 1e6
                for key in sorted(self.seconds)}


#: the C source of a function that does nothing and returns fmi2OK, for NoopCalls
NOOP_SOURCE = "int fmi_noop(void) { return 0; }\n"


class NoopCalls:
    """Every FMI call of the loop made to a no-op C function instead, through the same
    ctypes prototype. library: a shared library exporting ``fmi_noop`` (NOOP_SOURCE)."""

    def __init__(self, library: Path):
        self.library = ctypes.CDLL(str(library))
        self.address = ctypes.cast(self.library.fmi_noop, ctypes.c_void_p).value

    def wrap(self, instance: str, function: str, fn: Callable) -> Callable:
        return type(fn)(self.address)
