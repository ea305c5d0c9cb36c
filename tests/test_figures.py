"""The figures as matplotlib objects: the panels each has, their titles and axis labels,
the curves in each panel, one style per controller across every figure, units on every
numeric axis, and PNG and SVG files."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, run
from marc.config import from_dict
from marc.plots import (compare_figure, controller_styles, plot_run, read_series, run_figures,
                        schema_unit, study_figure, sweep_figure)
from marc.plots.study import SWEEP_METRICS, variant_axis
from marc.plots.style import (KNOWN_STYLES, MAX_REVERSALS, band_handles, log_scale, mark_reversals,
                              math_unit, shade)
from marc.results.summary import StudySummary
from marc.sweep import METRICS, Sweep

ERROR_LABEL = r"$\theta_d - \theta$ [mrad]"
TIME_LABEL = "$t$ [s]"


def _data_lines(ax) -> list[str]:
    """Labels of the curves of data in an axes (reversal, truth and threshold lines are
    labelled with a leading underscore)."""
    return [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]


def _legend_labels(fig) -> list[str]:
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    return [t.get_text() for t in fig.legends[0].get_texts()]


@pytest.fixture(scope="module")
def table3(tmp_path_factory):
    """The paper's five controllers and a user controller, 1.2 s (one reversal); the
    II-adaptive RLS refuses calls below kappa 1e-2, so both kinds of span occur."""
    out = tmp_path_factory.mktemp("table3")
    sc = from_dict({
        "name": "figures", "duration": 1.2,
        "plant": {"J": 64e-4, "D": 15e-3, "U": 12e-2, "coulomb": 0.006},
        "controllers": [
            {"name": "PID", "kind": "pid"},
            {"name": "I", "kind": "marc", "algorithm": 1},
            {"name": "II", "kind": "marc", "algorithm": 2},
            {"name": "I-adaptive", "kind": "marc", "algorithm": 1, "adaptive": True},
            {"name": "II-adaptive", "kind": "marc", "algorithm": 2, "adaptive": True,
             "estimator": {"kappa_min": 1e-2}},
            {"name": "GravityPid", "kind": "python", "entry": "gravity_pid.py:GravityPid"}]},
        base=REPO / "examples")
    summary = run(sc, out)
    return out, summary, run_figures(summary, read_series(out / "run.mcap", summary))


@pytest.mark.slow
def test_a_run_has_the_paper_figures(table3):
    _, _, figures = table3
    assert list(figures) == ["trajectory", "errors", "errors_adaptive", "estimates", "pe",
                             "commands"]
    for fig in figures.values():
        assert "figures, bench plant" in fig.get_suptitle().splitlines()
        assert fig.get_figwidth() == pytest.approx(3.5)            # one column
    assert "Fig. 6" in figures["trajectory"].get_suptitle()
    assert "Fig. 9" in figures["errors"].get_suptitle()
    assert "Fig. 10" in figures["errors_adaptive"].get_suptitle()
    assert "Fig. 11" in figures["estimates"].get_suptitle()


def test_trajectory_has_angle_velocity_and_acceleration(table3):
    _, summary, figures = table3
    main = figures["trajectory"].axes
    assert [ax.get_ylabel() for ax in main] == [r"$\theta_d$ [rad]", r"$\dot{\theta}_d$ [rad/s]",
                                                r"$\ddot{\theta}_d$ [rad/s$^2$]"]
    assert [ax.get_xlabel() for ax in main] == ["", "", TIME_LABEL]
    assert [ax.get_ylabel() for ax in main[0].child_axes] == ["[deg]"]   # theta_d in deg too
    for ax in main:
        assert len(_data_lines(ax)) == 1
        reversals = [line.get_xdata()[0] for line in ax.get_lines()
                     if line.get_label() == "_reversal"]
        assert reversals == summary.reversals == [pytest.approx(1.0)]


def test_each_controller_has_its_own_error_panel_against_pid(table3):
    """Fig. 9: I, II and the user's controller each in a panel with PID (I and II coincide
    on this plant and hid each other in one panel); Fig. 10 the adaptive ones."""
    _, _, figures = table3
    for stem, others in (("errors", ["I", "II", "GravityPid"]),
                         ("errors_adaptive", ["I-adaptive", "II-adaptive"])):
        axes = figures[stem].axes
        assert [_data_lines(ax) for ax in axes] == [["PID", n] for n in others]
        assert [ax.get_title(loc="left") for ax in axes] == [
            f"({chr(97 + i)}) {n} against PID" for i, n in enumerate(others)]
        assert [ax.get_ylabel() for ax in axes] == [ERROR_LABEL] * len(others)
        assert axes[-1].get_xlabel() == TIME_LABEL
        labels = _legend_labels(figures[stem])
        assert labels[0].startswith("PID: RMSD ") and labels[0].endswith(" mrad")
        assert labels[-1] == r"reversal of $\dot\theta_d$"
    limits = {ax.get_ylim() for stem in ("errors", "errors_adaptive")
              for ax in figures[stem].axes}
    assert len(limits) == 1                                   # one y scale in both figures


def test_a_controller_has_one_style_in_every_figure(table3):
    _, _, figures = table3
    seen: dict[str, set] = {}
    for fig in figures.values():
        for ax in fig.axes:
            for line in ax.get_lines():
                if line.get_label() in KNOWN_STYLES or line.get_label() == "GravityPid":
                    seen.setdefault(line.get_label(), set()).add(
                        (line.get_color(), line.get_linestyle()))
    assert set(seen) == {"PID", "I", "II", "I-adaptive", "II-adaptive", "GravityPid"}
    assert all(len(styles) == 1 for styles in seen.values()), seen
    assert next(iter(seen["PID"]))[0] == "#000000"
    colors = [next(iter(s))[0] for s in seen.values()]
    assert len(set(colors)) == len(colors)


def test_controller_styles_are_fixed_by_name():
    names = ["PID", "Mine", "Other", "I-adaptive-fc", "II-adaptive-fc"]
    styles = controller_styles(names)
    assert styles["PID"] == KNOWN_STYLES["PID"]
    assert controller_styles(reversed(names)) == styles              # not by position
    assert controller_styles(["Mine"])["Mine"] == controller_styles(["PID", "Mine"])["Mine"]
    assert len({s.color for s in styles.values()}) == len(names)
    reserved = {s.color for s in KNOWN_STYLES.values()}
    assert not {styles[n].color for n in names if n not in KNOWN_STYLES} & reserved


def test_estimates_have_a_column_per_adaptive_controller_and_the_truth(table3):
    _, summary, figures = table3
    fig = figures["estimates"]
    axes = np.array(fig.axes).reshape(3, 2)
    assert [ax.get_title() for ax in axes[0]] == ["I-adaptive", "II-adaptive"]
    assert [ax.get_ylabel() for ax in axes[:, 0]] == [
        r"$\hat{J}$ [g m$^2$]", r"$\hat{D}$ [mN m s/rad]", r"$\hat{U}$ [N m]"]
    assert [ax.get_xlabel() for ax in axes[-1]] == [TIME_LABEL] * 2
    for j, name in enumerate(["I-adaptive", "II-adaptive"]):
        for ax, (p, scale) in zip(axes[:, j], (("J", 1e3), ("D", 1e3), ("U", 1.0))):
            assert _data_lines(ax) == [name]
            truth = [line.get_ydata()[0] for line in ax.get_lines() if line.get_label() == "_truth"]
            assert truth == [pytest.approx(scale * summary.plant_params[p])]
    for row in axes:
        assert row[0].get_ylim() == row[1].get_ylim()                # shared per parameter
    assert _legend_labels(fig) == ["I-adaptive", "II-adaptive", "plant's value",
                                   "(18) holds, no update", "(18) holds, RLS updated",
                                   r"reversal of $\dot\theta_d$"]


def test_pe_shows_every_adaptive_controller_and_its_kappa_threshold(table3):
    """The summary carries each estimator's kappa_min: 0 (the paper's kappa > 0) is said in
    the panel's title, 1e-2 is drawn as a line at 1e-2."""
    _, _, figures = table3
    fig = figures["pe"]
    main = fig.axes
    assert [_data_lines(ax) for ax in main] == [["theta_d"], ["I-adaptive"], ["II-adaptive"]]
    kappa = main[1:]
    assert all(ax.get_yscale() == "log" for ax in kappa)
    assert kappa[0].get_ylim() == kappa[1].get_ylim()
    assert [ax.get_ylabel() for ax in kappa] == [r"$\kappa$ (eq. 8) [-]"] * 2
    first, second = (ax.get_title(loc="left") for ax in kappa)
    assert first == r"(a) I-adaptive: $\kappa_{min} = 0$: any $\kappa > 0$ may update"
    assert second == r"(b) II-adaptive: $\kappa_{min} = 1.0 \times 10^{-2}$"
    lines = {line.get_label(): line.get_ydata()[0] for line in kappa[1].get_lines()
             if line.get_label().startswith("_kappa")}
    assert lines == {"_kappa_min": 1e-2}
    labels = _legend_labels(fig)
    assert labels[:2] == [r"$\kappa$ of I-adaptive", r"$\kappa$ of II-adaptive"]
    assert r"threshold $\kappa_{min}$ (eq. 8)" in labels
    assert "(18) holds, no update" in labels and "(18) holds, RLS updated" in labels


