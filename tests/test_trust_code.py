"""User code that misbehaves (issue 24): a controller's thread, ``os._exit``, a fork, a
program's child that leaves its session. Each attack runs the ``marc`` command in a
subprocess, as a user would, and checks that marc ends, says what happened in one line and
leaves no process behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from conftest import REPO, marc_main
from marc.system import isolate, supervise
from marc.system.process import _parents

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="process supervision is Linux's")

MARC = [sys.executable, "-m", "marc"]

CONTROLLERS = '''\
import os
import threading
import time


class Thread:
    """Starts a thread that never ends (a logger, a socket, a plot window)."""

    def reset(self, context):
        threading.Thread(target=time.sleep, args=(3600,), name="user").start()

    def update(self, obs):
        return 2.0 * (obs.theta_d - obs.y)


class ExitInUpdate:
    def reset(self, context):
        pass

    def update(self, obs):
        if obs.k == 50:
            os._exit(0)
        return 0.0


class ExitInConstructor:
    def __init__(self):
        os._exit(7)

    def reset(self, context):
        pass

    def update(self, obs):
        return 0.0


class Fork:
    """Forks in reset(); both copies return into marc."""

    def reset(self, context):
        os.fork()

    def update(self, obs):
        return 2.0 * (obs.theta_d - obs.y)


class Deaf:
    """Ignores Ctrl-C: update() sleeps on through every KeyboardInterrupt."""

    def reset(self, context):
        threading.Thread(target=time.sleep, args=(3600,), name="user").start()

    def update(self, obs):
        if obs.k == 10:
            print("deaf: sleeping", flush=True)
            while True:
                try:
                    time.sleep(3600)
                except BaseException:
                    pass
        return 0.0
'''


def _marc(*args, cwd=None, timeout=120):
    return subprocess.run([*MARC, *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or REPO, timeout=timeout)


def _scenario(folder, cls, name=None, duration=0.2, extra=""):
    path = folder / f"{name or cls}.yaml"
    path.write_text(textwrap.dedent(f"""\
        name: {name or cls}
        duration: {duration}
        plant: {{kind: ideal}}
        controllers:
          - {{name: M, kind: python, entry: "c.py:{cls}"}}
        expect:
          - {{metric: M.rmsd, max: 1.0}}
        """) + extra)
    return path


@pytest.fixture
def lab(tmp_path):
    (tmp_path / "c.py").write_text(CONTROLLERS)
    return tmp_path


def _sweep(folder, base, name="sw"):
    path = folder / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {base.name}\naxes:\n  plant.J: [0.002, 0.003]\n")
    return path


# -- failure 1: a user's thread -----------------------------------------------------------

@pytest.mark.slow
def test_a_thread_that_never_ends_does_not_hang_run_check_or_a_sweep(lab):
    s = _scenario(lab, "Thread")
    r = _marc("run", s, "--out", lab / "o", timeout=60)
    assert r.returncode == 0 and "wrote" in r.stdout, r.stderr
    r = _marc("check", s, timeout=60)
    assert r.returncode == 0 and "ok   " in r.stdout, r.stderr
    for workers in ("2", "1"):
        out = lab / f"sw{workers}"
        r = _marc("sweep", _sweep(lab, s), "--workers", workers, "--out", out, timeout=60)
        assert r.returncode == 0, r.stderr
        assert len((out / "results.csv").read_text().splitlines()) == 3


@pytest.mark.slow
def test_ctrl_c_ends_a_run_whose_controller_ignores_it_with_one_line(lab):
    """update() swallows every KeyboardInterrupt and a thread of its own lives on: the
    supervisor passes Ctrl-C on, then kills the run after its grace period."""
    s = _scenario(lab, "Deaf", duration=2.0)
    proc = subprocess.Popen([*MARC, "run", str(s), "--out", str(lab / "o")], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert proc.stdout.readline().strip() == "deaf: sleeping"
        os.killpg(proc.pid, signal.SIGINT)               # what a terminal's Ctrl-C does
        out, err = proc.communicate(timeout=60)
    except BaseException:                                # leave nothing running
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == [err.strip()] and "Traceback" not in err
    assert err.startswith("marc: interrupted (it did not stop within")
    assert not (lab / "o").exists()
    with pytest.raises(ProcessLookupError):              # the whole group is gone
        os.killpg(proc.pid, 0)


def test_ctrl_c_ends_a_sweep_whose_points_leave_threads(lab):
    s = _scenario(lab, "Deaf", duration=2.0)
    proc = subprocess.Popen([*MARC, "sweep", str(_sweep(lab, s)), "--workers", "2", "--out",
                             str(lab / "o")], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        proc.stdout.readline()                           # "sweep sw: ..."
        assert "deaf: sleeping" in proc.stdout.readline()    # (two points may print at once)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    except BaseException:                                # leave nothing running
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "run the same command again to resume" in err
    time.sleep(0.5)
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)


# -- failure 2: os._exit, a fork -------------------------------------------------------------

@pytest.mark.slow
def test_os_exit_in_update_fails_check_run_and_sweep_naming_the_controller(lab):
    s = _scenario(lab, "ExitInUpdate")
    for command in (("check", s), ("run", s, "--out", lab / "o")):
        r = _marc(*command)
        assert r.returncode == 1, (command, r.stdout, r.stderr)
        line, = r.stderr.strip().splitlines()
        assert line.startswith(f"marc: error: marc {command[0]}: ")
        assert "exited with status 0" in line
        assert "while running controller M of ExitInUpdate" in line
        assert "ok   " not in r.stdout
    assert not (lab / "o").exists()                      # no run folder reported or made
    for workers in ("1", "2"):
        out = lab / f"sw{workers}"
        r = _marc("sweep", _sweep(lab, s), "--workers", workers, "--out", out)
        assert r.returncode == 1 and "2 rows (2 failed)" in r.stdout, r.stderr
        rows = [json.loads(line)["rows"][0] for line in
                (out / "points.jsonl").read_text().splitlines()]
        assert all("exited with status 0" in row["error"]
                   and "running controller M" in row["error"] for row in rows)


def test_os_exit_in_a_constructor_is_a_failure_naming_it(lab):
    r = _marc("run", _scenario(lab, "ExitInConstructor"), "--out", lab / "o")
    assert r.returncode == 1
    line, = r.stderr.strip().splitlines()
    assert "exited with status 7" in line and "constructing controllers[0] (M)" in line


def test_a_forking_controller_gives_one_run_and_a_folder_that_exists(lab):
    r = _marc("run", _scenario(lab, "Fork"), "--out", lab / "o")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("wrote") == 1 and r.stdout.count("\nM ") == 1, r.stdout
    summary = json.loads((lab / "o" / "summary.json").read_text())
    assert summary["controllers"]["M"]["ticks"] == 500
    r = _marc("check", _scenario(lab, "Fork"))
    assert r.returncode == 0 and r.stdout.count("ok   ") == 1, r.stdout


def test_call_returns_the_value_or_says_how_the_child_ended():
    assert isolate.call(sum, [1, 2, 3]) == 6
    with pytest.raises(ZeroDivisionError):
        isolate.call(lambda: 1 / 0)
    with pytest.raises(supervise.Ended, match="exited with status 3 before finishing"):
        isolate.call(os._exit, 3)
    with pytest.raises(supervise.Ended, match=r"killed by signal 9 \(SIGKILL\)"):
        isolate.call(lambda: os.kill(os.getpid(), signal.SIGKILL))


# -- failure 4: a program's child that calls setsid() ---------------------------------------

SETSID_PROGRAM = '''\
import json, os, struct, sys, time
hello = json.loads(sys.stdin.buffer.readline())
pid = os.fork()
if pid == 0:                                  # the grandchild leaves the session and lives on
    os.setsid()
    os.closerange(0, 3)
    time.sleep(600)
    os._exit(0)
with open(sys.argv[1], "w") as f:
    f.write(str(pid))
if len(sys.argv) > 2:
    time.sleep(600)                           # hold marc in the hello
os.write(1, b'{"protocol": "marc-sil/1", "name": "setsid"}\\n')
while len(msg := sys.stdin.buffer.read(48)) == 48:
    os.write(1, struct.pack("<d", 0.0))
'''


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _sil_scenario(folder, *args, timeout=1.0):
    (folder / "setsid.py").write_text(SETSID_PROGRAM)
    path = folder / "sil.yaml"
    command = json.dumps([sys.executable, "setsid.py", *args])
    path.write_text(f"name: sil\nduration: 0.2\nplant: {{kind: ideal}}\ncontrollers:\n"
                    f"  - {{name: S, kind: external, command: {command}, timeout: {timeout}}}\n")
    return path


def test_a_programs_setsid_child_does_not_outlive_marc(tmp_path):
    r = _marc("run", _sil_scenario(tmp_path, "pid"), "--out", tmp_path / "o")
    assert r.returncode == 0, r.stderr
    grandchild = int((tmp_path / "pid").read_text())
    alive = _alive(grandchild)
    if alive:
        os.kill(grandchild, signal.SIGKILL)
    assert not alive


def test_what_a_sigkilled_marc_leaves_behind_is_only_the_setsid_child(tmp_path):
    """The limit docs/reference/sil.md states: SIGKILL of marc ends marc's own child and
    the program (their parent-death signal), not a program's child that left the session."""
    proc = subprocess.Popen([*MARC, "run", str(_sil_scenario(tmp_path, "pid", "hold",
                                                             timeout=60)),
                             "--out", str(tmp_path / "o")], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 60
    while not (tmp_path / "pid").exists() or not (tmp_path / "pid").read_text():
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    grandchild = int((tmp_path / "pid").read_text())
    ours = [p for p, _ in _parents() if p != proc.pid
            and _session(p) == proc.pid]                # marc's child and the program
    proc.kill()
    proc.wait()
    time.sleep(0.5)
    survivors = [p for p in ours if _alive(p)]
    alive = _alive(grandchild)
    for p in survivors + [grandchild] * alive:
        os.kill(p, signal.SIGKILL)
    assert len(ours) >= 2 and survivors == []
    assert alive                                          # the documented limit


def _session(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return int(f.read().rsplit(")", 1)[1].split()[3])
    except (OSError, ValueError, IndexError):
        return -1


# -- weak: a timeout for Python controllers ---------------------------------------------------

STALLING = '''\
import time


class Sleeps:
    def reset(self, context):
        pass

    def update(self, obs):
        if obs.k == 30:
            time.sleep(3600)
        return 0.0


class Spins:
    """A loop that swallows every Exception."""

    def reset(self, context):
        pass

    def estimate(self, obs):
        while obs.k == 40:
            try:
                pass
            except Exception:
                pass
        return None

    def update(self, obs):
        return 0.0


class SlowReset:
    def reset(self, context):
        time.sleep(3600)

    def update(self, obs):
        return 0.0


class Deaf:
    """Swallows even the watchdog's interruption."""

    def reset(self, context):
        pass

    def update(self, obs):
        while obs.k == 10:
            try:
                time.sleep(3600)
            except BaseException:
                pass
        return 0.0
'''


def _stalling(folder, *names, timeout=0.5):
    (folder / "st.py").write_text(STALLING)
    path = folder / "st.yaml"
    path.write_text("name: st\nduration: 0.2\nplant: {kind: ideal}\ncontrollers:\n"
                    + "".join(f'  - {{name: {n}, kind: python, entry: "st.py:{n}", '
                              f'timeout: {timeout}}}\n' for n in names)
                    + "  - {name: PID}\n")
    return path


def test_a_stalled_controller_fails_alone_naming_the_call_in_process(tmp_path):
    """In-process (marc.run, no supervisor): the watchdog interrupts sleep, a loop that
    swallows Exception, and reset(); the other controllers run on."""
    import marc
    sc = marc.load_scenario(_stalling(tmp_path, "Sleeps", "Spins", "SlowReset"))
    summary = marc.run(sc)
    c = summary.controllers
    assert c["Sleeps"].failure == ("t = 0.0120 s (tick 30): update() did not return within "
                                 "0.5 s (the controller's timeout)")
    assert c["Spins"].failure.startswith("t = 0.0160 s (tick 40): estimate() did not return")
    assert c["SlowReset"].failure.startswith("t = 0.0000 s (tick 0): reset() did not return")
    assert c["PID"].ticks == 500


@pytest.mark.slow
def test_a_controller_that_swallows_the_interruption_ends_its_process_and_is_named(tmp_path):
    s = _stalling(tmp_path, "Deaf")
    r = _marc("run", s, "--out", tmp_path / "o", timeout=60)
    assert r.returncode == 1
    line, = r.stderr.strip().splitlines()
    assert ("update() did not return within 0.5 s (the controller's timeout); it did not stop "
            "when interrupted, so its process was ended (while running controller Deaf of st)"
            in line)
    (tmp_path / "sw.yaml").write_text("name: sw\nbase: st.yaml\nseeds: [1, 2]\n")
    r = _marc("sweep", tmp_path / "sw.yaml", "--workers", "2", "--out", tmp_path / "sw",
              timeout=60)
    assert r.returncode == 1 and "4 rows (4 failed)" in r.stdout, r.stderr   # the point ends
    rows = [row for line in (tmp_path / "sw" / "points.jsonl").read_text().splitlines()
            for row in json.loads(line)["rows"]]
    assert all("update() did not return within 0.5 s" in row["error"]
               and "while running controller Deaf of st" in row["error"] for row in rows)


# -- weak: state in a neighbour module ----------------------------------------------------------

COUNTED = '''\
import counter


class Counted:
    """Its gain grows with every run that shares the neighbour's state."""

    def reset(self, context):
        counter.CALLS.append(1)
        self.gain = 5.0 * len(counter.CALLS)

    def update(self, obs):
        import lazy                                  # a neighbour imported in a method
        return lazy.scale(self.gain) * (obs.theta_d - obs.y)
'''


def _counted(folder):
    (folder / "counter.py").write_text("CALLS = []\n")
    (folder / "lazy.py").write_text("def scale(g):\n    return g\n")
    (folder / "n.py").write_text(COUNTED)
    path = folder / "n.yaml"
    path.write_text("name: n\nduration: 0.2\nplant: {kind: ideal}\ncontrollers:\n"
                    '  - {name: A, kind: python, entry: "n.py:Counted"}\n'
                    '  - {name: B, kind: python, entry: "n.py:Counted"}\n'
                    "variants:\n  - {name: one, set: {seed: 0}}\n"
                    "  - {name: two, set: {seed: 0}}\n")
    return path


def test_neighbour_state_does_not_leak_across_controllers_variants_or_runs(tmp_path):
    import marc
    sc = marc.load_scenario(_counted(tmp_path))
    first, second = marc.run(sc), marc.run(sc)
    rmsd = {(run, v, c): s.controllers[c].rmsd for run, summary in enumerate((first, second))
            for v, s in summary.variants.items() for c in "AB"}
    assert len(set(rmsd.values())) == 1, rmsd


@pytest.mark.slow
def test_sweep_results_do_not_depend_on_the_worker_count(tmp_path):
    _counted(tmp_path)
    text = (tmp_path / "n.yaml").read_text()
    (tmp_path / "n.yaml").write_text(text[:text.index("variants:")])
    (tmp_path / "sw.yaml").write_text("name: sw\nbase: n.yaml\nseeds: [1, 2, 3]\n")
    tables = []
    for workers in ("1", "2"):
        r = _marc("sweep", tmp_path / "sw.yaml", "--workers", workers, "--out",
                  tmp_path / workers)
        assert r.returncode == 0, r.stderr
        rows = [row for line in (tmp_path / workers / "points.jsonl").read_text().splitlines()
                for row in json.loads(line)["rows"]]
        tables.append(sorted((row["seed"], row["controller"], row["rmsd"]) for row in rows))
    assert tables[0] == tables[1]
    assert len({rmsd for _, _, rmsd in tables[0]}) == 1     # the seed moves nothing here


# -- weak: messages that named the wrong cause --------------------------------------------------

HELLO = '''\
import json, os, struct, sys, time
json.loads(sys.stdin.buffer.readline())
os.write(1, b'{"protocol": "marc-sil/1", "name": "p"}\\n')
'''

PROGRAMS = {
    "closes_stdin": HELLO + "os.close(0)\ntime.sleep(30)\n",
    "surplus": HELLO + ("while len(sys.stdin.buffer.read(48)) == 48:\n"
                        "    os.write(1, struct.pack('<d', 0.0))\n"
                        "sys.stdout.buffer.write(bytes(1 << 20))\n"),
}


def _program_run(folder, name, source, first_line=None):
    script = folder / f"{name}.py"
    script.write_text((first_line or "") + source)
    script.chmod(0o755)
    command = ([f"./{name}.py"] if first_line else [sys.executable, f"{name}.py"])
    path = folder / f"{name}.yaml"
    path.write_text(f"name: {name}\nduration: 0.2\nplant: {{kind: ideal}}\ncontrollers:\n"
                    f"  - {{name: P, kind: external, command: {json.dumps(command)}, "
                    f"timeout: 0.5}}\n")
    import marc
    return marc.run(marc.load_scenario(path)).controllers["P"].failure


def test_a_program_that_closes_its_stdin_is_not_said_to_close_its_stdout(tmp_path):
    error = _program_run(tmp_path, "closes_stdin", PROGRAMS["closes_stdin"])
    assert ("the program closed its stdin before reading its message" in error
            or "no answer within 0.5 s (it closed its stdin)" in error), error


def test_a_missing_shebang_interpreter_is_named(tmp_path):
    error = _program_run(tmp_path, "shebang", HELLO, first_line="#!/nonexistent/python9\n")
    assert "its interpreter /nonexistent/python9 does not exist" in error, error


def test_a_program_blocked_writing_surplus_bytes_is_said_to_write_them(tmp_path):
    error = _program_run(tmp_path, "surplus", PROGRAMS["surplus"])
    assert f"the program wrote {1 << 20} bytes beyond its answers" in error, error


def test_a_constructor_without_params_is_blamed_not_its_params(tmp_path):
    import marc
    from marc.config import ScenarioError
    (tmp_path / "k.py").write_text("class K:\n    def __init__(self):\n"
                                   "        raise ValueError('no sensor')\n"
                                   "    def reset(self, c):\n        pass\n"
                                   "    def update(self, o):\n        return 0.0\n")
    (tmp_path / "k.yaml").write_text('name: k\ncontrollers:\n'
                                     '  - {name: K, kind: python, entry: "k.py:K"}\n')
    with pytest.raises(ScenarioError) as e:
        marc.run(marc.load_scenario(tmp_path / "k.yaml"))
    assert str(e.value) == ("controllers[0]: its constructor K() raised ValueError: no sensor "
                            "(it was given no params)")


def test_a_controller_that_closes_fd_1_names_stdout(lab):
    (lab / "c.py").write_text(CONTROLLERS + "\n\nclass CloseOut:\n"
                              "    def reset(self, context):\n        os.close(1)\n\n"
                              "    def update(self, obs):\n        return 0.0\n")
    r = _marc("run", _scenario(lab, "CloseOut"), "--out", lab / "o")
    assert r.returncode == 1
    assert r.stderr.strip() == ("marc: error: stdout: Bad file descriptor (closed while marc "
                                "ran: by a controller's code?)")


# -- weak: the program's stderr ---------------------------------------------------------------

def test_a_programs_stderr_keeps_its_last_mebibyte(tmp_path):
    import marc
    from marc.control.external import STDERR_KEEP
    chatty = HELLO + ("n = 0\n"
                      "while len(sys.stdin.buffer.read(48)) == 48:\n"
                      "    n += 1\n"
                      "    sys.stderr.write(f'line {n} ' + 'x' * 20000 + '\\n')\n"
                      "    sys.stderr.flush()\n"
                      "    os.write(1, struct.pack('<d', 0.0))\n"
                      "sys.stderr.write(f'last line after {n}\\n')\n")
    (tmp_path / "chatty.py").write_text(chatty)
    (tmp_path / "ch.yaml").write_text(
        "name: ch\nduration: 0.2\nplant: {kind: ideal}\ncontrollers:\n"
        f"  - {{name: P, kind: external, command: [{sys.executable}, chatty.py]}}\n")
    summary = marc.run(marc.load_scenario(tmp_path / "ch.yaml"), out=tmp_path / "o")
    assert summary.controllers["P"].ticks == 500
    data = (tmp_path / "o" / "P.stderr").read_bytes()
    first, rest = data.split(b"\n", 1)
    assert len(rest) <= STDERR_KEEP and rest.endswith(b"last line after 500\n")
    assert first.startswith(b"[marc: ") and b"earlier bytes of this program's stderr were " \
        b"dropped" in first
    assert rest.startswith(b"line ")                     # cut at a line's start


# -- weak: failed points and resume ----------------------------------------------------------

GAINS = '''\
import json


class FromFile:
    """Reads its gain from a file beside it (not yet written on the first run)."""

    def __init__(self):
        with open(__file__.rsplit("/", 1)[0] + "/gains.json") as f:
            self.kp = json.load(f)["kp"]

    def reset(self, context):
        pass

    def update(self, obs):
        return self.kp * (obs.theta_d - obs.y)


class Diverges:
    def reset(self, context):
        pass

    def update(self, obs):
        return 0.0 if obs.k < 20 else 1e300
'''


@pytest.mark.slow
def test_resume_retries_failures_from_the_environment_and_keeps_divergences(tmp_path):
    (tmp_path / "g.py").write_text(GAINS)
    for name in ("FromFile", "Diverges"):
        (tmp_path / f"{name}.yaml").write_text(
            f"name: {name}\nduration: 0.2\nplant: {{kind: ideal}}\ncontrollers:\n"
            f'  - {{name: C, kind: python, entry: "g.py:{name}"}}\n')
        (tmp_path / f"sw{name}.yaml").write_text(f"name: sw{name}\nbase: {name}.yaml\n"
                                                 "seeds: [1, 2]\n")
    out = tmp_path / "file"
    # in this process: the journal's logic is the point, and these controllers behave
    r = marc_main("sweep", tmp_path / "swFromFile.yaml", "--workers", "1", "--out", out)
    assert r.returncode == 1 and "2 rows (2 failed)" in r.stdout
    assert "raised FileNotFoundError" in (out / "results.csv").read_text()
    (tmp_path / "gains.json").write_text('{"kp": 2.0}')
    r = marc_main("sweep", tmp_path / "swFromFile.yaml", "--workers", "1", "--out", out)
    assert r.returncode == 0 and "2 rows (0 failed)" in r.stdout, r.stdout + r.stderr
    assert "2 points failed for a reason outside the scenario" in r.stderr
    out = tmp_path / "diverges"
    for _ in range(2):
        r = marc_main("sweep", tmp_path / "swDiverges.yaml", "--workers", "1", "--out", out)
        assert r.returncode == 1 and "2 rows (2 failed)" in r.stdout
    assert "2 of 2 points already done; nothing to run" in r.stderr
    assert len((out / "points.jsonl").read_text().splitlines()) == 2


# -- weak: a failed program must not replace a good run -----------------------------------------

@pytest.mark.slow
def test_a_program_that_cannot_start_or_says_a_bad_hello_keeps_the_earlier_run(tmp_path):
    (tmp_path / "good.py").write_text(HELLO + "while len(sys.stdin.buffer.read(48)) == 48:\n"
                                              "    os.write(1, struct.pack('<d', 0.0))\n")
    (tmp_path / "bad.py").write_text("import sys\nsys.stdin.readline()\nprint('hello?')\n")
    (tmp_path / "nointerp.py").write_text("#!/nonexistent/python9\n")
    (tmp_path / "nointerp.py").chmod(0o755)
    (tmp_path / "p.yaml").write_text(
        "name: p\nduration: 0.2\nplant: {kind: ideal}\ncontrollers:\n"
        f"  - {{name: P, kind: external, command: [{sys.executable}, good.py]}}\n")
    out = tmp_path / "o"
    r = _marc("run", tmp_path / "p.yaml", "--out", out)
    assert r.returncode == 0, r.stderr
    good = (out / "summary.json").read_bytes()
    for command in (f"[{sys.executable}, bad.py]", "[./nointerp.py]"):
        r = _marc("run", tmp_path / "p.yaml", "--out", out, "--set",
                  f"controllers.P.command={command}")
        assert r.returncode == 1, r.stderr
        line, = r.stderr.strip().splitlines()
        assert "no controller ran a tick (P: t = 0.0000 s (tick 0): " in line
        assert "the earlier run there is kept, this one is in" in line
        assert (out / "summary.json").read_bytes() == good


def test_a_full_disk_is_named_and_its_partial_run_removed(tmp_path, monkeypatch, capsys):
    """ENOSPC while the log is written (simulated: this machine's disk cannot be filled in
    a test): the message says the disk is full, not that the log is bad, and the partial
    folder, which would hold the space, is gone; an earlier run stays."""
    import errno

    from marc.cli.main import main
    from marc.results.log_writer import McapLog
    (tmp_path / "s.yaml").write_text("name: s\nduration: 0.2\nplant: {kind: ideal}\n"
                                     "controllers:\n  - {name: PID}\n")
    out = tmp_path / "o"
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(out)]) == 0
    good = (out / "summary.json").read_bytes()
    capsys.readouterr()

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(McapLog, "write", full)
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("marc: error: the disk is full (No space left on device) writing ")
    assert "was removed to free its space (an earlier complete run there is untouched)" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "s.yaml"]   # no partial run, no lock
    assert (out / "summary.json").read_bytes() == good


