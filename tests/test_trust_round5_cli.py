"""Round 5 of issue 24 (an attacker's trial of the round-4 fixes), the cases outside the
study files: Dask addresses that cannot be one, and marc frf bands at their edges."""

from __future__ import annotations

import pytest

from conftest import REPO, marc_main

SWEEP = f"name: sw\nbase: {REPO / 'scenarios' / 'pid_ideal.yaml'}\naxes: {{plant.J: [0.002]}}\n"


@pytest.mark.parametrize("address", ["tcp://[:::1]:8786", "tcp://[::1", "/path/to/sock",
                                     "tcp://user:pw@127.0.0.1:8786",
                                     "tcp://127.0.0.1:8786/extra", "inproc://x/1/2",
                                     "tcp://" + "h" * 300 + ":8786"])
def test_an_address_that_cannot_be_a_schedulers_is_exit_2_at_once(tmp_path, address):
    (tmp_path / "sw.yaml").write_text(SWEEP)
    r = marc_main("sweep", tmp_path / "sw.yaml", "--dask", address, "--out", tmp_path / "o")
    assert r.returncode == 2, r.stdout + r.stderr
    line, = r.stderr.strip().splitlines()
    assert line.startswith("marc: error: --dask: ") and "is not an address" in line, line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("band, per_decade", [(("30", "40"), "3"), (("10", "10.5"), "20")])
def test_a_band_of_one_line_is_refused_before_it_runs(tmp_path, band, per_decade):
    """A band narrower than one grid step rounded to a single line (the measurement then
    failed inside python-control with a traceback)."""
    (tmp_path / "f.yaml").write_text("name: f\nduration: 0.2\nplant: {kind: ideal}\n"
                                     "controllers: [{name: PID}]\n")
    r = marc_main("frf", tmp_path / "f.yaml", "--plant", "ideal", "--band", *band,
                  "--points-per-decade", per_decade, "--periods", "1", "--out", tmp_path / "o")
    assert r.returncode == 2, r.stdout + r.stderr
    line, = r.stderr.strip().splitlines()
    assert line.startswith("marc: error: band_hz (--band): ") and "one line" in line, line
    assert not (tmp_path / "o").exists()


def test_a_band_just_under_nyquist_keeps_every_line_below_it():
    """f1 = 1249.9 Hz at Tu = 0.4 ms rounded onto the grid's 1250 Hz, the Nyquist frequency,
    which the measurement then refused; the top line is now the highest bin below it."""
    from marc.studies.frf import measurement_grid
    grid = measurement_grid((10.0, 1249.9), 20, 4e-4, 8e-4)
    f = grid.freqs_hz
    assert f.max() < 1250.0 and f.max() >= 1249.9 - 1.0 / grid.period
    assert len(set(f)) == len(f) and f.min() == 10.0
    for band, per_decade in [((100.0, 1249.9), 1), ((600.0, 1249.99), 2)]:   # coarse grids
        assert measurement_grid(band, per_decade, 4e-4, 8e-4).freqs_hz.max() < 1250.0
    same = measurement_grid((1.0, 200.0), 20, 4e-4, 8e-4).freqs_hz      # an ordinary band
    assert same[-2:].tolist() == [199.5, 200.0] and len(same) == 48


def test_a_sweep_whose_points_all_fail_says_why_on_stderr(tmp_path):
    """A CSV reference with a NaN, which marc run refuses at load, failed every point of a
    sweep on it with nothing on stderr; now the first failure is named there."""
    (tmp_path / "bad.csv").write_text("t,theta\n0,0\n0.1,nan\n0.2,0\n")
    (tmp_path / "b.yaml").write_text("name: b\nduration: 0.2\nplant: {kind: ideal}\n"
                                     "trajectory: {profile: csv, file: bad.csv}\n"
                                     "controllers: [{name: PID}]\n")
    (tmp_path / "sw.yaml").write_text("name: sw\nbase: b.yaml\naxes: {plant.J: [0.002, 0.003]}\n")
    r = marc_main("sweep", tmp_path / "sw.yaml", "--workers", "1", "--out", tmp_path / "o")
    assert r.returncode == 1 and "2 rows (2 failed)" in r.stdout, r.stdout + r.stderr
    line, = r.stderr.strip().splitlines()
    assert line.startswith("marc: error: 2 of 2 rows failed") and "bad.csv: line 3" in line


