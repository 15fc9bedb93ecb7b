"""Shared data of the export tests: the closed-loop experiment, the engine check, the comparison.

The comparison is written against any reference result: a numpy structured array
with a 'time' column and 'component.variable' columns (e.g. an orchestrator run's
signals), passed to ``assert_agrees`` / ``orchestrator.compare.compare_results``.
"""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from liftfmu.catalog import python_fmus  # noqa: E402 (the source tree first)

# The closed-loop experiment of the export tests: a 30 N step push on a 130 kg
# patient, controller in "linear" mode, 10 s at 1 ms, Jacobi (the only algorithm
# fmpy's SSP simulator, Ecos and fmpy's container FMU have).
START_TIME, STOP_TIME, STEP_SIZE = 0.0, 10.0, 1e-3
COMPARED = ("plant.x", "plant.v", "controller.F_motor")
PARAMETERS = {
    "plant.m_patient": 130.0,
    "controller.mode": "linear",
    "operator.profile": "step",
    "operator.F_step": 30.0,
}
CONNECTIONS = [
    ("operator", "F_user", "controller", "F_user"),
    ("operator", "F_user", "plant", "F_user"),
    ("controller", "F_motor", "plant", "F_motor"),
    ("plant", "x", "operator", "x"),
    ("plant", "v", "operator", "v"),
    ("plant", "v", "controller", "v"),
    ("plant", "patient_ax", "sensor", "ax"),
    ("plant", "patient_ay", "sensor", "ay"),
    ("plant", "patient_az", "sensor", "az"),
]
FMU_OF = {e.component: e.name for e in python_fmus()}  # component -> FMU, from the one table

ECOS_MISSING = None
try:  # the engine is a test requirement (ecospy and tbb on PyPI: pyproject.toml's test extra)
    from orchestrator.engines.ecos import import_ecospy

    import_ecospy()
except ImportError as e:
    ECOS_MISSING = f"ecospy is not installed ({e}): pip install ecospy==0.7.2"
except OSError as e:
    ECOS_MISSING = f"ecospy's library does not load ({e}): pip install tbb (or apt-get install libtbb12)"

# Ecos is a test requirement: on CI (CI=true) a missing engine fails the tests instead of skipping them.
ON_CI = bool(__import__("os").environ.get("CI"))
needs_ecos = pytest.mark.skipif(ECOS_MISSING is not None and not ON_CI, reason=ECOS_MISSING or "")


def require_ecos():
    if ECOS_MISSING:
        (pytest.fail if ON_CI else pytest.skip)(ECOS_MISSING)


def assert_agrees(result, reference, signals=COMPARED, max_abs=None, stop_time=STOP_TIME):
    """The cross-check band criterion on ``signals`` (and, if given, a bound on |deviation|)."""
    from orchestrator.compare import compare_results

    comparison = compare_results(result, reference, signals, stop_time=stop_time)
    assert comparison.passed, f"outside the band:\n{comparison}"
    if max_abs is not None:
        worst = max(s.max_abs_deviation for s in comparison.signals)
        assert worst <= max_abs, f"max |deviation| {worst:.3g} > {max_abs:.3g}:\n{comparison}"
    return comparison