@pytest.mark.slow
def test_pe_brackets_a_threshold_the_summary_does_not_give(table3):
    """Without kappa_min (a summary written before it, or a user's estimator that does not
    say) the threshold lies between the largest kappa refused under (18) and the smallest
    updated, as the log shows them."""
    out, summary, _ = table3
    unknown = dataclasses.replace(summary, controllers={
        n: dataclasses.replace(c, kappa_min=None) for n, c in summary.controllers.items()})
    fig = run_figures(unknown, read_series(out / "run.mcap", unknown))["pe"]
    first, second = (ax.get_title(loc="left") for ax in fig.axes[1:])
    assert first.startswith("(a) I-adaptive: $\\kappa_{min} <")
    assert second.startswith("(b) II-adaptive: $") and r"\leq \kappa_{min} <" in second
    lines = {line.get_label(): line.get_ydata()[0] for line in fig.axes[2].get_lines()
             if line.get_label().startswith("_kappa")}
    assert lines["_kappa_refused"] <= 1e-2 < lines["_kappa_updated"]


@pytest.mark.slow
def test_plot_run_writes_png_and_svg_of_each_figure(table3):
    out, _, _ = table3
    written = plot_run(out)
    stems = ["trajectory", "errors", "errors_adaptive", "estimates", "pe", "commands"]
    assert [p.name for p in written] == [f"{s}.{x}" for s in stems for x in ("png", "svg")]
    for p in written:
        head = p.read_bytes()[:200]
        assert head.startswith(b"\x89PNG\r\n\x1a\n") if p.suffix == ".png" else b"<svg" in head


