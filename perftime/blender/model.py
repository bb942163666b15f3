"""The part of the Blender extension that needs no Blender: rigs, views and the retiming call.

A :class:`Rig` is the chain of transforms that places the target: objects
(and pose bones) from the root down to the target, each with a static
matrix ``pre`` between its parent's world matrix and its own animated
``matrix_basis``::

    world(node) = world(parent) @ pre @ T(location) @ R(rotation) @ S(scale)

For an object, ``pre`` is its ``matrix_parent_inverse`` (identity for a
root).  For a pose bone (default inheritance), it is the bone's rest
matrix relative to its parent bone's rest matrix (``bone.matrix_local`` of
the parent inverted, times the bone's), or the bone's rest matrix for a
root bone, whose parent is then the armature object.  Rotation follows the
node's ``rotation_mode`` (Euler orders, quaternion ``(w, x, y, z)``,
axis-angle) as Blender composes it.

The animated values come from F-curves (:class:`~perftime.blender.fcurves.FCurveData`);
:meth:`Rig.world_points` takes already sampled values, so inside Blender
they come from ``FCurve.evaluate`` (exact for every interpolation and
modifier) and here, without Blender, from :func:`evaluate_fcurve`.

:func:`retime_rig` runs :func:`retime.retime.retime_animation` on a rig:
the channels become scalar channels of a :class:`retime.scene.Scene` with
the same node hierarchy (for the knots and the per-segment handle
scaling), the motion path is sampled from the rig, and the retimed keys are
handed back as new F-curve snapshots.  Units: Blender units (metres) for
space, seconds inside the core (``frame / fps``), frames for F-curves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from perftime.blender.fcurves import FCurveData, FCurveError, retimed_fcurve, to_curve
from retime.scene import quat_to_matrix

TRANSFORM_PROPS = ("location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale")
EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
_PROP_PATH = {"location": "translation", "rotation_euler": "rotation", "rotation_quaternion": "rotation",
              "rotation_axis_angle": "rotation", "scale": "scale"}
_PROP_DIM = {"location": 3, "rotation_euler": 3, "rotation_quaternion": 4, "rotation_axis_angle": 4, "scale": 3}


class RigError(ValueError):
    """A rig or view that cannot be retimed; the message says what to change."""


# ============================================================================ rig
@dataclass
class RigNode:
    """One transform of the chain: an object or a pose bone.

    Attributes
    ----------
    name : str
        Object name, or ``"Armature:Bone"`` for a bone.
    parent : int or None
        Index of the parent node in :attr:`Rig.nodes`.
    pre : ndarray, shape (4, 4)
        Static matrix between the parent's world matrix and this node's basis.
    location : ndarray, shape (3,)
        Static location (used where no F-curve animates a component), Blender units.
    rotation_mode : str
        ``"QUATERNION"``, ``"AXIS_ANGLE"`` or an Euler order (``"XYZ"`` ...).
    rotation_euler : ndarray, shape (3,)
        Radians.
    rotation_quaternion : ndarray, shape (4,)
        ``(w, x, y, z)``, Blender's order.
    rotation_axis_angle : ndarray, shape (4,)
        ``(angle, x, y, z)``, radians.
    scale : ndarray, shape (3,)
    prefix : str
        What the node's F-curve data paths start with: ``""`` for an
        object, ``'pose.bones["Bone"].'`` for a bone.
    owner : str
        Name of the ID whose action holds the node's F-curves (the object,
        or the armature object for a bone).
    fcurves : list of FCurveData
        The node's transform F-curves.
    ignore_location : bool
        A connected bone: Blender ignores its location.
    """

    name: str
    parent: int | None = None
    pre: np.ndarray = field(default_factory=lambda: np.eye(4))
    location: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation_mode: str = "XYZ"
    rotation_euler: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation_quaternion: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    rotation_axis_angle: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0, 0.0]))
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    prefix: str = ""
    owner: str = ""
    fcurves: list[FCurveData] = field(default_factory=list)
    ignore_location: bool = False

    def __post_init__(self) -> None:
        self.pre = np.asarray(self.pre, dtype=np.float64).reshape(4, 4)
        for name, n in (("location", 3), ("rotation_euler", 3), ("rotation_quaternion", 4),
                        ("rotation_axis_angle", 4), ("scale", 3)):
            setattr(self, name, np.asarray(getattr(self, name), dtype=np.float64).reshape(n))
        if self.rotation_mode not in EULER_ORDERS + ("QUATERNION", "AXIS_ANGLE"):
            raise RigError(f"{self.name}: rotation mode {self.rotation_mode!r} is not a Blender rotation mode")
        self.owner = self.owner or self.name

    def prop(self, fc: FCurveData) -> str | None:
        """The transform property an F-curve of this node animates (``"location"`` ...), or None."""
        if not fc.data_path.startswith(self.prefix):
            return None
        rest = fc.data_path[len(self.prefix):]
        return rest if rest in TRANSFORM_PROPS else None

    def active_rotation_prop(self) -> str:
        """The rotation property Blender reads in this node's rotation mode."""
        if self.rotation_mode == "QUATERNION":
            return "rotation_quaternion"
        if self.rotation_mode == "AXIS_ANGLE":
            return "rotation_axis_angle"
        return "rotation_euler"


