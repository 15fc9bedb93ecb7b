"""Shared fixtures: the FMUs are built once per test session, into a temporary folder."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A folder holding Plant.fmu, Operator.fmu, Controller.fmu, ComfortSensor.fmu and
    ControllerNative.fmu (the C controller), freshly built."""
    from liftfmu.catalog import FMUS
    from liftfmu.provision import build

    out = tmp_path_factory.mktemp("fmus")
    built = [build(name, out) for name in FMUS]  # as `liftfmu build --native` does: references inside
    problems = {b.name: b.problems for b in built if b.problems}
    assert not problems, f"fmpy validation problems: {problems}"
    return out


def pytest_sessionfinish(session, exitstatus):
    session.config._liftfmu_exit_status = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave without the interpreter's finalization once FMUs were loaded (see
    liftfmu.cli.exit_without_finalization): the report is printed, the status is pytest's."""
    driver = sys.modules.get("tests.integration.fmi_driver")
    if driver is not None:  # the FMUs the integration tests extracted and could not free
        driver.remove_extracted()
    status = getattr(config, "_liftfmu_exit_status", None)
    if status is not None:
        from liftfmu.slaves.pythonfmu_compat import exit_without_finalization

        exit_without_finalization(status)
