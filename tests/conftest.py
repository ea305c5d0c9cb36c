"""Shared helpers for the tests."""

from __future__ import annotations

import math
import signal
from pathlib import Path

import numpy as np
import pytest

from marc.control import Pid, PidController
from marc.scenario import Scenario, from_dict

# A test run started in the background by a non-interactive shell inherits SIGINT ignored,
# and every marc it starts would too; the Ctrl-C tests need it delivered. A Python handler is
# not inherited through exec, so the marc processes start with the default again.
signal.signal(signal.SIGINT, signal.default_int_handler)

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((REPO / "scenarios").glob("*.yaml"))


def make_scenario(**overrides) -> Scenario:
    """A valid scenario (PID on the bench, 4 s) with top-level sections replaced."""
    data = {"name": "test", "controllers": [{"name": "PID", "kind": "pid"}]}
    data.update(overrides)
    return from_dict(data)


def table2_pid(T: float = 4e-4, u_max: float = 30.54) -> PidController:
    """PID placed at -10 pi rad/s on the Table 2 nominal model."""
    return PidController("PID", Pid.from_poles(20e-4, 10e-3, 10 * math.pi, T, 1e-3, u_max))


class Recorder:
    """A scheduler sink that keeps every chunk (tests only)."""

    def __init__(self) -> None:
        self.chunks: dict[str, list[dict[str, np.ndarray]]] = {}

    def write(self, controller: str, k0: int, chunk: dict[str, np.ndarray]) -> None:
        self.chunks.setdefault(controller, []).append({k: v.copy() for k, v in chunk.items()})

    def signal(self, controller: str, name: str) -> np.ndarray:
        return np.concatenate([c[name] for c in self.chunks[controller]])


@pytest.fixture
def recorder() -> Recorder:
    return Recorder()
