"""The SSP 1.0 parameter set (``ssv:ParameterSet``): a named list of typed parameter values.

Written as a standalone ``.ssv`` file (a reference's ``_par.ssv``, an SSP package's
``resources/parameters.ssv``) or inline in an SSD (``ssd:ParameterValues``). Values
are the typed literals of :mod:`orchestrator.values` (Real, Integer, Boolean, String)::

    <ssv:ParameterSet xmlns:ssv="..." version="1.0" name="parameters">
      <ssv:Parameters>
        <ssv:Parameter name="plant.m_patient">
          <ssv:Real value="130.0" />
        ...

The writer builds the tree with the standard library's ElementTree; the reader works on
an element of either ElementTree or lxml (an SSD is read with lxml).
"""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Tuple, Type
from xml.etree import ElementTree as ET

from ..values import format_value, parse_value
from . import FormatError

SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
TYPES = ("Real", "Integer", "Boolean", "String")
_NS = {"ssv": SSV_NS}


def parameter_set_element(parameters: Mapping[str, Tuple[str, Any]], name: str) -> ET.Element:
    """The ``ssv:ParameterSet`` element of {parameter name: (type, value)}, not indented."""
    ET.register_namespace("ssv", SSV_NS)
    ps = ET.Element(f"{{{SSV_NS}}}ParameterSet", {"version": "1.0", "name": name})
    params = ET.SubElement(ps, f"{{{SSV_NS}}}Parameters")
    for pname, (type_, value) in parameters.items():
        p = ET.SubElement(params, f"{{{SSV_NS}}}Parameter", {"name": pname})
        ET.SubElement(p, f"{{{SSV_NS}}}{type_}", {"value": format_value(value, type_)})
    return ps


def ssv_text(parameters: Mapping[str, Tuple[str, Any]], name: str) -> str:
    """A standalone ``.ssv`` file of {parameter name: (type, value)} (indented, UTF-8 declaration)."""
    ps = parameter_set_element(parameters, name)
    ET.indent(ps, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(ps, encoding="unicode") + "\n"


def parameter_values(ps, where: str, skip_unsupported: bool = False) -> Tuple[Dict[str, Tuple[str, Any]], List[str]]:
    """{name: (type, value)} of an ``ssv:ParameterSet`` element, and the problems found.

    A value of a type other than Real, Integer, Boolean, String is a problem, or, with
    ``skip_unsupported``, left out; a literal that does not read is a problem.
    """
    out: Dict[str, Tuple[str, Any]] = {}
    problems: List[str] = []
    for p in ps.findall("ssv:Parameters/ssv:Parameter", _NS):
        for child in p:
            if not isinstance(child.tag, str):
                continue  # a comment (lxml)
            type_ = child.tag.split("}")[-1]
            raw = child.get("value", "")
            if type_ not in TYPES:
                if not skip_unsupported:
                    problems.append(f"{where}: parameter {p.get('name')!r}: {type_} {raw!r} is not supported")
                continue
            try:
                out[p.get("name")] = (type_, parse_value(raw, type_))
            except ValueError:
                problems.append(f"{where}: parameter {p.get('name')!r}: {raw!r} is not {type_}")
    return out, problems


def read_ssv(text, where: str, error: Type[FormatError] = FormatError) -> Dict[str, Tuple[str, Any]]:
    """A standalone ``.ssv`` file (text or bytes) -> {name: (type, value)}; ``error`` listing every problem."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise error([f"{where}: not valid XML: {exc}"]) from None
    if root.tag != f"{{{SSV_NS}}}ParameterSet":
        raise error([f"{where}: the root element is {root.tag!r}; must be an SSP 1.0 ssv:ParameterSet"])
    values, problems = parameter_values(root, where)
    if problems:
        raise error(problems)
    return values
