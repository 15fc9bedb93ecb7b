"""Timing of the FMI calls of an instrumented run: where a step's time goes.

Give one ``CallTimer`` to an ``Execution`` as its ``call_timer`` and as one of its
observers: every fmi2Set*/fmi2Get*/fmi2DoStep call the loop makes is then made through
a wrapper that reads ``time.perf_counter`` before and after it, and the counts start
when the loop starts (the observers' ``start``), so initialisation is not counted.

A timed call includes ctypes' call into the FMU's library and back (the cost of the
call as the master makes it); the timer's own cost (a pair of perf_counter reads,
measured when the timer is made) is subtracted per call. The wrappers slow the loop
down: the wall time of an instrumented run is not the master's.
"""

from __future__ import annotations

import time
from collections import defaultdict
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
    """Seconds and calls per (instance, FMI function) of an instrumented run."""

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
