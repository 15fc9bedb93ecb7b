"""SSP 1.0 export of a co-simulation system, and runs of the package in other engines.

An SSP package (``.ssp``) is a zip with ``SystemStructure.ssd`` at its root: the system
(components, their connectors, the connections, a default experiment) as XML, and
here the FMUs under ``resources/`` and the parameter values in
``resources/parameters.ssv``. Any SSP tool can load it; this module writes it, checks
one, and runs it in two engines that are not the orchestrator:

- fmpy's own SSP simulator (``fmpy.ssp.simulation.simulate_ssp``), through
  :func:`simulate_ssp_fmpy`, which works around what that simulator leaves out;
- Ecos (``pip install ecospy``, a C++ engine with a Python binding and a CLI), in
  process through :func:`simulate_ssp_ecos`, or as a separate, non-Python process
  through its ``ecos`` command-line program with :func:`simulate_ssp_ecos_cli`.

Nothing here knows what the FMUs model: any FMI 2.0 co-simulation FMUs work.

Parameters in the package
-------------------------
The values are written once, from the ``parameters`` argument, in two places of
the package, because the two engines read different (both standard) places:

- ``resources/parameters.ssv``, a parameter set named ``parameters`` with
  hierarchical names (``plant.m_patient``), bound at the level of the System
  (``<ssd:System><ssd:ParameterBindings><ssd:ParameterBinding source=...>``);
- the same values per component, inline (``<ssd:Component><ssd:ParameterBindings>
  <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet name="parameters">``)
  with bare names (``m_patient``): Ecos 0.7.2 reads parameter bindings only on
  components, and applies them only when the set is named (``--parameterSet
  parameters`` on its CLI, ``init(parameter_set="parameters")`` in Python).

:func:`read_ssp_checked` reports it when the two disagree.

Master algorithm and step semantics (what is needed to compare engines)
----------------------------------------------------------------------
SSP 1.0 has no place for the master algorithm. The package records the intended one
(``jacobi`` or ``gauss-seidel``) and the communication step in an annotation of the
DefaultExperiment (type ``org.liftfmu.orchestrator.master``), for the orchestrator.
Both other engines ignore it and always run **Jacobi**: every FMU steps from t to
t + h with the inputs of time t, then all outputs are copied to the inputs.

- fmpy ``simulate_ssp`` starts every connection at 0.0 (not the FMUs' initial
  outputs), does not read the package's parameter bindings (it takes a
  ``parameter_set`` argument instead), cannot set String (nor Enumeration) values,
  sets any Boolean literal ("false" included) to true, stamps each row with the time
  at the *start* of the step while the values are those at its end, loops ``while
  time < stop_time`` with an accumulated float time (so it may take one step more),
  and requires every *input* connector declared in the SSD to be connected (an
  unconnected one makes it connect the wrong signal or fail with a NameError).
  :func:`simulate_ssp_fmpy` applies ``resources/parameters.ssv`` itself, adds
  String and correct Boolean setting (by swapping fmpy's ``set_value`` for the
  duration of the call, under a lock), runs exactly ``round((stop - start) / h)``
  steps and re-stamps the rows with the time at the end of each step.
  :func:`write_ssp` declares inputs only when they are connected, by default.
- Ecos initialises the connections from the FMUs' outputs after initialisation
  (iterating the transfers once per component), steps all FMUs (in parallel
  threads unless ``--noParallel``), then transfers; its CSV has one row after init
  (t = start) and one after each step. :func:`simulate_ssp_ecos` and
  :func:`simulate_ssp_ecos_cli` drop the init row and return the rows at the end
  of each step, as :func:`simulate_ssp_fmpy` does.

A non-Python host (Ecos's CLI) and pythonfmu FMUs
-------------------------------------------------
A pythonfmu FMU embeds CPython but does not link libpython: in a host that is not a
Python process it crashes (segmentation fault) at instantiation unless the host
process has libpython loaded already. :func:`host_environment` gives the
environment that works: ``LD_PRELOAD`` = this interpreter's shared libpython
(``sysconfig``: ``LIBDIR``/``LDLIBRARY``), and ``PYTHONHOME`` = ``sys.base_prefix``
so the embedded interpreter finds the standard library even when the host is not
next to it (pythonfmu FMUs of this project vendor everything else they need).
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import shutil
import stat
import subprocess
import sys
import sysconfig
import tempfile
import threading
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from .errors import ConfigError

# --------------------------------------------------------------------------------------
# constants

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
SSD_NAME = "SystemStructure.ssd"
SSV_NAME = "resources/parameters.ssv"
PARAMETER_SET_NAME = "parameters"
MASTER_ANNOTATION = "org.liftfmu.orchestrator.master"
MASTER_NS = "urn:liftfmu:orchestrator:master"
ALGORITHMS = ("jacobi", "gauss-seidel")
CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String")
_KINDS = {"input": "input", "output": "output", "parameter": "parameter",
          "calculatedParameter": "calculatedParameter"}


class SspError(ConfigError):
    """An SSP package is not valid (or cannot be written): ``problems`` lists every problem.

    Each problem names the file (inside the archive where it is one) and what is wrong.
    """

    kind = "SSP package"


@dataclass(frozen=True)
class SspPackage:
    """What :func:`read_ssp_checked` found in a valid package."""

    path: Path
    name: str
    components: Mapping[str, str]  # name -> source inside the archive (resources/X.fmu)
    connectors: Mapping[str, Mapping[str, Tuple[str, str]]]  # component -> var -> (kind, type)
    connections: Tuple[Tuple[str, str, str, str], ...]
    parameters: Mapping[str, object]  # "component.var" -> value (typed)
    start_time: Optional[float]
    stop_time: Optional[float]
    algorithm: Optional[str]
    step_size: Optional[float]


# --------------------------------------------------------------------------------------
# schemas


_SCHEMAS: Dict[str, object] = {}


def _schema(name: str):
    """The lxml XMLSchema of fmpy's copy of the SSP 1.0 schema ``name``."""
    if name not in _SCHEMAS:
        from lxml import etree
        import fmpy.ssp

        _SCHEMAS[name] = etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / name))
    return _SCHEMAS[name]


