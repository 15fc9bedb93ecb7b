"""The layers of the README's "Layout", as import-linter contracts (pyproject.toml): they hold,
and they would catch an import that goes up or out of its layer."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
        "sys.exit(lint_imports_command())"]


def _lint(tree: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.run(LINT + ["--config", str(tree / "pyproject.toml"), "--no-cache"], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=300)


def _copy(tmp_path: Path) -> Path:
    tree = tmp_path / "tree"
    for name in ("liftfmu", "orchestrator"):
        shutil.copytree(ROOT / name, tree / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tree / "pyproject.toml")
    return tree


def test_every_contract_is_kept():
    proc = _lint(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout, proc.stdout
    for contract in ("liftfmu layers", "the models import only the standard library",
                     "the orchestrator imports nothing from liftfmu", "no import cycle"):
        assert contract in proc.stdout, proc.stdout


@pytest.mark.parametrize("module,line,contract", [
    # a model reaching up to the command line, and out to numpy
    ("liftfmu/models/plant.py", "from ..cli import main", "liftfmu layers"),
    ("liftfmu/models/comfort.py", "import numpy", "the models import only the standard library"),
    # the generic orchestrator reaching into the project, inside a function
    ("orchestrator/master.py", "def _peek():\n    from liftfmu import run\n", "the orchestrator imports nothing"),
    # the build reaching up into the application, inside a function
    ("liftfmu/build.py", "def _peek():\n    from .regress import cases\n", "liftfmu layers"),
])
def test_an_import_against_the_layers_breaks_a_contract(tmp_path, module, line, contract):
    tree = _copy(tmp_path)
    path = tree / module
    path.write_text(path.read_text() + "\n" + line + "\n")
    proc = _lint(tree)
    assert proc.returncode != 0, proc.stdout
    broken = [ln for ln in proc.stdout.splitlines() if ln.rstrip().endswith("BROKEN")]
    assert any(contract in ln for ln in broken), proc.stdout


def test_a_cycle_between_two_modules_breaks_the_acyclic_contract(tmp_path):
    tree = _copy(tmp_path)
    path = tree / "orchestrator" / "values.py"
    path.write_text(path.read_text() + "\n\ndef _peek():\n    from .scenario import load_scenario\n")
    proc = _lint(tree)
    assert proc.returncode != 0, proc.stdout
    assert any("no import cycle" in ln and ln.rstrip().endswith("BROKEN") for ln in proc.stdout.splitlines()), \
        proc.stdout
