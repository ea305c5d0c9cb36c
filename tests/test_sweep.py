"""Sweeps: points, failures recorded, resuming, and the same table from 1 or 2 local
workers and from a Dask LocalCluster; point identity, a torn journal, validation of the
file, Ctrl-C and SIGKILL, and unreachable Dask schedulers (issue 11)."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import marc.sweep.executors
import marc.sweep.points
from conftest import REPO, marc_main
from marc.cli.main import main
from marc.config import ScenarioError
from marc.sweep import SweepExecutorError, load_sweep, run_point, run_sweep

BASE = textwrap.dedent("""\
    name: base
    duration: 0.4
    plant: {kind: bench, encoder: {noise: 1e-5}}
    controllers:
      - {name: PID, kind: pid}
      - {name: Ia, kind: marc, adaptive: true}
    """)


def _sweep(tmp_path, body: str, base: str = BASE):
    (tmp_path / "base.yaml").write_text(base)
    path = tmp_path / "sweep.yaml"
    path.write_text(("" if body.startswith("name:") else "name: s\n") + "base: base.yaml\n"
                    + textwrap.dedent(body))
    return load_sweep(path)


GRID = """\
axes:
  plant.coulomb: [0.0, 0.02]
  controllers.PID.pole: {start: 25.0, stop: 35.0, num: 3}
