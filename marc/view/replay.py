"""A replay read from a run's log: the ticks a replay shows (a frame rate's worth), and the
refusal of a folder that holds variants."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from marc.results import RunFileError, read_log, read_summary
from marc.results.log_reader import Pick
from marc.results.summary import RunSummary, StudySummary

__all__ = ["load_run", "frame_picker", "keyframes", "StudyFolderError", "FPS", "MAX_FRAMES"]


if TYPE_CHECKING:
    pass

FPS = 30
"""Animation frames per second of replay [1/s]."""

MAX_FRAMES = 5000
"""Keyframes per controller at most (about): a 600 s run at speed 1 has 18,000 frames and
gets a keyframe every 4 (0.13 s), interpolated between by three.js."""

_SHOWN = {"ticks": ("theta_d", "theta1", "theta2", "error")}


def frame_picker(period: float) -> Pick:
    """Select the ticks a replay shows: the first at or after each multiple of ``period``.

    Parameters
    ----------
    period : float
        Simulated time between animation frames [s] (``speed / fps``).

    Returns
    -------
    callable
        A ``pick(controller, group, t)`` for :meth:`marc.results.LogReader.batches`; it keeps
        tick i when ``floor(t_i / period) > floor(t_(i-1) / period)`` (the first tick of
        every frame), the same ticks in every channel.
    """
    last: dict[tuple[str, str], float] = {}

    def pick(controller: str, group: str, t: np.ndarray) -> np.ndarray:
        frame = np.floor(t / period)
        before = np.empty_like(frame)
        before[0] = last.get((controller, group), -math.inf)
        before[1:] = frame[:-1]
        last[(controller, group)] = float(frame[-1])
        return frame > before

    return pick


def keyframes(times: dict[str, np.ndarray], period: float, max_frames: int = MAX_FRAMES
              ) -> tuple[int, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The animation frames of logged runs and the tick each one shows.

    Frame j is at j * ``period`` of the run and shows its first tick at or after that time
    (counted as :func:`frame_picker` counts). With more than ``max_frames`` frames only
    every ``stride``-th frame (2, 4, 8, ...) and the last are kept.

    Parameters
    ----------
    times : dict of str to ndarray
        Controller -> tick times [s] (all ticks, or those :func:`frame_picker` kept).
    period : float
        Simulated time between frames [s].
    max_frames : int
        Frames per controller at most (before the last is added).

    Returns
    -------
    stride : int
        Frames per keyframe.
    frames : dict
        Controller -> (frame numbers, indices into its ``times``), for the controllers
        with at least one tick.
    """
    counted = {name: np.floor(t / period) for name, t in times.items() if len(t)}
    n_frames = {name: int(c[-1]) + 1 for name, c in counted.items()}
    stride = 1
    while max(n_frames.values(), default=0) > stride * max(max_frames, 1):
        stride *= 2
    frames = {}
    for name, c in counted.items():
        j = np.unique(np.r_[np.arange(0, n_frames[name], stride), n_frames[name] - 1])
        frames[name] = (j, np.minimum(np.searchsorted(c, j), len(c) - 1))
    return stride, frames


class StudyFolderError(Exception):
    """A folder of a scenario with variants, not of one run: the message names the variants
    and how to view one.

    Parameters
    ----------
    folder : Path
        The study's folder.
    summary : StudySummary
        Its ``summary.json``.
    """

    def __init__(self, folder: Path, summary: StudySummary) -> None:
        self.variants = list(summary.variants)
        first = folder / self.variants[0] if self.variants else folder / "VARIANT"
        super().__init__(
            f"{folder}: the study {summary.scenario} has {len(self.variants)} variants, a run "
            f"folder each ({', '.join(self.variants)}); view one: marc view {first}")


def _refuse_a_study(folder: Path) -> None:
    """Raise :class:`StudyFolderError` if ``folder`` holds a study's ``summary.json``."""
    try:
        summary = read_summary(folder / "summary.json")
    except (RunFileError, OSError):
        return                                          # not a readable study: not one
    if isinstance(summary, StudySummary):
        raise StudyFolderError(folder, summary)


def load_run(path: str | Path, speed: float | None = None, fps: int = FPS,
             notes: list[str] | None = None) -> tuple[dict[str, dict[str, np.ndarray]], str]:
    """Read the log of a run folder or an ``.mcap`` file for a replay.

    Parameters
    ----------
    path : str or Path
        A folder written by ``marc run`` or its ``run.mcap``.
    speed : float, optional
        Replay speed (simulated seconds per second): read only the ticks a replay at
        ``speed`` and ``fps`` shows (:func:`frame_picker`), so a long run costs memory in
        proportion to its frames, not its ticks. Every tick when None.
    fps : int
        Animation frames per second.
    notes : list of str, optional
        Receives a line for each part of the log not read (see
        :attr:`marc.results.LogReader.notes`).

    Returns
    -------
    log : dict
        As :func:`marc.results.read_log` (``t``, ``theta_d``, ``theta1``, ``theta2``, ``error``
        when ``speed`` is given), for the controllers with at least one logged tick.
    title : str
        Name to show (the folder's name).

    Raises
    ------
    FileNotFoundError
        If there is no log there.
    StudyFolderError
        If ``path`` is the folder of a scenario with variants (one run folder each).
    marc.results.RunFileError
        If the log is empty, not MCAP or corrupt, or has no complete tick (with the first
        failure the run's ``summary.json`` records, when there is one).
    """
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    mcap = path / "run.mcap" if path.is_dir() else path
    if not os.path.lexists(mcap):                    # there but not a file: the reader says what
        _refuse_a_study(folder)
        if (folder / "summary.json").is_file():
            raise RunFileError(f"{mcap}: missing, though {folder / 'summary.json'} is there "
                               f"(the run's log was moved or deleted)")
        raise FileNotFoundError(f"{path}: no run.mcap (not a folder written by marc run)")
    if speed is None:
        log = read_log(mcap, notes=notes)
    else:
        log = read_log(mcap, _SHOWN, frame_picker(speed / fps), notes)
    log = {name: a for name, a in log.items() if len(a["t"])}
    if not log:
        why = ""
        if (folder / "summary.json").is_file():
            try:
                summary = read_summary(folder / "summary.json")
            except (RunFileError, OSError):
                summary = None
            if isinstance(summary, RunSummary):
                why = summary.failure_note()
        raise RunFileError(f"{mcap}: nothing to show: no controller has a logged tick{why}")
    return log, folder.name
