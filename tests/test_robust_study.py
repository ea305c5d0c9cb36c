"""Uncertainty studies (issue 20): the study file, its design and its table through the sweep
machinery, the report's statistics against closed forms, the inert-key warning, resuming
after SIGKILL, and bad input as one line with exit 2 and nothing written."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from conftest import REPO
from marc.cli.main import main
from marc.config import ScenarioError, from_dict
from marc.studies.distributions import TruncatedNormal, Uniform
from marc.studies.sampling import draw
from marc.studies.statistics import summarize
from marc.studies.study_file import load_study
from marc.studies.study_report import claim_values, report_markdown, study_report
from marc.studies.study_run import run_study
from marc.sweep.inert import inert_reason, sweep_inert_axes
from marc.sweep import load_sweep

EQUAL = REPO / "scenarios" / "table3_bench.yaml"       # motor1_share 0.5, equal sides
UNEQUAL = REPO / "scenarios" / "paper_hardware.yaml"   # 45 % on side 1, gains 1.02 / 0.98


def _study(tmp_path, body: str, base=EQUAL, name="s"):
    (tmp_path / f"{name}.yaml").write_text(f"name: {name}\nbase: {base}\n"
                                           + textwrap.dedent(body))
    return tmp_path / f"{name}.yaml"


SMALL = """\
set: {duration: 0.2}
controllers: [PID, I]
vary:
  plant.J: {uniform: [20e-4, 80e-4]}
  plant.coupling.stiffness: {log_uniform: [400, 1600]}
