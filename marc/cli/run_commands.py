"""``marc run``, ``marc check`` and ``marc compare``: run scenarios and print their tables."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from marc.cli.common import (EXIT_FAILED, EXIT_OK, bar, bar_sinks, controller_option, load,
                             print_study, scenario_options, serve, show_progress)

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the three commands to the ``marc`` program.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The program's subparsers.
    """
    p_run = sub.add_parser("run", help="run every controller of a scenario, print the table, "
                                       "write summary.json and run.mcap",
                           description="Run every controller of SCENARIO on its plant; print "
                                       "RMSD and max |theta_d - theta| [mrad]; write "
                                       "DIR/summary.json and DIR/run.mcap.")
    p_run.add_argument("scenario", type=Path, help="scenario YAML file")
    p_run.add_argument("--out", type=Path, metavar="DIR",
                       help="output folder (default: runs/<scenario name>/)")
    p_run.add_argument("--plot", action="store_true",
                       help="also write the figures (PNG and SVG: trajectory, errors, "
                            "errors_adaptive, estimates, pe, commands; response for a step or "
                            "sine reference or a disturbance; study for variants) into DIR")
    p_run.add_argument("--view", action="store_true",
                       help="show the run in meshcat while it computes (URL printed), then "
                            "serve its replay until Ctrl-C")
    controller_option(p_run)
    scenario_options(p_run, plant=True, what="run")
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
    controller_option(p_cmp)
    scenario_options(p_cmp, plant=False, what="comparison",
                     set_help="override a scenario key (as for run)")
    p_cmp.set_defaults(func=_cmd_compare)

    p_check = sub.add_parser("check", help="run scenarios and check their expect blocks",
                             description="Run each SCENARIO and check its `expect` block; "
                                         "exit 1 if any expectation misses or a run fails.")
    p_check.add_argument("scenarios", type=Path, nargs="+", metavar="SCENARIO",
                         help="scenario YAML files; every one is loaded and built before any "
                              "runs")
    p_check.add_argument("--out", type=Path, metavar="DIR",
                         help="also write each run to DIR/<scenario name>/")
    controller_option(p_check)
    scenario_options(p_check, plant=True, what="run")
    p_check.set_defaults(func=_cmd_check)


def _cmd_run(args: argparse.Namespace) -> int:
    from marc.runs.runner import build_study, run_study
    scenario = load(args.scenario, args)
    out = args.out if args.out is not None else Path("runs") / scenario.name
    if args.view:
        return _run_with_view(scenario, out, args)
    built = build_study(scenario, args.plant)
    summary = run_study(scenario, out, args.plant, progress=show_progress(scenario),
                        built=built)
    failed = print_study(summary)
    print(f"wrote {out / 'summary.json'} and the MCAP log(s) under {out}")
    if args.plot:
        from marc.plots import plot_run
        for path in plot_run(out):
            print(f"wrote {path}")
    return EXIT_FAILED if failed else EXIT_OK


def _run_with_view(scenario, out: Path, args: argparse.Namespace) -> int:
    from marc.cli.table import format_table
    from marc.config import ScenarioError
    from marc.runs.build import build_run
    from marc.runs.folders import staged
    from marc.runs.runner import run
    from marc.view import LiveView, Viewer, load_run
    if scenario.variants:
        raise ScenarioError("variants: --view shows one scenario; pick a variant's values "
                            "with --set")
    built = build_run(scenario, args.plant)
    viewer = Viewer([c.name for c in scenario.controllers])
    try:
        print(f"live view at\n{viewer.url}", flush=True)
        live = LiveView(viewer)
        with staged(out) as stage:
            summary = run(built, stage, extra_sinks=(live,))
        print(format_table(summary))
        print(f"wrote {out / 'summary.json'} and {out / 'run.mcap'} "
              f"({live.updates} live updates)")
        viewer.animate(load_run(out, speed=1.0)[0])
        serve(viewer)
    finally:
        viewer.close()
    return EXIT_FAILED if summary.failed() else EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from marc.runs.folders import staged
    from marc.studies.compare import compare, failed_controllers, format_compare
    scenario = load(args.scenario, args, runs=3)           # bench, ideal, frictionless
    out = args.out if args.out is not None else Path("runs") / f"{scenario.name}-compare"
    progress = bar([scenario], runs=3)
    try:
        with staged(out, "compare") as stage:
            summary = compare(scenario, stage, bar_sinks(progress, scenario.name, " on "))
    finally:
        if progress is not None:
            progress.close()
    print(format_compare(summary))
    print(f"wrote {out / 'compare.json'}, {out / 'compare.mcap'}, {out / 'compare.png'}")
    return EXIT_FAILED if failed_controllers(summary) else EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    from marc.config import ScenarioError
    from marc.runs.runner import build_study, run_study
    scenarios = [load(path, args) for path in args.scenarios]     # all inputs first
    names = [s.name for s in scenarios]
    if args.out is not None and len(set(names)) < len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise ScenarioError(f"name: {', '.join(twice)} named by more than one scenario; with "
                            f"--out each writes DIR/<name>/, so one would replace another")
    built = [build_study(s, args.plant) for s in scenarios]       # every run built, first
    status = EXIT_OK
    progress = bar(scenarios)
    try:
        for i, (path, scenario, b) in enumerate(zip(args.scenarios, scenarios, built), 1):
            out = args.out / scenario.name if args.out is not None else None
            summary = run_study(scenario, out, args.plant, built=b, sinks_for=bar_sinks(
                progress, f"[{i}/{len(scenarios)}] {scenario.name}", "/"))
            if not _print_check(path, scenario, summary, bool(args.overrides)):
                status = EXIT_FAILED
    finally:
        if progress is not None:
            progress.close()
    return status


def _print_check(path: Path, scenario, summary, overridden: bool = False) -> bool:
    """Print the failed runs and the expectations of a checked scenario (above the progress
    bar, if one shows); whether all ran and all were met. With ``--set`` (``overridden``)
    each expectation's note is marked as written for the file as it stands."""
    from tqdm import tqdm

    from marc.analysis.expect import check_expectations
    outcomes = check_expectations(scenario, summary)
    failed = [(v, n, error) for v, s in summary.runs().items()
              for n, error in s.failed().items()]
    with tqdm.external_write_mode():
        for variant, name, error in failed:
            print(f"FAIL {path}: {variant + '/' if variant else ''}{name}: {error}")
        for o in outcomes:
            print(f"{'ok  ' if o.ok else 'MISS'} {path}: {o.detail}"
                  + (f"  [{'the file, before --set: ' if overridden else ''}"
                     f"{o.expectation.why}]" if o.expectation.why else ""))
        if not outcomes:
            print(f"note {path}: no expectations to check")
        sys.stdout.flush()
    return not failed and all(o.ok for o in outcomes)
