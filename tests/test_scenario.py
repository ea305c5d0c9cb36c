"""Scenario loading: paper-style numbers, overrides, and one-line errors for bad input."""

from __future__ import annotations

import textwrap

import pytest

from conftest import REPO, marc_main
from marc.config import ScenarioError, from_dict, load, schema_text
from marc.typed import parse_value

GOOD = textwrap.dedent("""\
    name: s
    duration: 1.0
    plant: {kind: bench, J: 20e-4, D: 10e-3, U: 10e-2}
    controllers:
      - {name: PID, kind: pid}
    """)


def _write(tmp_path, text: str):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


def test_paper_style_numbers_are_floats_in_files_and_overrides(tmp_path):
    sc = load(_write(tmp_path, GOOD), ["nominal.J=30e-4", "timing.T_rls=4e-3"])
    assert sc.plant.J == 20e-4 and sc.plant.D == 10e-3 and sc.plant.U == 10e-2
    assert sc.nominal.J == 30e-4 and sc.timing.T_rls == 4e-3
    assert parse_value("1e3") == 1000.0 and parse_value("10") == 10 and parse_value("x") == "x"


def test_overrides_reach_nested_keys_and_list_items_by_name_or_index(tmp_path):
    sc = load(_write(tmp_path, GOOD), ["plant.coulomb=0.02", "duration=2",
                                       "controllers.PID.pole=40", "plant.coupling.stiffness=900"])
    assert sc.plant.coulomb == 0.02 and sc.duration == 2.0
    assert sc.controllers[0].pole == 40.0 and sc.plant.coupling.stiffness == 900.0
    sc = load(_write(tmp_path, GOOD), ["controllers.0.derivative_tau=2e-3"])
    assert sc.controllers[0].derivative_tau == 2e-3


@pytest.mark.parametrize("override, message", [
    ("plant.Jx=1", r"^plant\.Jx: unknown key \(expected one of kind, J, D, U, "),
    ("plant.J=abc", r"^plant\.J: 'abc' is not a number in kg m\^2$"),
    ("plant.J=-1", r"^plant\.J: -1\.0 kg m\^2 must be positive$"),
    ("plant.J=0", r"^plant\.J: 0\.0 kg m\^2 must be positive$"),
    ("plant.J=.nan", r"^plant\.J: nan is not a finite number$"),
    ("plant.D=.inf", r"^plant\.D: inf is not a finite number$"),
    ("plant.kind=robot", r"^plant\.kind: 'robot' is not one of bench, ideal$"),
    ("plant.substeps=2.5", r"^plant\.substeps: 2\.5 is not an integer; expected a whole number$"),
    ("plant.substeps=true", r"^plant\.substeps: True is not an integer; expected a whole number$"),
    ("timing.Tr=7e-4",
     r"^timing\.Tr: 0\.0007 s is not an integer multiple of timing\.Ty = 0\.0004 s$"),
    ("timing.Ty=2e-4",
     r"^timing\.Ty: 0\.0002 s is not an integer multiple of timing\.Tu = 0\.0004 s$"),
    ("timing.Tu=-4e-4", r"^timing\.Tu: -0\.0004 s must be positive$"),
    ("duration=1.0001", r"^duration: 1\.0001 s is not an integer multiple of timing\.Tu"),
    ("duration=1e12", r"^duration: 1e\+12 s is 2\.5e\+15 ticks of Tu = 0\.0004 s; at most 1e\+09"),
    ("controllers=[]", r"^controllers: the list is empty"),
    ("controllers=[{name: A}, {name: A}]", r"^controllers\[1\]\.name: 'A' is used twice"),
    ("controllers.0.kind=lqr",
     r"^controllers\[0\]\.kind: 'lqr' is not one of pid, marc, python, external$"),
    ("controllers.0.pole=0", r"^controllers\[0\]\.pole: 0\.0 rad/s must be positive$"),
    ("plant.motor1_share=1", r"^plant\.motor1_share: 1\.0 must be strictly between 0 and 1$"),
    ("plant.coupling.stiffness=1e9",
     r"^plant\.coupling\.stiffness: 1e\+09 N m/rad gives omega_n \* dt = .* >= 2"),
    ("expect=[{metric: PID.rmsd}]", r"^expect\[0\]: needs min, max or trend$"),
    ("expect=[{metric: PID.rmsd, trend: increasing}]",
     r"^expect\[0\]\.trend: 'increasing' needs at least two variants$"),
    ("expect=[{metric: PID.rmsd, max: 1, variant: v9}]",
     r"^expect\[0\]\.variant: 'v9' is not in variants \(none\)$"),
    ("variants=[{name: a, set: {plant.coulomb: -1}}]",
     r"^variants\[0\] \(a\): plant\.coulomb: -1\.0 N m must be zero or positive$"),
    ("variants=[{name: a}, {name: a}]", r"^variants\[1\]\.name: 'a' is used twice"),
    ("variants=[{name: a, sett: {}}]", r"^variants\[0\]: .* is not \{name: \.\.\., set"),
    ("expect=[{metric: X.rmsd, max: 1}]", r"^expect\[0\]\.metric: controller 'X' is not in"),
    ("trajectory=5", r"^trajectory: 5 is not a mapping$"),
    ("nokey", r"^--set: 'nokey' is not dotted\.key=value$"),
    ("plant.J=[1, 2", r"^plant\.J: '\[1, 2' is not valid YAML"),
])
def test_bad_values_name_the_field_value_and_expectation(tmp_path, override, message):
    """Loading refuses what the schema states; building the run (before anything runs, as
    every command does) what the plant's physics needs."""
    from marc.runs.build import build_run
    from marc.sim.description import PlantError
    with pytest.raises((ScenarioError, PlantError), match=message) as info:
        build_run(load(_write(tmp_path, GOOD), [override]))
    assert "\n" not in str(info.value)