samples: 4
sampler: sobol
seed: 3
"""


# --------------------------------------------------------------------------------------
# The file and its design
# --------------------------------------------------------------------------------------

def test_the_design_has_the_draws_their_own_seeds_and_the_probes(tmp_path):
    study = load_study(_study(tmp_path, SMALL))
    d = study.design
    draws, probes = d[d["design"] == "draw"], d[d["design"] == "probe"]
    assert len(draws) == 4 and len(probes) == 2 * 2 + 1
    assert draws["seed"].nunique() == 4 and probes["seed"].nunique() == 1
    assert list(d["sample"]) == list(range(len(d)))
    # probes: the median of every key, then each key alone at its 5 % and 95 % quantiles
    J = Uniform(20e-4, 80e-4)
    assert np.allclose(sorted(probes["plant.J"].unique()), J.ppf([0.05, 0.5, 0.95]))
    # the points are the sweep's: one per design row, each with its identity
    points = study.sweep.points()
    assert len(points) == len(d) and len({p.id for p in points}) == len(d)
    assert all(p.scenario is not None for p in points)
    assert points[1].scenario.plant.J == pytest.approx(draws["plant.J"].iloc[1])
    assert points[1].scenario.seed == draws["seed"].iloc[1]


def test_saltelli_design_with_indices(tmp_path):
    study = load_study(_study(tmp_path, SMALL.replace("samples: 4", "samples: 64")
                              + "indices: true\n"))
    assert len(study.design) == 64 * (2 + 2) and set(study.design["design"]) == {"saltelli"}
    assert study.design["seed"].nunique() == 1                  # common random numbers
    assert study.problem["names"] == ["plant.J", "plant.coupling.stiffness"]


@pytest.mark.parametrize("change, message", [
    (("plant.J: {uniform: [20e-4, 80e-4]}", "plant.J: {uniform: [80e-4, 20e-4]}"),
     "vary.plant.J.high: 0.002 is not above low (0.008); expected low < high"),
    (("plant.J: {uniform: [20e-4, 80e-4]}", "plant.J: {normal: [20e-4, -1e-4]}"),
     "vary.plant.J.std: -0.0001 is not positive; expected a standard deviation > 0"),
    (("plant.J:", "plant.Jx:"), "vary.plant.Jx: unknown key (expected one of kind, J, "),
    (("samples: 4", "samples: 6"), "samples: 6 is not a power of two; expected a power of "
     "two for Sobol' points (nearest: 4 or 8)"),
    (("seed: 3", "seed: 3\nindices: true"), "samples: 4 base samples are fewer than SALib "
     "needs for the indices asked; expected at least 64"),
    (("seed: 3", "seed: 3\nexpect: [{metric: I.rmsd / PID.rmsd, max: 1, probability: 1.5}]"),
     "expect[0].probability: 1.5 is not in [0, 1]; expected a probability"),
    (("seed: 3", "seed: 3\nexpect: [{metric: I.rmsd / PID.wall, max: 1}]"),
     "expect[0].metric: 'wall' is not a metric of the table"),
    (("sampler: sobol", "sampler: grid"), "sampler: 'grid' is not a sampler; expected one of "
     "sobol, lhs, random"),
    # a varied name or baseline would drop a compared controller from some samples (before:
    # exit 0, PID's rows missing; the baseline failed every row at run time)
    (("plant.J:", "controllers.PID.name: {choice: [X, Y]}\n  plant.J:"),
     "vary.controllers.PID.name: names what is compared"),
    (("plant.J:", "baseline: {choice: [PID, I]}\n  plant.J:"),
     "vary.baseline: names what is compared"),
    # a continuous distribution on an integer key: Sobol' points put its ends and middle on
    # whole numbers, the other samples not (before: every such row failed at run time)
    (("plant.J:", "plant.substeps: {uniform: [2, 4]}\n  plant.J:"),
     "vary.plant.substeps: 2.1 is not an integer; expected a whole number"),
    (("seed: 3", "seed: 3\nexpect: [{metric: I.settled_rmsd / PID.settled_rmsd, max: 1}]"),
     "expect[0].metric: I.settled_rmsd is measured after the reference's first period (2 s), "
     "and duration 0.2 s leaves nothing after it"),
    (("sampler: sobol", "sampler: lhs\nindices: true"), "sampler: lhs with indices: true, "
     "whose Saltelli design is drawn from Sobol' points; expected sampler: sobol"),
])
def test_bad_study_files_are_one_line_exit_2_and_write_nothing(tmp_path, capsys, change,
                                                               message):
    path = _study(tmp_path, SMALL.replace(*change))
    with pytest.raises(ScenarioError) as info:
        load_study(path)
    assert str(info.value).startswith(message) and "\n" not in str(info.value)
    status = main(["study", str(path), "--out", str(tmp_path / "o"), "--workers", "1"])
    err = capsys.readouterr().err
    assert status == 2 and err.startswith(f"marc: error: {message}") and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------------------
# Statistics against closed forms
# --------------------------------------------------------------------------------------

def test_a_range_is_tried_at_its_ends_before_its_middle_sample():
    """uniform [-1, 1] is refused at its low end whatever the draw's middle sample (the new-
    user trial's -0.69 was named without the range's end, and only for some seeds)."""
    from marc.studies.study_checks import _ends
    tried = _ends(Uniform(-1.0, 1.0), pd.Series([0.5, -0.69, 0.1]))
    assert tried == [("the range's low end", -1.0), ("the range's high end", 1.0),
                     ("its middle sample", -0.69), ("a sample that is not whole", 0.5)]
    whole = _ends(Uniform(10.0, 40.0), pd.Series([25.0, 17.5, 32.5]))   # Sobol's first three
    assert whole[-1] == ("a sample that is not whole", 17.5)


def test_quantiles_of_a_known_distribution():
    # 2^14 scrambled Sobol' points of a truncated normal: its median and 5 % and 95 %
    # quantiles against scipy's closed-form ppf, to the Sobol' design's resolution
    dist = TruncatedNormal(1.0, 0.5, 0.2, 3.0)
    s = summarize(draw({"x": dist}, 2 ** 14, "sobol", 0)["x"])
    exact = stats.truncnorm((0.2 - 1) / 0.5, (3 - 1) / 0.5, loc=1, scale=0.5).ppf(
        [0.5, 0.05, 0.95])
    assert np.allclose([s.median, s.q05, s.q95], exact, atol=2e-3)
    assert (s.n_ok, s.n_failed) == (2 ** 14, 0)


def test_claim_values_count_failed_rows_as_failures():
    rows = pd.DataFrame({"sample": [0, 0, 1, 1, 2, 2], "controller": ["PID", "I"] * 3,
                         "rmsd": [1.0, 0.5, 1.0, 1.5, 1.0, np.nan],
                         "error": ["", "", "", "", "", "boom"]})
    from marc.studies.study_file import Claim
    claim = Claim(metric="I.rmsd / PID.rmsd", max=1.0, probability=0.5)
    values = claim_values(claim, rows)
    assert values.loc[0] == 0.5 and values.loc[1] == 1.5 and math.isnan(values.loc[2])
    from marc.studies.study_report import _claim
    c = _claim(claim, rows)
    assert (c["n_true"], c["n"], c["n_failed"]) == (1, 3, 1)
    assert c["estimate"] == pytest.approx(1 / 3) and c["holds"] is False


# --------------------------------------------------------------------------------------
# A study end to end, and the inert-key warning
# --------------------------------------------------------------------------------------

@pytest.mark.slow
def test_a_study_writes_its_table_and_warns_on_equal_sides(tmp_path, capsys):
    path = _study(tmp_path, SMALL + "expect: [{metric: I.rmsd / PID.rmsd, max: 1.0, "
                                    "probability: 0.5}]\n")
    status = main(["study", str(path), "--out", str(tmp_path / "o"), "--workers", "1"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    table = pd.read_csv(tmp_path / "o" / "study.csv")
    assert pd.read_parquet(tmp_path / "o" / "study.parquet").shape == table.shape
    assert len(table) == (4 + 5) * 2 and set(table["controller"]) == {"PID", "I"}
    # the ratio is the controller's metric over the baseline's in the same sample
    wide = table.pivot(index="sample", columns="controller", values="rmsd")
    ratio = table[table["controller"] == "I"].set_index("sample")["rmsd_ratio"]
    assert np.allclose(ratio, wide["I"] / wide["PID"])
    assert (table[table["controller"] == "PID"]["rmsd_ratio"] == 1).all()
    for stem in ("distribution", "influence"):
        assert (tmp_path / "o" / f"{stem}.png").stat().st_size > 0
        # report.md embeds each figure it wrote, by a link relative to itself
        assert f"![{stem}]({stem}.png)" in (tmp_path / "o" / "report.md").read_text()
    assert "![sobol]" not in (tmp_path / "o" / "report.md").read_text()     # none drawn
    assert "marc: warning: plant.coupling.stiffness moves no metric: the coupling carries no " \
           "torque: the sides are equal" in captured.err
    assert "plant.J moves" not in captured.err
    # --report rebuilds the same report from the table, runs nothing; another design refuses
    report = (tmp_path / "o" / "report.md").read_text()
    (tmp_path / "o" / "report.md").unlink()
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--report"]) == 0
    assert (tmp_path / "o" / "report.md").read_text() == report
    capsys.readouterr()
    path.write_text(path.read_text().replace("seed: 3", "seed: 4"))
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--report"]) == 1
    assert capsys.readouterr().err == (f"marc: error: {tmp_path / 'o' / 'study.csv'}: is not "
                                       "this study's table (other samples, keys or "
                                       "controllers); run the study without --report\n")


def test_the_inert_key_warning_does_not_fire_on_unequal_sides(tmp_path):
    study = load_study(_study(tmp_path, SMALL, base=UNEQUAL))
    report = study_report(study, run_study(study, tmp_path / "o", workers=1, progress=False))
    assert report["inert"] == []
    assert report["ratios"]["rmsd"]["I"]["n_ok"] == 4


def test_a_key_marc_knows_nothing_about_is_still_found_inert(tmp_path):
    # the encoder's dropout length does nothing without a dropout start
    body = SMALL.replace("plant.coupling.stiffness: {log_uniform: [400, 1600]}",
                         "plant.encoder.dropout_samples: {choice: [1, 5, 9]}")
    study = load_study(_study(tmp_path, body))
    report = study_report(study, run_study(study, tmp_path / "o", workers=1, progress=False))
    assert [w["key"] for w in report["inert"]] == ["plant.encoder.dropout_samples"]
    assert report["inert"][0]["reason"].startswith("marc knows no reason")


def test_a_key_of_one_value_does_not_turn_the_inert_check_off(tmp_path):
    """A choice of one value has no pair of probes that differ in it: it is named as fixed,
    and the other keys are still checked (the stiffness on equal sides is inert)."""
    body = SMALL.replace("samples: 4", "  plant.encoder.noise: {choice: [0.0]}\nsamples: 4")
    study = load_study(_study(tmp_path, body))
    report = study_report(study, run_study(study, tmp_path / "o", workers=1, progress=False))
    reasons = {w["key"]: w["reason"] for w in report["inert"]}
    assert set(reasons) == {"plant.encoder.noise", "plant.coupling.stiffness"}
    assert "one value" in reasons["plant.encoder.noise"]
    assert "sides are equal" in reasons["plant.coupling.stiffness"]


def test_the_report_names_failed_rows_and_a_settled_window_a_run_is_too_short_for(tmp_path):
    """A controller that raises: the report says which error and where study.csv has it. A
    settled metric of runs shorter than the first period: the report says why it has none."""
    (tmp_path / "boom.py").write_text(textwrap.dedent("""\
        class Boom:
            def reset(self, context):
                pass

            def update(self, obs):
                if obs.t > 0.1:
                    raise RuntimeError("boom | at t > 0.1 s")
                return 0.0
        """))
    (tmp_path / "base.yaml").write_text(                  # table3_bench's plant, no expect
        EQUAL.read_text().split("controllers:")[0]
        + "controllers:\n  - {name: PID, kind: pid}\n"
          "  - {name: Mine, kind: python, entry: \"boom.py:Boom\"}\n")
    body = SMALL.replace("controllers: [PID, I]", "controllers: [PID, Mine]\n"
                         "metrics: [rmsd, settled_rmsd]\ninert_check: false")
    study = load_study(_study(tmp_path, body, base=tmp_path / "base.yaml"))
    text = report_markdown(study_report(study, run_study(study, tmp_path / "o", workers=1,
                                                         progress=False)))
    assert "| Mine | no value (4 rows failed) |" in text, text
    assert "## Failed rows" in text and "| Mine | 4 | " in text
    assert "boom \\| at t > 0.1 s" in text                 # a | of the message escaped
    assert "settled_rmsd is measured after the reference's first period" in text
    assert "| PID | no value (not measured in the 4 rows that ran) |" in text


def test_no_key_is_called_inert_when_no_metric_has_a_value(tmp_path):
    """Runs shorter than the first period measure no settled RMSD: nothing can be said of
    the keys (before: every key 'moves no metric', 'check that it reaches the simulation')."""
    body = SMALL.replace("controllers: [PID, I]", "controllers: [PID, I]\n"
                         "metrics: [settled_rmsd]")
    study = load_study(_study(tmp_path, body))
    report = study_report(study, run_study(study, tmp_path / "o", workers=1, progress=False))
    assert report["inert"] == []
    text = report_markdown(report)
    assert "settled_rmsd is measured after the reference's first period" in text
    assert "(10 of them at the probe points of the inert-key check)" in text


def test_inert_reason_of_the_coupling():
    equal = from_dict({"name": "x", "controllers": [{"name": "PID", "kind": "pid"}]})
    assert "sides are equal" in inert_reason(equal, "plant.coupling.stiffness")
    assert inert_reason(equal, "plant.J") == ""
    unequal = from_dict({"name": "x", "plant": {"motor1_share": 0.45},
                         "controllers": [{"name": "PID", "kind": "pid"}]})
    assert inert_reason(unequal, "plant.coupling.damping") == ""
    gains = from_dict({"name": "x", "plant": {"side1": {"torque_gain": 1.02}},
                       "controllers": [{"name": "PID", "kind": "pid"}]})
    assert inert_reason(gains, "plant.coupling.stiffness") == ""


def test_inert_reason_of_the_cogging_holds_on_the_bench():
    """The reason is checked against the physics: at zero amplitude two period counts give
    the same error to the last bit; with an amplitude they do not (so the check can fail)."""
    import marc
    from marc.config import load

    def rmsd(amplitude, periods):
        sc = load(UNEQUAL, [f"plant.actuator.cogging.amplitude={amplitude}",
                            f"plant.actuator.cogging.periods_per_rev={periods}", "duration=0.3",
                            "expect=[]", "controllers=[{name: PID, kind: pid}]"])
        return sc, marc.run(sc).controllers["PID"].rmsd

    none, a = rmsd(0.0, 24)
    assert "amplitude is 0" in inert_reason(none, "plant.actuator.cogging.periods_per_rev")
    assert rmsd(0.0, 36)[1] == a
    some, b = rmsd(0.02, 24)
    assert inert_reason(some, "plant.actuator.cogging.periods_per_rev") == ""
    assert rmsd(0.02, 36)[1] != b


def test_every_shipped_study_loads_with_its_design():
    """Each file under studies/ is valid, and every point of its design resolves to a
    scenario (a user's controller found, the base's set applied)."""
    paths = sorted((REPO / "studies").glob("*.yaml"))
    assert len(paths) >= 6
    for path in paths:
        study = load_study(path)
        assert all(p.scenario is not None for p in study.sweep.points()), path.name


def test_the_shipped_degradation_sweep_has_no_inert_axis():
    assert sweep_inert_axes(load_sweep(REPO / "sweeps" / "degradation.yaml")) == {}


def test_no_shipped_sweep_axis_or_scenario_claim_is_inert():
    """Every shipped sweep's axes move the physics, and no shipped scenario claims anything
    of a coupling that carries no torque (its twist with equal sides)."""
    from marc.config import load
    from marc.sweep.inert import equal_sides
    for path in sorted((REPO / "sweeps").glob("*.yaml")):
        assert sweep_inert_axes(load_sweep(path)) == {}, path.name
    paths = sorted((REPO / "scenarios").glob("*.yaml")) + sorted((REPO / "examples").glob("*.yaml"))
    checked = 0
    for path in paths:
        sc = load(path)
        runs = [v.scenario for v in sc.variants] or [sc]
        if any(equal_sides(r) for r in runs):
            checked += 1
            assert not [e.metric for e in sc.expect if "twist" in e.metric], path.name
    assert checked >= 3                                   # table3_bench, pid_bench, ...


# --------------------------------------------------------------------------------------
# Resuming after SIGKILL
# --------------------------------------------------------------------------------------

@pytest.mark.slow
def test_a_study_resumed_after_sigkill_equals_one_run_whole(tmp_path):
    body = SMALL.replace("samples: 4", "samples: 16").replace("duration: 0.2", "duration: 0.6")
    path = _study(tmp_path, body)
    whole = tmp_path / "whole"
    assert main(["study", str(path), "--out", str(whole), "--workers", "1"]) in (0, 1)
    cut = tmp_path / "cut"
    with open(tmp_path / "out", "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "marc", "study", str(path), "--out",
                                 str(cut), "--workers", "1"], cwd=REPO,
                                start_new_session=True, stdout=out, stderr=out)
    journal = cut / "points.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists() and len(journal.read_bytes().splitlines()) >= 5:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(journal.read_bytes().splitlines())
    assert 5 <= done < 16 + 5, "the study was not cut mid-way"
    assert not (cut / "study.csv").exists()
    assert main(["study", str(path), "--out", str(cut), "--workers", "1"]) in (0, 1)
    a = pd.read_csv(whole / "study.csv").drop(columns=["wall_s"])
    b = pd.read_csv(cut / "study.csv").drop(columns=["wall_s"])
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.slow
def test_marc_sweep_warns_of_an_inert_axis_known_and_found(tmp_path, capsys):
    (tmp_path / "sw.yaml").write_text(textwrap.dedent(f"""\
        name: sw
        base: {EQUAL}
        set: {{duration: 0.2}}
        controllers: [PID]
        axes:
          plant.coulomb: [0.0, 0.01]
          plant.encoder.dropout_samples: [1, 3]
        random: {{samples: 2, seed: 7, ranges: {{plant.coupling.stiffness: [400, 1600]}}}}
        """))
    assert main(["sweep", str(tmp_path / "sw.yaml"), "--out", str(tmp_path / "o"),
                 "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert "marc: warning: plant.coupling.stiffness moves no metric: the coupling carries " \
           "no torque" in err
    assert "marc: warning: plant.encoder.dropout_samples moves no metric (relative" in err
    assert "plant.coulomb moves" not in err


# --------------------------------------------------------------------------------------
# A real Dask cluster: scheduler and worker as separate processes
# --------------------------------------------------------------------------------------

@pytest.mark.slow
def test_a_64_plant_study_on_a_dask_cluster_equals_local_workers(tmp_path):
    import json
    body = """\
        set: {duration: 0.1, plant.kind: ideal}
        controllers: [PID, I]
        vary:
          plant.J: {uniform: [20e-4, 80e-4]}
          plant.coulomb: {uniform: [0.0, 0.05]}
        samples: 64
        inert_check: false
        """
    study = load_study(_study(tmp_path, body))
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    info = tmp_path / "scheduler.json"
    logs = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([dask, "scheduler", "--scheduler-file", str(info), "--host",
                               "127.0.0.1", "--port", "0", "--no-dashboard"],
                              start_new_session=True, stdout=logs, stderr=logs)]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        procs.append(subprocess.Popen([dask, "worker", "--scheduler-file", str(info),
                                       "--host", "127.0.0.1", "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard"],
                                      start_new_session=True, stdout=logs, stderr=logs))
        on_dask = run_study(study, tmp_path / "dask", dask=address, workers=1, progress=False)
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        logs.close()
    local = run_study(study, tmp_path / "local", workers=2, progress=False)
    assert len(local) == 64 * 2 and (local["error"] == "").all()
    pd.testing.assert_frame_equal(on_dask.drop(columns=["wall_s"]),
                                  local.drop(columns=["wall_s"]))


@pytest.mark.slow
def test_morris_screening_ranks_the_keys_and_finds_the_inert_one(tmp_path):
    body = SMALL.replace("plant.coupling.stiffness: {log_uniform: [400, 1600]}",
                         "plant.encoder.dropout_samples: {choice: [1, 5]}").replace(
        "sampler: sobol", "sampler: morris")
    study = load_study(_study(tmp_path, body, base=UNEQUAL))
    assert study.kind == "morris" and len(study.design) == 4 * (2 + 1)
    report = study_report(study, run_study(study, tmp_path / "o", workers=1, progress=False))
    table = {t["parameter"]: t for t in report["screening"]["rmsd"]["I"]["table"]}
    assert table["plant.J"]["mu_star"] > 0
    assert table["plant.encoder.dropout_samples"]["mu_star"] == 0
    assert report["influential"]["rmsd"]["I"] == "plant.J"
    assert [w["key"] for w in report["inert"]] == ["plant.encoder.dropout_samples"]
    # a grid's quantiles are not a probability's, and the report says so
    assert "not a random sample" in report_markdown(report)


@pytest.mark.slow
def test_a_choice_of_strings_is_sampled_reported_and_conditioned_on(tmp_path, capsys):
    body = SMALL.replace("plant.coupling.stiffness: {log_uniform: [400, 1600]}",
                         "plant.kind: {choice: [bench, ideal]}") + \
        "accept: [{metric: PID.rmsd, min: 0.0}]\n"
    path = _study(tmp_path, body)
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    table = pd.read_csv(tmp_path / "o" / "study.csv")
    assert set(table["plant.kind"]) == {"bench", "ideal"}
    report = (tmp_path / "o" / "report.md").read_text()
    assert "| `plant.kind` | {" in report and "4 of 4 samples (100.0%)" in report
