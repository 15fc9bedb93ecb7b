"""The recorder of a run: an observer (libcosim's word) that stores the recorded signals
at every output interval into one numpy buffer, and passes each row on to the user's
observers (objects with any of ``start(names)``, ``sample(t, values)``, ``finish(result)``).
"""

from __future__ import annotations

from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

from .instance import CallFailed, FmuInstance


class Recorder:
    """Rows of the recorded signals, at base steps 0, every, 2 every, ...

    sources: per signal, the ctypes array and index its value is read from;
    cold: the instances with values that are only recorded, read just before a row.
    """

    def __init__(self, names: Sequence[str], sources: Sequence[Tuple[Any, int]], n_steps: int,
                 every: int, step: float, cold: Sequence[FmuInstance] = (), observers: Sequence[Any] = ()):
        self.names = list(names)
        self.sources = tuple(sources)
        self.every = every
        self.step = step
        self.cold = tuple(cold)
        self.buffer = np.zeros((n_steps // every + 1, len(self.names)))
        self.rows = 0
        self.observers = list(observers)
        self._samplers = [o for o in self.observers if hasattr(o, "sample")]

    def start(self) -> None:
        for o in self.observers:
            if hasattr(o, "start"):
                o.start(list(self.names))

    def sample(self, n: int, read_cold: bool = True) -> None:
        """Record the row of base step n, after reading what is only recorded (unless the
        instances have just been read in full, as after initialisation)."""
        if read_cold:
            try:
                for inst in self.cold:
                    inst.pull_cold()
            except CallFailed as f:
                if f.step is None:
                    f.step = n
                raise
        row = [a[j] for a, j in self.sources]
        self.buffer[self.rows] = row
        self.rows += 1
        t = n * self.step
        for o in self._samplers:
            o.sample(t, row)

    def time(self) -> np.ndarray:
        """The time of each recorded row: t = n * step, n an integer."""
        return (np.arange(self.rows, dtype=np.int64) * self.every) * self.step

    def signals(self) -> Dict[str, np.ndarray]:
        return {name: self.buffer[:self.rows, i].copy() for i, name in enumerate(self.names)}

    def finish(self, result) -> None:
        for o in self.observers:
            if hasattr(o, "finish"):
                o.finish(result)