seeds: 2
"""


def _table(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_points_are_the_product_with_stable_ids(tmp_path):
    sweep = _sweep(tmp_path,
                   GRID + "random: {samples: 2, seed: 3, ranges: {plant.D: [0.005, 0.02]}}\n")
    points = sweep.points()
    assert len(points) == 2 * 3 * 2 * 2
    assert len({p.id for p in points}) == len(points)
    assert [p.id for p in points] == [p.id for p in sweep.points()]
    assert all(0.005 <= p.values["plant.D"] <= 0.02 for p in points)


@pytest.mark.parametrize("body, message", [
    ("axes: {plant.J: 3}\n", r"^axes\.plant\.J: 3 is not a list of values"),
    ("axes: {plant.J: {start: 1, stop: 2, num: 0}}\n",
     r"^axes\.plant\.J\.num: 0 is not a positive"),
    ("axes: {plant.J: [-1.0]}\n", r"^plant\.J: -1\.0 kg m\^2 must be positive$"),
    ("controllers: [LQR]\n", r"^controllers: LQR not in the base scenario"),
    ("seeds: -2\n", r"^seeds: -2 is not a count"),
    ("axis: {}\n", r"^axis: unknown key"),
    ("random: {ranges: {plant.D: [0.2, 0.1]}}\n", r"^random\.ranges\.plant\.D: 0\.2 is not below"),
    # issue 11: every key, type, name, metric, seed and count checked at load
    ("random: {sample: 2}\n", r"^random\.sample: unknown key"),
    ("axes: {plant.J: {start: 1, stop: 2, num: 3, step: 1}}\n",
     r"^axes\.plant\.J\.step: unknown key"),
    ("axes: 5\n", r"^axes: 5 is not a mapping"),
    ("set: [1]\n", r"^set: \[1\] is not a mapping"),
    ("random: {ranges: 5}\n", r"^random\.ranges: 5 is not a mapping"),
    ("axes: {plant.J: [20e-4, a]}\n", r"^axes\.plant\.J: .* mixes number and string values"),
    ("axes: {plant.J: [20e-4, 20e-4]}\n", r"^axes\.plant\.J: 0\.002 is given twice"),
    ("axes: {plant.J: [2021-01-01]}\n",
     r"^axes\.plant\.J: datetime\.date.* is not a number, a string"),
    ("description: 5\n", r"^description: 5 is not a string"),
    ("metric: rmsdd\n", r"^metric: 'rmsdd' is not a column of the table \(expected one of rmsd, "),
    ("random: {samples: 2, seed: 1.5, ranges: {plant.D: [0.005, 0.02]}}\n",
     r"^random\.seed: 1\.5 is not a non-negative integer$"),
    ("random: {seed: abc}\n", r"^random\.seed: 'abc' is not a non-negative integer$"),
    ("random: {seed: -1}\n", r"^random\.seed: -1 is not a non-negative integer$"),
    ("random: {samples: 3}\n", r"^random\.samples: 3 without random\.ranges"),
    ("controllers: 5\n", r"^controllers: 5 is not a non-empty list of controller names"),
    ("controllers: [PID, PID]\n", r"^controllers: .* names a controller twice"),
    ("seeds: 1000000000\n", r"^seeds: 1000000000 is more than the 100000 points"),
    ("seeds: [1, 1]\n", r"^seeds: \[1, 1\] gives a seed twice"),
    ("seeds: 1.5\n", r"^seeds: 1\.5 is not a count"),
    ("axes: {plant.J: {start: 1e-3, stop: 2e-3, num: 1000000000}}\n",
     r"^axes\.plant\.J\.num: 1000000000 is more than the 100000 points"),
    ("axes: {plant.J: {start: 1e-3, stop: 2e-3, num: 400}, "
     "plant.D: {start: 0, stop: 1e-2, num: 400}}\n",
     r"^axes: 400 \(plant\.J\) x 400 \(plant\.D\) x 1 random sample x 1 seed = 160000 points is "
     r"more than the 100000"),
    # a renamed controller drops its rows (the attack round: exit 0, PID's row gone at X)
    ("axes: {controllers.PID.name: [PID, X]}\n",
     r"^axes\.controllers\.PID\.name: names what is compared"),
    ("random: {samples: 2, ranges: {baseline: [0, 1]}}\n",
     r"^random\.ranges\.baseline: names what is compared"),
])
def test_bad_sweep_files_name_the_field(tmp_path, body, message):
    with pytest.raises(ScenarioError, match=message):
        _sweep(tmp_path, body)


@pytest.mark.slow
def test_one_and_two_workers_and_dask_give_the_same_table(tmp_path, monkeypatch):
    sweep = _sweep(tmp_path, GRID)
    one = run_sweep(sweep, tmp_path / "one", workers=1, progress=False)
    import marc.plots                        # the plot of the same table is drawn once, above
    monkeypatch.setattr(marc.plots, "plot_sweep", lambda *args: None)
    two = run_sweep(sweep, tmp_path / "two", workers=2, progress=False)
    dask = run_sweep(sweep, tmp_path / "dask", workers=2, dask="local", progress=False)
    assert len(one) == 2 * 3 * 2 * 2 and all(not r["error"] for r in one)
    assert _table(one) == _table(two) == _table(dask)
    with open(tmp_path / "dask" / "results.csv") as f:
        assert len(list(csv.DictReader(f))) == len(one)
    import pyarrow.parquet as pq
    assert pq.read_table(tmp_path / "two" / "results.parquet").num_rows == len(one)
    assert (tmp_path / "one" / "sweep.png").stat().st_size > 10_000


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    """J too small for the discs at one axis value: that point's rows carry the message."""
    sweep = _sweep(tmp_path, "axes:\n  plant.J: [20e-4, 3e-4]\n")
    rows = run_sweep(sweep, tmp_path / "out", workers=1, progress=False)
    bad = [r for r in rows if r["plant.J"] == 3e-4]
    good = [r for r in rows if r["plant.J"] == 20e-4]
    assert len(bad) == 2 and all("plant.J: 0.0003 kg m^2 is too small" in r["error"] for r in bad)
    assert len(good) == 2 and all(not r["error"] and r["rmsd"] > 0 for r in good)


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_where_it_stopped(tmp_path):
    sweep = _sweep(tmp_path, GRID)
    out = tmp_path / "out"

    def stop_after_five(done: int) -> None:
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, workers=1, progress=False, on_point=stop_after_five)
    assert len((out / "points.jsonl").read_text().splitlines()) == 5
    calls = []
    rows = run_sweep(sweep, out, workers=1, progress=False, on_point=calls.append)
    assert calls == list(range(6, 13))                       # only the 7 missing points ran
    fresh = run_sweep(sweep, tmp_path / "fresh", workers=1, progress=False)
    assert _table(rows) == _table(fresh)


@pytest.mark.slow
def test_cli_sweep(tmp_path):
    _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.01]}\n")
    r = marc_main("sweep", tmp_path / "sweep.yaml", "--out", tmp_path / "o", "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert "4 rows (0 failed)" in r.stdout
    assert "\r" not in r.stderr and "point/s" not in r.stderr   # no bar on a stderr that is a file
    r = marc_main("sweep", tmp_path / "sweep.yaml", "--workers", "0")
    assert r.returncode == 2 and "--workers: 0 must be at least 1" in r.stderr


@pytest.mark.slow
def test_dask_scheduler_address(tmp_path):
    """--dask ADDRESS: the runs go to an existing scheduler (here a LocalCluster's)."""
    from dask.distributed import LocalCluster
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.02]}\n")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster:
        remote = run_sweep(sweep, tmp_path / "remote", dask=cluster.scheduler_address,
                           progress=False)
    local = run_sweep(sweep, tmp_path / "local", workers=1, progress=False)
    assert _table(remote) == _table(local) and len(local) == 4


