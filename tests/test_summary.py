"""The run summary: typed records that serialize to summary.json and back, and a JSON
Schema that describes the file (and rejects what is not one)."""

from __future__ import annotations

import copy
import json

import jsonschema
import pytest

from conftest import make_scenario, run
from marc.results.summary import ControllerSummary, FailedController, RunSummary, from_json, schema


@pytest.fixture(scope="module")
def summary():
    sc = make_scenario(duration=0.5, controllers=[
        {"name": "PID", "kind": "pid"},
        {"name": "Ia", "kind": "marc", "adaptive": True, "friction": True},
        {"name": "hot", "kind": "pid", "pole": 2e4}],
        plant={"kind": "ideal", "torque_limit": 1e9})
    return run(sc)


def test_the_runner_returns_typed_records(summary):
    assert isinstance(summary, RunSummary)
    assert isinstance(summary.controllers["PID"], ControllerSummary)
    assert isinstance(summary.controllers["hot"], FailedController)
    assert summary.failed() == {"hot": summary.controllers["hot"].error}
    assert set(summary.controllers["Ia"].estimates) == {"J", "D", "U", "Fc"}


def test_json_round_trip_is_exact(summary):
    data = json.loads(json.dumps(summary.to_json()))
    assert from_json(data) == summary
    assert list(data) == ["scenario", "plant", "ticks", "wall_s", "duration", "seed",
                          "plant_params", "coupling_frequency_hz", "settle_time", "baseline",
                          "reversals", "controllers", "torque_limit"]


def test_the_schema_accepts_a_summary_and_rejects_broken_ones(summary):
    data = json.loads(json.dumps(summary.to_json()))
    jsonschema.validate(data, schema())
    broken = []
    for change in (lambda d: d["controllers"]["PID"].pop("rmsd"),
                   lambda d: d.update(plant="rigid"),
                   lambda d: d["controllers"]["PID"].update(rmsd="small"),
                   lambda d: d["controllers"]["PID"].update(extra=1),
                   lambda d: d["controllers"]["Ia"]["estimates"].pop("J"),
                   lambda d: d["controllers"]["hot"].update(error=3)):
        d = copy.deepcopy(data)
        change(d)
        broken.append(d)
    for d in broken:
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(d, schema())


def test_every_field_of_the_records_is_in_the_schema():
    import dataclasses
    defs = schema()["$defs"]
    fields = dataclasses.fields(ControllerSummary)
    assert {f.name for f in fields} == set(defs["ControllerSummary"]["properties"])
    assert {f.name for f in fields if f.default is dataclasses.MISSING} == set(
        defs["ControllerSummary"]["required"])
    assert {f.name for f in dataclasses.fields(RunSummary)} == set(
        defs["RunSummary"]["properties"])
    described = defs["ControllerSummary"]["properties"]
    assert all(described[f]["description"] for f in described), "each from the Attributes"
    assert "[rad]" in described["rmsd"]["description"]
