"""Figures of a run (PNG): the ones a person looks at first.

* ``errors.png``: tracking error theta_d - theta1 of every controller vs time, reversals
  marked (paper Figs. 7, 9, 10);
* ``estimates.png``: RLS estimates vs time, true values dashed (Fig. 11);
* ``pe.png``: desired trajectory with the PE index kappa and the update gate (Fig. 6);
* ``compare.png`` (``marc compare``): bench vs ideal error and their difference;
* ``study.png`` (scenarios with variants): friction-peak and bias metrics vs variant.

Plotting only reads ``summary.json`` and the MCAP log; it never changes them. The log is
streamed and each series decimated (:mod:`marc.decimate`): a 600 s run plots in bounded
memory. On long runs the shaded spans of ``pe.png`` are drawn at bucket resolution.

The figures are :class:`matplotlib.figure.Figure` objects saved directly, without pyplot:
importing or using this module selects no backend, opens no window and leaves the
program's own matplotlib backend alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from marc.decimate import MinMaxDecimator
from marc.log import LogReader, RunFileError, read_summary
from marc.summary import RunSummary, StudySummary

__all__ = ["plot_run", "read_series", "plot_compare", "plot_study", "plot_sweep", "BUCKETS"]

_UNITS = {"J": "kg m²", "D": "N m s/rad", "U": "N m", "Fc": "N m"}
_TRUE = {"J": "J", "D": "D", "U": "U", "Fc": "coulomb"}


BUCKETS = 2000
"""Time buckets per series in the run figures: about two per pixel column of a 9 in wide
figure at 110 dpi. Each keeps its first, min, max and last sample (:mod:`marc.decimate`)."""

_READ = {"measurement": ("error",), "reference": ("theta_d",),
         "estimates": ("J", "D", "U", "Fc"), "pe": ("kappa", "gate", "updated")}

Series = dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]
"""controller -> field -> (t [s], values), decimated."""


def _reversals(summary: RunSummary, t_end: float) -> list[float]:
    return [t for t in summary.reversals or [] if t < t_end]


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _estimated(summary: RunSummary) -> list[str]:
    """Controllers with final estimates (an estimator)."""
    return [n for n, r in summary.controllers.items() if getattr(r, "estimates", None)]


def _adaptive(summary: RunSummary, series: Series) -> list[str]:
    return [n for n in _estimated(summary) if "J" in series.get(n, {})]


def _label(summary: RunSummary, name: str) -> str:
    return name + (" (failed)" if name in summary.failed() else "")


def _errors(summary: RunSummary, series: Series, out: Path) -> Path:
    fig = Figure(figsize=(9, 4.5))
    ax = fig.subplots()
    t_end = 0.0
    for name in summary.controllers:
        if "error" in series.get(name, {}):
            t, e = series[name]["error"]
            ax.plot(t, 1e3 * e, lw=0.9, label=_label(summary, name))
            t_end = max(t_end, float(t[-1]))
    for i, t in enumerate(_reversals(summary, t_end)):
        ax.axvline(t, color="0.6", ls=":", lw=0.8, label="velocity reversal" if i == 0 else None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tracking error θd − θ [mrad]")
    ax.set_title(f"{summary.scenario}: tracking error on the {summary.plant} plant")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    return _save(fig, out / "errors.png")


def _estimates(summary: RunSummary, series: Series, out: Path) -> Path | None:
    adaptive = _adaptive(summary, series)
    if not adaptive:
        return None
    names = [p for p in ("J", "D", "U", "Fc") if any(p in series[n] for n in adaptive)]
    fig = Figure(figsize=(9, 2.2 * len(names) + 0.6))
    axes = fig.subplots(len(names), 1, sharex=True)
    truth = summary.plant_params
    for ax, p in zip(np.atleast_1d(axes), names):
        for n in adaptive:
            if p in series[n]:
                ax.plot(*series[n][p], lw=1.0, label=_label(summary, n))
        ax.axhline(truth[_TRUE[p]], color="k", ls="--", lw=1.0, label=f"true {p}")
        ax.set_ylabel(f"{p} [{_UNITS[p]}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    fig.suptitle(f"{summary.scenario}: RLS estimates on the {summary.plant} plant "
                 f"(true values dashed)")
    return _save(fig, out / "estimates.png")


def _pe(summary: RunSummary, series: Series, out: Path) -> Path | None:
    adaptive = [n for n in _adaptive(summary, series)
                if {"theta_d", "kappa", "gate", "updated"} <= set(series[n])]
    if not adaptive:
        return None
    a = series[adaptive[0]]
    fig = Figure(figsize=(9, 5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t, theta_d = a["theta_d"]
    ax1.plot(t, np.degrees(theta_d), color="C0", label="θd")
    ax1.set_ylabel("desired angle θd [deg]")
    for key, color, label in (("gate", "C2", "condition (18) holds"),
                              ("updated", "C3", "RLS updated")):
        te, flag = a[key]
        ax1.fill_between(te, 0, 1, where=flag > 0.5, color=color, alpha=0.18, step="mid",
                         transform=ax1.get_xaxis_transform(), label=label)
    ax1.legend(loc="upper right", fontsize=8)
    ax1.grid(alpha=0.3)
    te, kappa = a["kappa"]
    ax2.semilogy(te, np.maximum(kappa, 1e-12), color="C1", lw=0.9, label="κ (eq. 8)")
    ax2.set_ylabel("PE index κ [-]")
    ax2.set_xlabel("time [s]")
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{summary.scenario}: desired trajectory, PE index and update gate "
                 f"({adaptive[0]})")
    return _save(fig, out / "pe.png")


def read_series(path: str | Path, summary: RunSummary, buckets: int = BUCKETS) -> Series:
    """Stream the signals the run figures show from a log, decimated.

    Reads the tracking error of every controller, and for the adaptive ones (those with
    estimates in the summary) the RLS estimates, the PE index and gate; the desired angle
    of the first adaptive one. Memory stays bounded whatever the run's length.

    Parameters
    ----------
    path : str or Path
        The run's ``run.mcap``.
    summary : RunSummary
        Its summary (one run, not variants).
    buckets : int
        Time buckets per series (:class:`marc.decimate.MinMaxDecimator`).

    Returns
    -------
    dict
        controller -> field -> (t [s], values), at most 4 * ``buckets`` points each, for
        the controllers of the summary that have at least two logged ticks.

    Raises
    ------
    marc.log.RunFileError
        If the log is empty, not MCAP or corrupt, or no controller has two logged ticks
        (the message gives the first controller's failure from the summary).
    OSError
        If the log cannot be read.
    """
    results = summary.controllers
    adaptive = _estimated(summary)
    wanted = {"reference": set(adaptive[:1]), "estimates": set(adaptive), "pe": set(adaptive),
              "measurement": set(results)}

    def pick(controller: str, group: str, t: np.ndarray) -> np.ndarray:
        return np.full(len(t), controller in wanted[group])

    decimators: dict[tuple[str, str], MinMaxDecimator] = {}
    for batch in LogReader(path).batches(_READ, pick):
        for field, values in batch.values.items():
            key = (batch.controller, field)
            if key not in decimators:
                decimators[key] = MinMaxDecimator(buckets)
            decimators[key].add(batch.t, values)
    plotted = {c for (c, f), d in decimators.items() if f == "error" and d.count >= 2}
    if not plotted:
        raise RunFileError(f"{path}: nothing to plot: no controller of the summary has two "
                           f"logged ticks{summary.failure_note()}")
    series: Series = {}
    for (controller, field), d in decimators.items():
        if controller in plotted:
            series.setdefault(controller, {})[field] = d.result()
    return series


def plot_run(run_dir: str | Path, buckets: int = BUCKETS) -> list[Path]:
    """Make the figures of one run (or of every variant and the study) in its folder.

    The log is streamed and every series decimated to at most 4 * ``buckets`` points
    (first, min, max and last of each time bucket), so a long run takes time in
    proportion to its log and bounded memory.

    Parameters
    ----------
    run_dir : str or Path
        Folder with ``summary.json`` and ``run.mcap`` (as written by ``marc run``).
    buckets : int
        Time buckets per series.

    Returns
    -------
    list of Path
        The PNG files written.

    Raises
    ------
    marc.log.RunFileError
        If ``summary.json`` or the log is unusable (not JSON or not a summary, empty, not
        MCAP, corrupt), or no controller has two logged ticks to draw; nothing is written.
    OSError
        If a file cannot be read (``FileNotFoundError`` for a missing ``summary.json`` or
        ``run.mcap``) or a figure cannot be written.
    """
    run_dir = Path(run_dir)
    summary = read_summary(run_dir / "summary.json")
    if isinstance(summary, StudySummary):
        written = []
        for name in summary.variants:
            written += plot_run(run_dir / name, buckets)
        return written + [plot_study(summary, run_dir)]
    mcap = run_dir / "run.mcap"
    if not mcap.exists():
        raise RunFileError(f"{mcap}: missing, though {run_dir / 'summary.json'} is there "
                           f"(the run's log was moved or deleted)")
    series = read_series(mcap, summary, buckets)
    figures = [_errors(summary, series, run_dir), _estimates(summary, series, run_dir),
               _pe(summary, series, run_dir)]
    return [f for f in figures if f is not None]


def plot_study(summary: StudySummary, out: Path) -> Path:
    """Friction-peak and bias metrics of every controller vs variant (``study.png``).

    Parameters
    ----------
    summary : StudySummary
        Summary with variants.
    out : Path
        Folder to write into.

    Returns
    -------
    Path
    """
    variants = list(summary.variants)
    runs = summary.variants
    controllers = list(next(iter(runs.values())).controllers)
    fig = Figure(figsize=(11, 4.2))
    ax1, ax2 = fig.subplots(1, 2)
    x = np.arange(len(variants))
    for n in controllers:
        peaks = [getattr(runs[v].controllers[n], "reversal_peak", None) for v in variants]
        ax1.plot(x, [1e3 * p if p is not None else np.nan for p in peaks], "o-", label=n)
        bias = [(getattr(runs[v].controllers[n], "estimate_error", None) or {}).get("D")
                for v in variants]
        if any(b is not None for b in bias):
            ax2.plot(x, [100 * b if b is not None else np.nan for b in bias], "o-", label=n)
    for ax in (ax1, ax2):
        ax.set_xticks(x, variants, rotation=20)
        ax.set_xlabel("variant")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("mean reversal peak of |θd − θ| [mrad]")
    ax1.set_title("friction peaks after velocity reversals")
    ax1.legend(fontsize=8)
    ax2.set_ylabel("bias of the D estimate [% of true D]")
    ax2.set_title("RLS bias of D")
    if ax2.lines:
        ax2.legend(fontsize=8)
    fig.suptitle(f"{summary.scenario}: metrics by variant")
    return _save(fig, out / "study.png")


def plot_compare(bench: RunSummary, ideal: RunSummary, bench_log: dict, ideal_log: dict,
                 out: Path) -> Path:
    """Bench vs ideal tracking error and bench-minus-ideal difference (``compare.png``).

    Parameters
    ----------
    bench, ideal : RunSummary
        Summaries of the two runs.
    bench_log, ideal_log : dict
        Their logs as read by :func:`marc.log.read_log`.
    out : Path
        Folder to write into.

    Returns
    -------
    Path
    """
    names = [n for n in bench.controllers if n in bench_log and n in ideal_log]
    fig = Figure(figsize=(9, 2.3 * len(names) + 0.6))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)
    for ax, n in zip(axes[:, 0], names):
        b, i = bench_log[n], ideal_log[n]
        m = min(len(b["t"]), len(i["t"]))
        ax.plot(b["t"][:m], 1e3 * b["error"][:m], lw=0.9, label="bench")
        ax.plot(i["t"][:m], 1e3 * i["error"][:m], lw=0.9, label="ideal (rigid, same friction)")
        ax.plot(b["t"][:m], 1e3 * (b["error"][:m] - i["error"][:m]), lw=0.9, color="k",
                alpha=0.7, label="bench − ideal")
        ax.set_ylabel(f"{n}\nerror [mrad]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{bench.scenario}: MuJoCo bench against the ideal model")
    return _save(fig, out / "compare.png")


def plot_sweep(sweep, rows: list[dict[str, Any]], path: Path) -> Path:
    """Sweep metric vs each axis, one line per controller (mean over the rest) (``sweep.png``).

    Parameters
    ----------
    sweep : marc.sweep.Sweep
        The sweep (axes, metric).
    rows : list of dict
        Its results table.
    path : Path
        PNG file to write.

    Returns
    -------
    Path
    """
    axes = sweep.axis_names + (["seed"] if len(sweep.seeds) > 1 else [])
    metric = sweep.metric
    fig = Figure(figsize=(4.2 * max(1, len(axes)), 3.8))
    subplots = fig.subplots(1, max(1, len(axes)), squeeze=False)
    for ax, key in zip(subplots[0], axes or ["point"]):
        values = [r.get(key) for r in rows] if key != "point" else [0.0]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        # a string or boolean axis (plant.kind: [bench, ideal]) is categorical, in file order
        order = {v: i for i, v in enumerate(dict.fromkeys(map(str, values)))}
        for c in sweep.controllers:
            by_value: dict[float, list[float]] = {}
            for r in rows:
                if r["controller"] == c and r.get(metric) is not None and not r.get("error"):
                    x = (0.0 if key == "point" else float(r[key]) if numeric
                         else float(order[str(r[key])]))
                    by_value.setdefault(x, []).append(float(r[metric]))
            xs = sorted(by_value)
            if xs:
                ax.plot(xs, [np.mean(by_value[x]) for x in xs], "o-" if numeric else "o",
                        ms=3 if numeric else 5, label=c)      # categories are not joined
        if not numeric:
            ax.set_xticks(list(order.values()), list(order))
        ax.set_xlabel(key)
        ax.set_ylabel(f"{metric} (mean)")
        ax.grid(alpha=0.3)
    if subplots[0][0].get_legend_handles_labels()[0]:       # nothing to plot if all failed
        subplots[0][0].legend(fontsize=8)
    n_fail = sum(1 for r in rows if r.get("error"))
    fig.suptitle(f"sweep {sweep.name}: {metric} by axis ({len(rows)} rows, {n_fail} failed)")
    return _save(fig, path)
