"""Issue 24, files, logs and names: a log that lies (a compression bomb, chunks out of order
or repeated), files that never end (``/dev/zero``, a FIFO), sweep folders marc did not make,
names matplotlib or a terminal would read as commands, values that pass validation and then
crash. Each attack ends in one line (or a note saying what was not read), never a traceback
or a hang."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, marc_main, marc_process
from marc.results import LogReader, RunFileError, read_log
from marc.results.mcap_file import MAX_CHUNK, MAX_RATIO

SCENARIO = "name: t\nduration: 0.4\ncontrollers: [{name: PID}]\n"
MAGIC = b"\x89MCAP0\r\n"


def _marc(*args: str, cwd: Path = REPO, timeout: float | None = None, **kw):
    """``marc ARGS`` in this process; in its own process when a ``timeout`` [s] is given
    (an attack that could hang marc must fail the test, not stop the suite)."""
    if timeout is None:
        return marc_main(*args, cwd=cwd, **kw)
    return marc_process(*args, cwd=cwd, timeout=timeout, **kw)


def _one_line(r, code: int, *words: str) -> str:
    """The one ``marc: error:`` line of a refusal with exit status ``code``."""
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("marc: error:")]
    assert len(lines) == 1 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A finished run of 0.4 s: four chunks of 250 ticks."""
    base = tmp_path_factory.mktemp("run")
    (base / "s.yaml").write_text(SCENARIO)
    r = _marc("run", base / "s.yaml", "--out", base / "r")
    assert r.returncode == 0, r.stderr
    return base / "r"


def _records(raw: bytes) -> list[tuple[int, int, int]]:
    """(opcode, start, end) of each record after the magic, up to the footer's end."""
    out, pos = [], len(MAGIC)
    while pos + 9 <= len(raw) - len(MAGIC) + 1:
        op, n = struct.unpack_from("<BQ", raw, pos)
        out.append((op, pos, pos + 9 + n))
        pos += 9 + n
        if op == 0x02:
            break
    return out


def _parts(raw: bytes) -> tuple[bytes, list[bytes], bytes]:
    """The bytes before the first chunk, each chunk with its message indexes, the rest
    (data end, summary, footer, magic)."""
    recs = _records(raw)
    chunks = [i for i, (op, _, _) in enumerate(recs) if op == 0x06]
    head = raw[:recs[chunks[0]][1]]
    groups = []
    for j, i in enumerate(chunks):
        stop = next(k for k in range(i + 1, len(recs)) if recs[k][0] != 0x07)
        groups.append(raw[recs[i][1]:recs[stop][1]])
        if j == len(chunks) - 1:
            tail = raw[recs[stop][1]:]
    return head, groups, tail


def _zstd_zeros(size: int) -> bytes:
    import zstandard
    c = zstandard.ZstdCompressor(level=3).compressobj()
    block = bytes(1 << 20)
    out = [c.compress(block) for _ in range(size >> 20)]
    return b"".join(out) + c.compress(bytes(size % (1 << 20))) + c.flush()


def _chunk(size: int, data: bytes, compression: bytes = b"zstd") -> bytes:
    body = (struct.pack("<QQQI", 0, 0, size, 0) + struct.pack("<I", len(compression))
            + compression + struct.pack("<Q", len(data)) + data)
    return struct.pack("<BQ", 0x06, len(body)) + body


def _peak(args, cwd=REPO) -> tuple[subprocess.CompletedProcess, float]:
    """``marc ARGS`` and the peak resident memory of that process [MiB] (os.wait4)."""
    with tempfile.TemporaryFile("w+") as e, open(os.devnull, "w") as o:
        proc = subprocess.Popen([sys.executable, "-m", "marc", *map(str, args)], stdout=o,
                                stderr=e, cwd=cwd)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        e.seek(0)
        err = e.read()
    return subprocess.CompletedProcess(args, proc.returncode, "", err), usage.ru_maxrss / 1024


# -- failure 5: a compressed-chunk bomb -------------------------------------------------------

