"""The console table of a run, like the paper's Table 3: at most :data:`WIDTH` columns at
the default settings, a unit under every column's name, and 0 for values below the
precision of their inputs."""

from __future__ import annotations

import re

from marc.results.summary import ControllerSummary, FailedController, RunSummary

__all__ = ["format_table", "WIDTH", "ROUNDOFF"]

WIDTH = 120
"""Columns of the table's lines (a controller name longer than 11 characters widens it)."""

ROUNDOFF = 2.0**-50
"""Magnitude below which a metric is printed as 0 [its SI unit]: 8.9e-16, roundoff of
values of order 1 (an angle of a few rad has an ulp of 4.4e-16), as the log writes them
(:data:`marc.results.log_format.FLOOR`). A symmetric bench's coupling does not twist: its
twist is 1e-24 rad of roundoff, printed 0."""

_COLUMNS = (("RMSD", "[mrad]"), ("settled", "[mrad]"), ("max |e|", "[mrad]"),
            ("substep", "[mrad]"), ("/{base}", "[-]"), ("settled", "/{base} [-]"),
            ("improv.", "[%]"), ("rev.peak", "[mrad]"), ("twist", "rms [urad]"),
            ("wall", "[s]"))
"""(name, unit) of each column after the controller's, in two header lines."""


def _number(value: float | None, scale: float = 1.0, spec: str = "#.4g") -> str:
    """``value * scale`` formatted; "-" where the metric does not exist, "0" below
    :data:`ROUNDOFF`. The ``#`` of ``spec`` keeps trailing zeros (0.4700), not a bare
    trailing point (176 for 176.3 at three digits)."""
    if value is None or value != value:
        return "-"
    if abs(value) < ROUNDOFF:
        return "0"
    return f"{value * scale:{spec}}".removesuffix(".")


def _wrap(text: str) -> list[str]:
    """``text`` in lines of at most :data:`WIDTH`, broken after a comma or a semicolon (never
    inside a quantity and its unit), the next lines indented."""
    lines = [""]
    for part in _pieces(text):
        if lines[-1] and len(lines[-1]) + len(part) > WIDTH:
            lines[-1] = lines[-1].rstrip()
            lines.append("  " + part.lstrip())
        else:
            lines[-1] += part
    return lines


def _pieces(text: str) -> list[str]:
    """``text`` cut after each ", " and "; " (the separators kept on the left part)."""
    return [p for p in re.split(r"(?<=[,;] )", text) if p]


def _plant_line(summary: RunSummary) -> str:
    p = summary.plant_params
    friction = f"Coulomb = {p['coulomb']:.4g} N m"
    if p.get("breakaway", p["coulomb"]) > p["coulomb"]:
        friction += f", breakaway {p['breakaway']:.4g} N m"
    hz = summary.coupling_frequency_hz
    mode = f", coupling mode {hz:.1f} Hz" if hz else ""
    settle = summary.settle_time
    settled = ""
    if settle is not None:
        settled = (f"; settled: t >= {settle:g} s" if summary.duration > settle else
                   f"; no settled window (the first period ends at {settle:g} s)")
    return (f"scenario {summary.scenario} on the {summary.plant} plant: "
            f"J = {p['J']:.4g} kg m^2, D = {p['D']:.4g} N m s/rad, U = {p['U']:.4g} N m, "
            f"{friction}{mode}; {summary.ticks} ticks of "
            f"{summary.duration / summary.ticks * 1e3:g} ms" + settled)


def _row(r: ControllerSummary, base: ControllerSummary | None, rigid: bool) -> list[str]:
    """The cells of one controller's row, after its name."""
    ratio = r.rmsd / base.rmsd if base is not None and base.rmsd else None
    ratio_settled = (r.settled_rmsd / base.settled_rmsd if base is not None
                     and r.settled_rmsd is not None and base.settled_rmsd else None)
    improvement = None if ratio is None else 100.0 * (1.0 - ratio)
    return [_number(r.rmsd, 1e3), _number(r.settled_rmsd, 1e3), _number(r.max_abs_error, 1e3),
            _number(r.intersample_max_abs_error, 1e3), _number(ratio, spec="#.3g"),
            _number(ratio_settled, spec="#.3g"),
            "0.0" if improvement == 0 else _number(improvement, spec=".1f"),
            _number(r.reversal_peak, 1e3),
            "-" if rigid else _number(r.twist_rms, 1e6, "#.3g"), f"{r.wall_s:.2f}"]


