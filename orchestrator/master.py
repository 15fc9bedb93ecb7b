"""The co-simulation master: drives the FMUs of a scenario through fmpy.

Time is an integer count of base steps: the clock is the step counter ``n`` and the
time of communication point n is ``n * step`` (a multiplication, never a sum).

One macro step, from point n to n + 1:

1. the events at n act (``set``, ``bias``, the start of a ``ramp``); active ramps advance;
2. every component whose step multiple k divides n steps from ``n * step`` over
   ``k * step`` (shortened to end at stop_time), after its inputs are set:
   - Gauss-Seidel: in the system's order, each reading the outputs its predecessors
     have just produced;
   - Jacobi: every stepping component reads the values of point n (all inputs are
     gathered before any component steps);
   a component that does not step at n holds its outputs;
3. each component that stepped is read back (one get call per type), its Reals checked
   finite; at every output interval the recorded signals are stored.

Events: an event at time t acts on the step that starts at t (a recorded row at t shows
the values before it). ``set`` overrides an input (a connected input is cut off its
connection from then on) or sets a tunable parameter; ``bias`` adds an offset to an
input on top of whatever feeds it (a new bias replaces the previous one; on a
parameter: the current value plus the offset, once); ``ramp`` goes linearly from the
current value at t to ``value`` at t + duration, then holds it (an input is overridden).

Every FMI status is checked; an error, a fatal status or a non-finite Real stops the
run with a RunError naming the component, the variable and the time. Every instance is
freed (and terminated where FMI allows it) on every path.
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import tempfile
import time as _time
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np
import fmpy
from fmpy import fmi2
from fmpy.fmi1 import FMICallException

from .errors import RunError
from .files import sha256_file
from .results import LogRecord, Result, write_results
from .scenario import Scenario

_CTYPE = {"Real": fmi2.fmi2Real, "Integer": fmi2.fmi2Integer, "Boolean": fmi2.fmi2Boolean}
_TYPES = ("Real", "Integer", "Boolean")
_GET = {"Real": "fmi2GetReal", "Integer": "fmi2GetInteger", "Boolean": "fmi2GetBoolean"}
_SET = {"Real": "fmi2SetReal", "Integer": "fmi2SetInteger", "Boolean": "fmi2SetBoolean"}
_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class _Fail(Exception):
    """Internal: an FMI call on a component failed (converted to RunError with the time)."""

    def __init__(self, slave, what: str, variable: Optional[str] = None):
        self.slave, self.what, self.variable = slave, what, variable


def _start_value(var):
    """A variable's start value from modelDescription as a number, or None."""
    start = var.start
    if start is None:
        return None
    try:
        if var.type == "Boolean":
            return 1 if str(start).lower() in ("true", "1") else 0
        if var.type == "Integer":
            return int(start)
        return float(start)
    except (TypeError, ValueError):
        return None


def _vr_array(vrs: Sequence[int]):
    return (fmi2.fmi2ValueReference * len(vrs))(*vrs)


class _Port:
    """The values of one type a component exchanges each step: the variables read back
    after a step (``get``) and the inputs set before it (``set``)."""

    __slots__ = ("type", "get_names", "get_index", "get_vrs", "get_vals", "n_get",
                 "set_names", "set_index", "set_vrs", "set_vals", "n_set",
                 "sources", "copies", "biases", "bias_list", "consts", "fed")

    def __init__(self, vtype: str):
        self.type = vtype
        self.get_names: List[str] = []
        self.get_index: Dict[str, int] = {}
        self.set_names: List[str] = []
        self.set_index: Dict[str, int] = {}
        self.sources: List[Tuple[Any, int]] = []  # per set slot: (array, index) it copies from
        self.biases: Dict[int, float] = {}
        self.consts = set()  # set slots fed by a constant of the master (not a connection)
        self.fed = False  # some of get_names feed a connection (else they are only recorded)

    def want_get(self, name: str) -> int:
        if name not in self.get_index:
            self.get_index[name] = len(self.get_names)
            self.get_names.append(name)
        return self.get_index[name]

    def want_set(self, name: str) -> int:
        if name not in self.set_index:
            self.set_index[name] = len(self.set_names)
            self.set_names.append(name)
            self.sources.append((None, 0))
        return self.set_index[name]

    def freeze(self, info) -> None:
        ct = _CTYPE[self.type]
        self.n_get = len(self.get_names)
        self.get_vrs = _vr_array([info.variables[n].value_reference for n in self.get_names])
        self.get_vals = (ct * max(1, self.n_get))()
        self.n_set = len(self.set_names)
        self.set_vrs = _vr_array([info.variables[n].value_reference for n in self.set_names])
        self.set_vals = (ct * max(1, self.n_set))()
        self.rebuild()

    def rebuild(self) -> None:
        """Recompute the per-step copy list (after a connection was overridden)."""
        self.copies = tuple((j, a, k) for j, (a, k) in enumerate(self.sources) if a is not None)
        self.bias_list = tuple(self.biases.items())

    def gather(self) -> None:
        vals = self.set_vals
        for j, a, k in self.copies:
            vals[j] = a[k]
        for j, b in self.bias_list:
            vals[j] += b


