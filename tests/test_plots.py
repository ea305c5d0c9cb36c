"""The figures leave matplotlib's backend to the program that imports marc: no module selects
one (``matplotlib.use``) or imports pyplot, at import or when it draws."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import REPO

_PROBE = """
import sys
from pathlib import Path

import matplotlib

def refuse(*args, **kwargs):
    raise AssertionError(f"matplotlib.use{args} called")

matplotlib.use = refuse
before = matplotlib.get_backend()
import marc.studies.budget, marc.cli.main, marc.plots, marc.sweep
from marc.config import from_dict
from marc.runs.build import build_run
from marc.runs.runner import run

out = Path(sys.argv[1])
run(build_run(from_dict({"name": "probe", "duration": 0.2, "controllers": [
    {"name": "PID", "kind": "pid"},
    {"name": "I-adaptive", "kind": "marc", "algorithm": 1, "adaptive": True}]})), out / "run")
drawn = marc.plots.plot_run(out / "run")
case = {"PID": {"rmsd": 1e-3, "reversal_peak": 2e-3}}
drawn += marc.studies.budget.plot_budget({"scenario": "probe", "controllers": ["PID"],
                                  "cases": {"none": case, "all": case}}, out / "budget")
print(before, matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules,
      " ".join(sorted(p.name for p in drawn)))
"""


@pytest.mark.slow
def test_importing_and_plotting_keep_the_programs_backend(tmp_path):
    env = {**os.environ, "MPLBACKEND": "svg"}
    r = subprocess.run([sys.executable, "-c", _PROBE, str(tmp_path)], capture_output=True,
                       text=True, cwd=REPO, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    figures = ["commands", "errors", "errors_adaptive", "estimates", "pe", "trajectory"]
    assert r.stdout.split() == ["svg", "svg", "False", "budget.png", "budget.svg"] + [
        f"{f}.{x}" for f in figures for x in ("png", "svg")]
    assert (tmp_path / "run" / "errors.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