def _schema_problems(xml: bytes, schema_name: str, where: str) -> List[str]:
    from lxml import etree

    try:
        root = etree.fromstring(xml)
    except etree.XMLSyntaxError as e:
        return [f"{where}: not well-formed XML: {e}"]
    schema = _schema(schema_name)
    if schema.validate(root):
        return []
    return [f"{where}, line {e.line}: {e.message} (against {schema_name})" for e in schema.error_log]


# --------------------------------------------------------------------------------------
# writing


def _fmu_interface(path: Path) -> Dict[str, Tuple[str, str, str]]:
    """name -> (causality, variability, type) of an FMU's model variables."""
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=False)
    return {v.name: (v.causality, v.variability, v.type) for v in md.modelVariables}


def _format_value(value, type_: str) -> str:
    if type_ == "Real":
        return repr(float(value))
    if type_ == "Integer":
        return str(int(value))
    if type_ == "Boolean":
        return "true" if value else "false"
    return str(value)


def _check_value(name: str, value, type_: str) -> Optional[str]:
    ok = {
        "Real": isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value),
        "Integer": isinstance(value, int) and not isinstance(value, bool) and -2**31 <= value < 2**31,
        "Boolean": isinstance(value, bool),
        "String": isinstance(value, str),
    }[type_]
    if ok:
        return None
    allowed = {"Real": "a finite number", "Integer": "a 32-bit integer", "Boolean": "true or false",
               "String": "a string"}[type_]
    return f"parameters[{name!r}] = {value!r}: the variable is {type_}, so the value must be {allowed}"


