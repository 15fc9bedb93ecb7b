"""A scenario: one experiment on a system, as TOML, parsed into frozen dataclasses.

::

    description = "one line"
    system = "systems/floor_lift.toml"   # relative to the scenario file
    [experiment]
    stop_time = 20.0                     # s, a multiple of step
    step = 0.001                         # base communication step, s
    algorithm = "gauss-seidel"           # or "jacobi"
    output_interval = 0.01               # s, a multiple of step (default: step)
    [rates]                              # step multiples per component (default: the system's)
    sensor = 5
    [parameters]                         # by dotted name
    plant.m_patient = 130
    [record]
    signals = ["plant.x"]                # default: every output of every component
    [[events]]
    time = 5.0                           # s, on the step grid, within [0, stop_time)
    action = "set"                       # "set" | "bias" | "ramp"
    variable = "plant.F_disturbance"     # an input, or a tunable parameter
    value = 10.0
    duration = 1.0                       # ramp only, s, a multiple of step

``load_scenario`` validates everything before anything runs and raises
:class:`ScenarioError` with every problem, each as
``"<scenario file>: <key>: <what is wrong>; <what is allowed>"``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple

from .errors import ScenarioError, SystemFileError, listing, suggest
from .values import check_value
from .system import Provide, System, VariableInfo, load_system, resolve_variable, unknown_keys

ALGORITHMS = ("gauss-seidel", "jacobi")
ACTIONS = ("set", "bias", "ramp")
_TOP_KEYS = ("description", "system", "experiment", "rates", "parameters", "record", "events")
_EXPERIMENT_KEYS = ("stop_time", "step", "algorithm", "output_interval")
_RECORD_KEYS = ("signals",)
_EVENT_KEYS = ("time", "action", "variable", "value", "duration")
_GRID_TOLERANCE = 1e-9

#: A domain check: (component name, FMU model name, variable name, value) -> problem or None.
Check = Callable[[str, str, str, Any], Optional[str]]
#: (component name, its FMU path in the system, implementation name) -> the FMU path to use.
Implementations = Callable[[str, Path, str], Path]
IMPLEMENTATION_KEY = "implementation"


@dataclass(frozen=True)
class Experiment:
    stop_time: float
    step: float
    algorithm: str = "gauss-seidel"
    output_interval: float = 0.0  # 0: every base step

    @property
    def n_steps(self) -> int:
        """The number of base steps."""
        return round(self.stop_time / self.step)

    @property
    def output_every(self) -> int:
        """Base steps between two recorded rows."""
        return max(1, round(self.output_interval / self.step)) if self.output_interval else 1


@dataclass(frozen=True)
class Event:
    """A timed action on one variable; ``step_index`` is time / step, an integer."""

    time: float
    action: str
    component: str
    variable: str
    value: Any
    duration: float = 0.0
    step_index: int = 0
    duration_steps: int = 0

    @property
    def name(self) -> str:
        return f"{self.component}.{self.variable}"


@dataclass(frozen=True)
class Scenario:
    path: Optional[Path]
    description: str
    system: System
    experiment: Experiment
    rates: Mapping[str, int]  # step multiple of every component (system default or override)
    parameters: Mapping[str, Mapping[str, Any]]  # component -> {variable: value}
    signals: Tuple[str, ...]  # recorded "component.variable", in order
    events: Tuple[Event, ...]  # sorted by time (stable)
    data: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)  # the TOML as parsed

    def as_dict(self) -> Dict[str, Any]:
        """The scenario as plain data (for run.json)."""
        e = self.experiment
        return {
            "path": str(self.path) if self.path else None,
            "description": self.description,
            "system": str(self.system.path) if self.system.path else None,
            "experiment": {"stop_time": e.stop_time, "step": e.step, "algorithm": e.algorithm,
                           "output_interval": e.output_interval or e.step},
            "rates": dict(self.rates),
            "parameters": {f"{c}.{v}": val for c, vs in self.parameters.items() for v, val in vs.items()},
            "record": {"signals": list(self.signals)},
            "events": [{"time": ev.time, "action": ev.action, "variable": ev.name, "value": ev.value,
                        **({"duration": ev.duration} if ev.action == "ramp" else {})} for ev in self.events],
        }


def _flatten(table: Mapping, prefix: str = "") -> List[Tuple[str, Any]]:
    """{'plant': {'m': 1}} -> [('plant.m', 1)]; arrays and scalars are leaves."""
    out = []
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.extend(_flatten(v, name + "."))
        else:
            out.append((name, v))
    return out


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _on_grid(x: float, step: float) -> bool:
    q = x / step
    return abs(q - round(q)) <= _GRID_TOLERANCE * max(1.0, abs(q))


def _number(table, key, where, problems, required=True, positive=True) -> Optional[float]:
    if key not in table:
        if required:
            problems.append(f"{where}{key}: missing; must be a number of seconds")
        return None
    v = table[key]
    if not _is_number(v) or not math.isfinite(v) or (positive and v <= 0) or v < 0:
        problems.append(f"{where}{key}: {v!r} is not allowed; must be a "
                        f"{'positive' if positive else 'non-negative'} finite number of seconds")
        return None
    return float(v)


def load_scenario(path, default_system=None, checks: Optional[Check] = None,
                  implementations: Optional[Implementations] = None, provide: Optional[Provide] = None) -> Scenario:
    """Read and validate a scenario (and its system); raise ScenarioError listing every problem.

    default_system: the system file to use when the scenario has no ``system`` key.
    checks: an optional domain check called for every parameter and every set/ramp value.
    implementations: resolves ``<component>.implementation = "<name>"`` in [parameters]
        (a reserved name, not an FMU variable: which FMU implements the component):
        called as implementations(component, current FMU path, name) and returns the
        FMU path to use, or raises ValueError with what is allowed. Without it, such a
        key is refused.
    provide: called with each FMU path the system names before it is read
        (:data:`orchestrator.system.Provide`).
    """
    path = Path(path).resolve()
    f = str(path)
    problems: List[str] = []
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ScenarioError([f"{f}: no such file"]) from None
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError([f"{f}: not valid TOML: {e}"]) from None
    except OSError as e:  # a folder, no permission
        raise ScenarioError([f"{f}: cannot be read as a scenario file ({e.strerror or e})"]) from None
    w = f"{f}: "
    unknown_keys(data, _TOP_KEYS, w, problems)

    description = data.get("description", "")
    if not isinstance(description, str):
        problems.append(f"{w}description: {description!r} is not a string; must be a string")
        description = ""

    # --- the experiment ---------------------------------------------------------------
    exp = data.get("experiment")
    if not isinstance(exp, dict):
        problems.append(f"{w}experiment: missing or not a table; must be an [experiment] table "
                        "with stop_time and step")
        exp = {}
    unknown_keys(exp, _EXPERIMENT_KEYS, f"{w}experiment.", problems)
    step = _number(exp, "step", f"{w}experiment.", problems)
    stop = _number(exp, "stop_time", f"{w}experiment.", problems)
    interval = _number(exp, "output_interval", f"{w}experiment.", problems, required=False)
    algorithm = exp.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        problems.append(f"{w}experiment.algorithm: {algorithm!r} is not allowed{suggest(str(algorithm), ALGORITHMS)}; "
                        f"must be one of {listing(ALGORITHMS)}")
        algorithm = "gauss-seidel"
    if step is not None:
        for key, value in (("stop_time", stop), ("output_interval", interval)):
            if value is not None and not _on_grid(value, step):
                problems.append(f"{w}experiment.{key}: {value!r} is not on the step grid; "
                                f"must be a multiple of step = {step!r}")
    if interval is not None and stop is not None and interval > stop * (1 + _GRID_TOLERANCE):
        problems.append(f"{w}experiment.output_interval: {interval!r} is longer than the run; "
                        f"must be at most stop_time = {stop!r}")
    experiment = Experiment(stop_time=stop or 0.0, step=step or 1.0, algorithm=algorithm,
                            output_interval=interval or 0.0)

    # --- the system ---------------------------------------------------------------------
    system = None
    sys_ref = data.get("system")
    if sys_ref is None:
        sys_path = Path(default_system).resolve() if default_system is not None else None
        if sys_path is None:
            problems.append(f"{w}system: missing; must be the path of a system file (relative to the scenario file)")
    elif not isinstance(sys_ref, str):
        problems.append(f"{w}system: {sys_ref!r} is not a string; must be the path of a system file")
        sys_path = None
    else:
        sys_path = (path.parent / sys_ref).resolve()
    if sys_path is not None:
        try:
            system = load_system(sys_path, provide=provide)
        except SystemFileError as e:
            problems.extend(e.problems)

    # --- alternative implementations (component.implementation = "...") ----------------
    ptable_raw = data.get("parameters", {})
    chosen: Dict[str, Any] = {}
    if isinstance(ptable_raw, dict):
        for comp_name, values in ptable_raw.items():
            if isinstance(values, dict) and IMPLEMENTATION_KEY in values:
                chosen[comp_name] = values[IMPLEMENTATION_KEY]
    if system is not None and chosen:
        import dataclasses as _dc

        components = list(system.components)
        for comp_name, impl in chosen.items():
            key = f"{w}parameters.{comp_name}.{IMPLEMENTATION_KEY}"
            index = next((i for i, c in enumerate(components) if c.name == comp_name), None)
            if index is None:
                problems.append(f"{key}: unknown component{suggest(comp_name, system.component_names())}; "
                                f"components are {listing(system.component_names())}")
                continue
            if implementations is None:
                problems.append(f"{key}: this tool offers no alternative implementations of components")
                continue
            if not isinstance(impl, str):
                problems.append(f"{key}: {impl!r} is not a string; must name an implementation")
                continue
            try:
                fmu = Path(implementations(comp_name, components[index].fmu, impl))
            except ValueError as e:
                problems.append(f"{key}: {e}")
                continue
            components[index] = _dc.replace(components[index], fmu=fmu)
        system = _dc.replace(system, components=tuple(components))

    infos = {}
    if system is not None:
        infos = {c.name: system.info(c.name) for c in system.components}

    # --- rates ------------------------------------------------------------------------
    rates: Dict[str, int] = {c.name: c.step_multiple for c in system.components} if system else {}
    rate_table = data.get("rates", {})
    if not isinstance(rate_table, dict):
        problems.append(f"{w}rates: must be a table of component = step multiple")
        rate_table = {}
    for name, k in rate_table.items():
        if system is not None and name not in infos:
            problems.append(f"{w}rates.{name}: unknown component{suggest(name, infos)}; components are {listing(infos)}")
        elif isinstance(k, bool) or not isinstance(k, int) or k < 1:
            problems.append(f"{w}rates.{name}: {k!r} is not allowed; must be an integer >= 1")
        else:
            rates[name] = k

    def domain(comp, var, value, key):
        if checks is None:
            return
        try:
            msg = checks(comp, infos[comp].model_name, var.name, value)
        except Exception as e:  # a broken check is a bug, but say where
            msg = f"the domain check failed: {e!r}"
        if msg:
            problems.append(f"{w}{key}: {msg}")

    # --- parameters ---------------------------------------------------------------------
    parameters: Dict[str, Dict[str, Any]] = {}
    ptable = data.get("parameters", {})
    if not isinstance(ptable, dict):
        problems.append(f"{w}parameters: must be a table of component.variable = value")
        ptable = {}
    for name, value in _flatten(ptable):
        key = f"parameters.{name}"
        if system is None or name.endswith("." + IMPLEMENTATION_KEY):
            continue
        got = resolve_variable(name, infos, f"{w}{key}", problems)
        if got is None:
            continue
        comp, var = got
        if var.causality != "parameter":
            params = [v.name for v in infos[comp].variables.values() if v.causality == "parameter"]
            problems.append(f"{w}{key}: {name!r} has causality {var.causality!r}; only parameters may be set here "
                            f"(parameters of {comp!r}: {listing(params)})")
            continue
        msg = check_value(var, value)
        if msg:
            problems.append(f"{w}{key}: {msg}")
            continue
        domain(comp, var, value, key)
        parameters.setdefault(comp, {})[var.name] = float(value) if var.type == "Real" else value

    # --- record -----------------------------------------------------------------------
    rec = data.get("record", {})
    if not isinstance(rec, dict):
        problems.append(f"{w}record: must be a table with key 'signals'")
        rec = {}
    unknown_keys(rec, _RECORD_KEYS, f"{w}record.", problems)
    signals: List[str] = []
    if "signals" in rec:
        sig = rec["signals"]
        if not isinstance(sig, list):
            problems.append(f"{w}record.signals: must be a list of \"component.variable\" strings")
            sig = []
        for i, s in enumerate(sig):
            key = f"record.signals[{i}]"
            if system is None:
                continue
            got = resolve_variable(s, infos, f"{w}{key}", problems)
            if got is None:
                continue
            if got[1].type == "String":
                problems.append(f"{w}{key}: {s!r} is a String; only Real, Integer and Boolean variables can be recorded")
            elif s in signals:
                problems.append(f"{w}{key}: {s!r} is listed twice; list each signal once")
            else:
                signals.append(s)
    elif system is not None:
        signals = [f"{c}.{v.name}" for c in infos for v in infos[c].outputs() if v.type != "String"]

    # --- events -----------------------------------------------------------------------
    events: List[Event] = []
    etable = data.get("events", [])
    if not isinstance(etable, list):
        problems.append(f"{w}events: must be an array of tables ([[events]])")
        etable = []
    for i, ev in enumerate(etable):
        key = f"events[{i}]"
        if not isinstance(ev, dict):
            problems.append(f"{w}{key}: must be a table with keys {listing(_EVENT_KEYS)}")
            continue
        n_before = len(problems)
        unknown_keys(ev, _EVENT_KEYS, f"{w}{key}.", problems)
        t = _number(ev, "time", f"{w}{key}.", problems, positive=False)
        if t is not None and step is not None:
            if not _on_grid(t, step):
                problems.append(f"{w}{key}.time: {t!r} is not on the step grid; must be a multiple of step = {step!r}")
            if stop is not None and t >= stop * (1 - _GRID_TOLERANCE):
                problems.append(f"{w}{key}.time: {t!r} is not before the end: nothing would step after it; "
                                f"must be within [0, stop_time = {stop!r})")
        action = ev.get("action")
        if action not in ACTIONS:
            problems.append(f"{w}{key}.action: {action!r} is not an action{suggest(str(action), ACTIONS)}; "
                            f"must be one of {listing(ACTIONS)}")
            action = None
        duration = 0.0
        if action == "ramp":
            d = _number(ev, "duration", f"{w}{key}.", problems)
            if d is not None and step is not None and not _on_grid(d, step):
                problems.append(f"{w}{key}.duration: {d!r} is not on the step grid; must be a multiple of step = {step!r}")
            duration = d or 0.0
        elif "duration" in ev and action is not None:
            problems.append(f"{w}{key}.duration: only a ramp has a duration; remove it or use action = \"ramp\"")
        if "value" not in ev:
            problems.append(f"{w}{key}.value: missing; must be the new value (set, ramp) or the offset (bias)")
        var = comp = None
        if "variable" not in ev:
            problems.append(f"{w}{key}.variable: missing; must be \"component.variable\" (an input or a tunable parameter)")
        elif system is not None:
            got = resolve_variable(ev["variable"], infos, f"{w}{key}.variable", problems)
            if got is not None:
                comp, var = got
                if not (var.causality == "input" or (var.causality == "parameter" and var.variability == "tunable")):
                    problems.append(f"{w}{key}.variable: {ev['variable']!r} has causality {var.causality!r} and "
                                    f"variability {var.variability!r}; must be an input or a tunable parameter")
                    var = None
        if var is not None and action is not None and "value" in ev:
            value = ev["value"]
            if action in ("bias", "ramp") and var.type != "Real":
                problems.append(f"{w}{key}.action: {action!r} needs a Real variable but {ev['variable']!r} is "
                                f"{var.type}; use action = \"set\"")
            elif action == "bias":
                if not (_is_number(value) and math.isfinite(value)):
                    problems.append(f"{w}{key}.value: {value!r} is not a number; a bias must be a finite number")
            else:
                msg = check_value(var, value)
                if msg:
                    problems.append(f"{w}{key}.value: {msg}")
                else:
                    domain(comp, var, value, f"{key}.value")
        if len(problems) == n_before and var is not None and step is not None:
            value = ev["value"]
            if var.type == "Real":
                value = float(value)
            events.append(Event(time=t, action=action, component=comp, variable=var.name, value=value,
                                duration=duration, step_index=round(t / step),
                                duration_steps=round(duration / step) if duration else 0))

    if problems:
        raise ScenarioError(problems)
    events.sort(key=lambda e: e.step_index)
    return Scenario(path=path, description=description, system=system, experiment=experiment,
                    rates=rates, parameters=parameters, signals=tuple(signals), events=tuple(events),
                    data=data)
