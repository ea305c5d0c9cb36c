"""Progress on stderr when it is a terminal (issue 13): ``marc check`` over several files and
``marc compare`` name what runs (scenario, variant, plant, controller) beside a bar with an
ETA; the loop benchmark names the row it times. Their stdout is unchanged, and without a
terminal stderr stays quiet."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios

import pytest
import yaml

from conftest import REPO, marc_main

ETA = re.compile(r"\[\d\d:\d\d<\d\d:\d\d")          # tqdm's [elapsed<remaining


def _with_terminal_stderr(*argv: str, cwd=REPO) -> tuple[int, str, str]:
    """Run ``argv`` with stderr on a pseudo-terminal of 160 columns (stdout a pipe); return
    the exit status, stdout and everything written to the terminal."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 160, 0, 0))
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=slave, cwd=cwd)
    os.close(slave)
    terminal = b""
    while True:
        ready, _, _ = select.select([master], [], [], 1.0)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:                              # the child closed its end
                break
            if not data:
                break
            terminal += data
        elif proc.poll() is not None:
            break
    out = proc.stdout.read().decode()
    proc.stdout.close()
    os.close(master)
    return proc.wait(timeout=300), out, terminal.decode("utf-8", "replace")


def _scenario(folder, name: str) -> str:
    """Four PIDs for 8 s on the bench: about a second of work, long enough for the bar to
    show what runs (tqdm redraws every 0.5 s)."""
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump({
        "name": name, "duration": 8.0,
        "controllers": [{"name": f"PID{i}", "kind": "pid"} for i in range(4)],
        "expect": [{"metric": "PID0.rmsd", "max": 1.0}]}))
    return str(path)


@pytest.mark.slow
def test_check_of_several_files_names_each_scenario_with_an_eta(tmp_path):
    files = [_scenario(tmp_path, "first"), _scenario(tmp_path, "second")]
    status, out, terminal = _with_terminal_stderr(sys.executable, "-m", "marc", "check", *files)
    assert status == 0, terminal
    assert "simulating" in terminal and ETA.search(terminal), terminal
    assert re.search(r"\[1/2\] first: PID\d", terminal), terminal
    assert re.search(r"\[2/2\] second: PID\d", terminal), terminal
    assert [line.split()[0] for line in out.splitlines()] == ["ok", "ok"], out
    quiet = marc_main("check", *files)
    assert quiet.returncode == 0 and quiet.stderr == "" and quiet.stdout == out


@pytest.mark.slow
def test_compare_names_the_plant_that_runs(tmp_path):
    status, out, terminal = _with_terminal_stderr(
        sys.executable, "-m", "marc", "compare", _scenario(tmp_path, "cmp"),
        "--out", str(tmp_path / "cmp"))
    assert status == 0, terminal
    assert re.search(r"cmp on bench: PID\d", terminal) and ETA.search(terminal), terminal
    assert re.search(r"cmp on ideal(_frictionless)?: PID\d", terminal), terminal
    assert out.startswith("scenario cmp: bench vs ideal") and "\x1b" not in out


@pytest.mark.slow
def test_the_loop_benchmark_names_the_row_it_times(tmp_path):
    status, out, terminal = _with_terminal_stderr(
        sys.executable, str(REPO / "benchmarks" / "loop.py"), "--ticks", "20", "--repeat", "1",
        cwd=tmp_path)
    assert status == 0, terminal
    assert re.search(r"timing: +\d+%.*\| \d+/10 ", terminal), terminal
    assert len(out.splitlines()) == 38 and "timing" not in out        # the three tables
    status, out, terminal = _with_terminal_stderr(
        sys.executable, str(REPO / "benchmarks" / "loop.py"), "--long", "0.1", cwd=tmp_path)
    assert status == 0, terminal
    assert "long run: 0.1 s simulated, in a fresh process" in terminal
    assert "simulating" in terminal and out.startswith("0.1 s simulated: ")


@pytest.mark.slow
def test_sweep_shows_its_bar_on_a_terminal_only(tmp_path):
    scenario = _scenario(tmp_path, "base")
    (tmp_path / "sw.yaml").write_text(f"name: sw\nbase: {scenario}\nset: {{duration: 0.2}}\n"
                                      "axes: {plant.coulomb: [0.0, 0.01]}\n")
    status, out, terminal = _with_terminal_stderr(
        sys.executable, "-m", "marc", "sweep", str(tmp_path / "sw.yaml"), "--out",
        str(tmp_path / "o"), "--workers", "1")
    assert status == 0 and "2/2" in terminal and "point" in terminal, terminal
    assert "8 rows (0 failed)" in out
