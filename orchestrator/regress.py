"""Regression of co-simulation results against committed reference results.

Generic: it knows cases, signals and files, nothing of what the FMUs model.

Reference files (the FMI cross-check layout)
--------------------------------------------
A case ``<group>/<Name>`` keeps its reference in ``<root>/<group>/<Name>/``:

- ``<Name>_ref.csv``: the reference signals. Comma separated, ``\\n`` line ends, a header
  of quoted names (``"time"`` first, then the signals, named as the result names them:
  ``component.variable`` for a system, the modelDescription name for one FMU). The
  time column is written with ``repr`` (the exact double of the communication point),
  the values with 12 significant digits (``%.12g``: well below any tolerance used here,
  and a third of the size of ``repr``).
- ``<Name>_ref.opt``: ``StartTime, <s>``, ``StopTime, <s>``, ``StepSize, <s>``, ``RelTol, <1>``
  (one per line, as ``fmpy.util.read_ref_opt_file`` reads them). StepSize is the
  communication step; RelTol is also the relative tolerance of the tight comparison.
- ``<Name>_in.csv`` (cases of one FMU driven by inputs): the input signals, same layout,
  one row per communication point (step-wise inputs: see :func:`run_fmu`).
- ``<Name>_par.ssv`` (cases of one FMU): the parameter values the case sets (SSP 1.0
  ParameterSet), which the cross-check layout has no place for.

Two criteria per signal
-----------------------
1. The FMI cross-check band (``fmpy.util.validate_result`` through
   :func:`orchestrator.ssp.compare_results`): the fraction of result samples outside a
   band around the reference (10 % of the signal's range, 20 samples wide); 0 passes.
   It tolerates what differs between tools; it lets small drifts through. Both are
   evaluated at the reference's resolution: the result is interpolated at the
   reference's samples (a reference kept every 50 ms cannot show what a 10 ms result
   does between two of its rows, and the band would call such detail an outlier).
2. A tight tolerance at every reference sample (the result interpolated there):
   ``|result - reference| <= atol + rtol * |reference|`` with rtol = RelTol of the .opt
   (default :data:`DEFAULT_RTOL`) and ``atol = DEFAULT_ATOL_SCALE * max(range, peak)``
   of the reference signal (an all-zero signal: ``DEFAULT_ATOL_SCALE``).

A signal passes when both pass. A missing or unreadable reference file is an error
(naming the file), never a pass.
"""

from __future__ import annotations

import csv
import dataclasses
import fnmatch
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple
from xml.etree import ElementTree as ET

import numpy as np

from .files import atomic_write
from .errors import ConfigError, listing, suggest
from .values import check_value, parse_literal

DEFAULT_RTOL = 1e-6
DEFAULT_ATOL_SCALE = 1e-9
VALUE_FORMAT = ".12g"
OPT_KEYS = ("StartTime", "StopTime", "StepSize", "RelTol")

LS_REF_NAME = "org.fmi-standard.fmi-ls-ref"
LS_REF_DIR = f"extra/{LS_REF_NAME}"
LS_REF_VERSION = "1.0.0-alpha.1"
LS_REF_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
LS_NS = "http://fmi-standard.org/fmi-ls-manifest"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


class ReferenceFileError(ConfigError):
    """A reference file is missing or unreadable (``problems`` names each file and what is wrong)."""


class OverrideError(ConfigError):
    """A ``COMPONENT.PARAM=VALUE`` override names an unknown component or parameter, or a bad value."""


# --------------------------------------------------------------------------------------
# files


def file_names(stem: str) -> Dict[str, str]:
    return {"ref": f"{stem}_ref.csv", "opt": f"{stem}_ref.opt", "in": f"{stem}_in.csv", "par": f"{stem}_par.ssv"}


def csv_text(data: np.ndarray, columns: Optional[Sequence[str]] = None, rows: Optional[Sequence[int]] = None) -> str:
    """A structured array ('time' first) as cross-check CSV text (see the module docstring)."""
    names = list(columns) if columns is not None else [n for n in data.dtype.names if n != "time"]
    sel = data if rows is None else data[np.asarray(rows, dtype=int)]
    header = ",".join('"' + n.replace('"', '""') + '"' for n in ["time"] + names)
    cols = [[repr(float(t)) for t in sel["time"]]]
    for n in names:
        cols.append([format(float(v), VALUE_FORMAT) for v in sel[n]])
    return "\n".join([header] + [",".join(r) for r in zip(*cols)]) + "\n"


