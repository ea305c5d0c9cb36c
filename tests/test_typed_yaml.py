"""The generic typed-YAML loader on a small schema of its own (no scenario): paths in the
messages, checks, tagged unions, per-field converters, fields the caller builds, the
schema table, and that the module imports nothing else of marc (issue 12)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import pytest

from marc.config import ScenarioError
from marc.typed import Check, InputError, TaggedUnion, build, read_yaml_mapping, schema_text, spec

EVEN = Check("even", lambda v: "" if v % 2 == 0 else "is odd")


def _upper(value, path):
    if not isinstance(value, str):
        raise InputError(f"{path}: {value!r} is not a word")
    return value.upper()


@dataclass(frozen=True)
class Wheel:
    """A wheel."""

    radius: float = spec("radius", "m", "positive", 0.3, bounds=(0.01, 2.0))
    spokes: int = spec("spokes", "", EVEN, 32)


@dataclass(frozen=True)
class Car:
    """A vehicle with wheels."""

    kind: Literal["car"] = spec("vehicle kind", default="car")
    wheels: tuple[Wheel, ...] = spec("its wheels", factory=tuple)


@dataclass(frozen=True)
class Boat:
    """A vehicle without."""

    kind: Literal["boat"] = spec("vehicle kind", default="boat")
    sail: bool = spec("has a sail", default=False)


@dataclass(frozen=True, kw_only=True)
class Fleet:
    """The top level."""

    name: str = spec("the fleet's name", convert=_upper)
    vehicles: tuple[Annotated[Car | Boat, TaggedUnion("kind", default="car")], ...] = spec(
        "the vehicles", factory=tuple)
    notes: tuple[str, ...] = spec("filled in by the caller", factory=tuple, caller=True)
    size: int | None = spec("how many", "", "nonnegative", None)


def test_a_valid_mapping_builds_with_tags_converters_and_defaults():
    fleet = build(Fleet, {"name": "blue", "vehicles": [{"wheels": [{"radius": 20e-2}, {}]},
                                                        {"kind": "boat", "sail": True}],
                          "notes": ["ignored"], "size": 2.0})
    assert fleet.name == "BLUE" and fleet.size == 2 and fleet.notes == ()
    car, boat = fleet.vehicles
    assert isinstance(car, Car) and car.wheels == (Wheel(0.2, 32), Wheel())
    assert isinstance(boat, Boat) and boat.sail


@pytest.mark.parametrize("data, message", [
    ({}, r"^name: missing \(required: the fleet's name\)$"),
    ({"name": 5}, r"^name: 5 is not a word$"),
    ({"name": "a", "colour": 1}, r"^colour: unknown key \(expected one of name, vehicles, "
                                 r"notes, size\)$"),
    ({"name": "a", "size": -1}, r"^size: -1 must be zero or positive$"),
    ({"name": "a", "vehicles": {}}, r"^vehicles: \{\} is not a list$"),
    ({"name": "a", "vehicles": [5]}, r"^vehicles\[0\]: 5 is not a mapping$"),
    ({"name": "a", "vehicles": [{"kind": "bus"}]},
     r"^vehicles\[0\]\.kind: 'bus' is not one of car, boat$"),
    ({"name": "a", "vehicles": [{"kind": "boat", "wheels": []}]},
     r"^vehicles\[0\]\.wheels: unknown key \(expected one of kind, sail\)$"),
    ({"name": "a", "vehicles": [{"wheels": [{"radius": 0}]}]},
     r"^vehicles\[0\]\.wheels\[0\]\.radius: 0\.0 m must be positive$"),
    ({"name": "a", "vehicles": [{"wheels": [{"radius": 3}]}]},
     r"^vehicles\[0\]\.wheels\[0\]\.radius: 3\.0 m is outside 0\.01 \.\. 2 m$"),
    ({"name": "a", "vehicles": [{"wheels": [{"radius": float("nan")}]}]},
     r"^vehicles\[0\]\.wheels\[0\]\.radius: nan is not a finite number$"),
    ({"name": "a", "vehicles": [{"wheels": [{"spokes": 31}]}]},
     r"^vehicles\[0\]\.wheels\[0\]\.spokes: 31 is odd$"),
    ({"name": "a", "vehicles": [{"wheels": [{"spokes": True}]}]},
     r"^vehicles\[0\]\.wheels\[0\]\.spokes: True is not an integer; expected a whole number$"),
])
def test_errors_name_the_dotted_path(data, message):
    with pytest.raises(InputError, match=message):
        build(Fleet, data)


def test_scenario_error_is_the_loaders_error(tmp_path):
    """Every ``except ScenarioError`` in marc catches what the generic loader raises."""
    assert ScenarioError is InputError
    with pytest.raises(ScenarioError, match="the top level is not a mapping"):
        path = tmp_path / "f.yaml"
        path.write_text("- a list\n")
        read_yaml_mapping(path)


def test_schema_table_walks_lists_and_tagged_unions():
    rows = schema_text(Fleet).splitlines()
    assert rows[2:] == [
        "| `name` | str | required |  | the fleet's name |",
        "| `vehicles` | list | [] | | the vehicles |",
        "| `vehicles[kind=car].kind` | car | 'car' |  | vehicle kind |",
        "| `vehicles[kind=car].wheels` | list | [] | | its wheels |",
        "| `vehicles[kind=car].wheels[].radius` | float | 0.3 | m | radius (positive) "
        "(0.01 .. 2) |",
        "| `vehicles[kind=car].wheels[].spokes` | int | 32 |  | spokes (even) |",
        "| `vehicles[kind=boat].kind` | boat | 'boat' |  | vehicle kind |",
        "| `vehicles[kind=boat].sail` | bool | False |  | has a sail |",
        "| `notes` | list of str | [] |  | filled in by the caller |",
        "| `size` | int or null | None |  | how many (nonnegative) |",
    ]


@dataclass(frozen=True)
class _Delay:
    samples: Literal[0, 1] = 0


def test_a_choice_of_integers_takes_an_integral_float_as_int_does():
    """1.0 for Literal[0, 1] as for an int field (a study's mixed column, --set x=1.0)."""
    assert build(_Delay, {"samples": 1.0}).samples == 1
    assert type(build(_Delay, {"samples": 1.0}).samples) is int
    with pytest.raises(InputError, match=r"^samples: 0.5 is not one of 0, 1$"):
        build(_Delay, {"samples": 0.5})
    with pytest.raises(InputError, match=r"^samples: True is not one of 0, 1$"):
        build(_Delay, {"samples": True})


def test_an_empty_file_says_so(tmp_path):
    """Before: an empty study or scenario file said 'name: missing'."""
    (tmp_path / "e.yaml").write_text("# nothing yet\n")
    with pytest.raises(InputError, match=r"e\.yaml: is empty \(or only comments\); expected a "
                                         r"YAML mapping$"):
        read_yaml_mapping(tmp_path / "e.yaml")
