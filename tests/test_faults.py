"""Faults as plant options: encoder dropout, load change, saturation; atomic summary."""

from __future__ import annotations

import json

import pytest

from conftest import bench, ideal, make_scenario, run
from marc.config import Encoder as EncoderConfig
from marc.config import LoadChange, PlantConfig
from marc.sim.encoder import Encoder
from marc.system.files import write_json_atomic


def test_encoder_dropout_holds_the_last_good_sample():
    enc = Encoder(0, 0.0, 0, dropout=(3, 6))
    readings = [enc.read(float(k)) for k in range(8)]
    assert readings == [0.0, 1.0, 2.0, 2.0, 2.0, 2.0, 6.0, 7.0]
    enc.reset()
    assert [enc.read(float(k)) for k in range(4)] == [0.0, 1.0, 2.0, 2.0]


@pytest.mark.parametrize("kind", ["bench", "ideal"])
def test_load_change_jumps_j_and_u_at_its_time_and_reset_undoes_it(kind):
    cfg = PlantConfig(kind=kind, coulomb=0.0, load_change=LoadChange(time=0.01, J_factor=1.3,
                                                                      U_factor=1.5),
                      encoder=EncoderConfig(0, 0.0))
    plant = bench(cfg, 4e-4) if kind == "bench" else ideal(cfg, 4e-4)
    plant.reset(0.4)
    before = []
    for _ in range(25):                                     # to t = 0.01 s
        plant.step(0.0)
        before.append(plant.angles()[0])
    assert plant.params.J == pytest.approx(20e-4) and plant.params.U == pytest.approx(0.1)
    plant.step(0.0)
    assert plant.params.J == pytest.approx(26e-4, rel=1e-9)
    assert plant.params.U == pytest.approx(0.15, rel=1e-9)
    assert abs(plant.angles()[0] - before[-1]) < 1e-4       # the state goes on, continuously
    plant.reset(0.0)
    assert plant.params.J == pytest.approx(20e-4) and plant.params.U == pytest.approx(0.1)


def test_saturation_share_counts_ticks_at_the_limit():
    sc = make_scenario(duration=2.0, plant={"torque_limit": 0.052})
    r = run(sc).controllers["PID"]
    assert 0.05 < r.saturation_share < 0.5
    assert run(make_scenario(duration=2.0)).controllers["PID"].saturation_share == 0.0


def test_summary_is_written_atomically(tmp_path):
    """A failing write leaves the previous summary whole and no temporary file behind."""
    path = tmp_path / "summary.json"
    write_json_atomic(path, {"a": 1})
    with pytest.raises(TypeError):
        write_json_atomic(path, {"a": object()})             # not JSON: fails mid-write
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
