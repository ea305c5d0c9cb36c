"""meshcat viewer: replay a run from its log, share it as one HTML file, or watch it live.

Geometry and poses come from the compiled MuJoCo model (``models/scene.xml``): every geom's
mesh (vertices and faces of the compiled mesh), box, cylinder or plane, its colour, and its
world pose from ``mj_kinematics`` at the logged joint angles. Changing the MJCF changes the
viewer. Per controller the scene shows:

* the bench at the logged angles of motor 1 and motor 2 (the coupling twist
  theta2 - theta1 optionally exaggerated by ``twist_gain``), standing on a tile of the
  controller's colour (:func:`colours`: those of ``errors.png``);
* a translucent ghost of disc 1 at the desired angle theta_d;
* a gauge on the bench, above the coupling: a bar of the controller's colour whose height
  is |theta_d - theta1|, in a translucent sleeve as high as the largest error of the run;
* a text label with the controller's name and the error its bar shows, in front of the
  bench (:data:`marc.meshcat_server.LABELS`: HTML placed by the page where the camera sees
  the bench, so it is text in the page, and moves with the bench when the view turns).

The benches stand in rows of at most :data:`ROW_LENGTH` across the view, the rows one
behind the other (:func:`layout`), all at the same distance from the camera in a row; the
camera looks at them from the front right, 30 degrees above, just far enough to fit them
all in a window of 4:3 or wider. The viewer only reads the log; it never changes a run.

meshcat 0.3.2 notes: its ``transformations`` helpers fail under NumPy 2 for lists, float32
and int arrays, so poses are converted here (MuJoCo's ``mju_mat2Quat``) and animation tracks
are set as properties; its own server launcher listens on every interface and outlives its
parent, so the server is started by :mod:`marc.meshcat_server` instead: web server on
127.0.0.1 (or ::1) only, ports from 7000, killed by :meth:`Viewer.close` and by the kernel
when marc dies; ``vis.wait()`` is never called (it blocks without a browser).
"""

from __future__ import annotations

import atexit
import html
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
from matplotlib.colors import to_hex
import numpy as np

from marc import meshcat_server
from marc.log import Pick, RunFileError, read_log, read_summary
from marc.plant import model_path
from marc.summary import RunSummary, StudySummary

if TYPE_CHECKING:
    from marc.scheduler import Chunk

__all__ = ["SceneModel", "Viewer", "LiveView", "StudyFolderError", "load_run", "frame_picker",
           "keyframes", "layout", "colours", "FPS", "MAX_FRAMES", "SPACING", "ROW_LENGTH"]

SPACING = 0.45
"""Distance between neighbouring benches of a row, across the view [m]."""

ROW_SPACING = 0.8
"""Distance between two rows of benches, along the view [m]."""

ROW_LENGTH = 4
"""Benches in a row at most: 5 controllers stand 3 + 2, 8 stand 4 + 4."""

_GHOST_OPACITY = 0.35
_BAR_HEIGHT = 0.15        # bar length for the largest error of the run [m]
_BAR_POS = np.array([0.0, 0.0, 0.17])   # the bar grows up from here, above the hub [m]
_TILE = (0.44, 0.14)      # the coloured tile a bench stands on, x by y [m]
_AZIMUTH = math.radians(-37.0)   # of the camera, seen from the benches (0: along +x)
_ELEVATION = math.radians(30.0)
_FOV = 20.0               # vertical field of view [degrees]
_ASPECT = 4 / 3           # narrowest window the camera fits the benches into


