"""Issue 24, round 5: the failures an attacker's trial after round 4 found in ``marc study``.
Each attack ends in one line ``marc: error: ...`` naming the file or field, the value and what
was expected (exit 2 for a wrong study file or option, 1 for a damaged file marc wrote), with
no traceback, no warning and no earlier result lost."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import REPO, marc_main, one_error_line, tiny_study

PID_IDEAL = REPO / "scenarios" / "pid_ideal.yaml"


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory) -> Path:
    """A finished study folder (study file s.yaml beside it)."""
    base = tmp_path_factory.mktemp("study")
    r = marc_main("study", tiny_study(base), "--out", base / "o", "--workers", "1")
    assert r.returncode == 0, r.stderr
    return base / "o"


def _copy(study_dir: Path, tmp_path: Path) -> Path:
    out = tmp_path / "o"
    out.mkdir()
    for f in study_dir.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    return out


def _column(text: str, name: str) -> int:
    return text.splitlines()[0].split(",").index(name)


def _set_value(text: str, line: int, name: str, value: str) -> str:
    """``text`` with the value of column ``name`` on (1-based) ``line`` replaced."""
    lines = text.splitlines(True)
    fields = lines[line - 1].rstrip("\n").split(",")
    fields[_column(text, name)] = value
    lines[line - 1] = ",".join(fields) + "\n"
    return "".join(lines)


# -- A. a study.csv cut off ------------------------------------------------------------------

def _cut_mid_value(text: str) -> str:
    i = text.rindex("PID,") + 8                       # the last row ends ...,PID,0.00
    return text[:i]


def _cut_a_row_short(text: str) -> str:
    lines = text.splitlines(True)
    lines[2] = ",".join(lines[2].split(",")[:9]) + "\n"   # fewer fields, newline kept
    return "".join(lines)


@pytest.mark.parametrize("cut, words", [
    (_cut_mid_value, ["line 5 is cut off", "does not end with a newline"]),
    (lambda t: t[:-40], ["line 5 is cut off", "does not end with a newline"]),
    (_cut_a_row_short, ["line 3 is cut off", "9 values", "expected 18"]),
])
def test_a_cut_study_table_is_refused_naming_the_line(study_dir, tmp_path, cut, words):
    """Before: the cut row's rmsd (0.00) was read as a value, exit 0, report.md rewritten
    with a wrong spread."""
    out = _copy(study_dir, tmp_path)
    (out / "study.csv").write_text(cut((out / "study.csv").read_text()))
    report = (out / "report.md").read_bytes()
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    one_error_line(r, 1, str(out / "study.csv"), *words)
    assert (out / "report.md").read_bytes() == report


# -- B. a study.csv with a value or a column that is no metric --------------------------------

@pytest.mark.parametrize("tamper, words", [
    (lambda t: _set_value(t, 3, "rmsd", "inf"),
     ["line 3, column rmsd: inf", "expected a finite number"]),
    (lambda t: _set_value(t, 3, "rmsd", "abc"),
     ["line 3, column rmsd: 'abc'", "expected a number"]),
    (lambda t: _set_value(t, 4, "rmsd", ""),
     ["line 4, column rmsd: no value", "error is empty"]),
    (lambda t: _set_value(t, 2, "rmsd_ratio", "-inf"),
     ["line 2, column rmsd_ratio: -inf", "expected a finite number"]),
    (lambda t: "\n".join(",".join(f for i, f in enumerate(line.split(","))
                                  if i != _column(t, "rmsd"))
                         for line in t.splitlines()) + "\n",
     ["no column rmsd"]),
])
def test_a_study_table_with_a_value_that_is_no_metric_isone_error_line(study_dir, tmp_path, tamper,
                                                                  words):
    """Before: tracebacks (ValueError in statistics, could not convert string to float,
    KeyError 'rmsd')."""
    out = _copy(study_dir, tmp_path)
    (out / "study.csv").write_text(tamper((out / "study.csv").read_text()))
    report = (out / "report.md").read_bytes()
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    one_error_line(r, 1, str(out / "study.csv"), *words)
    assert (out / "report.md").read_bytes() == report


def test_an_untouched_study_table_still_reports(study_dir, tmp_path):
    out = _copy(study_dir, tmp_path)
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert (out / "report.md").read_bytes() == (study_dir / "report.md").read_bytes()


# -- C. a journal record whose rows are not its point's ----------------------------------------

def _tamper_record(text: str, how: str) -> str:
    import json
    lines = text.splitlines(True)
    entry = json.loads(lines[1])
    row = entry["rows"][0]
    if how == "twice":
        entry["rows"].append(dict(row))
    elif how == "sample":
        row["sample"] = 99
    elif how == "value":
        row["plant.J"] = 5.0
    elif how == "controller":
        row["controller"] = "I"
    elif how == "design":
        row["design"] = "probe"
    lines[1] = json.dumps(entry) + "\n"
    return "".join(lines)


def _without_times(text: str) -> list[list[str]]:
    at = _column(text, "wall_s")
    return [[f for i, f in enumerate(line.split(",")) if i != at] for line in text.splitlines()]


@pytest.mark.parametrize("how", ["twice", "sample", "value", "controller", "design"])
def test_a_journal_record_that_is_not_its_point_runs_again(study_dir, tmp_path, how):
    """Before: a row twice was a pandas InvalidIndexError traceback; a sample number, value or
    controller not the point's was written into study.csv as is (exit 0)."""
    out = _copy(study_dir, tmp_path)
    journal = out / "points.jsonl"
    journal.write_text(_tamper_record(journal.read_text(), how))
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    notes = [line for line in r.stderr.splitlines() if "do not match their point" in line]
    assert len(notes) == 1 and str(journal) in notes[0], r.stderr
    assert "3 of 4 points already done" in r.stderr, r.stderr
    assert (_without_times((out / "study.csv").read_text())
            == _without_times((study_dir / "study.csv").read_text()))


