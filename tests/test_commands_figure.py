"""The commands figure (u, u_ff, u_fb, the torque limit, coupling and disturbance torques,
the controllers' own signals), titles that fit inside every figure marc draws, and one
distinct style per controller across every figure of a run, hash collisions included."""

from __future__ import annotations

import os
import re
import shutil
import textwrap
import zlib
from pathlib import Path

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_hex
from matplotlib.figure import Figure

import marc
from conftest import REPO
from marc.cli.main import main
from marc.plots import read_series, run_figures
from marc.plots.style import _OTHER, controller_styles
from marc.results import read_summary

USER = REPO / "tests" / "data" / "run_v0.3.0"


def _lines(ax) -> dict[str, np.ndarray]:
    return {ln.get_label(): ln.get_ydata() for ln in ax.get_lines()
            if not ln.get_label().startswith("_")}


def _figures(folder):
    summary = read_summary(folder / "summary.json")
    return summary, run_figures(summary, read_series(folder / "run.mcap", summary))


@pytest.fixture(scope="module")
def user_run(tmp_path_factory):
    """The fixture scenario (PID, IIa, a user controller with signals e and de) run today,
    with a torque limit the commands reach (2 x 8 mN m)."""
    root = tmp_path_factory.mktemp("c")
    for name in ("s.yaml", "my_ctrl.py"):
        shutil.copy(USER / name, root)
    marc.run(marc.load_scenario(root / "s.yaml", overrides={"plant.torque_limit": 0.008}),
             out=root / "run")
    return root / "run"


@pytest.mark.slow
def test_commands_has_a_panel_per_quantity(user_run):
    summary, figures = _figures(user_run)
    fig = figures["commands"]
    titles = [ax.get_title(loc="left") for ax in fig.axes]
    assert titles == ["(a) torque command applied", "(b) feedforward part of the command",
                      "(c) feedback part of the command",
                      "(d) signal e of Mine (its own unit)",
                      "(e) signal de of Mine (its own unit)"]
    assert [ax.get_ylabel() for ax in fig.axes[:3]] == [
        "$u$ [mN m]", "$u_{ff}$ [mN m]", "$u_{fb}$ [mN m]"]
    assert list(_lines(fig.axes[0])) == ["PID", "IIa", "Mine"]
    assert list(_lines(fig.axes[1])) == ["IIa"]          # PID and Mine report no u_ff
    assert list(_lines(fig.axes[3])) == ["Mine"]
    # the torque limit: two lines at +-u_max [mN m], which the commands reach, not cross
    limit = [ln.get_ydata()[0] for ln in fig.axes[0].get_lines()
             if ln.get_label() == "_torque_limit"]
    assert summary.torque_limit == pytest.approx(0.016)
    assert limit == [pytest.approx(16.0), pytest.approx(-16.0)]
    peak = max(np.max(np.abs(v)) for v in _lines(fig.axes[0]).values())
    assert 0.5 * 16.0 <= peak <= 16.0 * (1 + 2**-20)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend[:3] == ["PID", "IIa", "Mine"] and r"torque limit $\pm u_{max}$" in legend
    assert "coupling torque = 0: not drawn" in fig._suptitle.get_text()   # a symmetric bench


@pytest.mark.slow
def test_commands_draws_the_logs_values(user_run):
    """The curves are the log's u and u_fb (the figures decimate only beyond 2000 buckets)."""
    _, figures = _figures(user_run)
    stored = marc.read_run(user_run)
    ax_u, _, ax_fb = figures["commands"].axes[:3]
    for name, c in stored.controllers.items():
        np.testing.assert_allclose(_lines(ax_u)[name], 1e3 * c.u)
        if name != "Mine":
            np.testing.assert_allclose(_lines(ax_fb)[name], 1e3 * c.u_fb)