def _directions() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors from the benches to the camera, to the right of the view and up it."""
    ca, sa, ce, se = (math.cos(_AZIMUTH), math.sin(_AZIMUTH), math.cos(_ELEVATION),
                      math.sin(_ELEVATION))
    back = np.array([ce * ca, ce * sa, se])
    right = np.array([-sa, ca, 0.0])
    return back, right, np.cross(right, -back)


def layout(n: int) -> np.ndarray:
    """Where the benches of ``n`` controllers stand: rows across the view.

    Parameters
    ----------
    n : int
        Number of benches.

    Returns
    -------
    ndarray
        (n, 3) positions [m], in reading order: the first row (the farthest from the
        camera) left to right, then the next; rows of at most :data:`ROW_LENGTH`, as even
        as can be, :data:`SPACING` apart across the view and :data:`ROW_SPACING` along it,
        centred on the origin.
    """
    back, right, _ = _directions()
    along = -np.array([back[0], back[1], 0.0]) / math.hypot(back[0], back[1])
    rows = max(1, math.ceil(n / ROW_LENGTH))
    places = []
    for row in range(rows):
        in_row = n // rows + (row < n % rows)          # the first rows take the remainder
        places += [(col - (in_row - 1) / 2) * SPACING * right
                   + ((rows - 1) / 2 - row) * ROW_SPACING * along for col in range(in_row)]
    return np.array(places).reshape(n, 3)


def colours(names: list[str]) -> dict[str, str]:
    """The colour of each controller of ``names``, the one its lines have in the figures
    (:func:`marc.plots.style.controller_styles`; give every controller of the run)."""
    from marc.plots.style import controller_styles
    return {name: to_hex(style.color) for name, style in controller_styles(names).items()}


def _meshcat():
    import meshcat
    import meshcat.geometry as g
    return meshcat, g


def _hex(rgba: np.ndarray) -> int:
    r, gr, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgba[:3])
    return (r << 16) | (gr << 8) | b


def _pose(pos: np.ndarray, mat: np.ndarray) -> tuple[list[float], list[float]]:
    """Position and three.js quaternion [x, y, z, w] of a MuJoCo world pose."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat, dtype=np.float64).reshape(9))
    return [float(v) for v in pos], [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


def _matrix(pos, quat_xyzw, scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    x, y, z, w = quat_xyzw
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    M = np.eye(4)
    M[:3, :3] = R * np.asarray(scale, dtype=np.float64)
    M[:3, 3] = pos
    return M


@dataclass
class _Geom:
    name: str
    geom_id: int
    group: str                     # the welded body group it moves with ("static": none)
    world: bool                    # on the world body (the floor)
    is_disc1: bool
    local: np.ndarray              # 4x4 pose in its group's frame (at rest)


class SceneModel:
    """The compiled scene, its geoms grouped by the bodies that move them, and their poses.

    Geoms welded to the same moving body (rotor 1 with disc 1, rotor 2 with disc 2) share
    one meshcat node, so one update moves a whole rotor.

    Parameters
    ----------
    xml_path : str or Path, optional
        Scene file; the packaged ``models/scene.xml`` by default.
    """

    def __init__(self, xml_path: str | Path | None = None) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(xml_path or model_path("scene.xml")))
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        disc1 = m.body("disc1").id
        self.groups = sorted({int(m.body_weldid[b]) for b in range(1, m.nbody)
                              if m.body_weldid[b] != 0})
        self.group_names = {g: m.body(g).name for g in self.groups}
        self.ghost_group = self.group_names[int(m.body_weldid[disc1])]
        self.geoms = []
        for i in range(m.ngeom):
            body = int(m.geom_bodyid[i])
            group = int(m.body_weldid[body])
            frame = _matrix(*_pose(d.xpos[group], d.xmat[group])) if group else np.eye(4)
            geom = _matrix(*self._geom_pose(i))
            self.geoms.append(_Geom(m.geom(i).name or f"geom{i}", i,
                                    self.group_names.get(group, "static"), body == 0,
                                    body == disc1, np.linalg.solve(frame, geom)))

    def _geom_pose(self, i: int) -> tuple[list, list]:
        d = self.data
        pos, quat = _pose(d.geom_xpos[i], d.geom_xmat[i])
        if self.model.geom_type[i] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            quat = _quat_mul(quat, [math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4)])
        return pos, quat                           # meshcat cylinders lie along y, MuJoCo's z

    def geometry(self, geom: _Geom, extent: float = 1.0):
        """meshcat geometry and RGBA colour of one geom (an infinite plane drawn
        ``extent`` + 0.6 m wide)."""
        _, g = _meshcat()
        m, i = self.model, geom.geom_id
        size = m.geom_size[i]
        kind = m.geom_type[i]
        if kind == mujoco.mjtGeom.mjGEOM_MESH:
            mesh = m.geom_dataid[i]
            v0, nv = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
            f0, nf = m.mesh_faceadr[mesh], m.mesh_facenum[mesh]
            shape = g.TriangularMeshGeometry(np.array(m.mesh_vert[v0:v0 + nv], dtype=np.float64),
                                             np.array(m.mesh_face[f0:f0 + nf]))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            shape = g.Box([2 * float(s) for s in size])
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            shape = g.Cylinder(2 * float(size[1]), float(size[0]))
        elif kind == mujoco.mjtGeom.mjGEOM_PLANE:
            half = [float(s) if s > 0 else 0.3 + extent / 2 for s in size[:2]]
            shape = g.Box([2 * half[0], 2 * half[1], 0.002])
        else:
            raise ValueError(f"geom {geom.name}: type {kind} is not drawn by the viewer")
        matid = m.geom_matid[i]
        rgba = m.mat_rgba[matid] if matid >= 0 else m.geom_rgba[i]
        if kind == mujoco.mjtGeom.mjGEOM_PLANE:
            rgba = np.array([0.45, 0.5, 0.55, 1.0])    # its checker texture is not drawn
        return shape, rgba

    def poses(self, theta1: float, theta2: float) -> dict[str, tuple[list, list]]:
        """World pose of every moving body group with motor angles ``theta1``, ``theta2``
        [rad]: {group name: (position, quaternion [x, y, z, w])}."""
        d = self.data
        d.qpos[0], d.qpos[1] = theta1, theta2 - theta1
        mujoco.mj_kinematics(self.model, d)
        return {name: _pose(d.xpos[g], d.xmat[g]) for g, name in self.group_names.items()}


