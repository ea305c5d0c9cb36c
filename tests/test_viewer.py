"""meshcat viewer: geometry from the compiled model, replay, static HTML, live view, and a
real browser rendering the shared HTML."""

from __future__ import annotations

import html
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import REPO, make_scenario, marc_main, run
from marc.sim.plant import model_path
from marc.view import LiveView, SceneModel, Viewer, load_run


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
    text = text.replace('<mesh name="half_disc" vertex=',
                        '<mesh name="half_disc" scale="1 1.6 1.6" vertex=')
    (tmp_path / "bench.xml").write_text(text)
    assert _disc_radius(SceneModel(tmp_path / "scene.xml")) == pytest.approx(0.08, rel=1e-6)


def test_poses_come_from_mujoco_kinematics():
    """Disc 1 drawn at the pose the viewer gives for theta: its centroid hangs at angle
    theta about the axis (y = 0, z = 0.15 m), as MuJoCo puts the disc."""
    from marc.view.scene import matrix as _matrix
    scene = SceneModel()
    geom = next(g for g in scene.geoms if g.is_disc1)
    shape, _ = scene.geometry(geom)
    for theta in (0.0, 0.7, -1.2):
        world = _matrix(*scene.poses(theta, theta)[scene.ghost_group]) @ geom.local
        c = (shape.vertices.astype(float) @ world[:3, :3].T + world[:3, 3]).mean(axis=0)
        assert np.arctan2(c[1], 0.15 - c[2]) == pytest.approx(theta, abs=1e-6)


def _commands(page: str) -> list[bytes]:
    """The scene commands a static meshcat page replays: msgpack blobs in base64 data URLs."""
    import base64
    return [base64.b64decode(b) for b in
            re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)', page)]


@pytest.mark.slow
def test_static_html_is_self_contained_with_the_animation(logged, tmp_path):
    r = marc_main("view", logged, "--html", tmp_path / "run.html", "--speed", "2",
                  "--twist-gain", "50")
    assert r.returncode == 0, r.stderr
    page = (tmp_path / "run.html").read_text()
    assert 200_000 < len(page) < 3_000_000
    assert not re.search(r"<script[^>]+src=", page)            # nothing fetched: works offline
    animations = [c for c in _commands(page) if b"set_animation" in c]
    assert len(animations) == 1                                # the replay, every bench in it
    assert b"/PID/" in animations[0] and b"/I/" in animations[0]
    assert "twist x50" in page and "marc-legend" in page


def test_view_rejects_unknown_controller(logged):
    r = marc_main("view", logged, "--controller", "X")
    assert r.returncode == 2 and "X not in the log" in r.stderr


@pytest.mark.slow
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


def _chromium() -> str:
    """The headless browser: Chromium, which .ci/run installs (Debian package chromium). On
    a machine without it the browser tests skip, saying so; in CI (CI set) they fail."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if not found:
        assert not os.environ.get("CI"), "Chromium is needed: .ci/run installs the package"
        pytest.skip("no Chromium on this machine (apt-get install chromium; .ci/run does)")
    return found


def _browse(page, tmp_path, *what: str) -> subprocess.CompletedProcess:
    """Open ``page`` (a file or URL) in headless Chromium 1000 x 700, let its scripts run
    for 2.5 s of virtual time, then do ``what`` (--screenshot=PNG or --dump-dom)."""
    url = page.as_uri() if isinstance(page, Path) else page
    return subprocess.run([_chromium(), "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-background-networking", "--no-first-run",
                           "--disable-component-update", "--disable-sync",
                           f"--user-data-dir={tmp_path / 'chromium-profile'}",
                           "--window-size=1000,700", "--virtual-time-budget=2500", *what, url],
                          capture_output=True, text=True, timeout=120, check=True)


def _screenshot(html_path, png_path, tmp_path) -> np.ndarray:
    from PIL import Image
    _browse(html_path, tmp_path, f"--screenshot={png_path}")
    return np.asarray(Image.open(png_path).convert("RGB")).astype(int)


def _disc_pixels(img: np.ndarray) -> int:
    """Pixels of the discs' orange (material "disc", rgba 0.80 0.45 0.10), any shading."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((r > 90) & (r > g + 25) & (g > b + 15)))


@pytest.mark.slow
@pytest.mark.browser
def test_shared_html_renders_the_bench_in_a_real_browser(logged, tmp_path):
    """Headless Chromium opens the HTML offline; the discs are on the canvas. An empty scene
    from the same viewer has none of their colour (the check can fail)."""
    page = tmp_path / "run.html"
    assert marc_main("view", logged, "--html", page, "--controller", "PID").returncode == 0
    img = _screenshot(page, tmp_path / "run.png", tmp_path)
    assert img.std() > 10                                      # not a blank canvas
    assert _disc_pixels(img) > 300
    empty = Viewer([])
    try:
        (tmp_path / "empty.html").write_text(empty.static_html("empty", "empty"))
    finally:
        empty.close()
    assert _disc_pixels(_screenshot(tmp_path / "empty.html", tmp_path / "empty.png", tmp_path)) < 20


