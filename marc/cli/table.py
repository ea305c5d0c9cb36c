"""The console table of a run, like the paper's Table 3."""

from __future__ import annotations

from marc.results.summary import ControllerSummary, FailedController, RunSummary

__all__ = ["format_table"]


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
        As returned by :func:`marc.runs.runner.run`.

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