def test_a_run_without_adaptive_controllers_has_no_fig_10_or_11(tmp_path):
    summary = run(from_dict({"name": "plain", "duration": 0.4, "controllers": [
        {"name": "PID"}, {"name": "I", "kind": "marc"}]}), tmp_path)
    figures = run_figures(summary, read_series(tmp_path / "run.mcap", summary))
    assert list(figures) == ["trajectory", "errors", "commands"]
    assert [_data_lines(ax) for ax in figures["errors"].axes] == [["PID", "I"]]


def test_spans_hold_each_call_until_the_next_and_long_runs_skip_the_reversals():
    from matplotlib.figure import Figure
    ax = Figure().subplots()
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    assert shade(ax, t, np.array([0, 1, 1, 0, 1]), "updated")
    assert not shade(ax, t, np.zeros(5), "held")
    (bars,) = ax.collections
    spans = [(p.vertices[:, 0].min(), p.vertices[:, 0].max()) for p in bars.get_paths()]
    assert np.allclose(spans, [(0.1, 0.3), (0.4, 0.5)])
    assert [label for _, label in band_handles(["updated"], [1.0])] == [
        "(18) holds, RLS updated", r"reversal of $\dot\theta_d$"]
    many = np.arange(1.0, MAX_REVERSALS + 2)
    mark_reversals(ax, many)
    assert not ax.get_lines() and len(band_handles(reversals=many)) == 0


