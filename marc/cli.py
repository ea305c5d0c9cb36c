"""Command line: ``marc run``, ``check``, ``compare``, ``sweep``, ``plot``, ``view``, ``schema``.

Exit status: 0 success; 1 a controller's run failed or an expectation missed, or a file
could not be used (an OS error, a corrupt, empty or cut log or summary, a run with nothing
to plot or show); 2 bad input (the scenario, an override, the plant parameters, a path that
is not a run folder). Errors are one line ``marc: error: ...`` on stderr, no traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

from marc import __version__
from marc.compare import compare, failed_controllers, format_compare
from marc.meshcat_server import LOOPBACK
from marc.metrics import check_expectations
from marc.plots import plot_run
from marc.plant import PlantError
from marc.log import RunFileError
from marc.runner import (Progress, RunFolderError, check_size, estimate, run, run_study,
                         staged, with_plant)
from marc.scenario import Scenario, ScenarioError, load, schema_text
from marc.summary import ControllerSummary, FailedController, RunSummary, StudySummary

__all__ = ["main", "format_table"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def format_table(summary: RunSummary) -> str:
    """Text table of a run, like the paper's Table 3.

    Columns: controller, RMSD over the whole run and over the settled window (after the
    reference's first period) [rad], max |error| at the ticks and over every physics substep
    [rad], both RMSDs relative to PID (the first ``kind: pid`` controller, or the first
    controller) and the whole run's improvement over it in %, mean reversal peak [rad], RMS
    coupling twist [rad] ("-" on the rigid ideal plant), final RLS estimates, wall time [s].
    The first line states the plant: its effective J, D, U, friction and the coupling's
    natural frequency.

    Parameters
    ----------
    summary : RunSummary
        As returned by :func:`marc.runner.run`.

    Returns
    -------
    str
    """
    p = summary.plant_params
    results = summary.controllers
    base_name = summary.baseline or next(iter(results))
    base_result = results.get(base_name)
    ok = isinstance(base_result, ControllerSummary)
    base = base_result.rmsd if ok else None
    base_settled = base_result.settled_rmsd if ok else None
    w = max(10, *(len(name) for name in results))
    friction = f"Coulomb = {p['coulomb']:.4g} N m"
    if p.get("breakaway", p["coulomb"]) > p["coulomb"]:
        friction += f", breakaway {p['breakaway']:.4g} N m"
    hz = summary.coupling_frequency_hz
    mode = f", coupling mode {hz:.1f} Hz" if hz else ""
    settle = summary.settle_time
    settled_text = ""
    if settle is not None:
        settled_text = (f"; settled: t >= {settle:g} s" if summary.duration > settle else
                        f"; no settled window (the first period ends at {settle:g} s)")
    lines = [f"scenario {summary.scenario} on the {summary.plant} plant: "
             f"J = {p['J']:.4g} kg m^2, D = {p['D']:.4g} N m s/rad, U = {p['U']:.4g} N m, "
             f"{friction}{mode}; {summary.ticks} ticks of "
             f"{summary.duration / summary.ticks * 1e3:g} ms" + settled_text,
             f"{'controller':<{w}} {'RMSD [rad]':>11} {'settled [rad]':>13} "
             f"{'max |e| [rad]':>13} {'inter-sample [rad]':>18} {'/' + base_name:>8} "
             f"{'settled/' + base_name:>11} {'improv.':>8} {'rev. peak [rad]':>15} "
             f"{'twist rms [rad]':>15} {'J, D, U estimates':<30} {'wall [s]':>8}"]
    nan = float("nan")

    def cell(value: float | None, spec: str) -> str:
        """``value`` formatted, or "-" where the metric does not exist (null)."""
        width = spec.lstrip(">").split(".")[0]
        return f"{'-':>{width}}" if value is None or value != value else f"{value:{spec}}"

    rigid = summary.plant == "ideal"
    for name, r in results.items():
        if isinstance(r, FailedController):
            lines.append(f"{name:<{w}} FAILED: {r.error}")
            continue
        ratio = r.rmsd / base if base else nan
        settled = r.settled_rmsd
        ratio_settled = settled / base_settled if settled is not None and base_settled else nan
        est = r.estimates
        est_text = (f"{est['J']:.3e} {est['D']:.3e} {est['U']:.3e}" if est else "-")
        twist = "-" if rigid else cell(r.twist_rms, ".2e")
        lines.append(f"{name:<{w}} {r.rmsd:>11.4e} {cell(settled, '>13.4e')} "
                     f"{r.max_abs_error:>13.4e} "
                     f"{cell(r.intersample_max_abs_error, '>18.4e')} "
                     f"{cell(ratio, '>8.3g')} {cell(ratio_settled, '>11.3g')} "
                     f"{cell(100 * (1 - ratio), '>7.1f')}% "
                     f"{cell(r.reversal_peak, '>15.4e')} {twist:>15} "
                     f"{est_text:<30} {r.wall_s:>8.2f}")
    return "\n".join(lines)


_SET_HELP = ("override a scenario key by its dotted path, value parsed as YAML, e.g. --set "
            "plant.coulomb=0.02 --set duration=2 --set controllers.PID.pole=40 (repeatable)")


def _scenario_options(p: argparse.ArgumentParser, *, plant: bool, what: str,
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


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="marc",
        description="Virtual test bench for multirate adaptive robust control of a tilting "
                    "table: MuJoCo two-motor bench and the ideal model of eq. 2.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  marc run scenarios/table3_bench.yaml --plot      the paper's Table 3 on the bench\n"
               "  marc compare scenarios/table3_bench.yaml         the same on bench and eq. 2\n"
               "  marc check scenarios/*.yaml                      every study's expectations\n"
               "  marc sweep sweeps/degradation.yaml               200 points on every core\n"
               "  marc view runs/table3_bench --html run.html      a replay to share\n\n"
               "Units are SI (rad, s, N m); scenario keys: marc schema.\n"
               "Exit status: 0 fine, 1 a run failed or an expectation missed, 2 bad input.")
    parser.add_argument("--version", action="version", version=f"marc {__version__}")
    sub = parser.add_subparsers(required=True, metavar="COMMAND")

    p_run = sub.add_parser("run", help="run every controller of a scenario, print the table, "
                                       "write summary.json and run.mcap",
                           description="Run every controller of SCENARIO on its plant; print "
                                       "RMSD and max |theta_d - theta| [rad]; write "
                                       "DIR/summary.json and DIR/run.mcap.")
    p_run.add_argument("scenario", type=Path, help="scenario YAML file")
    p_run.add_argument("--out", type=Path, metavar="DIR",
                       help="output folder (default: runs/<scenario name>/)")
    p_run.add_argument("--plot", action="store_true",
                       help="also write the figures (errors.png, estimates.png, pe.png, and "
                            "study.png for variants) into DIR")
    p_run.add_argument("--view", action="store_true",
                       help="show the run in meshcat while it computes (URL printed), then "
                            "serve its replay until Ctrl-C")
    _scenario_options(p_run, plant=True, what="run")
    p_run.set_defaults(func=_cmd_run)

    p_cmp = sub.add_parser("compare", help="run every controller on the bench and on the ideal "
                                           "model, side by side",
                           description="Run SCENARIO on the MuJoCo bench, on the ideal model "
                                       "(one rigid body with the same friction and drives) "
                                       "and on the ideal model without friction; print RMSD "
                                       "and max error [rad], bench - ideal and ideal - "
                                       "frictionless; write DIR/bench/, DIR/ideal/, "
                                       "DIR/ideal_frictionless/, DIR/compare.json, "
                                       "DIR/compare.mcap (bench minus ideal) and "
                                       "DIR/compare.png.")
    p_cmp.add_argument("scenario", type=Path, help="scenario YAML file (without variants)")
    p_cmp.add_argument("--out", type=Path, metavar="DIR",
                       help="output folder (default: runs/<scenario name>-compare/)")
    _scenario_options(p_cmp, plant=False, what="comparison",
                      set_help="override a scenario key (as for run)")
    p_cmp.set_defaults(func=_cmd_compare)

    p_view = sub.add_parser("view", help="replay a run in meshcat, or write it as one HTML file",
                            description="Open a meshcat scene (the server listens on "
                                        "127.0.0.1 only) and replay a run: a bench per "
                                        "controller, in rows facing the camera, each with a "
                                        "label naming it, both rotors at their logged angles, "
                                        "the desired angle as a translucent ghost disc, the "
                                        "tracking error as a gauge in the controller's colour, "
                                        "a time slider under Open Controls > Animations. "
                                        "Serves until Ctrl-C, terminal or not (the URL alone "
                                        "on the last line), or writes --html FILE and exits. "
                                        "A folder of a scenario with variants: lists them "
                                        "(exit 2); view one as RUN_DIR/<variant>.")
    p_view.add_argument("run", type=Path, metavar="RUN_DIR|RUN.mcap",
                        help="folder written by marc run, or its run.mcap")
    p_view.add_argument("--controller", action="append", default=[], metavar="NAME",
                        help="show this controller (repeatable; default: all)")
    p_view.add_argument("--speed", type=float, default=1.0,
                        help="simulated seconds per second of replay (default 1)")
    p_view.add_argument("--twist-gain", type=float, default=1.0, metavar="G",
                        help="exaggerate the coupling twist theta2 - theta1 by G (default 1)")
    p_view.add_argument("--html", type=Path, metavar="FILE",
                        help="write a self-contained HTML file (works offline) and exit")
    p_view.add_argument("--host", choices=LOOPBACK, default=LOOPBACK[0],
                        help="loopback address the meshcat server listens on (default "
                             f"{LOOPBACK[0]}; nothing else is offered)")
    p_view.set_defaults(func=_cmd_view)

    p_sweep = sub.add_parser("sweep", help="run a parameter sweep on every core or on Dask",
                             description="Run every point of SWEEP.yaml (grid axes, random "
                                         "samples, seeds) with every chosen controller; write "
                                         "DIR/results.csv, results.parquet (with pyarrow), "
                                         "sweep.png and points.jsonl. Re-running into the same "
                                         "DIR runs only the points not journaled there under "
                                         "their current identity (resolved scenario, "
                                         "controllers, marc version): a changed set, base or "
                                         "controller list runs its points again. A sweep has "
                                         "at most 100000 points; Ctrl-C stops it within 2 s "
                                         "(exit 130), what finished stays journaled.")
    p_sweep.add_argument("sweep", type=Path, help="sweep YAML file")
    p_sweep.add_argument("--out", type=Path, metavar="DIR",
                         help="output folder (default: runs/<sweep name>/)")
    p_sweep.add_argument("--workers", type=int, metavar="N",
                         help="worker processes (default: every core; at most 4 per core; "
                              "1 runs in this process)")
    p_sweep.add_argument("--dask", metavar="ADDRESS",
                         help="send the runs to a Dask scheduler at ADDRESS (e.g. "
                              "tcp://10.0.0.5:8786; exit 1 if it does not answer within "
                              "10 s), or 'local' for a LocalCluster of --workers processes "
                              "(needs Dask: pip install '.[dask]' in marc's checkout)")
    p_sweep.set_defaults(func=_cmd_sweep)

    p_plot = sub.add_parser("plot", help="write the figures of a run folder",
                            description="Write errors.png, estimates.png and pe.png (and "
                                        "study.png for scenarios with variants) into RUN_DIR.")
    p_plot.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                        help="folder written by marc run (summary.json, run.mcap)")
    p_plot.set_defaults(func=_cmd_plot)

    p_check = sub.add_parser("check", help="run scenarios and check their expect blocks",
                             description="Run each SCENARIO and check its `expect` block; "
                                         "exit 1 if any expectation misses or a run fails.")
    p_check.add_argument("scenarios", type=Path, nargs="+", metavar="SCENARIO",
                         help="scenario YAML files; every one is loaded and checked before any "
                              "runs")
    p_check.add_argument("--out", type=Path, metavar="DIR",
                         help="also write each run to DIR/<scenario name>/")
    _scenario_options(p_check, plant=True, what="run")
    p_check.set_defaults(func=_cmd_check)

    p_schema = sub.add_parser("schema",
                              help="print the scenario schema (keys, types, defaults, units)",
                              description="Print every scenario key as a Markdown table: "
                                          "dotted key, type, default, SI unit, meaning, check "
                                          "and bounds.")
    p_schema.set_defaults(func=_cmd_schema)
    return parser


def _load(path: Path, args: argparse.Namespace, runs: int = 1) -> Scenario:
    scenario = load(path, args.overrides)
    if not args.force:
        check_size(scenario, runs)
    return scenario


def _show_progress(scenario: Scenario) -> bool:
    """A progress bar for runs estimated at more than 10 s, when stderr is a terminal."""
    return sys.stderr.isatty() and estimate(scenario).wall_s > 10.0


def _bar(scenarios: Sequence[Scenario], runs: int = 1) -> Progress | None:
    """A progress bar with an ETA on stderr over the ticks of ``scenarios`` (each run
    ``runs`` times), when stderr is a terminal; None otherwise."""
    if not sys.stderr.isatty():
        return None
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
        chunk : marc.scheduler.Chunk
            Its next ticks.
        """
        self.bar.write(f"{self.label}: {controller}", chunk)


def _bar_sinks(bar: Progress | None, label: str, sep: str) -> Callable[[str], tuple] | None:
    """The ``sinks_for`` of :func:`marc.runner.run_study` and :func:`marc.compare.compare`
    that advances ``bar`` under ``label`` + ``sep`` + the variant or plant; None without a
    bar."""
    if bar is None:
        return None
    return lambda part: (_Labelled(bar, label + (sep + part if part else "")),)


def _print_study(summary: RunSummary | StudySummary) -> list[str]:
    """Print the table of each variant; return the failed 'variant/controller' names."""
    failed = []
    for variant, run_summary in summary.runs().items():
        if variant:
            print(f"\n[variant {variant}]")
        print(format_table(run_summary))
        failed += [f"{variant + '/' if variant else ''}{n}" for n in run_summary.failed()]
    return failed


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario, args)
    out = args.out if args.out is not None else Path("runs") / scenario.name
    if args.view:
        return _run_with_view(scenario, out, args)
    summary = run_study(scenario, out, args.plant, progress=_show_progress(scenario))
    failed = _print_study(summary)
    print(f"wrote {out / 'summary.json'} and the MCAP log(s) under {out}")
    if args.plot:
        for path in plot_run(out):
            print(f"wrote {path}")
    return EXIT_FAILED if failed else EXIT_OK