@pytest.mark.slow
def test_a_chunk_bomb_is_refused_at_its_first_chunk_in_little_memory(run_dir, tmp_path):
    """The attack: a small run.mcap whose chunks each expand to 1 GiB of zeros. The stated
    size is beyond what marc writes; one just under the bound is beyond the ratio; one
    under both is zeros, which are no records."""
    head, _, _ = _parts((run_dir / "run.mcap").read_bytes())
    gib = _zstd_zeros(1 << 30)
    cases = {"gib": _chunk(1 << 30, gib) * 4,
             "ratio": _chunk(MAX_CHUNK, _zstd_zeros(MAX_CHUNK)) * 4,
             "zeros": _chunk(1 << 16, bytes(1 << 16), b"") * 4}
    assert len(cases["gib"]) < 200_000 and (1 << 30) / len(gib) > MAX_RATIO
    # what the same commands cost on the intact run: the attack may add buffers, not 1 GiB
    intact = shutil.copytree(run_dir, tmp_path / "intact")
    baseline = {command: _peak([command, intact, *extra])[1] for command, extra in
                (("view", ["--html", tmp_path / "ok.html"]), ("plot", []))}
    for name, chunks in cases.items():
        bomb = tmp_path / name
        shutil.copytree(run_dir, bomb)
        (bomb / "run.mcap").write_bytes(head + chunks)
        for command in (["view", bomb, "--html", tmp_path / "v.html"], ["plot", bomb]):
            if name == "zeros":                  # 256 KiB expanded: no memory to watch
                r = marc_main(*command)
            else:
                r, peak = _peak(command)
                assert peak < baseline[command[0]] + 150, (command, peak, baseline)  # 1.15 GB
            line = _one_line(r, 1, str(bomb / "run.mcap"), "byte")
            assert {"gib": "more than marc writes", "ratio": "compression bomb",
                    "zeros": "inside a chunk"}[name] in line
        assert not (bomb / "errors.png").exists()


