"""Substep recording in one C call (issue 20, "what each point costs end to end").

On a bench without per-substep forces, ``BenchPlant.step(u, substeps)`` makes one
``mj_step(m, d, substeps)`` call and reads the angles after the tick's first substeps from the
history buffer of a jointpos sensor (history only). The oracle of every test is the earlier
way: one Python ``mj_step`` per substep, reading ``qpos`` after each (a plant whose history
slice is taken away steps that way).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import pytest

from marc.analysis.metrics import IntersampleError, TrackingError
from marc.config import from_dict
from marc.runs.build import build_run, context_for
from marc.runs.runner import run
from marc.sim.bench import SUBSTEP_SENSOR
from marc.sim.description import describe_plant
from marc.sim.plant import BenchPlant
from marc.sim.scheduler import simulate
from marc.sim.trajectory import SCurve

TU = 4e-4
PID = [{"name": "PID", "kind": "pid"}]


def _plant_section(**plant):
    """The validated plant section of ``plant`` (its keys)."""
    return from_dict({"name": "p", "plant": plant, "controllers": PID}).plant


def _bench(substeps: int = 4, python_loop: bool = False, **plant) -> BenchPlant:
    """A bench of ``plant`` (keys of the plant section); ``python_loop``: recording by one
    Python mj_step per substep (the earlier way, the oracle)."""
    b = BenchPlant(describe_plant(_plant_section(substeps=substeps, **plant), TU), TU)
    if python_loop:
        b._recorded = None
    return b


def _command(k: int) -> float:
    """A torque that moves the bench both ways and reverses [N m]."""
    return 0.4 * math.sin(2 * math.pi * k / 400.0) + (0.2 if k % 97 < 40 else -0.1)


@pytest.mark.parametrize("substeps", [1, 2, 4, 7])
def test_recorded_substeps_equal_single_steps_bit_for_bit(substeps):
    """Every recorded angle equals the one after the same single physics step, and the
    state after the tick is the same, over ticks that reverse and stick (friction)."""
    fast, slow = _bench(substeps), _bench(substeps, python_loop=True)
    assert (fast._recorded is not None) == (substeps > 1)  # the C path, but at 1 substep
    a, b = [0.0] * substeps, [0.0] * substeps
    for k in range(600):
        u = _command(k)
        fast.step(u, a)
        slow.step(u, b)
        assert a == b, k
        assert fast.data.qpos.tolist() == slow.data.qpos.tolist()
        assert fast.data.qvel.tolist() == slow.data.qvel.tolist()
        assert a[-1] == fast.data.qpos[0]                  # the last substep is the tick's


def test_recording_does_not_change_the_motion():
    """A tick recorded ends in the same state, to the bit, as a plain step(u) (one
    mj_step(m, d, n)); switching recording on and off between ticks changes nothing."""
    plain, recorded = _bench(), _bench()
    sub = [0.0] * 4
    for k in range(500):
        u = _command(k)
        plain.step(u)
        if k % 3:                                   # on and off: the sensor is switched
            recorded.step(u, sub)
        else:
            recorded.step(u)
        for x in ("qpos", "qvel", "qacc", "act", "qfrc_constraint"):
            assert getattr(plain.data, x).tolist() == getattr(recorded.data, x).tolist(), (k, x)
        assert plain.data.time == recorded.data.time


def test_reset_reconfigure_and_load_change_keep_the_recording_exact():
    """After a reset mid-run, a reconfigure to another plant and a load change (which rewrites
    the model's constants mid-run) the recorded angles still equal single steps."""
    cfg = dict(coulomb=0.004, load_change={"time": 0.05, "J_factor": 2.0, "U_factor": 1.5})
    fast, slow = _bench(**cfg), _bench(python_loop=True, **cfg)
    a, b = [0.0] * 4, [0.0] * 4
    for rnd in range(3):
        for plant in (fast, slow):
            if rnd == 1:
                plant.reset(0.3, -1.0)
            if rnd == 2:
                other = _plant_section(J=40e-4, coulomb=0.01)
                plant.reconfigure(describe_plant(other, TU), 3)
                if plant is slow:
                    plant._recorded = None
        for k in range(200):
            fast.step(_command(k), a)
            slow.step(_command(k), b)
            assert a == b, (rnd, k)


def test_the_sensor_is_on_only_while_recording():
    """reset() switches the substep sensor off; a plain run never switches it on (a run that
    records nothing pays nothing for it); a recording tick switches it on."""
    bench = _bench()
    bit = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    assert bench.model.sensor(SUBSTEP_SENSOR).id >= 0
    for _ in range(10):
        bench.step(0.1)
    assert bench.model.opt.disableflags & bit
    bench.step(0.1, [0.0] * 4)
    assert not bench.model.opt.disableflags & bit
    bench.reset()
    assert bench.model.opt.disableflags & bit


def test_per_substep_forces_record_in_their_own_loop():
    """With breakaway above Coulomb and cogging the forces are set per physics step (Python
    loop): recording there reads qpos after each step, and the motion is the same with and
    without recording."""
    cfg = dict(coulomb=0.01, breakaway=0.02,
               actuator={"cogging": {"amplitude": 0.01, "periods_per_rev": 24}})
    recorded, plain = _bench(**cfg), _bench(**cfg)
    assert recorded._per_substep
    sub = [0.0] * 4
    for k in range(300):
        recorded.step(_command(k), sub)
        plain.step(_command(k))
        assert sub[-1] == recorded.data.qpos[0]
        assert recorded.data.qpos.tolist() == plain.data.qpos.tolist()


def test_intersample_metric_equals_the_single_step_recording():
    """The inter-sample metric of a closed-loop run with the C recording equals the one of
    the same run recorded one Python mj_step at a time, to the bit, and the tick metrics too."""
    sc = from_dict({"name": "rec", "duration": 0.4, "plant": {"coulomb": 0.006},
                    "controllers": [{"name": "II-adaptive", "kind": "marc", "algorithm": 2,
                                     "adaptive": True}]})
    out = []
    for python_loop in (False, True):
        plant = _bench(python_loop=python_loop, coulomb=0.006)
        traj = SCurve.from_config(sc.trajectory)
        inter, track = IntersampleError(traj, TU), TrackingError(0, plant.u_max)
        simulate(plant, build_run(sc).controllers[0].controller, traj, sc.rates, sc.n_ticks,
                 (inter, track), context=context_for(sc, plant.u_max), record_substeps=True,
                 name="c")
        out.append((inter.summary("c"), track.summary("c")))
    assert out[0] == out[1]
    assert out[0][0]["intersample_max_abs_error"] > 0.0


def test_marc_run_reports_the_metric_by_default_and_null_without_recording():
    """marc run records the substeps by default: the metric is a number, at least the
    at-sample maximum (every tick's angle after the first is a substep's). With
    analysis.record_substeps: false it is null, never 0, and every other metric is unchanged
    to the bit."""
    base = from_dict({"name": "rec", "duration": 0.2, "plant": {"coulomb": 0.006},
                      "controllers": [{"name": "PID", "kind": "pid"}]})
    on = run(build_run(base)).controllers["PID"]
    off_sc = dataclasses.replace(base, analysis=dataclasses.replace(base.analysis,
                                                                     record_substeps=False))
    off = run(build_run(off_sc)).controllers["PID"]
    assert on.intersample_max_abs_error is not None
    assert on.intersample_max_abs_error >= on.max_abs_error > 0.0
    assert off.intersample_max_abs_error is None
    skip = {"intersample_max_abs_error", "wall_s"}
    a, b = dataclasses.asdict(on), dataclasses.asdict(off)
    assert {k: v for k, v in a.items() if k not in skip} == \
        {k: v for k, v in b.items() if k not in skip}


@pytest.mark.slow
def test_the_benchmark_reports_marc_run_and_a_point_against_the_loop_without_recording(
        tmp_path):
    """`python -m marc.bench --end-to-end`: after the end-to-end table, a row per
    controller and substeps of marc run and a sweep point against the loop without substep
    recording, the target 1.3x at the default substeps only."""
    import subprocess
    import sys

    from conftest import REPO
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / "loop.py"), "--end-to-end",
                        "--ticks", "20", "--repeat", "1"], capture_output=True, text=True,
                       cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    at = next(i for i, line in enumerate(lines)
              if line.startswith("end to end against the loop without substep recording"))
    assert lines[at + 1].split() == ["controller", "substeps", "loop", "marc", "run", "ratio",
                                     "point", "ratio", "target"]
    rows = lines[at + 2:]
    names = ["PID", "I", "II", "I-adaptive", "II-adaptive"]
    assert [line.split()[:2] for line in rows] == [[n, s] for s in ("4", "1") for n in names]
    for line in rows:
        cells = line.split()
        loop, run_, point = float(cells[2]), float(cells[4]), float(cells[7])
        # the ratios of the unrounded timings, the timings printed to 0.01 us
        assert float(cells[6][:-1]) == pytest.approx(run_ / loop, abs=0.02)
        assert float(cells[9][:-1]) == pytest.approx(point / loop, abs=0.02)
        assert ("1.3x" in cells[10:]) == (cells[1] == "4")


