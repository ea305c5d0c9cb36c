"""Shared helpers for the tests."""

from __future__ import annotations

import contextlib
import copy
import io
import math
import os
import signal
import subprocess
import sys
import tempfile
import traceback
import warnings
from pathlib import Path

import numpy as np
import pytest

from marc.analysis.metrics import IntersampleError, TrackingError
from marc.config import PlantConfig, Scenario, Timing, from_dict
from marc.control import PidController
from marc.registry.rates import Rates
from marc.runs.build import build_run, context_for
from marc.sim.bench import BenchPlant
from marc.sim.chunks import Chunk, EstimatorEvent
from marc.sim.description import describe_plant
from marc.sim.ideal import IdealPlant
from marc.sim.scheduler import simulate
from marc.sim.trajectory import SCurve

# A test run started in the background by a non-interactive shell inherits SIGINT ignored,
# and every marc it starts would too; the Ctrl-C tests need it delivered. A Python handler is
# not inherited through exec, so the marc processes start with the default again.
signal.signal(signal.SIGINT, signal.default_int_handler)

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((REPO / "scenarios").glob("*.yaml"))


def marc_main(*args, cwd=None, env=None, timeout=None) -> subprocess.CompletedProcess:
    """``marc ARGS`` run in this process by :func:`marc.cli.main.main`, seen as a test sees a
    ``python -m marc`` process (``subprocess.run(..., capture_output=True, text=True)``).

    What a process would print on its stdout and stderr (file descriptors 1 and 2, so the
    output of child processes marc starts is caught too) comes back as ``.stdout`` and
    ``.stderr``, and its exit status as ``.returncode``: ``main``'s return value, a
    ``SystemExit``'s code (argparse), or 1 with the traceback on stderr for an exception
    ``main`` lets through, as Python's would. Meanwhile the working folder is ``cwd``
    (default: the repository), ``os.environ`` is ``env`` if given, the warning filters are a
    fresh interpreter's (not the suite's "error") and SIGINT is Python's default; all of it,
    and the signal handlers marc sets, are put back afterwards.

    Parameters
    ----------
    *args : str or Path
        The arguments after ``marc``.
    cwd : str or Path, optional
        The working folder during the call.
    env : mapping, optional
        The whole environment during the call.
    timeout : float, optional
        Accepted for the signature of ``subprocess.run`` and ignored: an in-process call
        cannot be stopped; a test that needs a time limit uses :func:`marc_process`.

    Returns
    -------
    subprocess.CompletedProcess
        ``args``, ``returncode``, ``stdout``, ``stderr``.
    """
    from marc.cli.main import main
    argv = [str(a) for a in args]
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    saved_env = dict(os.environ)
    here = os.getcwd()
    folder = str(Path(cwd if cwd is not None else REPO).resolve())
    modules = set(sys.modules)
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err, \
            warnings.catch_warnings():
        warnings.resetwarnings()                  # a fresh interpreter's filters:
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                         ResourceWarning):
            warnings.simplefilter("ignore", category)
        for f in (sys.stdout, sys.stderr):
            f.flush()
        saved_fds = os.dup(1), os.dup(2)
        saved_streams = sys.stdout, sys.stderr
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
        sys.stdout, sys.stderr = (io.TextIOWrapper(io.FileIO(fd, "w", closefd=False),
                                                   encoding="utf-8", errors="backslashreplace",
                                                   line_buffering=True) for fd in (1, 2))
        try:
            os.chdir(cwd if cwd is not None else REPO)
            if env is not None:
                os.environ.clear()
                os.environ.update(env)
            signal.signal(signal.SIGINT, signal.default_int_handler)
            sys.path.insert(0, folder)              # as ``python -m`` puts the working folder
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code
                if code is not None and not isinstance(code, int):
                    print(code, file=sys.stderr)
                    code = 1
            except Exception:                       # a traceback and status 1, as Python's
                traceback.print_exc()
                code = 1
        finally:
            for f in (sys.stdout, sys.stderr):
                with contextlib.suppress(ValueError, OSError):
                    f.flush()
            sys.stdout, sys.stderr = saved_streams
            os.dup2(saved_fds[0], 1)
            os.dup2(saved_fds[1], 2)
            for fd in saved_fds:
                os.close(fd)
            os.chdir(here)
            if folder in sys.path:
                sys.path.remove(folder)
            _forget_user_modules(modules)
            os.environ.clear()
            os.environ.update(saved_env)
            for s, h in handlers.items():
                signal.signal(s, h)
        out.seek(0)
        err.seek(0)
        stdout = out.read().decode("utf-8", "backslashreplace")
        stderr = err.read().decode("utf-8", "backslashreplace")
    return subprocess.CompletedProcess(["marc", *argv], code or 0, stdout, stderr)


def _forget_user_modules(before: set[str]) -> None:
    """Unload the modules imported since ``before`` from outside marc and the Python
    installation (a user's controller module), so that the next call imports its own."""
    keep = tuple(str(Path(p).resolve()) for p in (sys.prefix, sys.base_prefix, REPO / "marc"))
    for name in set(sys.modules) - before:
        file = getattr(sys.modules[name], "__file__", None)
        if file and not str(Path(file).resolve()).startswith(keep):
            del sys.modules[name]