def test_export_takes_a_runs_file_as_read_run_does(tmp_path):
    (tmp_path / "s.yaml").write_text("name: s\nduration: 0.2\nplant: {kind: ideal}\n"
                                     "controllers: [{name: PID}]\n")
    assert marc_main("run", tmp_path / "s.yaml", "--out", tmp_path / "r").returncode == 0
    r = marc_main("export", tmp_path / "r" / "run.mcap", "--out", tmp_path / "e")
    assert r.returncode == 0 and (tmp_path / "e" / "PID.csv").is_file(), r.stderr
    r = marc_main("export", "/dev/null")
    assert r.returncode == 2 and r.stderr.startswith("marc: error: /dev/null: not a folder")


def test_export_keeps_a_users_files_and_refuses_a_link(tmp_path):
    """A re-export replaces its folder whole, so a folder with a user's file beside an earlier
    export is refused, and a symbolic link as --out is not replaced by a folder."""
    (tmp_path / "s.yaml").write_text("name: s\nduration: 0.2\nplant: {kind: ideal}\n"
                                     "controllers: [{name: PID}]\n")
    assert marc_main("run", tmp_path / "s.yaml", "--out", tmp_path / "r").returncode == 0
    e = tmp_path / "e"
    assert marc_main("export", tmp_path / "r", "--out", e).returncode == 0
    assert marc_main("export", tmp_path / "r", "--out", e).returncode == 0      # its own
    (e / "mine.txt").write_text("mine")
    r = marc_main("export", tmp_path / "r", "--out", e)
    assert r.returncode == 2 and "not a folder of marc export alone" in r.stderr, r.stderr
    assert (e / "mine.txt").read_text() == "mine"
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    r = marc_main("export", tmp_path / "r", "--out", tmp_path / "link")
    assert r.returncode == 2 and "is a symbolic link" in r.stderr, r.stderr
    assert (tmp_path / "link").is_symlink()


def test_a_journal_sample_of_the_wrong_json_type_is_run_again(tmp_path):
    """`"sample": true` (or 1.0) in points.jsonl equals the sample 1 in Python; it was kept,
    and pyarrow then failed on the table with a traceback after study.csv was rewritten."""
    (tmp_path / "st.yaml").write_text(
        f"name: st\nbase: {REPO / 'scenarios' / 'pid_ideal.yaml'}\n"
        "set: {duration: 0.1}\ncontrollers: [PID]\nvary: {plant.J: {uniform: [2e-3, 4e-3]}}\n"
        "samples: 2\ninert_check: false\n")
    out = tmp_path / "o"
    assert marc_main("study", tmp_path / "st.yaml", "--out", out, "--workers", "1"
                     ).returncode == 0
    import pandas as pd

    def table():                                         # wall_s is each run's own
        return pd.read_csv(out / "study.csv").drop(columns=["wall_s"])

    good, journal = table(), (out / "points.jsonl").read_text()
    for wrong in ("true", "1.0"):
        lines = journal.splitlines()
        lines[1] = lines[1].replace('"sample": 1,', f'"sample": {wrong},')
        assert f'"sample": {wrong},' in lines[1]
        (out / "points.jsonl").write_text("\n".join(lines) + "\n")
        r = marc_main("study", tmp_path / "st.yaml", "--out", out, "--workers", "1")
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
        assert "do not match their point" in r.stderr
        pd.testing.assert_frame_equal(table(), good)