def _quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]


FPS = 30
"""Animation frames per second of replay [1/s]."""

MAX_FRAMES = 5000
"""Keyframes per controller at most (about): a 600 s run at speed 1 has 18,000 frames and
gets a keyframe every 4 (0.13 s), interpolated between by three.js."""

_SHOWN = {"reference": ("theta_d",), "measurement": ("theta1", "theta2", "error")}


def frame_picker(period: float) -> Pick:
    """Select the ticks a replay shows: the first at or after each multiple of ``period``.

    Parameters
    ----------
    period : float
        Simulated time between animation frames [s] (``speed / fps``).

    Returns
    -------
    callable
        A ``pick(controller, group, t)`` for :meth:`marc.log.LogReader.batches`; it keeps
        tick i when ``floor(t_i / period) > floor(t_(i-1) / period)`` (the first tick of
        every frame), the same ticks in every channel.
    """
    last: dict[tuple[str, str], float] = {}

    def pick(controller: str, group: str, t: np.ndarray) -> np.ndarray:
        frame = np.floor(t / period)
        before = np.empty_like(frame)
        before[0] = last.get((controller, group), -math.inf)
        before[1:] = frame[:-1]
        last[(controller, group)] = float(frame[-1])
        return frame > before

    return pick


def keyframes(times: dict[str, np.ndarray], period: float, max_frames: int = MAX_FRAMES
              ) -> tuple[int, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The animation frames of logged runs and the tick each one shows.

    Frame j is at j * ``period`` of the run and shows its first tick at or after that time
    (counted as :func:`frame_picker` counts). With more than ``max_frames`` frames only
    every ``stride``-th frame (2, 4, 8, ...) and the last are kept.

    Parameters
    ----------
    times : dict of str to ndarray
        Controller -> tick times [s] (all ticks, or those :func:`frame_picker` kept).
    period : float
        Simulated time between frames [s].
    max_frames : int
        Frames per controller at most (before the last is added).

    Returns
    -------
    stride : int
        Frames per keyframe.
    frames : dict
        Controller -> (frame numbers, indices into its ``times``), for the controllers
        with at least one tick.
    """
    counted = {name: np.floor(t / period) for name, t in times.items() if len(t)}
    n_frames = {name: int(c[-1]) + 1 for name, c in counted.items()}
    stride = 1
    while max(n_frames.values(), default=0) > stride * max(max_frames, 1):
        stride *= 2
    frames = {}
    for name, c in counted.items():
        j = np.unique(np.r_[np.arange(0, n_frames[name], stride), n_frames[name] - 1])
        frames[name] = (j, np.minimum(np.searchsorted(c, j), len(c) - 1))
    return stride, frames


class StudyFolderError(Exception):
    """A folder of a scenario with variants, not of one run: the message names the variants
    and how to view one.

    Parameters
    ----------
    folder : Path
        The study's folder.
    summary : StudySummary
        Its ``summary.json``.
    """

    def __init__(self, folder: Path, summary: StudySummary) -> None:
        self.variants = list(summary.variants)
        first = folder / self.variants[0] if self.variants else folder / "VARIANT"
        super().__init__(
            f"{folder}: the study {summary.scenario} has {len(self.variants)} variants, a run "
            f"folder each ({', '.join(self.variants)}); view one: marc view {first}")


def _refuse_a_study(folder: Path) -> None:
    """Raise :class:`StudyFolderError` if ``folder`` holds a study's ``summary.json``."""
    try:
        summary = read_summary(folder / "summary.json")
    except (RunFileError, OSError):
        return                                          # not a readable study: not one
    if isinstance(summary, StudySummary):
        raise StudyFolderError(folder, summary)


def load_run(path: str | Path, speed: float | None = None, fps: int = FPS
             ) -> tuple[dict[str, dict[str, np.ndarray]], str]:
    """Read the log of a run folder or an ``.mcap`` file for a replay.

    Parameters
    ----------
    path : str or Path
        A folder written by ``marc run`` or its ``run.mcap``.
    speed : float, optional
        Replay speed (simulated seconds per second): read only the ticks a replay at
        ``speed`` and ``fps`` shows (:func:`frame_picker`), so a long run costs memory in
        proportion to its frames, not its ticks. Every tick when None.
    fps : int
        Animation frames per second.

    Returns
    -------
    log : dict
        As :func:`marc.log.read_log` (``t``, ``theta_d``, ``theta1``, ``theta2``, ``error``
        when ``speed`` is given), for the controllers with at least one logged tick.
    title : str
        Name to show (the folder's name).

    Raises
    ------
    FileNotFoundError
        If there is no log there.
    StudyFolderError
        If ``path`` is the folder of a scenario with variants (one run folder each).
    marc.log.RunFileError
        If the log is empty, not MCAP or corrupt, or has no complete tick (with the first
        failure the run's ``summary.json`` records, when there is one).
    """
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    mcap = path / "run.mcap" if path.is_dir() else path
    if not mcap.is_file():
        _refuse_a_study(folder)
        if (folder / "summary.json").is_file():
            raise RunFileError(f"{mcap}: missing, though {folder / 'summary.json'} is there "
                               f"(the run's log was moved or deleted)")
        raise FileNotFoundError(f"{path}: no run.mcap (not a folder written by marc run)")
    if speed is None:
        log = read_log(mcap)
    else:
        log = read_log(mcap, _SHOWN, frame_picker(speed / fps))
    log = {name: a for name, a in log.items() if len(a["t"])}
    if not log:
        why = ""
        if (folder / "summary.json").is_file():
            try:
                summary = read_summary(folder / "summary.json")
            except (RunFileError, OSError):
                summary = None
            if isinstance(summary, RunSummary):
                why = summary.failure_note()
        raise RunFileError(f"{mcap}: nothing to show: no controller has a logged tick{why}")
    return log, folder.name


def _fit(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Where the camera looks and how far from there it stands to see all ``points``.

    The camera looks along -back (:func:`_directions`) at the target, from ``d`` away; a
    point at q from the target appears at ``x = q.right / (d - q.back)``,
    ``y = q.up / (d - q.back)`` (tangents of its angles from the view's axis). ``d`` is the
    smallest distance that keeps every point within 90 % of the half-width of a window of
    :data:`_ASPECT` and of its half-height, less the top 15 % (the legend's place); the
    target moves until the picture is centred in that room (near points look larger, so
    the middle of the points is not the middle of their picture).
    """
    back, right, up = _directions()
    tan_v = math.tan(math.radians(_FOV) / 2)
    half_width, top, bottom = 0.9 * tan_v * _ASPECT, 0.75 * tan_v, 0.9 * tan_v
    axes = np.stack([right, up, back])
    flat = points @ axes.T
    target = (flat.min(axis=0) + flat.max(axis=0)) / 2 @ axes
    for _ in range(5):
        q = points - target
        u = q @ up
        d = float(np.max(q @ back + np.maximum(np.abs(q @ right) / half_width,
                                               np.where(u > 0, u / top, -u / bottom))))
        depth = d - q @ back
        x, y = (q @ right) / depth, u / depth
        target = target + d * ((x.min() + x.max()) / 2 * right
                               + ((y.min() + y.max()) - (top - bottom)) / 2 * up)
    return target, d


def _label_at() -> np.ndarray:
    """Where a bench's label hangs, in the bench's frame: on the floor in front of it."""
    back, _, _ = _directions()
    front = np.array([back[0], back[1], 0.0]) / math.hypot(back[0], back[1])
    return 0.22 * front


def _window(server: meshcat_server.ServerProcess):
    """A meshcat window on a running server: one ZMQ connection (``ViewerWindow`` given a
    URL opens two and leaks the first, and prints)."""
    from meshcat.visualizer import ViewerWindow

    class Window(ViewerWindow):
        def __init__(self) -> None:                   # noqa: D107 (no super: it connects)
            self.server_proc = None
            self.zmq_url, self.web_url = server.zmq_url, server.web_url
            self.connect_zmq()

    return Window()


class Viewer:
    """A meshcat scene of one or more controllers' benches.

    Parameters
    ----------
    controllers : list of str
        Names, one bench each, placed by :func:`layout` in this order.
    scene : SceneModel, optional
        Geometry source (the packaged scene by default).
    twist_gain : float
        Exaggeration of the coupling twist theta2 - theta1 in the picture.
    host : str
        Loopback address the web server listens on: ``127.0.0.1`` or ``::1``.
    colour : dict of str to str, optional
        Colour ``#rrggbb`` of each controller's tile, gauge and label; :func:`colours` of
        ``controllers`` by default.

    Raises
    ------
    ValueError
        If ``host`` is not a loopback address of :data:`marc.meshcat_server.LOOPBACK`.
    """

    def __init__(self, controllers: list[str], scene: SceneModel | None = None,
                 twist_gain: float = 1.0, host: str = "127.0.0.1",
                 colour: dict[str, str] | None = None) -> None:
        meshcat, g = _meshcat()
        self.scene = scene or SceneModel()
        self.controllers = list(controllers)
        self.colour = colour or colours(self.controllers)
        self.twist_gain = twist_gain
        self.keyframe_period = 0.0
        """Simulated time between keyframes of the last :meth:`animate` [s]."""
        self.peak_error = 0.0
        """Largest |error| of the last :meth:`animate`'s keyframes, the gauges' sleeves'
        height [rad]."""
        self._error_scale: float | None = None
        self.server = meshcat_server.start(host)
        atexit.register(self.server.stop)
        try:
            self.vis = meshcat.Visualizer(window=_window(self.server))
        except BaseException:
            self.server.stop()
            raise
        self.url = self.server.web_url
        self.vis["/Background"].set_property("top_color", [0.85, 0.9, 0.95])
        self.vis["/Background"].set_property("bottom_color", [0.55, 0.6, 0.7])
        self.vis["/Grid"].set_property("visible", False)
        self.vis["/Axes"].set_property("visible", False)
        places = layout(len(self.controllers))
        self._add_floor(places, g)
        for name, place in zip(self.controllers, places):
            self._add_bench(name, place, g)
        self._aim(places)
        self.show({n: (0.0, 0.0, 0.0) for n in self.controllers})

    def _add_floor(self, places: np.ndarray, g) -> None:
        """The scene's floor, once for all benches, wide enough for every one of them."""
        reach = float(np.max(np.abs(places[:, :2]), initial=0.0))
        for geom in self.scene.geoms:
            if geom.world:
                shape, rgba = self.scene.geometry(geom, extent=2 * reach + 1.0)
                node = self.vis["marc"]["world"][geom.name]
                node.set_object(shape, g.MeshLambertMaterial(color=_hex(rgba)))
                node.set_transform(geom.local)

    def _add_bench(self, name: str, place: np.ndarray, g) -> None:
        root = self.vis["marc"][name]
        root.set_transform(_matrix(place, [0, 0, 0, 1]))
        colour = int(self.colour[name][1:], 16)
        for geom in self.scene.geoms:
            if geom.world:
                continue
            shape, rgba = self.scene.geometry(geom)
            node = root["bench"][geom.group][geom.name]
            node.set_object(shape, g.MeshLambertMaterial(color=_hex(rgba)))
            node.set_transform(geom.local)
            if geom.is_disc1:
                ghost = root["ghost"][geom.name]
                ghost.set_object(shape, g.MeshLambertMaterial(color=0x2e86de,
                                                              opacity=_GHOST_OPACITY))
                ghost.set_transform(geom.local)
        root["tile"].set_object(g.Box([_TILE[0], _TILE[1], 0.004]),
                                g.MeshLambertMaterial(color=colour, opacity=0.6))
        root["tile"].set_transform(_matrix([0.0, 0.0, 0.002], [0, 0, 0, 1]))
        root["sleeve"].set_object(g.Box([0.036, 0.036, _BAR_HEIGHT]),
                                  g.MeshLambertMaterial(color=colour, opacity=0.25))
        root["sleeve"].set_transform(_matrix([0.0, 0.0, _BAR_POS[2] + _BAR_HEIGHT / 2],
                                             [0, 0, 0, 1]))
        root["error"].set_object(g.Box([0.03, 0.03, 1.0]), g.MeshLambertMaterial(color=colour))
        # Read by the page's labels (marc.meshcat_server.LABELS).
        root.set_property("marc_colour", self.colour[name])
        root.set_property("marc_label_at", [float(v) for v in _label_at()])

    def _aim(self, places: np.ndarray) -> None:
        """Point the camera at the benches from :data:`_AZIMUTH`, :data:`_ELEVATION`, just
        far enough that every bench, gauge and label is in the view."""
        corners = np.array([[x, y, z] for x in (-_TILE[0] / 2, _TILE[0] / 2)
                            for y in (-_TILE[1] / 2, _TILE[1] / 2)
                            for z in (0.0, _BAR_POS[2] + _BAR_HEIGHT)] + [_label_at()])
        points = (places[:, None, :] + corners[None]).reshape(-1, 3) if len(places) else corners
        target, d = _fit(points)
        # The camera orbits the origin (three.js's OrbitControls look at the origin of the
        # world, not of the camera's parent frame): the benches move there instead.
        self.vis["marc"].set_transform(_matrix(-target, [0, 0, 0, 1]))
        eye = d * _directions()[0]       # meshcat's camera frame is y-up: (x, z, -y)
        camera = self.vis["/Cameras/default/rotated/<object>"]
        camera.set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])
        camera.set_property("fov", _FOV)

    def _frame_values(self, theta1: float, theta2: float, theta_d: float, error_scale: float):
        bench = self.scene.poses(theta1, theta1 + self.twist_gain * (theta2 - theta1))
        ghost = self.scene.poses(theta_d, theta_d)[self.scene.ghost_group]
        return bench, ghost, max(abs(theta_d - theta1) * error_scale, 1e-6)

    def show(self, state: dict[str, tuple[float, float, float]], error_scale: float = 0.0) -> None:
        """Set the scene to one instant (live view): one transform per rotor, the ghost and
        the error bar.

        Parameters
        ----------
        state : dict
            Controller -> (theta1, theta2, theta_d) [rad].
        error_scale : float
            Bar height per rad of error [m/rad].
        """
        self._set_error_scale(error_scale)
        for name, (theta1, theta2, theta_d) in state.items():
            bench, ghost, bar = self._frame_values(theta1, theta2, theta_d, error_scale)
            root = self.vis["marc"][name]
            for group, pose in bench.items():
                root["bench"][group].set_transform(_matrix(*pose))
            root["ghost"].set_transform(_matrix(*ghost))
            root["error"].set_transform(_matrix(_BAR_POS + [0, 0, bar / 2], [0, 0, 0, 1],
                                                (1.0, 1.0, bar)))

    def animate(self, log: dict[str, dict[str, np.ndarray]], speed: float = 1.0,
                fps: int = FPS, max_frames: int = MAX_FRAMES) -> float:
        """Replay logged runs as a meshcat animation (time slider in the controls).

        Frame j shows the first logged tick at or after j * ``speed`` / ``fps``; a log read
        with :func:`load_run` at the same ``speed`` and ``fps`` holds exactly those ticks.
        A run with more than ``max_frames`` frames gets a keyframe every 2, 4, 8, ...
        frames (and at the last), three.js interpolating in between: the replay keeps its
        speed and its length, and memory and page size stay bounded
        (:attr:`keyframe_period` says how far apart the keyframes are).

        Parameters
        ----------
        log : dict
            As :func:`marc.log.read_log` (at least ``t``, ``theta_d``, ``theta1``,
            ``theta2``, ``error``); the viewer's controllers without logged ticks stay at
            rest.
        speed : float
            Simulated seconds per second of animation.
        fps : int
            Animation frames per second.
        max_frames : int
            Keyframes per controller at most (about).

        Returns
        -------
        float
            Bar height per rad of error [m/rad], the same for every controller: the
            largest error among the keyframes is drawn ``_BAR_HEIGHT`` high.
        """
        import meshcat.animation as ma
        period = speed / fps
        stride, frames = keyframes({n: log[n]["t"] for n in self.controllers if n in log},
                                   period, max_frames)
        self.keyframe_period = stride * period
        peak = max((float(np.max(np.abs(log[n]["error"][k]))) for n, (_, k) in frames.items()),
                   default=0.0)
        self.peak_error = peak
        scale = _BAR_HEIGHT / peak if peak > 0 else 0.0
        anim = ma.Animation(default_framerate=fps)
        for name, (js, ks) in frames.items():
            a = log[name]
            base = self.vis["marc"][name]
            for frame, k in zip(js.tolist(), ks.tolist()):
                bench, ghost, bar = self._frame_values(float(a["theta1"][k]),
                                                       float(a["theta2"][k]),
                                                       float(a["theta_d"][k]), scale)
                with anim.at_frame(base, frame) as f:
                    for group, (pos, quat) in bench.items():
                        f["bench"][group].set_property("position", "vector3", pos)
                        f["bench"][group].set_property("quaternion", "quaternion", quat)
                    f["ghost"].set_property("position", "vector3", ghost[0])
                    f["ghost"].set_property("quaternion", "quaternion", ghost[1])
                    f["error"].set_property("position", "vector3",
                                            [float(v) for v in _BAR_POS + [0, 0, bar / 2]])
                    f["error"].set_property("scale", "vector3", [1.0, 1.0, float(bar)])
        self.vis.set_animation(anim, play=True, repetitions=1000)
        self._set_error_scale(scale)
        return scale

    def _set_error_scale(self, scale: float) -> None:
        """Tell the page's labels the bar height per rad [m/rad] (once per change: the
        server keeps every property set, for the page it serves)."""
        if scale != self._error_scale:
            self._error_scale = scale
            self.vis["marc"].set_property("marc_error_scale", float(scale))

    def static_html(self, title: str, legend: str) -> str:
        """The whole scene, with its animation, as one self-contained HTML page.

        Parameters
        ----------
        title : str
            Page title.
        legend : str
            Text of the legend drawn over the scene (escaped here).

        Returns
        -------
        str
        """
        page = meshcat_server.with_labels(self.vis.static_html())
        overlay = (f'<div id="marc-legend" style="position:absolute;top:8px;left:8px;'
                   f'font:13px sans-serif;background:rgba(255,255,255,0.8);padding:6px 9px;'
                   f'border-radius:4px;white-space:pre-wrap;max-width:calc(100vw - 300px)">'
                   f'{html.escape(legend)}</div>')                # 300 px: meshcat's controls
        page = page.replace("<title>MeshCat</title>", f"<title>{html.escape(title)}</title>", 1)
        return page.replace('<div id="meshcat-pane">', overlay + '<div id="meshcat-pane">', 1)

    def close(self) -> None:
        """Close the connection and stop the meshcat server subprocess."""
        self.vis.window.zmq_socket.close(linger=0)
        self.server.stop()
        atexit.unregister(self.server.stop)


class LiveView:
    """Show a run in meshcat while it computes; a scheduler sink.

    At most ``rate`` scene updates per second of wall time, each showing the last tick of
    the latest chunk: the loop pays for at most ``rate`` updates a second, whatever its
    speed.

    Parameters
    ----------
    viewer : Viewer
        The scene (its controllers must include the ones that run).
    rate : float
        Updates per second of wall time [1/s].
    error_scale : float
        Bar height per rad of error [m/rad].
    """

    def __init__(self, viewer: Viewer, rate: float = 30.0, error_scale: float = 30.0) -> None:
        self.viewer = viewer
        self.period = 1.0 / rate
        self.error_scale = error_scale
        self._last = -math.inf
        self.updates = 0

    def write(self, controller: str, chunk: Chunk) -> None:
        """Publish the chunk's last tick if the last update is older than 1 / rate.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.scheduler.Chunk
            Its next ticks.
        """
        now = time.monotonic()
        if now - self._last < self.period or controller not in self.viewer.controllers:
            return
        self._last = now
        self.updates += 1
        last = (float(chunk.theta1[-1]), float(chunk.theta2[-1]), float(chunk.theta_d[-1]))
        self.viewer.show({controller: last}, self.error_scale)
