"""A ``fleet study`` killed (SIGKILL) half-way: no worker outlives it, ``--resume`` finishes it.

The reference is the same study run serially in this process without interruption.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from study_cases import line_study

from fleet.study.engine import Backend
from fleet.study.experiment import load_experiment
from fleet.study.runner import run_study

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads process trees in /proc"),
]


def _children() -> dict[int, list[int]]:
    """Parent pid -> child pids of every process now alive (from /proc)."""
    tree: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z":
            tree.setdefault(int(fields[1]), []).append(int(entry.name))
    return tree


def _descendants(pid: int) -> set[int]:
    tree, found, todo = _children(), set(), [pid]
    while todo:
        for child in tree.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    """A 16-run line study of 8 h runs (about 0.1 s each) and its uninterrupted serial result."""
    tmp = tmp_path_factory.mktemp("kill")
    path = line_study(tmp, replications=4, horizon_s=8 * 3600.0)
    reference = run_study(
        load_experiment(path), Backend("serial"), tmp / "reference", cache_path=tmp / "c.sqlite"
    )
    return path, reference


@pytest.mark.parametrize("where", [["--workers", "2"], ["--dask", "local"]], ids=["procs", "dask"])
def test_killed_study_leaves_no_workers_and_resumes(
    study: tuple[Path, Any], tmp_path: Path, where: list[str]
) -> None:
    path, reference = study
    results = tmp_path / "results"
    runs_dir = results / "line-study" / "runs"
    command = [sys.executable, "-m", "fleet.cli", "study", str(path), "--no-progress"]
    command += ["--no-dashboard", "--results", str(results), "--cache", str(tmp_path / "c.sqlite")]
    proc = subprocess.Popen(
        [*command, *where], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        # until three runs are written (the study ending first is a failure, not a wait)
        while len(list(runs_dir.glob("c*.json"))) < 3:
            assert proc.poll() is None, "the study ended before it could be killed"
            time.sleep(0.005)
        workers = _descendants(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert workers, "the study ran no worker processes"
    deadline = time.monotonic() + 10.0
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [pid for pid in workers if _alive(pid)], "workers outlived the killed study"

    finished = len(list(runs_dir.glob("c*.json")))
    assert 3 <= finished < 16 and not (results / "line-study" / "runs.parquet").exists()
    res = run_study(
        load_experiment(path),
        Backend("serial"),
        results,
        resume=True,
        cache_path=tmp_path / "c.sqlite",
    )
    assert (res.resumed, res.executed) == (finished, 16 - finished)
    pd.testing.assert_frame_equal(res.runs, reference.runs)
    pd.testing.assert_frame_equal(res.summary, reference.summary)
