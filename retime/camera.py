"""Views: project world points into a W x H viewport.

Screen space is pixels, origin at the top-left corner, x right, y down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retime.errors import RetimeError, SceneError
from retime.scene import Animation, Scene

PRESETS = ("front", "side", "top")

# camera-from-world rotations of the presets (rows: camera x, y, z axes in world coordinates)
_PRESET_AXES = {
    # looking down -Z from +Z: right = +X, up = +Y
    "front": np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
    # looking down -X from +X: right = -Z, up = +Y
    "side": np.array([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]]),
    # looking down -Y from +Y: right = +X, up = -Z
    "top": np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]),
}


def parse_viewport(text: str) -> tuple[int, int]:
    """Parse ``"WxH"`` into (width, height) pixels.

    Raises
    ------
    RetimeError
        Not two positive integers separated by ``x``.
    """
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise RetimeError(f"--viewport {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 1280x720") from None
    if w < 16 or h < 16 or w > 100000 or h > 100000:
        raise RetimeError(f"--viewport {text!r}: width and height must be between 16 and 100000 pixels")
    return w, h


@dataclass
class View:
    """A camera and a viewport.

    Attributes
    ----------
    name : str
    kind : {"orthographic", "perspective"}
    world_to_camera : ndarray, shape (4, 4)
        Camera looks down its -Z axis, +Y up.
    width, height : int
        Viewport size, pixels.
    fx, fy : float
        Pixels per scene unit (orthographic) or focal lengths in pixels
        (perspective).
    cx, cy : float
        Pixel of the optical axis.
    znear : float
        Nearest visible depth (perspective), scene units.
    """

    name: str
    kind: str
    world_to_camera: np.ndarray
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    znear: float = 0.0

    def camera_points(self, world: np.ndarray) -> np.ndarray:
        """World points (m, 3) in camera coordinates (m, 3)."""
        w = np.asarray(world, dtype=np.float64)
        M = self.world_to_camera
        return w @ M[:3, :3].T + M[:3, 3]

    def project(self, world: np.ndarray) -> np.ndarray:
        """Project world points.

        Parameters
        ----------
        world : ndarray, shape (m, 3)

        Returns
        -------
        ndarray, shape (m, 2)
            Pixels, origin top-left, y down.

        Raises
        ------
        RetimeError
            A perspective view with points behind the camera.
        """
        c = self.camera_points(world)
        if self.kind == "perspective":
            depth = -c[:, 2]
            if np.any(depth <= max(self.znear, 1e-12)):
                raise RetimeError(
                    f"view {self.name!r}: the path passes behind or too near the camera; "
                    "choose another view (e.g. --view front)"
                )
            x = self.cx + self.fx * c[:, 0] / depth
            y = self.cy - self.fy * c[:, 1] / depth
        else:
            x = self.cx + self.fx * c[:, 0]
            y = self.cy - self.fy * c[:, 1]
        return np.column_stack([x, y])

    def describe(self) -> dict:
        """JSON-ready description."""
        return {
            "name": self.name,
            "kind": self.kind,
            "viewport": [self.width, self.height],
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "world_to_camera": self.world_to_camera.tolist(),
        }


def preset_view(name: str, world_path: np.ndarray, width: int, height: int, margin: float = 0.1) -> View:
    """An orthographic preset view that frames a path.

    Parameters
    ----------
    name : {"front", "side", "top"}
    world_path : ndarray, shape (m, 3)
        The points to frame.
    width, height : int
        Viewport, pixels.
    margin : float
        Fraction of the viewport left empty on each side.
    """
    if name not in _PRESET_AXES:
        raise RetimeError(f"unknown view preset {name!r}; expected one of {', '.join(PRESETS)}")
    R = _PRESET_AXES[name]
    cam = np.asarray(world_path, dtype=np.float64) @ R.T
    lo = cam.min(axis=0)
    hi = cam.max(axis=0)
    centre = (lo + hi) / 2
    ext = np.maximum(hi - lo, 1e-12)
    usable_w = width * (1 - 2 * margin)
    usable_h = height * (1 - 2 * margin)
    scale = min(usable_w / ext[0], usable_h / ext[1])
    if not np.isfinite(scale) or (ext[0] < 1e-9 and ext[1] < 1e-9):
        scale = 1.0
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = -centre
    return View(name, "orthographic", M, width, height, scale, scale, width / 2, height / 2)


def camera_view(scene: Scene, name: str, width: int, height: int, animation: Animation | None = None) -> View:
    """The view of a scene camera, found by its node's or its camera's name.

    The camera's pose is taken at the animation's first key time.
    """
    hits = []
    for i, nd in enumerate(scene.nodes):
        if nd.camera is None:
            continue
        cam = scene.cameras[nd.camera]
        if nd.name == name or cam.name == name:
            hits.append(i)
    if not hits:
        names = []
        for nd in scene.nodes:
            if nd.camera is not None:
                names.append(repr(nd.name))
        known = ", ".join(names) if names else "none"
        raise SceneError(
            f"unknown camera {name!r}; the scene's cameras are {known}; presets: {', '.join(PRESETS)}"
        )
    i = hits[0]
    cam = scene.cameras[scene.nodes[i].camera]
    t0 = np.array([animation.start]) if animation is not None and animation.channels else np.array([0.0])
    M = scene.world_matrices(i, t0, animation)[0]
    try:
        W2C = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        raise SceneError(f"camera node {scene.nodes[i].name!r} has a singular transform") from None
    if cam.type == "orthographic":
        fx = (width / 2) / cam.xmag
        fy = (height / 2) / cam.ymag
        return View(scene.nodes[i].name, "orthographic", W2C, width, height, fx, fy, width / 2, height / 2)
    fy = (height / 2) / np.tan(cam.yfov / 2)
    fx = fy
    if cam.aspect:
        fx = fy * (width / height) / cam.aspect
    return View(scene.nodes[i].name, "perspective", W2C, width, height, fx, fy, width / 2, height / 2, cam.znear)


def make_view(
    scene: Scene,
    spec: str,
    world_path: np.ndarray,
    width: int,
    height: int,
    animation: Animation | None = None,
) -> View:
    """A preset name or a scene camera's name to a :class:`View`."""
    if spec in PRESETS:
        return preset_view(spec, world_path, width, height)
    return camera_view(scene, spec, width, height, animation)