@pytest.mark.slow
def test_the_recording_benchmark_times_both_ways_against_the_loop(tmp_path):
    """benchmarks/substep_recording.py: a row per controller, marc run and a point with the
    C recording and the Python one, each with its ratio to the loop; --ticks 0 is refused."""
    import subprocess
    import sys

    from conftest import REPO
    script = str(REPO / "benchmarks" / "substep_recording.py")
    r = subprocess.run([sys.executable, script, "--ticks", "20", "--repeat", "1",
                        "--cpu-time"], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("the default bench, 4 substeps: us a tick (this thread's CPU")
    names = ["PID", "I", "II", "I-adaptive", "II-adaptive"]
    assert [line.split()[0] for line in lines[2:7]] == names
    loops = {}
    for line in lines[2:7]:
        cells = line.split()
        loops[cells[0]] = loop = float(cells[1])
        for at in (3, 6, 9, 12):
            assert float(cells[at + 2][:-1]) == pytest.approx(float(cells[at]) / loop, abs=0.02)
    assert lines[7] == "" and lines[8].startswith("the loop alone (no sinks)")
    assert [line.split()[0] for line in lines[10:]] == names
    for line in lines[10:]:                    # the same loop, and what recording adds to it
        cells = line.split()
        assert float(cells[1]) == loops[cells[0]]
        for at in (3, 6):
            assert float(cells[at + 2][:-1]) == pytest.approx(
                100 * (float(cells[at]) / float(cells[1]) - 1), abs=0.2)
    r = subprocess.run([sys.executable, script, "--ticks", "0"], capture_output=True,
                       text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 2 and r.stderr.startswith("marc: error: --ticks 0")


def test_an_expect_on_the_intersample_metric_needs_the_recording():
    """An expect naming intersample_max_abs_error builds with recording on (the default) and
    is refused, naming the switch, with it off: a claim is never checked against a null."""
    from marc.config import ScenarioError
    doc = {"name": "rec", "duration": 0.1, "controllers": PID,
           "expect": [{"metric": "PID.intersample_max_abs_error", "max": 0.1}]}
    build_run(from_dict(doc))
    with pytest.raises(ScenarioError, match=r"intersample_max_abs_error.*needs "
                                            r"analysis\.record_substeps: true"):
        build_run(from_dict({**doc, "analysis": {"record_substeps": False}}))
