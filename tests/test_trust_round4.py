"""Issue 24, round 4: the newer surfaces attacked (``marc study``, ``marc export``,
``marc.read_run``, CSV references and disturbances, ``--dask``). Each attack ends in one line
``marc: error: ...`` naming the path or field, the value and what was expected (exit 2 for
bad input, 1 for an OS error), with no traceback, no warning and no earlier result lost."""

from __future__ import annotations

import errno
import os
import struct
from pathlib import Path

import pytest

from conftest import REPO, marc_main, marc_process, one_error_line, tiny_study

PID_IDEAL = REPO / "scenarios" / "pid_ideal.yaml"


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory) -> Path:
    """A finished study folder (study file s.yaml beside it)."""
    base = tmp_path_factory.mktemp("study")
    r = marc_main("study", tiny_study(base), "--out", base / "o", "--workers", "1")
    assert r.returncode == 0, r.stderr
    return base / "o"


# -- 1. a study journal that never ends -------------------------------------------------------

@pytest.mark.parametrize("kind", ["fifo", "/dev/zero"])
def test_a_study_journal_that_never_ends_isone_error_line(study_dir, tmp_path, kind):
    """Already held before this round (the study reads its journal through the sweep's
    read_journal, which uses read_regular): one line, exit 1, no hang."""
    out = tmp_path / "o"
    os.mkdir(out)
    for f in study_dir.iterdir():
        if f.name != "points.jsonl":
            (out / f.name).write_bytes(f.read_bytes())
    if kind == "fifo":
        os.mkfifo(out / "points.jsonl")
    else:
        os.symlink(kind, out / "points.jsonl")
    r = marc_process("study", study_dir.parent / "s.yaml", "--out", out, "--workers", "1",
                     timeout=60)
    one_error_line(r, 1, str(out / "points.jsonl"),
              "a FIFO, not a regular file" if kind == "fifo" else "symbolic link")
    assert (out / "study.csv").read_bytes() == (study_dir / "study.csv").read_bytes()


# -- 2. CSV tables of extreme values ----------------------------------------------------------

def _csv_scenario(tmp_path: Path, table: str, disturbance: bool = False) -> Path:
    (tmp_path / "t.csv").write_text(table)
    where = ("plant: {disturbances: [{kind: csv, file: t.csv}]}\n" if disturbance else
             "trajectory: {profile: csv, file: t.csv}\n")
    (tmp_path / "s.yaml").write_text(f"name: c\nduration: 0.4\n{where}"
                                     "controllers: [{name: PID}]\n")
    return tmp_path / "s.yaml"


@pytest.mark.parametrize("table, disturbance, words", [
    ("t,theta\n0,0\n0.1,1e308\n0.2,-1e308\n0.3,0\n", False,
     ["line 3, column theta: 1e+308 rad", "beyond +-62.8319 rad", "ten turns"]),
    ("t,theta_deg\n0,0\n0.1,-3601\n0.2,0\n0.3,0\n", False, ["line 3, column theta", "ten turns"]),
    ("t,theta,omega\n0,0,0\n0.1,1,1e308\n0.2,0,0\n0.3,0,0\n", False,
     ["line 3, column omega: 1e+308 rad/s", "rad/s"]),
    ("t,theta,alpha\n0,0,0\n0.1,1,-1e308\n0.2,0,0\n0.3,0,0\n", False,
     ["line 3, column alpha", "rad/s^2"]),
    ("t,theta\n0,0\n1e8,1\n2e8,0\n3e8,0\n", False,
     ["line 3, column t: 1e+08 s", "beyond +-1e+07 s"]),
    ("t,theta\n0,0\n1e-300,1\n2e-300,0\n0.3,0\n", False,
     ["between t = 0.0 s and 1e-300 s", "spline of theta cannot be built"]),
    ("t,theta\n0,0\n1e-300,1\n2e-300,0\n0.3,0\n0.4,0\n", False,
     ["between t = 0.0 s and 1e-300 s", "spline of theta overflows"]),
    ("t,theta\n0,0\n5e-324,1\n0.2,0\n0.3,0\n", False,
     ["between t = 0.0 s and 5e-324 s", "theta changes by 1 rad", "slope overflows"]),
    ("t,torque\n0,0\n0.1,1e308\n0.2,-1e308\n", True,
     ["plant.disturbances[0]", "line 3, column torque: 1e+308 N m", "beyond +-10000 N m"]),
    ("t,torque\n0,0\n1e308,1\n", True, ["line 3, column t: 1e+308 s"]),
])
def test_a_csv_table_of_extreme_values_is_refused_at_load(tmp_path, table, disturbance, words):
    """Before: accepted at load, then "the loop is unstable" with scipy's RuntimeWarnings on
    stderr, or scipy's "`dydx` must contain only finite values" naming no file."""
    r = marc_main("run", _csv_scenario(tmp_path, table, disturbance), "--out", tmp_path / "r")
    line = one_error_line(r, 2, str(tmp_path / "t.csv"), *words)
    assert "expected" in line or "beyond" in line
    assert not (tmp_path / "r").exists()


