"""Connections compare units; one value checker; a scenario changed by its methods is validated again."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from orchestrator import ScenarioError, SystemFileError, VariableInfo, check_value, load_scenario, load_system

pytestmark = pytest.mark.fmu


def _with_units(src: Path, dest: Path, units) -> Path:
    """A copy of an FMU with units patched into its modelDescription (pythonfmu 0.7 cannot declare them)."""
    with zipfile.ZipFile(src) as z:
        entries = [(i, z.read(i.filename)) for i in z.infolist()]
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in entries:
            if info.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                definitions = ET.Element("UnitDefinitions")
                for unit in sorted(set(units.values())):
                    ET.SubElement(definitions, "Unit", name=unit)
                later = ("TypeDefinitions", "LogCategories", "DefaultExperiment", "VendorAnnotations", "ModelVariables")
                root.insert(next(i for i, child in enumerate(root) if child.tag in later), definitions)
                for sv in root.iter("ScalarVariable"):
                    if sv.get("name") in units:
                        sv[0].set("unit", units[sv.get("name")])
                data = ET.tostring(root, encoding="utf-8", xml_declaration=True)
            z.writestr(info, data)
    return dest


def _system(project, source_unit, gain_unit):
    fmu_dir = project.root / "fmus"
    _with_units(fmu_dir / "Source.fmu", fmu_dir / "SourceU.fmu", {"y": source_unit})
    _with_units(fmu_dir / "Gain.fmu", fmu_dir / "GainU.fmu", {"u": gain_unit, "y": gain_unit})
    return project.write("systems/units.toml", """\
        [components.source]
        fmu = "../fmus/SourceU.fmu"
        [components.gain]
        fmu = "../fmus/GainU.fmu"
        [[connections]]
        from = "source.y"
        to = "gain.u"
        """)


def test_a_connection_between_different_units_is_refused_naming_both_ends_and_units(project):
    path = _system(project, "m", "N")
    with pytest.raises(SystemFileError) as e:
        load_system(path)
    [problem] = e.value.problems
    assert "connections[0]" in problem and "'source.y'" in problem and "'gain.u'" in problem
    assert "'m'" in problem and "'N'" in problem and "units" in problem


def test_a_connection_between_equal_units_loads(project):
    system = load_system(_system(project, "m", "m"))
    assert system.info("source").variables["y"].unit == "m" == system.info("gain").variables["u"].unit


def test_a_unit_on_one_end_only_is_refused(project):
    project_path = _system(project, "m", "m")
    fmu_dir = project.root / "fmus"
    (fmu_dir / "GainU.fmu").unlink()
    import shutil
    shutil.copy(fmu_dir / "Gain.fmu", fmu_dir / "GainU.fmu")
    with pytest.raises(SystemFileError) as e:
        load_system(project_path)
    assert "no unit" in e.value.problems[0] and "'m'" in e.value.problems[0]


def _var(type_, lo=None, hi=None):
    return VariableInfo(name="p", value_reference=0, type=type_, causality="parameter", variability="fixed",
                        min=lo, max=hi)


@pytest.mark.parametrize("type_, value, ok", [
    ("Boolean", True, True), ("Boolean", 1, False), ("Boolean", 0, False),
    ("Integer", 3, True), ("Integer", True, False), ("Integer", 3.0, False),
    ("Integer", 2**31 - 1, True), ("Integer", 2**31, False), ("Integer", -2**31, True), ("Integer", -2**31 - 1, False),
    ("Real", 1, True), ("Real", 1.5, True), ("Real", float("inf"), False), ("Real", float("nan"), False),
    ("Real", True, False), ("String", "x", True), ("String", 1, False),
])
def test_check_value_is_the_rule(type_, value, ok):
    assert (check_value(_var(type_), value) is None) is ok


def test_check_value_keeps_to_min_and_max():
    assert check_value(_var("Real", 0.0, 10.0), 10.0) is None
    assert "[0, 10]" in check_value(_var("Real", 0.0, 10.0), 10.5)
    assert "2.14748e+09" in check_value(_var("Integer"), 2**31)


def _scenario(project, extra=""):
    project.chain_system()
    return project.write("s.toml", f"""\
        system = "systems/chain.toml"
        [experiment]
        stop_time = 1.0
        step = 0.1
        [parameters]
        gain.k = 2.0
        {extra}
        """)


def test_a_changed_scenario_is_what_a_file_with_those_values_gives(project):
    base = load_scenario(_scenario(project))
    changed = base.with_parameters({"gain.k": 5.0}).with_experiment(algorithm="jacobi", stop_time=2.0)
    changed = changed.with_rates({"integrator": 2}).with_signals(["gain.y"])
    as_file = load_scenario(project.write("t.toml", """\
        system = "systems/chain.toml"
        [experiment]
        stop_time = 2.0
        step = 0.1
        algorithm = "jacobi"
        [rates]
        integrator = 2
        [parameters]
        gain.k = 5.0
        [record]
        signals = ["gain.y"]
        """))
    for part in ("experiment", "rates", "parameters", "signals", "events"):
        assert getattr(changed, part) == getattr(as_file, part), part
    assert base.parameters == {"gain": {"k": 2.0}} and base.experiment.algorithm == "gauss-seidel"


def test_a_bad_change_names_the_key_prefixed_by_where_it_came_from(project):
    base = load_scenario(_scenario(project))
    with pytest.raises(ScenarioError) as e:
        base.with_set(["gain.k=1000", "nosuch.x=1", "gain.k2=1"])
    problems = "\n".join(e.value.problems)
    assert "--set gain.k=1000: parameters.gain.k: 1000.0 is out of range; must be a finite number in [-100, 100]" \
        in problems
    assert "--set nosuch.x=1: parameters.nosuch.x: unknown component 'nosuch'" in problems
    assert "--set gain.k2=1: parameters.gain.k2: component 'gain'" in problems
    with pytest.raises(ScenarioError) as e:
        base.with_experiment(stop_time=0.35, source="a test")
    assert e.value.problems == ["a test: experiment.stop_time: 0.35 is not on the step grid; "
                                "must be a multiple of step = 0.1"]


def test_with_fmu_checks_the_new_fmu_against_the_connections(project):
    base = load_scenario(_scenario(project))
    with pytest.raises(ScenarioError) as e:
        base.with_fmu("integrator", project.root / "fmus" / "Source.fmu")  # no input u
    assert any("integrator" in p and "'u'" in p for p in e.value.problems)
    same = base.with_fmu("gain", project.root / "fmus" / "Gain.fmu")
    assert same.system.component("gain").fmu == (project.root / "fmus" / "Gain.fmu").resolve()