def _axis_rot(axis: str, a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    m = a.shape[0]
    R = np.zeros((m, 3, 3))
    i = "XYZ".index(axis)
    j, k = [x for x in range(3) if x != i]
    R[:, i, i] = 1.0
    R[:, j, j] = c
    R[:, k, k] = c
    R[:, j, k] = -s
    R[:, k, j] = s
    if axis == "Y":  # right-handed about +Y: z' = -s x + c z  (rows j=x, k=z)
        R[:, j, k] = s
        R[:, k, j] = -s
    return R


def euler_matrices(euler: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices of Blender Euler angles.

    Parameters
    ----------
    euler : ndarray, shape (m, 3)
        X, Y, Z angles, radians.
    order : str
        Blender's rotation mode, e.g. ``"XYZ"``: X is applied first, so the
        matrix is ``Rz @ Ry @ Rx``.

    Returns
    -------
    ndarray, shape (m, 3, 3)
    """
    e = np.asarray(euler, dtype=np.float64).reshape(-1, 3)
    R = np.broadcast_to(np.eye(3), (e.shape[0], 3, 3)).copy()
    for axis in order:
        R = _axis_rot(axis, e[:, "XYZ".index(axis)]) @ R
    return R


def quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of quaternions ``(w, x, y, z)`` (normalised first, as Blender does), shape (m, 3, 3)."""
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    n = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(n > 0, q / np.where(n > 0, n, 1.0), np.array([1.0, 0, 0, 0]))
    return quat_to_matrix(q[:, [1, 2, 3, 0]])  # the core's (x, y, z, w) order


def axis_angle_matrices(aa: np.ndarray) -> np.ndarray:
    """Rotation matrices of ``(angle, x, y, z)`` (radians; the axis is normalised), shape (m, 3, 3)."""
    aa = np.asarray(aa, dtype=np.float64).reshape(-1, 4)
    axis = aa[:, 1:]
    n = np.linalg.norm(axis, axis=1, keepdims=True)
    axis = np.where(n > 0, axis / np.where(n > 0, n, 1.0), np.array([0.0, 0.0, 1.0]))
    half = aa[:, 0] / 2
    q = np.column_stack([np.cos(half), axis * np.sin(half)[:, None]])
    return quaternion_matrices(q)


@dataclass
class Rig:
    """The transform chain of a target, root first or in any order with parents before children.

    Attributes
    ----------
    nodes : list of RigNode
    fps : float
        Frames per second (``render.fps / render.fps_base``).
    """

    nodes: list[RigNode]
    fps: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise RigError(f"fps {self.fps!r}: expected a positive frame rate")
        for i, nd in enumerate(self.nodes):
            if nd.parent is not None and not (0 <= nd.parent < i):
                raise RigError(f"{nd.name}: parent index {nd.parent} must come before the node ({i})")

    def ancestors(self, node: int) -> list[int]:
        """The node and its ancestors, root last."""
        out = []
        i: int | None = node
        while i is not None:
            out.append(i)
            i = self.nodes[i].parent
        return out

    def channels(self, node: int) -> list[tuple[int, FCurveData]]:
        """(node index, F-curve) of every transform F-curve of ``node`` and its ancestors."""
        return [(i, fc) for i in reversed(self.ancestors(node)) for fc in self.nodes[i].fcurves
                if self.nodes[i].prop(fc) is not None]

    def key_frames(self, node: int) -> np.ndarray:
        """Sorted unique key frames of the channels that place ``node``."""
        ch = self.channels(node)
        if not ch:
            return np.zeros(0)
        return np.unique(np.concatenate([fc.co[:, 0] for _i, fc in ch]))

    def world_matrices(self, node: int, frames: np.ndarray, values: Callable[[int, FCurveData, np.ndarray], np.ndarray]
                       | None = None) -> np.ndarray:
        """World matrices of ``node`` at ``frames``.

        Parameters
        ----------
        node : int
        frames : ndarray, shape (m,)
            Frames (fractional allowed).
        values : callable, optional
            ``(node index, fcurve, frames) -> values (m,)``: the F-curve's
            value at those frames.  Default :func:`evaluate_fcurve`.

        Returns
        -------
        ndarray, shape (m, 4, 4)
        """
        f = np.atleast_1d(np.asarray(frames, dtype=np.float64))
        values = values or (lambda _i, fc, fr: evaluate_fcurve(fc, fr))
        M = None
        for i in reversed(self.ancestors(node)):
            L = self.basis_matrices(i, f, values)
            L = self.nodes[i].pre @ L
            M = L if M is None else M @ L
        assert M is not None
        return M

    def basis_matrices(self, i: int, f: np.ndarray, values) -> np.ndarray:
        """``matrix_basis`` of node ``i`` at frames ``f``, shape (m, 4, 4)."""
        nd = self.nodes[i]
        m = f.shape[0]
        props = {p: np.broadcast_to(getattr(nd, p), (m, _PROP_DIM[p])).copy() for p in TRANSFORM_PROPS}
        for fc in nd.fcurves:
            p = nd.prop(fc)
            if p is None:
                continue
            if not 0 <= fc.index < _PROP_DIM[p]:
                raise RigError(f"{nd.name}: F-curve {fc.label} has index {fc.index}; {p} has {_PROP_DIM[p]} components")
            props[p][:, fc.index] = values(i, fc, f)
        if nd.rotation_mode == "QUATERNION":
            R = quaternion_matrices(props["rotation_quaternion"])
        elif nd.rotation_mode == "AXIS_ANGLE":
            R = axis_angle_matrices(props["rotation_axis_angle"])
        else:
            R = euler_matrices(props["rotation_euler"], nd.rotation_mode)
        M = np.zeros((m, 4, 4))
        M[:, :3, :3] = R * props["scale"][:, None, :]
        if not nd.ignore_location:
            M[:, :3, 3] = props["location"]
        M[:, 3, 3] = 1.0
        return M

    def world_points(self, node: int, frames: np.ndarray, values=None, offset: np.ndarray | None = None) -> np.ndarray:
        """World positions of ``node``'s origin (or of ``offset`` in its frame) at ``frames``, shape (m, 3)."""
        M = self.world_matrices(node, frames, values)
        p = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64).reshape(3)
        return M[:, :3, :3] @ p + M[:, :3, 3]


def evaluate_fcurve(fc: FCurveData, frames: np.ndarray) -> np.ndarray:
    """Values of an F-curve at ``frames`` as Blender computes them, for CONSTANT, LINEAR and BEZIER keys.

    Constant extrapolation holds the end values; linear extrapolation
    continues along the end handle (Bézier) or the end segment.

    Raises
    ------
    FCurveError
        The curve has easing interpolations (evaluate those in Blender) or
        modifiers.
    """
    if fc.modifiers:
        raise FCurveError(f"{fc.label}: has F-curve modifiers; evaluate it in Blender")
    if any(s not in ("CONSTANT", "LINEAR", "BEZIER") for s in fc.interpolation[:-1]):
        raise FCurveError(f"{fc.label}: easing interpolations are evaluated by Blender, not here")
    f = np.atleast_1d(np.asarray(frames, dtype=np.float64))
    curve, _ = to_curve(fc, 1.0)
    out = curve.evaluate(f)[:, 0]
    if fc.extrapolation == "LINEAR" and fc.n_keys > 1:
        for end, sel in ((0, f < fc.co[0, 0]), (-1, f > fc.co[-1, 0])):
            if not np.any(sel):
                continue
            i = 0 if end == 0 else fc.n_keys - 1
            seg = 0 if end == 0 else fc.n_keys - 2
            if fc.interpolation[seg] == "BEZIER":
                h = fc.handle_left[i] if end == 0 else fc.handle_right[i]
                d = h - fc.co[i]
            elif fc.interpolation[seg] == "LINEAR":
                d = fc.co[1] - fc.co[0] if end == 0 else fc.co[-1] - fc.co[-2]
            else:
                d = np.array([1.0, 0.0])
            slope = d[1] / d[0] if d[0] != 0 else 0.0
            out[sel] = fc.co[i, 1] + slope * (f[sel] - fc.co[i, 0])
    return out


# ============================================================================ views
@dataclass
class CameraData:
    """A Blender camera seen at a render resolution.

    Attributes
    ----------
    name : str
    matrix_world : ndarray, shape (4, 4)
        The camera object's world matrix (its scale is ignored, as Blender does).
    type : {"PERSP", "ORTHO"}
    lens : float
        Focal length, millimetres.
    sensor_width, sensor_height : float
        Millimetres.
    sensor_fit : {"AUTO", "HORIZONTAL", "VERTICAL"}
    shift_x, shift_y : float
        Lens shift, fractions of the fitted image dimension.
    ortho_scale : float
        Width (or height, by the fit) of an orthographic view, Blender units.
    clip_start : float
    width, height : int
        Render size in pixels: ``resolution_x * resolution_percentage / 100`` (rounded down).
    """

    name: str
    matrix_world: np.ndarray
    type: str = "PERSP"
    lens: float = 50.0
    sensor_width: float = 36.0
    sensor_height: float = 24.0
    sensor_fit: str = "AUTO"
    shift_x: float = 0.0
    shift_y: float = 0.0
    ortho_scale: float = 6.0
    clip_start: float = 0.1
    width: int = 1920
    height: int = 1080

    def __post_init__(self) -> None:
        self.matrix_world = np.asarray(self.matrix_world, dtype=np.float64).reshape(4, 4)
        if self.type not in ("PERSP", "ORTHO"):
            raise RigError(f"camera {self.name!r}: type {self.type!r}; perftime handles perspective and "
                           "orthographic cameras (not panoramic)")
        if self.width < 16 or self.height < 16:
            raise RigError(f"camera {self.name!r}: render size {self.width}x{self.height} px is too small")


def render_size(resolution_x: int, resolution_y: int, percentage: int) -> tuple[int, int]:
    """Render size in pixels at a resolution percentage, as Blender rounds it."""
    return int(resolution_x * percentage / 100), int(resolution_y * percentage / 100)


def camera_view(cam: CameraData):
    """The :class:`retime.camera.View` of a Blender camera at its render size.

    Pixels: origin top-left, y down (so a point projected with
    ``bpy_extras.object_utils.world_to_camera_view`` at normalised ``(u, v)``
    is at ``(u W, (1 - v) H)``).
    """
    from retime.camera import View

    W, H = cam.width, cam.height
    R = cam.matrix_world[:3, :3]
    sc = np.linalg.norm(R, axis=0)
    if np.any(sc <= 0):
        raise RigError(f"camera {cam.name!r}: its world matrix has zero scale")
    M = np.eye(4)
    M[:3, :3] = R / sc
    M[:3, 3] = cam.matrix_world[:3, 3]
    W2C = np.linalg.inv(M)
    fit = cam.sensor_fit
    if fit == "AUTO":
        horizontal = W >= H
        sensor = cam.sensor_width
    elif fit == "HORIZONTAL":
        horizontal, sensor = True, cam.sensor_width
    else:
        horizontal, sensor = False, cam.sensor_height
    size = W if horizontal else H
    cx = W / 2 - cam.shift_x * size
    cy = H / 2 + cam.shift_y * size
    if cam.type == "ORTHO":
        f = size / cam.ortho_scale
        return View(cam.name, "orthographic", W2C, W, H, f, f, cx, cy)
    f = size * cam.lens / sensor
    return View(cam.name, "perspective", W2C, W, H, f, f, cx, cy, cam.clip_start)


def region_view(name: str, view_matrix: np.ndarray, window_matrix: np.ndarray, width: int, height: int):
    """The :class:`retime.camera.View` of a 3D viewport region.

    Parameters
    ----------
    view_matrix : ndarray, shape (4, 4)
        ``RegionView3D.view_matrix`` (world to view).
    window_matrix : ndarray, shape (4, 4)
        ``RegionView3D.window_matrix`` (OpenGL projection).
    width, height : int
        Region size, pixels.
    """
    from retime.camera import View

    P = np.asarray(window_matrix, dtype=np.float64)
    V = np.asarray(view_matrix, dtype=np.float64)
    if abs(P[3, 2]) > 0.5:  # perspective: w = -z
        fx, fy = width / 2 * P[0, 0], height / 2 * P[1, 1]
        cx, cy = width / 2 * (1 - P[0, 2]), height / 2 * (1 + P[1, 2])
        znear = P[2, 3] / (P[2, 2] - 1) if P[2, 2] != 1 else 1e-3
        return View(name, "perspective", V, width, height, fx, fy, cx, cy, float(znear))
    fx, fy = width / 2 * P[0, 0], height / 2 * P[1, 1]
    cx, cy = width / 2 * (1 + P[0, 3]), height / 2 * (1 - P[1, 3])
    return View(name, "orthographic", V, width, height, fx, fy, cx, cy)


# ============================================================================ retiming
@dataclass
class RigRetime:
    """What :func:`retime_rig` produced.

    Attributes
    ----------
    result : retime.retime.RetimeResult
        The core's result (its ``deviation`` is filled in from the rig).
    fcurves : list of (node index, old FCurveData, new FCurveData)
        Every retimed F-curve.
    converted : list of (label, key, side, old type, new type)
        Handle types changed so the path stays put.
    notes : list of str
    """

    result: object
    fcurves: list[tuple[int, FCurveData, FCurveData]]
    converted: list[tuple[str, int, str, str, str]]
    notes: list[str]

    @property
    def confidence(self) -> float:
        """The correspondence's confidence (0..1): the core's summary, else the mean over pairs."""
        corr = self.result.correspondence
        c = getattr(corr, "confidence", None)  # the core's own summary where it has one
        if c is not None:
            return float(c)
        return float(np.mean([p.confidence for p in corr.pairs])) if corr.pairs else 0.0


def rig_scene(rig: Rig, target: int):
    """A :class:`retime.scene.Scene` with the rig's hierarchy and its transform F-curves as scalar channels.

    Returns
    -------
    scene : Scene
    animation : Animation
    channel_map : list of (node index, FCurveData)
        In the animation's channel order.
    notes : list of str
    """
    from retime.scene import Animation, Channel, Node, Scene

    nodes = [Node(nd.name, nd.parent) for nd in rig.nodes]
    chans, cmap, notes = [], [], []
    for i, fc in rig.channels(target):
        nd = rig.nodes[i]
        prop = nd.prop(fc)
        if prop is None:
            continue
        if prop.startswith("rotation_") and prop != nd.active_rotation_prop():
            notes.append(f"{nd.name}: {fc.label} is not read in rotation mode {nd.rotation_mode}; retimed anyway")
        curve, cn = to_curve(fc, rig.fps)
        notes.extend(cn)
        chans.append(Channel(i, _PROP_PATH[prop], curve, component=fc.index, meta={"blender": fc.label}))
        cmap.append((i, fc))
    return Scene(nodes=nodes, animations=[Animation("blender", chans)]), Animation("blender", chans), cmap, notes


def sample_frames(rig: Rig, target: int, n: int = 4000) -> np.ndarray:
    """Dense sample frames over the target's keys (the core's :func:`retime.paths.sample_times`, in frames)."""
    from retime.paths import sample_times
    from retime.scene import Target

    scene, anim, _cmap, _n = rig_scene(rig, target)
    return sample_times(scene, anim, Target(target), n) * rig.fps


def rig_motion_path(rig: Rig, target: int, view, values=None, n: int = 4000, offset=None):
    """The target's :class:`retime.paths.MotionPath` in ``view`` (times in seconds).

    ``values`` samples the F-curves (see :meth:`Rig.world_matrices`).
    """
    from retime.paths import MotionPath, arc_length, sample_times
    from retime.scene import Target

    scene, anim, _cmap, _n = rig_scene(rig, target)
    t = sample_times(scene, anim, Target(target), n)
    world = rig.world_points(target, t * rig.fps, values, offset)
    if not np.all(np.isfinite(world)):
        raise RigError("the target's path holds NaN or infinite positions; check its transforms")
    screen = view.project(world)
    return MotionPath(t, world, screen, arc_length(screen), view)


def retime_rig(
    rig: Rig,
    target: int,
    view,
    perf_t: np.ndarray,
    perf_xy: np.ndarray,
    opts=None,
    *,
    values=None,
    offset: np.ndarray | None = None,
    performance_name: str = "take",
    motion=None,
    correspondence=None,
) -> RigRetime:
    """Retime the F-curves that place ``rig.nodes[target]`` to a performance drawn in ``view``.

    Parameters
    ----------
    rig : Rig
    target : int
        Index of the target node.
    view : retime.camera.View
        The view the take was drawn in (its pixels).
    perf_t : ndarray, shape (n,)
        Sample times, seconds (already scaled back from a slowed playback).
    perf_xy : ndarray, shape (n, 2)
        Pointer positions, pixels of ``view`` (origin top-left, y down).
    opts : retime.retime.RetimeOptions, optional
    values : callable, optional
        F-curve sampler (see :meth:`Rig.world_matrices`).
    offset : ndarray, shape (3,), optional
        A point in the target's frame instead of its origin.
    motion : retime.paths.MotionPath, optional
        Reuse a motion path sampled before.
    correspondence : retime.correspondence.Correspondence, optional

    Returns
    -------
    RigRetime
        The new F-curve snapshots (same values, new frames and handles);
        the measured deviation (largest distance between the old path at
        ``t`` and the new one at ``warp(t)``, Blender units) is in
        ``result.deviation``.
    """
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance
    from retime.scene import Target

    opts = opts or RetimeOptions()
    scene, anim, cmap, notes = rig_scene(rig, target)
    if not cmap:
        raise RigError(f"{rig.nodes[target].name}: neither it nor its parents have transform keys")
    tgt = Target(target, np.zeros(3) if offset is None else offset)
    if motion is None:
        motion = rig_motion_path(rig, target, view, values, opts.samples, offset)
    res = retime_animation(scene, anim, tgt, Performance(perf_t, perf_xy, name=performance_name),
                           opts, view_factory=lambda _w: view, motion=motion, correspondence=correspondence, measure=False)
    by_chan = {id(c): k for k, c in enumerate(anim.channels)}
    new_curves = {}
    for old_ch, new_ch in zip(scene.target_channels(tgt, anim), res.channels):
        new_curves[by_chan[id(old_ch)]] = new_ch.curve
    out, converted = [], []
    new_rig_fc: dict[int, FCurveData] = {}
    for k, (i, fc) in enumerate(cmap):
        curve = new_curves[k]
        new_fc, info = retimed_fcurve(fc, curve.times * rig.fps, rig.fps)
        out.append((i, fc, new_fc))
        new_rig_fc[id(fc)] = new_fc
        converted.extend((fc.label, *c) for c in info["converted"])
    notes.extend(res.notes)
    # measured deviation: the retimed rig at warp(t) against the original at t
    new_rig = Rig([_with_fcurves(nd, new_rig_fc) for nd in rig.nodes], rig.fps)
    if values is None:
        new_world = new_rig.world_points(target, res.warp(motion.t) * rig.fps, None, offset)
        dev = np.linalg.norm(new_world - motion.world, axis=1)
        res.deviation.update(measured=True, max_world=float(dev.max()),
                             relative=float(dev.max() / max(motion.world_size, 1e-300)))
    return RigRetime(res, out, converted, notes)


def _with_fcurves(nd: RigNode, new: dict[int, FCurveData]) -> RigNode:
    from dataclasses import replace

    return replace(nd, fcurves=[new.get(id(fc), fc) for fc in nd.fcurves])


def new_rig(rig: Rig, rr: RigRetime) -> Rig:
    """The rig with the retimed F-curves in place of the old ones."""
    m = {id(old): new for _i, old, new in rr.fcurves}
    return Rig([_with_fcurves(nd, m) for nd in rig.nodes], rig.fps)


# ============================================================================ export for the command line
def _quat_xyzw_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (3, 3)."""
    tr = np.trace(R)
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
        q = [0.0, 0.0, 0.0, 0.0]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    q = np.asarray(q)
    return q / np.linalg.norm(q)


_QUAT_COMPONENT = {0: 3, 1: 0, 2: 1, 3: 2}  # Blender (w, x, y, z) index -> glTF/perftime (x, y, z, w)


def rig_to_scene(rig: Rig, target: int, view=None):
    """The rig (and the view's camera) as a perftime :class:`~retime.scene.Scene` the command line can retime.

    Each node becomes a static node holding ``pre`` (when it is not the
    identity) and a child with the node's name carrying its translation,
    rotation and scale channels (quaternion channels reordered to
    ``(x, y, z, w)``).  ``view``, a perspective or orthographic
    :class:`retime.camera.View` with its optical axis at the image centre,
    becomes a camera node named like the view.

    Returns
    -------
    scene : Scene
    target_name : str
        The node to pass as ``--target``.

    Raises
    ------
    RigError
        What perftime's scene model cannot say: animated Euler or
        axis-angle rotation, easing interpolations, a shifted lens.
    """
    from retime.curves import TangentMode
    from retime.scene import Animation, Camera, Channel, Node, Scene

    nodes: list[Node] = []
    chans: list[Channel] = []
    index: dict[int, int] = {}
    for i in reversed(rig.ancestors(target)):
        nd = rig.nodes[i]
        parent = index.get(nd.parent) if nd.parent is not None else None
        if not np.allclose(nd.pre, np.eye(4), atol=1e-12):
            nodes.append(Node(f"{nd.name}.parent_inverse", parent, matrix=nd.pre))
            parent = len(nodes) - 1
        rot_fcs = [fc for fc in nd.fcurves if nd.prop(fc) == nd.active_rotation_prop()]
        if nd.rotation_mode == "QUATERNION":
            q = nd.rotation_quaternion
            static_q = np.array([q[1], q[2], q[3], q[0]])
        else:
            if rot_fcs:
                raise RigError(f"{nd.name}: animated {nd.rotation_mode} rotation has no equivalent in a perftime "
                               "scene (quaternions only); the take can still be retimed inside Blender")
            R = (euler_matrices(nd.rotation_euler[None], nd.rotation_mode)[0] if nd.rotation_mode in EULER_ORDERS
                 else axis_angle_matrices(nd.rotation_axis_angle[None])[0])
            static_q = _quat_xyzw_from_matrix(R)
        loc = np.zeros(3) if nd.ignore_location else nd.location
        nodes.append(Node(nd.name, parent, translation=loc, rotation=static_q / np.linalg.norm(static_q),
                          scale=nd.scale))
        k = len(nodes) - 1
        index[i] = k
        for fc in nd.fcurves:
            prop = nd.prop(fc)
            if prop is None or (prop.startswith("rotation_") and prop != nd.active_rotation_prop()):
                continue
            if prop == "location" and nd.ignore_location:
                continue
            if any(s not in ("CONSTANT", "LINEAR", "BEZIER") for s in fc.interpolation[:-1]) or fc.modifiers:
                raise RigError(f"{nd.name}: {fc.label} uses easing or modifiers, which a perftime scene cannot hold")
            curve, _n = to_curve(fc, rig.fps)
            curve.mode[:] = TangentMode.FIXED
            comp = _QUAT_COMPONENT[fc.index] if prop == "rotation_quaternion" else fc.index
            chans.append(Channel(k, _PROP_PATH[prop], curve, component=comp))
    cameras = []
    if view is not None:
        if abs(view.cx - view.width / 2) > 1e-6 or abs(view.cy - view.height / 2) > 1e-6:
            raise RigError(f"view {view.name!r}: a shifted lens has no equivalent in a perftime scene camera")
        if abs(view.fx - view.fy) > 1e-9 * view.fx:
            raise RigError(f"view {view.name!r}: non-square pixels")
        C2W = np.linalg.inv(view.world_to_camera)
        if view.kind == "perspective":
            cam = Camera(view.name, "perspective", yfov=float(2 * np.arctan(view.height / 2 / view.fy)),
                         aspect=None, znear=float(max(view.znear, 1e-6)))
        else:
            cam = Camera(view.name, "orthographic", xmag=view.width / 2 / view.fx, ymag=view.height / 2 / view.fy)
        cameras.append(cam)
        nodes.append(Node(view.name, None, matrix=C2W, camera=0))
    return Scene(nodes=nodes, animations=[Animation("blender", chans)], cameras=cameras), rig.nodes[target].name
