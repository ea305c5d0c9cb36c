"""What the commands of the ``marc`` program share: exit codes, the scenario options, the
progress bar and the printing of a run's tables.

Nothing heavy is imported here: the commands import what they need when they run, so that
``marc --help`` and ``marc --version`` start at once.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

if TYPE_CHECKING:
    from marc.config import Scenario
    from marc.results.summary import RunSummary, StudySummary
    from marc.runs.limits import Progress

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "scenario_options", "load", "bar",
           "bar_sinks", "print_study", "serve", "show_progress"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


_SET_HELP = ("override a scenario key by its dotted path, value parsed as YAML, e.g. --set "
            "plant.coulomb=0.02 --set duration=2 --set controllers.PID.pole=40 (repeatable)")


def scenario_options(p: argparse.ArgumentParser, *, plant: bool, what: str,
                      set_help: str = _SET_HELP) -> None:
    """Add the options of a command that loads a scenario: ``--plant``, ``--force``, ``--set``.

    They are the same options wherever they appear (one definition, one destination each).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser; the options come after its own, as its help lists them.
    plant : bool
        Whether the command takes ``--plant`` (``compare`` runs both plants).
    what : str
        What ``--force`` starts, for its help ("run", "comparison").
    set_help : str
        Help of ``--set``.
    """
    if plant:
        p.add_argument("--plant", choices=("bench", "ideal"),
                       help="override plant.kind: the MuJoCo bench or the ideal model of eq. 2")
    p.add_argument("--force", action="store_true",
                   help=f"start even a {what} estimated beyond 1e8 ticks or 10 GB of log")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help=set_help)


def load(path: Path, args: argparse.Namespace, runs: int = 1) -> Scenario:
    """Load a scenario with the command's ``--set``, refusing one beyond the size limits.

    Parameters
    ----------
    path : Path
        The scenario file.
    args : argparse.Namespace
        The command's arguments (``overrides``, ``force``).
    runs : int
        Times the scenario runs (``marc compare``: 3).

    Returns
    -------
    Scenario
    """
    from marc.config import load as load_scenario
    from marc.runs.limits import check_size
    scenario = load_scenario(path, args.overrides)
    if not args.force:
        check_size(scenario, runs)
    return scenario


def show_progress(scenario: Scenario) -> bool:
    """Whether to show a progress bar: a run estimated at more than 10 s, stderr a terminal.

    Parameters
    ----------
    scenario : Scenario
        The scenario to run.

    Returns
    -------
    bool
    """
    from marc.runs.limits import estimate
    return sys.stderr.isatty() and estimate(scenario).wall_s > 10.0


def bar(scenarios: Sequence[Scenario], runs: int = 1) -> Progress | None:
    """A progress bar with an ETA on stderr over the ticks of ``scenarios`` (each run
    ``runs`` times), when stderr is a terminal; None otherwise."""
    if not sys.stderr.isatty():
        return None
    from marc.runs.limits import Progress, estimate
    return Progress(sum(estimate(s, runs).ticks for s in scenarios))


class _Labelled:
    """A sink advancing a progress bar by each chunk, with ``label: controller`` beside it.

    Parameters
    ----------
    bar : Progress
        The bar.
    label : str
        What runs (a scenario, a variant, a plant).
    """

    def __init__(self, bar: Progress, label: str) -> None:
        self.bar = bar
        self.label = label

    def write(self, controller: str, chunk) -> None:
        """Advance the bar by the chunk's ticks.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.sim.scheduler.Chunk
            Its next ticks.
        """
        self.bar.write(f"{self.label}: {controller}", chunk)


def bar_sinks(bar: Progress | None, label: str, sep: str) -> Callable[[str], tuple] | None:
    """The ``sinks_for`` of :func:`marc.runs.runner.run_study` and :func:`marc.studies.compare.compare`
    that advances ``bar`` under ``label`` + ``sep`` + the variant or plant; None without a
    bar."""
    if bar is None:
        return None
    return lambda part: (_Labelled(bar, label + (sep + part if part else "")),)


def print_study(summary: RunSummary | StudySummary) -> list[str]:
    """Print the table of each variant.

    Parameters
    ----------
    summary : RunSummary or StudySummary
        The run's summary.

    Returns
    -------
    list of str
        The failed runs, as ``variant/controller`` (``controller`` without variants).
    """
    from marc.cli.table import format_table
    failed = []
    for variant, run_summary in summary.runs().items():
        if variant:
            print(f"\n[variant {variant}]")
        print(format_table(run_summary))
        failed += [f"{variant + '/' if variant else ''}{n}" for n in run_summary.failed()]
    return failed


def serve(viewer) -> None:
    """Serve the replay until Ctrl-C, the URL alone on its line.

    SIGTERM and SIGHUP end marc and the server with it; stdout need not be a terminal.

    Parameters
    ----------
    viewer : marc.view.viewer.Viewer
        The viewer with the replay loaded.
    """
    print(f"serving the replay (Ctrl-C stops it) at\n{viewer.url}", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass


