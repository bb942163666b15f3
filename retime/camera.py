"""Views: project world points into a W x H viewport.

Screen space is pixels, origin at the top-left corner, x right, y down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retime.errors import RetimeError, SceneError
from retime.scene import Animation, Scene, Target

PRESETS = ("front", "side", "top")
"""Orthographic preset views; :func:`make_view` also takes ``fit``, ``orbit:AZ,EL`` and ``values``."""

VALUES = "values"
"""The view of a channel target's values (:func:`values_view`), the default for a non-spatial target."""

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
        out = w @ M[:3, :3].T
        if out.ndim == 2 and out.shape[1] == 3:
            for c in range(3):  # the translation a column at a time: the same sums, without a broadcast over rows of 3
                out[:, c] += M[c, 3]
            return out
        return out + M[:3, 3]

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


def _framed(name: str, R: np.ndarray, world_path: np.ndarray, width: int, height: int, margin: float) -> View:
    """An orthographic view with camera-from-world rotation ``R`` that frames a path.

    Parameters
    ----------
    name : str
    R : ndarray, shape (3, 3)
        Rows: the camera's x (right), y (up) and z (towards the viewer) axes
        in world coordinates; the camera looks down its -z.
    world_path : ndarray, shape (m, 3)
        The points to frame, scene units.
    width, height : int
        Viewport, pixels.
    margin : float
        Fraction of the viewport left empty on each side.
    """
    cam = np.asarray(world_path, dtype=np.float64) @ R.T
    # a column at a time: the same values, many times faster than numpy's min(axis=0) over 3 columns
    lo = np.array([cam[:, i].min() for i in range(cam.shape[1])])
    hi = np.array([cam[:, i].max() for i in range(cam.shape[1])])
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
    return _framed(name, _PRESET_AXES[name], world_path, width, height, margin)


