"""Motor 1's encoder: round-to-nearest quantization, seeded Gaussian noise and the dropout
fault."""

from __future__ import annotations

import math

import numpy as np

from marc.config.plant import Encoder as EncoderConfig
from marc.registry.rates import first_tick_at

__all__ = ["Encoder"]

_NOISE_BLOCK = 4096
"""Noise values drawn at a time."""


class Encoder:
    """Encoder of motor 1: round-to-nearest quantization plus seeded Gaussian noise.

    Parameters
    ----------
    counts_per_rev : int
        Resolution; 0 disables quantization.
    noise : float
        Standard deviation of the added noise [rad]; drawn in blocks from a
        ``numpy.random.default_rng(seed)`` generator, so a seed gives the same sequence.
    seed : int
        Seed of the noise generator.
    dropout : tuple of 2 int, optional
        Fault: reads number ``dropout[0]`` up to ``dropout[1] - 1`` (counted from the reset)
        return the last reading before them.
    """

    def __init__(self, counts_per_rev: int, noise: float, seed: int,
                 dropout: tuple[int, int] | None = None) -> None:
        self.quantum = 2.0 * math.pi / counts_per_rev if counts_per_rev else 0.0
        self.noise = noise
        self.seed = seed
        self.dropout = dropout
        if dropout is not None:
            self.read = self._read_with_dropout
        self.reset()

    @classmethod
    def from_config(cls, cfg: EncoderConfig, Ty: float, seed: int) -> "Encoder":
        """From a :class:`marc.config.Encoder` section; ``Ty`` [s] places the dropout.

        Parameters
        ----------
        cfg : marc.config.Encoder
            The ``plant.encoder`` section.
        Ty : float
            Sampling period [s]; the dropout starts at the first sample at or after
            ``dropout_start``.
        seed : int
            Seed of the noise generator.

        Returns
        -------
        Encoder
        """
        dropout = None
        if cfg.dropout_start is not None and cfg.dropout_samples > 0:
            first = first_tick_at(cfg.dropout_start, Ty)
            dropout = (first, first + cfg.dropout_samples)
        return cls(cfg.counts_per_rev, cfg.noise, seed, dropout)

    def reset(self) -> None:
        """Restart the noise sequence from the seed and the sample count from 0."""
        self._rng = np.random.default_rng(self.seed)
        self._block: list[float] = []
        self._i = 0
        self._n = 0
        self._held = 0.0

    def _read_with_dropout(self, theta: float) -> float:
        """Fault: samples ``dropout[0]`` .. ``dropout[1] - 1`` repeat the last good one."""
        n = self._n
        self._n = n + 1
        first, end = self.dropout
        if first <= n < end:
            return self._held
        self._held = Encoder.read(self, theta)
        return self._held

    def read(self, theta: float) -> float:
        """Encoder reading of the true angle ``theta`` [rad]."""
        q = self.quantum
        try:
            y = q * math.floor(theta / q + 0.5) if q else theta
        except (ValueError, OverflowError):   # NaN or inf: passed on for the scheduler's
            y = theta                         # divergence check to name it
        if self.noise:
            if self._i == len(self._block):
                self._block = (self.noise * self._rng.standard_normal(_NOISE_BLOCK)).tolist()
                self._i = 0
            y += self._block[self._i]
            self._i += 1
        return y