def test_a_csv_table_within_the_limits_still_runs(tmp_path):
    r = marc_main("run", _csv_scenario(tmp_path, "t,theta_deg\n0,0\n0.1,3600\n0.2,0\n0.3,0\n"),
                  "--out", tmp_path / "r")
    assert "Warning" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "r" / "summary.json").exists()


# -- 3, 4, 11: study files that cannot mean what they say -------------------------------------

@pytest.mark.parametrize("vary, body, words", [
    (None, "expect: [{metric: PID.rmsd, min: 2.0, max: 1.0}]\n",
     ["expect[0].max: 1.0 is below min (2.0)", "expected min <= max"]),
    (None, "accept: [{metric: PID.rmsd, min: 0.5, max: 0.1}]\n",
     ["accept[0].max: 0.1 is below min (0.5)"]),
    ("plant.J: {uniform: [-1, 1]}", "",
     ["vary.plant.J: -1.0 kg m^2", "at the range's low end, -1.0", "expected a distribution"]),
    ("trajectory.amplitude_deg: {uniform: [10, 4000]}", "",
     ["vary.trajectory.amplitude_deg", "the range's high end, 4000.0"]),
    ("plant.J: {normal: [0.002, 1.0]}", "", ["vary.plant.J", "its lowest sample"]),
    ("plant.J: {dist: choice, values: [0.002, -1], weights: [1, 1e-9]}", "",
     ["vary.plant.J", "its choice, -1"]),
    ("plant.J: {log_uniform: [-1, 1]}", "", ["vary.plant.J.low: -1.0 is not positive"]),
    ("plant.J: {uniform: [-1e308, 1e308]}", "",
     ["vary.plant.J.high: 1e+308", "width overflows", "expected high - low below"]),
    ("plant.J: {truncated_normal: [0, 1, -1e308, 1e308]}", "", ["width overflows"]),
    (None, "set: {duration: 0.2, plant.J: 0.002}\n",
     ["set.plant.J: sets plant.J, which vary.plant.J varies", "not both"]),
    (None, "set: {duration: 0.2, plant: {J: 0.002}}\n", ["set.plant: sets plant.J"]),
])
def test_a_study_that_cannot_mean_what_it_says_isone_error_line(tmp_path, vary, body, words):
    """Before: min > max accepted (the claim never holds); a range of J through -1 ran,
    its negative points failing as rows (exit 1); uniform over +-1e308 gave scipy's
    RuntimeWarning; a key both set and varied ran silently with one of the two."""
    path = tiny_study(tmp_path, **({"vary": vary} if vary else {}))
    if body.startswith("set:"):
        path.write_text(path.read_text().replace("set: {duration: 0.2}\n", body))
    else:
        path.write_text(path.read_text() + body)
    r = marc_main("study", path, "--out", tmp_path / "o", "--workers", "1")
    one_error_line(r, 2, *words)
    assert not (tmp_path / "o").exists()


def test_a_set_key_beside_a_varied_one_is_no_overlap(tmp_path):
    path = tiny_study(tmp_path)
    path.write_text(path.read_text().replace("set: {duration: 0.2}",
                                             "set: {duration: 0.2, plant: {D: 0.01}}"))
    from marc.studies.study_file import load_study
    assert load_study(path).sweep.size == 4


# -- 12: a study of a study ---------------------------------------------------------------------

