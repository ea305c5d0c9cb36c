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
  bench (:data:`marc.view.meshcat_server.LABELS`: HTML placed by the page where the camera sees
  the bench, so it is text in the page, and moves with the bench when the view turns).

The benches stand in rows of at most :data:`ROW_LENGTH` across the view, the rows one
behind the other (:func:`layout`), all at the same distance from the camera in a row; the
camera looks at them from the front right, 30 degrees above, just far enough to fit them
all in a window of 4:3 or wider. The viewer only reads the log; it never changes a run.

meshcat 0.3.2 notes: its ``transformations`` helpers fail under NumPy 2 for lists, float32
and int arrays, so poses are converted here (MuJoCo's ``mju_mat2Quat``) and animation tracks
are set as properties; its own server launcher listens on every interface and outlives its
parent, so the server is started by :mod:`marc.view.meshcat_server` instead: web server on
127.0.0.1 (or ::1) only, ports from 7000, killed by :meth:`Viewer.close` and by the kernel
when marc dies; ``vis.wait()`` is never called (it blocks without a browser).
"""

from __future__ import annotations

import atexit
import html
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from marc.view import meshcat_server
from marc.view.replay import FPS, MAX_FRAMES, keyframes
from marc.view.scene import (BAR_HEIGHT, BAR_POS, FOV, GHOST_OPACITY, TILE, SceneModel, colours,
                             directions, fit_camera, hex_colour, label_at, layout, matrix,
                             meshcat_module)

__all__ = ["Viewer", "LiveView"]


if TYPE_CHECKING:
    from marc.sim.chunks import Chunk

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
        If ``host`` is not a loopback address of :data:`marc.view.meshcat_server.LOOPBACK`.
    """

    def __init__(self, controllers: list[str], scene: SceneModel | None = None,
                 twist_gain: float = 1.0, host: str = "127.0.0.1",
                 colour: dict[str, str] | None = None) -> None:
        meshcat, g = meshcat_module()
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
                node.set_object(shape, g.MeshLambertMaterial(color=hex_colour(rgba)))
                node.set_transform(geom.local)

    def _add_bench(self, name: str, place: np.ndarray, g) -> None:
        root = self.vis["marc"][name]
        root.set_transform(matrix(place, [0, 0, 0, 1]))
        colour = int(self.colour[name][1:], 16)
        for geom in self.scene.geoms:
            if geom.world:
                continue
            shape, rgba = self.scene.geometry(geom)
            node = root["bench"][geom.group][geom.name]
            node.set_object(shape, g.MeshLambertMaterial(color=hex_colour(rgba)))
            node.set_transform(geom.local)
            if geom.is_disc1:
                ghost = root["ghost"][geom.name]
                ghost.set_object(shape, g.MeshLambertMaterial(color=0x2e86de,
                                                              opacity=GHOST_OPACITY))
                ghost.set_transform(geom.local)
        root["tile"].set_object(g.Box([TILE[0], TILE[1], 0.004]),
                                g.MeshLambertMaterial(color=colour, opacity=0.6))
        root["tile"].set_transform(matrix([0.0, 0.0, 0.002], [0, 0, 0, 1]))
        root["sleeve"].set_object(g.Box([0.036, 0.036, BAR_HEIGHT]),
                                  g.MeshLambertMaterial(color=colour, opacity=0.25))
        root["sleeve"].set_transform(matrix([0.0, 0.0, BAR_POS[2] + BAR_HEIGHT / 2],
                                             [0, 0, 0, 1]))
        root["error"].set_object(g.Box([0.03, 0.03, 1.0]), g.MeshLambertMaterial(color=colour))
        # Read by the page's labels (marc.view.meshcat_server.LABELS).
        root.set_property("marc_colour", self.colour[name])
        root.set_property("marc_label_at", [float(v) for v in label_at()])

    def _aim(self, places: np.ndarray) -> None:
        """Point the camera at the benches from :data:`AZIMUTH`, :data:`ELEVATION`, just
        far enough that every bench, gauge and label is in the view."""
        corners = np.array([[x, y, z] for x in (-TILE[0] / 2, TILE[0] / 2)
                            for y in (-TILE[1] / 2, TILE[1] / 2)
                            for z in (0.0, BAR_POS[2] + BAR_HEIGHT)] + [label_at()])
        points = (places[:, None, :] + corners[None]).reshape(-1, 3) if len(places) else corners
        target, d = fit_camera(points)
        # The camera orbits the origin (three.js's OrbitControls look at the origin of the
        # world, not of the camera's parent frame): the benches move there instead.
        self.vis["marc"].set_transform(matrix(-target, [0, 0, 0, 1]))
        eye = d * directions()[0]       # meshcat's camera frame is y-up: (x, z, -y)
        camera = self.vis["/Cameras/default/rotated/<object>"]
        camera.set_property("position", [float(eye[0]), float(eye[2]), float(-eye[1])])
        camera.set_property("fov", FOV)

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
                root["bench"][group].set_transform(matrix(*pose))
            root["ghost"].set_transform(matrix(*ghost))
            root["error"].set_transform(matrix(BAR_POS + [0, 0, bar / 2], [0, 0, 0, 1],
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
            As :func:`marc.results.read_log` (at least ``t``, ``theta_d``, ``theta1``,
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
            largest error among the keyframes is drawn ``BAR_HEIGHT`` high.
        """
        import meshcat.animation as ma
        period = speed / fps
        stride, frames = keyframes({n: log[n]["t"] for n in self.controllers if n in log},
                                   period, max_frames)
        self.keyframe_period = stride * period
        peak = max((float(np.max(np.abs(log[n]["error"][k]))) for n, (_, k) in frames.items()),
                   default=0.0)
        self.peak_error = peak
        scale = BAR_HEIGHT / peak if peak > 0 else 0.0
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
                                            [float(v) for v in BAR_POS + [0, 0, bar / 2]])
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
        chunk : marc.sim.scheduler.Chunk
            Its next ticks.
        """
        now = time.monotonic()
        if now - self._last < self.period or controller not in self.viewer.controllers:
            return
        self._last = now
        self.updates += 1
        last = (float(chunk.theta1[-1]), float(chunk.theta2[-1]), float(chunk.theta_d[-1]))
        self.viewer.show({controller: last}, self.error_scale)
