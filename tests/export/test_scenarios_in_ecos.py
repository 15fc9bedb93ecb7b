"""Every shipped longitudinal scenario, exported as SSP, run in Ecos, against the orchestrator.

Ecos is an independent C++ engine (neither fmpy nor this project). Both run the same
master algorithm (Jacobi) and step (the scenario's); the orchestrator runs every
component at the base step, as SSP 1.0 knows no multirate. They must agree within the
cross-check band criterion (fmpy.util.validate_result).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from export_helpers import needs_ecos, require_ecos

pytestmark = [pytest.mark.fmu, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted(p for p in (ROOT / "scenarios").glob("*.toml"))
SIGNALS = ("plant.x", "plant.v", "operator.F_user", "controller.F_motor", "controller.v_d", "sensor.a_v")


def _orchestrator_rows(scenario):
    from orchestrator import simulate

    from liftfmu.export import comparable_scenario

    comparable = comparable_scenario(scenario)
    comparable = comparable.with_experiment(output_interval=comparable.experiment.step).with_signals(SIGNALS)
    result = simulate(comparable)
    rows = np.zeros(len(result.time), dtype=[("time", float)] + [(s, float) for s in SIGNALS])
    rows["time"] = result.time
    for s in SIGNALS:
        rows[s] = result.signals[s]
    return rows[1:]  # Ecos's rows are at the end of each step (t = h, 2h, ...)


@needs_ecos
@pytest.mark.parametrize("scenario_path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_exported_to_ssp_runs_in_ecos_and_matches_the_orchestrator(scenario_path, tmp_path):
    from orchestrator.compare import compare_results
    from orchestrator.engines.ecos import simulate_ssp_ecos

    from liftfmu.export import export_ssp
    from liftfmu.run import load

    require_ecos()
    package, _ = export_ssp(scenario_path, tmp_path / f"{scenario_path.stem}.ssp")
    ecos = simulate_ssp_ecos(package, variables=SIGNALS)
    reference = _orchestrator_rows(load(scenario_path))
    assert len(ecos) == len(reference)
    np.testing.assert_allclose(ecos["time"], reference["time"], rtol=0, atol=1e-9)
    comparison = compare_results(ecos, reference, SIGNALS, stop_time=float(reference["time"][-1]))
    assert comparison.passed, f"{scenario_path.name}: Ecos outside the orchestrator's band:\n{comparison}"


@needs_ecos
def test_the_default_scenario_runs_in_the_ecos_command_line_program(tmp_path):
    """A non-Python host process: the ecos CLI, with libpython preloaded as docs/export.md says."""
    require_ecos()
    package = tmp_path / "default.ssp"
    done = subprocess.run([sys.executable, "-m", "liftfmu", "ssp", str(ROOT / "scenarios" / "default.toml"),
                           "--out", str(package)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "ecos_cli"
    done = subprocess.run([sys.executable, "-m", "liftfmu", "ssp-run", str(package), "--engine", "ecos-cli",
                           "--out", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    from orchestrator.results import read_result

    stored = read_result(out / "signals.csv")
    cli = {"time": stored.time, **stored.signals}
    from liftfmu.run import load

    reference = _orchestrator_rows(load(ROOT / "scenarios" / "default.toml"))
    rows = np.zeros(len(cli["time"]), dtype=[("time", float)] + [(s, float) for s in ("plant.x", "plant.v")])
    rows["time"] = cli["time"]
    for s in ("plant.x", "plant.v"):
        rows[s] = cli[s]
    from orchestrator.compare import compare_results

    comparison = compare_results(rows, reference, ("plant.x", "plant.v"), stop_time=float(reference["time"][-1]))
    assert comparison.passed, str(comparison)


def test_a_malformed_ssp_and_one_missing_its_fmu_give_clear_errors(tmp_path):
    import zipfile

    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    done = subprocess.run([sys.executable, "-m", "liftfmu", "ssp-run", str(bad), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "bad.ssp" in done.stderr and "not a zip" in done.stderr and "Traceback" not in done.stderr

    package = tmp_path / "p.ssp"
    done = subprocess.run([sys.executable, "-m", "liftfmu", "ssp", str(ROOT / "scenarios" / "push30_linear_m130.toml"),
                           "--out", str(package)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    stripped = tmp_path / "missing_fmu.ssp"
    with zipfile.ZipFile(package) as zin, zipfile.ZipFile(stripped, "w") as zout:
        for item in zin.infolist():
            if item.filename != "resources/Plant.fmu":
                zout.writestr(item, zin.read(item.filename))
    done = subprocess.run([sys.executable, "-m", "liftfmu", "ssp-run", str(stripped), "--out", str(tmp_path / "o2")],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert "Plant.fmu" in done.stderr and "Traceback" not in done.stderr, done.stderr


@pytest.mark.parametrize("stem", ["default", "push30_variable_m130"])
def test_the_closed_loop_as_one_container_fmu_validates_and_matches_the_orchestrator(stem, tmp_path):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    from orchestrator.compare import compare_results

    from liftfmu.export import export_container
    from liftfmu.run import load

    scenario_path = ROOT / "scenarios" / f"{stem}.toml"
    container, _ = export_container(scenario_path, tmp_path / "FloorLift.fmu")
    assert validate_fmu(str(container)) == []
    scenario = load(scenario_path)
    exp = scenario.experiment
    result = simulate_fmu(str(container), start_time=0.0, stop_time=exp.stop_time, step_size=exp.step,
                          output_interval=exp.step, output=list(SIGNALS))
    reference = _orchestrator_rows(scenario)
    rows = result[np.isin(np.round(result["time"] / exp.step), np.round(reference["time"] / exp.step))]
    assert len(rows) == len(reference)
    comparison = compare_results(rows, reference, SIGNALS, stop_time=float(reference["time"][-1]))
    assert comparison.passed, f"{stem}: the container FMU outside the orchestrator's band:\n{comparison}"


@needs_ecos
@pytest.mark.parametrize("implementation", ["Controller", "ControllerNative"])
def test_the_controller_alone_in_ecos_reproduces_its_outputs_recorded_in_a_system_run(fmu_dir, implementation):
    """Record the controller's inputs and outputs in a closed-loop run (the orchestrator),
    then drive the controller FMU alone in Ecos with those inputs: same outputs."""
    from orchestrator import simulate

    from liftfmu.run import load

    require_ecos()
    from ecospy import EcosSimulation, EcosSimulationStructure

    scenario = load(ROOT / "scenarios" / "stop_and_go_variable.toml")
    recorded = ("controller.F_user", "controller.v", "controller.v_d", "controller.F_motor",
                "controller.F_user_filtered", "controller.admittance_damping")
    fmu = fmu_dir / f"{implementation}.fmu"
    scenario = (scenario.with_fmu("controller", fmu).with_signals(recorded)
                .with_experiment(output_interval=scenario.experiment.step))
    run = simulate(scenario)
    mode = scenario.parameters["controller"]["mode"]
    h = scenario.experiment.step

    structure = EcosSimulationStructure()
    structure.add_model("controller", fmu)
    structure.add_parameter_set("parameters", {"controller::mode": mode})
    outputs = {name: np.zeros(len(run.time) - 1) for name in recorded[2:]}
    from orchestrator.engines.ecos import scratch_folder

    with scratch_folder(), EcosSimulation(step_size=h, structure=structure) as sim:  # Ecos's unpacked FMU goes
        sim.init(parameter_set="parameters")
        for k in range(1, len(run.time)):  # row k: the inputs used during the step that ended there
            sim.set_real("controller::F_user", float(run.signals["controller.F_user"][k]))
            sim.set_real("controller::v", float(run.signals["controller.v"][k]))
            sim.step(1)
            for name in outputs:
                outputs[name][k - 1] = sim.get_real(name.replace(".", "::"))
        sim.terminate()
    for name, values in outputs.items():
        deviation = np.max(np.abs(values - run.signals[name][1:]))
        assert deviation <= 1e-12, f"{implementation} in Ecos: {name} differs from the system run by {deviation:g}"


@needs_ecos
def test_the_ssp_export_can_carry_the_native_controller(tmp_path):
    import zipfile

    from orchestrator.compare import compare_results
    from orchestrator.engines.ecos import simulate_ssp_ecos

    from liftfmu.export import export_ssp
    from liftfmu.run import load

    require_ecos()
    scenario_path = tmp_path / "native.toml"
    text = (ROOT / "scenarios" / "push30_variable_m130.toml").read_text()
    scenario_path.write_text(f'system = "{ROOT / "scenarios" / "systems" / "floor_lift.toml"}"\n' + text
                             + 'controller.implementation = "native"\n')
    package, _ = export_ssp(scenario_path, tmp_path / "native.ssp")
    with zipfile.ZipFile(package) as zf:
        names = zf.namelist()
    assert "resources/ControllerNative.fmu" in names and "resources/Controller.fmu" not in names
    ecos = simulate_ssp_ecos(package, variables=SIGNALS)
    reference = _orchestrator_rows(load(ROOT / "scenarios" / "push30_variable_m130.toml"))  # the Python controller
    comparison = compare_results(ecos, reference, SIGNALS, stop_time=float(reference["time"][-1]))
    assert comparison.passed, str(comparison)
    assert max(s.max_abs_deviation for s in comparison.signals) <= 1e-9
