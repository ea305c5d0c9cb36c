"""``marc frf`` and ``marc certify``: frequency responses measured on the bench, and the
circle-criterion certificate beside the bench's stability boundary (cli stage)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from marc.cli.common import EXIT_FAILED, EXIT_OK, EXIT_USAGE, load, scenario_options

__all__ = ["register"]

LINEARITY_WARNING = 0.1
"""A linearity error above this (a tenth) is flagged in the table: the responses at two
amplitudes differ, so what is printed is a describing function, not a linear response."""

_FRF_EPILOG = """\
tests (each a multisine with random phases, one discarded period, --periods averaged):
  plant input   the reference held at theta0, torque w added to the command:
                P = Y/U_a (U_a applied torque), S = U/W, T = -U_c/W (u = u_c + w)
  reference     theta_d = theta0 + multisine: E/Theta_d, e = theta_d - y
Each test runs twice (the second at half the amplitude) for its linearity error.
S and T are the PID loop's for every built-in controller (the feedforward is constant
when the reference is held); the controllers differ in E/Theta_d.
Units: Hz, N m, rad, deg. Writes DIR/frf.json and DIR/frf_<plant>_<angle>deg.png/.svg.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``frf`` and ``certify`` to the ``marc`` program.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The program's subparsers.
    """
    p = sub.add_parser("frf", help="measure frequency responses (P, S, T, E/Theta_d) with the "
                                   "loop closed, beside the linear models",
                       description="Measure, for each controller of SCENARIO with the loop "
                                   "closed, the plant's response torque to angle, S, T and the "
                                   "reference-to-error response, at theta0 = 0 and at "
                                   "--angle-deg, on the bench and the ideal plant; print the "
                                   "margins; write frf.json and Bode figures.",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog=_FRF_EPILOG)
    p.add_argument("scenario", type=Path, help="scenario YAML file (without variants)")
    p.add_argument("--controller", dest="controllers", action="append", metavar="NAME",
                   help="measure only this controller (repeatable; default: all)")
    p.add_argument("--band", nargs=2, type=float, default=[1.0, 200.0], metavar=("F0", "F1"),
                   help="lowest and highest line [Hz], F0 < F1 < 1/(2 Tu) (default 1 200)")
    p.add_argument("--points-per-decade", type=int, default=20, metavar="N",
                   help="lines per decade of the log grid (default 20)")
    p.add_argument("--periods", type=int, default=2, metavar="N",
                   help="periods averaged after one discarded (default 2)")
    p.add_argument("--amplitude", type=float, default=0.2, metavar="NM",
                   help="plant-input line amplitude at F1 [N m]; lower lines scale as f/F1 "
                        "(default 0.2)")
    p.add_argument("--reference-amplitude", type=float, default=2e-4, metavar="RAD",
                   help="reference line amplitude [rad] (default 2e-4)")
    p.add_argument("--angle-deg", type=float, default=45.0, metavar="DEG",
                   help="the second operating angle theta0 [deg], besides 0 (default 45)")
    p.add_argument("--plant", choices=("bench", "ideal", "both"), default="both",
                   help="which plant to measure (default both)")
    p.add_argument("--frictionless", action="store_true",
                   help="remove the bearings' Coulomb and breakaway friction")
    p.add_argument("--estimate", choices=("plant", "initial"), default="plant",
                   help="where adaptive controllers' estimate is frozen: the plant's J, D, U "
                        "(default) or the initial estimate (the nominal model)")
    p.add_argument("--allow-saturation", action="store_true",
                   help="measure even if the command is predicted to reach the drive's limit "
                        "(not a linear measurement)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output folder (default: runs/<scenario name>-frf/)")
    scenario_options(p, plant=False, what="measurement",
                     set_help="override a scenario key (as for run)")
    p.set_defaults(func=_cmd_frf)
    register_certify(sub)


def _fmt(value: float | None, unit: str = "", digits: int = 3) -> str:
    """A margin for the table: inf and NaN (null) as '-'."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}{unit}"


