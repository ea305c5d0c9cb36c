"""Bad run files through ``marc plot`` and ``marc view``: one line, exit 1, nothing lost.

Each case is a copy of a good run folder with one thing wrong. The command must print one
line ``marc: error: PATH: cause`` on stderr, exit with status 1, show no traceback, write
nothing and leave the folder's files as they were.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest

from conftest import make_scenario, marc_main, run


@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("good")
    run(make_scenario(duration=0.5, controllers=[{"name": "PID"},
                                                 {"name": "Ia", "kind": "marc",
                                                  "adaptive": True}]), out)
    return out


@pytest.fixture(scope="module")
def all_diverged(tmp_path_factory) -> Path:
    """Every controller stops at t = 0: the feedforward of a nominal U of 1e10 N m is
    beyond the 1e9 N m torque bound at the first tick; the log has no message."""
    out = tmp_path_factory.mktemp("diverged")
    summary = run(make_scenario(duration=0.3, nominal={"U": 1e10},
                                trajectory={"start_deg": 90}, plant={"torque_limit": 1e12},
                                controllers=[{"name": "I", "kind": "marc", "algorithm": 1},
                                             {"name": "II", "kind": "marc", "algorithm": 2}]),
                  out)
    assert all(r.error.startswith("t = 0.0000 s") for r in summary.controllers.values())
    return out


def _flip_in_first_chunk(path: Path) -> None:
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[0]
    data = bytearray(path.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0x08
    path.write_bytes(data)


def _cut(path: Path, n: int) -> None:
    path.write_bytes(path.read_bytes()[:n])


# case -> (how to break a copy of the good run, file named in the message, cause)
CASES = {
    "empty log": (lambda d: (d / "run.mcap").write_bytes(b""), "run.mcap", "empty file"),
    "not MCAP": (lambda d: (d / "run.mcap").write_bytes(b"PK\x03\x04" + bytes(600)),
                 "run.mcap", "not an MCAP file"),
    "log cut before its first chunk": (lambda d: _cut(d / "run.mcap", 200), "run.mcap",
                                       "before its first complete chunk"),
    "bit-flipped log": (lambda d: _flip_in_first_chunk(d / "run.mcap"), "run.mcap",
                        "the file is corrupt"),
    "missing log": (lambda d: (d / "run.mcap").unlink(), "run.mcap", "missing"),
    "log is a folder": (lambda d: ((d / "run.mcap").unlink(), (d / "run.mcap").mkdir()),
                        "run.mcap", ""),
    "truncated summary": (lambda d: _cut(d / "summary.json", 300), "summary.json",
                          "not valid JSON"),
    "summary is []": (lambda d: (d / "summary.json").write_text("[]\n"), "summary.json",
                      "the top level: input should be an object, got list"),
    "summary without controllers": (
        lambda d: (d / "summary.json").write_text('{"scenario": "s", "plant": "bench"}'),
        "summary.json", "controllers: input should be an object, got null"),
}
VIEW_CASES = ["empty log", "not MCAP", "log cut before its first chunk", "bit-flipped log",
              "missing log", "log is a folder"]          # view reads the log, not the summary


def _files(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _one_line_error(cmd: list[str], folder: Path, named: str, cause: str) -> None:
    before = _files(folder)
    r = marc_main(*cmd)
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    assert r.returncode == 1, (r.returncode, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"marc: error: {folder / named}"), lines[0]
    assert cause in lines[0], lines[0]
    assert _files(folder) == before                          # nothing written, nothing lost


@pytest.mark.parametrize("case", list(CASES))
def test_plot_of_a_bad_run_is_one_line_and_exit_1(good_run, tmp_path, case):
    folder = tmp_path / "run"
    shutil.copytree(good_run, folder)
    breaks, named, cause = CASES[case]
    breaks(folder)
    _one_line_error(["plot", str(folder)], folder, named, cause)


@pytest.mark.parametrize("case", VIEW_CASES)
def test_view_of_a_bad_run_is_one_line_and_exit_1(good_run, tmp_path, case):
    folder = tmp_path / "run"
    shutil.copytree(good_run, folder)
    breaks, named, cause = CASES[case]
    breaks(folder)
    page = tmp_path / "page.html"
    _one_line_error(["view", str(folder), "--html", str(page)], folder, named, cause)
    assert not page.exists()


def test_a_run_where_every_controller_diverged_at_t0(all_diverged, tmp_path):
    """Nothing to draw: plot and view say so, with the first controller's failure, and
    exit 1 instead of writing an empty figure."""
    _one_line_error(["plot", str(all_diverged)], all_diverged, "run.mcap",
                    "nothing to plot: no controller of the summary has two logged ticks; "
                    "I failed: t = 0.0000 s: torque command")
    assert not list(all_diverged.glob("*.png"))
    page = tmp_path / "page.html"
    _one_line_error(["view", str(all_diverged), "--html", str(page)], all_diverged,
                    "run.mcap", "nothing to show")
    assert not page.exists()


@pytest.mark.slow
def test_a_cut_log_still_plots_and_views(good_run, tmp_path):
    """A log cut after some chunks (a killed run) is not an error: the figures and the
    replay show what was logged."""
    folder = tmp_path / "run"
    shutil.copytree(good_run, folder)
    _cut(folder / "run.mcap", (folder / "run.mcap").stat().st_size * 2 // 3)
    r = marc_main("plot", folder)
    assert r.returncode == 0 and (folder / "errors.png").exists(), r.stderr
    r = marc_main("view", folder, "--html", tmp_path / "page.html")
    assert r.returncode == 0 and (tmp_path / "page.html").stat().st_size > 100_000, r.stderr


def test_a_folder_that_is_not_a_run_is_bad_input(tmp_path):
    """Exit 2 (bad input), as before: nothing marc wrote is there."""
    for cmd in (["plot", str(tmp_path)], ["view", str(tmp_path)]):
        r = marc_main(*cmd)
        assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
        assert "not a folder written by marc run" in r.stderr