def marc_process(*args, cwd=None, timeout: float = 300, **kwargs) -> subprocess.CompletedProcess:
    """``python -m marc ARGS`` in its own process, for the tests where the process boundary
    is the point (one smoke test per command, a crash, a signal, the memory of a process).

    Parameters
    ----------
    *args : str or Path
        The arguments after ``marc``.
    cwd : str or Path, optional
        The working folder (default: the repository).
    timeout : float
        Seconds before the process is killed and ``subprocess.TimeoutExpired`` raised.
    **kwargs
        More arguments of ``subprocess.run`` (``env``, ``input``).

    Returns
    -------
    subprocess.CompletedProcess
    """
    return subprocess.run([sys.executable, "-m", "marc", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd or REPO, timeout=timeout,
                          **kwargs)


def one_error_line(r: subprocess.CompletedProcess, code: int, *words: str) -> str:
    """The one ``marc: error:`` line of a refusal with exit status ``code``: nothing else on
    stderr (no traceback, no warning), and each of ``words`` in it."""
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("marc: error:"), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def tiny_study(tmp_path: Path, body: str = "", name: str = "s",
               vary: str = "plant.J: {uniform: [0.002, 0.003]}") -> Path:
    """A study file of 4 Sobol' points of 0.2 s of PID on the ideal plant, ``body`` appended."""
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nbase: {REPO / 'scenarios' / 'pid_ideal.yaml'}\n"
                    f"set: {{duration: 0.2}}\ncontrollers: [PID]\nvary:\n  {vary}\nsamples: 4\n"
                    f"inert_check: false\n" + body)
    return path


def make_scenario(**overrides) -> Scenario:
    """A valid scenario (PID on the bench, 4 s) with top-level sections replaced."""
    data = {"name": "test", "controllers": [{"name": "PID", "kind": "pid"}]}
    data.update(overrides)
    return from_dict(data)


def bench(cfg: PlantConfig, Tu: float = 4e-4, seed: int = 0) -> BenchPlant:
    """The MuJoCo bench of a plant section."""
    return BenchPlant(describe_plant(cfg, Tu), Tu, seed)


def ideal(cfg: PlantConfig, Tu: float = 4e-4, seed: int = 0) -> IdealPlant:
    """The ideal plant of eq. 2 of a plant section."""
    return IdealPlant(describe_plant(cfg, Tu), Tu, seed)


def make(cfg: PlantConfig, Tu: float = 4e-4, seed: int = 0):
    """The plant ``cfg.kind`` names."""
    return (bench if cfg.kind == "bench" else ideal)(cfg, Tu, seed)


def rates(timing: Timing = Timing()) -> Rates:
    """The tick counts of a timing section."""
    return Rates.from_periods(timing.Tu, timing.Ty, timing.Tr, timing.T_rls)


def controller(sc: Scenario, name: str | None = None):
    """One controller of ``sc`` (the first, or ``name``), constructed as marc run does."""
    built = build_run(sc)
    return next(b.controller for b in built.controllers if name is None or b.config.name == name)


class Metrics:
    """The tracking-error metrics of one run, as summary.json has them; a scheduler sink."""

    def __init__(self, settle_tick: int = 0, u_max: float = 30.54,
                 trajectory=None, Tu: float = 4e-4) -> None:
        self.tracking = TrackingError(settle_tick, u_max)
        self.intersample = IntersampleError(trajectory or SCurve(), Tu)
        self.name = ""

    def write(self, controller: str, chunk: Chunk) -> None:
        self.name = controller
        self.tracking.write(controller, chunk)
        self.intersample.write(controller, chunk)

    def __getattr__(self, name: str):
        values = {**self.tracking.summary(self.name), **self.intersample.summary(self.name)}
        if name in values:
            return values[name]
        raise AttributeError(name)


def run(sc: Scenario, out=None, extra_sinks: tuple = (), plant=None, plant_kind=None):
    """marc run's summary of ``sc`` (built, then run; written to ``out`` if given)."""
    from marc.runs.runner import run as run_built
    built = (build_run(sc, plant_kind) if plant is None else
             build_run(sc, plant_kind, plant_for=lambda *args: plant))
    return run_built(built, out, extra_sinks)


def simulate_scenario(sc: Scenario, plant, name: str | None = None, sinks: tuple = (),
                      **kwargs):
    """Run one controller of ``sc`` (the first, or ``name``) on ``plant`` as marc run does.

    Returns the run's :class:`Metrics` and the controller."""
    ctrl = controller(sc, name)
    trajectory = SCurve.from_config(sc.trajectory)
    metrics = Metrics(round(trajectory.period / sc.timing.Tu), plant.u_max, trajectory,
                      sc.timing.Tu)
    simulate(plant, ctrl, trajectory, sc.rates, sc.n_ticks, (metrics,) + tuple(sinks),
             context=context_for(sc, plant.u_max), name=name or sc.controllers[0].name,
             **kwargs)
    return metrics, ctrl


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

    from marc.results import RunFileError, read_summary
    from marc.results.summary import schema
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