# -- E. choice weights whose sum overflows ------------------------------------------------------

@pytest.mark.parametrize("weights", [[1e308, 1e308], [1e-320, 1e-320], [1.7e308, 1.7e308]])
def test_huge_or_tiny_equal_weights_draw_both_values_without_a_warning(weights):
    """Before: [1e308, 1e308] overflowed in numpy's cumsum (RuntimeWarning on stderr) and
    every sample took the last value."""
    import warnings

    import numpy as np

    from marc.studies.distributions import Choice
    c = Choice(values=(0.002, 0.003), weights=weights)
    u = (np.arange(1000) + 0.5) / 1000
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        x = c.ppf(u)
    assert (x == 0.002).sum() == 500 and (x == 0.003).sum() == 500


def test_huge_weights_in_a_study_run_without_a_warning(tmp_path):
    r = marc_main("study", tiny_study(tmp_path, vary="plant.J: {dist: choice, values: [0.002, "
                                              "0.003], weights: [1e308, 1e308]}"),
                  "--out", tmp_path / "o", "--workers", "1")
    assert r.returncode == 0 and "Warning" not in r.stderr, r.stderr
    text = (tmp_path / "o" / "study.csv").read_text()
    js = {line.split(",")[_column(text, "plant.J")] for line in text.splitlines()[1:]}
    assert js == {"0.002", "0.003"}


# -- F. morris levels that size memory ---------------------------------------------------------

@pytest.mark.parametrize("levels", [1_000_000_000_000, 1_000_000_000, 102])
def test_morris_levels_beyond_a_grid_are_refused_at_load(tmp_path, levels):
    """Before: levels 1e12 was a 3.64 TiB MemoryError traceback, 1e9 ran 14 s in 4 GB."""
    r = marc_main("study", tiny_study(tmp_path, f"sampler: morris\nlevels: {levels}\n"),
                  "--out", tmp_path / "o")
    one_error_line(r, 2, f"levels: {levels}", "at most 100")
    assert not (tmp_path / "o").exists()


# -- G. a claim on a metric its controller never produces ---------------------------------------

FRICTION = REPO / "scenarios" / "friction_compensation.yaml"


@pytest.mark.parametrize("field, claim, words", [
    ("expect", "{metric: PID.J_estimate, max: 1, probability: 0.9}",
     ["expect[0].metric: PID.J_estimate", "no estimator"]),
    ("accept", "{metric: PID.D_estimate, max: 1}",
     ["accept[0].metric: PID.D_estimate", "no estimator"]),
    ("expect", "{metric: I-adaptive.Fc_estimate / PID.rmsd, max: 1}",
     ["expect[0].metric: I-adaptive.Fc_estimate", "friction: true"]),
])
def test_a_claim_on_an_estimate_its_controller_lacks_is_refused_at_load(tmp_path, field, claim,
                                                                          words):
    """Before: the study ran, exit 1, the claim 0 % with the summary saying 0 failed and the
    cause never named."""
    path = tmp_path / "s.yaml"
    path.write_text(f"name: s\nbase: {FRICTION}\nset: {{duration: 0.2}}\n"
                    f"controllers: [PID, I-adaptive]\nvary:\n  plant.J: {{uniform: [0.002, "
                    f"0.003]}}\nsamples: 4\ninert_check: false\n{field}: [{claim}]\n")
    r = marc_main("study", path, "--out", tmp_path / "o")
    one_error_line(r, 2, *words)
    assert not (tmp_path / "o").exists()