def _ms(value: float | None) -> str:
    """A time [s] in ms, "-" where undefined (a response that never reaches 90 %)."""
    return "-" if value is None or value != value else f"{1e3 * value:.0f} ms"


def _response_line(name: str, r: ControllerSummary | FailedController) -> str | None:
    """The step or sine metrics of one controller, for a run with such a reference."""
    step = getattr(r, "step_response", None)
    if step is not None:
        over = step["overshoot_percent"]
        sse = step["steady_state_error"]
        return (f"{name} step: rise (10-90 %) {_ms(step['rise_time'])}, overshoot "
                f"{'-' if over is None or over != over else f'{over:.1f} %'}, settling (2 %) "
                f"{_ms(step['settling_time'])}, steady-state error {_number(sse, 1e3, '.3g')}"
                f" mrad")
    sine = getattr(r, "sine_response", None)
    if sine is not None:
        return (f"{name} sine: gain theta1/theta_d {sine['gain']:.4g}, phase "
                f"{sine['phase_deg']:.2f} deg")
    return None


def format_table(summary: RunSummary) -> str:
    """Text table of a run, like the paper's Table 3.

    Columns: controller, RMSD over the whole run and over the settled window (after the
    reference's first period), max |error| at the ticks and over every physics substep
    [mrad], both RMSDs relative to the baseline and the whole run's improvement over it
    [%], mean reversal peak [mrad], RMS coupling twist [urad] ("-" on the rigid ideal
    plant), wall time [s]; under each name its unit. Before it, the plant (its effective
    J, D, U, friction and the coupling's mode); after it, for a step or sine reference, one
    line per controller with its step metrics (rise time, overshoot, settling time,
    steady-state error) or its sine tracking (gain and phase at the sine's frequency), then
    one line per controller with an estimator giving its final J, D, U (and Fc) estimates with
    units. Values below :data:`ROUNDOFF` print as 0; lines are at most :data:`WIDTH` wide
    unless a controller's name is longer than 11 characters.

    Parameters
    ----------
    summary : RunSummary
        As returned by :func:`marc.runs.runner.run`.

    Returns
    -------
    str
    """
    results = summary.controllers
    base_name = summary.baseline or next(iter(results))
    base = results.get(base_name)
    base = base if isinstance(base, ControllerSummary) else None
    rigid = summary.plant == "ideal"
    rows = {n: _row(r, base, rigid) for n, r in results.items()
            if isinstance(r, ControllerSummary)}
    heads = [(a.format(base=base_name), b.format(base=base_name)) for a, b in _COLUMNS]
    widths = [max(len(a), len(b), *(len(c[i]) for c in rows.values())) for i, (a, b)
              in enumerate(heads)]
    w = max(10, *(len(name) for name in results))
    lines = _wrap(_plant_line(summary))
    lines.append(f"{'controller':<{w}} " + " ".join(f"{a:>{k}}" for (a, _), k
                                                     in zip(heads, widths)))
    lines.append(f"{'':<{w}} " + " ".join(f"{b:>{k}}" for (_, b), k in zip(heads, widths)))
    for name, r in results.items():
        if isinstance(r, FailedController):
            lines.append(f"{name:<{w}} FAILED: {r.error}")
        else:
            lines.append(f"{name:<{w}} " + " ".join(f"{c:>{k}}" for c, k
                                                     in zip(rows[name], widths)))
    for name, r in results.items():
        response = _response_line(name, r)
        if response:
            lines += _wrap(response)
    for name, r in results.items():
        est = getattr(r, "estimates", None)
        if est:
            parts = [f"J = {est['J']:.4g} kg m^2", f"D = {est['D']:.4g} N m s/rad",
                     f"U = {est['U']:.4g} N m"]
            if "Fc" in est:
                parts.append(f"Fc = {est['Fc']:.4g} N m")
            lines += _wrap(f"{name} estimates: {', '.join(parts)}")
    return "\n".join(lines)
