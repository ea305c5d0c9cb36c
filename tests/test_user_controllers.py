"""A controller of your own (``kind: python``): it runs everywhere a built-in one does, bad
entries and failing hooks are one clear line, and the built-ins implement the same interface."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from conftest import REPO, marc_main
from marc.control import Controller, MarcController, PidController
from marc.results import read_log

CONTROLLER = '''\
import math


class Pd:
    """PD with the nominal unbalance fed forward; logs its error."""

    signals = ("e",)

    def __init__(self, kp=5.0, kd=0.3):
        if kp <= 0:
            raise ValueError("kp must be positive")
        self.kp, self.kd = kp, kd

    def reset(self, context):
        self.U, self.Tu, self.prev, self.e = context.nominal.U, context.Tu, None, 0.0

    def update(self, obs):
        e = obs.theta_d - obs.y
        de = 0.0 if self.prev is None else (e - self.prev) / self.Tu
        self.prev = self.e = e
        return self.kp * e + self.kd * de + self.U * math.sin(obs.theta_d)


class Broken:
    def reset(self, context):
        pass

    def update(self, obs):
        if obs.k == 300:
            return 1 / 0
        return 0.0


class Text:
    def reset(self, context):
        pass

    def update(self, obs):
        return "1.0"
'''


@pytest.fixture
def outside(tmp_path):
    """A controller file and a scenario in a folder outside the repository."""
    folder = tmp_path / "lab"
    folder.mkdir()
    (folder / "my_ctrl.py").write_text(CONTROLLER)
    (folder / "s.yaml").write_text(textwrap.dedent("""\
        name: mine
        duration: 1.0
        controllers:
          - {name: PID, kind: pid}
          - {name: Mine, kind: python, entry: "my_ctrl.py:Pd", params: {kp: 8.0}}
        expect:
          - {metric: Mine.rmsd, max: 0.1, why: "a PD at kp = 8 N m/rad holds the table"}
        """))
    return folder


def _marc(*args, cwd=None):
    return marc_main(*args, cwd=cwd or REPO)


@pytest.mark.slow
def test_run_writes_summary_log_and_plots(outside, tmp_path):
    out = tmp_path / "run"
    r = _marc("run", outside / "s.yaml", "--out", out, "--plot")
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    mine = summary["controllers"]["Mine"]
    assert 0 < mine["rmsd"] < 0.1 and mine["ticks"] == 2500
    log = read_log(out / "run.mcap")
    assert len(log["Mine"]["t"]) == 2500
    e = log["Mine"]["theta_d"] - log["Mine"]["y"]    # each to 2**-21 of < 2 rad: 4.8e-7
    assert np.allclose(log["Mine"]["signals.e"], e, rtol=0, atol=9.6e-7)   # its own, logged
    assert np.all(np.isnan(log["Mine"]["u_ff"]))                   # it reports no split
    assert (out / "errors.png").stat().st_size > 10_000


def test_check_holds_its_expectation(outside):
    r = _marc("check", outside / "s.yaml")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ok   " in r.stdout and "Mine.rmsd" in r.stdout


@pytest.mark.slow
@pytest.mark.parametrize("executor", [["--workers", "2"], ["--dask", "local"]],
                         ids=["processes", "dask"])
def test_sweep_runs_it_on_workers_that_do_not_have_the_file(outside, tmp_path, executor):
    """The file's source travels with the scenario: the sweep is loaded, the file deleted,
    and the workers still run it; the points differ by the swept constructor parameter."""
    from marc.sweep import load_sweep, run_sweep
    (outside / "sw.yaml").write_text("name: sw\nbase: s.yaml\n"
                                     "axes: {controllers.Mine.params.kp: [4.0, 16.0]}\n")
    sweep = load_sweep(outside / "sw.yaml")
    (outside / "my_ctrl.py").unlink()
    kwargs = {"workers": 2} if executor[0] == "--workers" else {"workers": 1, "dask": "local"}
    run_sweep(sweep, tmp_path / "sw", progress=False, **kwargs)
    rows = [line.split(",") for line in (tmp_path / "sw" / "results.csv").read_text().splitlines()]
    header, rows = rows[0], rows[1:]
    mine = [r for r in rows if r[header.index("controller")] == "Mine"]
    rmsd = [float(r[header.index("rmsd")]) for r in mine]
    assert len(mine) == 2 and not any(r[header.index("error")] for r in mine)
    assert rmsd[0] > rmsd[1] > 0                                 # stiffer PD, smaller error


def test_sweep_point_identity_follows_the_file(outside, tmp_path):
    from marc.sweep import load_sweep
    (outside / "sw.yaml").write_text("name: sw\nbase: s.yaml\nseeds: 1\n")
    before = load_sweep(outside / "sw.yaml").points()[0].id
    (outside / "my_ctrl.py").write_text(CONTROLLER.replace("self.kp * e", "2 * self.kp * e"))
    after = load_sweep(outside / "sw.yaml").points()[0].id
    assert before != after


@pytest.mark.parametrize("override, message", [
    ('entry="nope.py:Pd"', r"controllers\[1\]\.entry: .*nope\.py: cannot read \(No such file"),
    ('entry="my_ctrl.py:Nope"', r"controllers\[1\]\.entry: my_ctrl\.py has no class 'Nope' "
                                r"\(it defines Broken, Pd, Text\)"),
    ('entry="no_such_module_xyz:Pd"', r"controllers\[1\]\.entry: cannot import "
                                      r"'no_such_module_xyz'"),
    ('entry="my_ctrl.py"', r"controllers\[1\]\.entry: 'my_ctrl\.py' is not module:Class"),
    ("params={bogus: 1}", r"controllers\[1\]\.params: Pd\(\*\*params\) raised TypeError: .*"
                          r"unexpected keyword argument 'bogus'"),
    ("params={kp: -1}", r"controllers\[1\]\.params: Pd\(\*\*params\) raised ValueError: kp "
                        r"must be positive"),
    ("params=[1]", r"controllers\[1\]\.params: \[1\] is not a mapping"),
])
def test_bad_entries_exit_2_at_load_naming_the_field(outside, tmp_path, override, message):
    r = _marc("run", outside / "s.yaml", "--set", f"controllers.Mine.{override}",
              "--out", tmp_path / "o")
    assert r.returncode == 2
    assert r.stdout == "" and len(r.stderr.splitlines()) == 1, r.stderr
    assert __import__("re").search(message, r.stderr), r.stderr
    assert not (tmp_path / "o").exists()                          # nothing was written


def test_a_syntax_error_names_the_line(outside):
    (outside / "bad.py").write_text("class A:\n    pass\nx = 1 +\n")
    r = _marc("run", outside / "s.yaml", "--set", 'controllers.Mine.entry="bad.py:A"')
    assert r.returncode == 2
    assert "SyntaxError: invalid syntax (line 3)" in r.stderr and "Traceback" not in r.stderr


def test_a_failing_hook_stops_that_controller_only(outside, tmp_path):
    (outside / "bad.yaml").write_text(textwrap.dedent("""\
        name: bad
        duration: 0.5
        controllers:
          - {name: R, kind: python, entry: "my_ctrl.py:Broken"}
          - {name: S, kind: python, entry: "my_ctrl.py:Text"}
          - {name: PID}
        """))
    out = tmp_path / "o"
    r = _marc("run", outside / "bad.yaml", "--out", out)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert ("R          FAILED: t = 0.1200 s (tick 300): update() raised ZeroDivisionError: "
            "division by zero") in r.stdout
    assert "S          FAILED: t = 0.0000 s (tick 0): update() returned '1.0' (str)" in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controllers"]["PID"]["ticks"] == 1250
    assert len(read_log(out / "run.mcap")["R"]["t"]) == 300       # up to the failing tick


def test_the_builtins_satisfy_the_public_interface():
    for ctrl in (PidController(), MarcController(algorithm=2)):
        assert isinstance(ctrl, Controller)


@pytest.mark.parametrize("builtin, entry, params", [
    ({"kind": "pid", "pole": 40.0}, "marc.control.pid:PidController", {"pole": 40.0}),
    ({"kind": "marc", "algorithm": 2}, "marc.control.two_dof:MarcController", {"algorithm": 2}),
    ({"kind": "marc", "algorithm": 1, "adaptive": True, "estimator": {"p0_J": 50.0}},
     "marc.control.two_dof:MarcController",
     {"algorithm": 1, "adaptive": True, "estimator": {"p0_J": 50.0}}),
])
def test_a_builtin_loaded_as_a_user_controller_gives_the_same_numbers(builtin, entry, params):
    """The built-in classes are user controllers too: through `kind: python` they give the
    built-in's numbers to the bit."""
    import marc
    from conftest import make_scenario
    sc = make_scenario(duration=1.0, controllers=[
        {"name": "builtin", **builtin},
        {"name": "user", "kind": "python", "entry": entry, "params": params}])
    result = marc.run(sc)
    a, b = result.controllers["builtin"], result.controllers["user"]
    assert a.rmsd == b.rmsd and a.max_abs_error == b.max_abs_error
    assert np.array_equal(a.u, b.u) and np.array_equal(a.u_ff, b.u_ff, equal_nan=True)


