"""marc export: CSV and Parquet files that re-read to the run's values within the log's
precision, units in a sidecar, one file per controller or one long table; bad input in one
line with nothing half-written; and a sweep that says when it writes no results.parquet."""

from __future__ import annotations

import json
import shutil
import textwrap

import numpy as np
import pandas as pd
import pytest

import marc
from conftest import REPO, marc_main
from marc.cli.main import main
from marc.results.log_format import SIGNIFICANT_BITS

USER = REPO / "tests" / "data" / "run_v0.3.0"

@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """marc.run's result of the fixture scenario (PID, IIa with Fc, a user controller with
    two signals) and its run folder."""
    root = tmp_path_factory.mktemp("x")
    for name in ("s.yaml", "my_ctrl.py"):
        shutil.copy(USER / name, root)
    return marc.run(root / "s.yaml", out=root / "run"), root / "run"


def test_csv_rereads_to_the_runs_values(fresh, tmp_path):
    result, run = fresh
    assert main(["export", str(run), "--out", str(tmp_path / "e")]) == 0
    names = sorted(p.name for p in (tmp_path / "e").iterdir())
    assert names == ["IIa.csv", "IIa.estimator.csv", "Mine.csv", "PID.csv", "units.json"]
    stored = marc.read_run(run)
    for name, exact in result.controllers.items():
        df = pd.read_csv(tmp_path / "e" / f"{name}.csv", index_col="t")
        # the log's values exactly (floats written as repr) ...
        pd.testing.assert_frame_equal(df, stored.controllers[name].frames["ticks"],
                                      check_exact=True, check_freq=False)
        # ... which are marc.run's to the log's stated precision
        np.testing.assert_allclose(df["theta1"], exact.theta1, rtol=2.0**-SIGNIFICANT_BITS,
                                   atol=2.0**-50)
        np.testing.assert_allclose(df["error"], exact.tracking_error,
                                   rtol=2.0**-SIGNIFICANT_BITS, atol=2.0**-50)
        np.testing.assert_allclose(df.index, exact.t, rtol=1e-12)
    est = pd.read_csv(tmp_path / "e" / "IIa.estimator.csv", index_col="t")
    assert list(est.columns) == ["J", "D", "U", "Fc", "kappa", "gate", "updated"]
    assert est["gate"].dtype == bool
    np.testing.assert_allclose(est["J"], result.controllers["IIa"].estimator["J"],
                               rtol=2.0**-SIGNIFICANT_BITS)
    mine = pd.read_csv(tmp_path / "e" / "Mine.csv", index_col="t")
    np.testing.assert_allclose(mine["signals.e"], result.controllers["Mine"].signals["e"],
                               rtol=2.0**-SIGNIFICANT_BITS, atol=2.0**-50)


def test_every_column_has_its_unit_in_the_sidecar(fresh, tmp_path):
    main(["export", str(fresh[1]), "--out", str(tmp_path / "e")])
    sidecar = json.loads((tmp_path / "e" / "units.json").read_text())
    assert sidecar["written_by"] == "marc export" and sidecar["complete"] is True
    assert "21 significant bits" in sidecar["precision"]
    for name, entry in sidecar["files"].items():
        header = (tmp_path / "e" / name).read_text().splitlines()[0].split(",")
        assert header[0] == entry["index"] == "t"
        assert set(header) == set(entry["units"]) == set(entry["meaning"])
    units = sidecar["files"]["PID.csv"]["units"]
    assert (units["t"], units["theta1"], units["omega_d"], units["u"]) == (
        "s", "rad", "rad/s", "N m")
    assert sidecar["files"]["IIa.estimator.csv"]["units"]["J"] == "kg m^2"


def test_long_table_and_controller_filter(fresh, tmp_path):
    result, run = fresh
    assert main(["export", str(run), "--long", "--controller", "Mine", "--controller", "PID",
                 "--out", str(tmp_path / "l")]) == 0
    assert sorted(p.name for p in (tmp_path / "l").iterdir()) == ["ticks.csv", "units.json"]
    df = pd.read_csv(tmp_path / "l" / "ticks.csv", index_col="t")
    assert list(df.columns[:2]) == ["controller", "theta_d"]
    assert list(df["controller"].unique()) == ["PID", "Mine"]       # the run's order
    assert len(df) == 2 * len(result.controllers["PID"].t)
    assert df["signals.e"][df["controller"] == "PID"].isna().all()


