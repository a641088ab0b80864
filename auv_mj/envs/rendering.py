"""The tracking env's frames: an offscreen renderer that works without a display, and a
picture a person can judge an episode by.

:func:`make_renderer` makes a :class:`mujoco.Renderer` on the backend
:mod:`auv_mj.envs.gl_backend` chose (EGL or OSMesa when there is no display), and says once
which one that is. :func:`draw` adds to MuJoCo's scene of the hull (the vehicle) the desired
path around the current time (dark line), the desired point now (green sphere: eta_d(t), the
position the reward compares against) joined to the hull by a thin red line (the tracking
error), the vehicle's trail (blue line), a yellow arrow along its heading that keeps it visible
when the 1.3 m hull is a few pixels, and the water plane with a grid (one line every
:data:`GRID_STEP` m), from a camera above the scene, north (+y) up the picture like the
paper's Figure 3, far enough to keep the vehicle, the desired point and the recent trail in
view.
"""

from __future__ import annotations

import collections
import itertools
import math
import warnings
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from auv_mj.envs import gl_backend

RENDER_HELP = (
    "render_mode='rgb_array' draws through mujoco.Renderer, which needs an offscreen OpenGL "
    "context; on a machine without a display auv_mj.envs picks MUJOCO_GL=egl (a GPU driver or "
    "Mesa's EGL: Debian libegl1 and libgl1-mesa-dri) or MUJOCO_GL=osmesa (libOSMesa) when "
    "it is imported before mujoco; set MUJOCO_GL yourself before Python imports mujoco "
    "otherwise"
)

TRAIL_SECONDS = 30.0  # s of the vehicle's past path drawn
PATH_BEHIND, PATH_AHEAD, PATH_STEP = 15.0, 30.0, 0.5  # s of the desired path drawn, s apart
MIN_VIEW = 8.0  # m: the smallest square of water in view (the hull is 1.3 m)
GRID_STEP = 5.0  # m
COLORS = {
    "path": (0.1, 0.1, 0.1, 1.0),
    "desired": (0.2, 0.8, 0.2, 1.0),
    "error": (0.85, 0.2, 0.2, 1.0),
    "trail": (0.12, 0.47, 0.71, 1.0),
    "grid": (0.93, 0.95, 0.97, 1.0),
    "water": (0.72, 0.80, 0.87, 1.0),
    "vehicle": (0.94, 0.78, 0.16, 1.0),
}
EMISSION = 0.6  # of the drawn geoms: their colours read the same from any camera angle
_SAID: list[bool] = []  # the backend has been announced (once per process)


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A :class:`mujoco.Renderer` on a headless backend where there is no display, or
    RuntimeError naming MUJOCO_GL when no offscreen OpenGL context can be made."""
    try:
        renderer = _renderer(model, height, width)
    except Exception as exc:
        raise RuntimeError(
            f"{RENDER_HELP} (MuJoCo could not make one: {type(exc).__name__}: {exc})"
        ) from exc
    if gl_backend.CHOSEN and not _SAID:
        _SAID.append(True)
        name = gl_backend.CHOSEN[0]
        warnings.warn(
            f"auv_mj.envs: no display, so frames are rendered offscreen with MuJoCo's "
            f"{name} backend (MUJOCO_GL={name}; set MUJOCO_GL to choose another)",
            RuntimeWarning,
            stacklevel=3,
        )
    return renderer


def _renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """``mujoco.Renderer``; when mujoco was imported before :mod:`auv_mj.envs` on a machine
    without a display (so it chose GLFW), the headless backend's context class is handed to
    the renderer for this construction (MuJoCo's renderer reads ``gl_context.GLContext`` when
    it is made)."""
    from mujoco.rendering.classic import gl_context

    chosen = getattr(gl_context.GLContext, "__module__", "")
    if gl_backend.has_display() or not chosen.startswith("mujoco.glfw"):
        return mujoco.Renderer(model, height, width)
    name = gl_backend.choose() or (gl_backend.CHOSEN or [None])[0]
    if name is None:
        return mujoco.Renderer(model, height, width)  # fails, and the error says why
    gl_backend.CHOSEN[:] = [name]
    if name == "egl":
        from mujoco.egl import GLContext
    else:
        from mujoco.osmesa import GLContext
    previous = gl_context.GLContext
    gl_context.GLContext = GLContext
    try:
        return mujoco.Renderer(model, height, width)
    finally:
        gl_context.GLContext = previous


class Trail:
    """The vehicle's last :data:`TRAIL_SECONDS` of positions, one per control period."""

    def __init__(self, period: float) -> None:
        self.points: collections.deque[tuple[float, float]] = collections.deque(
            maxlen=max(2, round(TRAIL_SECONDS / period))
        )

    def restart(self, x: float, y: float) -> None:
        self.points.clear()
        self.points.append((x, y))

    def add(self, x: float, y: float) -> None:
        self.points.append((x, y))