@pytest.mark.parametrize("name", ["", "a/b", "a\\\\b", "..", ".", "x" * 65, "a\\tb", " a"])
def test_sweep_names_that_are_not_folder_names_are_refused(tmp_path, name):
    with pytest.raises(ScenarioError, match=r"^name: .* (is not a non-empty name|characters long|"
                                            r"bytes long|control characters|contains|is '\.')"):
        _sweep(tmp_path, f'name: "{name}"\n')


def test_a_64_character_name_is_fine(tmp_path):
    assert _sweep(tmp_path, f"name: {'x' * 64}\n").name == "x" * 64


@pytest.mark.parametrize("args, message", [
    (["--workers", "1000"], r"--workers: 1000 is more than 4 per core \(\d+ on \d+ cores\)"),
    (["--workers", "0"], r"--workers: 0 must be at least 1"),
])
def test_cli_refuses_too_many_workers_before_anything_runs(tmp_path, capsys, args, message):
    _sweep(tmp_path, "axes: {plant.coulomb: [0.0]}\n")
    status = main(["sweep", str(tmp_path / "sweep.yaml"), "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert status == 2 and len(err.splitlines()) == 1
    assert err.startswith("marc: error: ") and __import__("re").search(message, err)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("body", ["metric: nope\n", "controllers: 5\n", "random: {seed: 1.5}\n",
                                  "seeds: 1000000000\n"])
def test_cli_bad_sweep_file_is_one_line_exit_2(tmp_path, capsys, body):
    (tmp_path / "base.yaml").write_text(BASE)
    (tmp_path / "sweep.yaml").write_text("name: s\nbase: base.yaml\n" + body)
    status = main(["sweep", str(tmp_path / "sweep.yaml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert status == 2 and len(err.splitlines()) == 1 and err.startswith("marc: error: ")
    assert body.split(":")[0] in err and not (tmp_path / "o").exists()


def test_a_point_whose_scenario_is_invalid_fails_alone(tmp_path):
    """A cross-field check that fails at one axis value only: that point's rows carry the
    message, found at load; the others run. A sweep with no valid point is bad input."""
    sweep = _sweep(tmp_path, "axes:\n  plant.coupling.stiffness: [800, 1e9]\n")
    bad = [p for p in sweep.points() if p.scenario is None]
    assert len(bad) == 1 and bad[0].error.startswith("plant.coupling.stiffness: 1e+09 N m/rad")
    rows = run_sweep(sweep, tmp_path / "out", workers=2, progress=False, note=lambda _: None)
    assert [bool(r["error"]) for r in rows] == [False, False, True, True]
    assert "omega_n * dt" in rows[2]["error"]
    with pytest.raises(ScenarioError, match=r"^plant\.coupling\.stiffness: 1e\+09"):
        _sweep(tmp_path, "axes:\n  plant.coupling.stiffness: [1e9]\n")


def _fresh(sweep, tmp_path, name):
    return _table(run_sweep(sweep, tmp_path / name, workers=1, progress=False,
                            note=lambda _: None))


@pytest.mark.slow
def test_a_changed_sweep_reruns_exactly_the_points_whose_identity_changed(tmp_path, monkeypatch):
    """Identity = resolved scenario + controllers + marc version: a changed set, base file,
    controller list or version reruns the points; the table never shows old numbers."""
    out = tmp_path / "out"
    import marc.plots                        # its 18 sweeps' plots are not what is tested
    monkeypatch.setattr(marc.plots, "plot_sweep", lambda *args: None)

    def again(body, base=BASE):
        sweep = _sweep(tmp_path, body, base)
        calls, notes = [], []
        rows = run_sweep(sweep, out, workers=1, progress=False, on_point=calls.append,
                         note=notes.append)
        assert _table(rows) == _fresh(sweep, tmp_path, f"fresh{len(os.listdir(tmp_path))}")
        return rows, len(calls), " ".join(notes)

    first, ran, _ = again("axes: {plant.coulomb: [0.0, 0.02]}\n")
    assert ran == 2
    same, ran, notes = again("axes: {plant.coulomb: [0.0, 0.02]}\n")
    assert ran == 0 and _table(same) == _table(first) and "2 of 2 points already done" in notes
    changed, ran, notes = again("set: {plant.D: 0.02}\naxes: {plant.coulomb: [0.0, 0.02]}\n")
    assert ran == 2 and "2 journaled points no longer in this sweep or study" in notes
    assert all(a["rmsd"] != b["rmsd"] for a, b in zip(changed, first))
    _, ran, _ = again("set: {plant.D: 0.02}\naxes: {plant.coulomb: [0.0, 0.01, 0.02]}\n")
    assert ran == 1                                          # only the new point
    only_pid, ran, _ = again("controllers: [PID]\naxes: {plant.coulomb: [0.0, 0.02]}\n")
    assert ran == 2 and {r["controller"] for r in only_pid} == {"PID"}
    both, ran, _ = again("controllers: [PID, Ia]\naxes: {plant.coulomb: [0.0, 0.02]}\n")
    assert ran == 0 and _table(both) == _table(first)        # back to the first identity
    _, ran, _ = again("axes: {plant.coulomb: [0.0, 0.02]}\n", BASE.replace("0.4", "0.8"))
    assert ran == 2                                          # the base file changed
    _, ran, _ = again("axes: {plant.coulomb: [0.0, 0.02]}\n", "# a comment\n" + BASE)
    assert ran == 0                                          # the same resolved scenario
    monkeypatch.setattr(marc.sweep.points, "__version__", "99.0")
    _, ran, _ = again("axes: {plant.coulomb: [0.0, 0.02]}\n")
    assert ran == 2                                          # another marc version


@pytest.mark.slow
def test_a_journal_with_a_torn_last_line_resumes_and_stays_readable(tmp_path):
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.01, 0.02]}\n")
    out = tmp_path / "out"
    run_sweep(sweep, out, workers=1, progress=False)
    journal = out / "points.jsonl"
    text = journal.read_text()
    journal.write_text(text[: len(text) - len(text.splitlines()[-1]) // 2])   # half a line
    calls, notes = [], []
    rows = run_sweep(sweep, out, workers=1, progress=False, on_point=calls.append,
                     note=notes.append)
    assert len(calls) == 1 and "its last line is cut off" in notes[0]
    lines = journal.read_text().splitlines()
    assert len(lines) == 3 and all(json.loads(line) for line in lines)   # the half is gone
    assert _table(rows) == _fresh(sweep, tmp_path, "fresh")
    journal.write_text("garbage\n" + "\n".join(lines[1:]))                 # no newline at the end
    notes.clear()
    calls.clear()
    run_sweep(sweep, out, workers=1, progress=False, on_point=calls.append, note=notes.append)
    assert len(calls) == 1 and len(notes) == 2 and "line 1 is not a whole record" in notes[0]
    lines = journal.read_text().splitlines()
    assert len(lines) == 4 and all(json.loads(line) for line in lines[1:])


@pytest.mark.slow
@pytest.mark.parametrize("executor", [{"workers": 1}, {"workers": 2},
                                      {"workers": 1, "dask": "local"}])
def test_a_point_that_raises_is_recorded_and_the_rest_journaled(tmp_path, executor):
    """Any exception in a point (here an AttributeError from a broken scenario) becomes its
    rows' message, in every executor, and every point is journaled as it finishes."""
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.01, 0.02]}\n")
    points = sweep.points()
    broken = dataclasses.replace(points[0].scenario, plant=None)
    sweep._points[0] = dataclasses.replace(points[0], scenario=broken)
    rows = run_sweep(sweep, tmp_path / "out", progress=False, **executor)
    assert [r["error"].split(" attribute ")[0] for r in rows[:2]] == [
        "AttributeError: 'NoneType' object has no"] * 2
    assert all(not r["error"] and r["rmsd"] > 0 for r in rows[2:])
    assert len((tmp_path / "out" / "points.jsonl").read_text().splitlines()) == 3
    assert run_point(sweep.points()[0])[0]["error"].startswith("AttributeError")


class _KillsTheWorker:
    """Unpickled in a worker, ends that process (a worker the OS killed, e.g. out of memory)."""

    def __reduce__(self):
        return (os._exit, (3,))


@pytest.mark.slow
def test_a_lost_worker_fails_its_points_without_journaling_them(tmp_path):
    """The pool breaks: the sweep still writes its table, and the lost points are not
    journaled, so the next run retries them."""
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.01, 0.02]}\n")
    sweep._points[1] = dataclasses.replace(sweep.points()[1], scenario=_KillsTheWorker())
    notes = []
    rows = run_sweep(sweep, tmp_path / "out", workers=2, progress=False, note=notes.append)
    lost = [r for r in rows if r["error"].startswith("worker lost: BrokenProcessPool")]
    assert {r["point"] for r in lost} >= {sweep.points()[1].id}
    journaled = {json.loads(line)["point"]
                 for line in (tmp_path / "out" / "points.jsonl").read_text().splitlines()}
    assert not journaled & {r["point"] for r in lost} and "not journaled" in notes[-1]
    assert len((tmp_path / "out" / "results.csv").read_text().splitlines()) == 1 + 6
    calls = []
    run_sweep(load_sweep(tmp_path / "sweep.yaml"), tmp_path / "out", workers=1,
              progress=False, on_point=calls.append, note=notes.append)
    assert len(calls) == len({r["point"] for r in lost})


@pytest.mark.slow
def test_unreachable_or_malformed_dask_addresses_are_one_line(tmp_path, capsys):
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0]}\n")
    start = time.perf_counter()
    with pytest.raises(SweepExecutorError, match=r"^--dask tcp://127\.0\.0\.1:1: no Dask "
                                                 r"scheduler answered within 1 s \("):
        run_sweep(sweep, tmp_path / "o", dask="tcp://127.0.0.1:1", dask_timeout=1.0,
                  progress=False)
    # dask's own connect timeout is 30 s: dask_timeout is what it waited
    assert time.perf_counter() - start < 20 and not (tmp_path / "o").exists()
    status = main(["sweep", str(tmp_path / "sweep.yaml"), "--out", str(tmp_path / "o"),
                   "--dask", "not an address"])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith("marc: error: --dask: 'not an address' is not an "
                                          "address [SCHEME://]HOST:PORT")