# --------------------------------------------------------------------------------------
# Units, study, sweep, compare
# --------------------------------------------------------------------------------------

def test_units_come_from_the_schema():
    assert schema_unit("plant.coulomb") == "N m"
    assert schema_unit("plant.coupling.stiffness") == "N m/rad"
    assert schema_unit("plant.J") == "kg m^2"
    assert schema_unit("controllers.PID.pole") == "rad/s"
    assert schema_unit("controllers.0.estimator.alpha_min") == "rad/s^2"
    assert schema_unit("plant.encoder.dropout_start") == "s"             # an optional field
    assert schema_unit("seed") == ""
    assert schema_unit("plant.nope") is None and schema_unit("plant.J.x") is None
    assert math_unit("kg m^2") == "kg m$^{2}$" and math_unit("-") == ""
    assert log_scale([1e-4, 1e-3, 1e-2]) and not log_scale([0.0, 0.01, 0.02])
    assert not log_scale([20e-4, 80e-4])
    assert set(SWEEP_METRICS) == set(METRICS)


def _study(summary, values: list[float], key: str = "coulomb") -> StudySummary:
    variants = {}
    for v in values:
        params = dict(summary.plant_params, **{key: v})
        if key == "coulomb":
            params["breakaway"] = v                                 # breakaway null: follows
        variants[f"{key}_{v:g}"] = dataclasses.replace(summary, plant_params=params)
    return StudySummary(scenario="study", variants=variants)


def test_study_variants_are_drawn_at_their_value_and_unit(table3):
    _, summary, _ = table3
    values = [0.0, 0.005, 0.01, 0.02, 0.03]
    study = _study(summary, values)
    quantity, found = variant_axis(study)
    assert (quantity.label, found) == ("plant.coulomb [N m]", values)
    fig = study_figure(study)
    peaks, bias = fig.axes
    assert bias.get_xlabel() == "plant.coulomb [N m]" and bias.get_xscale() == "linear"
    assert peaks.get_ylabel() == "reversal peak [mrad]"
    assert bias.get_ylabel() == r"bias of $\hat{D}$ [% of $D$]"
    assert _data_lines(peaks) == ["PID", "I", "II", "I-adaptive", "II-adaptive", "GravityPid"]
    assert _data_lines(bias) == ["I-adaptive", "II-adaptive"]
    assert list(peaks.get_lines()[0].get_xdata()) == values           # not evenly spaced
    decades = study_figure(_study(summary, [1e-3, 1e-2, 1e-1], "J"))
    assert decades.axes[1].get_xscale() == "log"
    assert decades.axes[1].get_xlabel() == "plant.J [kg m$^{2}$]"


def test_study_variants_without_a_plant_value_keep_their_names(table3):
    _, summary, _ = table3
    study = StudySummary(scenario="s", variants={"slow": summary, "fast": summary})
    assert variant_axis(study) is None
    fig = study_figure(study)
    assert [t.get_text() for t in fig.axes[1].get_xticklabels()] == ["slow", "fast"]
    assert fig.axes[1].get_xlabel() == "variant"
    assert all(line.get_linestyle() == "None" for line in fig.axes[0].get_lines())


def _sweep_rows(sweep: Sweep) -> list[dict]:
    """A synthetic results table: rmsd = 1e-3 (1 + coulomb/0.01 + J/1e-3) + seed * 1e-5."""
    rows = []
    for c in (0.0, 0.01, 0.02):
        for J in (1e-4, 1e-3, 1e-2):
            for k in (700.0, 1300.0):
                for seed in sweep.seeds:
                    for i, name in enumerate(sweep.controllers):
                        rmsd = 1e-3 * (1 + i) * (1 + c / 0.01 + J / 1e-3) + seed * 1e-5
                        rows.append({"plant.coulomb": c, "plant.J": J,
                                     "plant.coupling.stiffness": k, "seed": seed,
                                     "controller": name, "rmsd": rmsd, "error": ""})
    rows.append({**rows[0], "rmsd": None, "error": "diverged"})
    return rows