@pytest.mark.slow
def test_compare_and_view_take_it_too(outside, tmp_path):
    r = _marc("compare", outside / "s.yaml", "--set", "duration=0.4", "--out", tmp_path / "c")
    assert r.returncode == 0, r.stderr
    assert any(line.startswith("Mine ") for line in r.stdout.splitlines())
    compared = json.loads((tmp_path / "c" / "compare.json").read_text())
    assert compared["controllers"]["Mine"]["rmsd_difference"] is not None
    page = tmp_path / "v.html"
    r = _marc("view", tmp_path / "c" / "bench", "--html", page)
    assert r.returncode == 0, r.stderr
    assert page.stat().st_size > 100_000 and "Mine" in page.read_text()


HOSTILE = '''\
import sys

from marc import EstimatorRecord

CALLS = []


class Exits:
    def reset(self, context):
        pass

    def update(self, obs):
        if obs.k == 7:
            sys.exit(0)
        return 0.0


class Huge:
    def reset(self, context):
        pass

    def update(self, obs):
        return 10**400


class MissingSignal:
    signals = ("nope",)

    def reset(self, context):
        pass

    def update(self, obs):
        return 0.0


class TimeSignal:
    signals = ("t_ns",)
    t_ns = 0.0

    def reset(self, context):
        pass

    def update(self, obs):
        return 0.0


class OddSignal:
    signals = ("a b",)

    def reset(self, context):
        setattr(self, "a b", 0.0)

    def update(self, obs):
        return 0.0


class BadPart:
    u_fb = 0.0

    def reset(self, context):
        self.u_ff = "a"

    def update(self, obs):
        return 0.0


class BadRecord:
    def reset(self, context):
        pass

    def update(self, obs):
        return 0.0

    def estimate(self, obs):
        return EstimatorRecord("a", 0.0, 0.0, 0.0, False, False)


class Counting:
    """Module-level state: each run must start from a freshly executed module."""

    def reset(self, context):
        CALLS.append(1)
        self.gain = 5.0 * len(CALLS)

    def update(self, obs):
        return self.gain * (obs.theta_d - obs.y)
'''