def test_an_output_folder_that_cannot_be_made_is_one_line_exit_1(tmp_path, capsys):
    _sweep(tmp_path, "axes: {plant.coulomb: [0.0]}\n")
    (tmp_path / "file").write_text("")
    status = main(["sweep", str(tmp_path / "sweep.yaml"), "--out", str(tmp_path / "file"),
                   "--workers", "1"])
    err = capsys.readouterr().err
    assert status == 1 and err == f"marc: error: {tmp_path / 'file'}: exists and is not a folder\n"


# --------------------------------------------------------------------------------------
# Processes: Ctrl-C and SIGKILL (Linux: /proc)
# --------------------------------------------------------------------------------------

def _descendants(pid: int) -> list[int]:
    """Every live process below pid, from /proc."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parents.setdefault(int(fields[1]), []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        kids = parents.get(todo.pop(), [])
        out += kids
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _start_busy_sweep(tmp_path, *extra):
    """`marc sweep` in its own process group, once its 4 short points are journaled and
    its workers are on the 30 s ones (about 7 s of wall time each).

    Its output goes to files: a worker left behind must not hold a pipe open."""
    _sweep(tmp_path, "axes: {duration: [0.4, 30.0]}\nseeds: 4\n")
    with open(tmp_path / "stdout", "w") as out, open(tmp_path / "stderr", "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "marc", "sweep",
                                 str(tmp_path / "sweep.yaml"), "--out", str(tmp_path / "o"),
                                 "--workers", "2", *extra],
                                cwd=REPO, start_new_session=True, stdout=out, stderr=err)
    journal = tmp_path / "o" / "points.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if journal.exists() and len(journal.read_bytes().splitlines()) >= 4:
            time.sleep(0.3)                              # the long points start
            return proc, _descendants(proc.pid)
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    pytest.fail("the sweep did not finish its short points in 60 s")


def _kill_left_behind(workers: list[int]) -> list[int]:
    """The workers still alive, each killed (so a failing test leaves nothing running)."""
    alive = [w for w in workers if _alive(w)]
    for w in alive:
        os.kill(w, signal.SIGKILL)
    return alive


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("executor", [[], ["--dask", "local"]], ids=["processes", "dask"])
def test_ctrl_c_stops_the_sweep_and_keeps_what_finished(tmp_path, executor):
    """Ctrl-C ends the sweep (exit 130) with its workers, none of the long points it was
    running finished, and the short ones kept. (How soon it ends is measured in
    docs/reports/performance.md, not bounded here.)"""
    proc, workers = _start_busy_sweep(tmp_path, *executor)
    os.killpg(proc.pid, signal.SIGINT)                   # what a terminal's Ctrl-C does
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    time.sleep(0.2)
    assert _kill_left_behind(workers) == []
    err = (tmp_path / "stderr").read_text()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "run the same command again to resume" in err
    lines = (tmp_path / "o" / "points.jsonl").read_text().splitlines()
    assert len(lines) == 4 and all(json.loads(line)["rows"] for line in lines)
    assert len(workers) >= 2


def test_a_ctrl_c_while_the_workers_start_is_kept_until_they_can_be_stopped(tmp_path,
                                                                           monkeypatch):
    """Ctrl-C while the pool starts is delivered once it is up, so the pool is stopped
    (not left half-started to the interpreter's exit)."""
    import threading
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.01]}\n")
    closed = []
    start, close = marc.sweep.executors.LocalPool.__init__, marc.sweep.executors.LocalPool.close

    def ctrl_c_then_start(self, workers):
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
        time.sleep(0.1)                                  # delivered here if not held
        start(self, workers)

    monkeypatch.setattr(marc.sweep.executors.LocalPool, "__init__", ctrl_c_then_start)
    monkeypatch.setattr(marc.sweep.executors.LocalPool, "close",
                        lambda self, abort: (closed.append(abort), close(self, abort)))
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, tmp_path / "o", workers=2, progress=False)
    assert closed == [True]


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_with_a_sigkilled_sweep(tmp_path):
    proc, workers = _start_busy_sweep(tmp_path)
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _kill_left_behind(workers) == []


