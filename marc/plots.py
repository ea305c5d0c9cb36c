"""Figures of a run (matplotlib, Agg backend, PNG): the ones a person looks at first.

* ``errors.png``: tracking error theta_d - theta1 of every controller vs time, reversals
  marked (paper Figs. 7, 9, 10);
* ``estimates.png``: RLS estimates vs time, true values dashed (Fig. 11);
* ``pe.png``: desired trajectory with the PE index kappa and the update gate (Fig. 6);
* ``compare.png`` (``marc compare``): bench vs ideal error and their difference;
* ``study.png`` (scenarios with variants): friction-peak and bias metrics vs variant.

Plotting only reads ``summary.json`` and the MCAP log; it never changes them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from marc.log import read_log  # noqa: E402

__all__ = ["plot_run", "plot_compare", "plot_study", "plot_sweep"]

_UNITS = {"J": "kg m²", "D": "N m s/rad", "U": "N m", "Fc": "N m"}
_TRUE = {"J": "J", "D": "D", "U": "U", "Fc": "coulomb"}


def _reversals(summary: dict[str, Any], t_end: float) -> list[float]:
    return [t for t in summary.get("reversals", []) if t < t_end]


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _errors(summary: dict, log: dict, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for name in summary["controllers"]:
        if name in log:
            a = log[name]
            ax.plot(a["t"], 1e3 * a["error"], lw=0.9, label=name)
    t_end = max((log[n]["t"][-1] for n in log), default=0.0)
    for i, t in enumerate(_reversals(summary, t_end)):
        ax.axvline(t, color="0.6", ls=":", lw=0.8, label="velocity reversal" if i == 0 else None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tracking error θd − θ [mrad]")
    ax.set_title(f"{summary['scenario']}: tracking error on the {summary['plant']} plant")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    return _save(fig, out / "errors.png")


def _estimates(summary: dict, log: dict, out: Path) -> Path | None:
    adaptive = [n for n, r in summary["controllers"].items()
                if r.get("estimates") and n in log and "t_estimator" in log[n]]
    if not adaptive:
        return None
    names = [p for p in ("J", "D", "U", "Fc") if any(p in log[n] for n in adaptive)]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names) + 0.6), sharex=True)
    truth = summary["plant_params"]
    for ax, p in zip(np.atleast_1d(axes), names):
        for n in adaptive:
            if p in log[n]:
                ax.plot(log[n]["t_estimator"], log[n][p], lw=1.0, label=n)
        ax.axhline(truth[_TRUE[p]], color="k", ls="--", lw=1.0, label=f"true {p}")
        ax.set_ylabel(f"{p} [{_UNITS[p]}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    fig.suptitle(f"{summary['scenario']}: RLS estimates on the {summary['plant']} plant "
                 f"(true values dashed)")
    return _save(fig, out / "estimates.png")


def _pe(summary: dict, log: dict, out: Path) -> Path | None:
    adaptive = [n for n, r in summary["controllers"].items()
                if r.get("estimates") and n in log and "t_estimator" in log[n]]
    if not adaptive:
        return None
    a = log[adaptive[0]]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    ax1.plot(a["t"], np.degrees(a["theta_d"]), color="C0", label="θd")
    ax1.set_ylabel("desired angle θd [deg]")
    te = a["t_estimator"]
    for mask, color, label in ((a["gate"] > 0.5, "C2", "condition (18) holds"),
                               (a["updated"] > 0.5, "C3", "RLS updated")):
        ax1.fill_between(te, 0, 1, where=mask, color=color, alpha=0.18, step="mid",
                         transform=ax1.get_xaxis_transform(), label=label)
    ax1.legend(loc="upper right", fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.semilogy(te, np.maximum(a["kappa"], 1e-12), color="C1", lw=0.9, label="κ (eq. 8)")
    ax2.set_ylabel("PE index κ [-]")
    ax2.set_xlabel("time [s]")
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{summary['scenario']}: desired trajectory, PE index and update gate "
                 f"({adaptive[0]})")
    return _save(fig, out / "pe.png")


def plot_run(run_dir: str | Path) -> list[Path]:
    """Make the figures of one run (or of every variant and the study) in its folder.

    Parameters
    ----------
    run_dir : str or Path
        Folder with ``summary.json`` and ``run.mcap`` (as written by ``marc run``).

    Returns
    -------
    list of Path
        The PNG files written.

    Raises
    ------
    FileNotFoundError
        If the folder has no ``summary.json``.
    """
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    if "variants" in summary:
        written = []
        for name in summary["variants"]:
            written += plot_run(run_dir / name)
        return written + [plot_study(summary, run_dir)]
    log = read_log(run_dir / "run.mcap")
    figures = [_errors(summary, log, run_dir), _estimates(summary, log, run_dir),
               _pe(summary, log, run_dir)]
    return [f for f in figures if f is not None]


def plot_study(summary: dict[str, Any], out: Path) -> Path:
    """Friction-peak and bias metrics of every controller vs variant (``study.png``).

    Parameters
    ----------
    summary : dict
        Summary with ``variants``.
    out : Path
        Folder to write into.

    Returns
    -------
    Path
    """
    variants = list(summary["variants"])
    runs = summary["variants"]
    controllers = list(next(iter(runs.values()))["controllers"])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    x = np.arange(len(variants))
    for n in controllers:
        peaks = [runs[v]["controllers"][n].get("reversal_peak") for v in variants]
        ax1.plot(x, [1e3 * p if p is not None else np.nan for p in peaks], "o-", label=n)
        bias = [(runs[v]["controllers"][n].get("estimate_error") or {}).get("D") for v in variants]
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
    fig.suptitle(f"{summary['scenario']}: metrics by variant")
    return _save(fig, out / "study.png")


def plot_compare(bench: dict, ideal: dict, bench_log: dict, ideal_log: dict, out: Path) -> Path:
    """Bench vs ideal tracking error and bench-minus-ideal difference (``compare.png``).

    Parameters
    ----------
    bench, ideal : dict
        Summaries of the two runs.
    bench_log, ideal_log : dict
        Their logs as read by :func:`marc.log.read_log`.
    out : Path
        Folder to write into.

    Returns
    -------
    Path
    """
    names = [n for n in bench["controllers"] if n in bench_log and n in ideal_log]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.3 * len(names) + 0.6), sharex=True,
                             squeeze=False)
    for ax, n in zip(axes[:, 0], names):
        b, i = bench_log[n], ideal_log[n]
        m = min(len(b["t"]), len(i["t"]))
        ax.plot(b["t"][:m], 1e3 * b["error"][:m], lw=0.9, label="bench")
        ax.plot(i["t"][:m], 1e3 * i["error"][:m], lw=0.9, label="ideal (eq. 2)")
        ax.plot(b["t"][:m], 1e3 * (b["error"][:m] - i["error"][:m]), lw=0.9, color="k",
                alpha=0.7, label="bench − ideal")
        ax.set_ylabel(f"{n}\nerror [mrad]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{bench['scenario']}: MuJoCo bench against the ideal model")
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
    fig, subplots = plt.subplots(1, max(1, len(axes)), figsize=(4.2 * max(1, len(axes)), 3.8),
                                 squeeze=False)
    for ax, key in zip(subplots[0], axes or ["point"]):
        for c in sweep.controllers:
            by_value: dict[float, list[float]] = {}
            for r in rows:
                if r["controller"] == c and r.get(metric) is not None and not r.get("error"):
                    by_value.setdefault(float(r[key]) if key != "point" else 0.0,
                                        []).append(float(r[metric]))
            xs = sorted(by_value)
            if xs:
                ax.plot(xs, [np.mean(by_value[x]) for x in xs], "o-", ms=3, label=c)
        ax.set_xlabel(key)
        ax.set_ylabel(f"{metric} (mean)")
        ax.grid(alpha=0.3)
    if subplots[0][0].get_legend_handles_labels()[0]:       # nothing to plot if all failed
        subplots[0][0].legend(fontsize=8)
    n_fail = sum(1 for r in rows if r.get("error"))
    fig.suptitle(f"sweep {sweep.name}: {metric} by axis ({len(rows)} rows, {n_fail} failed)")
    return _save(fig, path)
