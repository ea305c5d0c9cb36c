"""Fuzzing the scenario loader and --set overrides (hypothesis, fixed seed): every case either
loads, builds its plant and controllers and runs a few ticks, or fails with a one-line
ScenarioError / PlantError naming the field."""

from __future__ import annotations

import copy
import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest

from marc.config import ScenarioError, from_dict, load
from marc.runs.build import build_run, context_for
from marc.sim.plant import PlantError
from marc.sim.scheduler import Divergence, simulate
from marc.sim.trajectory import SCurve
from marc.typed import parse_override

GOOD = {
    "name": "fuzz", "duration": 0.02, "seed": 0,
    "timing": {"Tu": 4e-4, "Ty": 4e-4, "Tr": 8e-4, "T_rls": 4e-3},
    "plant": {"kind": "bench", "J": 20e-4, "D": 10e-3, "U": 10e-2, "coulomb": 0.01,
              "coupling": {"stiffness": 800, "damping": 0.05},
              "encoder": {"counts_per_rev": 131072, "noise": 0.0}, "substeps": 4},
    "nominal": {"J": 20e-4, "D": 10e-3, "U": 10e-2},
    "trajectory": {"amplitude_deg": 90, "move_time": 1.0, "dwell": 0.0},
    "controllers": [{"name": "PID", "kind": "pid"},
                    {"name": "IIa", "kind": "marc", "algorithm": 2, "adaptive": True}],
    "expect": [{"metric": "PID.rmsd", "max": 1.0}],
}

PATHS = ["name", "duration", "seed", "timing", "timing.Tu", "timing.Ty", "timing.Tr",
         "timing.T_rls", "plant", "plant.kind", "plant.J", "plant.D", "plant.U", "plant.coulomb",
         "plant.coupling.stiffness", "plant.coupling.damping", "plant.encoder.counts_per_rev",
         "plant.encoder.noise", "plant.substeps", "plant.motor1_share", "plant.torque_limit",
         "nominal.J", "nominal.D", "nominal.U", "trajectory.amplitude_deg", "trajectory.move_time",
         "trajectory.dwell", "trajectory.start_deg", "controllers", "controllers.0.name",
         "controllers.0.pole", "controllers.0.kind", "controllers.1.algorithm",
         "controllers.1.adaptive", "controllers.1.estimator.kappa_min",
         "controllers.1.estimator.span", "controllers.1.estimator.J_min", "expect",
         "expect.0.metric", "expect.0.max", "variants", "analysis.reversal_window",
         "unknown_key", "plant.nonsense", "controllers.1.friction"]

values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, 1e300, 4e-4, 8e-4, 7e-4, 1e12, "20e-4", "abc", "", "pid",
                     "marc", "bench", "ideal", [], {}, [1, 2], {"a": 1}, "PID", 1.0, 2, True]),
    st.text(max_size=8),
    st.lists(st.integers(0, 3), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(0, 3), max_size=2),
)


def _set(data, path, value):
    node = data
    parts = path.split(".")
    for p in parts[:-1]:
        if isinstance(node, list):
            if not p.isdigit() or int(p) >= len(node):
                return
            node = node[int(p)]
        elif isinstance(node, dict):
            node = node.setdefault(p, {})
        else:
            return
        if not isinstance(node, (dict, list)):
            return
    last = parts[-1]
    if isinstance(node, list):
        if last.isdigit() and int(last) < len(node):
            node[int(last)] = value
    elif isinstance(node, dict):
        node[last] = value


def _check_one_line(exc: Exception) -> None:
    text = str(exc)
    assert text and "\n" not in text and "Traceback" not in text
    head, sep, _ = text.partition(": ")
    # names what is wrong first: a field's path or the file (no space in either), or the
    # time of a run that diverged
    assert sep and (re.fullmatch(r"[^\s:]+", head) or re.fullmatch(r"t = \S+ s", head)), text


def _exercise(data) -> None:
    try:
        sc = from_dict(data)
    except ScenarioError as exc:
        _check_one_line(exc)
        return
    try:
        built = build_run(sc)
    except (ScenarioError, PlantError) as exc:
        _check_one_line(exc)
        return
    plant = built.plant
    trajectory = SCurve.from_config(sc.trajectory)
    for b in built.controllers:
        try:
            simulate(plant, b.controller, trajectory, sc.rates, min(sc.n_ticks, 25),
                     context=context_for(sc, plant.u_max))
        except (Divergence, PlantError) as exc:
            _check_one_line(exc)


