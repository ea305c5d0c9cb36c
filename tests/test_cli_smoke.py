"""One ``python -m marc COMMAND`` process per command, run to its end on a small input: the
entry point, the imports each command makes when it runs and its exit status, as a user's
shell sees them. Every other CLI test calls :func:`marc.cli.main.main` in the test's own
process (``conftest.marc_main``); tests of what only a process shows (signals, a crash, a
closed pipe, its memory, a terminal) start their own."""

from __future__ import annotations

import json

import pytest
import yaml

from conftest import REPO, marc_process

SHORT = {"name": "short", "duration": 0.4, "controllers": [{"name": "PID", "kind": "pid"}],
         "expect": [{"metric": "PID.rmsd", "max": 0.1, "why": "the PID holds the table"}]}


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """A 0.4 s scenario of one PID with an expectation it meets."""
    path = tmp_path_factory.mktemp("smoke") / "short.yaml"
    path.write_text(yaml.safe_dump(SHORT))
    return path


def _ok(r) -> str:
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr
    return r.stdout


def test_version_and_help():
    assert _ok(marc_process("--version")).startswith("marc ")
    assert "COMMAND" in _ok(marc_process("--help"))


@pytest.mark.slow
def test_run_then_plot_view_and_export_its_folder(short, tmp_path):
    out = tmp_path / "run"
    assert "PID" in _ok(marc_process("run", short, "--out", out))
    assert json.loads((out / "summary.json").read_text())["controllers"]["PID"]["ticks"] == 1000
    _ok(marc_process("plot", out))
    assert (out / "errors.png").stat().st_size > 10_000
    _ok(marc_process("view", out, "--html", tmp_path / "run.html"))
    assert (tmp_path / "run.html").stat().st_size > 100_000
    _ok(marc_process("export", out, "--out", tmp_path / "e"))
    assert (tmp_path / "e" / "PID.csv").stat().st_size > 10_000


@pytest.mark.slow
def test_check(short, tmp_path):
    assert _ok(marc_process("check", short, "--out", tmp_path)).startswith("ok ")


@pytest.mark.slow
def test_compare(short, tmp_path):
    assert "RMSD bench" in _ok(marc_process("compare", short, "--out", tmp_path / "c"))
    assert (tmp_path / "c" / "compare.json").exists()


@pytest.mark.slow
def test_sweep(short, tmp_path):
    (tmp_path / "sweep.yaml").write_text(f"name: sw\nbase: {short}\n"
                                         "axes: {plant.coulomb: [0.0, 0.01]}\n")
    out = _ok(marc_process("sweep", tmp_path / "sweep.yaml", "--out", tmp_path / "o",
                           "--workers", "1"))
    assert "2 rows (0 failed)" in out


@pytest.mark.slow
def test_study(short, tmp_path):
    (tmp_path / "st.yaml").write_text(f"name: st\nbase: {short}\n"
                                      "vary: {plant.J: {uniform: [20e-4, 80e-4]}}\n"
                                      "samples: 2\nsampler: sobol\nseed: 3\n")
    _ok(marc_process("study", tmp_path / "st.yaml", "--out", tmp_path / "o", "--workers", "1"))
    assert (tmp_path / "o" / "report.md").exists()


def test_schema():
    assert "`timing.Tu`" in _ok(marc_process("schema"))


@pytest.mark.slow
def test_budget(short, tmp_path):
    _ok(marc_process("budget", short, "--out", tmp_path / "b", "--controllers", "PID"))
    assert json.loads((tmp_path / "b" / "budget.json").read_text())


@pytest.mark.slow
def test_calibrate(tmp_path):
    """On the paper's hardware scenario cut to 0.6 s, one move (one optimizer step: its
    Jacobian)."""
    text = (REPO / "scenarios" / "paper_hardware.yaml").read_text()
    assert "\nduration: 4.0\n" in text
    (tmp_path / "hw.yaml").write_text(text.replace("\nduration: 4.0\n", "\nduration: 0.6\n"))
    _ok(marc_process("calibrate", tmp_path / "hw.yaml", "--out", tmp_path / "c",
                     "--evaluations", "1"))
    assert json.loads((tmp_path / "c" / "calibration.json").read_text())


@pytest.mark.slow
def test_frf(short, tmp_path):
    _ok(marc_process("frf", short, "--plant", "ideal", "--band", "5", "50",
                     "--points-per-decade", "5", "--periods", "1", "--out", tmp_path / "f"))
    assert any((tmp_path / "f").iterdir())


@pytest.mark.slow
def test_certify(short, tmp_path):
    _ok(marc_process("certify", short, "--plant", "ideal", "--steps", "2", "--out",
                     tmp_path / "c"))
    assert any((tmp_path / "c").iterdir())