@pytest.mark.parametrize("given, words", [
    ("", ["is a study folder (marc study's output), not a study file",
          "expected a study YAML file", "--report"]),
    ("study.csv", ["is a table marc study or marc sweep writes, not a study file"]),
    ("points.jsonl", ["is a journal marc study or marc sweep writes"]),
    ("report.md", ["is a report"]),
])
def test_a_study_of_a_study_says_what_it_was_given(study_dir, tmp_path, given, words):
    """Before: "o: a directory, not a regular file", "the top level is not a mapping",
    "not valid YAML (expected '<document start>' ...)"."""
    r = marc_main("study", study_dir / given if given else study_dir, "--out", tmp_path / "o")
    one_error_line(r, 2, str(study_dir / given if given else study_dir), *words)
    assert not (tmp_path / "o").exists()


# -- 5. a tampered study.csv ------------------------------------------------------------------

@pytest.mark.parametrize("where, words", [
    (0, ["line 2 repeats the header"]),
    (3, ["line 4 repeats the header"]),
    (None, ["line 6 repeats the header"]),
    ("row", ["line 4 repeats line 3 (sample 1, controller PID)",
             "expected one row per sample and controller"]),
])
def test_a_tampered_study_table_is_refused_naming_the_line(study_dir, tmp_path, where, words):
    """Before: a data row pasted twice was read as a fifth sample (exit 0, the statistics
    over it), a header repeated said only "is not this study's table"."""
    out = tmp_path / "o"
    out.mkdir()
    for f in study_dir.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    lines = (out / "study.csv").read_text().splitlines(True)
    if where == "row":
        lines.insert(3, lines[2])
    else:
        lines.insert(len(lines) if where is None else where, lines[0])
    (out / "study.csv").write_text("".join(lines))
    report = (out / "report.md").read_bytes()
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    one_error_line(r, 1, str(out / "study.csv"), *words)
    assert (out / "report.md").read_bytes() == report


# -- 6. --dask at a server that is not Dask's ---------------------------------------------------

@pytest.fixture
def garbage_server():
    """A TCP server on a loopback port that answers every connection with bytes (seeded
    random ones, then 0xff) until the peer goes."""
    import random
    import socket
    import threading
    server = socket.create_server(("127.0.0.1", 0))
    rng = random.Random(24)

    def serve(conn):
        with conn:
            try:
                conn.sendall(rng.randbytes(1 << 16) + b"\xff" * (1 << 16))
                conn.recv(1 << 16)
            except OSError:
                pass

    def accept():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            threading.Thread(target=serve, args=(conn,), daemon=True).start()

    threading.Thread(target=accept, daemon=True).start()
    yield server.getsockname()[1]
    server.close()


@pytest.mark.parametrize("command", ["study", "sweep"])
def test_dask_at_a_server_that_answers_garbage_isone_error_line(tmp_path, garbage_server, command):
    """Before: "MemoryError: Unable to allocate 6.33 EiB ..." or "not a Dask scheduler
    address (Maximum allowed dimension exceeded)"."""
    import time
    given = (tiny_study(tmp_path) if command == "study" else
             tmp_path / "sw.yaml")
    if command == "sweep":
        given.write_text(f"name: sw\nbase: {PID_IDEAL}\nset: {{duration: 0.2}}\n"
                         "axes: {plant.J: [0.002]}\ncontrollers: [PID]\n")
    start = time.monotonic()
    r = marc_process(command, given, "--out", tmp_path / "o", "--dask",
                     f"tcp://127.0.0.1:{garbage_server}", timeout=60)
    assert time.monotonic() - start < 25
    one_error_line(r, 1, f"--dask tcp://127.0.0.1:{garbage_server}",
              "answered with bytes that are not Dask's protocol", "expected a Dask scheduler")
    assert not (tmp_path / "o" / "study.csv").exists()


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:99999", "tcp://127.0.0.1:abc",
                                     "udp://127.0.0.1:8786", ":8786", "tcp://host",
                                     "not an address"])
def test_a_dask_address_that_cannot_be_one_is_exit_2_at_once(tmp_path, address):
    """Before (marc study): exit 1 after 10 s ("no Dask scheduler answered") for 99999, exit
    1 "invalid literal for int()" for abc."""
    r = marc_main("study", tiny_study(tmp_path), "--out", tmp_path / "o", "--dask", address)
    one_error_line(r, 2, "--dask", repr(address), "1 .. 65535")
    assert not (tmp_path / "o").exists()