def test_the_bounds_hold_marcs_own_worst_chunk(tmp_path):
    """A chunk of nothing but zeros as marc writes it (3000 signals that never change, a
    table at rest) stays far inside the ratio bound: the bound refuses bombs, not logs."""
    (tmp_path / "z.py").write_text(
        "class Z:\n    signals = tuple(f's{i}' for i in range(3000))\n"
        "    def __init__(self):\n        for n in self.signals: setattr(self, n, 0.0)\n"
        "    def reset(self, ctx): pass\n    def update(self, obs): return 0.0\n")
    (tmp_path / "z.yaml").write_text(
        "name: z\nduration: 0.3\ntrajectory: {amplitude_deg: 0}\nplant: {kind: ideal}\n"
        "controllers: [{name: Z, kind: python, entry: 'z.py:Z'}]\n")
    r = _marc("run", tmp_path / "z.yaml", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    raw = (tmp_path / "out" / "run.mcap").read_bytes()
    _, chunks, _ = _parts(raw)
    worst = 0.0
    for c in chunks:
        _, _, size, _, n = struct.unpack_from("<QQQII", c, 9)
        (stored,) = struct.unpack_from("<Q", c, 9 + 32 + n)
        worst = max(worst, size / stored)
        assert size < MAX_CHUNK
    assert 100 < worst < MAX_RATIO / 4, worst
    assert len(read_log(tmp_path / "out" / "run.mcap")["Z"]["t"]) == 750


# -- failure 6: files that never end ------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("name", ["summary.json", "run.mcap"])
@pytest.mark.parametrize("kind", ["dev-zero", "fifo"])
def test_a_device_or_fifo_in_a_run_folder_is_one_line(run_dir, tmp_path, name, kind):
    folder = tmp_path / "r"
    shutil.copytree(run_dir, folder)
    (folder / name).unlink()
    if kind == "fifo":
        os.mkfifo(folder / name)
    else:
        os.symlink("/dev/zero", folder / name)
    what = "a FIFO" if kind == "fifo" else "a character device"
    for command in (["plot", folder], ["view", folder, "--html", tmp_path / "v.html"]):
        if command[0] == "view" and name == "summary.json":
            continue                                  # view reads the log, not the summary
        r = _marc(*command, timeout=60)
        line = _one_line(r, 1, str(folder / name), what)
        assert "not a regular file" in line and "missing" not in line


@pytest.mark.slow
def test_a_journal_that_never_ends_is_one_line(tmp_path):
    (tmp_path / "sw.yaml").write_text(
        f"name: sw\nbase: {REPO / 'scenarios' / 'pid_ideal.yaml'}\n"
        "set: {duration: 0.2}\naxes: {plant.J: [0.002]}\ncontrollers: [PID]\n")
    out = tmp_path / "out"
    r = _marc("sweep", tmp_path / "sw.yaml", "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    (out / "points.jsonl").unlink()
    os.symlink("/dev/zero", out / "points.jsonl")
    r = _marc("sweep", tmp_path / "sw.yaml", "--out", out, "--workers", "1", timeout=60)
    _one_line(r, 1, str(out / "points.jsonl"), "symbolic link")
    (out / "points.jsonl").unlink()
    os.mkfifo(out / "points.jsonl")
    r = _marc("sweep", tmp_path / "sw.yaml", "--out", out, "--workers", "1", timeout=60)
    _one_line(r, 1, str(out / "points.jsonl"), "a FIFO, not a regular file")


def test_a_link_loop_as_the_log_is_named_a_loop(run_dir, tmp_path):
    folder = tmp_path / "r"
    shutil.copytree(run_dir, folder)
    (folder / "run.mcap").unlink()
    os.symlink("run.mcap", folder / "run.mcap")
    r = _marc("view", folder, "--html", tmp_path / "v.html")
    _one_line(r, 1, str(folder / "run.mcap"), "symbolic-link loop")


# -- failure 9: chunks out of order or repeated ---------------------------------------------------

def _t(path: Path) -> np.ndarray:
    return read_log(path)["PID"]["t"]


@pytest.mark.slow
@pytest.mark.parametrize("finished", [True, False])
@pytest.mark.parametrize("how", ["swapped", "repeated"])
def test_chunks_out_of_order_are_dropped_and_named(run_dir, tmp_path, how, finished):
    raw = (run_dir / "run.mcap").read_bytes()
    head, chunks, tail = _parts(raw)
    assert len(chunks) == 4
    if how == "swapped":
        chunks = [chunks[0], chunks[2], chunks[1], chunks[3]]
    else:
        chunks = [chunks[0], chunks[1], chunks[1], chunks[2], chunks[3]]
    log = tmp_path / "run.mcap"
    log.write_bytes(head + b"".join(chunks) + (tail if finished else b""))
    reader = LogReader(log)
    if finished and how == "repeated":
        # the inserted bytes move the summary off where the footer says: a damaged file
        with pytest.raises(RunFileError, match="the file is corrupt"):
            list(reader.batches())
        return
    t = np.concatenate([b.t for b in reader.batches() if b.channel == "ticks"])
    assert (np.diff(t) > 0).all()                        # time never runs backwards
    dropped = [n for n in reader.notes if "a chunk dropped" in n]
    assert len(dropped) == 1 and "out of order or repeated" in dropped[0], reader.notes
    assert f"byte {len(head) + len(chunks[0]) + len(chunks[1])}" in dropped[0]
    expected = 1000 if how == "repeated" else 750      # swapped: the late chunk is lost
    assert len(t) == expected
    full = _t(run_dir / "run.mcap")
    assert set(np.round(t * 1e9)) <= set(np.round(full * 1e9))
    # marc view and marc plot say so, and draw what is valid
    folder = tmp_path / "r"
    shutil.copytree(run_dir, folder)
    shutil.copy(log, folder / "run.mcap")
    for command in (["plot", folder], ["view", folder, "--html", tmp_path / "v.html"]):
        r = _marc(*command)
        assert r.returncode == 0, r.stderr
        assert "marc: note:" in r.stderr and "a chunk dropped" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr


def test_a_chunk_whose_header_times_lie_is_dropped(run_dir, tmp_path):
    raw = bytearray((run_dir / "run.mcap").read_bytes())
    head, chunks, _ = _parts(bytes(raw))
    second = bytearray(chunks[1])
    struct.pack_into("<Q", second, 9 + 8, 10**12)        # message_end_time: 1000 s
    log = tmp_path / "run.mcap"
    log.write_bytes(head + chunks[0] + bytes(second) + chunks[2] + chunks[3])
    notes: list[str] = []
    t = read_log(log, notes=notes)["PID"]["t"]
    assert len(t) == 750 and (np.diff(t) > 0).all()
    assert len(notes) == 1 and "its header states log times" in notes[0]


def test_a_killed_runs_log_says_where_reading_stopped(run_dir, tmp_path):
    raw = (run_dir / "run.mcap").read_bytes()
    head, chunks, _ = _parts(raw)
    log = tmp_path / "run.mcap"
    cut = head + chunks[0] + chunks[1] + chunks[2][: len(chunks[2]) // 2]
    log.write_bytes(cut)
    notes: list[str] = []
    assert len(read_log(log, notes=notes)["PID"]["t"]) == 500
    where = len(head) + len(chunks[0]) + len(chunks[1])
    assert notes == [f"{log}: reading stopped at byte {where} of {len(cut)} (a run that did "
                     f"not finish, or a damaged record there): the last {len(cut) - where} "
                     f"bytes are not read"]
    # a bad record header in the middle: the rest (60 % of the file) is said, not hidden
    bad = bytearray(head + chunks[0] + chunks[1] + chunks[2] + chunks[3])
    at = len(head) + len(chunks[0])
    struct.pack_into("<Q", bad, at + 1, 1 << 40)
    log.write_bytes(bytes(bad))
    notes = []
    assert len(read_log(log, notes=notes)["PID"]["t"]) == 250
    assert f"reading stopped at byte {at} of {len(bad)}" in notes[0]


def test_the_crc_still_refuses_a_damaged_chunk(run_dir, tmp_path):
    """Dropping out-of-order chunks is not a way around corruption checks."""
    raw = bytearray((run_dir / "run.mcap").read_bytes())
    head, chunks, _ = _parts(bytes(raw))
    c = bytearray(chunks[1])
    c[-40] ^= 0xFF
    log = tmp_path / "run.mcap"
    log.write_bytes(head + chunks[0] + bytes(c))
    with pytest.raises(RunFileError, match="CRC|decompress|corrupt"):
        read_log(log)


# -- failure 3: marc sweep --out follows marc run's rules ---------------------------------------

SWEEP = ("name: sw\nbase: {base}\nset: {{duration: 0.2}}\naxes: {{plant.J: [0.002]}}\n"
         "controllers: [PID]\n")


def _sweep_file(tmp_path: Path) -> Path:
    path = tmp_path / "sw.yaml"
    path.write_text(SWEEP.format(base=REPO / "scenarios" / "pid_ideal.yaml"))
    return path


def _sweep(tmp_path: Path, out, cwd: Path = REPO, **kw):
    return _marc("sweep", _sweep_file(tmp_path), "--out", out, "--workers", "1", cwd=cwd, **kw)


@pytest.mark.slow
def test_a_sweep_writes_its_marker_and_resumes_into_its_own_folder(tmp_path):
    out = tmp_path / "out"
    assert _sweep(tmp_path, out).returncode == 0
    assert (out / ".marc-sweep").is_file() and (out / "results.csv").is_file()
    r = _sweep(tmp_path, out)
    assert r.returncode == 0 and "nothing to run" in r.stderr, r.stderr
    # a sweep folder of an older marc (no marker) is still resumed
    (out / ".marc-sweep").unlink()
    assert _sweep(tmp_path, out).returncode == 0 and (out / ".marc-sweep").is_file()


def test_a_sweep_never_replaces_a_users_results(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.csv").write_text("my,own\n1,2\n")
    line = _one_line(_sweep(tmp_path, mine), 1, str(mine), "not a marc sweep folder")
    assert "results.csv" in line
    assert (mine / "results.csv").read_text() == "my,own\n1,2\n"
    assert sorted(p.name for p in mine.iterdir()) == ["results.csv"]


@pytest.mark.slow
def test_a_sweep_into_the_current_folder_is_refused(tmp_path):
    (tmp_path / "results.csv").write_text("mine\n")
    for out in (".", "..", "/"):
        _one_line(_sweep(tmp_path, out, cwd=tmp_path), 1, "cannot be a sweep folder")
    assert (tmp_path / "results.csv").read_text() == "mine\n"


@pytest.mark.slow
def test_a_planted_link_is_never_written_through(tmp_path):
    out = tmp_path / "out"
    assert _sweep(tmp_path, out).returncode == 0
    victim = tmp_path / "victim.csv"
    victim.write_text("precious\n")
    (out / "results.csv").unlink()
    os.symlink(victim, out / "results.csv")
    _one_line(_sweep(tmp_path, out), 1, str(out / "results.csv"), "symbolic link")
    assert victim.read_text() == "precious\n"
    link = tmp_path / "link"
    os.symlink(out, link)
    _one_line(_sweep(tmp_path, link), 1, str(link), "symbolic link")


@pytest.mark.slow
def test_sweeps_and_runs_do_not_share_folders(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    run = tmp_path / "run"
    assert _marc("run", tmp_path / "s.yaml", "--out", run).returncode == 0
    before = sorted(p.name for p in run.iterdir())
    _one_line(_sweep(tmp_path, run), 1, str(run), "marc run folder")
    _one_line(_sweep(tmp_path, run / "inner"), 1, "inside the run folder")
    assert sorted(p.name for p in run.iterdir()) == before
    sweep = tmp_path / "sweep"
    assert _sweep(tmp_path, sweep).returncode == 0
    journal = (sweep / "points.jsonl").read_bytes()
    _one_line(_marc("run", tmp_path / "s.yaml", "--out", sweep), 1, str(sweep),
              "marc sweep folder")
    assert (sweep / "points.jsonl").read_bytes() == journal


@pytest.mark.slow
def test_two_sweeps_into_one_folder_are_locked(tmp_path):
    import fcntl
    out = tmp_path / "out"
    assert _sweep(tmp_path, out).returncode == 0
    with open(out / ".marc-sweep") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)   # as a running sweep holds it
        _one_line(_sweep(tmp_path, out), 1, str(out),
                  "another marc sweep or study is writing it")


# -- failure 7: names matplotlib reads as mathtext; an estimator at 1e308 --------------------------

MATH = "PID $5_$10"
ESTIMATOR = '''from marc.control.interface import EstimatorRecord


class Wild:
    def reset(self, ctx):
        self.k = 0

    def update(self, obs):
        return 0.0

    def estimate(self, obs):
        self.k += 1
        return EstimatorRecord(J=1e308 * (self.k % 2), D=-1e308, U=1e300, kappa=1e308,
                               gate=True, updated=True)
'''


@pytest.mark.slow
def test_mathtext_names_and_a_1e308_estimator_draw_every_figure(tmp_path):
    (tmp_path / "wild.py").write_text(ESTIMATOR)
    (tmp_path / "m.yaml").write_text(
        "name: m\nduration: 0.2\nplant: {kind: ideal}\n"
        f"controllers: [{{name: '{MATH}', kind: pid}}, "
        "{name: '$x^$', kind: python, entry: 'wild.py:Wild'}]\n"
        "variants: [{name: '$a_$', set: {plant.J: 0.003}}, {name: b, set: {}}]\n")
    study = tmp_path / "study"
    r = subprocess.run([sys.executable, "-W", "error", "-m", "marc", "run", tmp_path / "m.yaml",
                        "--out", study, "--plot"], capture_output=True, text=True, cwd=REPO,
                       timeout=180)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    for figure in ("study.png", "$a_$/errors.png", "$a_$/estimates.png", "$a_$/pe.png"):
        assert (study / figure).stat().st_size > 10_000, figure
    r = _marc("plot", study / "b")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    r = _marc("compare", tmp_path / "m.yaml", "--out", tmp_path / "cmp", "--set",
              "variants=[]")
    assert r.returncode == 0 and (tmp_path / "cmp" / "compare.png").is_file(), r.stderr
    base = tmp_path / "m1.yaml"
    base.write_text((tmp_path / "m.yaml").read_text().split("variants")[0])
    (tmp_path / "sw.yaml").write_text(f"name: sw\nbase: {base}\naxes: {{plant.J: [0.002, "
                                      f"0.003]}}\ncontrollers: ['{MATH}']\n")
    r = _marc("sweep", tmp_path / "sw.yaml", "--out", tmp_path / "sw", "--workers", "1")
    assert r.returncode == 0 and (tmp_path / "sw" / "sweep.png").is_file(), r.stderr


def test_plain_text_keeps_marcs_own_mathtext():
    """Only a text mathtext cannot parse is drawn as written."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from marc.plots.style import plain_text
    fig = Figure()
    ax = fig.subplots()
    ours = ax.set_title(r"$\kappa$ of PID")
    theirs = ax.set_xlabel(rf"$\kappa$ of {MATH}")
    plain_text(fig)
    assert ours.get_parse_math() and not theirs.get_parse_math()


# -- failure 8: values that pass validation and then crash -----------------------------------------

@pytest.mark.parametrize("override, field, cause", [
    ("timing.Tu=5e-324", "timing.Tu", "subnormal"),
    ("plant.J=5e-324", "plant.J", "subnormal"),
    ("trajectory.move_time=1e308", "trajectory.move_time", "outside"),
    ("trajectory.dwell=1e308", "trajectory.dwell", "outside"),
    ("trajectory.move_time=1e300", "trajectory.move_time", "outside"),
    ("seed=" + "9" * 4301, "seed", "more digits than marc reads"),
    ('name="a\\ud800"', "name", "lone surrogate"),
    ('controllers=[{name: "P\\ud800"}]', "controllers", "lone surrogate"),
])
def test_extreme_values_are_one_line_exit_2_and_leave_nothing(tmp_path, override, field, cause):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "out", "--set", override)
    line = _one_line(r, 2, cause)
    assert f"marc: error: {field}" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]   # no partial folder


@pytest.mark.slow
@pytest.mark.parametrize("where", ["name", "controllers[0].name", "variants[0].name"])
def test_a_lone_surrogate_in_any_name_of_a_file_is_one_line(tmp_path, where):
    text = {"name": 'name: "a\\ud800"\nduration: 0.4\ncontrollers: [{name: PID}]\n',
            "controllers[0].name": 'name: t\nduration: 0.4\ncontrollers: [{name: "P\\ud800"}]\n',
            "variants[0].name": SCENARIO + 'variants: [{name: "v\\ud800", set: {}}]\n'}[where]
    (tmp_path / "u.yaml").write_text(text)
    r = _marc("run", tmp_path / "u.yaml", "--out", tmp_path / "out")
    _one_line(r, 2, f"{tmp_path / 'u.yaml'}: {where}: ", "lone surrogate")
    (tmp_path / "sw.yaml").write_text(f'name: "s\\ud800"\nbase: {tmp_path / "u.yaml"}\n'
                                      "axes: {plant.J: [0.002]}\ncontrollers: [PID]\n")
    r = _marc("sweep", tmp_path / "sw.yaml", "--out", tmp_path / "sw", "--workers", "1")
    _one_line(r, 2, "lone surrogate")


@pytest.mark.parametrize("kind", ["entry", "command"])
def test_a_link_loop_as_an_entry_or_a_command_is_one_line(tmp_path, kind):
    os.symlink("b.py", tmp_path / "a.py")
    os.symlink("a.py", tmp_path / "b.py")
    spec = ('{name: Z, kind: python, entry: "a.py:Z"}' if kind == "entry"
            else '{name: Z, kind: external, command: ["./a.py"]}')
    (tmp_path / "s.yaml").write_text(f"name: t\nduration: 0.4\ncontrollers: [{spec}]\n")
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "out")
    _one_line(r, 2, f"controllers[0].{kind}", "symbolic-link loop")


# -- weak cases: names --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["off", "on", "yes", "no", "Off", "NO"])
def test_yaml_1_1_boolean_words_are_names(tmp_path, name):
    from marc.config import load
    (tmp_path / "s.yaml").write_text(SCENARIO + f"variants: [{{name: {name}, set: {{}}}}]\n")
    assert load(tmp_path / "s.yaml").variants[0].name == name
    (tmp_path / "t.yaml").write_text("name: t\nduration: 0.4\ncontrollers: [{name: " + name
                                     + "}]\n")
    assert load(tmp_path / "t.yaml").controllers[0].name == name


@pytest.mark.parametrize("names, cause", [
    (["summary.json"], "name of a file marc writes"),
    ([".marc-run"], "name of a file marc writes"),
    (["study.png"], "name of a file marc writes"),
    (["Summary.JSON"], "name of a file marc writes"),
    (["Fast", "fast"], "in case only"),
])
def test_variant_names_that_collide_are_refused_at_load(tmp_path, names, cause):
    variants = ", ".join(f"{{name: '{n}', set: {{}}}}" for n in names)
    (tmp_path / "s.yaml").write_text(SCENARIO + f"variants: [{variants}]\n")
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "out")
    _one_line(r, 2, f"variants[{len(names) - 1}].name", cause)
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_marcs_own_files_are_all_reserved():
    from marc.config.names import MARC_FILES
    from marc.runs.folders import FIGURES, RUN_MARKER, SWEEP_FILES
    assert {f"{s}.{e}" for s in FIGURES for e in ("png", "svg")} <= MARC_FILES
    assert {RUN_MARKER} | SWEEP_FILES <= MARC_FILES


@pytest.mark.slow
def test_control_characters_from_a_log_reach_the_terminal_escaped(run_dir, tmp_path):
    """A crafted log whose controller is named with an OSC sequence (it would set the
    terminal's title) is shown with the sequence escaped."""
    raw = (run_dir / "run.mcap").read_bytes()
    evil = b"\x1b]0;pwned\x07"
    assert raw.count(b"/PID/") > 0
    # a chunk's CRC covers its records: rebuild the file through marc's writer instead
    from marc.results import McapLog
    from marc.sim.chunks import Chunk
    n = 10
    z = np.zeros(n)
    chunk = Chunk(t=np.arange(n) * 4e-4, theta_d=z, omega_d=z, alpha_d=z, y=z, theta1=z,
                  theta2=z, coupling_torque=z, u=z, u_ff=z, u_fb=z, disturbance=z, k0=0,
                  estimator=(), signals={})
    log = tmp_path / "evil" / "run.mcap"
    with McapLog(log, 4e-4) as w:
        w.write(f"PID{evil.decode()}", chunk)
    r = _marc("view", log, "--html", tmp_path / "v.html")
    assert r.returncode == 0, r.stderr
    assert "\x1b" not in r.stdout + r.stderr and "\\x1b]0;pwned\\x07" in r.stdout
    r = _marc("view", log, "--controller", "nope")
    assert "\x1b" not in r.stderr and "\\x1b" in r.stderr


def test_the_viewer_answers_loopback_host_names_only():
    import http.client
    import urllib.parse
    from marc.view.meshcat_server import start
    server = start()
    try:
        url = urllib.parse.urlparse(server.web_url)
        status = {}
        for host in ("evil.example", "127.0.0.1.evil.example", "localhost.", "[::2]",
                     f"localhost:{url.port}", f"127.0.0.1:{url.port}", f"[::1]:{url.port}"):
            c = http.client.HTTPConnection(url.hostname, url.port, timeout=30)
            c.putrequest("GET", "/static/", skip_host=True)
            c.putheader("Host", host)
            c.endheaders()
            response = c.getresponse()
            status[host] = response.status
            response.read()
            c.close()
    finally:
        server.stop()
    assert [h for h, s in status.items() if s == 200] == [
        f"localhost:{url.port}", f"127.0.0.1:{url.port}", f"[::1]:{url.port}"], status
    assert all(s == 403 for h, s in status.items() if ":" not in h or "evil" in h), status


# -- weak cases: what the log loses ----------------------------------------------------------------

@pytest.mark.parametrize("Tu, ticks", [(4e-4, 250), (1e-3, 100), (1e-4, 250), (0.1, 1)])
def test_a_chunk_covers_at_most_a_tenth_of_a_second(Tu, ticks):
    from marc.sim.scheduler import chunk_ticks_for
    assert chunk_ticks_for(Tu) == ticks
    assert chunk_ticks_for(Tu) * Tu <= 0.1 * (1 + 1e-9) or ticks == 1


def test_a_killed_run_at_tu_1ms_loses_at_most_a_tenth_of_a_second(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "r", "--set", "timing.Tu=1e-3",
              "--set", "timing.Ty=1e-3", "--set", "timing.Tr=1e-3", "--set",
              "timing.T_rls=1e-3")
    assert r.returncode == 0, r.stderr
    spans = [b.t[-1] - b.t[0] for b in LogReader(tmp_path / "r" / "run.mcap").batches()
             if b.channel == "ticks"]
    assert len(spans) == 4 and max(spans) < 0.1


BAD_SIGNAL = '''class B:
    signals = ("s",)

    def reset(self, ctx):
        self.k, self.s = 0, 0.0

    def update(self, obs):
        self.k += 1
        self.s = "bad" if self.k == 380 else float(self.k)
        return 0.0
'''


def test_a_bad_signal_keeps_the_good_ticks_of_its_chunk(tmp_path):
    (tmp_path / "bad.py").write_text(BAD_SIGNAL)
    (tmp_path / "b.yaml").write_text("name: b\nduration: 0.4\nplant: {kind: ideal}\n"
                                     "controllers: [{name: B, kind: python, entry: 'bad.py:B'}]\n")
    r = _marc("run", tmp_path / "b.yaml", "--out", tmp_path / "b")
    assert r.returncode == 1 and "tick 379" in r.stdout + r.stderr
    log = read_log(tmp_path / "b" / "run.mcap")["B"]
    assert len(log["t"]) == 379                      # ticks 0 .. 378, not the 250 before
    assert list(log["signals.s"][-2:]) == [378.0, 379.0]


# -- weak cases: litter, partial folders -----------------------------------------------------------

@pytest.mark.slow
def test_litter_of_dead_runs_is_cleaned_by_the_next_complete_run(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    # what a SIGKILLed run leaves: its lock and its partial folder (with a log)
    (tmp_path / ".r.lock").write_text("")
    dead = tmp_path / ".r.partial-dead"
    dead.mkdir()
    (dead / ".marc-run").write_text("")
    (dead / "run.mcap").write_bytes(b"\x89MCAP0\r\n")
    (tmp_path / ".other.partial-x").mkdir()                      # another folder's: kept
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "r")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.partial-x", "r", "s.yaml"]
    # a failed run keeps its partial folder (the message names it) and no lock
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "r", "--set",
              "controllers=[{name: P, kind: python, entry: 'nope.py:X'}]")
    assert r.returncode == 2
    assert not (tmp_path / ".r.lock").exists()


@pytest.mark.slow
def test_plot_draws_a_killed_runs_partial_folder_that_view_shows(run_dir, tmp_path):
    partial = tmp_path / ".r.partial-x"
    partial.mkdir()
    shutil.copy(run_dir / ".marc-run", partial)
    raw = (run_dir / "run.mcap").read_bytes()
    (partial / "run.mcap").write_bytes(raw[: len(raw) * 2 // 3])    # no footer: killed
    r = _marc("view", partial, "--html", tmp_path / "v.html")
    assert r.returncode == 0 and "reading stopped at byte" in r.stderr, r.stderr
    r = _marc("plot", partial)
    assert r.returncode == 0, r.stderr
    assert "no summary.json (a run that did not finish)" in r.stderr
    assert "reading stopped at byte" in r.stderr
    assert (partial / "errors.png").stat().st_size > 10_000


# -- weak cases: stray states ---------------------------------------------------------------------

def test_an_impossible_dask_port_is_named_before_anything_runs(tmp_path):
    r = _marc("sweep", _sweep_file(tmp_path), "--out", tmp_path / "o", "--dask",
              "tcp://127.0.0.1:99999")
    _one_line(r, 2, "--dask", "99999", "1 .. 65535")
    assert not (tmp_path / "o").exists()


def test_a_null_section_is_refused_not_read_as_the_defaults(tmp_path):
    (tmp_path / "s.yaml").write_text(SCENARIO + "nominal: null\n")
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "out")
    _one_line(r, 2, "nominal: null, not a mapping")


@pytest.mark.slow
def test_a_sweep_into_a_non_utf8_folder_writes_its_tables(tmp_path):
    out = os.fsencode(tmp_path) + b"/out\xff"
    r = subprocess.run([sys.executable, "-m", "marc", "sweep", str(_sweep_file(tmp_path)),
                        "--out", out, "--workers", "1"], capture_output=True, cwd=REPO,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert {b"results.csv", b"results.parquet", b"points.jsonl"} <= set(os.listdir(out))


@pytest.mark.parametrize("delay", [0.3, 0.6, 1.0, 2.0])
def test_ctrl_c_early_in_a_sweep_and_twice_is_one_line(tmp_path, delay):
    """From marc's first line of code on (``marc/__main__.py``), a Ctrl-C is one line. Before
    it, inside Python's own start (``site`` reading the virtual environment's .pth files:
    about 50 ms, 0.2 s on a loaded machine), Python prints its traceback; no code of marc
    runs yet to prevent it."""
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "marc", "sweep", str(_sweep_file(tmp_path)),
                             "--out", str(tmp_path / "o"), "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.001)
    proc.send_signal(signal.SIGINT)                 # a double Ctrl-C
    out, err = proc.communicate(timeout=120)
    assert "Traceback" not in err and len(err.strip().splitlines()) <= 1, err
    assert proc.returncode in (0, 130, -signal.SIGINT), (proc.returncode, err)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_an_entry_file_that_never_ends_is_one_line(tmp_path, kind):
    entry = tmp_path / "mine.py"
    if kind == "fifo":
        os.mkfifo(entry)
    else:
        os.symlink("/dev/zero", entry)
    (tmp_path / "s.yaml").write_text("name: t\nduration: 0.4\ncontrollers: [{name: Z, kind: "
                                     "python, entry: 'mine.py:Z'}]\n")
    r = _marc("run", tmp_path / "s.yaml", "--out", tmp_path / "out", timeout=60)
    _one_line(r, 2, "controllers[0].entry", "not a regular file")


def test_json_nested_too_deep_is_one_line_not_a_recursion_error(run_dir, tmp_path):
    """summary.json of 100000 nested lists (an attacker's file): read_summary refuses it as
    a RunFileError, as marc export and marc.read_run report it, not a RecursionError."""
    from marc.results import RunFileError, read_summary
    bad = shutil.copytree(run_dir, tmp_path / "deep")
    (bad / "summary.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(RunFileError, match="nested deeper than Python can read"):
        read_summary(bad / "summary.json")
