"""Guards against inputs an attacker found: a study's folder, frf's sizes, CSV fields."""

from __future__ import annotations

import pytest

from conftest import REPO, marc_main

BASE = REPO / "scenarios" / "pid_ideal.yaml"


FOLDER = 1
"""Exit status of a refused folder, as for ``marc run`` and ``marc sweep`` (RunFolderError)."""


def _study(tmp_path, name="s"):
    """A tiny study (4 samples of 0.2 s on the ideal plant) in ``tmp_path``."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {BASE}\nset: {{duration: 0.2}}\nmetrics: [rmsd]\n"
                    "vary:\n  plant.J: {uniform: [15e-4, 25e-4]}\nsamples: 4\n"
                    "sampler: sobol\nseed: 1\ninert_check: false\n")
    return path


def _refused(result, *words, code=2):
    """One line ``marc: error: ...`` naming ``words``, exit ``code``, no traceback."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == code, result.stderr
    assert len(lines) == 1 and lines[0].startswith("marc: error: "), result.stderr
    assert "Traceback" not in result.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.mark.parametrize("report", [False, True])
def test_a_study_never_writes_into_a_users_folder(tmp_path, report):
    study = _study(tmp_path)
    user = tmp_path / "user"
    user.mkdir()
    (user / "study.csv").write_text("mine\n")
    (user / "report.md").write_text("mine\n")
    args = ["--report"] if report else []
    _refused(marc_main("study", study, "--out", user, "--workers", "1", *args), str(user),
             code=FOLDER)
    assert sorted(p.name for p in user.iterdir()) == ["report.md", "study.csv"]
    assert (user / "report.md").read_text() == "mine\n"


def test_a_study_refuses_a_run_folder_dot_a_link_and_a_file(tmp_path):
    study = _study(tmp_path)
    run = tmp_path / "run"
    run.mkdir()
    (run / ".marc-run").write_text("")
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    (tmp_path / "file").write_text("f\n")
    for out in ("run", ".", "link", "file"):
        _refused(marc_main("study", study, "--out", out, "--workers", "1", cwd=tmp_path), out,
                 code=FOLDER)
    assert not list(real.iterdir()) and (tmp_path / "file").read_text() == "f\n"
    assert [p.name for p in run.iterdir()] == [".marc-run"]


def test_a_study_writes_no_study_file_through_a_planted_link(tmp_path):
    study = _study(tmp_path)
    out = tmp_path / "out"
    assert marc_main("study", study, "--out", out, "--workers", "1").returncode == 0
    victim = tmp_path / "victim.md"
    victim.write_text("victim\n")
    for name in ("report.md", "study.csv"):
        keep = out / f"{name}.keep"
        (out / name).rename(keep)
        (out / name).symlink_to(victim)
        for args in ([], ["--report"]):
            _refused(marc_main("study", study, "--out", out, "--workers", "1", *args), name,
                     code=FOLDER)
        (out / name).unlink()
        keep.rename(out / name)
    assert victim.read_text() == "victim\n"
    assert marc_main("study", study, "--out", out, "--workers", "1", "--report").returncode == 0


@pytest.mark.parametrize("args, words", [
    (["--points-per-decade", "1000000"], ["--points-per-decade", "1000000", "10000"]),
    (["--periods", "1000000000"], ["--periods", "1000000000", "1e+08"]),
    (["--band", "1e-300", "1e-299"], ["--band", "1e-300", "1e+08"]),
    (["--band", "1e-310", "1e-309"], ["--band", "1e+08"]),
    (["--amplitude", "1e308"], ["--amplitude", "1e+308", "30.54"]),
])
def test_frf_refuses_a_measurement_over_the_limits_before_it_runs(tmp_path, args, words):
    out = tmp_path / "frf"
    _refused(marc_main("frf", BASE, "--out", out, *args), *words)
    assert not out.exists()


def test_the_frf_limits_leave_the_default_measurement_alone():
    from marc.runs.limits import MAX_RUN_TICKS
    from marc.studies.frf import measurement_grid
    from marc.studies.frf_limits import MAX_LINES, check_size
    grid = measurement_grid((1.0, 200.0), 20, 4e-4, 8e-4)
    assert len(grid.freqs_hz) < MAX_LINES and grid.period == 10.0
    check_size(2, grid.period, 4e-4, 16, 0.2, 30.54)          # 1.2e6 ticks: runs
    per_test = round(grid.period / 4e-4) * 3
    check_size(2, grid.period, 4e-4, int(MAX_RUN_TICKS // per_test), 30.54, 30.54)
    with pytest.raises(Exception, match="--periods"):
        check_size(2, grid.period, 4e-4, int(MAX_RUN_TICKS // per_test) + 1, 0.2, 30.54)


@pytest.mark.parametrize("row", ["0.0," + "1" * 200_000, '0.0,"' + "1" * 200_000])
def test_a_csv_field_over_the_csv_limit_is_one_line_naming_the_file_and_line(tmp_path, row):
    from marc.sim.inputs import read_columns
    path = tmp_path / "ref.csv"
    path.write_text(f"t,theta\n{row}\n1.0,0.0\n")
    with pytest.raises(ValueError) as caught:
        read_columns(path, {"t": {"s": 1.0}, "theta": {"rad": 1.0}}, ("t", "theta"), 2)
    message = str(caught.value)
    assert message.startswith(f"{path}: line 2") and "\n" not in message
    assert len(message) < 300, message


def test_a_long_field_that_is_not_a_number_is_named_short(tmp_path):
    from marc.sim.inputs import read_columns
    path = tmp_path / "ref.csv"
    path.write_text("t,theta\n0.0," + "x" * 100_000 + "\n1.0,0.0\n")
    with pytest.raises(ValueError, match=r"line 2, column theta: 'x+'\.\.\. \(100000 char"):
        read_columns(path, {"t": {"s": 1.0}, "theta": {"rad": 1.0}}, ("t", "theta"), 2)


@pytest.mark.parametrize("kind", ["binary", "latin1", "fifo", "columns", "empty"])
def test_report_reads_study_csv_only_as_a_regular_utf8_table(tmp_path, kind):
    import os
    study = _study(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / ".marc-sweep").write_text("")
    path = out / "study.csv"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.write_bytes({"binary": bytes(range(256)) * 8, "latin1": b"sample,design\n\xe9,1\n",
                          "columns": b"a,b\n1,2\n", "empty": b""}[kind])
    result = marc_main("study", study, "--out", out, "--report", timeout=60)
    _refused(result, str(path), code=1)
    assert sorted(p.name for p in out.iterdir()) == [".marc-sweep", "study.csv"]


def test_a_study_seed_of_more_digits_than_python_reads_is_one_line(tmp_path):
    study = _study(tmp_path)
    study.write_text(study.read_text().replace("seed: 1\n", f"seed: 1{'0' * 5000}\n"))
    _refused(marc_main("study", study, "--out", tmp_path / "out", "--workers", "1"), "4300")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("ppd", [1, 2, 3])
def test_a_coarse_grid_keeps_its_lowest_line_above_0_hz(ppd):
    """At 3 lines a decade or fewer the spacing exceeds f0; the period's resolution must
    still be at most f0, or f0 rounds to 0 Hz (a traceback before)."""
    from marc.studies.frf import measurement_grid
    grid = measurement_grid((1.0, 200.0), ppd, 4e-4, 8e-4)
    assert grid.freqs_hz[0] == pytest.approx(1.0, rel=0.5) and (grid.freqs_hz > 0).all()
    assert len(set(grid.freqs_hz)) == len(grid.freqs_hz)