class _Slave:
    """One FMU instance and everything pre-resolved for the hot loop."""

    def __init__(self, name: str, info, unzipdir: str, multiple: int, logs: "_LogSink"):
        self.name = name
        self.info = info
        self.unzipdir = unzipdir
        self.multiple = multiple
        self.logs = logs
        self.fmu: Optional[fmi2.FMU2Slave] = None
        self.instantiated = False
        self.can_terminate = False
        self.failed = False  # returned fmi2Error or fmi2Fatal: no terminate
        self.fatal = False  # returned fmi2Fatal (it, or another instance of its FMU): no call at all
        self.ports = {t: _Port(t) for t in _TYPES}

    # -- setup --------------------------------------------------------------------------
    def load(self) -> None:
        self.fmu = fmi2.FMU2Slave(guid=self.info.guid, unzipDirectory=self.unzipdir,
                                  modelIdentifier=self.info.model_identifier, instanceName=self.name)

    def bind(self) -> None:
        """Fetch the raw ctypes functions (fmpy's wrappers build arrays on every call)."""
        fmu = self.fmu
        self.c = fmu.component
        fns = fmu._functions
        self.do_step = fns["fmi2DoStep"]
        pr = self.ports["Real"]
        self.r = pr
        # per type: (port, get function, set function) only where there is something to do
        # read after every step: what feeds a connection, and every Real (the non-finite
        # check); Integer and Boolean variables that are only recorded are read only
        # before a recorded row (cold_get_ops): one FMI call fewer per type and step
        self.get_ops = tuple((p, fns[_GET[t]]) for t, p in self.ports.items()
                             if p.n_get and (p.fed or t == "Real"))
        self.cold_get_ops = tuple((p, fns[_GET[t]]) for t, p in self.ports.items()
                                  if p.n_get and not (p.fed or t == "Real"))
        self.set_ops = tuple((p, fns[_SET[t]]) for t, p in self.ports.items() if p.n_set)
        self.real_out = pr.get_vals if pr.n_get else None

    def check(self, status: int, what: str, variable: Optional[str] = None) -> None:
        if status > 1:  # discard, error, fatal: the step did not complete
            self.failed = status >= 3
            self.fatal = status == 4
            raise _Fail(self, f"{what} returned {_STATUS[status] if status < 6 else status}", variable)

    def call(self, what: str, fn, *args, variable: Optional[str] = None):
        """A setup-time call through fmpy's checked wrappers."""
        try:
            return fn(*args)
        except FMICallException as e:
            self.failed = e.status >= 3
            self.fatal = e.status == 4
            raise _Fail(self, f"{e.function} returned {_STATUS[e.status] if e.status < 6 else e.status}",
                        variable) from None

    def set_values(self, values: Dict[str, Any], what: str) -> None:
        """Set named values of any type, grouped by type (setup and events, not the hot loop)."""
        groups: Dict[str, Tuple[List[int], List[Any], List[str]]] = {}
        for name, value in values.items():
            var = self.info.variables[name]
            g = groups.setdefault(var.type, ([], [], []))
            g[0].append(var.value_reference)
            g[1].append(value)
            g[2].append(name)
        fmu = self.fmu
        setters = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                   "String": fmu.setString}
        for vtype, (vrs, vals, names) in groups.items():
            if vtype == "Real":
                vals = [float(v) for v in vals]
            elif vtype == "Boolean":
                vals = [fmi2.fmi2True if v else fmi2.fmi2False for v in vals]
            self.call(what, setters[vtype], vrs, vals, variable=", ".join(names))

    def get_value(self, name: str) -> Any:
        var = self.info.variables[name]
        getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                  "Boolean": self.fmu.getBoolean, "String": self.fmu.getString}[var.type]
        return self.call("get", getter, [var.value_reference], variable=name)[0]

    # -- per step (the hot path is inlined in _run; these are for init) ------------------
    def push_inputs(self) -> None:
        for p, fn in self.set_ops:
            p.gather()
            self.check(fn(self.c, p.set_vrs, p.n_set, p.set_vals), _SET[p.type], None)

    def pull_outputs(self) -> None:
        for p, fn in self.get_ops + self.cold_get_ops:
            self.check(fn(self.c, p.get_vrs, p.n_get, p.get_vals), _GET[p.type], None)

    def pull_cold(self) -> None:
        for p, fn in self.cold_get_ops:
            self.check(fn(self.c, p.get_vrs, p.n_get, p.get_vals), _GET[p.type], None)

    def nonfinite(self) -> Optional[str]:
        p = self.ports["Real"]
        for j in range(p.n_get):
            if not math.isfinite(p.get_vals[j]):
                return p.get_names[j]
        return None

    # -- teardown -----------------------------------------------------------------------
    def close(self) -> None:
        """Terminate (where FMI allows it) and free the instance, then unload the library.

        After fmi2Fatal, FMI 2.0 (2.1.3) allows no further call on any instance of that
        FMU: the instance is left alone (and its library loaded). This also avoids a
        pythonfmu 0.7 bug: after a Python exception it has already released its Python
        objects, and fmi2FreeInstance releases them again (heap corruption).
        """
        fmu = self.fmu
        if fmu is None:
            return
        if self.fatal:
            self.fmu = None
            return
        try:
            if self.instantiated:
                if self.can_terminate and not self.failed:
                    try:
                        fmu.terminate()
                    except Exception:
                        pass
                fmu.freeInstance()  # frees the instance, then unloads the library
            else:
                fmu.freeLibrary()
        finally:
            self.fmu = None