def _print_frf(summary: dict) -> None:
    """One line per case and controller: measured and model margins, bandwidth."""
    g = summary["grid"]
    print(f"{summary['scenario']}: {len(g['freqs_hz'])} lines {g['band_hz'][0]:g}-"
          f"{g['band_hz'][1]:g} Hz, period {g['period_s']:g} s, {g['periods_averaged']} periods "
          f"averaged after {g['periods_discarded']}; friction: {summary['friction']}; adaptive "
          f"estimates frozen at: {summary['estimate']}")
    print("GM gain margin [-]: the factor on the loop gain at the -180 deg crossing (below 1: "
          "lowering the gain by it destabilizes); PM phase margin; 1/|S|max modulus margin [-]; "
          "BW bandwidth of T (-3 dB); measured, then the model (mod); lin.err: largest "
          "relative change of a response between two amplitudes [-]")
    print(f"{'plant':6} {'theta0':>6} {'controller':12} {'GM':>7} {'PM':>7} {'1/|S|max':>8} "
          f"{'BW':>7} | {'GM mod':>7} {'PM mod':>7} {'1/|S| mod':>9} {'BW mod':>7} | lin.err")
    for case in summary["cases"]:
        head = f"{case['plant']:6} {case['theta0_deg']:5g}°"
        for c in case.get("controllers", []):
            m = c["margins"]["measured"]
            t = c["margins"].get("model_true", {})
            print(f"{head} {c['controller']:12} {_fmt(m['gain_margin'])!s:>7} "
                  f"{_fmt(m['phase_margin_deg'], '°')!s:>7} {_fmt(m['modulus_margin'])!s:>8} "
                  f"{_fmt(m['bandwidth_hz'], 'Hz')!s:>7} | {_fmt(t.get('gain_margin'))!s:>7} "
                  f"{_fmt(t.get('phase_margin_deg'), '°')!s:>7} "
                  f"{_fmt(t.get('modulus_margin'))!s:>9} {_fmt(t.get('bandwidth_hz'), 'Hz')!s:>7}"
                  f" | {max(c['linearity_error'].values()):.2g}"
                  + ("  (not linear: friction or saturation)"
                     if max(c['linearity_error'].values()) > LINEARITY_WARNING else ""))
        r = case.get("resonance")
        if r and r["refined_hz"] is not None:
            print(f"{head} coupling mode: {r['refined_hz']:.1f} Hz measured (dense test), "
                  f"{case['coupling_mode_hz']:.1f} Hz compiled "
                  f"({100 * (r['refined_hz'] / case['coupling_mode_hz'] - 1):+.1f} %)")
        elif r:
            print(f"{head} coupling mode: not resolved: |P| has no local maximum within "
                  f"15 % of {r['peak_hz']:.1f} Hz (motor 1 barely sees the mode), "
                  f"{case['coupling_mode_hz']:.1f} Hz compiled")
        for f in case.get("failed", []):
            print(f"{head} FAILED {f['controller']}: {f['error']}")
    for note in summary["notes"][:1]:
        print(f"note: {note}")


def _cmd_frf(args: argparse.Namespace) -> int:
    from marc.plots.frf import plot_frf
    from marc.runs.folders import check_run_folder, staged
    from marc.studies.frf import FrfOptions
    from marc.studies.frf_study import frf_study
    from marc.system.files import write_json_atomic
    scenario = load(args.scenario, args)
    out = args.out or Path("runs") / f"{scenario.name}-frf"
    check_run_folder(out, "frf")                      # before the measurement, not after
    plants = ("bench", "ideal") if args.plant == "both" else (args.plant,)
    angles = (0.0,) if args.angle_deg == 0.0 else (0.0, args.angle_deg)
    options = FrfOptions(band_hz=tuple(args.band), points_per_decade=args.points_per_decade,
                         periods=args.periods, torque_amplitude=args.amplitude,
                         reference_amplitude=args.reference_amplitude, angles_deg=angles,
                         plants=plants, frictionless=args.frictionless,
                         linear=not args.allow_saturation, estimate=args.estimate)
    progress = None
    if sys.stderr.isatty():
        from marc.runs.limits import Progress
        from marc.studies.frf import measurement_grid
        t = scenario.timing
        grid = measurement_grid(options.band_hz, options.points_per_decade, t.Tu, t.Tr)
        tests = len(plants) * len(angles) * len(args.controllers or scenario.controllers) * 4
        progress = Progress(tests * round(grid.period / t.Tu) * (options.periods + 1))
    try:
        result = frf_study(scenario, options, args.controllers,
                           (progress,) if progress is not None else ())
    finally:
        if progress is not None:
            progress.close()
    _print_frf(result.summary)
    if any(case["failed"] for case in result.summary["cases"]):
        print("marc: error: a measurement failed; nothing written (an earlier result stays)",
              file=sys.stderr)
        return EXIT_FAILED
    with staged(out, "frf") as stage:
        write_json_atomic(stage / "frf.json", json.loads(json.dumps(result.summary)))
        plot_frf(result.panels, stage)
    n = len(result.panels)
    print(f"wrote {out / 'frf.json'} and {n} Bode figure{'s' if n != 1 else ''}")
    return EXIT_OK