def test_a_claim_on_an_adaptive_controllers_estimate_still_loads(tmp_path):
    from marc.studies.study_file import load_study
    path = tmp_path / "s.yaml"
    path.write_text(f"name: s\nbase: {FRICTION}\nset: {{duration: 0.2}}\n"
                    f"controllers: [PID, I-adaptive-fc]\nvary:\n  plant.J: {{uniform: [0.002, "
                    f"0.003]}}\nsamples: 4\ninert_check: false\nexpect: [{{metric: "
                    f"I-adaptive-fc.Fc_estimate, max: 1}}]\n")
    assert load_study(path).claims[0].metric == "I-adaptive-fc.Fc_estimate"


# -- D. range ends that marc run refuses when it builds the plant ----------------------------

@pytest.mark.parametrize("vary, words", [
    ("plant.J: {log_uniform: [1e-300, 1e-290]}",
     ["vary.plant.J: plant.D:", "D/J * dt", "raise plant.substeps"]),   # its middle too
    ("plant.J: {log_uniform: [1e-300, 1e300]}",
     ["vary.plant.J: plant.D:", "D/J * dt", "at the range's low end, 1e-300"]),
])
def test_range_ends_marc_run_refuses_at_plant_build_are_refused_at_load(tmp_path, vary, words):
    """Before: exit 1, nothing on stderr, every (or half of the) rows failed with the plant's
    D/J * dt refusal that ``marc run --set plant.J=1e-300`` gives with exit 2."""
    r = marc_main("study", tiny_study(tmp_path, vary=vary), "--out", tmp_path / "o")
    one_error_line(r, 2, *words)
    assert not (tmp_path / "o").exists()


def test_a_bad_csv_among_a_studys_choices_is_refused_at_load(tmp_path):
    """Before: a choice of a CSV whose value is nan ran every point, exit 1, nothing on
    stderr (the study caught a missing file, not a bad one)."""
    (tmp_path / "good.csv").write_text("t,theta\n0,0\n0.1,0.1\n0.2,0.2\n0.3,0.3\n")
    (tmp_path / "bad.csv").write_text("t,theta\n0,0\n0.1,nan\n0.2,0.2\n0.3,0.3\n")
    (tmp_path / "base.yaml").write_text(
        PID_IDEAL.read_text().replace(
            "trajectory: {profile: quintic, start_deg: 0, amplitude_deg: 90, move_time: 1.0, "
            "dwell: 0.0}", "trajectory: {profile: csv, file: good.csv}"))
    path = tmp_path / "s.yaml"
    path.write_text(f"name: s\nbase: {tmp_path / 'base.yaml'}\nset: {{duration: 0.2}}\n"
                    f"controllers: [PID]\nvary:\n  trajectory.file: {{choice: [good.csv, "
                    f"bad.csv]}}\nsamples: 4\ninert_check: false\n")
    r = marc_main("study", path, "--out", tmp_path / "o")
    one_error_line(r, 2, "vary.trajectory.file", "bad.csv: line 3, column theta: nan is not finite")
    assert not (tmp_path / "o").exists()


# -- A (more). a study.csv value edited: not the journal's ------------------------------------

@pytest.mark.parametrize("name, value", [("rmsd", "0.001"), ("reversal_peak", "0.5"),
                                         ("wall_s", "1.5")])
def test_a_study_table_value_that_is_not_the_journals_is_refused(study_dir, tmp_path, name,
                                                                 value):
    """Before: a value edited in study.csv (the file still whole) was reported as is."""
    out = _copy(study_dir, tmp_path)
    (out / "study.csv").write_text(_set_value((out / "study.csv").read_text(), 3, name, value))
    report = (out / "report.md").read_bytes()
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    one_error_line(r, 1, f"{out / 'study.csv'}: line 3, column {name}", str(out / "points.jsonl"))
    assert (out / "report.md").read_bytes() == report