def test_a_string_axis_sweeps_and_plots_as_categories(tmp_path):
    """axes: {plant.kind: [bench, ideal]} runs and draws sweep.png with the values as ticks
    (it raised 'could not convert string to float')."""
    sweep = _sweep(tmp_path, "axes: {plant.kind: [bench, ideal]}\n")
    rows = run_sweep(sweep, tmp_path / "out", workers=1, progress=False)
    assert ({r["plant.kind"] for r in rows} == {"bench", "ideal"}
            and not any(r["error"] for r in rows))
    assert (tmp_path / "out" / "sweep.png").stat().st_size > 5_000


@pytest.mark.slow
def test_journal_rows_of_the_wrong_kind_rerun_their_point(tmp_path):
    """A record whose rows lack a column, carry a string for a number, NaN, or no rows at
    all is skipped with a note, and its point runs again (it gave KeyError and ArrowInvalid
    tracebacks)."""
    import json as _json
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.02]}\n")
    out = tmp_path / "out"
    run_sweep(sweep, out, workers=1, progress=False)
    journal = out / "points.jsonl"
    records = [_json.loads(line) for line in journal.read_text().splitlines()]
    broken = [dict(records[0], rows=[{}]), dict(records[1], rows=[])]
    for bad in ({"rmsd": "abc"}, {"rmsd": float("nan")}, {"controller": 5}):
        broken.append(dict(records[0], rows=[dict(records[0]["rows"][0], **bad)]))
    for record in broken:
        journal.write_text(_json.dumps(record) + "\n")
        notes = []
        rows = run_sweep(sweep, out, workers=1, progress=False, note=notes.append)
        assert len(rows) == 2 * len(sweep.controllers) and not any(r["error"] for r in rows)
        assert any("not a whole record" in n for n in notes), (record, notes)