def parse_csv(text: str, where: str) -> np.ndarray:
    """Cross-check CSV text -> structured array; ReferenceFileError naming ``where`` and the line."""
    problems: List[str] = []
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise ReferenceFileError([f"{where}: empty; must start with a header line of quoted names, \"time\" first"])
    try:
        header = next(csv.reader([lines[0]]))
    except csv.Error as exc:
        raise ReferenceFileError([f"{where}: line 1: not a CSV header: {exc}"]) from None
    names = [h.strip() for h in header]
    if not names or names[0] != "time":
        raise ReferenceFileError([f"{where}: line 1: the first column is {names[0] if names else ''!r}; "
                                  "must be \"time\""])
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ReferenceFileError([f"{where}: line 1: columns listed twice: {', '.join(dup)}"])
    rows: List[List[float]] = []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            problems.append(f"{where}: line {i}: empty line")
            continue
        cells = line.split(",")
        if len(cells) != len(names):
            problems.append(f"{where}: line {i}: {len(cells)} values; the header has {len(names)} columns")
            continue
        try:
            row = [float(c) for c in cells]
        except ValueError:
            bad = next(c for c in cells if not _is_float(c))
            problems.append(f"{where}: line {i}: {bad!r} is not a number")
            continue
        if not all(math.isfinite(v) for v in row):
            problems.append(f"{where}: line {i}: a value is not finite")
            continue
        rows.append(row)
        if len(problems) >= 10:
            break
    if not problems and len(rows) < 2:
        problems.append(f"{where}: {len(rows)} data row(s); at least 2 are needed")
    if not problems:
        t = np.array([r[0] for r in rows])
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            problems.append(f"{where}: line {back[0] + 3}: time {float(t[back[0] + 1])!r} does not increase")
    if problems:
        raise ReferenceFileError(problems)
    out = np.zeros(len(rows), dtype=[(n, np.float64) for n in names])
    arr = np.array(rows, dtype=np.float64)
    for j, n in enumerate(names):
        out[n] = arr[:, j]
    return out