def test_parquet_rereads_exactly(fresh, tmp_path):
    assert main(["export", str(fresh[1]), "--format", "parquet", "--out",
                 str(tmp_path / "p")]) == 0
    stored = marc.read_run(fresh[1])
    df = pd.read_parquet(tmp_path / "p" / "IIa.parquet")
    pd.testing.assert_frame_equal(df, stored.controllers["IIa"].frames["ticks"],
                                  check_exact=True)
    assert df.attrs["units"]["u"] == "N m"                  # pandas keeps attrs in Parquet


def test_bad_input_is_one_line_and_leaves_nothing(fresh, tmp_path):
    (tmp_path / "notrun").mkdir()
    (tmp_path / "notrun" / "x.txt").write_text("")
    cases = [(["export", str(tmp_path / "notrun")], 2, "not a folder written by marc run"),
             (["export", str(tmp_path / "none")], 2, "no such run folder"),
             (["export", str(fresh[1]), "--controller", "X", "--out", str(tmp_path / "o")], 2,
              "no controller 'X' in this run (it has PID, IIa, Mine)"),
             (["export", str(fresh[1]), "--out", str(tmp_path / "notrun")], 2,
              "exists and is not a folder of marc export"),
             (["export", str(fresh[1]), "--out", str(tmp_path / "notrun" / "x.txt" / "o")], 1,
              "Not a directory")]
    for args, status, text in cases:
        r = marc_main(*args)
        assert r.returncode == status and r.stderr.count("\n") == 1, (args, r.stderr)
        assert r.stderr.startswith("marc: error: ") and text in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notrun"]     # nothing else
    assert [p.name for p in (tmp_path / "notrun").iterdir()] == ["x.txt"]


def test_a_second_export_replaces_the_first_whole(fresh, tmp_path):
    out = tmp_path / "e"
    assert main(["export", str(fresh[1]), "--out", str(out)]) == 0
    assert main(["export", str(fresh[1]), "--controller", "PID", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["PID.csv", "units.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e"]         # no stage left


def test_a_killed_run_exports_what_is_readable(tmp_path):
    sc = marc.load_scenario(REPO / "scenarios" / "pid_ideal.yaml", overrides={"duration": 1})
    marc.run(sc, out=tmp_path / "r")
    partial = tmp_path / ".r.partial-abcd"
    partial.mkdir()
    data = (tmp_path / "r" / "run.mcap").read_bytes()
    (partial / "run.mcap").write_bytes(data[:len(data) // 2])
    r = marc_main("export", str(partial), "--out", str(tmp_path / "e"))
    assert r.returncode == 1 and r.stderr.count("\n") == 1
    assert "the log has no footer" in r.stderr and "exported what is readable" in r.stderr
    df = pd.read_csv(tmp_path / "e" / "PID.csv", index_col="t")
    assert 0 < len(df) < 2500
    assert json.loads((tmp_path / "e" / "units.json").read_text())["complete"] is False


@pytest.mark.slow
def test_a_sweeps_parquet_holds_its_csv(tmp_path):
    """pyarrow is a dependency: a sweep writes results.parquet beside results.csv, the same
    rows and values, and says so."""
    (tmp_path / "base.yaml").write_text(textwrap.dedent("""\
        name: base
        duration: 0.05
        plant: {kind: ideal}
        controllers: [{name: PID, kind: pid}]
        """))
    (tmp_path / "sweep.yaml").write_text("name: s\nbase: base.yaml\n"
                                         "axes: {plant.coulomb: [0.0, 0.01]}\n")
    out = tmp_path / "o"
    r = marc_main("sweep", str(tmp_path / "sweep.yaml"), "--out", str(out), "--workers", "1")
    assert r.returncode == 0 and f"{out / 'results.parquet'}, " in r.stdout, r.stdout
    csv, parquet = pd.read_csv(out / "results.csv"), pd.read_parquet(out / "results.parquet")
    assert list(parquet.columns) == list(csv.columns) and len(parquet) == len(csv) == 2
    assert np.array_equal(parquet["rmsd"].to_numpy(float), csv["rmsd"].to_numpy(float))