# -- 7, 10. exports and studies on a damaged log or a full disk ---------------------------------

@pytest.fixture
def exported(tmp_path):
    """A run of 0.4 s and its CSV export (RUN/csv)."""
    (tmp_path / "s.yaml").write_text("name: t\nduration: 0.4\ncontrollers: [{name: PID}]\n")
    assert marc_main("run", tmp_path / "s.yaml", "--out", tmp_path / "r").returncode == 0
    assert marc_main("export", tmp_path / "r").returncode == 0
    return tmp_path / "r"


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _full(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_cut_log_does_not_replace_an_earlier_export(exported):
    """Before: the export of the first half of the log replaced the whole one (exit 1)."""
    before = _files(exported / "csv")
    log = exported / "run.mcap"
    os.truncate(log, log.stat().st_size // 2)
    r = marc_main("export", exported)
    one_error_line(r, 1, str(log), "read up to byte", f"the earlier export in {exported / 'csv'} "
                                                 "is kept")
    assert _files(exported / "csv") == before
    assert sorted(p.name for p in exported.iterdir()) == sorted(
        [".marc-run", "csv", "foxglove_layout.json", "run.mcap", "summary.json"])
    r = marc_main("export", exported, "--out", exported.parent / "part")   # a new folder
    assert r.returncode == 1 and (exported.parent / "part" / "PID.csv").exists()


def test_an_export_on_a_full_disk_names_its_folder_and_keeps_the_earlier(exported,
                                                                       monkeypatch):
    import pandas as pd
    before = _files(exported / "csv")
    monkeypatch.setattr(pd.DataFrame, "to_csv", _full)
    r = marc_main("export", exported)
    one_error_line(r, 1, "the disk is full (No space left on device)",
                   f"writing {exported / 'csv'}")
    assert _files(exported / "csv") == before
    assert [p.name for p in exported.iterdir() if p.name.startswith(".csv")] == []


class _FullDisk:
    """A file whose writes fail as on a full disk."""

    def __init__(self, f):
        self.f = f

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.f.close()

    write = flush = staticmethod(_full)


def test_a_study_on_a_full_disk_names_the_file_and_keeps_its_table(study_dir, tmp_path,
                                                                  monkeypatch):
    """Before: "the disk is full (No space left on device)", naming no file; study.csv was
    written in place, so a full disk left half a table."""
    import builtins

    import marc.sweep.runner as runner
    import pandas as pd
    monkeypatch.setattr(runner, "open", lambda *a, **k: _FullDisk(builtins.open(*a, **k)),
                        raising=False)
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", tmp_path / "new",
                  "--workers", "1")
    one_error_line(r, 1, "the disk is full", f"writing {tmp_path / 'new' / 'points.jsonl'}")
    monkeypatch.undo()
    out = tmp_path / "o"
    out.mkdir()
    for f in study_dir.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    monkeypatch.setattr(pd.DataFrame, "to_csv", _full)
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--workers", "1")
    assert "nothing to run" in r.stderr
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip().splitlines()[-1] == (f"marc: error: the disk is full (No space "
                                                 f"left on device) writing {out / 'study.csv'}")
    assert _files(out) == _files(study_dir)


# -- 8. a run.mcap that is no file, or a file extended --------------------------------------------

@pytest.mark.parametrize("name", ["run.mcap", "summary.json"])
@pytest.mark.parametrize("kind, what", [("fifo", "a FIFO, not a regular file"),
                                        ("dir", "a directory, not a regular file"),
                                        ("/dev/zero", "a character device, not a regular file"),
                                        ("loop", "a symbolic-link loop")])
def test_a_run_file_that_is_no_file_is_named_for_what_it_is(exported, name, kind, what):
    """Before: "not a folder written by marc run (summary.json but no run.mcap)", exit 2."""
    import marc
    from marc.results import RunFileError
    path = exported / name
    path.unlink()
    {"fifo": os.mkfifo, "dir": os.mkdir}.get(kind, lambda p: os.symlink(
        name if kind == "loop" else kind, p))(path)
    before = _files(exported / "csv")
    r = marc_main("export", exported)
    one_error_line(r, 1, str(path), what)
    assert _files(exported / "csv") == before
    with pytest.raises(RunFileError, match=f"{path}: {what}"):
        marc.read_run(exported)


def test_a_log_extended_with_zeros_says_where_its_data_end(exported, tmp_path):
    """Before: "read up to byte None of 1073741824"."""
    import marc
    log = exported / "run.mcap"
    size = log.stat().st_size
    os.truncate(log, 1 << 30)                          # sparse: costs no disk
    run = marc.read_run(exported)
    assert run.stopped.startswith(f"{log}: the log's data end at byte ")
    assert f"but no footer ends the file at byte {1 << 30}" in run.stopped
    assert "None" not in run.stopped and "expected its footer at its end" in run.stopped
    end = int(run.stopped.split("end at byte ")[1].split(",")[0])
    assert size - 4096 < end < size                    # the summary and footer follow it
    assert len(run.controllers["PID"].frames["ticks"]) == 1000     # every tick read


# -- 9. a chunk bomb is refused before it is decompressed --------------------------------------

def _bomb(content: int, declared: int, compression: str) -> bytes:
    """A chunk record of ``content`` zero bytes, compressed, declaring ``declared``."""
    if compression == "zstd":
        import zstandard
        c = zstandard.ZstdCompressor(write_content_size=False).compressobj()
        data = b"".join(c.compress(bytes(1 << 20)) for _ in range(content >> 20)) + c.flush()
    else:
        import lz4.frame
        data = lz4.frame.compress(bytes(content))
    body = (struct.pack("<QQQI", 0, 0, declared, 0) + struct.pack("<I", len(compression))
            + compression.encode() + struct.pack("<Q", len(data)) + data)
    return struct.pack("<BQ", 0x06, len(body)) + body


def _before_first_chunk(raw: bytes) -> bytes:
    pos = 8
    while raw[pos] != 0x06:
        pos += 9 + struct.unpack_from("<Q", raw, pos + 1)[0]
    return raw[:pos]


@pytest.mark.parametrize("compression, content, declared, words", [
    ("zstd", 256 << 20, 256 << 20, "more than marc writes (64 MiB)"),
    ("lz4", 256 << 20, 256 << 20, "more than marc writes (64 MiB)"),
    ("zstd", 64 << 20, 64 << 20, "a ratio beyond 4096"),   # zstd's zeros: 1 : 30,000
    ("lz4", 64 << 20, 64 << 20, None),                     # lz4's best is 1 : 255: within
    ("zstd", 80 << 20, 1 << 20, "does not decompress"),    # chunks that state less than
    ("lz4", 80 << 20, 1 << 20, "fails its CRC"),           # they hold
])
def test_a_chunk_bomb_is_refused_before_it_is_decompressed(exported, monkeypatch, compression,
                                                           content, declared, words):
    """Held already: the stated size and the ratio are checked before any decompression,
    and a chunk that states less than it holds is decompressed into at most what it states
    (zstd's max_output_size, lz4's max_length); a spy on both decompressors shows it."""
    import lz4.frame
    import zstandard

    import marc
    from marc.results import RunFileError
    log = exported / "run.mcap"
    log.write_bytes(_before_first_chunk(log.read_bytes()) + _bomb(content, declared,
                                                                   compression))
    bounds: list[int] = []
    real_z, real_l = zstandard.ZstdDecompressor, lz4.frame.LZ4FrameDecompressor

    class Z:
        def decompress(self, data, max_output_size=0):
            bounds.append(max_output_size)
            return real_z().decompress(data, max_output_size=max_output_size)

    class L:
        def decompress(self, data, max_length=-1):
            bounds.append(max_length)
            return real_l().decompress(data, max_length=max_length)

    monkeypatch.setattr(zstandard, "ZstdDecompressor", Z)
    monkeypatch.setattr(lz4.frame, "LZ4FrameDecompressor", L)
    with pytest.raises(RunFileError) as error:
        marc.read_run(exported)
    message = str(error.value)
    assert message.startswith(f"{log}: ") and "byte" in message, message
    if words is not None and "decompress" not in words and "CRC" not in words:
        assert bounds == [], bounds                    # refused before decompressing
    else:
        assert len(bounds) == 1 and 0 < bounds[0] <= declared + 1, bounds
    assert words is None or words in message, message