def _is_float(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def opt_text(start: float, stop: float, step: float, rel_tol: float) -> str:
    return f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\nRelTol, {rel_tol!r}\n"


def parse_opt(text: str, where: str) -> Dict[str, float]:
    """A cross-check .opt file -> {StartTime, StopTime, StepSize, RelTol}; ReferenceFileError when not valid."""
    opts: Dict[str, float] = {}
    problems: List[str] = []
    for i, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        parts = [p.strip() for p in line.split(",")]
        if len(parts) != 2:
            problems.append(f"{where}: line {i}: {line!r} is not 'Key, value'")
            continue
        try:
            opts[parts[0]] = float(parts[1])
        except ValueError:
            problems.append(f"{where}: line {i}: {parts[1]!r} is not a number")
    for key in OPT_KEYS:
        if key not in opts and not any(f": line" in p and key in p for p in problems):
            problems.append(f"{where}: {key} missing; must have the lines {', '.join(OPT_KEYS)}")
    if not problems:
        if not opts["StartTime"] < opts["StopTime"]:
            problems.append(f"{where}: StartTime must be < StopTime")
        if not 0 < opts["StepSize"] <= opts["StopTime"] - opts["StartTime"]:
            problems.append(f"{where}: StepSize must be > 0 and <= StopTime - StartTime")
        if not 0 < opts["RelTol"] < 1:
            problems.append(f"{where}: RelTol must be in (0, 1)")
    if problems:
        raise ReferenceFileError(problems)
    return opts


def ssv_text(parameters: Mapping[str, Tuple[str, Any]], name: str) -> str:
    """SSP 1.0 ParameterSet of {name: (type, value)} (type: Real, Integer, Boolean, String)."""
    ET.register_namespace("ssv", SSV_NS)
    ps = ET.Element(f"{{{SSV_NS}}}ParameterSet", {"version": "1.0", "name": name})
    params = ET.SubElement(ps, f"{{{SSV_NS}}}Parameters")
    for pname, (type_, value) in parameters.items():
        p = ET.SubElement(params, f"{{{SSV_NS}}}Parameter", {"name": pname})
        if type_ == "Real":
            text = repr(float(value))
        elif type_ == "Boolean":
            text = "true" if value else "false"
        else:
            text = str(value)
        ET.SubElement(p, f"{{{SSV_NS}}}{type_}", {"value": text})
    ET.indent(ps, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(ps, encoding="unicode") + "\n"


def parse_ssv(text: str, where: str) -> Dict[str, Tuple[str, Any]]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ReferenceFileError([f"{where}: not valid XML: {exc}"]) from None
    if root.tag != f"{{{SSV_NS}}}ParameterSet":
        raise ReferenceFileError([f"{where}: the root element is {root.tag!r}; must be an SSP 1.0 ssv:ParameterSet"])
    out: Dict[str, Tuple[str, Any]] = {}
    problems = []
    for p in root.iter(f"{{{SSV_NS}}}Parameter"):
        for child in p:
            type_ = child.tag.split("}")[-1]
            raw = child.get("value", "")
            try:
                value = {"Real": float, "Integer": int, "Boolean": lambda s: s.strip() in ("true", "1"),
                         "String": str}[type_](raw)
            except (KeyError, ValueError):
                problems.append(f"{where}: parameter {p.get('name')!r}: {type_} {raw!r} is not supported")
                continue
            out[p.get("name")] = (type_, value)
    if problems:
        raise ReferenceFileError(problems)
    return out


@dataclass(frozen=True)
class Reference:
    """The committed reference of one case, as read (texts kept to report what an update changes)."""

    folder: Path
    stem: str
    ref: np.ndarray
    opt: Dict[str, float]
    inputs: Optional[np.ndarray] = None
    parameters: Optional[Dict[str, Tuple[str, Any]]] = None
    texts: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)


def read_reference(folder: Path, stem: str, with_inputs: bool = False) -> Reference:
    """Read ``folder``'s reference files; every problem (a missing file, a bad line) is gathered."""
    folder = Path(folder)
    names = file_names(stem)
    wanted = ["ref", "opt"] + (["in", "par"] if with_inputs else [])
    problems: List[str] = []
    texts: Dict[str, str] = {}
    for kind in wanted:
        path = folder / names[kind]
        try:
            texts[kind] = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            problems.append(f"{path}: missing (write the references with --update)")
        except (OSError, UnicodeDecodeError) as exc:
            problems.append(f"{path}: unreadable: {exc}")
    parsed: Dict[str, Any] = {}
    parsers = {"ref": parse_csv, "in": parse_csv, "opt": parse_opt, "par": parse_ssv}
    for kind, text in texts.items():
        try:
            parsed[kind] = parsers[kind](text, str(folder / names[kind]))
        except ReferenceFileError as exc:
            problems.extend(exc.problems)
    if problems:
        raise ReferenceFileError(problems)
    return Reference(folder, stem, parsed["ref"], parsed["opt"], parsed.get("in"), parsed.get("par"), texts)


# --------------------------------------------------------------------------------------
# comparison


@dataclass(frozen=True)
class SignalCheck:
    case: str
    signal: str
    max_abs: float  # max |result - reference| at the reference's samples
    max_rel: float  # max_abs / the reference's peak magnitude
    outside_band: float  # fraction of result samples outside the cross-check band
    outside_tol: int  # reference samples where the tight tolerance is exceeded
    rtol: float
    atol: float
    problem: str = ""  # e.g. the signal is missing from the result

    @property
    def band_ok(self) -> bool:
        return not self.problem and self.outside_band == 0

    @property
    def tight_ok(self) -> bool:
        return not self.problem and self.outside_tol == 0

    @property
    def passed(self) -> bool:
        return self.band_ok and self.tight_ok


def _structured(time, columns: Mapping[str, np.ndarray]) -> np.ndarray:
    out = np.zeros(len(time), dtype=[("time", np.float64)] + [(k, np.float64) for k in columns])
    out["time"] = time
    for k, v in columns.items():
        out[k] = v
    return out


def compare(case: str, result: np.ndarray, reference: np.ndarray, rtol: float = DEFAULT_RTOL,
            atol_scale: float = DEFAULT_ATOL_SCALE) -> List[SignalCheck]:
    """Check every signal of ``reference`` in ``result`` (structured arrays, 'time' first)."""
    from .ssp import compare_results  # the cross-check band, shared with the SSP engine comparisons

    checks = []
    t_ref = np.asarray(reference["time"], float)
    t_res = np.asarray(result["time"], float)
    for s in reference.dtype.names[1:]:
        y_ref = np.asarray(reference[s], float)
        scale = max(float(np.ptp(y_ref)), float(np.max(np.abs(y_ref)))) or 1.0
        atol = atol_scale * scale
        if s not in result.dtype.names:
            checks.append(SignalCheck(case, s, math.inf, math.inf, 1.0, len(y_ref), rtol, atol,
                                      "not in the result"))
            continue
        if t_res.size < 2 or t_res[-1] < t_ref[-1] - 1e-9 * max(1.0, abs(t_ref[-1])) or t_res[0] > t_ref[0] + 1e-9:
            checks.append(SignalCheck(case, s, math.inf, math.inf, 1.0, len(y_ref), rtol, atol,
                                      f"the result covers [{t_res[0]:g}, {t_res[-1]:g}] s, the reference "
                                      f"[{t_ref[0]:g}, {t_ref[-1]:g}] s"))
            continue
        y_at = np.interp(t_ref, t_res, np.asarray(result[s], float))  # the result at the reference's samples
        dev = np.abs(y_at - y_ref)
        max_abs = float(np.max(dev))
        peak = float(np.max(np.abs(y_ref)))
        band = compare_results(_structured(t_ref, {s: y_at}), _structured(t_ref, {s: y_ref}), [s]).signals[0]
        checks.append(SignalCheck(case, s, max_abs, max_abs / peak if peak > 0 else (0.0 if max_abs == 0 else math.inf),
                                  float(band.rel_out), int(np.sum(dev > atol + rtol * np.abs(y_ref))), rtol, atol))
    return checks


def plot_check(path: Path, check: SignalCheck, result: np.ndarray, reference: np.ndarray) -> Path:
    """PNG of the reference, its cross-check band, the result and its outliers (matplotlib Agg)."""
    from fmpy.util import validate_signal
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    s = check.signal
    t_ref = np.array(reference["time"], float)
    y_ref = np.asarray(reference[s], float)
    fig = Figure(figsize=(9, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    if s in result.dtype.names:
        t = np.asarray(result["time"], float)
        y = np.asarray(result[s], float)
        t_band, y_min, y_max, out = validate_signal(t=t, y=y, t_ref=t_ref.copy(), y_ref=y_ref)
        ax.fill_between(t_band, y_min, y_max, color="tab:blue", alpha=0.2, lw=0, label="cross-check band")
        ax.plot(t_ref, y_ref, color="tab:blue", lw=1.0, label="reference")
        ax.plot(t, y, color="tab:red", lw=0.8, ls="--", label="result")
        if np.any(out):
            ax.plot(t[out], y[out], "o", ms=2.5, color="tab:red", label="outside the band")
    else:
        ax.plot(t_ref, y_ref, color="tab:blue", lw=1.0, label="reference")
    ax.set_title(f"{check.case}: {s}  (max |dev| {check.max_abs:.3g}, outside band {check.outside_band:.1%}, "
                 f"{check.outside_tol} samples over tolerance)", fontsize=9)
    ax.set_xlabel("time / s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    return path


# --------------------------------------------------------------------------------------
# overrides


def parse_overrides(items: Iterable[str], components: Mapping[str, Sequence[Any]],
                    checks: Optional[Callable] = None) -> Dict[str, Dict[str, Any]]:
    """``["comp.param=value", ...]`` -> {comp: {param: value}}, checked against the FMUs.

    components: component name -> the FmuInfo objects it has in the cases (one or more).
    checks: an optional domain check ``checks(component, model_name, variable, value)``
    returning a problem or None (as for ``load_scenario``). All problems are gathered in
    one OverrideError.
    """
    out: Dict[str, Dict[str, Any]] = {}
    problems: List[str] = []
    for item in items:
        where = f"--set {item}"
        name, sep, text = item.partition("=")
        comp, dot, var = name.strip().partition(".")
        if not sep or not dot or not comp or not var:
            problems.append(f"{where}: must be COMPONENT.PARAMETER=VALUE")
            continue
        if comp not in components:
            problems.append(f"{where}: unknown component {comp!r}{suggest(comp, components)}; "
                            f"components are {listing(components)}")
            continue
        value = None
        for info in components[comp]:
            v = info.variables.get(var)
            params = [p.name for p in info.variables.values() if p.causality == "parameter"]
            if v is None or v.causality != "parameter":
                what = (f"{comp!r} ({info.model_name}) has no parameter {var!r}{suggest(var, params)}" if v is None
                        else f"{comp}.{var} has causality {v.causality!r}; only a parameter can be set")
                problems.append(f"{where}: {what}; the parameters of {comp!r} are {listing(params, limit=40)}")
                break
            try:
                value = parse_literal(text.strip(), v.type)
            except ValueError:
                problems.append(f"{where}: {text!r} is not {v.type}")
                break
            msg = check_value(v, value)
            if msg is None and checks is not None:
                msg = checks(comp, info.model_name, var, value)
            if msg:
                problems.append(f"{where}: {msg}")
                break
        else:
            out.setdefault(comp, {})[var] = value
    if problems:
        raise OverrideError(problems)
    return out


# --------------------------------------------------------------------------------------
# cases


@dataclass(frozen=True)
class ScenarioCase:
    """A whole system run: a scenario file, run by the orchestrator.

    loader: path -> Scenario (validated). signals: the reference signals (those the
    scenario records). ref_every: a reference row every ``ref_every`` recorded rows.
    """

    name: str
    stem: str
    path: Path
    loader: Callable[[Path], Any]
    signals: Tuple[str, ...]
    ref_every: int = 1
    rel_tol: float = DEFAULT_RTOL

    has_inputs = False

    def scenario(self, overrides: Mapping[str, Mapping[str, Any]] = None):
        """The case's scenario, with the overrides of its components set (validated again in full:
        ConfigError naming the ``--set`` when a value does not fit this scenario)."""
        scenario = self.loader(self.path)
        names = set(scenario.system.component_names())
        values = {f"{comp}.{var}": value for comp, vs in (overrides or {}).items() if comp in names
                  for var, value in vs.items()}
        if values:
            scenario = scenario.with_parameters(values, source="--set " + " --set ".join(
                f"{name}={value}" for name, value in values.items()))
        return scenario

    def components(self) -> Dict[str, Any]:
        scenario = self.loader(self.path)
        return {c.name: scenario.system.info(c.name) for c in scenario.system.components}

    def run(self, overrides=None, reference: Optional[Reference] = None) -> np.ndarray:
        """Every recorded signal of a run (structured array)."""
        from .master import simulate

        result = simulate(self.scenario(overrides))
        return _structured(result.time, {k: np.asarray(v, float) for k, v in result.signals.items()})

    def files_from(self, full: np.ndarray, scenario) -> Dict[str, str]:
        signals = [s for s in self.signals if s in full.dtype.names]
        rows = range(0, len(full), self.ref_every)
        exp = scenario.experiment
        names = file_names(self.stem)
        return {names["ref"]: csv_text(full, signals, rows),
                names["opt"]: opt_text(0.0, exp.stop_time, exp.step, self.rel_tol)}


@dataclass(frozen=True)
class FmuCase:
    """One FMU alone (fmpy.simulate_fmu), driven by inputs recorded from a system run.

    source: the scenario case whose run provides the inputs (through the system's
    connections into ``component``) and the parameter values (the scenario's values
    for ``component``, plus ``start_values``). step: the communication step, s (the
    source scenario's output interval, so that every recorded row is an input row).
    """

    name: str
    stem: str
    component: str
    fmu: Path
    signals: Tuple[str, ...]
    source: str
    step: float
    start_values: Mapping[str, Any] = field(default_factory=dict)
    ref_every: int = 1
    rel_tol: float = DEFAULT_RTOL

    has_inputs = True

    def components(self) -> Dict[str, Any]:
        from .system import fmu_info

        return {self.component: fmu_info(self.fmu)}

    def run(self, overrides=None, reference: Optional[Reference] = None) -> np.ndarray:
        parameters = dict(reference.parameters or {})
        info = self.components()[self.component]
        for var, value in (overrides or {}).get(self.component, {}).items():
            parameters[var] = (info.variables[var].type, value)
        o = reference.opt
        return run_fmu(self.fmu, reference.inputs, parameters, o["StartTime"], o["StopTime"], o["StepSize"],
                       self.signals)

    def produce(self, overrides=None, source=None) -> Dict[str, str]:
        """The reference files, from ``source`` = (scenario, full structured result of its run)."""
        scenario, full = source
        info = self.components()[self.component]
        exp = scenario.experiment
        n = int(round(exp.stop_time / self.step))
        times = np.array([0.0 + k * self.step for k in range(n + 1)])  # as fmpy computes its communication points
        columns = {}
        for v in info.variables.values():
            if v.causality != "input":
                continue
            own = f"{self.component}.{v.name}"
            feed = [c.source for c in scenario.system.connections if c.target == own]
            if own in full.dtype.names:
                columns[v.name] = np.interp(times, full["time"], full[own])
            elif feed and feed[0] in full.dtype.names:
                columns[v.name] = np.interp(times, full["time"], full[feed[0]])
            else:
                columns[v.name] = np.full(times.shape, float(v.start or 0.0))
        names = file_names(self.stem)
        in_text = csv_text(_structured(times, columns))
        values = {**scenario.parameters.get(self.component, {}), **self.start_values}
        parameters = {k: (info.variables[k].type, val) for k, val in values.items()}
        opt = opt_text(0.0, exp.stop_time, self.step, self.rel_tol)
        # the reference comes from the inputs and parameters as written (and read back)
        reference = Reference(Path("."), self.stem, np.zeros(0), parse_opt(opt, names["opt"]),
                              parse_csv(in_text, names["in"]), parse_ssv(ssv_text(parameters, self.stem), names["par"]))
        result = self.run(overrides, reference)
        return {names["in"]: in_text, names["par"]: ssv_text(parameters, self.stem),
                names["ref"]: csv_text(result, self.signals, range(0, len(result), self.ref_every)),
                names["opt"]: opt}


def run_fmu(fmu, inputs: Optional[np.ndarray], parameters: Mapping[str, Tuple[str, Any]], start: float,
            stop: float, step: float, outputs: Sequence[str]) -> np.ndarray:
    """Run one co-simulation FMU with fmpy, the way another tool would check it.

    fmpy 0.3.32 (``simulateCS``) steps a co-simulation FMU from one output point to the
    next: the communication step is ``output_interval`` (``step_size`` is the Euler step
    of model exchange only) and points are ``start + k * output_interval`` (a
    multiplication). Before each doStep from t it sets every continuous input to the
    input table interpolated linearly at t; an input row at exactly t gives that row's
    value exactly (the weight of the next row is 0). With one input row per
    communication point (the time column holding those exact doubles) the inputs are
    therefore step-wise: row k's value holds over [t_k, t_k + step). Nothing else
    varies: the same files give the same result, bit for bit.
    """
    import fmpy

    start_values = {k: v for k, (_t, v) in parameters.items()}
    result = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", start_time=start, stop_time=stop,
                               step_size=step, output_interval=step, start_values=start_values,
                               input=inputs, output=list(outputs), apply_default_start_values=False,
                               validate=True)
    return result


# --------------------------------------------------------------------------------------
# the run


@dataclass
class CaseOutcome:
    name: str
    checks: List[SignalCheck] = field(default_factory=list)
    errors: List[str] = field(default_factory=list)  # reference file problems (input errors)
    failure: str = ""  # the run itself failed
    plots: List[Path] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.errors and not self.failure and all(c.passed for c in self.checks)


def select(cases: Sequence[Any], patterns) -> List[Any]:
    """The cases whose name matches any of ``patterns`` (fnmatch, or a substring); all for none."""
    if isinstance(patterns, str):
        patterns = [patterns]
    if not patterns:
        return list(cases)
    return [c for c in cases if any(fnmatch.fnmatchcase(c.name, p) or p in c.name for p in patterns)]


def _work(factory, name: str, mode: str, overrides, payload):
    """In a worker process: run one case by name (the cases are rebuilt by ``factory``)."""
    case = {c.name: c for c in factory()}[name]
    try:
        if mode == "check":
            return "ok", case.run(overrides, payload)
        if isinstance(case, ScenarioCase):
            scenario = case.scenario(overrides)
            full = case.run(overrides)
            return "ok", (case.files_from(full, scenario), full)
        return "ok", (case.produce(overrides, payload), None)
    except Exception as exc:  # a failed run (RunError, an FMI error) is a case failure, reported
        return "failed", f"{type(exc).__name__}: {exc}"


def _map(factory, jobs: List[Tuple[str, str, Any, Any]], workers: int):
    """Run jobs (name, mode, overrides, payload) in ``workers`` processes (1: here); results in order."""
    if workers <= 1 or len(jobs) <= 1:
        return [_work(factory, *job) for job in jobs]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("spawn")  # FMUs loaded in this process stay out of the workers
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
        futures = [pool.submit(_work, factory, *job) for job in jobs]
        return [f.result() for f in futures]


def check_cases(factory, names: Sequence[str], ref_root: Path, overrides=None, plot_dir: Optional[Path] = None,
                workers: int = 1) -> List[CaseOutcome]:
    """Run the named cases and compare each with its reference under ``ref_root``."""
    cases = {c.name: c for c in factory()}
    outcomes = {n: CaseOutcome(n) for n in names}
    refs: Dict[str, Reference] = {}
    for n in names:
        case = cases[n]
        try:
            refs[n] = read_reference(Path(ref_root) / n, case.stem, with_inputs=case.has_inputs)
        except ReferenceFileError as exc:
            outcomes[n].errors.extend(exc.problems)
    jobs = [(n, "check", overrides, refs[n]) for n in names if n in refs]
    for (n, *_), (status, value) in zip(jobs, _map(factory, jobs, workers)):
        out = outcomes[n]
        if status != "ok":
            out.failure = value
            continue
        ref = refs[n]
        out.checks = compare(n, value, ref.ref, rtol=ref.opt.get("RelTol", DEFAULT_RTOL))
        if plot_dir is not None:
            for c in out.checks:
                if not c.passed:
                    safe = n.replace("/", "_")
                    out.plots.append(plot_check(Path(plot_dir) / f"{safe}_{c.signal}.png", c, value, ref.ref))
    return [outcomes[n] for n in names]


@dataclass
class Change:
    case: str
    file: str
    what: str  # "new", "unchanged", "changed"
    details: List[str] = field(default_factory=list)


def update_cases(factory, names: Sequence[str], ref_root: Path, workers: int = 1) -> List[Change]:
    """Rewrite the references of the named cases; return what changed, file by file.

    All cases run first; only when every run succeeded are the files written (each
    atomically: a temporary file in the same folder, then ``os.replace``). A case of one
    FMU gets its inputs from its source scenario's run (run here even when that
    scenario's own reference is not updated). Raises RuntimeError listing failed runs.
    """
    cases = {c.name: c for c in factory()}
    scen = [n for n in names if isinstance(cases[n], ScenarioCase)]
    fmu = [n for n in names if isinstance(cases[n], FmuCase)]
    sources = sorted({cases[n].source for n in fmu} - set(scen))
    jobs = [(n, "update", None, None) for n in scen + sources]
    produced: Dict[str, Dict[str, str]] = {}
    full: Dict[str, np.ndarray] = {}
    failures = []
    for (n, *_), (status, value) in zip(jobs, _map(factory, jobs, workers)):
        if status != "ok":
            failures.append(f"{n}: {value}")
            continue
        produced[n], full[n] = value
    jobs = []
    for n in fmu:
        src = cases[n].source
        if src in full:
            jobs.append((n, "update", None, (cases[src].scenario(), full[src])))
        elif not any(f.startswith(f"{src}:") for f in failures):
            failures.append(f"{n}: its source case {src!r} does not exist")
    for (n, *_), (status, value) in zip(jobs, _map(factory, jobs, workers)):
        if status != "ok":
            failures.append(f"{n}: {value}")
            continue
        produced[n] = value[0]
    if failures:
        raise RuntimeError("no reference was written, because these runs failed:\n" +
                           "\n".join(f"  - {f}" for f in failures))
    changes = []
    for n in names:
        folder = Path(ref_root) / n
        for fname, text in produced[n].items():
            path = folder / fname
            try:
                old = path.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError):
                old = None
            if old == text:
                changes.append(Change(n, fname, "unchanged"))
                continue
            changes.append(Change(n, fname, "new" if old is None else "changed",
                                  [] if old is None else _describe(old, text, str(path))))
    for n in names:  # every run succeeded: write
        for fname, text in produced[n].items():
            path = Path(ref_root) / n / fname
            try:
                if path.read_bytes() == text.encode():
                    continue
            except OSError:
                pass
            atomic_write(path, text.encode("utf-8"))
    return changes


def _describe(old: str, new: str, where: str) -> List[str]:
    """What differs between two versions of a reference file, signal by signal."""
    if not where.endswith(".csv"):
        a, b = set(old.splitlines()), set(new.splitlines())
        return [f"- {line}" for line in sorted(a - b)] + [f"+ {line}" for line in sorted(b - a)]
    try:
        o, n = parse_csv(old, where + " (old)"), parse_csv(new, where)
    except ReferenceFileError:
        return ["the old file was unreadable; replaced"]
    out = []
    if len(o) != len(n) or not np.array_equal(o["time"], n["time"]):
        out.append(f"time grid: {len(o)} rows [{o['time'][0]:g}, {o['time'][-1]:g}] s -> "
                   f"{len(n)} rows [{n['time'][0]:g}, {n['time'][-1]:g}] s")
    for s in n.dtype.names[1:]:
        if s not in o.dtype.names:
            out.append(f"{s}: new signal")
            continue
        dev = float(np.max(np.abs(np.interp(n["time"], o["time"], o[s]) - n[s])))
        if dev > 0:
            peak = float(np.max(np.abs(n[s]))) or 1.0
            out.append(f"{s}: max |old - new| = {dev:.6g} ({dev / peak:.3g} of its peak)")
    for s in o.dtype.names[1:]:
        if s not in n.dtype.names:
            out.append(f"{s}: removed")
    return out


def stale_references(ref_root: Path, names: Iterable[str]) -> List[Path]:
    """Folders under ref_root holding a *_ref.csv that belongs to no case."""
    known = {Path(ref_root) / n for n in names}
    return sorted({p.parent for p in Path(ref_root).glob("*/*/*_ref.csv")} - known)


# --------------------------------------------------------------------------------------
# reporting


def table(outcomes: Sequence[CaseOutcome], failures_only: bool = False) -> str:
    rows = [("case", "signal", "max |dev|", "max rel", "outside band", "over tol", "result")]
    for o in outcomes:
        for e in o.errors:
            rows.append((o.name, "-", "", "", "", "", "ERROR"))
        if o.failure:
            rows.append((o.name, "-", "", "", "", "", "FAIL (run failed)"))
        for c in o.checks:
            if failures_only and c.passed:
                continue
            verdict = "pass" if c.passed else ("FAIL: " + c.problem if c.problem else
                                               "FAIL" + (" (band)" if not c.band_ok else "") +
                                               (" (tol)" if not c.tight_ok else ""))
            rows.append((o.name, c.signal, f"{c.max_abs:.3g}", f"{c.max_rel:.3g}", f"{c.outside_band:.1%}",
                         f"{c.outside_tol}", verdict))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(v.ljust(w) if i < 2 or i == 6 else v.rjust(w) for i, (v, w) in enumerate(zip(r, widths))).rstrip()
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def ls_ref_files(cases: Mapping[str, Mapping[str, bytes]], description: str = "") -> Dict[str, bytes]:
    """The files of reference cases inside an FMU, in the FMI-LS-REF layout.

    cases: case folder name -> {file name: content}. Returns archive path -> content:
    ``extra/org.fmi-standard.fmi-ls-ref/<case>/<file>`` and the layered standard
    manifest ``extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml`` (root
    ``fmiReferences``, FMI-LS-REF 1.0.0-alpha.1), with one ``Related`` element per file:
    its MIME type, role (``testcase`` for the inputs, ``result`` for the reference
    results, ``experiment/validation`` for the .opt settings, ``parameter`` for the
    SSV parameter set) and SHA-256 checksum.
    """
    roles = {"_in.csv": ("text/csv", "testcase", "inputs (step-wise, one row per communication point)"),
             "_ref.csv": ("text/csv", "result", "reference results"),
             "_ref.opt": ("text/plain", "experiment/validation",
                          "FMI cross-check settings: StartTime, StopTime, StepSize (communication step), RelTol"),
             "_par.ssv": ("application/x-ssp-parameter-set", "parameter", "parameter values of the case")}
    ET.register_namespace("fmi-ls", LS_NS)
    root = ET.Element("fmiReferences", {f"{{{LS_NS}}}fmi-ls-name": LS_REF_NAME,
                                        f"{{{LS_NS}}}fmi-ls-version": LS_REF_VERSION,
                                        f"{{{LS_NS}}}fmi-ls-description": LS_REF_DESCRIPTION})
    out: Dict[str, bytes] = {}
    for case in sorted(cases):
        for fname in sorted(cases[case]):
            content = cases[case][fname]
            out[f"{LS_REF_DIR}/{case}/{fname}"] = content
            mime, role, what = next((v for k, v in roles.items() if fname.endswith(k)),
                                    ("application/octet-stream", "other", "file"))
            ET.SubElement(root, "Related", {"type": mime, "source": f"{case}/{fname}", "role": role,
                                            "description": f"{case}: {what}{description}",
                                            "checksum": hashlib.sha256(content).hexdigest(),
                                            "checksumType": "SHA-256"})
    ET.indent(root, "  ")
    out[f"{LS_REF_DIR}/fmi-ls-manifest.xml"] = (
        '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n").encode()
    return out
