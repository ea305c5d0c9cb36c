"""Issue 11, scenario input: numbers in every decimal notation, duplicated keys, alias
bombs, file size, names, guards moved to load, expectations checked at load, mapping
overrides that merge. Each case is one line and exit 2 through the CLI."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from conftest import REPO, make_scenario, marc_main, run
from marc.analysis.expect import CONTROLLER_METRICS
from marc.config import ScenarioError, load
from marc.typed import parse_value

GOOD = "name: t\nduration: 0.4\ncontrollers: [{name: PID}]\n"


def _cli(tmp_path, text: str, *args: str):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return marc_main("run", path, "--out", tmp_path / "out", *args)


def _one_line_exit_2(r, start: str) -> None:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"marc: error: {start}"), r.stderr
    assert "Traceback" not in r.stderr + r.stdout


@pytest.mark.parametrize("text", ["1.5e3", "1.5E+3", "15e2", "1500.", "1.5e+3", "+1.5e3"])
def test_every_decimal_notation_is_a_number(text):
    assert parse_value(text) == 1500.0
    assert parse_value(".5") == 0.5 and parse_value("-.5e-1") == -0.05
    assert parse_value("42") == 42 and isinstance(parse_value("42"), int)
    assert parse_value("1.2.3") == "1.2.3" and parse_value(".") == "."


def test_paper_numbers_in_a_file_and_in_set(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(GOOD + "plant: {coupling: {stiffness: 1.5e3}}\n")
    assert load(path).plant.coupling.stiffness == 1500.0
    assert load(path, ["plant.coupling.stiffness=1.5E+3"]).plant.coupling.stiffness == 1500.0
    for bad in (".nan", ".inf"):
        with pytest.raises(ScenarioError, match="not a finite number"):
            load(path, [f"plant.J={bad}"])


def test_a_duplicated_key_is_an_error(tmp_path):
    r = _cli(tmp_path, GOOD + "plant:\n  J: 20e-4\n  J: 30e-4\n")
    _one_line_exit_2(r, str(tmp_path / "s.yaml"))
    assert "'J' appears twice" in r.stderr


def _peak_mib(tmp_path, text: str) -> tuple[subprocess.CompletedProcess, float]:
    """Run ``marc run`` on *text* and return its result and the peak resident memory [MiB] of
    that one process (os.wait4), not of every child this test worker ever waited for."""
    path = tmp_path / "s.yaml"
    path.write_text(text)
    out, err = tmp_path / "stdout", tmp_path / "stderr"
    with out.open("w") as o, err.open("w") as e:
        proc = subprocess.Popen([sys.executable, "-m", "marc", "run", str(path), "--out",
                                 str(tmp_path / "out")], stdout=o, stderr=e, cwd=REPO)
        _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    result = subprocess.CompletedProcess(proc.args, proc.returncode, out.read_text(),
                                         err.read_text())
    return result, usage.ru_maxrss / 1024


@pytest.mark.slow
def test_an_alias_bomb_is_refused_quickly_in_little_memory(tmp_path):
    levels = ["&a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 10):
        levels.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    text = GOOD + "x: [" + ", ".join(levels) + "]\n"
    assert len(text) < 1000
    start = time.perf_counter()
    r, peak = _peak_mib(tmp_path, text)
    _one_line_exit_2(r, str(tmp_path / "s.yaml"))
    assert "aliases expand to more than" in r.stderr
    assert time.perf_counter() - start < 30
    # 10**10 expanded nodes would need hundreds of GiB: the bomb may cost no more than a
    # scenario refused for an ordinary reason, plus a margin for the parser's buffers
    r, baseline = _peak_mib(tmp_path, GOOD + "plant:\n  J: 20e-4\n  J: 30e-4\n")
    assert r.returncode == 2, r.stderr
    assert peak < baseline + 100, (peak, baseline)


def test_recursive_alias_and_oversized_file(tmp_path):
    _one_line_exit_2(_cli(tmp_path, "name: a\nx: &a [*a]\n"), str(tmp_path / "s.yaml"))
    r = _cli(tmp_path, GOOD + "# " + "x" * (1 << 20) + "\n")
    _one_line_exit_2(r, str(tmp_path / "s.yaml"))
    assert "larger than 1 MiB" in r.stderr


@pytest.mark.parametrize("field, value", [
    ("name", "../../x"), ("name", "/abs/path"), ("name", '""'), ("name", "'" + "n" * 65 + "'"),
    ("name", '"a\\nb"'), ("name", '"\\e[31mred"'), ("name", "'..'"),
])
def test_bad_scenario_names_exit_2_naming_the_field(tmp_path, field, value):
    r = _cli(tmp_path, f"{field}: {value}\nduration: 0.4\ncontrollers: [{{name: PID}}]\n")
    _one_line_exit_2(r, f"{field}: ")
    assert not (tmp_path / "out").exists()
    assert not any(p.name not in ("s.yaml",) for p in tmp_path.iterdir())


@pytest.mark.parametrize("text, field", [
    ("variants: [{name: '..', set: {}}]\n", "variants[0].name"),
    ("variants: [{name: '.', set: {}}]\n", "variants[0].name"),
    ("variants: [{name: a/b, set: {}}]\n", "variants[0].name"),
])
def test_bad_variant_names_exit_2(tmp_path, text, field):
    _one_line_exit_2(_cli(tmp_path, GOOD + text), f"{field}: ")


@pytest.mark.parametrize("name", ["a/b", "a.b", "..", "x" * 65, "tab\there"])
def test_bad_controller_names(name):
    with pytest.raises(ScenarioError, match=r"^controllers\[0\]\.name: "):
        make_scenario(controllers=[{"name": name}])


@pytest.mark.parametrize("override, field", [
    ("trajectory.move_time=1e-6", "trajectory.move_time"),
    ("trajectory.move_time=1e-12", "trajectory.move_time"),
    ("plant.substeps=10000000", "plant.substeps"),
    ("trajectory.amplitude_deg=1e6", "trajectory.amplitude_deg"),
    ("controllers.0.kind=marc", None),
])
def test_absurd_sizes_are_refused_at_load(tmp_path, override, field):
    r = _cli(tmp_path, GOOD, "--set", override)
    if field is None:
        assert r.returncode == 0, r.stderr
    else:
        _one_line_exit_2(r, f"{field}: ")


def test_estimator_span_and_window_are_bounded():
    for est, field in (({"span": 1e6}, "span"), ({"pe_window": 10**9}, "pe_window")):
        with pytest.raises(ScenarioError, match=rf"estimator\.{field}: .* (longer|more) than"):
            make_scenario(controllers=[{"name": "A", "kind": "marc", "adaptive": True,
                                        "estimator": est}])


def test_expectations_are_checked_before_any_run():
    """Their form when the scenario loads; their metrics, against the summary's record and
    what each controller measures, when the run is built (marc run and check build every
    run before the first starts)."""
    from marc.runs.build import build_run
    ctl = [{"name": "PID"}]
    with pytest.raises(ScenarioError, match=r"^expect\[0\]\.min: 2 is above max = 1"):
        make_scenario(controllers=ctl, expect=[{"metric": "PID.rmsd", "min": 2, "max": 1}])
    for metric, message in (("PID.rmsdd", r"^expect\[0\]\.metric: 'rmsdd' is not a metric"),
                            ("PID.estimate_error.J", r"PID\.estimate_error\.J needs an adaptive"),
                            ("PID.recovery_time",
                             r"PID\.recovery_time needs a plant\.load_change")):
        sc = make_scenario(controllers=ctl, expect=[{"metric": metric, "max": 1}])
        with pytest.raises(ScenarioError, match=message):
            build_run(sc)
    build_run(make_scenario(controllers=[{"name": "A", "kind": "marc", "adaptive": True}],
                            expect=[{"metric": "A.estimate_error.J", "max": 1}]))


def test_every_summary_metric_can_be_named_in_expect():
    """CONTROLLER_METRICS is the set of numbers in a controller's summary entries: an
    adaptive controller on the S-curve, and PID on a step and on a sine (whose response
    metrics exist only for those references)."""
    scenarios = [
        make_scenario(duration=0.4, controllers=[
            {"name": "A", "kind": "marc", "adaptive": True, "friction": True}]),
        make_scenario(duration=0.4, trajectory={"profile": "step", "amplitude_deg": 1.0}),
        make_scenario(duration=0.4, trajectory={"profile": "sine", "frequency_hz": 10.0})]
    found, groups, leaves = set(), set(), set()
    for sc in scenarios:
        for entry in run(sc).to_json()["controllers"].values():
            for key, value in entry.items():
                if isinstance(value, dict):
                    found |= {f"{key}.{k}" for k in value}
                    groups.add(key)
                elif not isinstance(value, list):
                    leaves.add(key)              # a number, or None where not measured
    assert found | (leaves - groups) == CONTROLLER_METRICS


def test_a_mapping_override_merges_instead_of_resetting(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(GOOD + "plant: {J: 30e-4, coulomb: 0.02}\n")
    sc = load(path, ["plant={coulomb: 0}"])
    assert sc.plant.J == 30e-4 and sc.plant.coulomb == 0.0


# ---- run folders (issue 11, item 4) and OS errors (item 5) -----------------------------

PID_BENCH = str(REPO / "scenarios" / "pid_bench.yaml")


def _marc(*args: str, cwd=REPO, **kw):
    return marc_main(*args, cwd=cwd, **kw)


def test_a_failed_rerun_keeps_the_earlier_run_whole(tmp_path):
    out = tmp_path / "run"
    assert _marc("run", PID_BENCH, "--out", str(out), "--set", "duration=0.4").returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    r = _marc("run", PID_BENCH, "--out", str(out), "--set", "duration=0.4",
              "--set", "plant.J=1e-5")                 # the plant cannot be built
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]   # the lock goes with its run


@pytest.mark.slow
def test_a_killed_rerun_leaves_the_earlier_run_and_a_readable_partial_log(tmp_path):
    import signal

    from marc.results import read_log
    out = tmp_path / "run"
    assert _marc("run", PID_BENCH, "--out", str(out), "--set", "duration=0.4").returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    p = subprocess.Popen([sys.executable, "-m", "marc", "run", PID_BENCH, "--out", str(out),
                          "--set", "duration=600"], cwd=REPO, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline:
        partial = list(tmp_path.glob(".run.partial-*/run.mcap"))
        if partial and partial[0].stat().st_size > 200_000:
            break
        time.sleep(0.2)
    # meanwhile a second run into the same folder is refused with one line
    r = _marc("run", PID_BENCH, "--out", str(out), "--set", "duration=0.4")
    assert r.returncode == 1 and "another marc run is writing it" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert {q.name: q.read_bytes() for q in out.iterdir()} == before
    log = read_log(partial[0])
    assert len(log["PID"]["t"]) >= 250                   # whole 0.1 s chunks up to the kill


def test_a_rerun_replaces_the_folder_whole_without_stale_variants(tmp_path):
    spec = tmp_path / "v.yaml"
    spec.write_text("name: v\nduration: 0.4\ncontrollers: [{name: PID}]\n"
                    "variants: [{name: a, set: {}}, {name: b, set: {plant.coulomb: 0.0}}]\n")
    out = tmp_path / "out"
    assert _marc("run", str(spec), "--out", str(out)).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == [".marc-run", "a", "b", "summary.json"]
    spec.write_text(spec.read_text().replace("{name: b, set: {plant.coulomb: 0.0}}",
                                             "{name: c, set: {}}"))
    assert _marc("run", str(spec), "--out", str(out)).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == [".marc-run", "a", "c", "summary.json"]


@pytest.mark.parametrize("where", ["file", "/proc/marc-x", "under-file"])
def test_os_errors_on_the_output_are_one_line_exit_1(tmp_path, where):
    (tmp_path / "afile").write_text("x")
    out = {"file": str(tmp_path / "afile"), "/proc/marc-x": "/proc/marc-x",
           "under-file": str(tmp_path / "afile" / "run")}[where]
    r = _marc("run", PID_BENCH, "--out", out, "--set", "duration=0.4")
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"marc: error: {out}"), r.stderr
    assert "Traceback" not in r.stderr
    assert (tmp_path / "afile").read_text() == "x"


@pytest.mark.slow
def test_a_closed_stdout_is_one_line(tmp_path):
    import os
    p = subprocess.Popen([sys.executable, "-m", "marc", "run", PID_BENCH, "--set",
                          "duration=0.4", "--out", str(tmp_path / "o")], cwd=REPO,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    assert p.wait(timeout=120) == 1
    with p.stderr:
        err = p.stderr.read().decode()
    assert err.strip() == "marc: error: stdout: Broken pipe (the program reading it has exited)"
    assert os.path.exists(tmp_path / "o" / "summary.json")    # the run itself is complete


def test_a_run_beyond_the_size_limits_is_refused_with_its_estimate(tmp_path):
    r = _marc("run", PID_BENCH, "--out", str(tmp_path / "o"), "--set", "duration=399999")
    assert r.returncode == 2
    assert "ticks in all" in r.stderr and "--force" in r.stderr
    assert not (tmp_path / "o").exists()
    from marc.runs.limits import check_size, estimate
    sc = load(PID_BENCH, ["duration=399999"])
    assert estimate(sc).ticks == round(399999 / 4e-4)
    with pytest.raises(ScenarioError, match="^duration: "):
        check_size(sc)
    check_size(load(PID_BENCH))


def test_an_out_folder_that_is_not_a_run_folder_is_never_replaced(tmp_path):
    """--out at a folder of the user's (notes, a thesis) is refused and loses nothing; so are
    the current folder, a symbolic link and a folder inside a run folder."""
    user = tmp_path / "userdir"
    (user / "thesis").mkdir(parents=True)
    (user / "notes.txt").write_text("precious")
    r = _marc("run", PID_BENCH, "--out", str(user), "--set", "duration=0.4")
    assert r.returncode == 1 and "is not a marc run folder" in r.stderr
    assert (user / "notes.txt").read_text() == "precious" and (user / "thesis").is_dir()
    good = tmp_path / "good"
    assert _marc("run", PID_BENCH, "--out", str(good), "--set", "duration=0.4").returncode == 0
    (tmp_path / "lnk").symlink_to(good)
    for out, cause in ((str(good / "inner"), "is inside the run folder"),
                       (str(tmp_path / "lnk"), "is a symbolic link"),
                       (".", "cannot be a run folder")):
        r = _marc("run", PID_BENCH, "--out", out, "--set", "duration=0.4", cwd=tmp_path)
        assert r.returncode == 1 and cause in r.stderr, (out, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1
    assert (user / "notes.txt").read_text() == "precious"
    assert _marc("run", PID_BENCH, "--out", str(good), "--set", "duration=0.4").returncode == 0


@pytest.mark.parametrize("text, start", [
    ("[1, 2]: 3\n", "a key must be a name"),
    ("description: " + "[" * 600 + "]" * 600 + "\nname: a\ncontrollers: [{name: P}]\n",
     "nested deeper than marc reads"),
])
def test_odd_yaml_keys_and_depth_are_one_line(tmp_path, text, start):
    r = _cli(tmp_path, text)
    _one_line_exit_2(r, str(tmp_path / "s.yaml"))
    assert start in r.stderr


def test_integers_in_paper_notation_and_no_base_60():
    sc = make_scenario(plant={"substeps": parse_value("1e1"),
                              "encoder": {"counts_per_rev": parse_value("1.31072e5")}})
    assert sc.plant.substeps == 10 and sc.plant.encoder.counts_per_rev == 131072
    assert parse_value("1:30") == "1:30"                  # YAML 1.1 read base 60: 90
    with pytest.raises(ScenarioError, match="not an integer"):
        make_scenario(plant={"substeps": 2.5})


def test_long_unicode_names_are_refused_by_their_bytes():
    with pytest.raises(ScenarioError, match="bytes of UTF-8"):
        make_scenario(name="\U0001F600" * 60)


def test_check_refuses_two_scenarios_of_one_name_into_one_out(tmp_path):
    r = _marc("check", PID_BENCH, PID_BENCH, "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "named by more than one scenario" in r.stderr


def test_a_variant_whose_plant_cannot_be_built_is_found_before_anything_runs(tmp_path):
    spec = tmp_path / "v.yaml"
    spec.write_text("name: v\nduration: 0.4\ncontrollers: [{name: PID}]\n"
                    "variants: [{name: a, set: {}}, {name: b, set: {plant.J: 1e-4}}]\n")
    r = _marc("run", str(spec), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.startswith("marc: error: variants[1] (b): plant.J")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.yaml"]
