"""The file formats (orchestrator.formats) and the reader of result folders (orchestrator.results)."""

import json

import numpy as np
import pytest

from orchestrator.errors import ToolError
from orchestrator.formats import FormatError
from orchestrator.formats.crosscheck import csv_text, read_csv, structured, structured_csv_text
from orchestrator.formats.ssv import read_ssv, ssv_text
from orchestrator.results import INCOMPLETE_FILE, RUN_FILE, SIGNALS_FILE, ResultFileError, read_result


def test_the_cross_check_csv_reads_back_what_it_writes():
    time = np.array([0.0, 0.1, 0.2])
    y = np.array([1.0 / 3.0, -2.5e-17, 7.0])
    text = csv_text(time, {"a.y": y, 'b."q"': np.array([0, 1, 0])}, kinds={"b.\"q\"": "Boolean"})
    assert text.splitlines()[0] == '"time","a.y","b.""q"""'
    assert text.splitlines()[1] == f"0.0,{1.0 / 3.0!r},0"
    back = read_csv(text, "x.csv")
    assert back["a.y"].tolist() == y.tolist()  # repr: the same doubles
    assert back['b."q"'].tolist() == [0.0, 1.0, 0.0]


def test_a_value_format_applies_to_real_columns_only():
    data = structured(np.array([0.0, 0.5]), {"x": np.array([1.0 / 3.0, 2.0]), "n": np.array([3, 4], dtype=np.int32)})
    text = structured_csv_text(data, value_format=".12g")
    assert text == '"time","x","n"\n0.0,0.333333333333,3\n0.5,2,4\n'
    assert structured_csv_text(data, ["n"], rows=[1]) == '"time","n"\n0.5,4\n'


def test_strict_reading_refuses_what_lenient_reading_accepts():
    incomplete = '"time","y"\n0.0,nan\n'
    for problem in ("x.csv: line 2: a value is not finite",):
        with pytest.raises(FormatError) as exc:
            read_csv(incomplete, "x.csv")
        assert problem in exc.value.problems
    lenient = read_csv(incomplete, "x.csv", strict=False)
    assert len(lenient) == 1 and np.isnan(lenient["y"][0])
    with pytest.raises(FormatError) as exc:
        read_csv('"time","y"\n0.0,abc\n', "x.csv", strict=False)
    assert "x.csv: line 2: 'abc' is not a number" in exc.value.problems


def test_a_reader_stops_at_ten_problems_and_raises_the_error_asked():
    class MyError(FormatError):
        pass

    text = '"time","y"\n' + "".join(f"{i},x\n" for i in range(30))
    with pytest.raises(MyError) as exc:
        read_csv(text, "x.csv", error=MyError)
    assert len(exc.value.problems) == 10


def test_the_parameter_set_reads_back_what_it_writes():
    values = {"m": ("Real", 130.0), "n": ("Integer", 3), "on": ("Boolean", False), "mode": ("String", "linear")}
    text = ssv_text(values, "case")
    assert '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" ' \
           'version="1.0" name="case">' in text
    assert '<ssv:Boolean value="false" />' in text
    assert read_ssv(text, "p.ssv") == values
    with pytest.raises(FormatError) as exc:
        read_ssv(text.replace('value="3"', 'value="three"'), "p.ssv")
    assert exc.value.problems == ["p.ssv: parameter 'n': 'three' is not Integer"]


def test_read_result_gives_back_signals_kinds_status_and_the_run_record(tmp_path):
    (tmp_path / SIGNALS_FILE).write_text('"time","a.x","a.n"\n0.0,0.5,1\n0.1,0.25,2\n')
    found = read_result(tmp_path)
    assert found.ok and found.record is None and found.signals_file == tmp_path / SIGNALS_FILE
    assert found.time.tolist() == [0.0, 0.1] and found.signals["a.x"].tolist() == [0.5, 0.25]
    assert found.kinds == {"a.x": "Real", "a.n": "Integer"}  # without run.json: from the text
    (tmp_path / RUN_FILE).write_text(json.dumps({"status": "ok", "kinds": {"a.x": "Real", "a.n": "Boolean"}}))
    assert read_result(tmp_path).kinds == {"a.x": "Real", "a.n": "Boolean"}
    (tmp_path / SIGNALS_FILE).unlink()
    (tmp_path / INCOMPLETE_FILE).write_text('"time","a.x"\n0.0,inf\n')
    (tmp_path / RUN_FILE).write_text(json.dumps({"status": "failed"}))
    failed = read_result(tmp_path)
    assert not failed.ok and failed.record == {"status": "failed"} and np.isinf(failed.signals["a.x"][0])
    with pytest.raises(ResultFileError) as exc:
        read_result(tmp_path / "nothing")
    assert exc.value.exit_code == 2 and str(tmp_path / "nothing") in exc.value.problems[0]


def test_an_engine_failure_is_a_tool_error_of_exit_code_1():
    from orchestrator.engines import EngineError

    err = EngineError("ecos exited with 1")
    assert isinstance(err, ToolError) and isinstance(err, RuntimeError) and err.exit_code == 1