def test_a_disturbance_and_a_far_limit(tmp_path):
    sc = marc.load_scenario(REPO / "scenarios" / "pid_bench.yaml", overrides={
        "duration": 0.2, "plant.disturbances": [{"kind": "step", "side": 1, "time": 0.1,
                                                 "amplitude": 0.05}]})
    marc.run(sc, out=tmp_path / "r")
    _, figures = _figures(tmp_path / "r")
    axes = figures["commands"].axes
    titles = [ax.get_title(loc="left") for ax in axes]
    assert titles[-1].endswith("external disturbance torque")
    assert titles[0] == r"(a) torque command applied (limit $\pm$30.5 N m)"
    d = _lines(axes[-1])["PID"]
    assert d[0] == 0 and d[-1] == pytest.approx(50.0)       # mN m


def _title_texts(fig: Figure) -> list:
    texts = [t for t in (fig._suptitle, fig._supxlabel, fig._supylabel) if t is not None]
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title]
    return [t for t in texts if t.get_text() and t.get_visible()]


@pytest.mark.slow
def test_every_title_of_every_figure_fits_inside_it(tmp_path, monkeypatch):
    """Every figure marc writes (run figures with a user controller's signals, a study's
    variants and its figure, compare, sweep, frf's Bode plot) is drawn once more and each
    title's text extent must lie inside the canvas."""
    checked: list[str] = []
    cut: list[str] = []
    def checking(fig, fname, *args, **kwargs):
        # marc saves through a temporary file .NAME.XXXX.tmp opened beside NAME
        name = getattr(fname, "name", fname)
        if isinstance(name, int):                                 # os.fdopen's file
            name = os.readlink(f"/proc/self/fd/{name}")
        path = Path(str(name))
        staged = re.match(r"^\.(.+)\.[^.]+\.tmp$", path.name)
        fname = path.parent / staged.group(1) if staged else path
        if str(fname).endswith(".png"):
            canvas = FigureCanvasAgg(fig)
            canvas.draw()
            width, height = fig.bbox.width, fig.bbox.height
            for text in _title_texts(fig):
                box = text.get_window_extent(canvas.get_renderer())
                if box.x0 < -0.5 or box.x1 > width + 0.5 or box.y0 < -0.5 or box.y1 > height + 0.5:
                    cut.append(f"{fname}: {text.get_text()!r} spans x {box.x0:.0f}..{box.x1:.0f}"
                               f" of {width:.0f}")
            checked.append(str(fname))
        # nothing is written: what is drawn is checked on the canvas, and PNGs at 300 dpi
        # and SVGs cost most of this test's time (tests/test_figures.py writes them)

    monkeypatch.setattr(Figure, "savefig", checking)
    for name in ("s.yaml", "my_ctrl.py"):
        shutil.copy(USER / name, tmp_path)
    (tmp_path / "sweep.yaml").write_text(textwrap.dedent("""\
        name: sw
        base: s.yaml
        axes: {plant.coulomb: [0.0, 0.01]}
        """))
    commands = [
        ["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "user"), "--plot"],
        # long controller and signal names (the fixture's "Mine" and "e" fit anywhere)
        ["run", str(REPO / "examples" / "gravity_pid.yaml"), "--set", "duration=0.1",
         "--out", str(tmp_path / "gravity"), "--plot"],
        ["run", str(REPO / "scenarios" / "friction_study.yaml"), "--set", "duration=0.1",
         "--out", str(tmp_path / "fs"), "--plot"],
        ["compare", str(REPO / "scenarios" / "pid_bench.yaml"), "--set", "duration=0.1",
         "--out", str(tmp_path / "cmp")],
        ["sweep", str(tmp_path / "sweep.yaml"), "--out", str(tmp_path / "sw"), "--workers",
         "1"],
        ["frf", str(REPO / "scenarios" / "paper_hardware.yaml"), "--plant", "ideal",
         "--band", "5", "20", "--points-per-decade", "3", "--periods", "1",
         "--controller", "PID", "--out", str(tmp_path / "frf")],
    ]
    for args in commands:
        assert main(args) in (0, 1), args
    names = {p.rsplit("/", 1)[-1] for p in checked}
    assert {"commands.png", "errors.png", "estimates.png", "pe.png", "trajectory.png",
            "study.png", "compare.png", "sweep.png"} <= names, names
    assert any(n.startswith("frf") for n in names), names
    assert sum("/fs/coulomb_" in p for p in checked) >= 5 * 4         # every variant's
    assert str(tmp_path / "gravity" / "commands.png") in checked
    assert not cut, "\n".join(cut)


def _colliding(n: int) -> list[str]:
    """``n`` controller names whose CRC-32 picks the same style of the 12 others."""
    out = []
    i = 0
    while len(out) < n:
        name = f"C{i}"
        if zlib.crc32(name.encode()) % len(_OTHER) == 0:
            out.append(name)
        i += 1
    return out


@pytest.mark.slow
def test_colliding_names_get_distinct_styles_in_every_figure(tmp_path):
    names = _colliding(3)
    styles = controller_styles(["PID", *names])
    assert len({(s.color, s.linestyle) for s in styles.values()}) == 4
    controllers = [{"name": "PID", "kind": "pid"}] + [
        {"name": n, "kind": "pid", "pole": 20.0 + 5 * i} for i, n in enumerate(names)]
    sc = marc.load_scenario(REPO / "scenarios" / "pid_ideal.yaml",
                            overrides={"duration": 0.2, "controllers": controllers})
    marc.run(sc, out=tmp_path / "r")
    _, figures = _figures(tmp_path / "r")
    seen: dict[str, set] = {}
    for fig in figures.values():
        for ax in fig.axes:
            for ln in ax.get_lines():
                if ln.get_label() in styles:
                    seen.setdefault(ln.get_label(), set()).add(
                        (to_hex(ln.get_color()), str(ln.get_linestyle())))
    assert set(seen) == {"PID", *names}
    assert all(len(v) == 1 for v in seen.values()), seen          # one style per controller
    assert len({next(iter(v)) for v in seen.values()}) == 4        # and all distinct
    from marc.view import colours
    assert colours(list(styles)) == {n: to_hex(s.color) for n, s in styles.items()}


def test_more_controllers_than_styles_still_differ():
    names = [f"user{i}" for i in range(30)]
    styles = controller_styles(names)
    keys = [(s.color, str(s.linestyle), s.marker) for s in styles.values()]
    assert len(set(keys)) == 30


def test_the_viewer_styles_by_every_controller_of_the_run(tmp_path):
    """A controller that stops at its first tick leaves no log; the viewer still gives the
    others the styles they have in the figures (the summary's names, not the log's)."""
    from marc.cli.file_commands import _run_names
    from marc.results import read_log
    from marc.view import colours
    first, second = _colliding(2)
    (tmp_path / "boom.py").write_text(textwrap.dedent("""\
        class Boom:
            def reset(self, context):
                pass

            def update(self, obs):
                raise RuntimeError("boom")
        """))
    (tmp_path / "s.yaml").write_text(textwrap.dedent(f"""\
        name: boom
        duration: 0.1
        plant: {{kind: ideal}}
        controllers:
          - {{name: PID, kind: pid}}
          - {{name: {first}, kind: python, entry: "boom.py:Boom"}}
          - {{name: {second}, kind: pid, pole: 25.0}}
        """))
    assert main(["run", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "r")]) == 1
    logged = list(read_log(tmp_path / "r" / "run.mcap"))
    assert logged == ["PID", second]                       # the first stopped at t = 0
    names = _run_names(tmp_path / "r", logged)
    assert names == ["PID", first, second]
    styles = controller_styles(names)
    assert colours(names)[second] == to_hex(styles[second].color)
    _, figures = _figures(tmp_path / "r")
    drawn = {to_hex(ln.get_color()) for fig in figures.values() for ax in fig.axes
             for ln in ax.get_lines() if ln.get_label() == second}
    assert drawn == {to_hex(styles[second].color)}
    assert colours(logged)[second] != colours(names)[second]      # what the viewer did before
