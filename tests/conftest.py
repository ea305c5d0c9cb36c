"""Shared helpers for the tests."""

from __future__ import annotations

import copy
import math
import signal
from pathlib import Path

import numpy as np
import pytest

from marc.control import PidController, build_controller, context_for
from marc.scheduler import Chunk, EstimatorEvent, simulate
from marc.trajectory import SCurve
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


def simulate_scenario(sc: Scenario, plant, name: str | None = None, sinks: tuple = (),
                      **kwargs):
    """Run one controller of ``sc`` (the first, or ``name``) on ``plant`` as marc run does.

    Returns the scheduler's RunStats and the controller."""
    cfg = next(c for c in sc.controllers if name is None or c.name == name)
    ctrl = build_controller(cfg)
    stats = simulate(plant, ctrl, SCurve.from_config(sc.trajectory), sc.timing, sc.n_ticks,
                     sinks, context=context_for(sc, plant.u_max), name=cfg.name, **kwargs)
    return stats, ctrl


def table2_pid() -> PidController:
    """PID placed at -10 pi rad/s (on the default nominal model: Table 2's)."""
    return PidController(pole=10 * math.pi)


class Recorder:
    """A scheduler sink that keeps every chunk (tests only)."""

    def __init__(self) -> None:
        self.chunks: dict[str, list[Chunk]] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        self.chunks.setdefault(controller, []).append(copy.deepcopy(chunk))

    def signal(self, controller: str, name: str) -> np.ndarray:
        return np.concatenate([getattr(c, name) for c in self.chunks[controller]])

    def events(self, controller: str) -> list[EstimatorEvent]:
        return [e for c in self.chunks[controller] for e in c.estimator]


@pytest.fixture
def recorder() -> Recorder:
    return Recorder()


@pytest.fixture(scope="session", autouse=True)
def every_summary_matches_the_schema(tmp_path_factory):
    """After the suite: every summary.json it wrote (under pytest's temporary folders) that
    marc's reader accepts is valid against marc/summary.schema.json. (Files the tests break
    on purpose are what the reader refuses; those are left out.)"""
    yield
    import json

    import jsonschema

    from marc.log import RunFileError, read_summary
    from marc.summary import schema
    validator = jsonschema.Draft202012Validator(schema())
    checked, invalid = 0, []
    for path in tmp_path_factory.getbasetemp().rglob("summary.json"):
        try:
            read_summary(path)
        except (RunFileError, OSError, KeyError, TypeError, ValueError):
            continue
        checked += 1
        errors = sorted(validator.iter_errors(json.loads(path.read_text())), key=str)
        if errors:
            invalid.append(f"{path}: {errors[0].message} at {list(errors[0].absolute_path)}")
    assert not invalid, f"{len(invalid)} of {checked} summaries: " + "\n".join(invalid[:5])