def test_bad_files(tmp_path):
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load(_write(tmp_path, "name: [unclosed\n"))
    with pytest.raises(ScenarioError, match="the top level is not a mapping"):
        load(_write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ScenarioError, match="^name: missing"):
        load(_write(tmp_path, "controllers: [{name: A}]\n"))
    path = tmp_path / "bin.yaml"
    path.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(ScenarioError, match="is not UTF-8 text"):
        load(path)
    with pytest.raises(ScenarioError, match="cannot read"):
        load(tmp_path / "missing.yaml")


def test_defaults_are_the_paper_values():
    sc = from_dict({"name": "d", "controllers": [{"name": "PID"}]})
    assert (sc.timing.Tu, sc.timing.Ty, sc.timing.Tr, sc.timing.T_rls) == (4e-4, 4e-4, 8e-4, 4e-3)
    assert (sc.nominal.J, sc.nominal.D, sc.nominal.U) == (20e-4, 10e-3, 10e-2)
    assert sc.plant.torque_limit == 15.27


def test_schema_lists_every_key():
    text = schema_text()
    for key in ("timing.Tu", "plant.coupling.stiffness", "plant.encoder.counts_per_rev",
                "nominal.U", "trajectory[profile=quintic].amplitude_deg",
                "trajectory[profile=chirp].f1_hz", "plant.disturbances[kind=noise].band_hz",
                "controllers[kind=pid].pole",
                "controllers[kind=marc].estimator.kappa_min", "controllers[kind=external].command",
                "expect[].metric"):
        assert f"`{key}`" in text


def _marc(*args, cwd=None):
    return marc_main(*args, cwd=cwd)


def test_cli_bad_scenario_exits_2_with_one_line_and_no_traceback(tmp_path):
    path = _write(tmp_path, GOOD)
    r = _marc("run", str(path), "--set", "timing.Tr=7e-4", "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "marc: error: timing.Tr: 0.0007 s is not an integer multiple of timing.Ty = 0.0004 s"]
    assert "Traceback" not in r.stderr + r.stdout
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args", [["--help"], ["run", "--help"], ["check", "--help"],
                                  ["schema"]])
def test_cli_help_and_schema_exit_0(args):
    r = _marc(*args, cwd=REPO)
    assert r.returncode == 0 and r.stdout


def test_an_override_that_changes_a_form_keeps_only_the_keys_of_the_new_form():
    """--set of a tagged section's tag (trajectory.profile, a disturbance's or controller's
    kind) drops the old form's own keys and keeps the shared ones; without a new tag a
    mapping still merges."""
    from marc.config import override
    data = {"name": "t", "trajectory": {"profile": "quintic", "amplitude_deg": 30.0,
                                         "move_time": 0.5},
            "controllers": [{"name": "A", "kind": "marc", "algorithm": 2, "pole": 40.0}]}
    override(data, "trajectory.profile", "step")
    assert data["trajectory"] == {"profile": "step", "amplitude_deg": 30.0}
    override(data, "trajectory", {"profile": "sine", "frequency_hz": 2.0})
    assert data["trajectory"] == {"profile": "sine", "amplitude_deg": 30.0, "frequency_hz": 2.0}
    override(data, "trajectory", {"phase_deg": 10.0})
    assert data["trajectory"]["frequency_hz"] == 2.0 and data["trajectory"]["phase_deg"] == 10.0
    override(data, "controllers.A.kind", "pid")
    assert data["controllers"] == [{"name": "A", "kind": "pid", "pole": 40.0}]
    sc = from_dict(data)
    assert sc.trajectory.profile == "sine" and sc.controllers[0].kind == "pid"


def test_a_huge_initial_covariance_is_refused_at_load():
    """P0 = 1e308 overflowed the first RLS update (u = nan at 0.12 s, the attack round);
    it is bounded at load, naming the field."""
    from marc.config import ScenarioError, load
    with pytest.raises(ScenarioError, match=r"estimator\.p0_J: 1e\+308 .* is outside 1e-30 "
                                            r"\.\. 1e\+12"):
        load(REPO / "scenarios" / "paper_hardware.yaml",
             ["controllers.I-adaptive.estimator.p0_J=1e308"])