class _LogSink:
    """Collects the FMUs' log messages of one run.

    fmpy's native logger proxy (which formats the variadic message) keeps ONE global
    Python logger for the whole process: every callbacks struct passed through
    ``addLoggerProxy`` redirects it. So the orchestrator installs one permanent logger
    (never garbage-collected) that routes each message by the callbacks'
    componentEnvironment to the sink of its run, and prints messages of other fmpy users
    as fmpy would.
    """

    def __init__(self, is_generic: Optional[Callable[[str], bool]] = None):
        self.is_generic = is_generic
        self.records: List[LogRecord] = []
        self.last: Dict[str, str] = {}  # per instance: the most telling message (see add)
        self._last_status: Dict[str, int] = {}
        self.token = next(_tokens)
        cb = fmi2.fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = _ALLOCATE
        cb.freeMemory = _FREE
        cb.componentEnvironment = self.token
        try:
            from fmpy.logging import addLoggerProxy
            addLoggerProxy(ctypes.byref(cb))
        except Exception:  # no native proxy on this platform: messages arrive unformatted
            pass
        self.callbacks = cb

    def __enter__(self):
        _sinks[self.token] = self
        return self

    def __exit__(self, *exc):
        _sinks.pop(self.token, None)

    def add(self, instance: str, status: int, category: str, message: str) -> None:
        """Record a message; ``last`` keeps, per instance, the most telling message: a message
        the classifier calls generic (a wrapper line that an FMU framework logs after the
        FMU's own error) does not replace an error or fatal message before it."""
        self.records.append(LogRecord(instance, status, category, message))
        previous = self._last_status.get(instance, -1)
        generic = self.is_generic is not None and self.is_generic(message)
        if not (generic and previous >= 3 and instance in self.last):
            self.last[instance] = message
            self._last_status[instance] = status


_sinks: Dict[int, _LogSink] = {}
_tokens = iter(range(1, 1 << 62))


def _dispatch(env, instance, status, category, message):
    try:
        sink = _sinks.get(env) if env else None
        if sink is None:
            fmi2.printLogMessage(env, instance, status, category, message or b"")
            return
        sink.add(instance.decode("utf-8", "replace") if instance else "", int(status),
                 category.decode("utf-8", "replace") if category else "",
                 message.decode("utf-8", "replace") if message else "")
    except Exception:  # never let an exception cross the C boundary
        pass


_LOGGER = fmi2.fmi2CallbackLoggerTYPE(_dispatch)  # module-level: lives as long as the process
_ALLOCATE = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
_FREE = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)


