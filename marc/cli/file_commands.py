"""``marc view`` and ``marc plot``: a stored run replayed in meshcat, or drawn as figures."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from marc.cli.common import EXIT_OK, EXIT_USAGE, serve
from marc.system.terminal import printable

__all__ = ["register", "LOOPBACK"]

LOOPBACK = ("127.0.0.1", "::1")
"""The addresses the meshcat server may listen on (:data:`marc.view.meshcat_server.LOOPBACK`
is the same pair; a test keeps them equal)."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the two commands to the ``marc`` program.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The program's subparsers.
    """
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

    p_plot = sub.add_parser("plot", help="write the figures of a run folder",
                            description="Write the run's figures (trajectory, errors, "
                                        "errors_adaptive, estimates, pe and commands; study "
                                        "for scenarios with variants) as PNG and SVG into "
                                        "RUN_DIR.")
    p_plot.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                        help="folder written by marc run (summary.json, run.mcap)")
    p_plot.set_defaults(func=_cmd_plot)



def _compare_runs(path: Path) -> str | None:
    """The message for a folder of ``marc compare`` (its runs named), or None."""
    folder = path if path.is_dir() else path.parent
    if not (folder / "compare.json").is_file():
        return None
    runs = [str(folder / n) for n in ("bench", "ideal", "ideal_frictionless")
            if (folder / n / "run.mcap").is_file()]
    return (f"{path}: a folder of marc compare (its figure is {folder / 'compare.png'}); "
            f"give one of its runs: {', '.join(runs)}")


def _run_names(path: Path, logged: list[str]) -> list[str]:
    """Every controller of the run, in the summary's order (a controller that stopped before
    its first tick has no log, but keeps its style), else those of the log."""
    folder = path if path.is_dir() else path.parent
    try:
        from marc.results import RunSummary, read_summary
        summary = read_summary(folder / "summary.json")
    except Exception:           # no or an unusable summary.json: the log's names
        return logged
    return list(summary.controllers) if isinstance(summary, RunSummary) else logged


def _cmd_view(args: argparse.Namespace) -> int:
    from marc.view import FPS, StudyFolderError, Viewer, colours, load_run
    compare = _compare_runs(args.run)
    if compare is not None:
        print(f"marc: error: {compare}", file=sys.stderr)
        return EXIT_USAGE
    if not 1e-3 <= args.speed <= 1e3:
        print(f"marc: error: --speed: {args.speed} is outside 0.001 .. 1000 (times real time)",
              file=sys.stderr)
        return EXIT_USAGE
    if not 0.0 <= args.twist_gain <= 1e6:
        print(f"marc: error: --twist-gain: {args.twist_gain} is outside 0 .. 1e6",
              file=sys.stderr)
        return EXIT_USAGE
    notes: list[str] = []
    try:
        log, title = load_run(args.run, speed=args.speed, notes=notes)
    except FileNotFoundError as exc:
        if exc.filename is not None:                 # an OS error reading it: see main
            raise
        print(f"marc: error: {printable(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except StudyFolderError as exc:
        print(f"marc: error: {printable(exc)}", file=sys.stderr)
        return EXIT_USAGE
    _print_notes(notes)
    names = args.controller or list(log)
    missing = [n for n in names if n not in log]
    if missing:
        print(f"marc: error: --controller: {printable(', '.join(missing))} not in the log "
              f"(it has {printable(', '.join(log))})", file=sys.stderr)
        return EXIT_USAGE
    viewer = Viewer(names, twist_gain=args.twist_gain, host=args.host,
                    colour=colours(_run_names(args.run, list(log))))
    try:
        viewer.animate({n: log[n] for n in names}, speed=args.speed)
        peak = viewer.peak_error
        legend = (f"{printable(title)}: " + printable(", ".join(names))
                  + " (named on their benches, coloured as in errors.png)\n"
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
            serve(viewer)
    finally:
        viewer.close()
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    compare = _compare_runs(args.run_dir)
    if compare is not None:
        print(f"marc: error: {compare}", file=sys.stderr)
        return EXIT_USAGE
    if not (os.path.lexists(args.run_dir / "summary.json")
            or (args.run_dir / ".marc-run").is_file()):
        print(f"marc: error: {args.run_dir}: no summary.json (not a folder written by marc run)",
              file=sys.stderr)
        return EXIT_USAGE
    from marc.plots import plot_run
    notes: list[str] = []
    written = plot_run(args.run_dir, notes=notes)
    _print_notes(notes)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def _print_notes(notes: list[str]) -> None:
    """Each note on stderr, ``marc: note: ...``, control characters escaped."""
    for note in notes:
        print(f"marc: note: {printable(note)}", file=sys.stderr)
