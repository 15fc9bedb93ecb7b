"""fmpy's SSP simulator (``fmpy.ssp.simulation.simulate_ssp``), with what it leaves out worked
around (see :mod:`orchestrator.engines`)."""

from __future__ import annotations

import contextlib
import threading
from typing import Optional

import numpy as np

from ..formats.crosscheck import structured
from ..ssp.layout import PARAMETER_SET_NAME
from ..ssp.read import read_ssp_checked
from . import EngineError, experiment

_FMPY_PATCH_LOCK = threading.Lock()


@contextlib.contextmanager
def _fmpy_set_value_with_strings():
    """Make fmpy.ssp.simulation.set_value set String values and parse Boolean literals.

    fmpy 0.3.32's ``set_value`` raises "Unsupported type: String" and sets a Boolean
    to ``value != 0.0``, true for the literal "false". It is a module global looked up
    at call time, so it is swapped for the duration of one run (under a lock: not
    re-entrant across threads) and always restored.
    """
    from fmpy.ssp import simulation as fs

    original = fs.set_value

    def set_value(component, name, value):
        variable = component.variables[name]
        vr = [variable.valueReference]
        if variable.type == "String":
            component.fmu.setString(vr, [str(value)])
        elif variable.type == "Boolean" and isinstance(value, str):
            component.fmu.setBoolean(vr, [value.strip() in ("true", "1")])
        else:
            original(component, name, value)

    with _FMPY_PATCH_LOCK:
        fs.set_value = set_value
        try:
            yield
        finally:
            fs.set_value = original


def simulate_ssp_fmpy(path, start_time: Optional[float] = None, stop_time: Optional[float] = None,
                      step_size: Optional[float] = None) -> np.ndarray:
    """Run an SSP package in fmpy's SSP simulator (Jacobi); return a structured array.

    Times and step default to the package's DefaultExperiment and master annotation.
    The package's parameter values (system level) are applied; exactly
    ``round((stop - start) / h)`` steps are taken; row i holds the values at the
    end of step i, stamped with that time (start + (i + 1) h). Columns: 'time' and
    'component.connector' for every connector.
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    package = read_ssp_checked(path)
    start, stop, h, n = experiment(package, start_time, stop_time, step_size)
    pset = ParameterSet(name=PARAMETER_SET_NAME)
    for full, value in package.parameters.items():
        pset.parameters.append(Parameter(name=full, value=value))
    with _fmpy_set_value_with_strings():
        # stop half a step early: fmpy loops `while time < stop_time` on an accumulated time
        raw = simulate_ssp(str(path), start_time=start, stop_time=start + (n - 0.5) * h, step_size=h,
                           parameter_set=pset)
    if len(raw) != n:
        raise EngineError(f"fmpy simulate_ssp took {len(raw)} steps, {n} were asked")
    names = [name for name in raw.dtype.names[1:]]
    return structured(start + h * np.arange(1, n + 1), {name: raw[name] for name in names})
