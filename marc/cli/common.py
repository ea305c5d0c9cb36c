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

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "scenario_options", "controller_option",
           "only_controllers", "load", "bar",
           "bar_sinks", "print_study", "serve", "show_progress", "check_dask_address"]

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


def controller_option(p: argparse.ArgumentParser) -> None:
    """Add ``--controller NAME`` (repeatable) to a command that runs a scenario.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    """
    p.add_argument("--controller", dest="controllers", action="append", default=None,
                   metavar="NAME", help="run only this controller (repeatable; default: "
                                        "all); the baseline is kept, and a note on stderr "
                                        "says so")


def pool_options(p: argparse.ArgumentParser, what: str) -> None:
    """Add ``--out DIR``, ``--workers N`` and ``--dask ADDRESS`` to a command that runs many
    points through the sweep machinery (``sweep``, ``study``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    what : str
        What the command runs ("sweep", "study"), for the default folder.
    """
    p.add_argument("--out", type=Path, metavar="DIR",
                   help=f"output folder (default: runs/<{what} name>/)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes (default: every core; more than 4 per core is "
                        "refused; 1 runs in this process)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="send the runs to a Dask scheduler at ADDRESS (e.g. "
                        "tcp://10.0.0.5:8786; exit 2 for an address that is not one, exit 1 "
                        "if it does not answer within 10 s), or 'local' for a LocalCluster "
                        "of --workers processes (needs Dask: pip install '.[dask]' in "
                        "marc's checkout)")


def check_pool(args: argparse.Namespace) -> int | None:
    """Check the options :func:`pool_options` added, before anything slow: the ``--dask``
    address, that Dask is installed when asked for, and ``--workers``.

    Parameters
    ----------
    args : argparse.Namespace
        The command's parsed arguments.

    Returns
    -------
    int or None
        The local worker processes (:func:`marc.sweep.check_workers`).

    Raises
    ------
    marc.config.ScenarioError
        One line naming the option, the value and what was expected.
    """
    if args.dask not in (None, "local"):
        check_dask_address(args.dask)
    from marc.config import ScenarioError
    from marc.sweep import check_workers
    workers = check_workers(args.workers)
    if args.dask is not None:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise ScenarioError("--dask: dask.distributed is not installed (in marc's "
                                "checkout: pip install '.[dask]', or pip install "
                                "'dask[distributed]')") from None
    return workers


def only_controllers(scenario: Scenario, names: Sequence[str]) -> tuple[Scenario, str]:
    """The scenario with only the controllers ``names`` and its baseline (each variant's
    too), the expectations on the others left out; and a note that says what was kept.

    Parameters
    ----------
    scenario : Scenario
        The loaded scenario.
    names : sequence of str
        Controllers to run (``--controller``).

    Returns
    -------
    scenario : Scenario
    note : str
        One line for the user.

    Raises
    ------
    marc.config.ScenarioError
        If a name is not a controller of the scenario.
    """
    import dataclasses

    from marc.config import ScenarioError
    known = [c.name for c in scenario.controllers]
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ScenarioError(f"--controller: {unknown[0]!r} is not a controller of "
                            f"{scenario.name} (it has {', '.join(known)})")
    base = scenario.baseline_name
    keep = set(names) | {base}

    def kept(e) -> bool:
        return all(t.strip().split(".")[0] in keep for t in e.metric.split("/"))

    def narrowed(sc: Scenario) -> Scenario:
        return dataclasses.replace(
            sc, baseline=base, controllers=tuple(c for c in sc.controllers if c.name in keep),
            expect=tuple(e for e in sc.expect if kept(e)),
            variants=tuple(dataclasses.replace(v, scenario=narrowed(v.scenario))
                           for v in sc.variants))

    out = narrowed(scenario)
    dropped = len(scenario.expect) - len(out.expect)
    note = (f"--controller: running {', '.join(c.name for c in out.controllers)}"
            + ("" if base in names else f" (the baseline {base} is kept: the ratios are "
                                        f"taken against it)")
            + (f"; {dropped} expectation(s) on the other controllers not checked"
               if dropped else ""))
    return out, note


def load(path: Path, args: argparse.Namespace, runs: int = 1) -> Scenario:
    """Load a scenario with the command's ``--set``, refusing one beyond the size limits.

    With ``--controller``, only those controllers and the baseline run
    (:func:`only_controllers`), and a note on stderr says so.

    Parameters
    ----------
    path : Path
        The scenario file.
    args : argparse.Namespace
        The command's arguments (``overrides``, ``force``, ``controllers``).
    runs : int
        Times the scenario runs (``marc compare``: 3).

    Returns
    -------
    Scenario
    """
    from marc.config import load as load_scenario
    from marc.runs.limits import check_size
    scenario = load_scenario(path, args.overrides)
    if getattr(args, "controllers", None):
        scenario, note = only_controllers(scenario, args.controllers)
        print(f"marc: note: {scenario.name}: {note}", file=sys.stderr)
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
    """The ``sinks_for`` of :func:`marc.runs.runner.run_study` and
    :func:`marc.studies.compare.compare` that advances ``bar`` under ``label`` + ``sep`` +
    the variant or plant; None without a bar."""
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


DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
"""The address schemes of Dask's communication backends that reach another process (not
``inproc``, which is a scheduler inside marc's own process)."""


def check_dask_address(address: str) -> None:
    """Refuse at once a Dask scheduler ``address`` that cannot be one: no host, a blank in
    it, no port, a port beyond 1 .. 65535 or not a number (``tcp://127.0.0.1:99999``,
    ``tcp://host:abc``), a scheme not in :data:`DASK_SCHEMES`, a path, a user or a query
    after the host, a host name no resolver takes (a label over 63 characters); instead of
    waiting for the connection to time out.

    Parameters
    ----------
    address : str
        The ``--dask`` value, other than ``local``.

    Raises
    ------
    marc.config.ScenarioError
        One line naming ``--dask``, the value and what was expected.
    """
    from urllib.parse import urlsplit

    from marc.config import ScenarioError
    try:
        parts = urlsplit(address if "://" in address else f"tcp://{address}")
        port = parts.port
    except ValueError:                               # beyond 65535, not a number, a bad [IPv6]
        parts, port = urlsplit("tcp://"), 0
    host = parts.hostname or ""
    extra = (parts.username is not None or parts.password is not None or parts.query
             or parts.fragment or parts.path not in ("", "/")
             or len(host) > 253 or any(len(label) > 63 for label in host.split(".")))
    if not host or any(c.isspace() for c in address) or extra \
            or port is None or not 0 < port < 65536 or parts.scheme not in DASK_SCHEMES:
        raise ScenarioError(f"--dask: {address!r} is not an address [SCHEME://]HOST:PORT with "
                            f"a port 1 .. 65535 and a scheme {', '.join(DASK_SCHEMES)} (e.g. "
                            f"tcp://10.0.0.5:8786), nor 'local'")
