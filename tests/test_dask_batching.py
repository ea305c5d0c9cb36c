"""A study on a real Dask cluster (issue 20, "Scale and speed"): a ``dask scheduler`` and a
``dask worker`` of two worker processes, started here as separate processes. Its table equals
local workers' for the same samples, its journal holds each point once, and a study killed
mid-way and resumed on the cluster runs no finished point twice. The benchmark that times it
reports the cluster's start-up apart from the study's time and extrapolates to 10^4 plants."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections import Counter

import pandas as pd
import pytest

from conftest import REPO
from marc.studies.study_file import load_study
from marc.studies.study_run import run_study

BASE = REPO / "scenarios" / "paper_hardware.yaml"


def _study(tmp_path, samples: int, duration: float, kind: str = "ideal"):
    path = tmp_path / "s.yaml"
    path.write_text(f"name: s\nbase: {BASE}\n" + textwrap.dedent(f"""\
        set: {{duration: {duration}, plant.kind: {kind}}}
        controllers: [PID, I-adaptive]
        vary:
          plant.J: {{uniform: [60e-4, 90e-4]}}
          plant.coulomb: {{uniform: [0.0, 0.05]}}
        samples: {samples}
        inert_check: false
        """))
    return path


class _Cluster:
    """``dask scheduler`` and ``dask worker --nworkers 2 --nthreads T`` on 127.0.0.1, killed
    on exit."""

    def __init__(self, folder, threads: int = 1) -> None:
        dask = os.path.join(os.path.dirname(sys.executable), "dask")
        info = folder / "scheduler.json"
        self.log = open(folder / "dask.log", "w")
        out = {"start_new_session": True, "stdout": self.log, "stderr": self.log}
        self.procs = [subprocess.Popen([dask, "scheduler", "--scheduler-file", str(info),
                                        "--host", "127.0.0.1", "--port", "0",
                                        "--no-dashboard"], **out)]
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        self.address = json.loads(info.read_text())["address"]
        self.procs.append(subprocess.Popen([dask, "worker", "--scheduler-file", str(info),
                                            "--host", "127.0.0.1", "--nworkers", "2",
                                            "--nthreads", str(threads), "--no-dashboard"],
                                           **out))

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        for p in reversed(self.procs):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        self.log.close()


def _journal_ids(folder) -> list[str]:
    """The point of each whole record (a line a SIGKILL cut off has no newline)."""
    lines = (folder / "points.jsonl").read_bytes().split(b"\n")[:-1]
    return [json.loads(line)["point"] for line in lines if line.strip()]


@pytest.mark.slow
def test_dask_workers_of_two_threads_give_local_workers_table_and_journal_each_point_once(
        tmp_path):
    """Two worker processes of two threads each (``dask worker`` runs a thread per core by
    default): four points at once, each on its own compiled bench."""
    study = load_study(_study(tmp_path, 32, 0.3, kind="bench"))
    with _Cluster(tmp_path, threads=2) as cluster:
        on_dask = run_study(study, tmp_path / "dask", dask=cluster.address, workers=2,
                            progress=False)
    local = run_study(study, tmp_path / "local", workers=1, progress=False)
    assert len(local) == 32 * 2 and (local["error"] == "").all()
    assert local["rmsd"].nunique() == 64                  # every point its own plant
    pd.testing.assert_frame_equal(on_dask.drop(columns=["wall_s"]),
                                  local.drop(columns=["wall_s"]))
    ids = _journal_ids(tmp_path / "dask")
    assert sorted(ids) == sorted(p.id for p in study.sweep.points())   # each once


@pytest.mark.slow
def test_a_study_killed_on_a_dask_cluster_resumes_without_running_a_finished_point_again(
        tmp_path):
    path = _study(tmp_path, 32, 0.6, kind="bench")
    study = load_study(path)
    cut = tmp_path / "cut"
    journal = cut / "points.jsonl"
    with _Cluster(tmp_path) as cluster:
        with open(tmp_path / "out", "w") as out:
            proc = subprocess.Popen([sys.executable, "-m", "marc", "study", str(path), "--out",
                                     str(cut), "--dask", cluster.address], cwd=REPO,
                                    start_new_session=True, stdout=out, stderr=out)
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.exists() and len(journal.read_bytes().splitlines()) >= 4:
                break
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)               # the study, not the cluster
        proc.wait()
        before = _journal_ids(cut)
        assert 4 <= len(before) < 32, "the study was not cut mid-way"
        assert len(set(before)) == len(before)
        assert not (cut / "study.csv").exists()
        resumed = run_study(study, cut, dask=cluster.address, workers=2, progress=False,
                            note=lambda text: None)
    after = _journal_ids(cut)
    assert after[:len(before)] == before                  # kept, and none of them run again
    assert Counter(after) == Counter(p.id for p in study.sweep.points())
    whole = run_study(study, tmp_path / "whole", workers=1, progress=False)
    pd.testing.assert_frame_equal(resumed.drop(columns=["wall_s"]),
                                  whole.drop(columns=["wall_s"]))


@pytest.mark.slow
def test_the_study_benchmark_times_a_dask_cluster_apart_from_its_start_up(tmp_path):
    path = _study(tmp_path, 2, 0.1)
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / "study.py"), str(path),
                        "--samples", "4", "--workers", "1", "--dask", "2"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    rows = [line.split(" | ") for line in lines[3:5]]
    assert [row[0:2] for row in rows] == [["| local", "1"], ["| dask", "2"]]
    assert rows[0][-1] == "- |" and float(rows[1][-1].split()[0]) > 0     # start-up, apart
    assert lines[5] == "tables equal across runs (wall_s aside): True"
    extrapolated = lines[lines.index(next(x for x in lines if x.startswith("extrapolated"))):]
    assert extrapolated[0].startswith("extrapolated to 1e+04 plants (not measured")
    assert [x.split(":")[0].strip() for x in extrapolated[1:]] == [
        "local, 1 worker", "dask, 2 workers", "dask, N workers"]


@pytest.mark.slow
def test_marcs_own_local_cluster_runs_its_workers_without_the_statistical_profiler():
    from marc.sweep.executors import DaskPool
    pool = DaskPool("local", 2, 30.0)
    try:
        profiling = pool.client.run(lambda dask_worker: "profile" in
                                    dask_worker.periodic_callbacks)
    finally:
        pool.close(abort=False)
    assert len(profiling) == 2 and not any(profiling.values())


@pytest.mark.slow
def test_the_dask_loop_benchmark_pairs_each_mode_with_a_local_loop(tmp_path):
    path = _study(tmp_path, 2, 0.1, kind="bench")
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / "dask_loop.py"), str(path),
                        "--rounds", "2"], capture_output=True, text=True, cwd=tmp_path,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "s.yaml, its first plant: Dask loop / local loop, 2 rounds"
    rows = [line.split(" | ") for line in lines[3:]]
    assert [row[0] for row in rows] == ["| profiler on", "| profiler off", "| callbacks off"]
    assert all(0.2 < float(row[1]) < 5 for row in rows)
