"""The native controller in the closed loop: every shipped scenario (the regression cases),
stepped in the same system with controller.implementation = "python" and "native"."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.platforms import needs_linux64

pytestmark = [pytest.mark.fmu, pytest.mark.slow, needs_linux64]

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
CONTROLLER_OUTPUTS = ("controller.v_d", "controller.F_motor", "controller.fault", "controller.F_user_filtered",
                      "controller.admittance_damping", "controller.fault_code")


def _with_implementation(scenario, fmu_dir, name):
    fmu = fmu_dir / ("ControllerNative.fmu" if name == "native" else "Controller.fmu")
    return scenario.with_fmus({c.name: fmu if c.name == "controller" else fmu_dir / c.fmu.name
                               for c in scenario.system.components}, source=f"the {name} controller")


@pytest.mark.parametrize("scenario_path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_native_controller_matches_the_python_controller_in_the_loop(fmu_dir, scenario_path):
    from orchestrator import simulate

    from liftfmu.run import load

    scenario = load(scenario_path)
    python = simulate(_with_implementation(scenario, fmu_dir, "python"))
    native = simulate(_with_implementation(scenario, fmu_dir, "native"))
    assert python.fmus["controller"]["sha256"] != native.fmus["controller"]["sha256"]
    for name in CONTROLLER_OUTPUTS + ("plant.x", "plant.v", "sensor.a_v"):
        deviation = np.max(np.abs(python.signals[name] - native.signals[name]))
        assert deviation <= 1e-9, f"{scenario_path.stem}: {name} differs by {deviation:g}"


def test_a_scenario_chooses_the_native_controller(tmp_path):
    scenario = tmp_path / "native.toml"
    # the push case push30_variable_m130: the base of the pushes' spec with the variable law
    text = (ROOT / "scenarios" / "sweeps" / "push_base.toml").read_text().replace('controller.mode = "linear"',
                                                                                 'controller.mode = "variable"')
    text = text.replace('system = "../systems/floor_lift.toml"\n', "")
    scenario.write_text(f'system = "{ROOT / "scenarios" / "systems" / "floor_lift.toml"}"\n' + text
                        + 'controller.implementation = "native"\n')
    done = subprocess.run([sys.executable, "-m", "liftfmu", "run", str(scenario), "--out", str(tmp_path / "out"),
                           "--no-plot"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    import json

    run = json.loads((tmp_path / "out" / "run.json").read_text())
    assert run["fmus"]["controller"]["path"].endswith("ControllerNative.fmu")

    scenario.write_text(scenario.read_text().replace('"native"', '"matlab"'))
    done = subprocess.run([sys.executable, "-m", "liftfmu", "run", str(scenario), "--out", str(tmp_path / "bad")],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "controller.implementation" in done.stderr and "'native'" in done.stderr


def test_native_controller_matches_on_the_controller_fmu_regression_case(fmu_dir):
    """The FMU-alone regression case (tests/references/fmus/Controller): its recorded inputs
    and parameters, run through fmpy with each implementation."""
    from orchestrator.references import read_reference
    from orchestrator.regress import run_fmu

    folder = ROOT / "tests" / "references" / "fmus" / "Controller"
    ref = read_reference(folder, "Controller", with_inputs=True)
    outputs = ("v_d", "F_motor", "F_user_filtered", "admittance_damping", "fault_code")
    o = ref.opt
    runs = [run_fmu(fmu_dir / name, ref.inputs, ref.parameters, o["StartTime"], o["StopTime"], o["StepSize"], outputs)
            for name in ("Controller.fmu", "ControllerNative.fmu")]
    assert len(runs[0]) == len(runs[1]) > 100
    for name in outputs:
        deviation = np.max(np.abs(runs[0][name].astype(float) - runs[1][name].astype(float)))
        assert deviation <= 1e-9, f"{name} differs by {deviation:g}"
    assert np.max(np.abs(runs[0]["F_motor"])) > 1.0  # the case exercises the controller