def simulate(scenario: Scenario, out_dir=None, observers: Iterable[Any] = (),
             generic_log_message: Optional[Callable[[str], bool]] = None) -> Result:
    """Run a scenario; return its Result (and write it to out_dir when given).

    observers: objects with any of ``start(names)``, ``sample(t, values)`` (at every
    recorded row, values in the order of names) and ``finish(result)``.
    generic_log_message: a classifier of FMU log messages: True for a generic line that
    an FMU framework logs after the FMU's own error, which a RunError should not show
    instead of that error (``last_log``).

    A run that fails raises RunError (with ``.result`` holding what was recorded, the
    logs included), after writing the incomplete result to out_dir when given.
    """
    observers = list(observers)
    t_start = _time.perf_counter()
    system = scenario.system
    exp = scenario.experiment
    dt = exp.step
    N = exp.n_steps
    every = exp.output_every
    logs = _LogSink(generic_log_message)
    logs.__enter__()

    fmus: Dict[str, Dict[str, str]] = {}
    sha_by_path: Dict[Path, str] = {}
    for comp in system.components:
        if comp.fmu not in sha_by_path:
            sha_by_path[comp.fmu] = sha256_file(comp.fmu)
        fmus[comp.name] = {"path": str(comp.fmu), "sha256": sha_by_path[comp.fmu]}

    names = list(scenario.signals)
    kinds: Dict[str, str] = {}
    n_rows = N // every + 1
    buf = np.zeros((n_rows, len(names)))
    rows = 0
    steps_done = 0
    error: Optional[RunError] = None

    current = {"n": 0}  # the step counter, shared with the loop for error reports
    workdir = tempfile.mkdtemp(prefix="orchestrator-")
    slaves: Dict[str, _Slave] = {}
    try:
        # -- extract each FMU once, load one instance per component, in stepping order --
        unzipped: Dict[Path, str] = {}
        for comp in system.components:
            if comp.fmu not in unzipped:
                unzipped[comp.fmu] = fmpy.extract(str(comp.fmu), unzipdir=os.path.join(workdir, str(len(unzipped))))
        order = [system.component(n) for n in system.order]
        for comp in order:
            slaves[comp.name] = _Slave(comp.name, system.info(comp.name), unzipped[comp.fmu],
                                       scenario.rates.get(comp.name, comp.step_multiple), logs)

        # -- resolve what each component reads and sets, once --------------------------
        for conn in system.connections:
            src = slaves[conn.source_component]
            vtype = src.info.variables[conn.source_variable].type
            src.ports[vtype].want_get(conn.source_variable)
            src.ports[vtype].fed = True
            slaves[conn.target_component].ports[vtype].want_set(conn.target_variable)
        rec_refs = []
        for s in names:
            comp, var = s.split(".", 1)
            vtype = slaves[comp].info.variables[var].type
            kinds[s] = vtype
            rec_refs.append((comp, vtype, slaves[comp].ports[vtype].want_get(var)))
        for ev in scenario.events:  # inputs acted on by events are set every step
            v = slaves[ev.component].info.variables[ev.variable]
            if v.causality == "input" and v.type in _TYPES:
                slaves[ev.component].ports[v.type].want_set(ev.variable)
        for sl in slaves.values():
            for p in sl.ports.values():
                p.freeze(sl.info)
        for conn in system.connections:
            src = slaves[conn.source_component]
            vtype = src.info.variables[conn.source_variable].type
            sp, tp = src.ports[vtype], slaves[conn.target_component].ports[vtype]
            j = tp.set_index[conn.target_variable]
            tp.sources[j] = (sp.get_vals, sp.get_index[conn.source_variable])
        # start values of the exchanged outputs until their FMU is initialised
        for sl in slaves.values():
            for p in sl.ports.values():
                for j, name in enumerate(p.get_names):
                    start = _start_value(sl.info.variables[name])
                    if start is not None:
                        p.get_vals[j] = start
                # an unconnected input that events act on: fed by a constant of the master,
                # its start value until an event changes it
                for j, (a, k) in enumerate(p.sources):
                    if a is None:
                        start = _start_value(sl.info.variables[p.set_names[j]])
                        p.sources[j] = ((_CTYPE[p.type] * 1)(start or 0), 0)
                        p.consts.add(j)
                p.rebuild()
        rec = tuple((slaves[c].ports[t].get_vals, j) for c, t, j in rec_refs)

        # -- instantiate and initialise, in order ----------------------------------------
        for sl in slaves.values():
            try:
                sl.load()
            except Exception as e:
                raise RunError(f"cannot load the FMU: {e}", component=sl.name, time=0.0) from None
            try:
                sl.fmu.instantiate(callbacks=logs.callbacks, loggingOn=True)
            except Exception as e:
                raise RunError(f"fmi2Instantiate failed: {e}", component=sl.name, time=0.0,
                               last_log=logs.last.get(sl.name)) from None
            sl.instantiated = True
            sl.call("fmi2SetupExperiment", sl.fmu.setupExperiment, None, 0.0, N * dt)
            sl.call("fmi2EnterInitializationMode", sl.fmu.enterInitializationMode)
            params = scenario.parameters.get(sl.name)
            if params:
                sl.set_values(dict(params), "setting parameters")
            sl.bind()
            sl.push_inputs()
            sl.call("fmi2ExitInitializationMode", sl.fmu.exitInitializationMode)
            sl.can_terminate = True
            sl.pull_outputs()
            bad = sl.nonfinite()
            if bad:
                raise _Fail(sl, "a Real is not finite after initialisation", bad)

        def record(n):
            nonlocal rows
            row = [a[j] for a, j in rec]
            buf[rows] = row
            rows += 1
            for o in sample_obs:
                o.sample(n * dt, row)

        for o in observers:
            if hasattr(o, "start"):
                o.start(list(names))
        sample_obs = [o for o in observers if hasattr(o, "sample")]
        record(0)

        # -- events, indexed by step ----------------------------------------------------
        events_at: Dict[int, list] = {}
        for ev in scenario.events:
            events_at.setdefault(ev.step_index, []).append(ev)
        event_steps = sorted(events_at)
        ramps: List[list] = []

        def apply_events(n):
            for ev in events_at[n]:
                sl = slaves[ev.component]
                var = sl.info.variables[ev.variable]
                # a new event on a variable ends a ramp on it
                ramps[:] = [r for r in ramps if r[0] != ev.name]
                if var.causality == "input" and var.type in _TYPES:
                    p = sl.ports[var.type]
                    j = p.set_index[ev.variable]
                    a, k = p.sources[j]
                    if ev.action == "bias":
                        p.biases[j] = ev.value
                    else:
                        current = a[k]
                        if j not in p.consts:  # cut the connection off: a constant from now on
                            a = (_CTYPE[var.type] * 1)(current)
                            p.sources[j] = (a, 0)
                            p.consts.add(j)
                        if ev.action == "set":
                            a[0] = ev.value
                        else:  # ramp
                            ramps.append([ev.name, n, ev.duration_steps, current, ev.value, a, None])
                    p.rebuild()
                else:  # a tunable parameter (or a String input)
                    if ev.action == "set":
                        sl.set_values({ev.variable: ev.value}, f"event at t = {n * dt!r}")
                    else:
                        current = sl.get_value(ev.variable)
                        if ev.action == "bias":
                            sl.set_values({ev.variable: current + ev.value}, f"event at t = {n * dt!r}")
                        else:
                            ramps.append([ev.name, n, ev.duration_steps, current, ev.value, None, sl])

        def advance_ramps(n):
            done = []
            for r in ramps:
                name, n0, d, v0, v1, arr, sl = r
                value = v1 if n >= n0 + d else v0 + (v1 - v0) * ((n - n0) / d)
                if arr is not None:
                    arr[0] = value
                else:
                    sl.set_values({name.split(".", 1)[1]: value}, f"ramp at t = {n * dt!r}")
                if n >= n0 + d:
                    done.append(r)
            for r in done:
                ramps.remove(r)

        # -- the loop ----------------------------------------------------------------------
        order_slaves = list(slaves.values())
        jacobi = exp.algorithm == "jacobi"
        steps_done = _loop(order_slaves, N, dt, every, jacobi, record, event_steps, apply_events,
                           ramps, advance_ramps, current)
    except _Fail as f:
        sl = f.slave
        n = current["n"]
        error = RunError(f.what, component=sl.name, variable=f.variable, time=n * dt,
                         last_log=logs.last.get(sl.name))
        steps_done = n
    except RunError as e:
        error = e
    finally:
        # free every instance, also on errors (an instance that failed to instantiate is not freed)
        close_errors = []
        fatal_fmus = {sl.info.path for sl in slaves.values() if sl.fatal}
        for sl in slaves.values():
            if sl.info.path in fatal_fmus:
                sl.fatal = True
        for sl in slaves.values():
            try:
                sl.close()
            except Exception as e:  # report, but keep freeing the others
                close_errors.append(f"{sl.name}: {e}")
        shutil.rmtree(workdir, ignore_errors=True)
        logs.__exit__(None, None, None)
        if close_errors and error is None:
            error = RunError("freeing the instances failed: " + "; ".join(close_errors), time=N * dt)

    wall = _time.perf_counter() - t_start
    time_axis = (np.arange(rows, dtype=np.int64) * every) * dt  # t = n * dt, n an integer
    signals = {name: buf[:rows, i].copy() for i, name in enumerate(names)}
    result = Result(scenario=scenario, time=time_axis, signals=signals, kinds=kinds,
                    logs=tuple(logs.records), wall_time=wall, status="ok" if error is None else "failed",
                    steps=steps_done, fmus=fmus, error=error)
    for o in observers:
        if hasattr(o, "finish"):
            o.finish(result)
    if out_dir is not None:
        write_results(result, out_dir)
    if error is not None:
        error.result = result
        raise error
    return result


