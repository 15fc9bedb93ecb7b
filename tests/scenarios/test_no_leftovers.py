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


# chains of (name, arguments, what it was asked to write): a chain's later commands use what its
# earlier ones wrote; the chains are independent and run two at a time
CHAINS = [
    [("build", ["build", "--native", "--out", "{w}/fmus"], ["fmus/Plant.fmu", "fmus/ControllerNative.fmu"]),
     ("validate", ["validate", "--dir", "{w}/fmus"], [])],
    [("run", ["run", SCENARIO, "--out", "{w}/run"], ["run/signals.csv", "run/plot.png"]),
     ("plot", ["plot", "{w}/run", "--out", "{w}/again.png"], ["again.png"]),
     ("list", ["list"], [])],
    [("ssp", ["ssp", SCENARIO, "--out", "{w}/lift.ssp"], ["lift.ssp"]),
     ("ssp-run-ecos", ["ssp-run", "{w}/lift.ssp", "--engine", "ecos", "--out", "{w}/ecos"], ["ecos/signals.csv"]),
     ("ssp-run-ecos-cli", ["ssp-run", "{w}/lift.ssp", "--engine", "ecos-cli", "--out", "{w}/cli"], ["cli/signals.csv"]),
     ("ssp-run-fmpy", ["ssp-run", "{w}/lift.ssp", "--engine", "fmpy", "--out", "{w}/fmpy"], ["fmpy/signals.csv"])],
    [("container", ["container", SCENARIO, "--out", "{w}/lift.fmu"], ["lift.fmu"])],
    [("regress", ["regress", "scenarios/push30_linear_m130", "fmus/Controller", "--no-plots"], [])],
    [("bench", ["bench", "--stop-time", "1", "--repeat", "1"], [])],
]


def _chain(work: Path, chain):
    problems = []
    for name, args, written in chain:
        left = liftfmu(work, [str(a).format(w=work) for a in args], name)
        if left:
            problems.append(f"liftfmu {name} left {left}")
        problems += [f"liftfmu {name} did not write {rel}" for rel in written if not (work / rel).is_file()]
    return problems


def test_no_command_leaves_anything_in_its_temporary_directory(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=2) as pool:  # each command is a process of its own
        problems = [p for found in pool.map(lambda chain: _chain(tmp_path, chain), CHAINS) for p in found]
    assert not problems, "\n".join(problems)
