"""The Foxglove layout beside each run.mcap: every message path in it names a topic and a
repeated field of the log's schemas, and decodes (with the mcap package, as Foxglove reads
the file) to the run's values; a panel per controller and quantity."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import marc
from conftest import REPO
from marc.results.foxglove_layout import LAYOUT_FILE, layout, message_paths

_PATH = re.compile(r"^(?P<topic>/[^.]+)\.(?P<field>\w+)\[:\]$")


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("fx") / "run"
    sc = marc.load_scenario(REPO / "scenarios" / "table3_bench.yaml", overrides={"duration": 0.3})
    return marc.run(sc, out=out), out


def _schemas(path) -> dict[str, set[str]]:
    """Topic -> its message's repeated fields, from the log's own schemas."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    out = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        files = descriptor_pb2.FileDescriptorSet.FromString(schema.data).file
        message = next(m for fd in files for m in fd.message_type
                       if f"{fd.package}.{m.name}" == schema.name)
        out[channel.topic] = {f.name for f in message.field
                              if f.label == descriptor_pb2.FieldDescriptorProto.LABEL_REPEATED}
    return out


def test_every_path_is_in_the_logs_schemas_and_decodes(run_folder):
    result, out = run_folder
    data = json.loads((out / LAYOUT_FILE).read_text())
    schemas = _schemas(out / "run.mcap")
    paths = message_paths(data)
    assert len(paths) == 2 * 2 * len(result.controllers)          # y and x of two panels each
    wanted: dict[str, set[str]] = {}
    for p in paths:
        m = _PATH.match(p)
        assert m, p
        assert m["topic"] in schemas, p
        assert m["field"] in schemas[m["topic"]], (p, sorted(schemas[m["topic"]]))
        wanted.setdefault(m["topic"], set()).add(m["field"])
    decoded: dict[tuple[str, str], list] = {}
    with open(out / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, message in reader.iter_decoded_messages(topics=list(wanted)):
            for field in wanted[channel.topic]:
                decoded.setdefault((channel.topic, field), []).extend(getattr(message, field))
    for name, c in result.controllers.items():
        t = np.array(decoded[(f"/{name}/ticks", "t_ns")]) * 1e-9
        np.testing.assert_allclose(t, c.t, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(decoded[(f"/{name}/ticks", "error")], c.tracking_error,
                                   rtol=2.0**-21, atol=2.0**-50)
        np.testing.assert_allclose(decoded[(f"/{name}/ticks", "u")], c.u, rtol=2.0**-21,
                                   atol=2.0**-50)


def test_a_panel_per_controller_and_quantity_in_a_mosaic():
    data = layout(["PID", "A", "B"])
    assert list(data) == ["configById", "globalVariables", "userNodes", "playbackConfig",
                          "layout"]
    panels = data["configById"]
    assert len(panels) == 6 and all(k.startswith("Plot!") for k in panels)
    assert all(p["xAxisVal"] == "custom" for p in panels.values())
    for p in panels.values():              # x from the same message as y
        assert p["paths"][0]["value"].split(".")[0] == p["xAxisPath"]["value"].split(".")[0]

    def leaves(node) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(
            node["second"])

    assert sorted(leaves(data["layout"])) == sorted(panels)