def test_hostile_controllers_fail_alone_with_one_line(tmp_path):
    """sys.exit in a hook, a torque too large for a float, a signal it does not have, a
    command part or an estimate that is not a number, a signal named as the log's time:
    each stops only its own run."""
    (tmp_path / "h.py").write_text(HOSTILE)
    names = ["Exits", "Huge", "MissingSignal", "TimeSignal", "OddSignal", "BadPart",
             "BadRecord"]
    (tmp_path / "h.yaml").write_text(
        "name: h\nduration: 0.2\ncontrollers:\n"
        + "".join(f'  - {{name: {n}, kind: python, entry: "h.py:{n}"}}\n' for n in names)
        + "  - {name: PID}\n")
    r = _marc("run", tmp_path / "h.yaml", "--out", tmp_path / "o")
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    lines = {line.split()[0]: line for line in r.stdout.splitlines()[2:-1]}
    assert "(tick 7): update() raised SystemExit" in lines["Exits"]
    assert "(tick 0): update() returned 1000" in lines["Huge"]
    assert ("signals names 'nope', an attribute the controller does not have"
            in lines["MissingSignal"])
    assert "signals names 't_ns', the name the log gives simulated time" in lines["TimeSignal"]
    assert "signals names 'a b', not a name the log's schema can carry" in lines["OddSignal"]
    assert "u_ff is 'a' (str), not a number" in lines["BadPart"]
    assert "estimate() returned a record whose J is 'a' (str), not a number" in lines["BadRecord"]
    assert "FAILED" not in lines["PID"]


def test_loading_runs_no_user_code_and_a_run_constructs_each_controller_once(tmp_path):
    """The entry file's source is read when the scenario loads and executed when the run is
    built: load_scenario leaves no trace of it; a run executes the file and constructs the
    class once for each controller that names it."""
    import marc
    trace = tmp_path / "trace.txt"
    (tmp_path / "t.py").write_text(
        "import pathlib\n"
        f"TRACE = pathlib.Path({str(trace)!r})\n"
        "TRACE.write_text((TRACE.read_text() if TRACE.exists() else '') + 'module ')\n"
        "class C:\n"
        "    def __init__(self):\n"
        "        TRACE.write_text(TRACE.read_text() + 'init ')\n"
        "    def reset(self, context):\n        pass\n"
        "    def update(self, obs):\n        return 0.0\n")
    (tmp_path / "t.yaml").write_text(
        "name: t\nduration: 0.2\ncontrollers:\n"
        '  - {name: A, kind: python, entry: "t.py:C"}\n'
        '  - {name: B, kind: python, entry: "t.py:C"}\n')
    sc = marc.load_scenario(tmp_path / "t.yaml")
    assert not trace.exists()
    marc.run(sc)
    assert trace.read_text().split() == ["module", "init", "module", "init"]


def test_module_state_does_not_leak_between_runs(tmp_path):
    """The entry file runs afresh for every run, so a module-level counter cannot make two
    identical controllers (or two runs) differ."""
    import marc
    (tmp_path / "h.py").write_text(HOSTILE)
    (tmp_path / "c.yaml").write_text(
        "name: c\nduration: 0.2\ncontrollers:\n"
        '  - {name: A, kind: python, entry: "h.py:Counting"}\n'
        '  - {name: B, kind: python, entry: "h.py:Counting"}\n')
    sc = marc.load_scenario(tmp_path / "c.yaml")
    first, second = marc.run(sc), marc.run(sc)
    assert (first.controllers["A"].rmsd == first.controllers["B"].rmsd
            == second.controllers["A"].rmsd)


def test_sys_exit_at_import_is_an_entry_error(outside):
    (outside / "exits.py").write_text("import sys\nsys.exit(0)\n")
    r = _marc("run", outside / "s.yaml", "--set", 'controllers.Mine.entry="exits.py:C"')
    assert r.returncode == 2
    assert "controllers[1].entry:" in r.stderr and "SystemExit" in r.stderr