def _loop(slaves: List[_Slave], N: int, dt: float, every: int, jacobi: bool, record, event_steps,
          apply_events, ramps, advance_ramps, current) -> int:
    """The master loop; returns the number of base steps done. Raises _Fail on an FMU failure.

    A component with step multiple k steps at every n with n % k == 0, over k * dt (the
    last step shortened to end at N), and publishes its outputs (reads them back) at the
    end of its step: at base step n + k - 1, in its place in the order. So a slow
    component's held outputs are never ahead of the communication point recorded.
    """
    def make_plan():
        # per component, everything the loop touches, flattened into tuples of locals
        # (rebuilt when an event changes what feeds an input)
        out = []
        for sl in slaves:
            sets = tuple((fn, p.set_vrs, p.n_set, p.set_vals, p.copies, p.bias_list, "fmi2Set" + p.type)
                         for p, fn in sl.set_ops)
            gets = tuple((fn, p.get_vrs, p.n_get, p.get_vals, "fmi2Get" + p.type) for p, fn in sl.get_ops)
            ro = sl.real_out
            single = ro is not None and len(ro) == 1
            out.append((sl, sl.c, sl.do_step, sl.multiple, sets, gets, None if single else ro, ro if single else None))
        return tuple(out)

    plan = make_plan()
    cold = tuple(sl for sl in slaves if sl.cold_get_ops)
    next_event = event_steps[0] if event_steps else -1
    ev_i = 0
    h1 = dt
    for n in range(N):
        current["n"] = n
        if n == next_event:
            apply_events(n)
            plan = make_plan()
            ev_i += 1
            next_event = event_steps[ev_i] if ev_i < len(event_steps) else -1
        if ramps:
            advance_ramps(n)
        t = n * dt
        if jacobi:  # every stepping component reads the values of point n
            for p in plan:
                k = p[3]
                if k == 1 or n % k == 0:
                    for _fn, _vrs, _n, vals, copies, biases, _name in p[4]:
                        for j, a, i in copies:
                            vals[j] = a[i]
                        for j, b in biases:
                            vals[j] += b
        for sl, c, do_step, k, sets, gets, real_out, real_1 in plan:
            if k == 1:
                h = h1
            elif n % k == 0:
                h = (k if n + k <= N else N - n) * dt
            else:
                h = 0.0
            if h:
                for fn, vrs, nv, vals, copies, biases, name in sets:
                    if not jacobi:  # Gauss-Seidel: read what the predecessors just produced
                        for j, a, i in copies:
                            vals[j] = a[i]
                        for j, b in biases:
                            vals[j] += b
                    st = fn(c, vrs, nv, vals)
                    if st:
                        sl.check(st, name)
                st = do_step(c, t, h, 1)
                if st:
                    sl.check(st, "fmi2DoStep")
            if k == 1 or (n + 1) % k == 0 or n + 1 == N:
                for fn, vrs, nv, vals, name in gets:
                    st = fn(c, vrs, nv, vals)
                    if st:
                        sl.check(st, name)
                if real_1 is not None:
                    s = real_1[0]
                else:
                    s = sum(real_out) if real_out is not None else 0.0
                if s - s != 0.0:  # nan or inf somewhere (or an overflowing sum: look closer)
                    bad = sl.nonfinite()
                    if bad:
                        current["n"] = n + 1
                        raise _Fail(sl, "a Real turned non-finite", bad)
        if (n + 1) % every == 0:
            current["n"] = n + 1
            for sl in cold:
                sl.pull_cold()
            record(n + 1)
    current["n"] = N
    return N
