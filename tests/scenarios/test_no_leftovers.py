"""No command leaves anything behind but what it was asked to write.

Each command runs as a user runs it, in a process whose temporary directory (TMPDIR) is a
fresh empty folder; afterwards that folder must still be empty. The commands write their
outputs into a folder of the test's; what they were asked to write must be there.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "sweeps" / "push_base.toml"  # the push case push30_linear_m130, as a scenario file

pytestmark = [pytest.mark.fmu, pytest.mark.slow]


def liftfmu(work: Path, args, name: str):
    """Run one command with a fresh temporary directory; return what it left there (names)."""
    scratch = work / f"tmp-{name}"
    scratch.mkdir()
    env = {**os.environ, "TMPDIR": str(scratch)}
    proc = subprocess.run([sys.executable, "-m", "liftfmu", *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"liftfmu {name}: " + proc.stdout[-2000:] + proc.stderr[-2000:]
    return sorted(p.name for p in scratch.iterdir())


COMMANDS = [  # (name, arguments, what it was asked to write); in order: later ones use earlier outputs
    ("build", ["build", "--native", "--out", "{w}/fmus"], ["fmus/Plant.fmu", "fmus/ControllerNative.fmu"]),
    ("validate", ["validate", "--dir", "{w}/fmus"], []),
    ("run", ["run", SCENARIO, "--out", "{w}/run"], ["run/signals.csv", "run/plot.png"]),
    ("plot", ["plot", "{w}/run", "--out", "{w}/again.png"], ["again.png"]),
    ("list", ["list"], []),
    ("ssp", ["ssp", SCENARIO, "--out", "{w}/lift.ssp"], ["lift.ssp"]),
    ("ssp-run-ecos", ["ssp-run", "{w}/lift.ssp", "--engine", "ecos", "--out", "{w}/ecos"], ["ecos/signals.csv"]),
    ("ssp-run-ecos-cli", ["ssp-run", "{w}/lift.ssp", "--engine", "ecos-cli", "--out", "{w}/cli"], ["cli/signals.csv"]),
    ("ssp-run-fmpy", ["ssp-run", "{w}/lift.ssp", "--engine", "fmpy", "--out", "{w}/fmpy"], ["fmpy/signals.csv"]),
    ("container", ["container", SCENARIO, "--out", "{w}/lift.fmu"], ["lift.fmu"]),
    ("regress", ["regress", "scenarios/push30_linear_m130", "fmus/Controller", "--no-plots"], []),
    ("bench", ["bench", "--stop-time", "1", "--repeat", "1"], []),
]


def test_no_command_leaves_anything_in_its_temporary_directory(tmp_path):
    problems = []
    for name, args, written in COMMANDS:  # in order: later commands use what earlier ones wrote
        left = liftfmu(tmp_path, [str(a).format(w=tmp_path) for a in args], name)
        if left:
            problems.append(f"liftfmu {name} left {left}")
        problems += [f"liftfmu {name} did not write {rel}" for rel in written if not (tmp_path / rel).is_file()]
    assert not problems, "\n".join(problems)