def write_ssp(
    path,
    components: Mapping[str, os.PathLike],
    connections: Iterable[Tuple[str, str, str, str]],
    parameters: Optional[Mapping[str, object]] = None,
    start_time: float = 0.0,
    stop_time: float = 1.0,
    step_size: float = 1e-3,
    algorithm: str = "jacobi",
    fmu_vars: Optional[Mapping[str, Iterable[str]]] = None,
    name: str = "system",
) -> Path:
    """Write an SSP 1.0 package of a system of FMI co-simulation FMUs; return its path.

    components: component name -> FMU file; the FMU goes into the archive as
        ``resources/<file name>`` (two components may share one FMU file).
    connections: (from_component, from_variable, to_component, to_variable), from an
        output to an input of the same type.
    parameters: "component.variable" -> value (float, int, bool or str, by the
        variable's type) of parameters (or inputs' start values) set before
        initialisation; written to ``resources/parameters.ssv`` and inline per
        component (see the module docstring).
    start_time, stop_time: s, the DefaultExperiment.
    step_size: s, the communication step; with ``algorithm`` ("jacobi" or
        "gauss-seidel") it goes into an annotation of the DefaultExperiment (SSP 1.0
        has no element for them).
    fmu_vars: component -> names of further variables to declare as connectors (e.g.
        outputs or locals to record). Default: every output. Connected variables and
        those with a parameter value are always declared; inputs only when connected
        or named here (fmpy's SSP simulator requires declared inputs to be connected).

    Connector kinds and types (Real, Integer, Boolean, String) come from each FMU's
    modelDescription.xml. Every problem found (an unknown component or variable, a
    connection between wrong causalities or types, an input connected twice, a
    value of the wrong type, an SSD or SSV not valid against fmpy's SSP 1.0 schemas)
    is gathered and raised together as :class:`SspError`. The file is written to a
    temporary name beside ``path`` and renamed, so ``path`` is never half-written.
    """
    path = Path(path)
    parameters = dict(parameters or {})
    connections = [tuple(c) for c in connections]
    problems: List[str] = []

    if algorithm not in ALGORITHMS:
        problems.append(f"algorithm {algorithm!r} is not one of {', '.join(map(repr, ALGORITHMS))}")
    for label, value in (("start_time", start_time), ("stop_time", stop_time), ("step_size", step_size)):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            problems.append(f"{label} = {value!r}: must be a finite number of seconds")
    if not problems:
        if step_size <= 0:
            problems.append(f"step_size = {step_size!r}: must be > 0")
        if stop_time <= start_time:
            problems.append(f"stop_time = {stop_time!r} must be greater than start_time = {start_time!r}")
    if not components:
        problems.append("components: there must be at least one")

    interfaces: Dict[str, Dict[str, Tuple[str, str, str]]] = {}
    sources: Dict[str, str] = {}
    files_by_arcname: Dict[str, Path] = {}
    for comp, fmu in components.items():
        if not comp or "." in comp or comp.strip() != comp:
            problems.append(f"components: name {comp!r} must be non-empty, without dots or surrounding spaces")
        fmu = Path(fmu)
        if not fmu.is_file():
            problems.append(f"components[{comp!r}]: FMU file {str(fmu)!r} does not exist")
            continue
        arcname = f"resources/{fmu.name}"
        if arcname in files_by_arcname and files_by_arcname[arcname].resolve() != fmu.resolve():
            problems.append(f"components[{comp!r}]: {str(fmu)!r} and {str(files_by_arcname[arcname])!r} "
                            f"would both be {arcname} in the archive: rename one")
        files_by_arcname[arcname] = fmu
        sources[comp] = arcname
        try:
            interfaces[comp] = _fmu_interface(fmu)
        except Exception as e:  # a broken FMU is a user error: report it with the rest
            problems.append(f"components[{comp!r}]: cannot read modelDescription.xml of {str(fmu)!r}: {e}")

    declared: Dict[str, Dict[str, None]] = {c: {} for c in components}  # ordered sets

    def known(comp: str, var: str, where: str) -> bool:
        if comp not in components:
            problems.append(f"{where}: unknown component {comp!r} (the components are {', '.join(map(repr, components))})")
            return False
        if comp not in interfaces:
            return False  # its FMU is already reported
        if var not in interfaces[comp]:
            problems.append(f"{where}: {comp!r} has no variable {var!r}")
            return False
        return True

    fed: Dict[Tuple[str, str], str] = {}
    for i, conn in enumerate(connections):
        if len(conn) != 4:
            problems.append(f"connections[{i}] = {conn!r}: must be (from_component, from_var, to_component, to_var)")
            continue
        fc, fv, tc, tv = conn
        where = f"connections[{i}] {fc}.{fv} -> {tc}.{tv}"
        ok_from, ok_to = known(fc, fv, where), known(tc, tv, where)
        if ok_from and interfaces[fc][fv][0] != "output":
            problems.append(f"{where}: {fc}.{fv} is a {interfaces[fc][fv][0]}, a connection starts at an output")
        if ok_to and interfaces[tc][tv][0] != "input":
            problems.append(f"{where}: {tc}.{tv} is a {interfaces[tc][tv][0]}, a connection ends at an input")
        if ok_from and ok_to and interfaces[fc][fv][2] != interfaces[tc][tv][2]:
            problems.append(f"{where}: types differ ({interfaces[fc][fv][2]} -> {interfaces[tc][tv][2]})")
        if ok_to:
            if (tc, tv) in fed:
                problems.append(f"{where}: {tc}.{tv} is already fed by {fed[(tc, tv)]}")
            fed[(tc, tv)] = f"{fc}.{fv}"
        if ok_from:
            declared[fc][fv] = None
        if ok_to:
            declared[tc][tv] = None

    typed_parameters: Dict[str, Tuple[str, str, object]] = {}  # full name -> (comp, var, value)
    for full, value in parameters.items():
        comp, dot, var = str(full).partition(".")
        where = f"parameters[{full!r}]"
        if not dot:
            problems.append(f"{where}: the name must be 'component.variable'")
            continue
        if not known(comp, var, where):
            continue
        causality, variability, type_ = interfaces[comp][var]
        if type_ not in CONNECTOR_TYPES:
            problems.append(f"{where}: {comp}.{var} is of type {type_}, only {', '.join(CONNECTOR_TYPES)} are supported")
            continue
        if causality not in ("parameter", "input") or variability == "constant":
            problems.append(f"{where}: {comp}.{var} is a {variability} {causality}; only parameters and inputs can be set")
            continue
        problem = _check_value(full, value, type_)
        if problem:
            problems.append(problem)
            continue
        typed_parameters[full] = (comp, var, value)
        declared[comp][var] = None

    for comp, names in (fmu_vars or {}).items():
        for var in names:
            if known(comp, var, f"fmu_vars[{comp!r}]"):
                declared[comp][var] = None
    for comp in components:
        if comp in interfaces and (fmu_vars is None or comp not in fmu_vars):
            for var, (causality, _, _) in interfaces[comp].items():
                if causality == "output":
                    declared[comp][var] = None

    for comp, names in declared.items():
        for var in names:
            causality, _, type_ = interfaces[comp][var]
            if causality not in _KINDS:
                problems.append(f"fmu_vars[{comp!r}]: {var!r} is a {causality} variable; a connector must be an "
                                f"input, output, parameter or calculatedParameter")
            if type_ not in CONNECTOR_TYPES:
                problems.append(f"{comp}.{var}: type {type_} is not supported ({', '.join(CONNECTOR_TYPES)} are)")

    if problems:
        raise SspError(problems)

    ssd = _ssd_xml(name, components, sources, interfaces, declared, connections, typed_parameters,
                   start_time, stop_time, step_size, algorithm)
    ssv = _ssv_xml({full: (interfaces[c][v][2], val) for full, (c, v, val) in typed_parameters.items()})
    problems += _schema_problems(ssd, "SystemStructureDescription.xsd", f"{path.name}/{SSD_NAME}")
    problems += _schema_problems(ssv, "SystemStructureParameterValues.xsd", f"{path.name}/{SSV_NAME}")
    if problems:
        raise SspError(problems)

    from .files import atomic_file

    with atomic_file(path) as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
        _zwrite(zf, SSD_NAME, ssd)
        _zwrite(zf, SSV_NAME, ssv)
        for arcname, fmu in sorted(files_by_arcname.items()):
            _zwrite(zf, arcname, fmu.read_bytes(), compress=False)
    return path


