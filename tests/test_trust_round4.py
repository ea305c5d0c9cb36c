"""Issue 24, round 4: the newer surfaces attacked (``marc study``, ``marc export``,
``marc.read_run``, CSV references and disturbances, ``--dask``). Each attack ends in one line
``marc: error: ...`` naming the path or field, the value and what was expected (exit 2 for
bad input, 1 for an OS error), with no traceback, no warning and no earlier result lost."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conftest import REPO, marc_main, marc_process

PID_IDEAL = REPO / "scenarios" / "pid_ideal.yaml"


def _one_line(r, code: int, *words: str) -> str:
    """The one ``marc: error:`` line of a refusal with exit status ``code``: nothing else on
    stderr (no traceback, no warning)."""
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("marc: error:"), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _study(tmp_path: Path, body: str = "", name: str = "s",
           vary: str = "plant.J: {uniform: [0.002, 0.003]}") -> Path:
    """A study of 4 Sobol' points of 0.2 s of PID on the ideal plant."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {PID_IDEAL}\nset: {{duration: 0.2}}\n"
                    f"controllers: [PID]\nvary:\n  {vary}\nsamples: 4\ninert_check: false\n"
                    + body)
    return path


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory) -> Path:
    """A finished study folder (study file s.yaml beside it)."""
    base = tmp_path_factory.mktemp("study")
    r = marc_main("study", _study(base), "--out", base / "o", "--workers", "1")
    assert r.returncode == 0, r.stderr
    return base / "o"


# -- 1. a study journal that never ends -------------------------------------------------------

@pytest.mark.parametrize("kind", ["fifo", "/dev/zero"])
def test_a_study_journal_that_never_ends_is_one_line(study_dir, tmp_path, kind):
    """Already held before this round (the study reads its journal through the sweep's
    read_journal, which uses read_regular): one line, exit 1, no hang."""
    out = tmp_path / "o"
    os.mkdir(out)
    for f in study_dir.iterdir():
        if f.name != "points.jsonl":
            (out / f.name).write_bytes(f.read_bytes())
    if kind == "fifo":
        os.mkfifo(out / "points.jsonl")
    else:
        os.symlink(kind, out / "points.jsonl")
    r = marc_process("study", study_dir.parent / "s.yaml", "--out", out, "--workers", "1",
                     timeout=60)
    _one_line(r, 1, str(out / "points.jsonl"),
              "a FIFO, not a regular file" if kind == "fifo" else "symbolic link")
    assert (out / "study.csv").read_bytes() == (study_dir / "study.csv").read_bytes()


# -- 2. CSV tables of extreme values ----------------------------------------------------------

def _csv_scenario(tmp_path: Path, table: str, disturbance: bool = False) -> Path:
    (tmp_path / "t.csv").write_text(table)
    where = ("plant: {disturbances: [{kind: csv, file: t.csv}]}\n" if disturbance else
             "trajectory: {profile: csv, file: t.csv}\n")
    (tmp_path / "s.yaml").write_text(f"name: c\nduration: 0.4\n{where}"
                                     "controllers: [{name: PID}]\n")
    return tmp_path / "s.yaml"


@pytest.mark.parametrize("table, disturbance, words", [
    ("t,theta\n0,0\n0.1,1e308\n0.2,-1e308\n0.3,0\n", False,
     ["line 3, column theta: 1e+308 rad", "beyond +-62.8319 rad", "ten turns"]),
    ("t,theta_deg\n0,0\n0.1,-3601\n0.2,0\n0.3,0\n", False, ["line 3, column theta", "ten turns"]),
    ("t,theta,omega\n0,0,0\n0.1,1,1e308\n0.2,0,0\n0.3,0,0\n", False,
     ["line 3, column omega: 1e+308 rad/s", "rad/s"]),
    ("t,theta,alpha\n0,0,0\n0.1,1,-1e308\n0.2,0,0\n0.3,0,0\n", False,
     ["line 3, column alpha", "rad/s^2"]),
    ("t,theta\n0,0\n1e8,1\n2e8,0\n3e8,0\n", False,
     ["line 3, column t: 1e+08 s", "beyond +-1e+07 s"]),
    ("t,theta\n0,0\n1e-300,1\n2e-300,0\n0.3,0\n", False,
     ["between t = 0.0 s and 1e-300 s", "spline of theta cannot be built"]),
    ("t,theta\n0,0\n1e-300,1\n2e-300,0\n0.3,0\n0.4,0\n", False,
     ["between t = 0.0 s and 1e-300 s", "spline of theta overflows"]),
    ("t,theta\n0,0\n5e-324,1\n0.2,0\n0.3,0\n", False,
     ["between t = 0.0 s and 5e-324 s", "theta changes by 1 rad", "slope overflows"]),
    ("t,torque\n0,0\n0.1,1e308\n0.2,-1e308\n", True,
     ["plant.disturbances[0]", "line 3, column torque: 1e+308 N m", "beyond +-10000 N m"]),
    ("t,torque\n0,0\n1e308,1\n", True, ["line 3, column t: 1e+308 s"]),
])
def test_a_csv_table_of_extreme_values_is_refused_at_load(tmp_path, table, disturbance, words):
    """Before: accepted at load, then "the loop is unstable" with scipy's RuntimeWarnings on
    stderr, or scipy's "`dydx` must contain only finite values" naming no file."""
    r = marc_main("run", _csv_scenario(tmp_path, table, disturbance), "--out", tmp_path / "r")
    line = _one_line(r, 2, str(tmp_path / "t.csv"), *words)
    assert "expected" in line or "beyond" in line
    assert not (tmp_path / "r").exists()


def test_a_csv_table_within_the_limits_still_runs(tmp_path):
    r = marc_main("run", _csv_scenario(tmp_path, "t,theta_deg\n0,0\n0.1,3600\n0.2,0\n0.3,0\n"),
                  "--out", tmp_path / "r")
    assert "Warning" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "r" / "summary.json").exists()
