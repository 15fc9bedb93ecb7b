"""Jacobi and Gauss-Seidel agree on every shipped scenario; a run repeated is byte-identical.

The agreement is the FMI cross-check band of fmpy.util.validate_result: a band around the
reference (Gauss-Seidel, as shipped) 20 of 1000 resampled points wide and 10 % of the
reference's range high; it returns the largest fraction of samples outside the band over
the signals, and a result passes when that fraction is 0.
"""

from __future__ import annotations

import tomllib

import pytest
from fmpy.util import validate_result

from scenario_runs import MAIN_SIGNALS, REPEATED, SHIPPED, shipped_cases, structured, with_algorithm

pytestmark = [pytest.mark.fmu, pytest.mark.slow]

STEMS = list(shipped_cases())  # the scenario files and the cases of the pushes spec


def test_the_jacobi_copy_changes_only_the_algorithm(tmp_path):
    """The changed scenario keeps the shipped system and the table profile (by absolute path)."""
    src = next(p for p in SHIPPED if p.stem == "reversal_linear")
    copy = with_algorithm(src, "jacobi")
    with open(src, "rb") as f:
        a = tomllib.load(f)
    b = copy.data
    assert b["experiment"] == {**a["experiment"], "algorithm": "jacobi"}
    assert copy.experiment.algorithm == "jacobi"
    assert copy.system.path == (src.parent / "systems" / "floor_lift.toml").resolve()
    table = copy.parameters["operator"]["table_file"]
    assert table == str((src.parent / a["parameters"]["operator"]["table_file"]).resolve())
    assert b["parameters"] == a["parameters"] and b["description"] == a["description"]


@pytest.mark.parametrize("stem", STEMS)
def test_jacobi_agrees_with_gauss_seidel_within_the_cross_check_band(shipped_runs, jacobi_runs, stem):
    gs, jac = shipped_runs[stem].result, jacobi_runs[stem].result
    assert jac.scenario.experiment.algorithm == "jacobi" and gs.scenario.experiment.algorithm == "gauss-seidel"
    stop_time = gs.scenario.experiment.stop_time
    reference = structured(gs.time, gs.signals)
    result = structured(jac.time, jac.signals)
    rejected = validate_result(result, reference, stop_time)
    if rejected != 0:
        per_signal = {n: validate_result(structured(jac.time, jac.signals, (n,)),
                                         structured(gs.time, gs.signals, (n,)), stop_time)
                      for n in MAIN_SIGNALS}
        pytest.fail(f"{stem}: Jacobi leaves the Gauss-Seidel band; rejected fraction per signal {per_signal}")


@pytest.mark.parametrize("stem", REPEATED)
def test_a_run_repeated_writes_the_same_signals_csv_byte_for_byte(shipped_runs, repeated_runs, stem):
    first = (shipped_runs.dirs[stem] / "signals.csv").read_bytes()
    again = (repeated_runs.dirs[stem] / "signals.csv").read_bytes()
    assert shipped_runs.dirs[stem] != repeated_runs.dirs[stem]
    assert len(first) > 1000
    if first != again:
        a = first.decode().splitlines()
        b = again.decode().splitlines()
        k = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
        pytest.fail(f"{stem}: signals.csv differs from line {k + 1}: {a[k:k + 1]} vs {b[k:k + 1]}")
    m1 = shipped_runs[stem].metrics.to_dict()
    m2 = repeated_runs[stem].metrics.to_dict()
    assert m1 == m2
