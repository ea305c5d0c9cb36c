"""Benchmark: the mcap package's readers against marc's on a run's log, whole and damaged.

``python benchmarks/damaged_logs.py [RUN.mcap]`` reads one log (default: a 2 s run of
table3_bench on the ideal plant, written to a temporary folder) with

* marc's reader (:func:`marc.results.log_reader.read_log`: arrays per controller), and
* the mcap package (``mcap`` and ``mcap-protobuf-support``, the test extra): its seeking
  reader (``make_reader``) and its streaming ``NonSeekingReader``, both with
  ``validate_crcs=True`` and in file order, decoding each message with its protobuf schema;

on the log as written, cut at half its size (a killed run), with the first chunk's
declared uncompressed size set to 1 TiB (a size lie), and with one byte of the first
chunk's compressed data flipped. For each it prints what was read (messages, or ticks of
the first controller) or the exception, and the wall time. The mcap readers run in a child
process whose address space is limited to 4 GiB, so that a size lie cannot take the
machine's memory. docs/reports/performance.md records a run of it.
"""

from __future__ import annotations

import resource
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_MCAP_CHILD = r"""
import resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
from mcap.reader import NonSeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory
path, kind = sys.argv[1], sys.argv[2]
t, n = time.perf_counter(), 0
try:
    with open(path, "rb") as f:
        opts = dict(validate_crcs=True, decoder_factories=[DecoderFactory()])
        reader = make_reader(f, **opts) if kind == "seeking" else NonSeekingReader(f, **opts)
        for _ in reader.iter_decoded_messages(log_time_order=False):
            n += 1
    print(f"read {n} messages|{time.perf_counter() - t:.3f}")
except BaseException as exc:
    print(f"{type(exc).__name__} after {n} messages|{time.perf_counter() - t:.3f}")
"""

CASES = ("as written", "cut at half", "chunk size lie (1 TiB)", "a flipped byte")


def damaged(data: bytes, case: str) -> bytes:
    """The log ``data`` damaged as ``case`` says (one of :data:`CASES`).

    Parameters
    ----------
    data : bytes
        A complete MCAP log.
    case : str
        One of :data:`CASES`.

    Returns
    -------
    bytes
    """
    pos = 8                                          # after the magic
    while struct.unpack_from("<B", data, pos)[0] != 0x06:          # the first chunk
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    out = bytearray(data)
    if case == "cut at half":
        return bytes(out[:len(out) // 2])
    if case == "chunk size lie (1 TiB)":
        # chunk: start time, end time (8 + 8), then uncompressed size (8)
        struct.pack_into("<Q", out, pos + 9 + 16, 1 << 40)
    elif case == "a flipped byte":
        out[pos + 200] ^= 0xFF
    return bytes(out)


def marc_reads(path: Path) -> tuple[str, float]:
    """What marc's reader makes of a log, and its wall time [s].

    Parameters
    ----------
    path : Path
        The log.

    Returns
    -------
    str, float
    """
    from marc.results import RunFileError
    from marc.results.stored import read_folder
    t = time.perf_counter()
    try:
        run = read_folder(path)
        n = sum(len(a.get("t", ())) for a in run.arrays.values())
        what = f"read {n} ticks" + (" (says where the log stops)" if run.stopped else "")
    except RunFileError as exc:
        what = f"RunFileError: {str(exc).split(': ', 1)[1][:70]}"
    return what, time.perf_counter() - t


def mcap_reads(path: Path, kind: str) -> tuple[str, float]:
    """What the mcap package's ``kind`` reader makes of a log, and its wall time [s].

    Parameters
    ----------
    path : Path
        The log.
    kind : {"seeking", "streaming"}
        ``make_reader`` or ``NonSeekingReader``.

    Returns
    -------
    str, float
    """
    r = subprocess.run([sys.executable, "-c", _MCAP_CHILD, str(path), kind],
                       capture_output=True, text=True, timeout=600)
    what, _, wall = r.stdout.strip().rpartition("|")
    return (what or r.stderr.strip().splitlines()[-1]), float(wall or "nan")


def _log() -> Path:
    import marc
    folder = Path(tempfile.mkdtemp(prefix="marc-damaged-")) / "run"
    sc = marc.load_scenario(Path(__file__).resolve().parent.parent / "scenarios" /
                            "table3_bench.yaml", overrides={"duration": 2.0})
    marc.run(sc, plant="ideal", out=folder)
    return folder / "run.mcap"


def main() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else _log()
    data = src.read_bytes()
    print(f"{src}: {len(data)} bytes")
    print("| log | marc's reader | wall | mcap make_reader | wall | mcap NonSeekingReader "
          "| wall |\n|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for case in CASES:
            path = Path(tmp) / "run.mcap"
            path.write_bytes(damaged(data, case))
            cells = [marc_reads(path), mcap_reads(path, "seeking"),
                     mcap_reads(path, "streaming")]
            print(f"| {case} | " + " | ".join(f"{w} | {s:.3f} s" for w, s in cells) + " |")


if __name__ == "__main__":
    main()