def _serve(viewer) -> None:
    """Serve the replay until Ctrl-C (or SIGTERM, SIGHUP: they end marc and the server with
    it), whether or not stdout is a terminal; the URL alone on its line."""
    print(f"serving the replay (Ctrl-C stops it) at\n{viewer.url}", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass


def _run_with_view(scenario, out: Path, args: argparse.Namespace) -> int:
    from marc.viewer import LiveView, Viewer, load_run
    if scenario.variants:
        raise ScenarioError("variants: --view shows one scenario; pick a variant's values "
                            "with --set")
    scenario = with_plant(scenario, args.plant)
    viewer = Viewer([c.name for c in scenario.controllers])
    try:
        print(f"live view at\n{viewer.url}", flush=True)
        live = LiveView(viewer)
        with staged(out) as stage:
            summary = run(scenario, stage, extra_sinks=(live,))
        print(format_table(summary))
        print(f"wrote {out / 'summary.json'} and {out / 'run.mcap'} "
              f"({live.updates} live updates)")
        viewer.animate(load_run(out, speed=1.0)[0])
        _serve(viewer)
    finally:
        viewer.close()
    return EXIT_FAILED if summary.failed() else EXIT_OK


def _cmd_view(args: argparse.Namespace) -> int:
    from marc.viewer import FPS, StudyFolderError, Viewer, colours, load_run
    if not 1e-3 <= args.speed <= 1e3:
        print(f"marc: error: --speed: {args.speed} is outside 0.001 .. 1000 (times real time)",
              file=sys.stderr)
        return EXIT_USAGE
    if not 0.0 <= args.twist_gain <= 1e6:
        print(f"marc: error: --twist-gain: {args.twist_gain} is outside 0 .. 1e6",
              file=sys.stderr)
        return EXIT_USAGE
    try:
        log, title = load_run(args.run, speed=args.speed)
    except FileNotFoundError as exc:
        if exc.filename is not None:                 # an OS error reading it: see main
            raise
        print(f"marc: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except StudyFolderError as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    names = args.controller or list(log)
    missing = [n for n in names if n not in log]
    if missing:
        print(f"marc: error: --controller: {', '.join(missing)} not in the log "
              f"(it has {', '.join(log)})", file=sys.stderr)
        return EXIT_USAGE
    viewer = Viewer(names, twist_gain=args.twist_gain, host=args.host, colour=colours(list(log)))
    try:
        viewer.animate({n: log[n] for n in names}, speed=args.speed)
        peak = viewer.peak_error
        legend = (f"{title}: " + ", ".join(names) + " (named on their benches, coloured as "
                  + "in errors.png)\n"
                  + "ghost: desired angle; bar: |error| (value on the label), "
                  + (f"full sleeve: {peak * 1e3:.3g} mrad, the run's largest" if peak > 0
                     else "zero throughout")
                  + (f"\ntwist x{args.twist_gain:g}" if args.twist_gain != 1 else "")
                  + (f"\nkeyframes every {viewer.keyframe_period:.3g} s of the run (a long "
                     f"run: interpolated between)"
                     if viewer.keyframe_period > args.speed / FPS * 1.5 else "")
                  + "\ntime slider: Open Controls > Animations")
        print(legend)
        if args.html is not None:
            args.html.parent.mkdir(parents=True, exist_ok=True)
            args.html.write_text(viewer.static_html(f"marc: {title}", legend))
            print(f"wrote {args.html}")
        else:
            _serve(viewer)
    finally:
        viewer.close()
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    from marc.sweep import SweepExecutorError, check_workers, load_sweep, run_sweep
    workers = check_workers(args.workers)
    sweep = load_sweep(args.sweep)
    if args.dask is not None:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise ScenarioError("--dask: dask.distributed is not installed (in marc's "
                                "checkout: pip install '.[dask]', or pip install "
                                "'dask[distributed]')") from None
    out = args.out if args.out is not None else Path("runs") / sweep.name
    print(f"sweep {sweep.name}: {sweep.size} points x {len(sweep.controllers)} controllers "
          f"-> {out}", flush=True)
    start = time.perf_counter()
    try:
        rows = run_sweep(sweep, out, workers=workers, dask=args.dask,
                         progress=sys.stderr.isatty())
    except KeyboardInterrupt:
        print(f"interrupted: finished points are in {out / 'points.jsonl'}; run the same "
              f"command again to resume", file=sys.stderr)
        return 130
    except SweepExecutorError as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"marc: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    failed = sum(1 for r in rows if r.get("error"))
    print(f"{len(rows)} rows ({failed} failed) in {time.perf_counter() - start:.1f} s; wrote "
          f"{out / 'results.csv'}, {out / 'sweep.png'}")
    return EXIT_FAILED if failed else EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario, args, runs=3)           # bench, ideal, frictionless
    out = args.out if args.out is not None else Path("runs") / f"{scenario.name}-compare"
    bar = _bar([scenario], runs=3)
    try:
        with staged(out) as stage:
            summary = compare(scenario, stage, _bar_sinks(bar, scenario.name, " on "))
    finally:
        if bar is not None:
            bar.close()
    print(format_compare(summary))
    print(f"wrote {out / 'compare.json'}, {out / 'compare.mcap'}, {out / 'compare.png'}")
    return EXIT_FAILED if failed_controllers(summary) else EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    if not (args.run_dir / "summary.json").exists():
        print(f"marc: error: {args.run_dir}: no summary.json (not a folder written by marc run)",
              file=sys.stderr)
        return EXIT_USAGE
    for path in plot_run(args.run_dir):
        print(f"wrote {path}")
    return EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    scenarios = [_load(path, args) for path in args.scenarios]     # all inputs first
    names = [s.name for s in scenarios]
    if args.out is not None and len(set(names)) < len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise ScenarioError(f"name: {', '.join(twice)} named by more than one scenario; with "
                            f"--out each writes DIR/<name>/, so one would replace another")
    status = EXIT_OK
    bar = _bar(scenarios)
    try:
        for i, (path, scenario) in enumerate(zip(args.scenarios, scenarios), 1):
            out = args.out / scenario.name if args.out is not None else None
            summary = run_study(scenario, out, args.plant, sinks_for=_bar_sinks(
                bar, f"[{i}/{len(scenarios)}] {scenario.name}", "/"))
            if not _print_check(path, scenario, summary):
                status = EXIT_FAILED
    finally:
        if bar is not None:
            bar.close()
    return status


def _print_check(path: Path, scenario: Scenario, summary: RunSummary | StudySummary) -> bool:
    """Print the failed runs and the expectations of a checked scenario (above the progress
    bar, if one shows); whether all ran and all were met."""
    from tqdm import tqdm
    outcomes = check_expectations(scenario, summary)
    failed = [(v, n, error) for v, s in summary.runs().items()
              for n, error in s.failed().items()]
    with tqdm.external_write_mode():
        for variant, name, error in failed:
            print(f"FAIL {path}: {variant + '/' if variant else ''}{name}: {error}")
        for o in outcomes:
            print(f"{'ok  ' if o.ok else 'MISS'} {path}: {o.detail}"
                  + (f"  [{o.expectation.why}]" if o.expectation.why else ""))
        if not outcomes:
            print(f"note {path}: no expectations to check")
        sys.stdout.flush()
    return not failed and all(o.ok for o in outcomes)


def _cmd_schema(args: argparse.Namespace) -> int:
    print(schema_text(), end="")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``marc`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when None.

    Returns
    -------
    int
        Exit status.
    """
    args = _parser().parse_args(argv)
    try:
        return args.func(args)      # the command's _cmd_*, set by its subparser
    except (ScenarioError, PlantError) as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (RunFileError, RunFolderError) as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except BrokenPipeError:
        # the reader of stdout went away (``marc run ... | head -1``): say so once and keep
        # the interpreter from complaining again when it flushes stdout at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        print("marc: error: stdout: Broken pipe (the program reading it has exited)",
              file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename is not None else ""
        print(f"marc: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt as exc:
        partial = getattr(exc, "marc_partial", None)
        print("marc: interrupted" + (f"; the partial results are in {partial} (an earlier "
                                     f"complete run there, if any, is untouched)"
                                     if partial else ""),
              file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