# --- Many controllers: a grid the camera fits, each bench named on the page (issue 13) --

FIVE = ["PID", "I", "II", "I-adaptive", "PID <fast> & co"]


@pytest.fixture(scope="module")
def five(tmp_path_factory):
    out = tmp_path_factory.mktemp("five")
    run(make_scenario(duration=0.6, controllers=[
        {"name": "PID", "kind": "pid"}, {"name": "I", "kind": "marc", "algorithm": 1},
        {"name": "II", "kind": "marc", "algorithm": 2},
        {"name": "I-adaptive", "kind": "marc", "algorithm": 1, "adaptive": True},
        {"name": "PID <fast> & co", "kind": "pid", "pole": 60}]), out)
    return out


class _Labels(HTMLParser):
    """The bench labels of a page's DOM: [(text, style)] of each ``div.marc-label``."""

    def __init__(self, dom: str) -> None:
        super().__init__()
        self.found: list[list[str]] = []
        self._depth = 0
        self.feed(dom)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if self._depth:
            self._depth += 1
        elif tag == "div" and attrs.get("class") == "marc-label":
            self._depth = 1
            self.found.append(["", attrs.get("style", "")])

    def handle_endtag(self, tag):
        if self._depth:
            self._depth -= 1

    def handle_data(self, data):
        if self._depth:
            self.found[-1][0] += data


def test_layout_rows_and_the_camera_fit():
    """At most ROW_LENGTH benches a row, as even as can be, never closer than SPACING; the
    camera sees every corner of every bench, gauge and label of 1 to 12 controllers."""
    from marc.view.scene import ASPECT as _ASPECT
    from marc.view.scene import FOV as _FOV
    from marc.view.scene import ROW_LENGTH, SPACING, layout
    from marc.view.scene import directions as _directions
    from marc.view.scene import fit_camera as _fit
    back, right, up = _directions()
    for n in range(1, 13):
        places = layout(n)
        rows = np.unique(np.round(places @ back, 6))
        per_row = [int(np.sum(np.isclose(places @ back, r))) for r in rows]
        assert max(per_row) <= ROW_LENGTH and max(per_row) - min(per_row) <= 1, (n, per_row)
        gaps = np.linalg.norm(places[:, None] - places[None], axis=-1) + np.eye(n) * 9
        assert gaps.min() >= SPACING - 1e-9
        points = (places[:, None] + np.array([[x, y, z] for x in (-0.22, 0.22)
                                              for y in (-0.07, 0.07) for z in (0, 0.32)])
                  ).reshape(-1, 3)
        target, d = _fit(points)
        q = points - target
        tan_v = np.tan(np.radians(_FOV) / 2)
        x, y = (q @ right) / (d - q @ back), (q @ up) / (d - q @ back)
        assert np.all(np.abs(x) <= tan_v * _ASPECT) and np.all(np.abs(y) <= tan_v), n


@pytest.mark.slow
@pytest.mark.browser
def test_five_controllers_are_named_on_their_benches_in_a_browser(five, tmp_path):
    """Headless Chromium runs the page's scripts: each controller's name is text of a
    label, in its colour, placed inside the window at a place of its own; the legend
    names them all as well (the page read without scripts)."""
    page = tmp_path / "five.html"
    r = marc_main("view", five, "--html", page)
    assert r.returncode == 0, r.stderr
    assert "http" not in r.stdout                  # no URL of a server that is about to go
    text = page.read_text()
    assert all(html.escape(n) in text for n in FIVE)               # the legend
    labels = _Labels(_browse(page, tmp_path, "--dump-dom").stdout).found
    names = [t.split("  |e| ")[0] for t, _ in labels]
    assert sorted(names) == sorted(FIVE), labels
    places = set()
    for label, style in labels:
        assert re.search(r"\|e\| \d+\.\d\d mrad$", label), label       # its bar's error
        assert "display: none" not in style and "border-color: rgb(" in style, style
        left, top = (float(re.search(rf"{k}: ([\d.]+)px", style).group(1)) for k in ("left", "top"))
        assert 0 < left < 1000 and 0 < top < 700, (label, style)
        places.add((round(left), round(top)))
    assert len(places) == len(FIVE)
    colours = {re.search(r"border-color: (rgb\([^)]*\))", style).group(1) for _, style in labels}
    assert len(colours) == len(FIVE)


@pytest.mark.slow
def test_the_served_page_has_the_labels_too(five):
    """The page the live server sends (marc view RUN, marc run --view) carries the same
    label script as the HTML file."""
    import urllib.request

    from marc.view.meshcat_server import LABELS
    view = _Serving(five)
    try:
        for path in ("", "index.html"):
            with urllib.request.urlopen(view.url + path, timeout=30) as reply:
                assert LABELS in reply.read().decode()
        with urllib.request.urlopen(view.url + "main.min.js", timeout=30) as reply:
            assert reply.status == 200                                 # meshcat's files
    finally:
        view.close()


