"""The recorder of a run: an observer (libcosim's word) that stores the recorded signals
at every output interval into one numpy buffer, and passes each row on to the user's
observers (objects with any of ``start(names)``, ``sample(t, values)``, ``finish(result)``).
"""

from __future__ import annotations

from array import array
from operator import itemgetter
from typing import Any, Callable, Dict, List, Sequence, Tuple

import numpy as np

from .instance import CallFailed, FmuInstance


def _reader(indices: List[int]) -> Callable:
    """A C-level read of these indices of a ctypes array, as a sequence."""
    first = indices[0]
    if indices == list(range(first, first + len(indices))):
        return itemgetter(slice(first, first + len(indices)))
    return itemgetter(*indices)  # two or more: a tuple


class Recorder:
    """Rows of the recorded signals, at base steps 0, every, 2 every, ...

    sources: per signal, the ctypes array and index its value is read from;
    cold: the instances with values that are only recorded, read just before a row.
    A row is read one array at a time (the signals grouped by the array they come
    from) and appended to one flat array of doubles; ``signals`` puts the columns back
    in the order of the names.
    """

    def __init__(self, names: Sequence[str], sources: Sequence[Tuple[Any, int]], every: int, step: float,
                 cold: Sequence[FmuInstance] = (), observers: Sequence[Any] = ()):
        self.names = list(names)
        self.every = every
        self.step = step
        self.cold = tuple(cold)
        groups: Dict[int, Tuple[Any, List[int], List[int]]] = {}
        for position, (a, j) in enumerate(sources):
            g = groups.setdefault(id(a), (a, [], []))
            g[1].append(j)
            g[2].append(position)
        self._reads = tuple((_reader(indices), a) for a, indices, _ in groups.values())
        gathered = [position for _, _, positions in groups.values() for position in positions]
        #: per signal (in the order of names): its place in a gathered row
        self._place = [0] * len(gathered)
        for place, position in enumerate(gathered):
            self._place[position] = place
        self.values = array("d")  # the rows, gathered order, one after the other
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
        gathered: List[Any] = []
        for read, a in self._reads:
            gathered += read(a)
        self.values.extend(gathered)
        self.rows += 1
        if self._samplers:
            row = [gathered[place] for place in self._place]
            t = n * self.step
            for o in self._samplers:
                o.sample(t, row)

    def time(self) -> np.ndarray:
        """The time of each recorded row: t = n * step, n an integer."""
        return (np.arange(self.rows, dtype=np.int64) * self.every) * self.step

    def signals(self) -> Dict[str, np.ndarray]:
        """The recorded rows, one float64 array per signal."""
        if not self.rows:
            return {name: np.zeros(0) for name in self.names}
        rows = np.frombuffer(self.values, dtype=np.float64).reshape(self.rows, len(self.names))
        return {name: rows[:, place].copy() for name, place in zip(self.names, self._place)}

    def finish(self, result) -> None:
        for o in self.observers:
            if hasattr(o, "finish"):
                o.finish(result)
