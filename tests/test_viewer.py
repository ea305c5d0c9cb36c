"""meshcat viewer: geometry from the compiled model, replay, static HTML, live view, and a
real browser rendering the shared HTML."""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import sys
from types import SimpleNamespace
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, make_scenario
from marc.plant import model_path
from marc.runner import run
from marc.viewer import LiveView, SceneModel, Viewer, load_run


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    run(make_scenario(duration=0.6, controllers=[{"name": "PID"}, {"name": "I", "kind": "marc"}]),
        out)
    return out


def _disc_radius(scene: SceneModel) -> float:
    geom = next(g for g in scene.geoms if g.is_disc1)
    shape, _ = scene.geometry(geom)
    v = shape.vertices.astype(float) @ geom.local[:3, :3].T + geom.local[:3, 3]
    return float(np.max(np.hypot(v[:, 1], v[:, 2])))


def test_geometry_follows_the_mjcf(tmp_path):
    """Scale the disc mesh in a copy of the model: the viewer's disc follows."""
    assert _disc_radius(SceneModel()) == pytest.approx(0.05, rel=1e-6)
    for name in ("bench.xml", "scene.xml"):
        shutil.copy(model_path(name), tmp_path / name)
    text = (tmp_path / "bench.xml").read_text()
    text = text.replace('<mesh name="half_disc" vertex=', '<mesh name="half_disc" scale="1 1.6 1.6" vertex=')
    (tmp_path / "bench.xml").write_text(text)
    assert _disc_radius(SceneModel(tmp_path / "scene.xml")) == pytest.approx(0.08, rel=1e-6)


def test_poses_come_from_mujoco_kinematics():
    """Disc 1 drawn at the pose the viewer gives for theta: its centroid hangs at angle
    theta about the axis (y = 0, z = 0.15 m), as MuJoCo puts the disc."""
    from marc.viewer import _matrix
    scene = SceneModel()
    geom = next(g for g in scene.geoms if g.is_disc1)
    shape, _ = scene.geometry(geom)
    for theta in (0.0, 0.7, -1.2):
        world = _matrix(*scene.poses(theta, theta)[scene.ghost_group]) @ geom.local
        c = (shape.vertices.astype(float) @ world[:3, :3].T + world[:3, 3]).mean(axis=0)
        assert np.arctan2(c[1], 0.15 - c[2]) == pytest.approx(theta, abs=1e-6)


