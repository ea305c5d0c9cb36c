"""The command line of issue 23: what --help, --version and schema import; the console
table (120 columns, a unit on every column, 0 for roundoff); --controller on run, check and
compare (the baseline kept, and said); plot and view of a compare folder name its runs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import REPO, SCENARIOS, marc_main
from marc.cli.main import main
from marc.cli.table import ROUNDOFF, WIDTH, _number

HEAVY = ("matplotlib", "meshcat", "dask", "distributed", "pandas", "pyarrow", "mujoco")

_PROBE = """
import sys, runpy
sys.argv = ["marc", *sys.argv[1:]]
try:
    runpy.run_module("marc", run_name="__main__")
except SystemExit:
    pass
print("MODULES", " ".join(sorted({m.split(".")[0] for m in sys.modules})), file=sys.stderr)
"""


@pytest.mark.parametrize("args", [["--version"], ["--help"], ["schema"], ["schema", "log"],
                                  ["export", "--help"]])
def test_quick_commands_import_no_heavy_module(args):
    """The modules `marc --version` and friends import (a child's sys.modules, not a
    clock; docs/reports/performance.md has the times)."""
    r = subprocess.run([sys.executable, "-c", _PROBE, *args], capture_output=True, text=True,
                       cwd=REPO, timeout=120)
    line = next(x for x in r.stderr.splitlines() if x.startswith("MODULES"))
    loaded = set(line.split()[1:])
    assert "marc" in loaded and r.stdout
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_a_run_of_the_s_curve_imports_no_scipy(tmp_path):
    """`marc run` of a PID on the S-curve needs NumPy and MuJoCo, not SciPy: scipy.signal
    (noise disturbances) and scipy.interpolate (CSV tables) load only for those inputs;
    eagerly they cost each run 0.7 s of start-up (docs/reports/performance.md)."""
    (tmp_path / "s.yaml").write_text("name: s\nduration: 0.1\ncontrollers: [{name: PID}]\n")
    # the run itself, in the probe's process (python -m marc would run it in a child)
    probe = _PROBE.replace('runpy.run_module("marc", run_name="__main__")',
                           'from marc.cli.main import main; main(sys.argv[1:])')
    r = subprocess.run([sys.executable, "-c", probe, "run", str(tmp_path / "s.yaml"), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, cwd=REPO,
                       timeout=120)
    loaded = set(next(x for x in r.stderr.splitlines() if x.startswith("MODULES")).split())
    assert (tmp_path / "o" / "summary.json").is_file(), r.stderr
    assert "mujoco" in loaded and "scipy" not in loaded


@pytest.mark.slow
def test_the_probe_sees_a_heavy_import():
    """The probe above can fail: `marc plot --help` is fine, but importing marc.plots is
    seen."""
    code = _PROBE.replace('runpy.run_module("marc", run_name="__main__")',
                          'import marc.plots')
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=REPO, timeout=120)
    assert "matplotlib" in r.stderr.split("MODULES")[1].split()


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    """The console output of `marc run` of every shipped scenario for 0.2 s."""
    out = {}
    for path in SCENARIOS:
        folder = tmp_path_factory.mktemp(path.stem)
        r = marc_main("run", path, "--set", "duration=0.2", "--out", folder / "r")
        out[path.stem] = r.stdout
    return out


def test_the_table_fits_120_columns_with_units(tables):
    assert set(tables) == {p.stem for p in SCENARIOS}
    for name, text in tables.items():
        lines = text.splitlines()
        table = [line for line in lines if not line.startswith("wrote ")]   # names a path
        assert all(len(line) <= WIDTH for line in table), (name, max(map(len, table)))
        heads = [i for i, line in enumerate(lines) if line.startswith("controller ")]
        assert heads, (name, text)
        for i in heads:
            names, units = lines[i].split(), lines[i + 1].split()
            assert all(u.startswith("[") or u.startswith("/") or u == "rms" for u in units)
            # as many unit cells as name cells (a unit may span two words: "/PID [-]")
            assert lines[i + 1].count("[") == len(names) - 1 - names.count("|e|"), name


def test_roundoff_prints_as_zero(tables):
    assert ROUNDOFF == 2.0**-50
    assert _number(1.48e-24, 1e6) == "0" and _number(0.0) == "0"
    assert _number(3.2e-12, 1e3) == "3.200e-09" and _number(None) == "-"
    row = next(line for line in tables["table3_bench"].splitlines()
               if line.startswith("PID "))
    assert "e-2" not in row and row.split()[-2] == "0"       # the symmetric bench's twist


def test_controller_keeps_the_baseline_and_says_so(tmp_path, capsys):
    sc = REPO / "scenarios" / "table3_bench.yaml"
    assert main(["run", str(sc), "--set", "duration=0.1", "--controller", "II",
                 "--out", str(tmp_path / "r")]) == 0
    captured = capsys.readouterr()
    assert ("--controller: running PID, II (the baseline PID is kept: the ratios are taken "
            "against it)") in captured.err
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert list(summary["controllers"]) == ["PID", "II"] and summary["baseline"] == "PID"
    assert main(["check", str(sc), "--set", "duration=0.1", "--controller", "I"]) == 0
    out = capsys.readouterr()
    assert "expectation(s) on the other controllers not checked" in out.err
    assert "I.rmsd / PID.rmsd" in out.out and "II-adaptive" not in out.out
    assert main(["compare", str(sc), "--set", "duration=0.05", "--controller", "PID",
                 "--out", str(tmp_path / "c")]) == 0
    capsys.readouterr()
    compare = json.loads((tmp_path / "c" / "compare.json").read_text())
    assert "I-adaptive" not in json.dumps(compare) and "PID" in json.dumps(compare)


def test_an_unknown_controller_is_one_line_and_runs_nothing(tmp_path):
    r = marc_main("run", REPO / "scenarios" / "pid_ideal.yaml", "--controller", "nope",
                  "--out", tmp_path / "r")
    assert r.returncode == 2 and r.stderr == (
        "marc: error: --controller: 'nope' is not a controller of pid_ideal (it has PID)\n")
    assert not (tmp_path / "r").exists()


def test_plot_and_view_of_a_compare_folder_name_its_runs(tmp_path):
    out = tmp_path / "cmp"
    assert main(["compare", str(REPO / "scenarios" / "pid_ideal.yaml"), "--set",
                 "duration=0.05", "--out", str(out)]) == 0
    for args in (["plot", str(out)], ["view", str(out), "--html", str(tmp_path / "v.html")]):
        r = marc_main(*args)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert f"give one of its runs: {out / 'bench'}, {out / 'ideal'}" in r.stderr
    assert not (tmp_path / "v.html").exists()
