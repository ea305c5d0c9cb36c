"""The Python API (marc.load_scenario, marc.run): the CLI's numbers to the bit, time series
that agree with the metrics, overrides validated like --set; and the examples."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import marc
from conftest import REPO, marc_main
from marc.config import ScenarioError

TABLE3 = REPO / "scenarios" / "table3_bench.yaml"


def _without_wall(summary: dict) -> dict:
    summary = json.loads(json.dumps(summary))
    summary.pop("wall_s")
    for entry in summary["controllers"].values():
        entry.pop("wall_s", None)
    return summary


@pytest.mark.slow
def test_run_gives_the_clis_numbers_to_the_bit(tmp_path):
    out = tmp_path / "cli"
    r = marc_main("run", TABLE3, "--set", "duration=1", "--out", out)
    assert r.returncode == 0, r.stderr
    cli = json.loads((out / "summary.json").read_text())
    result = marc.run(marc.load_scenario(TABLE3, overrides={"duration": 1}))
    assert _without_wall(result.summary.to_json()) == _without_wall(cli)
    ia = result.controllers["I-adaptive"]
    assert ia.rmsd == cli["controllers"]["I-adaptive"]["rmsd"]
    assert ia.estimates == cli["controllers"]["I-adaptive"]["estimates"]


def test_series_agree_with_the_metrics():
    result = marc.run(marc.load_scenario(TABLE3, overrides={"duration": 1}), plant="ideal")
    for name, c in result.controllers.items():
        e = c.theta_d - c.theta1
        assert len(c.t) == 2500 and c.t[1] - c.t[0] == pytest.approx(4e-4, rel=1e-12)
        assert np.sqrt(np.mean(e**2)) == pytest.approx(c.rmsd, rel=1e-12), name
        assert np.max(np.abs(e)) == c.max_abs_error
    ia = result.controllers["I-adaptive"]
    assert len(ia.estimator["t"]) == 250 and ia.estimator["J"][-1] == ia.estimates["J"]
    assert result.controllers["PID"].estimator == {}


def test_out_writes_the_run_folder(tmp_path):
    result = marc.run(TABLE3.parent / "pid_ideal.yaml", out=tmp_path / "o")
    assert result.out == tmp_path / "o"
    written = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert written["controllers"]["PID"]["rmsd"] == result.controllers["PID"].rmsd


@pytest.mark.slow
def test_variants_give_one_result_each():
    sc = marc.load_scenario(REPO / "scenarios" / "friction_study.yaml",
                            overrides={"duration": 0.4})
    result = marc.run(sc)
    assert result.summary is None and result.controllers == {}
    assert list(result.variants) == [v.name for v in sc.variants]
    for v in result.variants.values():
        assert all(len(c.t) == 1000 for c in v.controllers.values())


def test_overrides_are_validated_like_set():
    with pytest.raises(ScenarioError, match=r"^plant\.coulomb: -1\.0 N m must be zero or positive"):
        marc.load_scenario(TABLE3, overrides={"plant.coulomb": -1.0})
    with pytest.raises(ScenarioError, match=r"^plant: 'rigid' is not one of bench, ideal"):
        marc.run(TABLE3, plant="rigid")


def test_a_failed_controller_has_its_error_and_its_series_up_to_it():
    from conftest import make_scenario
    sc = make_scenario(plant={"kind": "ideal", "torque_limit": 1e9},
                       controllers=[{"name": "hot", "kind": "pid", "pole": 2e4}])
    hot = marc.run(sc).controllers["hot"]
    assert hot.failure.startswith("t = ") and hot.metrics is None
    assert 0 < len(hot.t) < sc.n_ticks
    with pytest.raises(AttributeError, match="the run stopped"):
        hot.rmsd


@pytest.mark.slow
def test_the_api_example_script_runs():
    r = subprocess.run([sys.executable, str(REPO / "examples" / "python_api.py")],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == 4 and all("RMSD" in line and "5000 ticks" in line for line in lines)


@pytest.mark.slow
def test_the_examples_pass_their_expectations():
    """examples/*.yaml: two controllers of a user's own, each beating the built-in PID."""
    examples = sorted((REPO / "examples").glob("*.yaml"))
    assert {p.name for p in examples} == {"gravity_pid.yaml", "disturbance_observer.yaml"}
    r = marc_main("check", *map(str, examples))
    assert r.returncode == 0 and "MISS" not in r.stdout, r.stdout + r.stderr


def test_the_examples_import_nothing_from_marc():
    import ast
    for path in (REPO / "examples").glob("*.py"):
        if path.name == "python_api.py":                 # the API example, by design
            continue
        tree = ast.parse(path.read_text())
        modules = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        modules += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert modules and not any(m.split(".")[0] == "marc" for m in modules), (path, modules)
