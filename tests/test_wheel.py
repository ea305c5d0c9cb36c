"""The distribution: a wheel and an sdist named marc-tilting-table (the import name stays
marc); the wheel, installed in a fresh virtual environment, runs a scenario from any
folder. Slow (builds with their own setuptools): marked ``slow``."""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import tarfile
import tomllib
import venv
import zipfile

import pytest

from conftest import REPO

DIST = "marc-tilting-table"
"""The name on the package index (`pip index versions marc-tilting-table` found none when it
was chosen; `marc` there is an unrelated Markov chain generator)."""


def test_the_distribution_has_its_own_name():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["name"] == DIST and project["scripts"] == {"marc": "marc.__main__:main"}
    readme = (REPO / "README.md").read_text()
    assert "pip install ." in readme and "pip install marc\n" not in readme


@pytest.mark.slow
def test_the_wheel_installs_in_a_fresh_venv_and_runs(tmp_path):
    src = tmp_path / "src"
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO,
                           capture_output=True, text=True, check=True).stdout.split()
    for name in files:             # what the wheel is built from (no build/ left in the checkout)
        if not (name.startswith(("marc/", "models/")) or name in ("pyproject.toml",
                                                                  "README.md")):
            continue
        target = src / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes((REPO / name).read_bytes())
    dist = tmp_path / "dist"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(dist), str(src)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    wheel = next(dist.glob("marc_tilting_table-*-py3-none-any.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "marc/__init__.py" in names and "marc/models/bench.xml" in names
    clean = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}   # not this checkout
    env = tmp_path / "venv"
    venv.create(env, with_pip=True)
    py = env / "bin" / "python"
    # its dependencies from this interpreter's site-packages (no download), marc from the
    # wheel: a .pth line adds the folder without running its .pth files (an editable marc)
    site = subprocess.run([str(py), "-c", "import site; print(site.getsitepackages()[0])"],
                          capture_output=True, text=True, check=True, env=clean).stdout.strip()
    (env / "lib" / site.split("/lib/", 1)[1] / "zz_deps.pth").write_text(
        sysconfig.get_paths()["purelib"] + "\n")
    # --ignore-installed: a non-editable marc among those dependencies (CI's .venv) would
    # otherwise count as installed already, and the wheel would not be installed at all
    r = subprocess.run([str(py), "-m", "pip", "install", "--no-deps", "--ignore-installed",
                        "-q", str(wheel)],
                       capture_output=True, text=True, timeout=300, env=clean)
    assert r.returncode == 0, r.stderr
    # the sdist, by the build backend pyproject.toml names, in the fresh venv
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "setuptools>=77"],
                       capture_output=True, text=True, timeout=300, env=clean)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(py), "-c", "import sys; from setuptools import build_meta as b; "
                        "print(b.build_sdist(sys.argv[1]))", str(dist)], cwd=src,
                       capture_output=True, text=True, timeout=300, env=clean)
    assert r.returncode == 0, r.stderr
    with tarfile.open(dist / r.stdout.split()[-1]) as sdist:
        members = sdist.getnames()
    assert any(m.endswith("/marc/api.py") for m in members)
    assert any(m.endswith("/models/bench.xml") for m in members)
    work = tmp_path / "elsewhere"
    work.mkdir()
    probe = ("import importlib.metadata as m, marc; "
             f"print(m.version('{DIST}'), marc.__version__, marc.__file__)")
    r = subprocess.run([str(py), "-c", probe], capture_output=True, text=True, cwd=work,
                       timeout=120, env=clean)
    version, own, path = r.stdout.split()
    assert version == own and path.startswith(str(env)), r.stdout + r.stderr
    scenario = REPO / "scenarios" / "pid_ideal.yaml"
    r = subprocess.run([str(env / "bin" / "marc"), "run", str(scenario), "--set",
                        "duration=0.05", "--out", str(work / "r")], capture_output=True,
                       text=True, cwd=work, timeout=300, env=clean)
    assert r.returncode == 0, r.stderr
    assert (work / "r" / "run.mcap").is_file() and (work / "r" / "foxglove_layout.json").is_file()
