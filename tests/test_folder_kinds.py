"""Each command that writes a run folder replaces only its own kind of folder (issue 24's
round 5: `marc frf --out RUN` and `marc certify --out RUN` deleted a run, `marc run --out
FRF` an frf result): the folder's marker names the command that wrote it."""

from __future__ import annotations

import pytest

from conftest import marc_main, marc_process
from marc.runs.folders import RUN_MARKER, RunFolderError, staged

SCENARIO = "name: k\nduration: 0.2\nplant: {kind: ideal}\ncontrollers: [{name: PID}]\n"
FRF = ("--plant", "ideal", "--band", "5", "20", "--points-per-decade", "3", "--periods", "1",
       "--controller", "PID")


def _refused(r, folder, found: str, kind: str) -> None:
    assert r.returncode == 1, r.stdout + r.stderr
    line = r.stderr.strip().splitlines()[-1]              # after a note on --controller
    assert "Traceback" not in r.stderr
    assert line.startswith(f"marc: error: {folder}: is the folder of a marc {found}"), line
    assert f"marc {kind} replaces only its own folders" in line


def test_frf_and_compare_leave_a_run_and_run_leaves_theirs(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    run, frf = tmp_path / "run", tmp_path / "frf"
    assert marc_main("run", tmp_path / "s.yaml", "--out", run).returncode == 0
    (run / "notes.txt").write_text("mine")
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    _refused(marc_main("frf", tmp_path / "s.yaml", *FRF, "--out", run), run, "run", "frf")
    _refused(marc_main("compare", tmp_path / "s.yaml", "--out", run), run, "run", "compare")
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before
    assert marc_main("frf", tmp_path / "s.yaml", *FRF, "--out", frf).returncode == 0
    assert (frf / RUN_MARKER).read_text().startswith("a marc frf folder")
    _refused(marc_main("run", tmp_path / "s.yaml", "--out", frf), frf, "frf", "run")
    assert (frf / "frf.json").is_file()
    assert marc_main("run", tmp_path / "s.yaml", "--out", run).returncode == 0   # its own
    assert not (run / "notes.txt").exists()           # a run folder is replaced whole


@pytest.mark.parametrize("own, kind", [("frf.json", "frf"), ("certificate.json", "certify"),
                                       ("compare.json", "compare")])
def test_an_older_marker_is_read_by_the_folders_own_file(tmp_path, own, kind):
    """marc 0.5.0 wrote one marker for every kind; its folders are known by their file."""
    folder = tmp_path / "old"
    folder.mkdir()
    (folder / RUN_MARKER).write_text("a marc run folder: marc replaces it whole\n")
    (folder / own).write_text("{}")
    with pytest.raises(RunFolderError, match=f"is the folder of a marc {kind}"):
        with staged(folder, "run"):
            pass
    with staged(folder, kind) as stage:
        (stage / own).write_text('{"new": 1}')
    assert (folder / own).read_text() == '{"new": 1}'
    marker = (folder / RUN_MARKER).read_text()
    assert marker == f"a marc {kind} folder: marc {kind} replaces it whole\n"


def test_an_unknown_kind_is_a_programming_error(tmp_path):
    with pytest.raises(ValueError, match="kind"):
        with staged(tmp_path / "x", "sweep"):
            pass


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_marker_that_never_ends_is_one_line(tmp_path, kind):
    """A `.marc-run` that is a FIFO hung marc run and frf (the marker was opened as it is);
    it is read as a regular file of at most 4 KiB."""
    import os
    (tmp_path / "s.yaml").write_text(SCENARIO)
    run = tmp_path / "run"
    assert marc_main("run", tmp_path / "s.yaml", "--out", run).returncode == 0
    (run / RUN_MARKER).unlink()
    if kind == "fifo":
        os.mkfifo(run / RUN_MARKER)
    else:
        os.symlink("/dev/zero", run / RUN_MARKER)
    r = marc_process("run", tmp_path / "s.yaml", "--out", run, timeout=60)
    assert r.returncode == 1, r.stderr
    line, = r.stderr.strip().splitlines()
    assert str(run / RUN_MARKER) in line and "not a regular file" in line, line
    assert (run / "summary.json").is_file()


def test_an_export_folder_whose_units_json_never_ends_is_refused(tmp_path):
    import os
    (tmp_path / "s.yaml").write_text(SCENARIO)
    assert marc_main("run", tmp_path / "s.yaml", "--out", tmp_path / "r").returncode == 0
    (tmp_path / "d").mkdir()
    os.mkfifo(tmp_path / "d" / "units.json")
    r = marc_process("export", tmp_path / "r", "--out", tmp_path / "d", timeout=60)
    assert r.returncode == 2 and "not a folder of marc export" in r.stderr, r.stderr