def test_static_html_is_self_contained_with_the_animation(logged, tmp_path):
    r = subprocess.run([sys.executable, "-m", "marc", "view", str(logged), "--html",
                        str(tmp_path / "run.html"), "--speed", "2", "--twist-gain", "50"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "run.html").read_text()
    assert 200_000 < len(page) < 3_000_000
    assert not re.search(r"<script[^>]+src=", page)            # nothing fetched: works offline
    assert "set_animation" in page or "animations" in page or "MeshCat.Viewer" in page
    assert "twist x50" in page and "marc-legend" in page


def test_view_rejects_unknown_controller(logged):
    r = subprocess.run([sys.executable, "-m", "marc", "view", str(logged), "--controller", "X"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 2 and "X not in the log" in r.stderr


def test_live_view_is_throttled(logged):
    log, _ = load_run(logged)
    viewer = Viewer(["PID"])
    try:
        chunk = SimpleNamespace(**{k: log["PID"][k][:250] for k in ("theta1", "theta2", "theta_d")})
        eager, lazy = LiveView(viewer, rate=1e9), LiveView(viewer, rate=1e-6)
        for _ in range(10):
            eager.write("PID", chunk)
            lazy.write("PID", chunk)
        assert eager.updates == 10 and lazy.updates == 1
    finally:
        viewer.close()
    assert viewer.server.proc.poll() is not None                  # server stopped


def _screenshot(html_path, png_path, tmp_path) -> np.ndarray:
    from PIL import Image
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    assert chromium, "Chromium is needed for this test: .ci/run installs the Debian package"
    subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                    "--disable-background-networking", "--no-first-run",
                    "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={tmp_path / 'chromium-profile'}", "--window-size=1000,700",
                    "--virtual-time-budget=1500", f"--screenshot={png_path}",
                    html_path.as_uri()], capture_output=True, timeout=120, check=True)
    return np.asarray(Image.open(png_path).convert("RGB")).astype(int)


def _disc_pixels(img: np.ndarray) -> int:
    """Pixels of the discs' orange (material "disc", rgba 0.80 0.45 0.10), any shading."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((r > 90) & (r > g + 25) & (g > b + 15)))


@pytest.mark.browser
def test_shared_html_renders_the_bench_in_a_real_browser(logged, tmp_path):
    """Headless Chromium opens the HTML offline; the discs are on the canvas. An empty scene
    from the same viewer has none of their colour (the check can fail)."""
    page = tmp_path / "run.html"
    subprocess.run([sys.executable, "-m", "marc", "view", str(logged), "--html", str(page),
                    "--controller", "PID"], check=True, capture_output=True, cwd=REPO,
                   timeout=300)
    img = _screenshot(page, tmp_path / "run.png", tmp_path)
    assert img.std() > 10                                      # not a blank canvas
    assert _disc_pixels(img) > 300
    empty = Viewer([])
    try:
        (tmp_path / "empty.html").write_text(empty.static_html("empty", "empty"))
    finally:
        empty.close()
    assert _disc_pixels(_screenshot(tmp_path / "empty.html", tmp_path / "empty.png", tmp_path)) < 20


# --- The meshcat server: loopback only, and gone with marc (issue 11) -------------------

def _listening() -> dict[int, tuple[str, int]]:
    """Listening TCP sockets of this network namespace: inode -> (address, port), read from
    /proc/net/tcp and /proc/net/tcp6 as the kernel reports them."""
    import ipaddress
    found = {}
    for name, width in (("tcp", 4), ("tcp6", 16)):
        for line in Path(f"/proc/net/{name}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] != "0A":                                  # TCP_LISTEN
                continue
            hex_addr, hex_port = fields[1].split(":")
            raw = bytes.fromhex(hex_addr)
            # The kernel prints the address as 32-bit words in host (little-endian) order.
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, width, 4))
            found[int(fields[9])] = (str(ipaddress.ip_address(raw)), int(hex_port, 16))
    return found


def _socket_inodes(pid: int) -> set[int]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:                                          # closed meanwhile
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[8:-1]))
    return inodes


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:                                # field 4: ppid
            kids.append(int(stat.parent.name))
    return kids


def _alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting for a reaper that may never come)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


class _Serving:
    """``marc view RUN`` in a pseudo-terminal, so it serves until it is stopped."""

    def __init__(self, run_dir, *args: str) -> None:
        import pty
        master, slave = pty.openpty()
        self.proc = subprocess.Popen([sys.executable, "-m", "marc", "view", str(run_dir), *args],
                                     stdin=subprocess.DEVNULL, stdout=slave,
                                     stderr=subprocess.PIPE, cwd=REPO)
        os.close(slave)
        self.master = master
        text, deadline = b"", time.monotonic() + 120
        while b"press Ctrl-C" not in text:
            assert time.monotonic() < deadline and self.proc.poll() is None, \
                (text, self.proc.poll())
            ready, _, _ = select.select([master], [], [], 1.0)
            if ready:
                text += os.read(master, 4096)
        self.url = re.search(rb"serving the replay at (\S+)", text).group(1).decode()
        self.server = _children(self.proc.pid)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self.proc.stderr.close()
        os.close(self.master)


@pytest.mark.parametrize("host", ["127.0.0.1", "::1"])
def test_viewer_listens_on_loopback_only(logged, host):
    """Every listening socket of a serving ``marc view`` and of its server child is bound to
    the loopback address asked for (ZMQ on 127.0.0.1), as /proc/net reports them."""
    view = _Serving(logged, "--host", host)
    try:
        assert len(view.server) == 1
        listening = _listening()
        bound = [listening[i] for pid in (view.proc.pid, *view.server)
                 for i in _socket_inodes(pid) if i in listening]
        web_port = int(view.url.rsplit(":", 1)[1].split("/")[0])
        assert (host, web_port) in bound                          # the page the URL names
        assert any(addr == "127.0.0.1" and port != web_port for addr, port in bound)  # ZMQ
        assert {addr for addr, _ in bound} <= {"127.0.0.1", "::1"}, bound
        assert len([b for b in bound if b[1] == web_port]) == 1  # not also on 0.0.0.0 or ::
    finally:
        view.close()


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGHUP])
def test_server_dies_with_marc_view(logged, sig):
    """Kill ``marc view`` (even with SIGKILL, which runs no cleanup): within a few seconds
    its server child is gone and its listening sockets with it. (The sockets are compared
    by inode: on a shared machine another program may listen on a freed port at once.)"""
    view = _Serving(logged)
    try:
        (server,) = view.server
        sockets = _socket_inodes(server) & set(_listening())
        assert len(sockets) == 2                                 # web and ZMQ
        view.proc.send_signal(sig)
        view.proc.wait(timeout=30)
        deadline = time.monotonic() + 5              # (a dying process's threads close its
        while (_alive(server) or sockets & set(_listening())) and time.monotonic() < deadline:
            time.sleep(0.05)                         # files after its leader shows "Z")
        assert not _alive(server), f"server {server} outlived marc view ({sig.name})"
        assert not sockets & set(_listening()), "its sockets still listen"
    finally:
        view.close()


def test_viewer_refuses_a_host_that_is_not_loopback(logged):
    with pytest.raises(ValueError, match="loopback only"):
        Viewer(["PID"], host="0.0.0.0")
    r = subprocess.run([sys.executable, "-m", "marc", "view", str(logged), "--host", "0.0.0.0"],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 2 and "invalid choice" in r.stderr


# --- Long runs: read only the ticks a replay shows; bounded keyframes (issue 11) ------

def test_a_replay_reads_only_the_ticks_it_shows(logged):
    """load_run at a speed, streaming chunk by chunk, keeps exactly the ticks the frames
    show (frame j: the first tick with floor(t / period) >= j, computed here on the whole
    log), and nothing else; they differ from 'the first tick >= j * period' only where a
    tick falls on a frame time to rounding."""
    from marc.log import read_log
    from marc.viewer import FPS, keyframes
    full = read_log(logged / "run.mcap")
    for speed in (0.1, 0.7, 1.0, 3.0):
        period = speed / FPS
        shown, _ = load_run(logged, speed=speed)
        for name, a in full.items():
            t = a["t"]
            frame = np.floor(t / period)
            first = np.unique(np.searchsorted(frame, np.arange(frame[-1] + 1)))
            assert np.array_equal(shown[name]["t"], t[first]), (speed, name)
            for f in ("theta1", "theta2", "theta_d", "error"):
                assert np.array_equal(shown[name][f], a[f][first])
            plain = np.unique(np.searchsorted(t, np.arange(0.0, t[-1] + 1e-12, period)))

            def on_a_frame(x):
                return abs(x / period - round(x / period)) * period < 1e-9
            assert all(on_a_frame(x) or on_a_frame(x - 4e-4)
                       for x in np.setxor1d(t[plain], t[first])), (speed, name)
            _, ks = keyframes({name: t}, period)[1][name]
            _, ks_shown = keyframes({name: shown[name]["t"]}, period)[1][name]
            assert np.array_equal(t[ks], shown[name]["t"][ks_shown])  # same picture


def test_keyframes_are_bounded_and_keep_the_end():
    from marc.viewer import keyframes
    t = np.arange(150_000) * 4e-4                                  # 60 s of ticks
    stride, frames = keyframes({"A": t, "B": t[:1000]}, 1 / 30, max_frames=500)
    j, k = frames["A"]
    assert stride == 4 and len(j) <= 500 + 1 and j[-1] == 1799       # the last frame,
    assert k[-1] == np.searchsorted(np.floor(t * 30), 1799)        # its first tick
    assert np.all(np.diff(j) <= stride)
    assert frames["B"][0][-1] == int(np.floor(t[999] * 30))       # a shorter run: to its end
    assert keyframes({"A": t[:100]}, 1 / 30)[0] == 1               # short runs: every frame