def _zwrite(zf: zipfile.ZipFile, arcname: str, data: bytes, compress: bool = True) -> None:
    info = zipfile.ZipInfo(arcname, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)


def _ssd_xml(name, components, sources, interfaces, declared, connections, typed_parameters,
             start_time, stop_time, step_size, algorithm) -> bytes:
    from lxml import etree

    # Ecos parses with fixed prefixes (it looks for "ssd:Component", "ssc:Real", ...):
    # keep exactly these prefixes.
    ssd, ssc, ssv = (lambda tag, p=p: f"{{{NS[p]}}}{tag}" for p in ("ssd", "ssc", "ssv"))
    root = etree.Element(ssd("SystemStructureDescription"), nsmap=dict(NS), version="1.0", name=name)
    system = etree.SubElement(root, ssd("System"), name=name)
    if typed_parameters:
        bindings = etree.SubElement(system, ssd("ParameterBindings"))
        etree.SubElement(bindings, ssd("ParameterBinding"), source=SSV_NAME)
    elements = etree.SubElement(system, ssd("Elements"))
    for comp in components:
        el = etree.SubElement(elements, ssd("Component"), name=comp, type="application/x-fmu-sharedlibrary",
                              source=sources[comp], implementation="CoSimulation")
        conns = etree.SubElement(el, ssd("Connectors"))
        for var in declared[comp]:
            causality, _, type_ = interfaces[comp][var]
            c = etree.SubElement(conns, ssd("Connector"), name=var, kind=_KINDS[causality])
            etree.SubElement(c, ssc(type_))
        own = [(v, interfaces[c][v][2], val) for full, (c, v, val) in typed_parameters.items() if c == comp]
        if own:
            pbs = etree.SubElement(el, ssd("ParameterBindings"))
            pb = etree.SubElement(pbs, ssd("ParameterBinding"))
            values = etree.SubElement(pb, ssd("ParameterValues"))
            values.append(_parameter_set_element({v: (t, val) for v, t, val in own}))
    if connections:
        cs = etree.SubElement(system, ssd("Connections"))
        for fc, fv, tc, tv in connections:
            etree.SubElement(cs, ssd("Connection"), startElement=fc, startConnector=fv, endElement=tc, endConnector=tv)
    de = etree.SubElement(root, ssd("DefaultExperiment"), startTime=repr(float(start_time)),
                          stopTime=repr(float(stop_time)))
    anns = etree.SubElement(de, ssd("Annotations"))
    ann = etree.SubElement(anns, ssc("Annotation"), type=MASTER_ANNOTATION)
    etree.SubElement(ann, f"{{{MASTER_NS}}}Master", nsmap={"m": MASTER_NS}, algorithm=algorithm,
                     stepSize=repr(float(step_size)))
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def _parameter_set_element(values: Mapping[str, Tuple[str, object]]):
    from lxml import etree

    ps = etree.Element(f"{{{NS['ssv']}}}ParameterSet", nsmap={"ssv": NS["ssv"]}, version="1.0",
                       name=PARAMETER_SET_NAME)
    params = etree.SubElement(ps, f"{{{NS['ssv']}}}Parameters")
    for pname, (type_, value) in values.items():
        p = etree.SubElement(params, f"{{{NS['ssv']}}}Parameter", name=pname)
        etree.SubElement(p, f"{{{NS['ssv']}}}{type_}", value=_format_value(value, type_))
    return ps


def _ssv_xml(values: Mapping[str, Tuple[str, object]]) -> bytes:
    from lxml import etree

    return etree.tostring(_parameter_set_element(values), pretty_print=True, xml_declaration=True,
                          encoding="UTF-8")


# --------------------------------------------------------------------------------------
# reading and checking


def _parse_typed(type_: str, text: str):
    if type_ == "Real":
        return float(text)
    if type_ == "Integer":
        return int(text)
    if type_ == "Boolean":
        return text.strip() in ("true", "1")
    return text


def _read_parameter_set(ps) -> Dict[str, object]:
    out = {}
    for p in ps.findall("ssv:Parameters/ssv:Parameter", NS):
        for child in p:
            tag = child.tag.split("}")[-1]
            if tag in CONNECTOR_TYPES:
                out[p.get("name")] = _parse_typed(tag, child.get("value", ""))
    return out


