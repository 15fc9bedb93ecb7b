"""The event schedule of a scenario: a manipulator (libcosim's word) that acts on inputs
and tunable parameters at given base steps.

An event at base step n acts on the step that starts at n (a recorded row at n shows the
values before it):

- ``set`` overrides an input (a connected input is cut off its connection from then
  on: a constant of the master feeds it) or sets a tunable parameter;
- ``bias`` adds an offset to an input on top of whatever feeds it (a new bias replaces
  the previous one); on a parameter: the current value plus the offset, once;
- ``ramp`` goes linearly from the current value at n to ``value`` at n + duration,
  then holds it (an input is overridden, as by ``set``).

A new event on a variable ends a ramp on it. Active ramps advance at every step,
after the events of that step.
"""

from __future__ import annotations

from typing import Any, Dict, List, NamedTuple, Optional, Sequence

from .instance import CTYPE, TYPES, FmuInstance


class Ramp(NamedTuple):
    """A linear change of one variable from ``start_value`` at base step ``start_step``
    to ``end_value`` ``duration_steps`` later. ``target`` is the constant feeding an input
    (a one-element ctypes array) or None for a parameter, set on ``instance``."""

    variable: str  # "component.variable"
    start_step: int
    duration_steps: int
    start_value: float
    end_value: float
    target: Any
    instance: Optional[FmuInstance]

    def value_at(self, n: int) -> float:
        if n >= self.start_step + self.duration_steps:
            return self.end_value
        return self.start_value + (self.end_value - self.start_value) * ((n - self.start_step) / self.duration_steps)

    def done_at(self, n: int) -> bool:
        return n >= self.start_step + self.duration_steps


def acts_on_input(var) -> bool:
    """Whether events on this variable act through the inputs set every step (else
    through fmi2Set* calls of their own: tunable parameters, String inputs)."""
    return var.causality == "input" and var.type in TYPES


class EventSchedule:
    """The scenario's events indexed by base step, and the ramps under way.

    ``next_step`` is the next base step at which the schedule acts (-1: never again);
    the algorithm calls ``act(n)`` at that step.
    """

    def __init__(self, events: Sequence[Any], instances: Dict[str, FmuInstance], step: float):
        self.instances = instances
        self.step = step
        self.at: Dict[int, List[Any]] = {}
        for ev in events:
            self.at.setdefault(ev.step_index, []).append(ev)
        self.steps = sorted(self.at)
        self._i = 0
        self.ramps: List[Ramp] = []
        self.next_step = self.steps[0] if self.steps else -1

    def declare_inputs(self) -> None:
        """Make every input an event acts on one that is set before every step (call
        before the instances' ports are frozen)."""
        for evs in self.at.values():
            for ev in evs:
                inst = self.instances[ev.component]
                var = inst.info.variables[ev.variable]
                if acts_on_input(var):
                    inst.ports[var.type].want_set(ev.variable)

    def act(self, n: int) -> bool:
        """Apply the events of base step n, then advance the ramps. True when events
        acted (what feeds the inputs may have changed: the step plan must be rebuilt)."""
        acted = False
        if self._i < len(self.steps) and self.steps[self._i] == n:
            for ev in self.at[n]:
                self._apply(ev, n)
            self._i += 1
            acted = True
        if self.ramps:
            self._advance(n)
        if self.ramps:
            self.next_step = n + 1
        else:
            self.next_step = self.steps[self._i] if self._i < len(self.steps) else -1
        return acted

    def _apply(self, ev, n: int) -> None:
        inst = self.instances[ev.component]
        var = inst.info.variables[ev.variable]
        self.ramps = [r for r in self.ramps if r.variable != ev.name]
        if acts_on_input(var):
            p = inst.ports[var.type]
            j = p.set_index[ev.variable]
            a, k = p.sources[j]
            if ev.action == "bias":
                p.biases[j] = ev.value
            else:
                current = a[k]
                if j not in p.consts:  # cut the connection off: a constant from now on
                    a = (CTYPE[var.type] * 1)(current)
                    p.sources[j] = (a, 0)
                    p.consts.add(j)
                if ev.action == "set":
                    a[0] = ev.value
                else:
                    self.ramps.append(Ramp(ev.name, n, ev.duration_steps, current, ev.value, a, None))
            p.rebuild()
        else:  # a tunable parameter (or a String input)
            what = f"event at t = {n * self.step!r}"
            if ev.action == "set":
                inst.set_values({ev.variable: ev.value}, what)
            else:
                current = inst.get_value(ev.variable)
                if ev.action == "bias":
                    inst.set_values({ev.variable: current + ev.value}, what)
                else:
                    self.ramps.append(Ramp(ev.name, n, ev.duration_steps, current, ev.value, None, inst))

    def _advance(self, n: int) -> None:
        for r in self.ramps:
            value = r.value_at(n)
            if r.target is not None:
                r.target[0] = value
            else:
                r.instance.set_values({r.variable.split(".", 1)[1]: value}, f"ramp at t = {n * self.step!r}")
        self.ramps = [r for r in self.ramps if not r.done_at(n)]