# --------------------------------------------------------------------------- fit and orbit views
def _path_points(world_path: np.ndarray, what: str) -> np.ndarray:
    p = np.asarray(world_path, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1:
        raise RetimeError(f"{what}: world_path must be an (m, 3) array of points with m >= 1, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise RetimeError(f"{what}: world_path holds NaN or infinite coordinates")
    return p


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


_WORLD = np.eye(3)


def _perpendicular(d: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to unit ``d``: world +Z, else +X, made perpendicular to it."""
    for axis in (_WORLD[2], _WORLD[0]):
        v = axis - (axis @ d) * d
        if np.linalg.norm(v) > 0.2:
            return _unit(v)
    return _unit(_WORLD[1] - (_WORLD[1] @ d) * d)  # not reached: d cannot be near both Z and X


_FACING = np.ones(3) / np.sqrt(3.0)


def _orient_normal(n: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """``n`` or ``-n``: the one on the side of (1, 1, 1), ties broken towards +Z, else +X, else +Y.

    For the axis planes this puts the camera at +Z (XY plane), +X (YZ) and
    +Y (XZ, looking down); the sign only flips for planes whose normal is
    perpendicular to (1, 1, 1), at least 35 degrees from any axis, so noise
    on a path near an axis plane never turns the camera round.
    """
    f = float(n @ _FACING)
    if abs(f) > tol:
        return n if f > 0 else -n
    for k in (2, 0, 1):
        if abs(n[k]) > tol:
            return n if n[k] > 0 else -n
    return n


def _plane(p: np.ndarray) -> tuple[np.ndarray, float, np.ndarray | None]:
    """Normal (oriented), flatness and the largest-spread axis (None for a point) of points (m, 3)."""
    c = p - p.mean(axis=0)
    if p.shape[0] < 2:
        s = np.zeros(3)
        vt = _WORLD
    else:
        _u, s, vt = np.linalg.svd(c, full_matrices=False)
        s = np.concatenate([s, np.zeros(3 - s.shape[0])])
        if vt.shape[0] < 3:
            vt = np.vstack([vt, np.zeros((3 - vt.shape[0], 3))])
    scale = float(np.abs(p).max()) if p.size else 0.0
    if not s[0] > 1e-12 * max(scale, 1e-300):
        # a point: any plane; the front one
        return _WORLD[2].copy(), 0.0, None
    d = _unit(vt[0])
    if not s[1] > 1e-9 * s[0]:
        # a line: any plane containing it; the one facing +Z (else +X) most
        return _orient_normal(_perpendicular(d)), 0.0, d
    n = _unit(vt[2]) if np.linalg.norm(vt[2]) > 0 else _unit(np.cross(vt[0], vt[1]))
    return _orient_normal(n), float(s[2] / s[0]), d


def plane_fit(world_path: np.ndarray) -> tuple[np.ndarray, float]:
    """The plane that best fits a path (least squares, through its centroid).

    Parameters
    ----------
    world_path : ndarray, shape (m, 3)
        Points, scene units.

    Returns
    -------
    normal : ndarray, shape (3,)
        Unit normal (the direction of least spread), on the side of
        (1, 1, 1) (so +Z for the XY plane, +X for YZ, +Y for XZ; ties broken
        towards +Z, else +X, else +Y).  For a line (no unique plane), the
        perpendicular nearest +Z (else +X); for a point, +Z.
    flatness : float
        Smallest over largest singular value of the centred points: 0 for
        a planar path (and a line or a point), up to 1 for a path spread
        evenly in 3-D.

    Raises
    ------
    RetimeError
        ``world_path`` is not an (m, 3) array of finite numbers.
    """
    n, flat, _d = _plane(_path_points(world_path, "plane_fit"))
    return n, flat


def fit_view(world_path: np.ndarray, width: int, height: int, margin: float = 0.1) -> View:
    """The suggested view: orthographic, looking along the normal of the path's best-fit plane.

    The camera sits on the side of the plane given by :func:`plane_fit`
    (+Z for the XY plane, +X for YZ, above for XZ).  Screen up is world +Y
    projected into the plane when that projection is long enough (more
    than 0.2); for a (nearly) horizontal plane, seen from above, it is
    world -Z projected into the plane, as in the ``top`` preset.  Screen
    right completes a right-handed camera (right = up x towards-viewer).
    A path in the XY plane gets exactly the ``front`` preset's projection,
    one in the XZ plane the ``top`` preset's, one in the YZ plane the
    ``side`` preset's.  A line or a point gets a valid view (a plane
    containing it, see :func:`plane_fit`).  The path is framed as
    :func:`preset_view` does.

    Parameters
    ----------
    world_path : ndarray, shape (m, 3)
        The points to view and frame, scene units.
    width, height : int
        Viewport, pixels.
    margin : float
        Fraction of the viewport left empty on each side.

    Returns
    -------
    View
        Named ``"fit"``.
    """
    p = _path_points(world_path, "fit_view")
    n, _flat, _d = _plane(p)
    up = _WORLD[1] - (_WORLD[1] @ n) * n
    if not np.linalg.norm(up) > 0.2:
        # a (nearly) horizontal plane, seen from above: up is -Z in the plane, as in the top preset
        up = -_WORLD[2] - (-_WORLD[2] @ n) * n
    up = _unit(up)
    right = np.cross(up, n)
    R = np.vstack([right, up, n])
    return _framed("fit", R, p, width, height, margin)


def _cos_sin_deg(deg: float) -> tuple[float, float]:
    """cos and sin of an angle in degrees, exact at multiples of 90."""
    q, r = divmod(float(deg), 90.0)
    if r == 0.0:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(q) % 4]
    a = np.radians(deg)
    return float(np.cos(a)), float(np.sin(a))


def orbit_axes(azimuth: float, elevation: float) -> np.ndarray:
    """Camera-from-world rotation of an orbit view (rows: camera x, y, z in world coordinates).

    The ``front`` camera turned by ``azimuth`` degrees about world +Y
    (right-handed: 90 brings it to +X, the ``side`` preset), then raised by
    ``elevation`` degrees (clamped to [-90, 90]; positive puts the camera
    above, looking down; 90 at azimuth 0 is the ``top`` preset).
    """
    el = float(np.clip(elevation, -90.0, 90.0))
    ca, sa = _cos_sin_deg(azimuth)
    ce, se = _cos_sin_deg(el)
    right = np.array([ca, 0.0, -sa])
    up = np.array([-se * sa, ce, -se * ca])
    back = np.array([ce * sa, se, ce * ca])
    return np.vstack([right, up, back])


def orbit_view(
    world_path: np.ndarray, azimuth: float, elevation: float, width: int, height: int, margin: float = 0.1
) -> View:
    """An orthographic view orbiting the ``front`` view, framing a path.

    Parameters
    ----------
    world_path : ndarray, shape (m, 3)
        The points to frame, scene units.
    azimuth : float
        Degrees about world +Y from the front view (90: the ``side`` preset).
    elevation : float
        Degrees up from the horizon, clamped to [-90, 90] (positive: camera
        above, looking down; 90 with azimuth 0: the ``top`` preset).
    width, height : int
        Viewport, pixels.
    margin : float
        Fraction of the viewport left empty on each side.

    Returns
    -------
    View
        Named ``"orbit:AZ,EL"`` (elevation after clamping).

    Raises
    ------
    RetimeError
        A non-finite angle.
    """
    if not (np.isfinite(azimuth) and np.isfinite(elevation)):
        raise RetimeError(f"orbit_view: azimuth and elevation must be finite degrees, got {azimuth!r}, {elevation!r}")
    el = float(np.clip(elevation, -90.0, 90.0))
    p = _path_points(world_path, "orbit_view")
    return _framed(f"orbit:{float(azimuth):g},{el:g}", orbit_axes(azimuth, el), p, width, height, margin)


def parse_orbit(spec: str) -> tuple[float, float]:
    """``"orbit:AZ,EL"`` to (azimuth, elevation) in degrees.

    Raises
    ------
    RetimeError
        Not ``orbit:`` followed by two finite numbers separated by a comma.
    """
    head, _, rest = spec.partition(":")
    vals: list[float] = []
    if head == "orbit":
        try:
            vals = [float(v) for v in rest.split(",")]
        except ValueError:
            vals = []
    if len(vals) != 2 or not all(np.isfinite(vals)):
        raise RetimeError(
            f"view {spec!r}: expected orbit:AZIMUTH,ELEVATION in degrees, e.g. orbit:30,15 "
            "(azimuth about +Y from the front view, elevation up from the horizon)"
        )
    return vals[0], vals[1]


VIEW_SPECS_HELP = (
    "front, side, top: orthographic presets looking down -Z, -X, -Y; "
    "fit: orthographic, looking straight at the plane that best fits the path; "
    "orbit:AZ,EL: the front view turned AZ degrees about +Y, then raised EL degrees "
    "(e.g. orbit:30,15; orbit:90,0 is side, orbit:0,90 is top); "
    "values: a channel's values (weights, a colour) filling the viewport, the default for such a target; "
    "or the name of a camera in the scene"
)
"""What :func:`make_view` accepts, for a command line's help."""


def values_view(values: np.ndarray, width: int, height: int, margin: float = 0.1) -> View:
    """The view of a channel's values (up to three components), each screen axis filling the viewport.

    One component is drawn along screen x (the path a horizontal line at
    mid-height); two are x and y (up); three are first brought to a
    common scale (each divided by its range, a range under a thousandth
    of the largest counting as that) and then seen square-on to the plane
    that fits them best (:func:`fit_view`), so a change in any of them
    shows.  Screen x and y are scaled separately to fill the viewport
    inside ``margin``: the components of a channel share no geometry.

    Parameters
    ----------
    values : ndarray, shape (m, 3)
        The components as coordinates, zero-padded (what
        :meth:`retime.scene.Scene.world_points` gives for a channel target),
        in the channel's units.
    width, height : int
        Viewport, pixels.
    margin : float
        Fraction of the viewport left empty on each side.

    Returns
    -------
    View
        Orthographic, named ``"values"``; its ``world_to_camera`` holds the
        per-component scaling, so ``fx`` and ``fy`` are pixels per unit of
        the scaled values.
    """
    p = _path_points(values, "values_view")
    lo, hi = p.min(axis=0), p.max(axis=0)
    ext = hi - lo
    big = float(ext.max())
    used = int(np.max(np.nonzero(ext > 0)[0])) + 1 if big > 0 else 1
    if used <= 2:
        R = _PRESET_AXES["front"]
    else:
        norm = 1.0 / np.maximum(ext, 1e-3 * big)
        R = fit_view(p * norm, width, height, margin).world_to_camera[:3, :3] @ np.diag(norm)
    cam = p @ R.T
    clo, chi = cam.min(axis=0), cam.max(axis=0)
    centre = (clo + chi) / 2
    cext = chi - clo
    usable_w = width * (1 - 2 * margin)
    usable_h = height * (1 - 2 * margin)
    fx = usable_w / cext[0] if cext[0] > 1e-12 * max(big, 1e-300) else 1.0
    fy = usable_h / cext[1] if cext[1] > 1e-12 * max(big, 1e-300) else fx
    if cext[0] <= 1e-12 * max(big, 1e-300):
        fx = fy
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = -centre
    return View(VALUES, "orthographic", M, width, height, float(fx), float(fy), width / 2, height / 2)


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
            "; also fit and orbit:AZ,EL (e.g. orbit:30,15)"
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
    """A view spec to a :class:`View` (see :data:`VIEW_SPECS_HELP`).

    ``front``, ``side``, ``top`` (presets), ``fit`` (:func:`fit_view`),
    ``orbit:AZ,EL`` (:func:`orbit_view`, degrees), ``values``
    (:func:`values_view`), else the name of a scene camera.  The built-in
    names win over a camera of the same name.

    Raises
    ------
    RetimeError
        A malformed ``orbit:`` spec; :class:`SceneError` for an unknown camera.
    """
    if spec in PRESETS:
        return preset_view(spec, world_path, width, height)
    if spec == "fit":
        return fit_view(world_path, width, height)
    if spec.startswith("orbit:"):
        az, el = parse_orbit(spec)
        return orbit_view(world_path, az, el, width, height)
    if spec == VALUES:
        return values_view(world_path, width, height)
    return camera_view(scene, spec, width, height, animation)


def view_spec_for(target: Target, spec: str | None, scene: Scene | None = None) -> str:
    """The view spec to use for ``target``: ``spec``, or the default (``values`` for a channel target, else ``front``).

    Raises
    ------
    RetimeError
        A channel target given a scene camera: a camera shows positions,
        and a channel's values are not positions.
    """
    if spec is None:
        return VALUES if not target.spatial else "front"
    if not target.spatial and not (spec in PRESETS or spec in ("fit", VALUES) or spec.startswith("orbit:")):
        what = target.label(scene) if scene is not None else "the target"
        raise RetimeError(
            f"--view {spec!r}: {what} is a channel's values, not a position a camera could see; use values (the "
            f"default), fit, orbit:AZ,EL or {', '.join(PRESETS)}"
        )
    return spec
