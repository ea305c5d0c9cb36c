"""Sweeps: points, failures recorded, resuming, and the same table from 1 or 2 local
workers and from a Dask LocalCluster."""

from __future__ import annotations

import csv
import subprocess
import sys
import textwrap

import pytest

from conftest import REPO
from marc.scenario import ScenarioError
from marc.sweep import load_sweep, run_sweep

BASE = textwrap.dedent("""\
    name: base
    duration: 0.4
    plant: {kind: bench, encoder: {noise: 1e-5}}
    controllers:
      - {name: PID, kind: pid}
      - {name: Ia, kind: marc, adaptive: true}
    """)


def _sweep(tmp_path, body: str):
    (tmp_path / "base.yaml").write_text(BASE)
    path = tmp_path / "sweep.yaml"
    path.write_text("name: s\nbase: base.yaml\n" + textwrap.dedent(body))
    return load_sweep(path)


GRID = """\
axes:
  plant.coulomb: [0.0, 0.02]
  controllers.PID.pole: {start: 25.0, stop: 35.0, num: 3}
seeds: 2
"""


def _table(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_points_are_the_product_with_stable_ids(tmp_path):
    sweep = _sweep(tmp_path, GRID + "random: {samples: 2, seed: 3, ranges: {plant.D: [0.005, 0.02]}}\n")
    points = sweep.points()
    assert len(points) == 2 * 3 * 2 * 2
    assert len({p.id for p in points}) == len(points)
    assert [p.id for p in points] == [p.id for p in sweep.points()]
    assert all(0.005 <= p.values["plant.D"] <= 0.02 for p in points)


@pytest.mark.parametrize("body, message", [
    ("axes: {plant.J: 3}\n", r"^axes\.plant\.J: 3 is not a list of values"),
    ("axes: {plant.J: {start: 1, stop: 2, num: 0}}\n", r"^axes\.plant\.J\.num: 0 is not a positive"),
    ("axes: {plant.J: [-1.0]}\n", r"^plant\.J: -1\.0 kg m\^2 must be positive$"),
    ("controllers: [LQR]\n", r"^controllers: LQR not in the base scenario"),
    ("seeds: -2\n", r"^seeds: -2 is not a count"),
    ("axis: {}\n", r"^axis: unknown key"),
    ("random: {ranges: {plant.D: [0.2, 0.1]}}\n", r"^random\.ranges\.plant\.D: 0\.2 is not below"),
])
def test_bad_sweep_files_name_the_field(tmp_path, body, message):
    with pytest.raises(ScenarioError, match=message):
        _sweep(tmp_path, body)


def test_one_and_two_workers_and_dask_give_the_same_table(tmp_path):
    sweep = _sweep(tmp_path, GRID)
    one = run_sweep(sweep, tmp_path / "one", workers=1, progress=False)
    two = run_sweep(sweep, tmp_path / "two", workers=2, progress=False)
    dask = run_sweep(sweep, tmp_path / "dask", workers=2, dask="local", progress=False)
    assert len(one) == 2 * 3 * 2 * 2 and all(not r["error"] for r in one)
    assert _table(one) == _table(two) == _table(dask)
    with open(tmp_path / "dask" / "results.csv") as f:
        assert len(list(csv.DictReader(f))) == len(one)
    import pyarrow.parquet as pq
    assert pq.read_table(tmp_path / "two" / "results.parquet").num_rows == len(one)
    assert (tmp_path / "one" / "sweep.png").stat().st_size > 10_000


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    """J too small for the discs at one axis value: that point's rows carry the message."""
    sweep = _sweep(tmp_path, "axes:\n  plant.J: [20e-4, 3e-4]\n")
    rows = run_sweep(sweep, tmp_path / "out", workers=1, progress=False)
    bad = [r for r in rows if r["plant.J"] == 3e-4]
    good = [r for r in rows if r["plant.J"] == 20e-4]
    assert len(bad) == 2 and all("plant.J: 0.0003 kg m^2 is too small" in r["error"] for r in bad)
    assert len(good) == 2 and all(not r["error"] and r["rmsd"] > 0 for r in good)


def test_an_interrupted_sweep_resumes_where_it_stopped(tmp_path):
    sweep = _sweep(tmp_path, GRID)
    out = tmp_path / "out"

    def stop_after_five(done: int) -> None:
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, workers=1, progress=False, on_point=stop_after_five)
    assert len((out / "points.jsonl").read_text().splitlines()) == 5
    calls = []
    rows = run_sweep(sweep, out, workers=1, progress=False, on_point=calls.append)
    assert calls == list(range(6, 13))                       # only the 7 missing points ran
    fresh = run_sweep(sweep, tmp_path / "fresh", workers=1, progress=False)
    assert _table(rows) == _table(fresh)


def test_cli_sweep(tmp_path):
    _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.01]}\n")
    r = subprocess.run([sys.executable, "-m", "marc", "sweep", str(tmp_path / "sweep.yaml"),
                        "--out", str(tmp_path / "o"), "--workers", "2"],
                       capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "4 rows (0 failed)" in r.stdout and "2/2" in r.stderr       # tqdm's bar on stderr
    r = subprocess.run([sys.executable, "-m", "marc", "sweep", str(tmp_path / "sweep.yaml"),
                        "--workers", "0"], capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 2 and "--workers: 0 must be at least 1" in r.stderr


def test_dask_scheduler_address(tmp_path):
    """--dask ADDRESS: the runs go to an existing scheduler (here a LocalCluster's)."""
    from dask.distributed import LocalCluster
    sweep = _sweep(tmp_path, "axes: {plant.coulomb: [0.0, 0.02]}\n")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        remote = run_sweep(sweep, tmp_path / "remote", dask=cluster.scheduler_address,
                           progress=False)
    local = run_sweep(sweep, tmp_path / "local", workers=1, progress=False)
    assert _table(remote) == _table(local) and len(local) == 4
