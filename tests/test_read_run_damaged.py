"""marc.read_run of killed and damaged runs, described per controller: controllers are logged
one after another, so each series stops at its own t, and some may be missing (issue 23's
trial)."""

from __future__ import annotations

import shutil

import pytest

import marc
from conftest import REPO
from marc.results.stored import RunInputError


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """table3_ideal over 0.5 s (PID, I, II: 5 chunks each), run and written."""
    out = tmp_path_factory.mktemp("k") / "t3"
    sc = marc.load_scenario(REPO / "scenarios" / "table3_ideal.yaml",
                            overrides={"duration": 0.5})
    return marc.run(sc, out=out), out


def _cut(src, dst, fraction):
    dst.mkdir()
    data = (src / "run.mcap").read_bytes()
    (dst / "run.mcap").write_bytes(data[:int(len(data) * fraction)])
    return dst


def test_a_killed_run_is_described_per_controller(three, tmp_path):
    full, out = three
    ticks = len(full.controllers["PID"].t)
    r = marc.read_run(_cut(out, tmp_path / ".t3.partial-abcd", 0.5))
    assert list(r.controllers) == ["PID", "I", "II"]            # II too, though not logged
    pid, one, two = (r.controllers[n] for n in ("PID", "I", "II"))
    assert len(pid.t) == ticks and 0 < len(one.t) < ticks and len(two.t) == 0
    assert pid.failure is None                                  # it ran to its end
    assert f"all {ticks} ticks, to t = {pid.t[-1]:.6g} s" in r.stopped
    assert f"I read up to t = {one.t[-1]:.6g} s ({len(one.t)} of {ticks} ticks)" in r.stopped
    assert "II not in the log" in r.stopped
    assert "killed" in one.failure and f"t = {one.t[-1]:.6g} s" in one.failure
    assert "not in the log" in two.failure
    with pytest.raises(AttributeError, match="ran to its end, but the run was killed"):
        pid.rmsd


def test_a_cut_log_beside_its_summary_is_not_called_unfinished(three, tmp_path):
    full, out = three
    folder = _cut(out, tmp_path / "cut", 0.5)
    shutil.copy(out / "summary.json", folder)
    r = marc.read_run(folder)
    assert not r.complete and "did not finish" not in r.stopped
    assert "although summary.json says the run finished" in r.stopped
    assert "II not in the log" in r.stopped
    assert r.controllers["II"].rmsd == full.controllers["II"].rmsd     # its metrics stand
    assert r.controllers["PID"].failure is None


def test_a_killed_runs_scenario_is_the_scenarios_name_not_the_folders(three, tmp_path):
    r = marc.read_run(_cut(three[1], tmp_path / ".myout.partial-x1y2", 0.3))
    assert r.summary is None and r.scenario == "table3_ideal"


def test_a_runs_summary_json_reads_as_its_folder_and_one_name_is_a_name(three, tmp_path):
    full, out = three
    for given in (out / "summary.json", out / "run.mcap", out):
        r = marc.read_run(given)
        assert r.complete and list(r.controllers) == ["PID", "I", "II"]
        assert r.controllers["I"].rmsd == full.controllers["I"].rmsd
    assert list(marc.read_run(out, controllers="PID").controllers) == ["PID"]
    assert list(marc.read_run(out / "summary.json", controllers="II").controllers) == ["II"]
    other = tmp_path / "notes.txt"
    other.write_text("x")
    with pytest.raises(RunInputError, match="notes.txt: a file, not a run"):
        marc.read_run(other)


def test_the_errors_are_marcs_own_names_and_dir_lists_the_api(tmp_path):
    import marc.results.mcap_file as mcap_file
    import marc.results.stored as stored
    assert marc.RunFileError is mcap_file.RunFileError
    assert marc.RunInputError is stored.RunInputError
    assert set(marc.__all__) <= set(dir(marc))
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "run.mcap").write_bytes(b"not a log")
    with pytest.raises(marc.RunFileError, match="not an MCAP file"):
        marc.read_run(tmp_path / "r")
    guide = (REPO / "docs" / "guide" / "results.md").read_text()
    assert "`marc.RunInputError`" in guide and "`marc.RunFileError`" in guide


def test_a_controller_that_stopped_before_a_later_one_is_said_to_have_failed(tmp_path):
    """Without summary.json, a series cut short that a later controller's follows stopped
    on its own (the loop moved on): the failure says so, rather than 'killed'."""
    import textwrap
    (tmp_path / "boom.py").write_text(textwrap.dedent("""\
        class Boom:
            def reset(self, context):
                self.n = 0

            def update(self, obs):
                self.n += 1
                if self.n > 300:
                    raise RuntimeError("boom")
                return 0.0
        """))
    (tmp_path / "s.yaml").write_text(textwrap.dedent("""\
        name: boom_then_pid
        duration: 0.2
        plant: {kind: ideal}
        controllers:
          - {name: PID, kind: pid}
          - {name: Boom, kind: python, entry: "boom.py:Boom"}
          - {name: PID2, kind: pid}
        """))
    marc.run(tmp_path / "s.yaml", out=tmp_path / "run")
    (tmp_path / "run" / "summary.json").unlink()                 # as if killed at the end
    r = marc.read_run(tmp_path / "run")
    boom = r.controllers["Boom"]
    assert 0 < len(boom.t) < len(r.controllers["PID"].t)
    assert "the next controller ran: it failed" in boom.failure
    assert r.controllers["PID"].failure is None and r.controllers["PID2"].failure is None
