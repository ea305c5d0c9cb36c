"""The viewer's scene: the compiled MuJoCo model's geoms, their poses at given angles, and
where the benches and the camera stand (a row of benches per :data:`ROW_LENGTH`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from matplotlib.colors import to_hex

from marc.sim.plant import model_path

__all__ = ["SceneModel", "layout", "colours", "directions", "fit_camera", "label_at",
           "hex_colour", "matrix", "pose", "quat_mul", "meshcat_module", "SPACING", "ROW_SPACING",
           "ROW_LENGTH", "GHOST_OPACITY", "BAR_HEIGHT", "BAR_POS", "TILE", "AZIMUTH", "ELEVATION",
           "FOV", "ASPECT"]


if TYPE_CHECKING:
    pass

SPACING = 0.45
"""Distance between neighbouring benches of a row, across the view [m]."""

ROW_SPACING = 0.8
"""Distance between two rows of benches, along the view [m]."""

ROW_LENGTH = 4
"""Benches in a row at most: 5 controllers stand 3 + 2, 8 stand 4 + 4."""

GHOST_OPACITY = 0.35
BAR_HEIGHT = 0.15        # bar length for the largest error of the run [m]
BAR_POS = np.array([0.0, 0.0, 0.17])   # the bar grows up from here, above the hub [m]
TILE = (0.44, 0.14)      # the coloured tile a bench stands on, x by y [m]
AZIMUTH = math.radians(-37.0)   # of the camera, seen from the benches (0: along +x)
ELEVATION = math.radians(30.0)
FOV = 20.0               # vertical field of view [degrees]
ASPECT = 4 / 3           # narrowest window the camera fits the benches into


def directions() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors from the benches to the camera, to the right of the view and up it."""
    ca, sa, ce, se = (math.cos(AZIMUTH), math.sin(AZIMUTH), math.cos(ELEVATION),
                      math.sin(ELEVATION))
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
    back, right, _ = directions()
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


def meshcat_module():
    """meshcat and its geometry module, imported when a scene is first built.

    Returns
    -------
    tuple of 2 modules
    """
    import meshcat
    import meshcat.geometry as g
    return meshcat, g


def hex_colour(rgba: np.ndarray) -> int:
    """An RGBA colour (0 .. 1) as the 0xRRGGBB integer three.js takes.

    Parameters
    ----------
    rgba : ndarray, shape (4,)
        Red, green, blue, alpha.

    Returns
    -------
    int
    """
    r, gr, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgba[:3])
    return (r << 16) | (gr << 8) | b


def pose(pos: np.ndarray, mat: np.ndarray) -> tuple[list[float], list[float]]:
    """Position and three.js quaternion [x, y, z, w] of a MuJoCo world pose.

    Parameters
    ----------
    pos : ndarray, shape (3,)
        Position [m].
    mat : ndarray, shape (9,) or (3, 3)
        Rotation matrix.

    Returns
    -------
    position, quaternion : list of float
    """
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(mat, dtype=np.float64).reshape(9))
    return [float(v) for v in pos], [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


def matrix(pos, quat_xyzw, scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    """The 4x4 transform of a position, a quaternion [x, y, z, w] and a scale.

    Parameters
    ----------
    pos : sequence of 3 float
        Position [m].
    quat_xyzw : sequence of 4 float
        Rotation, three.js order.
    scale : sequence of 3 float
        Scale along each axis.

    Returns
    -------
    ndarray, shape (4, 4)
    """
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
            frame = matrix(*pose(d.xpos[group], d.xmat[group])) if group else np.eye(4)
            geom = matrix(*self._geom_pose(i))
            self.geoms.append(_Geom(m.geom(i).name or f"geom{i}", i,
                                    self.group_names.get(group, "static"), body == 0,
                                    body == disc1, np.linalg.solve(frame, geom)))

    def _geom_pose(self, i: int) -> tuple[list, list]:
        d = self.data
        pos, quat = pose(d.geom_xpos[i], d.geom_xmat[i])
        if self.model.geom_type[i] == mujoco.mjtGeom.mjGEOM_CYLINDER:
            quat = quat_mul(quat, [math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4)])
        return pos, quat                           # meshcat cylinders lie along y, MuJoCo's z

    def geometry(self, geom: _Geom, extent: float = 1.0):
        """meshcat geometry and RGBA colour of one geom (an infinite plane drawn
        ``extent`` + 0.6 m wide)."""
        _, g = meshcat_module()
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
        return {name: pose(d.xpos[g], d.xmat[g]) for g, name in self.group_names.items()}


def quat_mul(a, b):
    """The product a b of two quaternions [x, y, z, w].

    Parameters
    ----------
    a, b : sequence of 4 float
        Quaternions, three.js order.

    Returns
    -------
    list of 4 float
    """
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]


def fit_camera(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Where the camera looks and how far from there it stands to see all ``points``.

    The camera looks along -back (:func:`directions`) at the target, from ``d`` away; a
    point at q from the target appears at ``x = q.right / (d - q.back)``,
    ``y = q.up / (d - q.back)`` (tangents of its angles from the view's axis). ``d`` is the
    smallest distance that keeps every point within 90 % of the half-width of a window of
    :data:`ASPECT` and of its half-height, less the top 15 % (the legend's place); the
    target moves until the picture is centred in that room (near points look larger, so
    the middle of the points is not the middle of their picture).
    """
    back, right, up = directions()
    tan_v = math.tan(math.radians(FOV) / 2)
    half_width, top, bottom = 0.9 * tan_v * ASPECT, 0.75 * tan_v, 0.9 * tan_v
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


def label_at() -> np.ndarray:
    """Where a bench's label hangs, in the bench's frame: on the floor in front of it."""
    back, _, _ = directions()
    front = np.array([back[0], back[1], 0.0]) / math.hypot(back[0], back[1])
    return 0.22 * front