@pytest.mark.slow
@settings(derandomize=True, database=None, max_examples=1000, deadline=None,
          suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(st.sampled_from(PATHS), values), min_size=1, max_size=4))
def test_mutated_scenarios_load_or_fail_with_one_line(mutations):
    data = copy.deepcopy(GOOD)
    for path, value in mutations:
        _set(data, path, value)
    _exercise(data)


@pytest.mark.slow
@settings(derandomize=True, database=None, max_examples=300, deadline=None,
          suppress_health_check=list(HealthCheck))
@given(st.sampled_from(PATHS), st.text(max_size=12))
def test_set_overrides_parse_or_fail_with_one_line(path, text):
    try:
        key, value = parse_override(f"{path}={text}")
    except ScenarioError as exc:
        _check_one_line(exc)
        return
    data = copy.deepcopy(GOOD)
    _set(data, key, value)
    _exercise(data)


@pytest.mark.slow
@settings(derandomize=True, database=None, max_examples=200, deadline=None,
          suppress_health_check=list(HealthCheck))
@given(st.binary(max_size=200))
def test_arbitrary_bytes_as_a_scenario_file(tmp_path_factory, raw):
    path = tmp_path_factory.mktemp("fuzz") / "s.yaml"
    path.write_bytes(raw)
    try:
        load(path)
    except ScenarioError as exc:
        _check_one_line(exc)


SPECIAL = [
    b"name: a\ncontrollers: [{name: P}]\nplant: !!python/object:os.system {}\n",     # a tag
    b"name: a\nbase: &b {J: 20e-4}\nplant: *b\ncontrollers: [{name: P}]\n",          # unknown key
    b"name: a\nplant: &p {J: 30e-4}\nnominal: *p\ncontrollers: [{name: P}]\n",         # anchor
    b"name: a\nx: &a [*a]\n",                                                            # recursion
    b"name: \xff\xfe\n",                                                                 # not UTF-8
    b"name: a\nduration: 1e12\ncontrollers: [{name: P}]\n",                              # huge
    b"name: a\ncontrollers: []\n",
    b"name: a\ncontrollers: [{name: P}, {name: P}]\n",
    b"name: a\ntiming: {Tu: 0}\ncontrollers: [{name: P}]\n",
    b"name: a\ntiming: {Tu: -4e-4}\ncontrollers: [{name: P}]\n",
    b"name: a\nplant: {J: .nan}\ncontrollers: [{name: P}]\n",
    b"name: a\nplant: {U: .inf}\ncontrollers: [{name: P}]\n",
    b"",
    b"- just\n- a list\n",
    b"{{{{",
    b"name: a\ntrajectory: {amplitude_deg: 4.4258649253298744e+160}\ncontrollers: [{name: P}]\n",
]


def test_special_cases(tmp_path):
    for i, raw in enumerate(SPECIAL):
        path = tmp_path / f"s{i}.yaml"
        path.write_bytes(raw)
        try:
            sc = load(path)
        except ScenarioError as exc:
            _check_one_line(exc)
        else:
            assert sc.plant.J == sc.nominal.J == 30e-4, raw        # only the anchor case loads


def test_yaml_is_safe_loaded():
    """No Python object tags: PyYAML's safe loader refuses them (a clear error, not a call)."""
    try:
        from marc.typed import parse_value
        parse_value("!!python/object/apply:os.system ['true']")
    except ScenarioError as exc:
        _check_one_line(exc)
    else:
        raise AssertionError("a python tag was accepted")


def test_cli_rejects_the_special_cases_with_exit_2_and_one_line(tmp_path):
    from conftest import marc_main
    for i, raw in enumerate(SPECIAL):
        if b"nominal: *p" in raw:
            continue                                   # the one that is valid
        path = tmp_path / f"s{i}.yaml"
        path.write_bytes(raw)
        r = marc_main("run", path, "--out", tmp_path / f"o{i}")
        assert r.returncode == 2, (raw, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("marc: error: "), (raw, r.stderr)
        assert "Traceback" not in r.stderr + r.stdout
        assert not (tmp_path / f"o{i}").exists()