def register_certify(sub: argparse._SubParsersAction) -> None:
    """Add ``certify`` to the ``marc`` program.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The program's subparsers.
    """
    p = sub.add_parser("certify", help="circle-criterion region of the PID loop over the J-U "
                                       "plane beside the bench's boundary",
                       description="Certify the PID feedback loop of SCENARIO by the circle "
                                   "criterion (U sin(theta) in its global sector, J mismatch "
                                   "point by point, feedforward a bounded input) over J_true/"
                                   "J_nom and U; find the bench's boundary by bisection (the "
                                   "error passes 1 rad or the run diverges with the command "
                                   "within the drive's limit; else 'limited by saturation'); "
                                   "print both and their ratio; write certificate.json and "
                                   "certificate.png/.svg. About 70 runs of the scenario.")
    p.add_argument("scenario", type=Path, help="scenario YAML file (without variants)")
    p.add_argument("--controller", metavar="NAME",
                   help="controller run on the bench (default: the first built-in); the "
                        "certificate is of its PID")
    p.add_argument("--plant", choices=("bench", "ideal"), default="bench",
                   help="plant of the boundary runs (default bench)")
    p.add_argument("--steps", type=int, default=6, metavar="N",
                   help="bisection steps per boundary, on log U or log J (default 6)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output folder (default: runs/<scenario name>-certify/)")
    scenario_options(p, plant=False, what="study", set_help="override a scenario key (as for run)")
    p.set_defaults(func=_cmd_certify)


def _print_certify(rec: dict) -> None:
    """The certificate and the bench boundary, one line per ratio."""
    print(f"{rec['scenario']}: {rec['controller']} loop, {rec['sector']}; bench boundary on the "
          f"{rec['plant']} ({rec['runs']} runs)")
    print("U certified: the largest unbalance the circle criterion certifies; U bench: the "
          "last stable U of the bisection on the bench (both N m); then what lies beyond it")
    print(f"{'J/J_nom':>8} {'U certified':>12} {'U bench':>11}  beyond the bench boundary")
    cert = rec["certificate"]["U_max_at_bench_ratios"]
    for b, c in zip(rec["bench"]["U"], cert):
        bench = "-" if b["boundary"] is None else f"{b['boundary']:.3g} N m"
        far = f" from {b['far']:.3g} N m" if b.get("far") is not None else ""
        print(f"{b['j_ratio']:8.3g} {_fmt(c, ' N m')!s:>12} {bench:>11}  {b['cause']}{far}")
    U_s = rec["scenario_point"]["U"]
    jc, jb = rec["certificate"]["J_at_scenario_U"], rec["bench"]["J_at_scenario_U"]
    for side in ("low", "high"):
        print(f"J/J_nom at U = {U_s:g} N m, {side} side: certified to {_fmt(jc[side])}, bench "
              f"{_fmt(jb[side].get('boundary'))} ({jb[side]['cause']}); bench / certified = "
              f"{_fmt(rec['conservatism'][f'J_{side}'])}")


def _cmd_certify(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from marc.plots.certificate import plot_certificate
    from marc.runs.folders import check_run_folder, staged
    from marc.studies.certify import CertifyOptions, certify_study
    from marc.system.files import write_json_atomic
    scenario = load(args.scenario, args)
    out = args.out or Path("runs") / f"{scenario.name}-certify"
    check_run_folder(out, "certify")                  # before the bench runs, not after
    if args.steps < 1:
        print(f"marc: error: steps (--steps): {args.steps} must be at least 1", file=sys.stderr)
        return EXIT_USAGE
    options = CertifyOptions(steps=args.steps, controller=args.controller, plant=args.plant)
    runs = (len(options.bench_j_ratios) + 2) * (options.steps + 2)
    with tqdm(total=runs, unit="run", file=sys.stderr, desc="bench runs", leave=False,
              disable=not sys.stderr.isatty()) as bar:
        rec = certify_study(scenario, options, progress=lambda: bar.update(1))
    _print_certify(rec)
    with staged(out, "certify") as stage:
        write_json_atomic(stage / "certificate.json", rec)
        plot_certificate(rec, stage)
    print(f"wrote {out / 'certificate.json'} and certificate.png/.svg")
    return EXIT_OK