def read_ssp_checked(path) -> SspPackage:
    """Open an .ssp and check it; return what it holds, or raise :class:`SspError`.

    The problems reported together, each naming the file inside the archive: the
    file is not a zip archive; ``SystemStructure.ssd`` is missing; an .ssd or .ssv is
    not well-formed or not valid against the SSP 1.0 schemas shipped with fmpy; a
    component's ``source`` FMU is not in the archive (or is not a zip); a connection
    names an element or connector that is not declared; a parameter binding's
    source file is missing; the component-level values disagree with the
    system-level parameter set.
    """
    from lxml import etree

    path = Path(path)
    label = path.name
    if not path.is_file():
        raise SspError([f"{path}: no such file"])
    if not zipfile.is_zipfile(path):
        raise SspError([f"{label}: not a zip archive (an .ssp is a zip with {SSD_NAME} at its root)"])
    problems: List[str] = []
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile as e:
        raise SspError([f"{label}: not a readable zip archive: {e}"]) from None
    with zf:
        names = set(zf.namelist())
        if SSD_NAME not in names:
            raise SspError([f"{label}: {SSD_NAME} is missing from the archive root "
                            f"(the archive holds: {', '.join(sorted(names)[:10]) or 'nothing'})"])
        ssd_bytes = zf.read(SSD_NAME)
        problems += _schema_problems(ssd_bytes, "SystemStructureDescription.xsd", f"{label}/{SSD_NAME}")
        if problems:
            raise SspError(problems)
        root = etree.fromstring(ssd_bytes)
        system = root.find("ssd:System", NS)

        system_params: Dict[str, object] = {}
        for pb in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            system_params.update(_binding_values(zf, names, pb, label, problems, prefix=""))

        components: Dict[str, str] = {}
        connectors: Dict[str, Dict[str, Tuple[str, str]]] = {}
        component_params: Dict[str, object] = {}
        for el in system.findall("ssd:Elements/ssd:Component", NS):
            comp, source = el.get("name"), el.get("source")
            components[comp] = source
            where = f"{label}/{SSD_NAME}: component {comp!r}"
            if source not in names:
                problems.append(f"{where}: its FMU {source!r} is missing from the archive")
            else:
                with zf.open(source) as f:
                    if not zipfile.is_zipfile(io.BytesIO(f.read())):
                        problems.append(f"{label}/{source}: the FMU of component {comp!r} is not a zip archive")
            connectors[comp] = {}
            for c in el.findall("ssd:Connectors/ssd:Connector", NS):
                types = [t.tag.split("}")[-1] for t in c if t.tag.startswith("{" + NS["ssc"])]
                connectors[comp][c.get("name")] = (c.get("kind"), types[0] if types else "")
            for pb in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                component_params.update(_binding_values(zf, names, pb, label, problems, prefix=comp + "."))

        connections = []
        for c in system.findall("ssd:Connections/ssd:Connection", NS):
            ends = (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
            connections.append(ends)
            for comp, var in (ends[:2], ends[2:]):
                where = f"{label}/{SSD_NAME}: connection {ends[0]}.{ends[1]} -> {ends[2]}.{ends[3]}"
                if comp not in components:
                    problems.append(f"{where}: no component named {comp!r}")
                elif var not in connectors[comp]:
                    problems.append(f"{where}: component {comp!r} declares no connector {var!r}")

        for full in sorted(set(system_params) & set(component_params)):
            if system_params[full] != component_params[full]:
                problems.append(f"{label}: parameter {full!r} is {system_params[full]!r} in the system's parameter set "
                                f"but {component_params[full]!r} in its component's binding")

        start = stop = step = algorithm = None
        de = root.find("ssd:DefaultExperiment", NS)
        if de is not None:
            start = float(de.get("startTime")) if de.get("startTime") is not None else None
            stop = float(de.get("stopTime")) if de.get("stopTime") is not None else None
            master = de.find(f"ssd:Annotations/ssc:Annotation[@type='{MASTER_ANNOTATION}']/{{{MASTER_NS}}}Master", NS)
            if master is not None:
                algorithm = master.get("algorithm")
                step = float(master.get("stepSize")) if master.get("stepSize") else None
                if algorithm not in ALGORITHMS:
                    problems.append(f"{label}/{SSD_NAME}: master algorithm {algorithm!r} is not one of "
                                    f"{', '.join(map(repr, ALGORITHMS))}")

    if problems:
        raise SspError(problems)
    parameters = dict(component_params)
    parameters.update(system_params)  # the outer level wins, as in SSP
    return SspPackage(path, root.get("name"), components, connectors, tuple(connections), parameters,
                      start, stop, algorithm, step)


def _binding_values(zf, names, pb, label, problems, prefix: str) -> Dict[str, object]:
    from lxml import etree

    inline = pb.find("ssd:ParameterValues/ssv:ParameterSet", NS)
    if inline is not None:
        values = _read_parameter_set(inline)
    else:
        source = pb.get("source")
        if source is None:
            return {}
        if source not in names:
            problems.append(f"{label}/{SSD_NAME}: parameter binding source {source!r} is missing from the archive")
            return {}
        data = zf.read(source)
        found = _schema_problems(data, "SystemStructureParameterValues.xsd", f"{label}/{source}")
        if found:
            problems += found
            return {}
        values = _read_parameter_set(etree.fromstring(data))
    bprefix = pb.get("prefix") or ""
    return {prefix + bprefix + k: v for k, v in values.items()}


# --------------------------------------------------------------------------------------
# results


def _steps(start: float, stop: float, h: float) -> int:
    n = round((stop - start) / h)
    if n < 1 or abs(n * h - (stop - start)) > 1e-9 * max(1.0, abs(stop)):
        raise ValueError(f"(stop_time - start_time) = {stop - start!r} s is not a whole number of steps of {h!r} s")
    return n


def _experiment(package: SspPackage, start_time, stop_time, step_size) -> Tuple[float, float, float, int]:
    start = start_time if start_time is not None else (package.start_time or 0.0)
    stop = stop_time if stop_time is not None else package.stop_time
    h = step_size if step_size is not None else package.step_size
    if stop is None or h is None:
        raise ValueError(f"{package.path.name}: give stop_time and step_size (the package does not define them)")
    return start, stop, h, _steps(start, stop, h)


def _structured(time: np.ndarray, columns: Mapping[str, np.ndarray]) -> np.ndarray:
    dtype = [("time", np.float64)] + [(k, np.asarray(v).dtype if np.asarray(v).dtype != object else np.float64)
                                      for k, v in columns.items()]
    out = np.zeros(len(time), dtype=dtype)
    out["time"] = time
    for k, v in columns.items():
        out[k] = v
    return out


@dataclass(frozen=True)
class SignalComparison:
    name: str
    rel_out: float  # fmpy.util.validate_result's fraction of samples outside the band (0 = pass)
    max_abs_deviation: float  # max |result - reference| on the result's samples (reference interpolated)


@dataclass(frozen=True)
class Comparison:
    signals: Tuple[SignalComparison, ...]

    @property
    def passed(self) -> bool:
        return all(s.rel_out == 0 for s in self.signals)

    def __str__(self) -> str:
        return "\n".join(f"{s.name}: {'ok' if s.rel_out == 0 else 'FAILED'} (outside band {s.rel_out:.2%}, "
                         f"max |dev| {s.max_abs_deviation:.3g})" for s in self.signals)


def compare_results(result: np.ndarray, reference: np.ndarray, signals: Sequence[str],
                    stop_time: Optional[float] = None) -> Comparison:
    """Compare ``result`` with ``reference`` (structured arrays: 'time' and signal columns).

    Per signal: fmpy's cross-check band criterion (the band of ``fmpy.util.validate_result``,
    sampled at the reference's own resolution, see below; the fraction of samples outside
    the band around the reference; 0 passes) and the largest absolute deviation. A signal
    missing from either array, or a result that stops before ``stop_time``, is an error.
    """
    from fmpy.util import validate_signal

    missing = [f"{s!r} not in {which}" for s in signals for which, arr in (("result", result), ("reference", reference))
               if s not in arr.dtype.names]
    if missing:
        raise KeyError("compare_results: " + "; ".join(missing))
    t_res = np.array(result["time"], dtype=float)
    t_ref = np.array(reference["time"], dtype=float)  # a copy: validate_signal alters it
    if stop_time is not None and t_res[-1] < stop_time - 1e-9 * max(1.0, abs(stop_time)):
        raise ValueError(f"compare_results: the result ends at {t_res[-1]!r} s, before stop_time {stop_time!r} s")
    # fmpy's band (validate_result) resamples the reference at 1000 points and widens it by
    # 20 of them (2 % of the duration) and 10 % of the range. A reference with more samples
    # than that keeps its sharp features (a motor force saturating for a few ms) only if
    # the band is sampled as finely: the same band geometry, at the reference's resolution.
    num = max(1000, len(t_ref))
    dx = max(20, round(20 * num / 1000))
    out = []
    for s in signals:
        y_res = np.asarray(result[s], dtype=float)
        y_ref = np.asarray(reference[s], dtype=float)
        _, _, _, outliers = validate_signal(t=t_res, y=y_res, t_ref=t_ref.copy(), y_ref=y_ref, num=num, dx=dx)
        rel = float(np.sum(outliers) / float(len(outliers))) if len(outliers) else 1.0
        dev = np.abs(y_res - np.interp(t_res, t_ref, y_ref))
        out.append(SignalComparison(s, rel, float(np.max(dev)) if dev.size else 0.0))
    return Comparison(tuple(out))


# --------------------------------------------------------------------------------------
# fmpy's SSP simulator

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
    start, stop, h, n = _experiment(package, start_time, stop_time, step_size)
    pset = ParameterSet(name=PARAMETER_SET_NAME)
    for full, value in package.parameters.items():
        pset.parameters.append(Parameter(name=full, value=value))
    with _fmpy_set_value_with_strings():
        # stop half a step early: fmpy loops `while time < stop_time` on an accumulated time
        raw = simulate_ssp(str(path), start_time=start, stop_time=start + (n - 0.5) * h, step_size=h,
                           parameter_set=pset)
    if len(raw) != n:
        raise RuntimeError(f"fmpy simulate_ssp took {len(raw)} steps, {n} were asked")
    names = [name for name in raw.dtype.names[1:]]
    return _structured(start + h * np.arange(1, n + 1), {name: raw[name] for name in names})


# --------------------------------------------------------------------------------------
# the host environment of a non-Python process


def libpython_path() -> Path:
    """The shared libpython of this interpreter (what a non-Python host must preload)."""
    libdir, ldlib = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    candidate = Path(libdir or "") / (ldlib or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not candidate.is_file():
        raise FileNotFoundError(
            f"this Python ({sys.executable}) has no shared libpython ({candidate} is missing or static): a "
            f"non-Python host cannot run pythonfmu FMUs with it; use a Python built with --enable-shared")
    return candidate


def host_environment(base: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
    """The environment for a non-Python host process to load pythonfmu FMUs (Linux).

    ``LD_PRELOAD`` gets this interpreter's shared libpython (prepended to any already
    there) and ``PYTHONHOME`` this interpreter's ``sys.base_prefix``. PYTHONPATH is left
    as it is (the FMUs carry their own code; anything on it is seen by the FMUs).
    """
    env = dict(os.environ if base is None else base)
    lib = str(libpython_path())
    env["LD_PRELOAD"] = lib + (" " + env["LD_PRELOAD"] if env.get("LD_PRELOAD") else "")
    env["PYTHONHOME"] = sys.base_prefix
    tbb = _tbb_library()
    if tbb is not None:  # the ecos program needs libtbb.so.12 too (see _tbb_library)
        env["LD_LIBRARY_PATH"] = str(tbb.parent) + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    return env


# --------------------------------------------------------------------------------------
# Ecos


def _tbb_library() -> Optional[Path]:
    """libtbb.so.12 as installed by the PyPI package ``tbb`` (under ``sys.prefix/lib``), if there.

    Ecos's library and program link libtbb.so.12. Debian's libtbb12 provides it system
    wide; without it, the ``tbb`` wheel from PyPI puts it in the environment's lib
    folder, which the dynamic linker does not search by itself.
    """
    for prefix in (sys.prefix, sys.base_prefix):
        lib = Path(prefix) / "lib" / "libtbb.so.12"
        if lib.is_file():
            return lib
    return None


def import_ecospy():
    """Import ecospy, loading the tbb wheel's libtbb.so.12 first when it is there."""
    import ctypes

    tbb = _tbb_library()
    if tbb is not None:
        ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
    import ecospy

    return ecospy


def ecos_cli_path() -> Path:
    """The ``ecos`` command-line program shipped in the ecospy wheel, made executable.

    ecospy 0.7.2 ships it as ``ecospy/binaries/ecos`` (and a copy under
    ``<prefix>/Scripts``, which is not on PATH) without the executable bit; it is set
    here, or, where the file cannot be changed, the program is copied to a private
    temporary folder. Needs libtbb.so.12 (Debian: ``apt-get install libtbb12``).
    """
    try:
        import_ecospy()  # checks libecosc.so loads, i.e. libtbb is there
    except OSError as e:
        raise RuntimeError(f"ecospy is installed but its library does not load ({e}); on Debian/Ubuntu "
                           f"install libtbb12 (apt-get install libtbb12)") from e
    import importlib.util

    exe = Path(importlib.util.find_spec("ecospy").origin).parent / "binaries" / "ecos"
    if not exe.is_file():
        raise FileNotFoundError(f"ecospy has no ecos program at {exe}")
    if os.access(exe, os.X_OK):
        return exe
    try:
        exe.chmod(exe.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        return exe
    except OSError:
        copy = Path(tempfile.mkdtemp(prefix="ecos-cli-")) / "ecos"
        shutil.copy2(exe, copy)
        copy.chmod(0o755)
        return copy


def _read_ecos_csv(csv_path: Path, start: float, h: float, n: int) -> np.ndarray:
    """Ecos CSV ("iterations, time, comp::var[TYPE], ...") -> rows at the end of each step."""
    with open(csv_path, newline="") as f:
        reader = csv.reader(f, skipinitialspace=True)
        header = next(reader)
        rows = [r for r in reader if r]
    names, kinds = [], []
    for col in header[2:]:
        ident, _, kind = col.strip().partition("[")
        names.append(ident.replace("::", "."))
        kinds.append(kind.rstrip("]"))
    iterations = np.array([int(r[0]) for r in rows])
    keep = iterations >= 1  # drop the row written after initialisation (iteration 0)
    rows = [r for r, k in zip(rows, keep) if k]
    if len(rows) != n:
        raise RuntimeError(f"{csv_path}: Ecos wrote {len(rows)} steps, {n} were asked")
    columns = {}
    for j, (name, kind) in enumerate(zip(names, kinds)):
        raw = [r[j + 2].strip() for r in rows]
        if kind == "REAL":
            columns[name] = np.array([float(x) for x in raw])
        elif kind == "INTEGER":
            columns[name] = np.array([int(float(x)) for x in raw], dtype=np.int32)
        elif kind == "BOOLEAN":
            columns[name] = np.array([x.lower() in ("1", "true") for x in raw])
        # strings are not kept in the numeric result
    return _structured(start + h * np.arange(1, n + 1), columns)


def simulate_ssp_ecos(path, start_time: Optional[float] = None, stop_time: Optional[float] = None,
                      step_size: Optional[float] = None, variables: Optional[Iterable[str]] = None) -> np.ndarray:
    """Run an SSP package in Ecos, in this process, through its Python binding (ecospy).

    ``variables``: "component.variable" names to record (default: every Real, Integer
    and Boolean connector of the package). They are read after each step through the
    binding (full double precision; Ecos's own CSV writer prints 6 decimals). The
    package's parameter set is applied at initialisation. Returns the rows at the end
    of each step, like :func:`simulate_ssp_fmpy`.
    """
    import_ecospy()
    from ecospy import EcosLib, EcosSimulation

    package = read_ssp_checked(path)
    start, stop, h, n = _experiment(package, start_time, stop_time, step_size)
    if variables is None:
        variables = [f"{c}.{v}" for c, conns in package.connectors.items() for v, (_, t) in conns.items()
                     if t in ("Real", "Integer", "Boolean")]
    types = {f"{c}.{v}": t for c, conns in package.connectors.items() for v, (_, t) in conns.items()}
    variables = list(variables)
    with EcosSimulation(step_size=h, ssp_path=str(path)) as sim:
        read = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool}
        getters = [(read.get(types.get(name, "Real"), sim.get_real), name.replace(".", "::", 1))
                   for name in variables]
        if package.parameters:
            ok = sim.init(start_time=start, parameter_set=PARAMETER_SET_NAME)
        else:
            ok = sim.init(start_time=start)
        if ok is False:
            raise RuntimeError(f"Ecos failed to initialise {path}: {EcosLib.get_last_error()}")
        rows = np.zeros((n, len(variables)))
        for i in range(n):
            sim.step(1)
            rows[i] = [get(ident) for get, ident in getters]
        sim.terminate()
    columns = {}
    for j, name in enumerate(variables):
        kind = types.get(name, "Real")
        columns[name] = rows[:, j].astype({"Integer": np.int32, "Boolean": np.bool_}.get(kind, np.float64))
    return _structured(start + h * np.arange(1, n + 1), columns)


def ecos_cli_command(path, start_time: float, stop_time: float, step_size: float,
                     parameter_set: Optional[str] = PARAMETER_SET_NAME, csv_config=None,
                     parallel: bool = True) -> List[str]:
    """The ``ecos simulate`` command line for an SSP package (run it with :func:`host_environment`)."""
    cmd = [str(ecos_cli_path()), "simulate", "--path", str(Path(path).resolve()),
           "--startTime", repr(float(start_time)), "--stopTime", repr(float(stop_time)),
           "--stepSize", repr(float(step_size)), "--logLevel", "warn"]
    if parameter_set:
        cmd += ["--parameterSet", parameter_set]
    if csv_config is not None:
        cmd += ["--csvConfig", str(csv_config)]
    if not parallel:
        cmd.append("--noParallel")
    return cmd


def simulate_ssp_ecos_cli(path, start_time: Optional[float] = None, stop_time: Optional[float] = None,
                          step_size: Optional[float] = None, workdir=None, timeout: float = 600.0,
                          parallel: bool = True) -> np.ndarray:
    """Run an SSP package with the ``ecos`` CLI in a separate (non-Python) process.

    The process gets :func:`host_environment` (libpython preloaded). The CLI writes
    ``<package stem>.csv`` into its working folder (``workdir``, default a temporary
    one). Ecos's CLI stops once ``time + h > stop_time``, on an accumulated time, so it
    is given stop_time + h/2 to make exactly ``round((stop - start) / h)`` steps.
    Returns the rows at the end of each step, like :func:`simulate_ssp_fmpy`.
    """
    package = read_ssp_checked(path)
    start, stop, h, n = _experiment(package, start_time, stop_time, step_size)
    if n < 10:
        # ecos 0.7.2's progress report computes `i % (numSteps / 10)`: fewer than 10 steps
        # divide by zero and the CLI dies with SIGFPE
        raise ValueError(f"the ecos CLI needs at least 10 steps; {n} asked ({stop - start!r} s at {h!r} s)")
    with contextlib.ExitStack() as stack:
        if workdir is None:
            workdir = stack.enter_context(tempfile.TemporaryDirectory(prefix="ecos-cli-"))
        workdir = Path(workdir)
        workdir.mkdir(parents=True, exist_ok=True)
        cmd = ecos_cli_command(path, start, start + (n + 0.5) * h, h,
                               parameter_set=PARAMETER_SET_NAME if package.parameters else None,
                               parallel=parallel)
        proc = subprocess.run(cmd, cwd=workdir, env=host_environment(), capture_output=True, text=True,
                              timeout=timeout)
        if proc.returncode != 0:
            raise RuntimeError(f"ecos exited with {proc.returncode} ({_signal_name(proc.returncode)}) "
                               f"running {Path(path).name}:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
        csv_path = workdir / (Path(path).stem + ".csv")
        if not csv_path.is_file():
            raise RuntimeError(f"ecos wrote no {csv_path.name} in {workdir}:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
        return _read_ecos_csv(csv_path, start, h, n)


def _signal_name(returncode: int) -> str:
    if returncode < 0:
        import signal

        with contextlib.suppress(ValueError):
            return signal.Signals(-returncode).name
    return "error" if returncode else "ok"


__all__ = [
    "SspError", "SspPackage", "write_ssp", "read_ssp_checked", "simulate_ssp_fmpy", "simulate_ssp_ecos",
    "simulate_ssp_ecos_cli", "ecos_cli_command", "ecos_cli_path", "host_environment", "libpython_path",
    "compare_results", "Comparison", "SignalComparison", "PARAMETER_SET_NAME",
]
