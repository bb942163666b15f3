"""Scenes: a node hierarchy with animated translation, rotation and scale.

Conventions follow glTF 2.0: right-handed, +Y up, metres; a node's local
matrix is ``T * R * S``; quaternions are ``(x, y, z, w)``; a camera looks
down its local -Z with +Y up.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from retime.curves import Curve
from retime.errors import SceneError

PATHS = ("translation", "rotation", "scale", "weights")
_DIM = {"translation": 3, "rotation": 4, "scale": 3}


@dataclass(eq=False)
class Node:
    """One node of the hierarchy.

    Attributes
    ----------
    name : str
    parent : int or None
        Index of the parent node.
    translation : ndarray, shape (3,)
    rotation : ndarray, shape (4,)
        Unit quaternion (x, y, z, w).
    scale : ndarray, shape (3,)
    matrix : ndarray, shape (4, 4), or None
        A static local matrix (glTF nodes may have one instead of TRS; such
        nodes cannot be animated).
    camera : int or None
        Index into :attr:`Scene.cameras`.
    """

    name: str
    parent: int | None = None
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    matrix: np.ndarray | None = None
    camera: int | None = None

    def __post_init__(self) -> None:
        self.translation = np.asarray(self.translation, dtype=np.float64).reshape(3)
        self.rotation = np.asarray(self.rotation, dtype=np.float64).reshape(4)
        self.scale = np.asarray(self.scale, dtype=np.float64).reshape(3)
        if self.matrix is not None:
            self.matrix = np.asarray(self.matrix, dtype=np.float64).reshape(4, 4)


@dataclass(eq=False)
class Channel:
    """An animated property of a node.

    Attributes
    ----------
    node : int
        Index of the animated node.
    path : {"translation", "rotation", "scale", "weights"}
    curve : Curve
        Vector curve of the whole property, or, when ``component`` is set,
        a scalar curve of one component (a Blender/Maya F-curve).
    component : int or None
    """

    node: int
    path: str
    curve: Curve
    component: int | None = None
    meta: dict = field(default_factory=dict)

    def label(self, scene: "Scene") -> str:
        """Human-readable name, e.g. ``Ball.translation`` or ``Ball.translation[1]``."""
        comp = "" if self.component is None else f"[{self.component}]"
        return f"{scene.nodes[self.node].name}.{self.path}{comp}"


@dataclass(eq=False)
class Animation:
    """A named set of channels played together."""

    name: str
    channels: list[Channel] = field(default_factory=list)

    @property
    def start(self) -> float:
        """First key time over all channels, seconds."""
        return min(c.curve.start for c in self.channels)

    @property
    def end(self) -> float:
        """Last key time over all channels, seconds."""
        return max(c.curve.end for c in self.channels)


@dataclass(eq=False)
class Camera:
    """A camera as glTF describes one.

    Attributes
    ----------
    name : str
    type : {"perspective", "orthographic"}
    yfov : float
        Vertical field of view, radians (perspective).
    aspect : float or None
        Width / height the camera was made for (perspective).
    znear, zfar : float
    xmag, ymag : float
        Half the width and height of the view volume, scene units (orthographic).
    """

    name: str
    type: str = "perspective"
    yfov: float = 0.8
    aspect: float | None = None
    znear: float = 0.01
    zfar: float | None = None
    xmag: float = 1.0
    ymag: float = 1.0


@dataclass(eq=False)
class Target:
    """The object whose timing is performed: a node, or a point fixed in its frame.

    Attributes
    ----------
    node : int
    offset : ndarray, shape (3,)
        The point in the node's local frame (zero = the node's origin).
    """

    node: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.offset = np.asarray(self.offset, dtype=np.float64).reshape(3)


@dataclass(eq=False)
class Scene:
    """Nodes, animations and cameras."""

    nodes: list[Node] = field(default_factory=list)
    animations: list[Animation] = field(default_factory=list)
    cameras: list[Camera] = field(default_factory=list)
    meta: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- lookup
    def node_index(self, name: str) -> int:
        """Index of the node called ``name`` (or given as ``#N``).

        Raises
        ------
        SceneError
            Unknown name, listing the known ones.
        """
        if name.startswith("#") and name[1:].isdigit():
            i = int(name[1:])
            if 0 <= i < len(self.nodes):
                return i
        hits = [i for i, n in enumerate(self.nodes) if n.name == name]
        if not hits:
            names = ", ".join(repr(n.name) for n in self.nodes[:30]) or "none"
            raise SceneError(f"no node named {name!r}; the scene's nodes are {names}")
        return hits[0]

    def ancestors(self, node: int) -> list[int]:
        """The node and its ancestors, root last."""
        chain = []
        seen = set()
        i: int | None = node
        while i is not None:
            if i in seen:
                raise SceneError(f"node hierarchy has a cycle through node {self.nodes[i].name!r}")
            seen.add(i)
            chain.append(i)
            i = self.nodes[i].parent
        return chain

    def animation(self, which: str | int | None = None) -> Animation:
        """The animation named ``which`` (or by index; default the first)."""
        if not self.animations:
            raise SceneError("the scene has no animations")
        if which is None:
            return self.animations[0]
        if isinstance(which, int) or (isinstance(which, str) and which.isdigit()):
            i = int(which)
            if 0 <= i < len(self.animations):
                return self.animations[i]
        for a in self.animations:
            if a.name == which:
                return a
        names = ", ".join(repr(a.name) for a in self.animations)
        raise SceneError(f"no animation {which!r}; the scene has {names}")

    def channels_of(self, nodes: Iterable[int], animation: Animation) -> list[Channel]:
        """Channels of ``animation`` that animate any of ``nodes``."""
        ns = set(nodes)
        return [c for c in animation.channels if c.node in ns]

    # ------------------------------------------------------------ evaluation
    def local_matrices(self, node: int, t: np.ndarray, animation: Animation | None) -> np.ndarray:
        """Local matrices of ``node`` at times ``t``.

        Parameters
        ----------
        node : int
        t : ndarray, shape (m,)
            Seconds.
        animation : Animation or None
            Channels applied; ``None`` for the rest pose.

        Returns
        -------
        ndarray, shape (m, 4, 4)
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        m = t.shape[0]
        trs = self.local_trs(node, t, animation)
        if trs is None:
            return np.broadcast_to(self.nodes[node].matrix, (m, 4, 4)).copy()
        tr, q, sc = (np.broadcast_to(a, (m, a.shape[1])) for a in trs)
        return compose_trs(tr, q, sc)

    def world_matrices(self, node: int, t: np.ndarray, animation: Animation | None) -> np.ndarray:
        """World matrices of ``node`` at times ``t``, shape (m, 4, 4)."""
        chain = self.ancestors(node)
        M = None
        for i in reversed(chain):
            L = self.local_matrices(i, t, animation)
            M = L if M is None else M @ L
        assert M is not None
        return M

    def local_trs(self, node: int, t: np.ndarray, animation: Animation | None):
        """Translation (m, 3), unit rotation (m, 4) and scale (m, 3) of ``node`` at times ``t``.

        Static properties come back with shape (1, k) to broadcast; a node
        with a static ``matrix`` returns ``None``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        m = t.shape[0]
        nd = self.nodes[node]
        chans = [] if animation is None else [c for c in animation.channels if c.node == node and c.path != "weights"]
        if nd.matrix is not None:
            if chans:
                raise SceneError(f"node {nd.name!r} has a matrix and is animated; glTF forbids this")
            return None
        trs = {"translation": nd.translation[None, :], "rotation": nd.rotation[None, :], "scale": nd.scale[None, :]}
        for c in chans:
            vals = c.curve.evaluate(t)
            if c.component is None:
                if vals.shape[1] != _DIM[c.path]:
                    raise SceneError(
                        f"channel {c.label(self)}: {vals.shape[1]} components, expected {_DIM[c.path]}"
                    )
                trs[c.path] = vals
            else:
                cur = np.broadcast_to(trs[c.path], (m, _DIM[c.path])).copy()
                cur[:, c.component] = vals[:, 0]
                trs[c.path] = cur
        q = trs["rotation"]
        trs["rotation"] = q / np.linalg.norm(q, axis=1, keepdims=True)
        return trs["translation"], trs["rotation"], trs["scale"]

    def world_points(self, target: Target, t: np.ndarray, animation: Animation | None) -> np.ndarray:
        """World positions of a target at times ``t``.

        Parameters
        ----------
        target : Target
        t : ndarray, shape (m,)
            Seconds.
        animation : Animation or None

        Returns
        -------
        ndarray, shape (m, 3)
            Scene units (metres in glTF).
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        p = np.broadcast_to(target.offset, (t.shape[0], 3)).astype(np.float64)
        for i in self.ancestors(target.node):
            trs = self.local_trs(i, t, animation)
            if trs is None:
                M = self.nodes[i].matrix
                p = p @ M[:3, :3].T + M[:3, 3]
                continue
            tr, q, sc = trs
            if np.any(sc != 1.0):
                p = p * sc
            if q.shape[0] > 1 or np.any(q[0, :3] != 0):
                p = rotate(q, p)
            p = p + tr
        return p

    def driving_channels(self, target: Target, animation: Animation) -> list[Channel]:
        """Channels that move the target point: its node's and its ancestors'.

        The target node's rotation and scale move the point only when the
        point is off the node's origin; weights never do.
        """
        chain = self.ancestors(target.node)
        out = []
        off_centre = bool(np.any(target.offset != 0))
        for c in animation.channels:
            if c.node not in chain or c.path == "weights":
                continue
            if c.node == target.node and c.path in ("rotation", "scale") and not off_centre:
                continue
            out.append(c)
        return out

    def target_channels(self, target: Target, animation: Animation) -> list[Channel]:
        """Every channel retimed with the target: its node's and its ancestors' (weights included)."""
        chain = set(self.ancestors(target.node))
        return [c for c in animation.channels if c.node in chain]


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors by unit quaternions.

    Parameters
    ----------
    q : ndarray, shape (m, 4) or (1, 4)
        (x, y, z, w).
    v : ndarray, shape (m, 3)

    Returns
    -------
    ndarray, shape (m, 3)
    """
    u = q[:, :3]
    w = q[:, 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions.

    Parameters
    ----------
    q : ndarray, shape (m, 4)
        (x, y, z, w).

    Returns
    -------
    ndarray, shape (m, 3, 3)
    """
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    R = np.empty((q.shape[0], 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - z * w)
    R[:, 0, 2] = 2 * (x * z + y * w)
    R[:, 1, 0] = 2 * (x * y + z * w)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - x * w)
    R[:, 2, 0] = 2 * (x * z - y * w)
    R[:, 2, 1] = 2 * (y * z + x * w)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def compose_trs(t: np.ndarray, q: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``T * R * S`` matrices, shape (m, 4, 4), from (m, 3), (m, 4), (m, 3)."""
    m = t.shape[0]
    M = np.zeros((m, 4, 4))
    M[:, :3, :3] = quat_to_matrix(q) * s[:, None, :]
    M[:, :3, 3] = t
    M[:, 3, 3] = 1.0
    return M


def axis_angle_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions (x, y, z, w) of rotations by ``angle`` (radians, shape (m,)) about ``axis`` (3,)."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    a = np.atleast_1d(np.asarray(angle, dtype=np.float64)) / 2
    return np.column_stack([axis[0] * np.sin(a), axis[1] * np.sin(a), axis[2] * np.sin(a), np.cos(a)])
