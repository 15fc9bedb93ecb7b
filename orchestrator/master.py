"""The co-simulation master: an execution composed of parts, in libcosim's manner.

- the FMU instances (``instance.FmuInstance``: ports, bound C functions, checked calls),
  one per component, in the system's stepping order;
- the fixed-step algorithm (``algorithm.FixedStepAlgorithm``: Gauss-Seidel or Jacobi,
  multirate, an integer step clock: the time of base step n is ``n * step``);
- the event schedule, a manipulator (``schedule.EventSchedule``: ``set``, ``bias`` and
  ``ramp`` on inputs and tunable parameters; its docstring states their semantics);
- the recorder, an observer (``recorder.Recorder``: the recorded signals at every output
  interval, passed on to the user's observers);
- the log sink (``log_sink.LogSink``: the FMUs' messages, used with ``with``).

``simulate(scenario)`` builds an ``Execution`` and runs it. Every FMI status is checked;
an error, a fatal status or a non-finite Real stops the run with a RunError naming the
component, the variable, the time and the FMU's last log line. Every instance is freed
(and terminated where FMI allows it) on every path.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time as _time
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional

import fmpy

from .algorithm import FixedStepAlgorithm
from .errors import RunError
from .files import sha256_file
from .instance import CTYPE, CallFailed, FmuInstance, start_value
from .log_sink import LogSink
from .recorder import Recorder
from .results import Result, write_results
from .scenario import Scenario
from .schedule import EventSchedule


class Execution:
    """One run of a scenario: its instances, algorithm, event schedule, recorder and log
    sink, composed by ``run``.

    observers: objects with any of ``start(names)``, ``sample(t, values)`` (at every
    recorded row, values in the order of names) and ``finish(result)``.
    generic_log_message: a classifier of FMU log messages (see ``simulate``).
    instrument: for an instrumented run, an object whose ``wrap(instance, function, fn)``
    returns the callable the loop calls instead of each fmi2Set*/fmi2Get*/fmi2DoStep
    (``orchestrator.instrument``: timing them, or no-op functions).
    After ``run``, ``loop_wall_s`` is the wall time of the stepping loop alone (base step
    0 to the stop time, events and recorded rows included; no setup nor teardown) and
    ``loop_cpu_s`` the process's CPU time in it (``time.process_time``: what other
    processes of a shared machine do not inflate).
    """

    def __init__(self, scenario: Scenario, observers: Iterable[Any] = (),
                 generic_log_message: Optional[Callable[[str], bool]] = None, instrument=None):
        self.scenario = scenario
        self.observers = list(observers)
        self.generic_log_message = generic_log_message
        self.instrument = instrument
        self.instances: Dict[str, FmuInstance] = {}
        self.loop_wall_s: Optional[float] = None
        self.loop_cpu_s: Optional[float] = None

    def run(self) -> Result:
        """Run to the stop time; return the Result (``error`` set when the run failed)."""
        t_start = _time.perf_counter()
        self.instances = {}
        scenario = self.scenario
        exp = scenario.experiment
        dt, N = exp.step, exp.n_steps
        fmus = self._fmu_digests()
        names = list(scenario.signals)
        kinds: Dict[str, str] = {}
        recorder: Optional[Recorder] = None
        steps_done = 0
        error: Optional[RunError] = None
        workdir = tempfile.mkdtemp(prefix="orchestrator-")
        with LogSink(self.generic_log_message) as logs:
            try:
                self._load_instances(workdir)
                schedule = EventSchedule(scenario.events, self.instances, dt)
                recorder = self._wire(names, kinds, schedule)
                self._initialise(logs)
                recorder.start()
                recorder.sample(0, read_cold=False)
                algorithm = FixedStepAlgorithm(list(self.instances.values()), dt, N,
                                               jacobi=exp.algorithm == "jacobi")
                t_loop, cpu_loop = _time.perf_counter(), _time.process_time()
                steps_done = algorithm.run(schedule, recorder)
                self.loop_wall_s = _time.perf_counter() - t_loop
                self.loop_cpu_s = _time.process_time() - cpu_loop
            except CallFailed as f:
                n = f.step or 0
                error = RunError(f.what, component=f.instance.name, variable=f.variable, time=n * dt,
                                 last_log=logs.last.get(f.instance.name))
                steps_done = n
            except RunError as e:
                error = e
            finally:
                close_error = self._close_all()
                shutil.rmtree(workdir, ignore_errors=True)
                if close_error is not None and error is None:
                    error = RunError(close_error, time=N * dt)
            records = tuple(logs.records)
        wall = _time.perf_counter() - t_start
        if recorder is None:  # failed before anything could be recorded
            recorder = Recorder(names, (), exp.output_every, dt, observers=self.observers)
        result = Result(scenario=scenario, time=recorder.time(), signals=recorder.signals(), kinds=kinds,
                        logs=records, wall_time=wall, status="ok" if error is None else "failed",
                        steps=steps_done, fmus=fmus, error=error)
        recorder.finish(result)
        return result

    # -- the parts ------------------------------------------------------------------------
    def _fmu_digests(self) -> Dict[str, Dict[str, str]]:
        fmus: Dict[str, Dict[str, str]] = {}
        sha_by_path: Dict[Path, str] = {}
        for comp in self.scenario.system.components:
            if comp.fmu not in sha_by_path:
                sha_by_path[comp.fmu] = sha256_file(comp.fmu)
            fmus[comp.name] = {"path": str(comp.fmu), "sha256": sha_by_path[comp.fmu]}
        return fmus

    def _load_instances(self, workdir: str) -> None:
        """Extract each FMU once; one instance per component, in stepping order."""
        system = self.scenario.system
        unzipped: Dict[Path, str] = {}
        for comp in system.components:
            if comp.fmu not in unzipped:
                unzipped[comp.fmu] = fmpy.extract(str(comp.fmu),
                                                  unzipdir=os.path.join(workdir, str(len(unzipped))))
        for name in system.order:
            comp = system.component(name)
            self.instances[name] = FmuInstance(name, system.info(name), unzipped[comp.fmu],
                                               self.scenario.rates.get(name, comp.step_multiple))

    def _wire(self, names: List[str], kinds: Dict[str, str], schedule: EventSchedule) -> Recorder:
        """Resolve once what each instance reads and sets; return the recorder."""
        scenario, inst = self.scenario, self.instances
        connections = scenario.system.connections
        for conn in connections:
            src = inst[conn.source_component]
            vtype = src.info.variables[conn.source_variable].type
            src.ports[vtype].want_get(conn.source_variable)
            src.ports[vtype].fed = True
            inst[conn.target_component].ports[vtype].want_set(conn.target_variable)
        rec_refs = []
        for s in names:
            comp, var = s.split(".", 1)
            vtype = inst[comp].info.variables[var].type
            kinds[s] = vtype
            rec_refs.append((comp, vtype, inst[comp].ports[vtype].want_get(var)))
        schedule.declare_inputs()  # inputs acted on by events are set every step
        for sl in inst.values():
            for p in sl.ports.values():
                p.freeze(sl.info)
        for conn in connections:
            src = inst[conn.source_component]
            vtype = src.info.variables[conn.source_variable].type
            sp, tp = src.ports[vtype], inst[conn.target_component].ports[vtype]
            tp.sources[tp.set_index[conn.target_variable]] = (sp.get_vals, sp.get_index[conn.source_variable])
        # start values of the exchanged outputs until their FMU is initialised
        for sl in inst.values():
            for p in sl.ports.values():
                for j, name in enumerate(p.get_names):
                    start = start_value(sl.info.variables[name])
                    if start is not None:
                        p.get_vals[j] = start
                # an unconnected input that events act on: fed by a constant of the master,
                # its start value until an event changes it
                for j, (a, k) in enumerate(p.sources):
                    if a is None:
                        start = start_value(sl.info.variables[p.set_names[j]])
                        p.sources[j] = ((CTYPE[p.type] * 1)(start or 0), 0)
                        p.consts.add(j)
                p.rebuild()
        sources = [(inst[c].ports[t].get_vals, j) for c, t, j in rec_refs]
        cold = [sl for sl in inst.values() if any(len(p.get_names) and not (p.fed or t == "Real")
                                                  for t, p in sl.ports.items())]
        exp = scenario.experiment
        return Recorder(names, sources, exp.output_every, exp.step, cold, self.observers)

    def _initialise(self, logs: LogSink) -> None:
        """Instantiate and initialise every instance, in order."""
        exp = self.scenario.experiment
        for sl in self.instances.values():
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
            sl.call("fmi2SetupExperiment", sl.fmu.setupExperiment, None, 0.0, exp.n_steps * exp.step)
            sl.call("fmi2EnterInitializationMode", sl.fmu.enterInitializationMode)
            params = self.scenario.parameters.get(sl.name)
            if params:
                sl.set_values(dict(params), "setting parameters")
            sl.bind(self.instrument)
            sl.push_inputs()
            sl.call("fmi2ExitInitializationMode", sl.fmu.exitInitializationMode)
            sl.can_terminate = True
            sl.pull_outputs()
            bad = sl.nonfinite()
            if bad:
                raise CallFailed(sl, "a Real is not finite after initialisation", bad)

    def _close_all(self) -> Optional[str]:
        """Free every instance (an instance that failed to instantiate is not freed); after
        fmi2Fatal no instance of that FMU is called again. A message if freeing failed."""
        instances = list(self.instances.values())
        fatal_fmus = {sl.info.path for sl in instances if sl.fatal}
        for sl in instances:
            if sl.info.path in fatal_fmus:
                sl.fatal = True
        errors = []
        for sl in instances:
            try:
                sl.close()
            except Exception as e:  # report, but keep freeing the others
                errors.append(f"{sl.name}: {e}")
        return "freeing the instances failed: " + "; ".join(errors) if errors else None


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
    result = Execution(scenario, observers, generic_log_message).run()
    if out_dir is not None:
        write_results(result, out_dir)
    if result.error is not None:
        result.error.result = result
        raise result.error
    return result
