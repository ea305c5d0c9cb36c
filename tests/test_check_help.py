"""--controller's help says what the commands do: check prints no table, so the help names
the note on stderr that says the baseline is kept, which check (like run) prints."""

from __future__ import annotations

import subprocess
import sys

from conftest import REPO


def _marc(*args):
    return subprocess.run([sys.executable, "-m", "marc", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO, timeout=300)


def test_the_help_names_what_check_prints():
    for command in ("check", "run", "compare"):
        text = " ".join(_marc(command, "--help").stdout.split())
        assert "the table says so" not in text, command
        assert "the baseline is kept, and a note on stderr says so" in text, command
    r = _marc("check", REPO / "scenarios" / "table3_ideal.yaml", "--set", "duration=0.05",
              "--controller", "I")
    assert "the baseline PID is kept" in r.stderr, r.stderr
