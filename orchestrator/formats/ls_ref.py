"""The FMI-LS-REF layout (1.0.0-alpha.1): reference files of test cases inside an FMU.

The files go under ``extra/org.fmi-standard.fmi-ls-ref/<case>/``, beside the layered
standard's manifest ``extra/org.fmi-standard.fmi-ls-ref/fmi-ls-manifest.xml`` (root
``fmiReferences``), which lists every file as a ``Related`` element: its MIME type,
its role (``testcase`` for the inputs, ``result`` for the reference results,
``experiment/validation`` for the .opt settings, ``parameter`` for the SSV parameter
set) and its SHA-256 checksum.
"""

from __future__ import annotations

import hashlib
from typing import Dict, Mapping
from xml.etree import ElementTree as ET

LS_REF_NAME = "org.fmi-standard.fmi-ls-ref"
LS_REF_DIR = f"extra/{LS_REF_NAME}"
LS_REF_VERSION = "1.0.0-alpha.1"
LS_REF_DESCRIPTION = "Layered Standard providing information on related files included in an FMU."
LS_NS = "http://fmi-standard.org/fmi-ls-manifest"

# file name ending -> (MIME type, role, what it is)
ROLES = {"_in.csv": ("text/csv", "testcase", "inputs (step-wise, one row per communication point)"),
         "_ref.csv": ("text/csv", "result", "reference results"),
         "_ref.opt": ("text/plain", "experiment/validation",
                      "FMI cross-check settings: StartTime, StopTime, StepSize (communication step), RelTol"),
         "_par.ssv": ("application/x-ssp-parameter-set", "parameter", "parameter values of the case")}


def ls_ref_files(cases: Mapping[str, Mapping[str, bytes]], description: str = "") -> Dict[str, bytes]:
    """The files of reference cases inside an FMU, in the FMI-LS-REF layout.

    cases: case folder name -> {file name: content}. Returns archive path -> content:
    every file under its case folder and the manifest (see the module docstring);
    ``description`` is appended to each file's description.
    """
    ET.register_namespace("fmi-ls", LS_NS)
    root = ET.Element("fmiReferences", {f"{{{LS_NS}}}fmi-ls-name": LS_REF_NAME,
                                        f"{{{LS_NS}}}fmi-ls-version": LS_REF_VERSION,
                                        f"{{{LS_NS}}}fmi-ls-description": LS_REF_DESCRIPTION})
    out: Dict[str, bytes] = {}
    for case in sorted(cases):
        for fname in sorted(cases[case]):
            content = cases[case][fname]
            out[f"{LS_REF_DIR}/{case}/{fname}"] = content
            mime, role, what = next((v for k, v in ROLES.items() if fname.endswith(k)),
                                    ("application/octet-stream", "other", "file"))
            ET.SubElement(root, "Related", {"type": mime, "source": f"{case}/{fname}", "role": role,
                                            "description": f"{case}: {what}{description}",
                                            "checksum": hashlib.sha256(content).hexdigest(),
                                            "checksumType": "SHA-256"})
    ET.indent(root, "  ")
    out[f"{LS_REF_DIR}/fmi-ls-manifest.xml"] = (
        '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n").encode()
    return out