@pytest.mark.slow
def test_view_of_a_study_lists_its_variants(tmp_path):
    """A folder of a scenario with variants holds one run per variant: marc view says which
    and how to view one (exit 2, bad input, as for a folder that is not a run), and that
    command works."""
    from marc.runs.runner import run_study
    study = tmp_path / "study"
    run_study(make_scenario(duration=0.2, variants=[
        {"name": "dry", "set": {"plant.coulomb": 0.0}},
        {"name": "sticky", "set": {"plant.coulomb": 0.02}}]), study)
    for target in (study, study / "run.mcap"):
        r = marc_main("view", target)
        assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
        assert "2 variants" in r.stderr and "(dry, sticky)" in r.stderr, r.stderr
        assert r.stderr.rstrip().endswith(f"view one: marc view {study / 'dry'}"), r.stderr
    r = marc_main("view", study / "dry", "--html", tmp_path / "dry.html")
    assert r.returncode == 0, r.stderr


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
    """``marc view RUN`` with stdout a pipe, not a terminal: it serves until stopped all the
    same, and prints the URL alone on the line after "serving the replay"."""

    def __init__(self, run_dir, *args: str) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "marc", "view", str(run_dir), *args],
                                     stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, cwd=REPO)
        text, deadline = b"", time.monotonic() + 120
        fd = self.proc.stdout.fileno()
        while not re.search(rb"serving the replay .*\n.*\n", text):
            assert time.monotonic() < deadline and self.proc.poll() is None, \
                (text, self.proc.poll())
            ready, _, _ = select.select([fd], [], [], 1.0)
            if ready:
                text += os.read(fd, 4096)
        self.lines = text.decode().splitlines()
        self.url = self.lines[-1]
        self.server = _children(self.proc.pid)

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self.proc.stdout.close()
        self.proc.stderr.close()


@pytest.mark.slow
def test_view_serves_without_a_terminal_with_the_url_alone_on_its_line(logged):
    """Not a terminal (a pipe, as under nohup or a script): it serves until stopped, the
    URL alone on its line, nothing after it; the page answers; SIGTERM ends it."""
    import urllib.request
    view = _Serving(logged)
    try:
        assert view.lines[-2] == "serving the replay (Ctrl-C stops it) at"
        assert re.fullmatch(r"http://127\.0\.0\.1:\d+/static/", view.url), view.url
        time.sleep(1.0)
        assert view.proc.poll() is None                               # still serving
        with urllib.request.urlopen(view.url, timeout=30) as reply:
            assert reply.status == 200
        view.proc.send_signal(signal.SIGTERM)
        view.proc.wait(timeout=30)
    finally:
        view.close()


@pytest.mark.slow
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


@pytest.mark.slow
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
        deadline = time.monotonic() + 10             # (a dying process's threads close its
        while (_alive(server) or sockets & set(_listening())) and time.monotonic() < deadline:
            time.sleep(0.05)                         # files after its leader shows "Z")
        assert not _alive(server), f"server {server} outlived marc view ({sig.name})"
        assert not sockets & set(_listening()), "its sockets still listen"
    finally:
        view.close()


def test_viewer_refuses_a_host_that_is_not_loopback(logged):
    with pytest.raises(ValueError, match="loopback only"):
        Viewer(["PID"], host="0.0.0.0")
    r = marc_main("view", logged, "--host", "0.0.0.0")
    assert r.returncode == 2 and "invalid choice" in r.stderr


# --- Long runs: read only the ticks a replay shows; bounded keyframes (issue 11) ------

def test_a_replay_reads_only_the_ticks_it_shows(logged):
    """load_run at a speed, streaming chunk by chunk, keeps exactly the ticks the frames
    show (frame j: the first tick with floor(t / period) >= j, computed here on the whole
    log), and nothing else; they differ from 'the first tick >= j * period' only where a
    tick falls on a frame time to rounding."""
    from marc.results import read_log
    from marc.view import FPS, keyframes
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
    from marc.view import keyframes
    t = np.arange(150_000) * 4e-4                                  # 60 s of ticks
    stride, frames = keyframes({"A": t, "B": t[:1000]}, 1 / 30, max_frames=500)
    j, k = frames["A"]
    assert stride == 4 and len(j) <= 500 + 1 and j[-1] == 1799       # the last frame,
    assert k[-1] == np.searchsorted(np.floor(t * 30), 1799)        # its first tick
    assert np.all(np.diff(j) <= stride)
    assert frames["B"][0][-1] == int(np.floor(t[999] * 30))       # a shorter run: to its end
    assert keyframes({"A": t[:100]}, 1 / 30)[0] == 1               # short runs: every frame
