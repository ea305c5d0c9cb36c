"""Streaming min/max decimation of long time series for figures.

A 600 s run has 1.5 million ticks per controller; a figure is about a thousand pixels wide.
:class:`MinMaxDecimator` takes a series chunk by chunk and keeps, for each of at most
``buckets`` equal time buckets, the first, the smallest, the largest and the last sample
(the "M4" rule): at most 4 * ``buckets`` points, each one a sample of the series at its own
time. With at least one bucket per pixel column the line drawn through them covers the same
pixels as the full series, and every extreme, the run's largest error included, is kept
exactly.

Buckets start at width ``resolution`` and double whenever the series spans more than
``buckets`` of them, so the length of the series need not be known in advance. Bucket keys
are integers (``floor(t / resolution) >> level``): a doubled bucket is exactly the union of
two, so reducing the kept points again is exact.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MinMaxDecimator", "decimate"]


class MinMaxDecimator:
    """Keep the first, min, max and last sample of each time bucket of a streamed series.

    Parameters
    ----------
    buckets : int
        Largest number of buckets (at least 1); the result has at most 4 * ``buckets``
        points.
    resolution : float
        Narrowest bucket [s] (the unit of ``t``); series shorter than ``buckets`` *
        ``resolution`` with samples further apart than it are kept whole.
    batch : int
        Samples buffered before they are reduced (memory is about 16 * (``batch`` + 4 *
        ``buckets``) bytes).

    Raises
    ------
    ValueError
        If ``buckets`` < 1 or ``resolution`` <= 0.
    """

    def __init__(self, buckets: int = 2000, resolution: float = 1e-4,
                 batch: int = 1 << 16) -> None:
        if buckets < 1 or not resolution > 0:
            raise ValueError(f"buckets = {buckets} must be >= 1 and resolution = "
                             f"{resolution} > 0")
        self.buckets = int(buckets)
        self.resolution = float(resolution)
        self.batch = int(batch)
        self.level = 0                                  # bucket width: resolution * 2**level
        self.count = 0                                  # finite samples added
        self._t = np.zeros(0)
        self._y = np.zeros(0)
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []
        self._n_pending = 0

    def add(self, t: np.ndarray, y: np.ndarray) -> None:
        """Add samples (times non-decreasing, after those added before).

        Parameters
        ----------
        t : ndarray, shape (n,)
            Times [s].
        y : ndarray, shape (n,)
            Values; non-finite ones are dropped (a figure cannot draw them).
        """
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        finite = np.isfinite(y) & np.isfinite(t)
        if not finite.all():
            t, y = t[finite], y[finite]
        if len(t) == 0:
            return
        self.count += len(t)
        self._pending.append((t, y))
        self._n_pending += len(t)
        if self._n_pending >= self.batch:
            self._reduce()

    def _reduce(self) -> None:
        if not self._pending:
            return
        t = np.concatenate([self._t] + [p[0] for p in self._pending])
        y = np.concatenate([self._y] + [p[1] for p in self._pending])
        self._pending, self._n_pending = [], 0
        base = np.floor(t / self.resolution).astype(np.int64)
        while True:
            key = base >> self.level
            if key[-1] - key[0] < self.buckets:
                break
            self.level += 1
        keep = _m4(key, y)
        self._t, self._y = t[keep], y[keep]

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """The kept samples in time order.

        Returns
        -------
        t : ndarray, shape (m,)
            Times [s], m <= 4 * ``buckets``.
        y : ndarray, shape (m,)
            Values at those times.
        """
        self._reduce()
        return self._t.copy(), self._y.copy()


def _m4(key: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices (sorted) of the first, min, max and last sample of each run of equal keys
    (keys non-decreasing); ties go to the earliest sample."""
    n = len(key)
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    stop = np.r_[start[1:], n] - 1
    by_value = np.lexsort((np.arange(n), y, key))       # per bucket by value, then time
    lo = by_value[start]                                # the smallest of each bucket
    # The largest, earliest on ties: the last of each bucket sorted by (value, -time).
    hi = np.lexsort((-np.arange(n), y, key))[stop]
    return np.unique(np.concatenate([start, lo, hi, stop]))


def decimate(t: np.ndarray, y: np.ndarray, buckets: int = 2000,
             resolution: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """Decimate a whole series at once (see :class:`MinMaxDecimator`).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times [s], non-decreasing.
    y : ndarray, shape (n,)
        Values.
    buckets : int
        Largest number of buckets.
    resolution : float
        Narrowest bucket [s].

    Returns
    -------
    t, y : ndarray, shape (m,)
        The kept samples, m <= 4 * ``buckets``.
    """
    d = MinMaxDecimator(buckets, resolution)
    d.add(t, y)
    return d.result()
