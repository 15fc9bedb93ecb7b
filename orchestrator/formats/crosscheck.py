"""The FMI cross-check layout: signals as CSV text, and the ``.opt`` experiment settings.

Signals (``signals.csv`` of a run, ``_ref.csv`` and ``_in.csv`` of a reference):
comma separated, ``\\n`` line ends, a header of quoted names (``"time"`` first, a ``"``
inside a name doubled), then one row per time point. The time column is written with
``repr`` (the shortest string that reads back to the same double); a Real column with
``repr`` too, or with a format given (``".12g"`` for references); an Integer or Boolean
column as integers (Booleans 0/1).

In memory the signals are a structured numpy array, ``time`` first (:func:`structured`).

Settings (``_ref.opt``): ``StartTime, <s>``, ``StopTime, <s>``, ``StepSize, <s>``,
``RelTol, <1>``, one per line, as ``fmpy.util.read_ref_opt_file`` reads them.
"""

from __future__ import annotations

import csv
import math
from typing import Dict, List, Mapping, Optional, Sequence, Type

import numpy as np

from . import FormatError

OPT_KEYS = ("StartTime", "StopTime", "StepSize", "RelTol")
MAX_PROBLEMS = 10  # a reader stops after this many problems in the rows


def structured(time, columns: Mapping[str, np.ndarray]) -> np.ndarray:
    """Signals as one structured array: ``time`` (float64) first, then each column in its own dtype."""
    dtype = [("time", np.float64)] + [(k, np.asarray(v).dtype if np.asarray(v).dtype != object else np.float64)
                                      for k, v in columns.items()]
    out = np.zeros(len(time), dtype=dtype)
    out["time"] = time
    for k, v in columns.items():
        out[k] = v
    return out


def _is_integer_column(values: np.ndarray, kind: Optional[str]) -> bool:
    if kind is not None:
        return kind != "Real"
    return values.dtype.kind in "iub"


def csv_text(time, columns: Mapping[str, np.ndarray], kinds: Optional[Mapping[str, str]] = None,
             value_format: Optional[str] = None) -> str:
    """Signals as cross-check CSV text.

    columns: name -> values at ``time`` (in the order to write). kinds: name -> "Real" |
    "Integer" | "Boolean" (a name not listed is Real); without it a column of an integer
    or bool dtype is written as integers, any other as Real. value_format: the format
    of Real values (e.g. ``".12g"``; default ``repr``); the time column is always ``repr``.
    """
    names = list(columns)
    header = ",".join('"' + n.replace('"', '""') + '"' for n in ["time"] + names)
    cols = [list(map(repr, np.asarray(time, dtype=np.float64).tolist()))]
    for n in names:
        values = np.asarray(columns[n])
        if _is_integer_column(values, None if kinds is None else kinds.get(n, "Real")):
            cols.append(list(map(str, values.astype(np.int64).tolist())))
        elif value_format is None:
            cols.append(list(map(repr, values.astype(np.float64).tolist())))
        else:
            cols.append([format(v, value_format) for v in values.astype(np.float64).tolist()])
    lines = [header]
    lines.extend(",".join(row) for row in zip(*cols))
    return "\n".join(lines) + "\n"


def structured_csv_text(data: np.ndarray, columns: Optional[Sequence[str]] = None,
                        rows: Optional[Sequence[int]] = None, value_format: Optional[str] = None) -> str:
    """A structured array ('time' first) as cross-check CSV text: ``columns`` (default all)
    of the ``rows`` (default all) selected; kinds from the dtypes (see :func:`csv_text`)."""
    names = list(columns) if columns is not None else [n for n in data.dtype.names if n != "time"]
    sel = data if rows is None else data[np.asarray(rows, dtype=int)]
    return csv_text(sel["time"], {n: sel[n] for n in names}, value_format=value_format)


def read_csv(text: str, where: str, strict: bool = True, error: Type[FormatError] = FormatError) -> np.ndarray:
    """Cross-check CSV text -> structured array (float64 columns, 'time' first).

    Always refused (``error`` raised naming ``where`` and the line, up to ten problems
    together): no header, a first column other than "time", a column listed twice, a
    row of the wrong length, a cell that is not a number, no data row. ``strict`` (a
    reference) refuses besides a non-finite value, an empty line, fewer than two rows
    and a time that does not increase; without it (the rows of an incomplete run, to
    plot them) those are accepted.
    """
    problems: List[str] = []
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise error([f"{where}: empty; must start with a header line of quoted names, \"time\" first"])
    try:
        header = next(csv.reader([lines[0]]))
    except csv.Error as exc:
        raise error([f"{where}: line 1: not a CSV header: {exc}"]) from None
    names = [h.strip() for h in header]
    if not names or names[0] != "time":
        raise error([f"{where}: line 1: the first column is {names[0] if names else ''!r}; must be 'time'"])
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise error([f"{where}: line 1: columns listed twice: {', '.join(dup)}"])
    rows: List[List[float]] = []
    for i, line in enumerate(lines[1:], start=2):
        if not line.strip():
            if strict:
                problems.append(f"{where}: line {i}: empty line")
            continue
        cells = line.split(",")
        if len(cells) != len(names):
            problems.append(f"{where}: line {i}: {len(cells)} values; the header has {len(names)} columns")
        else:
            try:
                row = [float(c) for c in cells]
            except ValueError:
                bad = next(c for c in cells if not _is_float(c))
                problems.append(f"{where}: line {i}: {bad!r} is not a number")
            else:
                if strict and not all(math.isfinite(v) for v in row):
                    problems.append(f"{where}: line {i}: a value is not finite")
                else:
                    rows.append(row)
        if len(problems) >= MAX_PROBLEMS:
            break
    if not problems and len(rows) < (2 if strict else 1):
        problems.append(f"{where}: {len(rows)} data row(s); at least {2 if strict else 1} "
                        f"{'are' if strict else 'is'} needed")
    if not problems and strict:
        t = np.array([r[0] for r in rows])
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            problems.append(f"{where}: line {back[0] + 3}: time {float(t[back[0] + 1])!r} does not increase")
    if problems:
        raise error(problems)
    out = np.zeros(len(rows), dtype=[(n, np.float64) for n in names])
    arr = np.array(rows, dtype=np.float64).reshape(len(rows), len(names))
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
    """The ``.opt`` settings of a reference (see the module docstring)."""
    return f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\nRelTol, {rel_tol!r}\n"


def read_opt(text: str, where: str, error: Type[FormatError] = FormatError) -> Dict[str, float]:
    """``.opt`` text -> {StartTime, StopTime, StepSize, RelTol}; ``error`` listing every problem."""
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
        if key not in opts and not any(": line" in p and key in p for p in problems):
            problems.append(f"{where}: {key} missing; must have the lines {', '.join(OPT_KEYS)}")
    if not problems:
        if not opts["StartTime"] < opts["StopTime"]:
            problems.append(f"{where}: StartTime must be < StopTime")
        if not 0 < opts["StepSize"] <= opts["StopTime"] - opts["StartTime"]:
            problems.append(f"{where}: StepSize must be > 0 and <= StopTime - StartTime")
        if not 0 < opts["RelTol"] < 1:
            problems.append(f"{where}: RelTol must be in (0, 1)")
    if problems:
        raise error(problems)
    return opts