def desired_path(sample: Callable[[float], object], t: float) -> np.ndarray:
    """(x_d, y_d) of the desired path from :data:`PATH_BEHIND` s before ``t`` to
    :data:`PATH_AHEAD` s after it (not before 0), every :data:`PATH_STEP` s."""
    times = np.arange(max(0.0, t - PATH_BEHIND), t + PATH_AHEAD + 1e-9, PATH_STEP)
    refs = [sample(float(s)) for s in times]
    return np.array([(r.x, r.y) for r in refs], dtype=float).reshape(-1, 2)


def camera_for(points: np.ndarray) -> mujoco.MjvCamera:
    """A free camera above the centre of ``points`` (n x 2), looking north (+y) and down,
    far enough for all of them and :data:`MIN_VIEW` m of water."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = max(float(np.max(hi - lo)) * 1.5, MIN_VIEW)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (*((lo + hi) / 2.0), 0.0)
    camera.distance = extent / (2.0 * math.tan(math.radians(45.0) / 2.0))  # MuJoCo's fovy 45
    camera.azimuth = 90.0  # looking along +y: x to the right, y up the picture
    camera.elevation = -80.0
    return camera


def _segment(scene: mujoco.MjvScene, a, b, width: float, color) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                        np.eye(3).ravel(), np.asarray(color, dtype=np.float32))  # fmt: skip
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width,
                         np.array((a[0], a[1], 0.0)), np.array((b[0], b[1], 0.0)))  # fmt: skip
    geom.emission = EMISSION  # flat colours, whatever the light
    scene.ngeom += 1


def _polyline(scene: mujoco.MjvScene, points: Sequence, width: float, color) -> None:
    for a, b in itertools.pairwise(points):
        _segment(scene, a, b, width, color)


def _geom(scene: mujoco.MjvScene, kind, size, pos, mat, color, emission=EMISSION) -> None:
    if scene.ngeom < scene.maxgeom:
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], kind, np.asarray(size, float),
                            np.asarray(pos, float), np.asarray(mat, float).ravel(),
                            np.asarray(color, dtype=np.float32))  # fmt: skip
        scene.geoms[scene.ngeom].emission = emission
        scene.ngeom += 1


def _grid(scene: mujoco.MjvScene, centre: np.ndarray, half: float, width: float) -> None:
    """The water plane (a thin box just below z = 0) and grid lines on it."""
    _geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (half, half, 0.01), (*centre, -0.3), np.eye(3),
          COLORS["water"], emission=0.1)  # fmt: skip
    lo = np.floor((centre - half) / GRID_STEP) * GRID_STEP
    hi = np.ceil((centre + half) / GRID_STEP) * GRID_STEP
    for x in np.arange(lo[0], hi[0] + 1e-9, GRID_STEP):
        _segment(scene, (x, lo[1]), (x, hi[1]), width, COLORS["grid"])
    for y in np.arange(lo[1], hi[1] + 1e-9, GRID_STEP):
        _segment(scene, (lo[0], y), (hi[0], y), width, COLORS["grid"])


def draw(
    renderer: mujoco.Renderer,
    data: mujoco.MjData,
    pose: Sequence[float],
    desired: tuple[float, float],
    path: np.ndarray,
    trail: Trail,
) -> np.ndarray:
    """The frame (height x width x 3, uint8) of the vehicle at ``pose`` (x, y, psi), the
    desired point now, the desired ``path`` (n x 2) and the ``trail``."""
    x, y, psi = (float(p) for p in pose[:3])
    recent = np.array(trail.points, dtype=float).reshape(-1, 2)
    inview = np.vstack([[(x, y), desired], recent])
    camera = camera_for(inview)
    renderer.update_scene(data, camera=camera)
    scene = renderer.scene
    width = camera.distance * 0.004  # m: about two pixels at 480 x 360
    _grid(scene, np.asarray(camera.lookat[:2]), camera.distance, 0.5 * width)
    _polyline(scene, path, width, COLORS["path"])
    _polyline(scene, recent, 1.5 * width, COLORS["trail"])
    _segment(scene, (x, y), desired, 0.6 * width, COLORS["error"])
    _geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (max(0.15, 4.0 * width), 0, 0),
          (desired[0], desired[1], 0.0), np.eye(3), COLORS["desired"])  # fmt: skip
    # the heading arrow: MuJoCo's arrow points along its frame's z axis
    c, s = math.cos(psi), math.sin(psi)
    frame = np.array([[0.0, -s, c], [0.0, c, s], [-1.0, 0.0, 0.0]])  # columns: x', y', z'
    length, nose = 20.0 * width, 0.7  # m: from the hull's nose on, so the hull stays in sight
    _geom(scene, mujoco.mjtGeom.mjGEOM_ARROW, (3.0 * width, 3.0 * width, length),
          (x + nose * c, y + nose * s, 0.3), frame, COLORS["vehicle"])  # fmt: skip
    return renderer.render()
