"""The generic executor on a local cluster of worker processes (no FMU: a standard-library function)."""

from __future__ import annotations

import io
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.executor import Executor, Progress, SchedulerError, check_address

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import math, sys
from orchestrator.executor import Executor, Job
with Executor(workers=2, scratch_dir=sys.argv[1]) as ex:
    for r in ex.run(math.sqrt, [Job(str(x), x) for x in (4.0, -1.0, 9.0, 16.0)], progress=False):
        print(r.key, r.status, r.value, r.error, flush=True)
"""


def test_jobs_run_in_worker_processes_and_a_failing_job_is_a_result(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    scratch = tmp_path / "out" / ".dask"
    env = dict(os.environ, PYTHONPATH=str(ROOT), TMPDIR=str(tmp))
    got = subprocess.run([sys.executable, "-c", SCRIPT, str(scratch)], env=env, capture_output=True, text=True,
                         timeout=120)
    assert got.returncode == 0, got.stderr
    lines = {line.split()[0]: line for line in got.stdout.splitlines()}
    assert set(lines) == {"4.0", "-1.0", "9.0", "16.0"}
    assert lines["9.0"] == "9.0 done 3.0 None"
    assert lines["-1.0"].startswith("-1.0 failed None ValueError: math domain error")
    assert list(tmp.iterdir()) == [] and not scratch.exists()


def test_a_scheduler_address_must_be_tcp_host_port():
    check_address("tcp://127.0.0.1:8786")
    for bad in ("localhost:8786", "tcp://127.0.0.1", "http://h:1", "tcp://:80"):
        with pytest.raises(SchedulerError, match="must be tcp://HOST:PORT"):
            check_address(bad)


def test_a_local_cluster_needs_a_scratch_folder():
    with pytest.raises(ValueError, match="scratch_dir"):
        Executor(workers=1)


def test_progress_without_a_terminal_prints_plain_lines():
    stream = io.StringIO()
    bar = Progress(3, "cases", stream=stream)
    for ok in (True, False, True):
        bar.update(ok)
    bar.close()
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("cases: 1/3 (1 done, 0 failed)")
    assert lines[-1].startswith("cases: 3/3 (2 done, 1 failed)") and "left" not in lines[-1]
    assert math.isfinite(float(lines[-1].split(", ")[-1].split()[0]))