def test_an_edit_of_marcs_code_or_model_reruns_the_points(tmp_path, monkeypatch):
    import marc.sweep.points as sweep_module
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0]}\n")
    before = {p.id for p in sweep.points()}
    monkeypatch.setattr(sweep_module, "_code_hash", lambda: "edited")
    assert {p.id for p in _sweep(tmp_path, "axes: {plant.coulomb: [0.0]}\n").points()} != before


@pytest.mark.slow
def test_points_with_a_failed_controller_are_journaled_whole_and_resume(tmp_path):
    """A controller that diverges at a point is a result: its row (metrics null, the error)
    is a whole journal record, so a rerun finds the point done instead of running it again."""
    base = ("name: b\nduration: 0.2\nplant: {kind: ideal, torque_limit: 1e9}\n"
            "controllers: [{name: PID}, {name: hot, kind: pid, pole: 2e4}]\n")
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.01]}\n", base=base)
    notes: list[str] = []
    first = run_sweep(sweep, tmp_path / "o", workers=1, progress=False, note=notes.append)
    assert sum(1 for r in first if r["error"]) == 2
    again = run_sweep(sweep, tmp_path / "o", workers=1, progress=False, note=notes.append,
                      on_point=lambda i: pytest.fail("a done point ran again"))
    assert _table(again) == _table(first)
    assert not any("not a whole record" in n for n in notes), notes