def test_sweep_axes_have_units_seeds_are_a_spread_and_samples_points():
    sweep = Sweep(name="s", base=Path("base.yaml"), fixed={},
                  axes=[("plant.coulomb", [0.0, 0.01, 0.02]), ("plant.J", [1e-4, 1e-3, 1e-2])],
                  random_ranges=[("plant.coupling.stiffness", 400.0, 1600.0)], samples=2,
                  random_seed=7, seeds=[0, 1, 2], controllers=("PID", "I-adaptive"),
                  metric="rmsd")
    rows = _sweep_rows(sweep)
    fig = sweep_figure(sweep, rows)
    coulomb, inertia, stiffness = fig.axes                           # no panel for the seed
    assert [ax.get_xlabel() for ax in fig.axes] == [
        "plant.coulomb [N m]", "plant.J [kg m$^{2}$]", "plant.coupling.stiffness [N m/rad]"]
    assert coulomb.get_ylabel() == r"RMSD of $\theta_d - \theta$ [mrad]"
    assert inertia.get_xscale() == "log" and coulomb.get_xscale() == "linear"
    for ax in fig.axes:
        assert _data_lines(ax) == ["PID", "I-adaptive"]
    assert all(line.get_linestyle() != "None" for line in coulomb.get_lines())
    assert all(line.get_linestyle() == "None" for line in stiffness.get_lines())  # points
    assert stiffness.get_xlim() == (400.0, 1600.0)
    # the PID line at coulomb 0.01: the mean over J, stiffness and seeds; its band the
    # min-max over the seeds of the mean over the rest
    pid = coulomb.get_lines()[0]
    assert list(pid.get_xdata()) == [0.0, 0.01, 0.02]
    ok = [r for r in rows if r["controller"] == "PID" and r["plant.coulomb"] == 0.01
          and not r["error"]]
    per_seed = [np.mean([r["rmsd"] for r in ok if r["seed"] == s]) for s in sweep.seeds]
    assert pid.get_ydata()[1] == pytest.approx(1e3 * np.mean(per_seed))
    band = coulomb.collections[0].get_paths()[0].vertices[:, 1]
    assert band.min() == pytest.approx(1e3 * min(min(
        np.mean([r["rmsd"] for r in rows if r["controller"] == "PID" and not r["error"]
                 and r["plant.coulomb"] == c and r["seed"] == s]) for s in sweep.seeds)
        for c in (0.0, 0.01, 0.02)))
    labels = _legend_labels(fig)
    assert labels[:2] == ["PID", "I-adaptive"] and labels[2].startswith("min-max over the 3 seeds")
    assert "1 failed" in fig.get_suptitle()


def test_compare_shares_y_per_quantity_and_keeps_the_difference_apart(table3):
    _, summary, _ = table3
    t = np.arange(0, 1.0, 4e-4)
    bench = {n: {"t": t, "error": (i + 1) * 1e-3 * np.sin(6 * t)}
             for i, n in enumerate(["PID", "I"])}
    ideal = {n: {"t": t, "error": log["error"] + 1e-5 * np.cos(40 * t)}
             for n, log in bench.items()}
    fig = compare_figure(summary, summary, bench, ideal)
    axes = np.array(fig.axes).reshape(2, 2)
    assert [_data_lines(ax) for ax in axes.ravel()] == [
        ["bench", "ideal"], ["bench - ideal"], ["bench", "ideal"], ["bench - ideal"]]
    assert axes[0, 0].get_ylim() == axes[1, 0].get_ylim()           # errors on one scale
    assert axes[0, 1].get_ylim() == axes[1, 1].get_ylim()           # differences on another
    assert axes[0, 1].get_ylim()[1] < 0.1 * axes[0, 0].get_ylim()[1]
    assert [ax.get_ylabel() for ax in axes[0]] == [ERROR_LABEL,
                                                   r"$\Delta(\theta_d - \theta)$ [mrad]"]
    assert [ax.get_title(loc="left") for ax in axes[1]] == ["(c) I: bench and ideal",
                                                            "(d) I: bench $-$ ideal"]