def test_a_study_table_without_its_journal_still_reports(study_dir, tmp_path):
    out = _copy(study_dir, tmp_path)
    (out / "points.jsonl").unlink()
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_a_study_table_with_a_word_in_a_column_not_reported_isone_error_line(study_dir, tmp_path):
    out = _copy(study_dir, tmp_path)
    (out / "study.csv").write_text(_set_value((out / "study.csv").read_text(), 2, "J_estimate",
                                              "abc"))
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    one_error_line(r, 1, "line 2, column J_estimate: 'abc' is not a number")


def test_a_claim_on_a_metric_not_measured_names_the_cause(tmp_path):
    """``reversal_peak`` of PID on pid_ideal is never measured (no reversal): before, exit 1
    with the claim at 0 % and "0 failed", the cause never named."""
    import json
    out = tmp_path / "o"
    r = marc_main("study", tiny_study(tmp_path, "expect: [{metric: PID.reversal_peak, max: 1, "
                                            "probability: 0.5}]\n"), "--out", out,
                  "--workers", "1")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    warned = [line for line in r.stderr.splitlines() if line.startswith("marc: warning:")]
    assert warned == ["marc: warning: claim PID.reversal_peak: 4 of 4 samples ran without a "
                      "value of it (the runs measured none: a settled metric needs a run past "
                      "the reference's first period, a reversal peak a direction change, an "
                      "estimate an adaptive controller); they count as the claim not holding"
                      ], r.stderr
    assert "4 without a value: the metric not measured there" in (out / "report.md").read_text()
    claim = json.loads((out / "report.json").read_text())["claims"][0]
    assert (claim["n_no_value"], claim["n_true"]) == (4, 0)


@pytest.mark.parametrize("levels", ["0", "true", "2.5"])
def test_morris_levels_that_are_no_count_name_the_levels(tmp_path, levels):
    """Before: "expected the number of samples" (levels are not samples)."""
    r = marc_main("study", tiny_study(tmp_path, f"sampler: morris\nlevels: {levels}\n"),
                  "--out", tmp_path / "o")
    line = one_error_line(r, 2, "levels: ", "expected an even number of grid levels of morris")
    assert "samples" not in line


def test_a_sweep_journal_record_with_its_row_twice_runs_again(tmp_path):
    """The check is the sweep's: before, a sweep's results.csv held that row twice (exit 0)."""
    import csv
    import json

    from marc.sweep import load_sweep, run_sweep
    (tmp_path / "sweep.yaml").write_text(f"name: w\nbase: {PID_IDEAL}\nset: {{duration: 0.2}}\n"
                                         f"axes:\n  plant.J: [0.002, 0.003]\n")
    sweep = load_sweep(tmp_path / "sweep.yaml")
    out = tmp_path / "o"
    run_sweep(sweep, out, workers=1, progress=False)
    journal = out / "points.jsonl"
    lines = journal.read_text().splitlines(True)
    entry = json.loads(lines[0])
    entry["rows"].append(entry["rows"][0])
    journal.write_text(json.dumps(entry) + "\n" + "".join(lines[1:]))
    notes: list[str] = []
    rows = run_sweep(sweep, out, workers=1, progress=False, note=notes.append)
    assert len(rows) == 2
    assert sum("do not match their point" in n for n in notes) == 1, notes
    with open(out / "results.csv") as f:
        assert len(list(csv.DictReader(f))) == 2


# -- weak points of the same trial -----------------------------------------------------------

def test_a_huge_sample_count_is_refused_by_the_cap_not_by_nearer_powers(tmp_path):
    """Before: "not a power of two (nearest: 549755813888 or 1099511627776)", both over the
    cap."""
    path = tiny_study(tmp_path)
    path.write_text(path.read_text().replace("samples: 4", "samples: 1000000000000"))
    r = marc_main("study", path, "--out", tmp_path / "o")
    line = one_error_line(r, 2, "samples: 1000000000000", "more than the 100000")
    assert "nearest" not in line


@pytest.mark.parametrize("what", ["study", "sweep"])
def test_a_base_that_is_a_study_or_sweep_file_says_so(tmp_path, what):
    """Before: "base: unknown key (expected one of name, ...)", naming no file."""
    if what == "study":
        other = tiny_study(tmp_path, name="inner")
    else:
        other = tmp_path / "inner.yaml"
        other.write_text(f"name: w\nbase: {PID_IDEAL}\naxes:\n  plant.J: [0.002, 0.003]\n")
    path = tmp_path / "s.yaml"
    path.write_text(tiny_study(tmp_path, name="t").read_text().replace(str(PID_IDEAL), str(other)))
    r = marc_main("study", path, "--out", tmp_path / "o")
    one_error_line(r, 2, f"base: {other}", f"is a {what} file, not a scenario")


