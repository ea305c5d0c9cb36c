"""Issue 11, scenario input: numbers in every decimal notation, duplicated keys, alias
bombs, file size, names, guards moved to load, expectations checked at load, mapping
overrides that merge. Each case is one line and exit 2 through the CLI."""

from __future__ import annotations

import resource
import subprocess
import sys
import time

import pytest

from conftest import REPO, make_scenario
from marc.runner import run
from marc.scenario import CONTROLLER_METRICS, ScenarioError, load, parse_value

GOOD = "name: t\nduration: 0.4\ncontrollers: [{name: PID}]\n"


def _cli(tmp_path, text: str, *args: str):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return subprocess.run([sys.executable, "-m", "marc", "run", str(path), "--out",
                           str(tmp_path / "out"), *args], capture_output=True, text=True,
                          cwd=REPO, timeout=120)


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


def test_an_alias_bomb_is_refused_quickly_in_little_memory(tmp_path):
    levels = ["&a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 10):
        levels.append(f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    text = GOOD + "x: [" + ", ".join(levels) + "]\n"
    assert len(text) < 1000
    start = time.perf_counter()
    r = _cli(tmp_path, text)
    _one_line_exit_2(r, str(tmp_path / "s.yaml"))
    assert "aliases expand to more than" in r.stderr
    assert time.perf_counter() - start < 30
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024     # MiB
    assert peak < 500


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


def test_expectations_are_checked_at_load():
    ctl = [{"name": "PID"}]
    with pytest.raises(ScenarioError, match=r"^expect\[0\]\.min: 2 is above max = 1"):
        make_scenario(controllers=ctl, expect=[{"metric": "PID.rmsd", "min": 2, "max": 1}])
    with pytest.raises(ScenarioError, match=r"^expect\[0\]\.metric: 'rmsdd' is not a metric"):
        make_scenario(controllers=ctl, expect=[{"metric": "PID.rmsdd", "max": 1}])
    make_scenario(controllers=ctl, expect=[{"metric": "PID.estimate_error.J", "max": 1}])


def test_every_summary_metric_can_be_named_in_expect():
    """CONTROLLER_METRICS is the set of numbers in a controller's summary entry."""
    sc = make_scenario(duration=0.4, controllers=[
        {"name": "A", "kind": "marc", "adaptive": True, "friction": True}])
    entry = run(sc)["controllers"]["A"]
    found = set()
    for key, value in entry.items():
        if isinstance(value, dict):
            found |= {f"{key}.{k}" for k in value}
        elif not isinstance(value, list):
            found.add(key)
    assert found == CONTROLLER_METRICS


def test_a_mapping_override_merges_instead_of_resetting(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(GOOD + "plant: {J: 30e-4, coulomb: 0.02}\n")
    sc = load(path, ["plant={coulomb: 0}"])
    assert sc.plant.J == 30e-4 and sc.plant.coulomb == 0.0
