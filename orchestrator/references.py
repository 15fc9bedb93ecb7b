"""The committed reference of a regression case: its files, read and written.

A case ``<group>/<Name>`` keeps its reference in ``<root>/<group>/<Name>/``:

- ``<Name>_ref.csv``: the reference signals, in the FMI cross-check layout
  (:mod:`orchestrator.formats.crosscheck`), named as the result names them
  (``component.variable`` for a system, the modelDescription name for one FMU). The
  time column is written with ``repr`` (the exact double of the communication point),
  the values with 12 significant digits (:data:`VALUE_FORMAT`: well below any
  tolerance used here, and a third of the size of ``repr``).
- ``<Name>_ref.opt``: ``StartTime``, ``StopTime``, ``StepSize`` (the communication
  step), ``RelTol`` (also the relative tolerance of the tight comparison,
  :mod:`orchestrator.compare`).
- ``<Name>_in.csv`` (cases of one FMU driven by inputs): the input signals, same
  layout, one row per communication point.
- ``<Name>_par.ssv`` (cases of one FMU): the parameter values the case sets (SSP 1.0
  ParameterSet, :mod:`orchestrator.formats.ssv`), which the cross-check layout has no
  place for.

A missing or unreadable reference file is an error (naming the file), never a pass.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Tuple

import numpy as np

from .files import atomic_write
from .formats import FormatError
from .formats.crosscheck import read_csv, read_opt
from .formats.ssv import read_ssv

VALUE_FORMAT = ".12g"


class ReferenceFileError(FormatError):
    """A reference file is missing or unreadable (``problems`` names each file and what is wrong)."""


def file_names(stem: str) -> Dict[str, str]:
    return {"ref": f"{stem}_ref.csv", "opt": f"{stem}_ref.opt", "in": f"{stem}_in.csv", "par": f"{stem}_par.ssv"}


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


_READERS = {"ref": read_csv, "in": read_csv, "opt": read_opt, "par": read_ssv}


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
    for kind, text in texts.items():
        try:
            parsed[kind] = _READERS[kind](text, str(folder / names[kind]))
        except FormatError as exc:
            problems.extend(exc.problems)
    if problems:
        raise ReferenceFileError(problems)
    return Reference(folder, stem, parsed["ref"], parsed["opt"], parsed.get("in"), parsed.get("par"), texts)


@dataclass
class Change:
    """What an update does to one reference file: "new", "unchanged" or "changed" (and how)."""

    case: str
    file: str
    what: str
    details: List[str] = field(default_factory=list)


def changes(case: str, folder: Path, files: Mapping[str, str]) -> List[Change]:
    """What writing ``files`` (name -> text) into ``folder`` would change, file by file."""
    out = []
    for fname, text in files.items():
        path = Path(folder) / fname
        try:
            old = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            old = None
        if old == text:
            out.append(Change(case, fname, "unchanged"))
        else:
            out.append(Change(case, fname, "new" if old is None else "changed",
                              [] if old is None else describe_change(old, text, str(path))))
    return out


def write_files(folder: Path, files: Mapping[str, str]) -> None:
    """Write reference files (name -> text) into ``folder``, each atomically; identical ones are left alone."""
    for fname, text in files.items():
        path = Path(folder) / fname
        try:
            if path.read_bytes() == text.encode():
                continue
        except OSError:
            pass
        atomic_write(path, text.encode("utf-8"))


def describe_change(old: str, new: str, where: str) -> List[str]:
    """What differs between two versions of a reference file, signal by signal."""
    if not where.endswith(".csv"):
        a, b = set(old.splitlines()), set(new.splitlines())
        return [f"- {line}" for line in sorted(a - b)] + [f"+ {line}" for line in sorted(b - a)]
    try:
        o, n = read_csv(old, where + " (old)"), read_csv(new, where)
    except FormatError:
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