@pytest.mark.parametrize("check, warned", [("false", False), ("true", True)])
def test_inert_check_false_silences_morris_inert_warning(tmp_path, check, warned):
    """Before: ``inert_check: false`` did not silence morris's "moves no metric" warning
    (cogging's periods on pid_ideal, whose cogging amplitude is 0, move nothing)."""
    path = tiny_study(tmp_path, "sampler: morris\n", vary="plant.actuator.cogging.periods_per_rev: "
                                                     "{choice: [23, 24]}")
    path.write_text(path.read_text().replace("inert_check: false", f"inert_check: {check}"))
    r = marc_main("study", path, "--out", tmp_path / "o", "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert ("moves no metric" in r.stderr) is warned, r.stderr


def test_a_condition_no_sample_meets_says_there_are_no_samples(tmp_path):
    """Before: "PID | no value (0 rows without one) | 1": a ratio of 1 over no samples."""
    out = tmp_path / "o"
    r = marc_main("study", tiny_study(tmp_path, "accept: [{metric: PID.reversal_peak, max: 1}]\n"),
                  "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    text = (out / "report.md").read_text()
    assert "0 of 4 samples" in text
    assert "| PID | no value (no samples) | - |" in text, text
    assert "0 rows without one" not in text


def test_a_study_table_row_with_an_error_and_values_is_refused(study_dir, tmp_path):
    """Before (without the journal to compare with): counted as failed in the header while
    its values stayed in the spread."""
    out = _copy(study_dir, tmp_path)
    (out / "points.jsonl").unlink()
    (out / "study.csv").write_text(_set_value((out / "study.csv").read_text(), 3, "error",
                                              "boom"))
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    one_error_line(r, 1, "line 3, column rmsd:", "in a row whose error is 'boom'",
              "expected no value")


@pytest.mark.parametrize("fixed, words", [
    ("{duration: null}", ["set.duration: None is not a number in s"]),
    ("{plant: {encoder: {noise: {deep: 1}}}}", ["set.plant.encoder.noise: "]),
    ("{plant.encoder.noise: -1}", ["set.plant.encoder.noise: "]),
])
def test_a_refused_set_value_is_named_under_set(tmp_path, fixed, words):
    """Before: the path lacked its ``set.`` prefix (vary's errors have ``vary.``)."""
    path = tiny_study(tmp_path)
    path.write_text(path.read_text().replace("set: {duration: 0.2}", f"set: {fixed}"))
    r = marc_main("study", path, "--out", tmp_path / "o")
    one_error_line(r, 2, *words)


def test_a_report_that_is_a_folder_is_named_not_its_temporary(study_dir, tmp_path):
    """Before: ``DIR/.report.md.XXXX.tmp: Is a directory`` (the hidden temporary named)."""
    out = _copy(study_dir, tmp_path)
    (out / "report.md").unlink()
    (out / "report.md").mkdir()
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--report")
    line = one_error_line(r, 1, str(out / "report.md"), "is a directory")
    assert ".tmp" not in line
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_a_study_into_a_folder_whose_report_is_a_folder_runs_nothing(study_dir, tmp_path):
    """Before: every point ran, then report.md failed, study.csv and report.json rewritten."""
    out = _copy(study_dir, tmp_path)
    (out / "report.md").unlink()
    (out / "report.md").mkdir()
    (out / "points.jsonl").unlink()                   # every point would run again
    before = (out / "study.csv").read_bytes()
    r = marc_main("study", study_dir.parent / "s.yaml", "--out", out, "--workers", "1")
    one_error_line(r, 1, str(out / "report.md"), "is a directory")
    assert not (out / "points.jsonl").exists() and (out / "study.csv").read_bytes() == before


def test_a_study_without_substeps_reports_again(tmp_path):
    """intersample_max_abs_error is empty in rows that ran when substeps are not recorded:
    the checks of --report must not take that for a damaged table."""
    path = tiny_study(tmp_path)
    path.write_text(path.read_text().replace("set: {duration: 0.2}",
                                             "set: {duration: 0.2, analysis.record_substeps: "
                                             "false}"))
    out = tmp_path / "o"
    r = marc_main("study", path, "--out", out, "--workers", "1")
    assert r.returncode == 0, r.stderr
    text = (out / "study.csv").read_text()
    assert text.splitlines()[1].split(",")[_column(text, "intersample_max_abs_error")] == ""
    r = marc_main("study", path, "--out", out, "--report")
    assert r.returncode == 0 and r.stderr == "", r.stderr


@pytest.mark.parametrize("command", ["study", "sweep"])
def test_a_dask_address_with_a_bad_ipv6_literal_isone_error_line(tmp_path, command):
    """Before: ``ValueError: ':::1' does not appear to be an IPv4 or IPv6 address``."""
    r = marc_main(command, tiny_study(tmp_path), "--dask", "tcp://[:::1]:8786",
                  "--out", tmp_path / "o")
    one_error_line(r, 2, "--dask: 'tcp://[:::1]:8786' is not an address")


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786/path", "tcp://user:pw@127.0.0.1:8786",
                                     "inproc://x", "tcp://" + "a" * 300 + ":8786",
                                     "tcp://127.0.0.1:8786?x=1"])
