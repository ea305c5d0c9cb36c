"""A study of a user's own controllers (issue 20, item 4): the shipped
``studies/own_controller.yaml`` (a ``kind: python`` class) and a ``kind: external`` program,
each over a few plants of the Table 3 prior; a study row equals ``marc.run`` of its plant."""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd
import pytest
import yaml

import marc
from conftest import REPO
from marc.cli.main import main
from marc.config import load

OWN = REPO / "studies" / "own_controller.yaml"


def _shortened(tmp_path, data: dict, samples: int = 2, duration: float = 0.6):
    """A copy of a study on ``samples`` plants of ``duration`` s, its base named absolutely."""
    data = dict(data, samples=samples, inert_check=False,
                base=str((OWN.parent / data["base"]).resolve()))
    data["set"] = dict(data.get("set", {}), duration=duration)
    path = tmp_path / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.slow
def test_the_shipped_study_of_a_python_controller_runs_and_its_rows_are_runs(tmp_path):
    """Every row of the user's DOB ran, and sample 0's is ``marc.run`` of that plant: the
    study adds nothing to what the controller gets."""
    data = yaml.safe_load(OWN.read_text())
    assert [c["kind"] for c in data["set"]["controllers"]] == ["pid", "marc", "python"]
    assert any("DOB.rmsd" in e["metric"] for e in data["expect"])
    data["expect"] = []
    path = _shortened(tmp_path, data)
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    table = pd.read_csv(tmp_path / "o" / "study.csv", keep_default_na=False)
    dob = table[table["controller"] == "DOB"]
    assert len(dob) == 2 and (dob["error"] == "").all()
    row = dob[dob["sample"] == 0].iloc[0]
    keys = [k for k in data["vary"]]
    sets = [f"{k}={row[k].item()!r}" for k in keys] + [
        f"{k}={v!r}" if not isinstance(v, (list, dict)) else f"{k}={yaml.safe_dump(v)}"
        for k, v in dict(data["set"], duration=0.6).items()] + [f"seed={int(row['seed'])}"]
    scenario = load(REPO / "scenarios" / "paper_hardware.yaml", sets)
    assert marc.run(scenario).controllers["DOB"].rmsd == pytest.approx(float(row["rmsd"]),
                                                                       rel=1e-12)


@pytest.mark.slow
def test_a_study_of_an_external_program_and_its_claim(tmp_path, capsys):
    """A ``kind: external`` controller (examples/sil/client.py over the pipe) in a study:
    its rows ran, and a claim on it is stated with its share and interval."""
    client = REPO / "examples" / "sil" / "client.py"
    data = yaml.safe_load(OWN.read_text())
    data["name"] = "external"
    data["set"]["controllers"] = [
        {"name": "PID", "kind": "pid"},
        {"name": "Pipe", "kind": "external", "command": [sys.executable, str(client)],
         "timeout": 5.0}]
    data["controllers"] = ["PID", "Pipe"]
    data["expect"] = [{"metric": "Pipe.rmsd / PID.rmsd", "max": 100.0, "probability": 0.5}]
    path = _shortened(tmp_path, data)
    status = main(["study", str(path), "--out", str(tmp_path / "o"), "--workers", "2"])
    assert status == 0, capsys.readouterr().err
    table = pd.read_csv(tmp_path / "o" / "study.csv", keep_default_na=False)
    pipe = table[table["controller"] == "Pipe"]
    assert len(pipe) == 2 and (pipe["error"] == "").all()
    assert np.isfinite(pipe["rmsd_ratio"].astype(float)).all()
    report = (tmp_path / "o" / "report.md").read_text()
    assert "| Pipe.rmsd / PID.rmsd <= 100 | 100.0% (2/2) |" in report
