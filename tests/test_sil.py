"""Software in the loop (``kind: external``, docs/reference/sil.md): the C PID and Algorithm I of
examples/sil/ match marc's own through the pipe; every way a program can fail stops only its
run with one line naming the tick, the time and the cause, and the log keeps what was
complete; the program never outlives marc; sweeps start one program per worker."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, ideal, marc_main, rates, run
from marc.config import ScenarioError, from_dict, load
from marc.control import Context, Model, Observation
from marc.control.external import MESSAGE, ExternalController
from marc.control.interface import ControllerError
from marc.registry.entries import resolve_command as resolve
from marc.results import read_log
from marc.results.log_format import rounded as _rounded
from marc.sim.trajectory import SCurve

MARC = [sys.executable, "-m", "marc"]
SIL = REPO / "examples" / "sil"

FAULTY = '''\
"""A marc-sil/1 client that misbehaves as argv says: MODE [TICK]."""
import json, math, os, signal, struct, sys, time

mode, at = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else -1
hello = sys.stdin.buffer.readline()
sys.stderr.write(("hello " + hello.decode()) if mode == "record" else f"faulty {mode}\\n")
sys.stderr.flush()
if mode == "record":
    sys.stderr.write(f"cpus {len(os.sched_getaffinity(0))}\\n")
if mode == "hello-exit":
    sys.exit("faulty: refusing the hello")
if mode == "hello-silent":
    time.sleep(60)
answer = {"hello-json": b"not json\\n",
          "hello-protocol": b'{"protocol": "marc-sil/0", "name": "x"}\\n',
          "hello-name": b'{"protocol": "marc-sil/1"}\\n'}.get(
    mode, b'{"protocol": "marc-sil/1", "name": "faulty"}\\n')
os.write(1, answer)
if mode == "grandchild":                  # a child in its process group, left running
    import subprocess
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    open(sys.argv[3], "w").write(str(child.pid))
if mode == "orphan":                      # ignores marc's end: only PDEATHSIG ends it
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    open(sys.argv[3], "w").write(str(os.getpid()))
    time.sleep(120)
while len(msg := sys.stdin.buffer.read(48)) == 48:
    k, t, y, theta_d, omega_d, alpha_d = struct.unpack("<Q5d", msg)
    if mode == "record":
        sys.stderr.write(f"{k} {t!r} {y!r} {theta_d!r} {omega_d!r} {alpha_d!r}\\n")
    if k == at:
        if mode == "hang":
            time.sleep(60)
        if mode == "short":
            os.write(1, b"abc")
            sys.exit(0)
        if mode == "nan":
            os.write(1, struct.pack("<d", math.nan))
            continue
        if mode == "die":
            sys.stderr.write(f"faulty: dying at tick {k}\\n")
            sys.stderr.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        if mode == "exit":
            sys.exit(3)
    os.write(1, struct.pack("<d", 0.5 * (theta_d - y)))
    if mode == "sixteen":
        os.write(1, struct.pack("<d", 0.0))           # a second answer: out of step
if mode == "linger":
    time.sleep(60)
sys.exit(4 if mode == "status" else 0)
'''


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """examples/sil/ copied into a temporary folder and built there with its Makefile."""
    if shutil.which("cc") is None or shutil.which("make") is None:
        if os.environ.get("CI"):
            pytest.fail("no cc or make: .ci/run installs them (Debian gcc, make)")
        pytest.skip("no C compiler (cc) or make")
    folder = tmp_path_factory.mktemp("sil")
    for name in ("Makefile", "sil.h", "control.h", "pid_ctrl.c", "alg1_ctrl.c", "client.py",
                 "sil_bench.yaml"):
        shutil.copy(SIL / name, folder / name)
    r = subprocess.run(["make", "-C", str(folder)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "warning" not in r.stderr, r.stderr
    return folder


@pytest.fixture
def faulty(tmp_path) -> Path:
    (tmp_path / "faulty.py").write_text(FAULTY)
    return tmp_path


def _scenario(folder: Path, *controllers: dict, **top) -> object:
    data = {"name": "sil", "duration": 0.2, "plant": {"kind": "ideal"},
            "controllers": [{"name": "PID", "kind": "pid"}, *controllers], **top}
    return from_dict(data, folder)


def _faulty(mode: str, at: int = -1, timeout: float = 0.5, name: str = "X") -> dict:
    return {"name": name, "kind": "external", "timeout": timeout,
            "command": [sys.executable, "faulty.py", mode, str(at)]}


# -- the examples match marc's own -----------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("plant", ["bench", "ideal"])
def test_the_c_pid_and_algorithm_i_match_marcs_own(built, tmp_path, plant):
    """Through the pipe, the C programs give marc's own PID and I: the angle of the same
    run differs by less than 1e-9 rad RMS (the PID to the bit, I to rounding)."""
    out = tmp_path / plant
    r = marc_main("run", built / "sil_bench.yaml", "--plant", plant, "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    log = read_log(out / "run.mcap")
    summary = json.loads((out / "summary.json").read_text())["controllers"]
    for ours, theirs in (("PID", "C-PID"), ("I", "C-I")):
        d = log[ours]["theta1"] - log[theirs]["theta1"]
        assert len(d) == 10000
        assert math.sqrt(np.mean(d**2)) < 1e-9, (ours, float(np.abs(d).max()))
        assert abs(summary[ours]["rmsd"] - summary[theirs]["rmsd"]) < 1e-9
        assert np.array_equal(log[ours]["theta_d"], log[theirs]["theta_d"])
    assert np.array_equal(log["PID"]["u"], log["C-PID"]["u"])
    assert summary["Python-PD"]["rmsd"] < 0.01                       # the few-line client
    assert (out / "C-PID.stderr").read_text() == ""                  # said nothing
    r = marc_main("check", built / "sil_bench.yaml")
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_c_algorithm_i_refuses_a_timing_it_cannot_run(built, tmp_path):
    sc = _scenario(built, {"name": "C-I", "kind": "external", "command": ["./build/alg1_ctrl"]},
                   timing={"Tu": 4e-4, "Ty": 8e-4, "Tr": 1.6e-3, "T_rls": 4.8e-3})
    error = run(sc, tmp_path / "o").controllers["C-I"].error
    assert error == ("t = 0.0000 s (tick 0): bad hello: the program exited with status 2 after "
                     "0 bytes of its hello; its stderr ends: '" + str(built / "build" /
                     "alg1_ctrl") + ": needs Ty = Tu and Tr = 2 Tu (got Tu 0.0004, Ty 0.0008, "
                     "Tr 0.0016 s)'")


# -- the protocol as marc speaks it ----------------------------------------------------

def test_the_hello_and_the_messages_are_as_documented(faulty, tmp_path):
    """The hello carries the context and the trajectory (exact floats); the program runs on
    one CPU; with Ty = 3 Tu a message comes every third tick, with the tick's own t, y and
    reference."""
    sc = _scenario(faulty, _faulty("record"), duration=0.12,
                   timing={"Tu": 4e-4, "Ty": 1.2e-3, "Tr": 2.4e-3, "T_rls": 4.8e-3},
                   trajectory={"start_deg": 10, "amplitude_deg": -45, "move_time": 0.5,
                               "dwell": 0.1})
    out = tmp_path / "o"
    summary = run(sc, out)
    assert summary.controllers["X"].ticks == 300
    lines = (out / "X.stderr").read_text().splitlines()
    assert lines[0].startswith("hello {") and lines[0].endswith("}")
    hello = json.loads(lines[0][len("hello "):])
    assert hello == {"protocol": "marc-sil/1", "Tu": 4e-4, "Ty": 1.2e-3, "Tr": 2.4e-3,
                     "T_rls": 4.8e-3, "nominal": {"J": 20e-4, "D": 10e-3, "U": 10e-2},
                     "torque_limit": 2 * 15.27, "seed": 0,
                     "trajectory": {"profile": "quintic", "start": math.radians(10),
                                    "amplitude": math.radians(-45), "move_time": 0.5,
                                    "dwell": 0.1}}
    assert lines[1] == "cpus 1"                       # on marc's CPU: see docs/reference/sil.md
    rows = [line.split() for line in lines[2:]]
    log = read_log(out / "run.mcap")["X"]
    ks = [int(r[0]) for r in rows]
    assert ks == list(range(0, 300, 3))
    for r in rows:
        k = int(r[0])
        assert float(r[1]) == k * 4e-4
        # the program got the doubles; the log keeps them to 21 significant bits
        assert _rounded(np.array([float(v) for v in r[2:]])).tolist() == [
            log[f][k] for f in ("y", "theta_d", "omega_d", "alpha_d")]
    assert np.all(log["u"][1:3] == log["u"][0])                 # held between samples


def test_the_controller_runs_outside_a_scenario(faulty):
    """ExternalController in code: reset starts the program, close ends it (status 0)."""
    program = resolve([sys.executable, "faulty.py", "plain"], faulty)
    ctrl = ExternalController(program, timeout=2.0)
    ctrl.reset(Context(4e-4, 4e-4, 8e-4, 4e-3, Model(2e-3, 1e-2, 0.1), 30.54, 0))
    obs = Observation(4e-4, lambda t: None)
    obs._th, obs._om, obs._al = [0.3], [0.0], [0.0]
    obs.k, obs.y, obs.fresh, obs.theta_d = 0, 0.1, True, 0.3
    assert ctrl.update(obs) == 0.5 * (0.3 - 0.1) and ctrl.name == "faulty"
    proc = ctrl._proc
    ctrl.close()
    assert proc.returncode == 0 and ctrl._proc is None
    assert MESSAGE.size == 48


# -- failures --------------------------------------------------------------------------

FAILURES = [
    ("hang", 100, r"t = 0.0400 s \(tick 100\): no answer within 0.5 s"),
    ("short", 100, r"t = 0.0400 s \(tick 100\): short read: the program exited with status 0 "
                   r"after 3 of the 8 bytes of its answer"),
    ("nan", 100, r"t = 0.0400 s \(tick 100\): the program answered u = nan, not a finite "
                 r"torque"),
    ("die", 100, r"t = 0.0400 s \(tick 100\): the program was killed by signal 9 \(SIGKILL\) "
                 r"instead of answering; its stderr ends: 'faulty: dying at tick 100'$"),
    ("exit", 100, r"t = 0.0400 s \(tick 100\): the program exited with status 3 instead of "
                  r"answering"),
    ("hello-json", -1, r"t = 0.0000 s \(tick 0\): bad hello: b'not json\\n' is not one line "
                       r"of JSON"),
    ("hello-protocol", -1, r"t = 0.0000 s \(tick 0\): bad hello: b'{\"protocol\": "
                           r"\"marc-sil/0\", \"name\": \"x\"}\\n' does not say \"protocol\": "
                           r"\"marc-sil/1\""),
    ("hello-name", -1, r"t = 0.0000 s \(tick 0\): bad hello: .* has no \"name\" string"),
    ("hello-exit", -1, r"t = 0.0000 s \(tick 0\): bad hello: the program exited with status 1 "
                       r"after 0 bytes of its hello; its stderr ends: 'faulty: refusing the "
                       r"hello'$"),
    ("hello-silent", -1, r"t = 0.0000 s \(tick 0\): bad hello: no answer within 0.5 s \(the "
                         r"program was not answering the hello\)"),
    ("linger", -1, r"t = 0.1996 s \(tick 499\): after the last message the program did not "
                   r"exit within 0.5 s of marc closing its stdin"),
    ("status", -1, r"t = 0.1996 s \(tick 499\): after the last message the program exited "
                   r"with status 4"),
    ("sixteen", -1, r"t = 0.1996 s \(tick 499\): the program wrote \d+ bytes beyond its "
                    r"answers \(each answer is 8 bytes: one float64\)"),
]
"""Mode of the faulty program, the tick it fails at, and the start of the line (then its
stderr's last line, ``faulty MODE`` unless the pattern ends with ``$``)."""


@pytest.mark.parametrize("mode, at, message", FAILURES, ids=[f[0] for f in FAILURES])
def test_a_failing_program_stops_its_run_only(faulty, tmp_path, mode, at, message):
    """One line with the tick, the time and the cause; the log holds the ticks before the
    failing one; the other controller runs; the program is gone; its stderr is kept."""
    import re
    out = tmp_path / "o"
    start = time.monotonic()
    summary = run(_scenario(faulty, _faulty(mode, at)), out)
    assert time.monotonic() - start < 15
    error = summary.controllers["X"].error
    if not message.endswith("$"):
        message += re.escape(f"; its stderr ends: 'faulty {mode}'") + "$"
    assert re.match(message, error), error
    assert "\n" not in error
    assert summary.controllers["PID"].ticks == 500
    log = read_log(out / "run.mcap")
    ticks = at if at >= 0 else (0 if mode.startswith("hello") else 500)
    assert len(log.get("X", {}).get("t", ())) == ticks
    assert (out / "X.stderr").read_text().startswith(f"faulty {mode}\n")
    assert _faulty_processes(faulty) == []


def _faulty_processes(folder: Path) -> list[int]:
    """Pids of running faulty.py programs started in ``folder``."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            cmd = (proc / "cmdline").read_bytes().split(b"\0")
            cwd = os.readlink(proc / "cwd")
        except OSError:
            continue
        if (b"faulty.py" in cmd and cwd == str(folder)
                and (proc / "stat").read_text().split()[2] != "Z"):
            pids.append(int(proc.name))
    return pids


def test_the_cli_prints_the_failure_and_exits_1(faulty, tmp_path):
    (faulty / "s.yaml").write_text(textwrap.dedent(f"""\
        name: s
        duration: 0.2
        plant: {{kind: ideal}}
        controllers:
          - {{name: PID}}
          - {{name: X, kind: external, command: [{sys.executable}, faulty.py, nan, "7"]}}
        """))
    r = marc_main("run", faulty / "s.yaml", "--out", tmp_path / "o")
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert ("X          FAILED: t = 0.0028 s (tick 7): the program answered u = nan, not a "
            "finite torque") in r.stdout


@pytest.mark.parametrize("command, message", [
    (["./no_such_program"], r"controllers\[1\]\.command: \./no_such_program: no such file "
                            r"\(.*/no_such_program; build it first\)"),
    (["./faulty.py"], r"controllers\[1\]\.command: \./faulty\.py: .*/faulty\.py is not an "
                      r"executable file"),
    (["no-such-program-xyz"], r"controllers\[1\]\.command: no-such-program-xyz: not found in "
                              r"PATH"),
    ([], r"controllers\[1\]\.command: \[\] is not a list of strings"),
])
def test_a_missing_or_non_executable_command_exits_2_at_load(faulty, tmp_path, command, message):
    (faulty / "s.yaml").write_text(json.dumps({
        "name": "s", "controllers": [{"name": "PID"},
                                     {"name": "X", "kind": "external", "command": command}]}))
    with pytest.raises(ScenarioError, match=message):
        load(faulty / "s.yaml")
    r = marc_main("run", faulty / "s.yaml", "--out", tmp_path / "o")
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_the_program_never_outlives_marc(faulty, tmp_path):
    """SIGKILL of marc mid-run: the program, which ignores end of file and SIGTERM, is
    killed by the kernel (PR_SET_PDEATHSIG)."""
    pid_file = tmp_path / "pid"
    (faulty / "s.yaml").write_text(json.dumps({
        "name": "s", "duration": 1.0, "controllers": [
            {"name": "X", "kind": "external", "timeout": 60.0,
             "command": [sys.executable, "faulty.py", "orphan", "0", str(pid_file)]}]}))
    marc = subprocess.Popen([*MARC, "run", str(faulty / "s.yaml"), "--out", str(tmp_path / "o")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < deadline:
            time.sleep(0.05)
        child = int(pid_file.read_text())
        assert _faulty_processes(faulty) == [child]
        marc.send_signal(signal.SIGKILL)
        marc.wait(10)
        deadline = time.monotonic() + 10
        while _faulty_processes(faulty) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert _faulty_processes(faulty) == []
    finally:
        if marc.poll() is None:
            marc.kill()


def test_close_is_called_after_the_run_and_its_failure_counts(tmp_path):
    """The interface's close(): called once after a finished or a stopped run; what it
    raises after a finished run stops the run, after a stopped one it is ignored."""
    from marc.config import PlantConfig
    from marc.sim.scheduler import simulate

    class Closing:
        def __init__(self, fail_at=None, close_fails=False):
            self.fail_at, self.close_fails, self.closed = fail_at, close_fails, 0

        def reset(self, context):
            assert isinstance(context.trajectory, SCurve)

        def update(self, obs):
            if obs.k == self.fail_at:
                raise RuntimeError("update fails")
            return 0.0

        def close(self):
            self.closed += 1
            if self.close_fails:
                raise OSError("close fails")

    plant = ideal(PlantConfig(kind="ideal"), 4e-4)
    ok = Closing()
    assert simulate(plant, ok, SCurve(), rates(), 10).ticks == 10 and ok.closed == 1
    stopped = Closing(fail_at=3, close_fails=True)
    with pytest.raises(ControllerError, match=r"tick 3\): update\(\) raised RuntimeError"):
        simulate(plant, stopped, SCurve(), rates(), 10)
    assert stopped.closed == 1
    failing = Closing(close_fails=True)
    with pytest.raises(ControllerError, match=r"^t = 0.0040 s \(tick 10\): after the last tick, "
                                              r"close\(\) raised OSError: close fails$"):
        simulate(plant, failing, SCurve(), rates(), 10)


# -- sweeps ----------------------------------------------------------------------------

@pytest.mark.slow
def test_a_sweep_starts_a_program_in_each_local_worker(built, tmp_path):
    """Two workers, each running its points' C-PID: the numbers are marc's PID's."""
    from marc.sweep import load_sweep, run_sweep
    (built / "sw.yaml").write_text("name: sw\nbase: sil_bench.yaml\nset: {duration: 0.4}\n"
                                   "controllers: [PID, C-PID]\n"
                                   "axes: {plant.coulomb: [0.0, 0.01, 0.02, 0.03]}\n")
    sweep = load_sweep(built / "sw.yaml")
    run_sweep(sweep, tmp_path / "sw", workers=2, progress=False)
    rows = [line.split(",") for line in (tmp_path / "sw" / "results.csv").read_text().splitlines()]
    header, rows = rows[0], rows[1:]
    col = {name: header.index(name) for name in ("controller", "rmsd", "error", "point")}
    assert len(rows) == 8 and not any(r[col["error"]] for r in rows)
    by_point: dict[str, dict[str, float]] = {}
    for r in rows:
        by_point.setdefault(r[col["point"]], {})[r[col["controller"]]] = float(r[col["rmsd"]])
    assert all(p["PID"] == p["C-PID"] for p in by_point.values()), by_point
    assert len({p["PID"] for p in by_point.values()}) == 4


def test_the_sweep_identity_follows_the_program(built):
    from marc.sweep import load_sweep
    (built / "sw1.yaml").write_text("name: sw1\nbase: sil_bench.yaml\ncontrollers: [C-PID]\n")
    before = load_sweep(built / "sw1.yaml").points()[0].id
    program = built / "build" / "pid_ctrl"
    data = program.read_bytes()
    try:
        program.write_bytes(data + b"\0")
        after = load_sweep(built / "sw1.yaml").points()[0].id
    finally:
        program.write_bytes(data)
    assert before != after


def test_the_python_client_is_a_few_lines():
    text = (SIL / "client.py").read_text()
    code = [line for line in text.split('"""')[2].splitlines() if line.strip()]
    assert len(code) <= 20
    assert "import marc" not in text and "from marc" not in text
    assert struct.calcsize("<Q5d") == 48


@pytest.mark.slow
def test_the_benchmark_times_the_round_trip(built, tmp_path):
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / "loop.py"), "--sil",
                        str(built / "build" / "pid_ctrl"), "--ticks", "20", "--repeat", "1"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[1].split() == ["plant", "substeps", "in-process", "external", "overhead",
                                "target"]
    assert [line.split()[:2] for line in lines[2:]] == [["bench", "4"], ["ideal", "4"],
                                                        ["bench", "1"], ["ideal", "1"]]


def test_children_the_program_leaves_in_its_group_end_with_it(faulty, tmp_path):
    """A child the program starts (in the program's own process group) is killed at the
    end of the run, not left to PID 1."""
    pid_file = tmp_path / "child.pid"
    sc = _scenario(faulty, {"name": "X", "kind": "external", "timeout": 0.5,
                            "command": [sys.executable, "faulty.py", "grandchild", "-1",
                                        str(pid_file)]})
    summary = run(sc, tmp_path / "o")
    assert summary.controllers["X"].ticks == 500
    child = int(pid_file.read_text())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{child}/stat").read_text().split()[2]
        except OSError:
            break
        if state == "Z":
            break
        time.sleep(0.05)
    else:
        pytest.fail(f"the program's child {child} outlived the run")


def test_marc_is_held_on_the_programs_cpu_only_while_it_runs(faulty, tmp_path):
    """marc's thread shares the program's one CPU for the run (a round trip across cores
    costs tens of microseconds) and gets its own affinity back afterwards, also after a
    failure."""
    before = os.sched_getaffinity(0)
    run(_scenario(faulty, _faulty("record", name="X"), _faulty("nan", 50, name="Y")),
        tmp_path / "o")
    assert os.sched_getaffinity(0) == before
