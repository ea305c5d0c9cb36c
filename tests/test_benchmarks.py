"""The timing benchmarks beside the package, ``benchmarks/loop.py`` and ``study.py``, run as
scripts against the installed marc, from any folder. Their timings are not checked here (they
are measured, docs/reports/performance.md); only that they run and print their tables."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO

LOOP = REPO / "benchmarks" / "loop.py"


def _loop(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(LOOP), *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


@pytest.mark.slow
def test_the_loop_benchmark_prints_a_row_per_controller_and_substeps(tmp_path):
    r = _loop("--ticks", "20", "--repeat", "1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("cost per control tick, best of 1 runs of 20 ticks (Tu = 0.4 ms")
    assert lines[1].split() == ["controller", "substeps", "bare", "loop", "ratio", "target",
                                "ideal"]
    names = ["PID", "I", "II", "I-adaptive", "II-adaptive"]
    rows = [[n, s] for s in ("4", "1") for n in names]
    assert [line.split()[:2] for line in lines[2:12]] == rows
    assert lines[12] == "" and lines[13].startswith("end to end: marc run (loop, metrics and MCAP")
    assert lines[14].split() == ["controller", "substeps", "loop", "marc", "run", "ratio",
                                 "target", "log", "kB/s", "target"]
    assert [line.split()[:2] for line in lines[15:25]] == rows
    for line in lines[15:25]:                   # the targets: 1.3x and 1.5x, 100 kB/s
        assert ("1.3x" if line.split()[1] == "4" else "1.5x") in line
        assert line.split()[-1] == "100" or line.split()[-2:] == ["100", "MISSED"]


@pytest.mark.slow
def test_the_long_run_starts_the_script_again_in_a_fresh_process(tmp_path):
    r = _loop("--long", "0.1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("0.1 s simulated: ") and "symmetric True" in r.stdout


@pytest.mark.slow
def test_the_loop_benchmark_rejects_zero_ticks(tmp_path):
    r = _loop("--ticks", "0", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr == "marc: error: --ticks 0 and --repeat 5 must be at least 1\n"


@pytest.mark.slow
def test_python_m_marc_bench_runs_the_benchmark_from_the_repository(tmp_path):
    """`python -m marc.bench` in the repository's folder is benchmarks/loop.py with the same
    arguments and exit status; without the script beside the package it says where it is."""
    r = subprocess.run([sys.executable, "-m", "marc.bench", "--ticks", "0"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 2 and "--ticks 0" in r.stderr, r.stderr
    r = subprocess.run([sys.executable, "-m", "marc.bench", "--help"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 0 and "--throughput" in r.stdout
    script = ("import sys, marc.bench as b; from pathlib import Path; "
              "b.SCRIPT = Path('/nowhere/loop.py'); sys.exit(b.main())")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       cwd=tmp_path, timeout=300)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("marc: error: the benchmark is benchmarks/loop.py of marc's "
                               "repository") and r.stderr.count("\n") == 1


@pytest.mark.slow
def test_the_layouts_mode_compares_the_log_encodings(tmp_path):
    """`--layouts`: a line per layout, bytes a tick and kB/s; the rounded doubles are
    smaller than float32, and the log file, which holds them and more, larger still."""
    r = _loop("--layouts", "--ticks", "1000", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("bytes a tick after zstd, 1000 ticks of II-adaptive")
    sizes = {line[:62].strip(): float(line[62:].split()[0]) for line in lines[1:]}
    assert len(sizes) == 7
    assert (sizes["21 bits, 0 below 2^-50 (the log's values)"]
            < sizes["doubles to 21 significant bits"] < sizes["float32, an array per signal"])
    assert (sizes["the log file marc writes (t_ns, estimator, MCAP records)"]
            > sizes["21 bits, 0 below 2^-50 (the log's values)"])


@pytest.mark.slow
def test_the_study_benchmark_times_local_workers_and_finds_equal_tables(tmp_path):
    """benchmarks/study.py on a tiny study (2 plants of 0.1 s on the ideal plant): one row per
    worker count with plants/s and the overhead, and the tables equal across them."""
    (tmp_path / "tiny.yaml").write_text(
        f"name: tiny\nbase: {REPO / 'scenarios' / 'paper_hardware.yaml'}\n"
        "set: {duration: 0.1, plant.kind: ideal}\ncontrollers: [PID, I]\n"
        "vary: {plant.J: {uniform: [60e-4, 90e-4]}}\nsamples: 2\n")
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / "study.py"),
                        str(tmp_path / "tiny.yaml"), "--samples", "2", "--workers", "1", "2"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "tiny.yaml: 2 plants x 2 controllers"
    rows = [line.split(" | ") for line in lines[3:5]]
    assert [row[0:2] for row in rows] == [["| local", "1"], ["| local", "2"]]
    for row in rows:
        assert float(row[2]) > 0 and row[4].endswith("%")
    assert lines[5] == "tables equal across runs (wall_s aside): True"
