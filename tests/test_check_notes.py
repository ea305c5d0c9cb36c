"""``marc check --set``: an expectation's note was written for the file as it stands, and the
line says so, since the overridden value it may quote is not the one that ran."""

from __future__ import annotations

from conftest import REPO
from marc.cli.main import main

SCENARIO = REPO / "scenarios" / "pid_ideal.yaml"


def _lines(capsys, *extra):
    main(["check", str(SCENARIO), *extra])
    out = capsys.readouterr().out.splitlines()
    return [line for line in out if line.startswith(("ok", "MISS"))]


def test_the_notes_are_marked_under_set_and_not_without(capsys):
    plain = _lines(capsys)
    changed = _lines(capsys, "--set", "seed=1")
    assert plain and len(plain) == len(changed)
    noted = [line for line in plain if "  [" in line]
    assert noted and not any("before --set" in line for line in plain)
    assert all("[the file, before --set: " in line for line in changed if "  [" in line)