def test_a_package_imported_before_is_not_taken_for_a_neighbour(tmp_path, monkeypatch):
    """A submodule of a package the process had imported (marc's own, when an entry file
    lies beside marc's checkout) is imported once, not afresh: only neighbours are."""
    import importlib

    import marc
    (tmp_path / "pkga").mkdir()
    (tmp_path / "pkga" / "__init__.py").write_text("")
    (tmp_path / "pkga" / "sub.py").write_text("OBJECT = object()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("pkga")
    (tmp_path / "e.py").write_text("import pkga.sub\nimport counter\n\nclass E:\n"
                                   "    def reset(self, c):\n        pass\n"
                                   "    def update(self, o):\n        return 0.0\n")
    (tmp_path / "counter.py").write_text("CALLS = []\n")
    (tmp_path / "e.yaml").write_text("name: e\nduration: 0.01\nplant: {kind: ideal}\n"
                                     'controllers:\n  - {name: E, kind: python, entry: "e.py:E"}\n')
    sc = marc.load_scenario(tmp_path / "e.yaml")
    marc.run(sc)
    sub, counter = sys.modules["pkga.sub"], sys.modules["counter"]
    marc.run(sc)
    assert sys.modules["pkga.sub"] is sub and sys.modules["counter"] is not counter
    for name in ("pkga", "pkga.sub", "counter"):
        sys.modules.pop(name, None)


def test_off_the_main_thread_the_watchdog_interrupts_a_python_loop(tmp_path):
    """As in a Dask worker's task thread: an asynchronous exception, which stops a loop of
    Python code (a blocking call there is not interrupted)."""
    import threading

    import marc
    sc = marc.load_scenario(_stalling(tmp_path, "Spins"))
    got = {}
    thread = threading.Thread(target=lambda: got.update(s=marc.run(sc)))
    thread.start()
    thread.join(60)
    assert not thread.is_alive()
    assert got["s"].controllers["Spins"].failure.startswith(
        "t = 0.0160 s (tick 40): estimate() did not return within 0.5 s")


def test_a_controller_that_closes_every_file_does_not_lose_the_checks_result(lab):
    """closerange() (as daemonizing code does) closes marc's pipe to its supervisor too; the
    child's "finished" is kept in shared memory as well."""
    (lab / "c.py").write_text(CONTROLLERS + "\n\nclass Closer:\n"
                              "    def reset(self, context):\n        os.closerange(3, 65536)\n\n"
                              "    def update(self, obs):\n        return 0.0\n")
    r = _marc("check", _scenario(lab, "Closer"))
    assert r.returncode == 0 and "ok   " in r.stdout, r.stdout + r.stderr


@pytest.mark.slow
def test_a_point_that_closes_every_file_keeps_its_rows(lab):
    (lab / "c.py").write_text(CONTROLLERS + "\n\nclass Closer:\n"
                              "    def reset(self, context):\n        os.closerange(3, 65536)\n\n"
                              "    def update(self, obs):\n        return 0.0\n")
    out = lab / "sw"
    r = _marc("sweep", _sweep(lab, _scenario(lab, "Closer")), "--workers", "1", "--out", out)
    assert r.returncode == 0 and "2 rows (0 failed)" in r.stdout, r.stdout + r.stderr
