"""Helpers of the shipped-scenario suite: run many scenarios on both cores, change scenarios (as values).

Kept out of conftest.py so that the worker processes (spawned, not forked: fmpy and
pythonfmu hold native state that a fork would share) can import ``run_one``.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Dict, Iterable, Mapping, Optional, Tuple

ROOT = Path(__file__).resolve().parents[2]
SCENARIO_DIR = ROOT / "scenarios"
SHIPPED_SYSTEM = SCENARIO_DIR / "systems" / "floor_lift.toml"
SHIPPED = sorted(SCENARIO_DIR.glob("*.toml"))
# Scenarios run twice (Gauss-Seidel) to show that a run is byte-identical when repeated: one of
# each kind (closed loop, constant push, variable law, stick-slip start, table profile, floor).
REPEATED = tuple(p.stem for p in SHIPPED)  # every shipped scenario runs twice: byte-identical CSV
MAIN_SIGNALS = ("plant.x", "plant.v", "operator.F_user", "controller.F_motor", "sensor.a_v")


class Failed:
    """A run that raised: what and where, as text (exceptions do not always pickle)."""

    def __init__(self, path: str, error: str):
        self.path, self.error = path, error

    def __repr__(self):
        return f"{self.path}: {self.error}"


def run_one(path: str, out_dir: str, algorithm: Optional[str] = None):
    """run_scenario(path, out_dir, plot=False) in a worker, with experiment.algorithm changed when
    ``algorithm`` is given (:func:`with_algorithm`); the Outcome pickles back whole.

    build=False: the parent made sure the FMUs are up to date, so two workers never
    rebuild fmus/ at the same time.
    """
    import traceback

    from liftfmu.run import run_scenario

    try:
        scenario = with_algorithm(Path(path), algorithm) if algorithm else path
        return run_scenario(scenario, out_dir=out_dir, plot=False, build=False)
    except Exception as exc:  # reported by the test that needs this run, not by the fixture
        problems = getattr(exc, "problems", None)
        text = "\n".join(problems) if problems else f"{type(exc).__name__}: {exc}"
        return Failed(path, text + "\n" + traceback.format_exc(limit=3))


def run_many(jobs: Iterable[Tuple[str, Path, Path]], algorithm: Optional[str] = None) -> Dict[str, object]:
    """{key: Outcome or Failed} for each (key, scenario path, out dir), on up to two processes
    (with experiment.algorithm = ``algorithm`` when given)."""
    from liftfmu.run import ensure_fmus

    ensure_fmus(quiet=True)
    jobs = list(jobs)
    workers = max(1, min(2, os.cpu_count() or 1, len(jobs)))
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        futures = {key: pool.submit(run_one, str(path), str(out), algorithm) for key, path, out in jobs}
        return {key: f.result() for key, f in futures.items()}


def with_algorithm(src: Path, algorithm: str):
    """Scenario ``src`` as liftfmu loads it, with experiment.algorithm changed and everything else
    kept: a changed scenario, validated again (``Scenario.with_experiment``)."""
    from liftfmu.run import load

    return load(src, build=False).with_experiment(algorithm=algorithm, source=f"algorithm {algorithm}")


def structured(time, signals: Mapping[str, object], names=MAIN_SIGNALS):
    """The structured array fmpy.util.validate_result takes: a 'time' field, then one per signal."""
    import numpy as np

    arr = np.zeros(len(time), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    arr["time"] = np.asarray(time, dtype=float)
    for n in names:
        arr[n] = np.asarray(signals[n], dtype=float)
    return arr
