"""The master: algorithms, multirate, events, results, failures (built FMUs through fmpy)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import orchestrator
from orchestrator import RunError, load_scenario, simulate

pytestmark = pytest.mark.fmu

DT = 0.01
K = 2.0


def PYTHONFMU_GENERIC_LINE(message: str) -> bool:
    """pythonfmu 0.7's own line after a slave's exception (the tool's classifier, written again
    here: these tests use the orchestrator alone)."""
    return message.startswith("Fatal py exception encountered")


def test_without_a_classifier_the_last_log_line_is_reported(project):
    with pytest.raises(RunError) as info:
        simulate(failing_scenario(project))
    assert "Fatal py exception encountered" in str(info.value)



def scenario(project, body="", algorithm="gauss-seidel", stop=1.0, output_interval=None, **system_kw):
    project.chain_system(**system_kw)
    oi = f"output_interval = {output_interval}" if output_interval else ""
    path = project.write("scenario.toml", f"""\
        description = "test"
        system = "systems/chain.toml"
        [experiment]
        stop_time = {stop}
        step = {DT}
        algorithm = "{algorithm}"
        {oi}
        """ + body)
    return load_scenario(path)


def test_gauss_seidel_chain_is_exact(project):
    r = simulate(scenario(project))
    n = np.arange(101)
    assert r.status == "ok"
    assert r.time.tolist() == (n * DT).tolist()  # t = n * dt, by multiplication
    np.testing.assert_allclose(r.signals["source.y"], n * DT, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.signals["gain.y"], K * n * DT, rtol=0, atol=1e-14)
    # the integrator steps from t_n on gain.y(t_{n+1}): x_n = K dt^2 n (n + 1) / 2
    np.testing.assert_allclose(r.signals["integrator.x"], K * DT**2 * n * (n + 1) / 2, rtol=1e-12, atol=1e-15)


def test_jacobi_chain_lags_one_step(project):
    r = simulate(scenario(project, algorithm="jacobi"))
    n = np.arange(1, 101)
    np.testing.assert_allclose(r.signals["source.y"][1:], n * DT, atol=1e-15)
    np.testing.assert_allclose(r.signals["gain.y"][1:], K * (n - 1) * DT, atol=1e-14)
    # each link delays one step: x_n = K dt^2 (n - 1)(n - 2) / 2
    np.testing.assert_allclose(r.signals["integrator.x"][1:], K * DT**2 * (n - 1) * (n - 2) / 2,
                               rtol=1e-12, atol=1e-15)


def test_multirate_integrator_steps_every_fifth_base_step(project):
    r = simulate(scenario(project, integrator_multiple=5))
    assert r.scenario.rates == {"source": 1, "gain": 1, "integrator": 5}
    x = r.signals["integrator.x"]
    # steps at n = 5 j over 5 dt, reading gain.y(t_{n+1}) = K (n + 1) dt at its step start;
    # the result is published at t_{n+5} and held until the next one
    expected = np.zeros(101)
    acc = 0.0
    for j in range(20):
        acc += 5 * DT * K * (5 * j + 1) * DT
        expected[5 * (j + 1): 5 * (j + 2)] = acc
    np.testing.assert_allclose(x, expected, rtol=1e-12, atol=1e-15)
    # held between its steps
    assert x[6] == x[9] == x[5]


def test_rates_table_overrides_the_system(project):
    r = simulate(scenario(project, body="[rates]\nintegrator = 5\n"))
    assert r.scenario.rates["integrator"] == 5
    assert r.signals["integrator.x"][6] == r.signals["integrator.x"][9]


def test_set_event_on_tunable_parameter_acts_at_its_step(project):
    r = simulate(scenario(project, body="""
        [[events]]
        time = 0.5
        action = "set"
        variable = "gain.k"
        value = 5.0
        """))
    y = r.signals["gain.y"]
    assert y[50] == pytest.approx(K * 0.5, abs=1e-14)  # the row at t shows the values before the event
    assert y[51] == pytest.approx(5.0 * 0.51, abs=1e-14)
    assert y[100] == pytest.approx(5.0, abs=1e-14)


def test_set_event_on_connected_input_replaces_the_connection(project):
    r = simulate(scenario(project, body="""
        [record]
        signals = ["gain.y", "integrator.x"]
        [[events]]
        time = 0.5
        action = "set"
        variable = "integrator.u"
        value = 3.0
        """))
    x = r.signals["integrator.x"]
    n = 50
    assert x[n] == pytest.approx(K * DT**2 * n * (n + 1) / 2, rel=1e-12)
    np.testing.assert_allclose(np.diff(x[50:]), 3.0 * DT, rtol=1e-9)
    assert r.signals["gain.y"][100] == pytest.approx(K * 1.0)  # the source side runs on


def test_bias_event_adds_to_the_connection(project):
    r = simulate(scenario(project, body="""
        [[events]]
        time = 0.2
        action = "bias"
        variable = "gain.u"
        value = 1.0
        """))
    y = r.signals["gain.y"]
    n = np.arange(101)
    expected = np.where(n > 20, K * (n * DT + 1.0), K * n * DT)
    np.testing.assert_allclose(y, expected, atol=1e-13)


def test_ramp_event_interpolates_linearly_and_holds(project):
    r = simulate(scenario(project, body="""
        [[events]]
        time = 0.3
        action = "ramp"
        variable = "gain.u"
        value = 10.0
        duration = 0.1
        """))
    y = r.signals["gain.y"]
    v0 = 0.3  # the value the connection carries when the ramp starts
    for n in range(30, 41):  # the gain steps from t_n with u(n), its output shows at n + 1
        assert y[n + 1] == pytest.approx(K * (v0 + (10.0 - v0) * (n - 30) / 10), abs=1e-12)
    np.testing.assert_allclose(y[41:], K * 10.0)
    assert y[30] == pytest.approx(K * 0.3)


def test_ramp_and_bias_on_a_tunable_parameter(project):
    r = simulate(scenario(project, body="""
        [[events]]
        time = 0.2
        action = "bias"
        variable = "gain.k"
        value = 1.0
        [[events]]
        time = 0.5
        action = "ramp"
        variable = "gain.k"
        value = 0.0
        duration = 0.5
        """))
    y = r.signals["gain.y"]
    assert y[21] == pytest.approx(3.0 * 0.21)
    assert y[51] == pytest.approx(3.0 * 0.51)  # k(n=50) = v0
    assert y[76] == pytest.approx(1.5 * 0.76)  # k(n=75) = halfway
    assert y[100] == pytest.approx(3.0 * (1 - 49 / 50) * 1.0)  # k(n=99) on the ramp, t = 1


def test_parameters_integer_and_boolean_signals(project):
    r = simulate(scenario(project, body="""
        [parameters]
        gain.k = 3
        gain.enabled = true
        gain.label = "x"
        integrator.x0 = 1.5
        [record]
        signals = ["gain.y", "gain.count", "integrator.x"]
        """, output_interval=0.1))
    assert r.time.tolist() == [n * 10 * DT for n in range(11)]
    assert r.signals["gain.count"].tolist() == [10.0 * i for i in range(11)]
    assert r.signals["gain.y"][-1] == pytest.approx(3.0)
    assert r.signals["integrator.x"][0] == 1.5
    text = orchestrator.results.csv_text(r)
    assert text.splitlines()[0] == '"time","gain.y","gain.count","integrator.x"'
    assert text.splitlines()[1] == "0.0,0.0,0,1.5"


def test_default_records_every_output(project):
    r = simulate(scenario(project))
    assert list(r.signals) == ["source.y", "gain.y", "gain.count", "integrator.x"]


def test_repeated_run_writes_byte_identical_csv(project):
    sc = scenario(project, body="""
        [[events]]
        time = 0.3
        action = "ramp"
        variable = "gain.u"
        value = 0.7
        duration = 0.2
        """)
    a, b = project.root / "a", project.root / "b"
    simulate(sc, out_dir=a)
    simulate(sc, out_dir=b)
    assert (a / "signals.csv").read_bytes() == (b / "signals.csv").read_bytes()
    lines = (a / "signals.csv").read_text().splitlines()
    assert lines[0] == '"time","source.y","gain.y","gain.count","integrator.x"'
    assert len(lines) == 102
    # repr-exact values read back to the same doubles
    r = simulate(sc)
    col = np.array([float(line.split(",")[4]) for line in lines[1:]])
    assert np.array_equal(col, r.signals["integrator.x"])
    run = json.loads((a / "run.json").read_text())
    assert run["status"] == "ok" and run["error"] is None
    assert run["scenario"]["path"] == str(sc.path)
    assert set(run["fmus"]) == {"source", "gain", "integrator"}
    assert all(len(v["sha256"]) == 64 for v in run["fmus"].values())
    assert {"python", "fmpy", "numpy", "platform"} <= set(run["versions"])
    assert run["wall_time_s"] > 0 and run["real_time_factor"] > 0
    assert not (a / "signals.incomplete.csv").exists()


def test_observer_sees_every_recorded_row(project):
    seen = []

    class Obs:
        def start(self, names):
            seen.append(tuple(names))

        def sample(self, t, values):
            seen.append((t, list(values)))

        def finish(self, result):
            seen.append(result.status)

    r = simulate(scenario(project, output_interval=0.5), observers=[Obs()])
    assert seen[0] == tuple(r.signals)
    assert [s[0] for s in seen[1:-1]] == [0.0, 0.5, 1.0]
    assert seen[-1] == "ok"


def failing_scenario(project, fail_time=0.5, nan_time=None):
    project.write("systems/failing.toml", """\
        [components.source]
        fmu = "../fmus/Source.fmu"
        [components.failing]
        fmu = "../fmus/Failing.fmu"
        """)
    nan = f"failing.nan_time = {nan_time}" if nan_time is not None else ""
    path = project.write("failing.toml", f"""\
        system = "systems/failing.toml"
        [experiment]
        stop_time = 1.0
        step = {DT}
        [parameters]
        failing.fail_time = {fail_time}
        {nan}
        """)
    return load_scenario(path)


def test_failing_fmu_stops_the_run_and_keeps_what_was_recorded(project, monkeypatch):
    import fmpy.fmi2

    freed = []
    original = fmpy.fmi2.FMU2Slave.freeInstance

    def counting_free(self):
        freed.append(self.instanceName)
        return original(self)

    monkeypatch.setattr(fmpy.fmi2.FMU2Slave, "freeInstance", counting_free)
    out = project.root / "out"
    with pytest.raises(RunError) as info:
        # the fixtures are pythonfmu FMUs: the classifier tells the master which of their log lines is generic
        simulate(failing_scenario(project), out_dir=out, generic_log_message=PYTHONFMU_GENERIC_LINE)
    e = info.value
    assert e.component == "failing"
    assert e.time == pytest.approx(0.5)
    assert "failing" in str(e) and "0.5" in str(e)
    assert "about to fail at t=0.5" in str(e)  # the FMU's own error message, not pythonfmu's generic line after it
    # every instance is freed, except the one that returned fmi2Fatal: FMI 2.0 allows no
    # further call on it (and pythonfmu 0.7 would release its Python objects twice)
    assert freed == ["source"]
    assert "fatal" in str(e)
    assert any("about to fail" in r.message for r in e.result.logs_of("failing"))
    lines = (out / "signals.incomplete.csv").read_text().splitlines()
    assert lines[0] == '"time","source.y","failing.y"'
    assert len(lines) == 1 + 51  # t = 0 ... 0.5
    assert lines[-1].startswith("0.5,")
    assert not (out / "signals.csv").exists()
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "failed"
    assert run["error"]["component"] == "failing" and run["error"]["time"] == pytest.approx(0.5)
    # the process is still sound: a second run works
    r = simulate(failing_scenario(project, fail_time=2.0), out_dir=out)
    assert r.ok and (out / "signals.csv").exists() and not (out / "signals.incomplete.csv").exists()


def test_non_finite_output_stops_the_run(project):
    with pytest.raises(RunError) as info:
        simulate(failing_scenario(project, fail_time=5.0, nan_time=0.3))
    e = info.value
    assert (e.component, e.variable) == ("failing", "y")
    assert e.time == pytest.approx(0.3)
    assert len(e.result.time) == 30  # rows 0 ... 0.29


def test_events_on_unconnected_inputs_of_every_type(project):
    project.write("systems/lone.toml", """\
        [components.integrator]
        fmu = "../fmus/Integrator.fmu"
        """)
    path = project.write("lone.toml", f"""\
        system = "systems/lone.toml"
        [experiment]
        stop_time = 1.0
        step = {DT}
        [record]
        signals = ["integrator.x", "integrator.steps"]
        [[events]]
        time = 0.5
        action = "set"
        variable = "integrator.u"
        value = 2.0
        [[events]]
        time = 0.25
        action = "set"
        variable = "integrator.steps"
        value = 7
        """)
    r = simulate(load_scenario(path))
    x = r.signals["integrator.x"]
    np.testing.assert_allclose(x[:51], 0.0)
    np.testing.assert_allclose(x[50:], 2.0 * (np.arange(50, 101) - 50) * DT, atol=1e-12)
    steps = r.signals["integrator.steps"]
    assert steps[25] == 0 and steps[26] == 7 and steps[-1] == 7
