"""marc export --out: an output that cannot be written names the path given and the cause
(not the hidden staging folder), and export folders get the mode of run folders."""

from __future__ import annotations

import subprocess
import sys

import pytest

import marc
from conftest import REPO


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("e") / "pid"
    sc = marc.load_scenario(REPO / "scenarios" / "pid_ideal.yaml", overrides={"duration": 0.05})
    marc.run(sc, out=out)
    return out


def _export(*args):
    return subprocess.run([sys.executable, "-m", "marc", "export", *map(str, args)],
                          capture_output=True, text=True, cwd=REPO, timeout=300)


def test_an_unwritable_out_names_the_given_path_and_the_cause(run_dir):
    r = _export(run_dir, "--out", "/proc/marc-export-x")
    assert r.returncode == 1
    assert r.stderr.startswith("marc: error: /proc/marc-export-x: cannot write an export here (")
    assert ".partial" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_an_export_folder_has_a_run_folders_mode(run_dir, tmp_path):
    r = _export(run_dir, "--out", tmp_path / "csv")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "csv").stat().st_mode & 0o777 == run_dir.stat().st_mode & 0o777