def test_a_dask_address_with_more_than_a_host_and_port_is_exit_2_at_once(tmp_path, address):
    """Before: exit 1 after a Dask attempt (int() of '8786/path', 'ipv6 needs brackets', not
    enough values to unpack, the idna codec's 'label too long')."""
    r = marc_main("study", tiny_study(tmp_path), "--dask", address, "--out", tmp_path / "o")
    one_error_line(r, 2, f"--dask: {address!r} is not an address")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tcp://[::1]:8786",
                                     "tls://host.example:8786/"])
def test_a_dask_address_of_host_and_port_passes_the_check(address):
    from marc.cli.common import check_dask_address
    check_dask_address(address)


def test_a_study_whose_every_point_fails_the_same_way_says_why_once(tmp_path):
    """What the load cannot know (a user's controller that cannot be constructed): before,
    exit 1 with nothing on stderr, the reason only in the table."""
    (tmp_path / "bad.py").write_text("class Bad:\n    def __init__(self):\n"
                                     "        raise RuntimeError('no licence')\n"
                                     "    def reset(self, context):\n        pass\n"
                                     "    def update(self, obs):\n        return 0.0\n")
    (tmp_path / "base.yaml").write_text(
        PID_IDEAL.read_text().split("controllers:")[0]
        + 'controllers:\n  - {name: Bad, kind: python, entry: "bad.py:Bad"}\n')
    path = tmp_path / "s.yaml"
    path.write_text("name: s\nbase: base.yaml\nset: {duration: 0.2}\ncontrollers: [Bad]\n"
                    "vary:\n  plant.J: {uniform: [0.002, 0.003]}\nsamples: 4\n"
                    "inert_check: false\n")
    r = marc_main("study", path, "--out", tmp_path / "o", "--workers", "1")
    line = one_error_line(r, 1, "every one of the 4 rows failed the same way", "no licence")
    assert "Traceback" not in line


@pytest.mark.parametrize("where", ["set", "base"])
def test_a_bad_csv_in_a_studys_set_or_base_is_named_as_marc_run_names_it(tmp_path, where):
    """Before this round: exit 1, nothing on stderr; then named under the first varied key
    (``vary.plant.J: trajectory: ...``), which the CSV has nothing to do with."""
    (tmp_path / "good.csv").write_text("t,theta\n0,0\n0.1,0.1\n0.2,0.2\n0.3,0.3\n")
    (tmp_path / "bad.csv").write_text("t,theta\n0,0\n0.1,nan\n0.2,0.2\n0.3,0.3\n")
    (tmp_path / "base.yaml").write_text(
        PID_IDEAL.read_text().replace(
            "trajectory: {profile: quintic, start_deg: 0, amplitude_deg: 90, move_time: 1.0, "
            "dwell: 0.0}", "trajectory: {profile: csv, file: "
            + ("good.csv" if where == "set" else "bad.csv") + "}"))
    fixed = "{duration: 0.2, trajectory.file: bad.csv}" if where == "set" else "{duration: 0.2}"
    path = tmp_path / "s.yaml"
    path.write_text(f"name: s\nbase: {tmp_path / 'base.yaml'}\nset: {fixed}\n"
                    f"controllers: [PID]\nvary:\n  plant.J: {{uniform: [0.002, 0.003]}}\n"
                    f"samples: 4\ninert_check: false\n")
    r = marc_main("study", path, "--out", tmp_path / "o")
    line = one_error_line(r, 2, "trajectory: ", "bad.csv: line 3, column theta: nan is not finite")
    assert "vary." not in line
