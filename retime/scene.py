"""Scenes: a node hierarchy with animated translation, rotation and scale.

Conventions follow glTF 2.0: right-handed, +Y up, metres; a node's local
matrix is ``T * R * S``; quaternions are ``(x, y, z, w)``; a camera looks
down its local -Z with +Y up.

Besides a node's transform, a scene may animate values that do not move
anything in space: a node's morph target ``weights``, and properties of
materials, lights or cameras addressed by a JSON pointer (glTF's
``KHR_animation_pointer``, e.g. ``/materials/0/pbrMetallicRoughness/baseColorFactor``).
A :class:`Target` may be such a channel: its values (up to three
components) are then the path that is shown and performed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from retime.curves import Curve
from retime.errors import SceneError

PATHS = ("translation", "rotation", "scale", "weights")
_DIM = {"translation": 3, "rotation": 4, "scale": 3}

#: most components of a channel a values target shows (the path is drawn in at most three dimensions)
MAX_VALUE_COMPONENTS = 3


def is_pointer(path: str) -> bool:
    """Whether a channel path is a JSON pointer (a property outside a node's transform and weights)."""
    return path.startswith("/")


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

    node: int | None
    path: str
    curve: Curve
    component: int | None = None
    meta: dict = field(default_factory=dict)

    @property
    def spatial(self) -> bool:
        """Whether the channel moves its node in space (translation, rotation or scale)."""
        return self.node is not None and self.path in _DIM

    def label(self, scene: "Scene") -> str:
        """Human-readable name, e.g. ``Ball.translation``, ``Ball.translation[1]``, ``Cube.weights``,
        or the pointer itself (``/materials/0/pbrMetallicRoughness/baseColorFactor``) for a channel of no node."""
        comp = "" if self.component is None else f"[{self.component}]"
        if self.node is None:
            return f"{self.path}{comp}"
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


@dataclass(frozen=True)
class ChannelRef:
    """What a channel animates, independent of any animation.

    Attributes
    ----------
    node : int or None
        The animated node; None for a channel addressed by a JSON pointer
        alone (a material's, a light's).
    path : str
        ``translation``, ``rotation``, ``scale``, ``weights``, or a JSON
        pointer (starting with ``/``).
    """

    node: int | None
    path: str

    def matches(self, c: Channel) -> bool:
        """Whether channel ``c`` animates this (as a whole or one component of it)."""
        return c.node == self.node and c.path == self.path

    def label(self, scene: "Scene") -> str:
        """``Cube.weights``, ``Ball.translation``, or the pointer (as the key table names channels)."""
        return self.path if self.node is None else f"{scene.nodes[self.node].name}.{self.path}"

    def spec(self, scene: "Scene") -> str:
        """``Cube:weights`` or the pointer: what ``--target`` and ``--with`` take (:func:`parse_channel_spec`)."""
        return self.path if self.node is None else f"{scene.nodes[self.node].name}:{self.path}"


@dataclass(eq=False)
class Target:
    """The object whose timing is performed.

    Either a point (a node, or a point fixed in its frame: ``channel`` is
    None), or a non-spatial channel (``channel`` set): a node's morph
    target weights, or a property addressed by a JSON pointer.  A channel
    target's path is its values (``components`` of them, at most three)
    taken as coordinates: see :meth:`Scene.world_points`.

    Attributes
    ----------
    node : int or None
        The node (None for a pointer channel of no node).
    offset : ndarray, shape (3,)
        The point in the node's local frame (zero = the node's origin);
        zero for a channel target.
    channel : ChannelRef or None
        The channel whose values are the path.
    components : tuple of int or None
        Which components of the channel's values form the path (at most
        :data:`MAX_VALUE_COMPONENTS`); None: the first three that change
        in the animation (else the first ones).
    follow : tuple of ChannelRef
        More channels retimed with the target (``--with``): each must be
        keyed only at key times of the target's own channels.
    """

    node: int | None
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    channel: ChannelRef | None = None
    components: tuple[int, ...] | None = None
    follow: tuple[ChannelRef, ...] = ()

    def __post_init__(self) -> None:
        self.offset = np.asarray(self.offset, dtype=np.float64).reshape(3)
        if self.channel is not None and self.channel.node != self.node:
            raise SceneError(f"Target: node {self.node!r} differs from its channel's node {self.channel.node!r}")
        if self.components is not None:
            comps = tuple(int(k) for k in self.components)
            if not 1 <= len(comps) <= MAX_VALUE_COMPONENTS or len(set(comps)) != len(comps) or min(comps) < 0:
                raise SceneError(f"Target: components {self.components!r}: expected 1 to {MAX_VALUE_COMPONENTS} "
                                 "different component indices, 0 or more")
            self.components = comps
        self.follow = tuple(self.follow)

    @property
    def spatial(self) -> bool:
        """True for a point in space, False for a channel's values (a ``values`` path)."""
        return self.channel is None

    def label(self, scene: "Scene") -> str:
        """The node's name, ``Cube.weights``, or the pointer."""
        if self.channel is not None:
            return self.channel.label(scene)
        assert self.node is not None
        return scene.nodes[self.node].name

    def spec(self, scene: "Scene") -> str:
        """What ``--target`` takes to name this target again (:func:`parse_target_spec`), without ``--with``."""
        if self.channel is not None:
            comps = "" if self.components is None else "[" + ",".join(map(str, self.components)) + "]"
            return self.channel.spec(scene) + comps
        name = self.label(scene)
        if np.any(self.offset != 0):
            name += "@" + ",".join(f"{v:.17g}" for v in self.offset)
        return name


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
        """World positions of a target at times ``t`` (for a channel target: its values as coordinates).

        Parameters
        ----------
        target : Target
        t : ndarray, shape (m,)
            Seconds.
        animation : Animation or None

        Returns
        -------
        ndarray, shape (m, 3)
            Scene units (metres in glTF).  For a channel target
            (``target.channel`` set) the selected components of its values
            (:meth:`value_components`), in the channel's own units, padded
            with zeros to three columns; ``animation`` None is refused then
            (a channel has no rest value here).
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if target.channel is not None:
            if animation is None:
                raise SceneError(f"{target.label(self)}: a channel target has values only in an animation")
            vals = self.channel_values(target.channel, t, animation)
            comps = self.value_components(target, animation)
            p = np.zeros((t.shape[0], 3))
            p[:, : len(comps)] = vals[:, list(comps)]
            return p
        assert target.node is not None
        # a read-only view until the first step makes a new array (every step below does; none writes in place)
        p = np.broadcast_to(target.offset.astype(np.float64), (t.shape[0], 3))
        for i in self.ancestors(target.node):
            trs = self.local_trs(i, t, animation)
            if trs is None:
                M = self.nodes[i].matrix
                p = np.ascontiguousarray(p) @ M[:3, :3].T + M[:3, 3]
                continue
            tr, q, sc = trs
            if np.any(sc != 1.0):
                p = p * sc
            if q.shape[0] > 1 or np.any(q[0, :3] != 0):
                p = rotate(q, p)
            if p.strides[0] == 0 and tr.shape == p.shape:
                # still the offset on every row: the same sums a column at a time (numpy adds rows of three one
                # row at a time, over a broadcast view or a row alike: a third the time for 5,000 samples)
                out = np.empty(tr.shape)
                for c in range(tr.shape[1]):
                    np.add(tr[:, c], p[0, c], out=out[:, c])
                p = out
            else:
                p = p + tr
        return p

    # ------------------------------------------------------- channel targets
    def channels_matching(self, ref: ChannelRef, animation: Animation) -> list[Channel]:
        """The channels of ``animation`` that animate ``ref`` (one whole, or one per component, by component).

        Raises
        ------
        SceneError
            None does: the message names the channel and lists the animation's channels.
        """
        hits = [c for c in animation.channels if ref.matches(c)]
        if not hits:
            raise SceneError(
                f"animation {animation.name!r} has no channel {ref.label(self)}; its channels are "
                f"{self.channel_list(animation)}"
            )
        if len(hits) > 1 or hits[0].component is not None:
            if any(c.component is None for c in hits):
                raise SceneError(f"{ref.label(self)} is animated both whole and per component in {animation.name!r}")
            hits.sort(key=lambda c: int(c.component))  # type: ignore[arg-type]
        return hits

    def channel_list(self, animation: Animation, limit: int = 12) -> str:
        """The distinct channels of an animation, as ``--target`` / ``--with`` take them, for messages."""
        seen: list[str] = []
        for c in animation.channels:
            lab = ChannelRef(c.node, c.path).label(self)
            if lab not in seen:
                seen.append(lab)
        shown = ", ".join(seen[:limit]) + (f", ... ({len(seen)} in all)" if len(seen) > limit else "")
        return shown or "none"

    def channel_values(self, ref: ChannelRef, t: np.ndarray, animation: Animation) -> np.ndarray:
        """Values of a channel at times ``t``, shape (m, d) (per-component channels assembled; unanimated components 0)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        chans = self.channels_matching(ref, animation)
        if chans[0].component is None:
            return chans[0].curve.evaluate(t)
        d = int(max(int(c.component) for c in chans)) + 1  # type: ignore[arg-type]
        out = np.zeros((t.shape[0], d))
        for c in chans:
            out[:, int(c.component)] = c.curve.evaluate(t)[:, 0]  # type: ignore[arg-type]
        return out

    def value_components(self, target: Target, animation: Animation) -> tuple[int, ...]:
        """Which components of a channel target's values form its path.

        ``target.components`` when given (each checked against the
        channel's size); else the first :data:`MAX_VALUE_COMPONENTS` that
        change over the animation's keys, or the first ones when none do.
        """
        assert target.channel is not None
        chans = self.channels_matching(target.channel, animation)
        if chans[0].component is None:
            d = chans[0].curve.dim
            keyed = [chans[0].curve.values]
        else:
            d = int(max(int(c.component) for c in chans)) + 1  # type: ignore[arg-type]
            keyed = []
        lab = target.channel.label(self)
        if target.components is not None:
            bad = [k for k in target.components if k >= d]
            if bad:
                raise SceneError(f"{lab}[{','.join(map(str, target.components))}]: component {bad[0]} does not "
                                 f"exist; the channel has {d} component(s), 0 to {d - 1}")
            return target.components
        if keyed:
            v = keyed[0]
            changing = [k for k in range(d) if np.ptp(v[:, k]) > 0 or _has_handles(chans[0].curve, k)]
        else:
            changing = [int(c.component) for c in chans if np.ptp(c.curve.values[:, 0]) > 0]  # type: ignore[arg-type]
        comps = changing[:MAX_VALUE_COMPONENTS] or list(range(min(d, MAX_VALUE_COMPONENTS)))
        return tuple(comps)

    def _followers(self, target: Target, animation: Animation, own: list[Channel]) -> list[Channel]:
        """The ``--with`` channels of ``target``, checked to be keyed only at the target's key times."""
        if not target.follow:
            return []
        ids = {id(c) for c in own}
        own_keys = np.unique(np.concatenate([c.curve.times for c in own])) if own else np.zeros(0)
        span = float(own_keys[-1] - own_keys[0]) if own_keys.size > 1 else 1.0
        tol = 1e-6 * max(span, 1e-3)
        out: list[Channel] = []
        for ref in target.follow:
            for c in self.channels_matching(ref, animation):
                if id(c) in ids:
                    continue
                ids.add(id(c))
                t = c.curve.times
                if own_keys.size:
                    k = np.clip(np.searchsorted(own_keys, t), 1, max(own_keys.size - 1, 1))
                    near = np.minimum(np.abs(own_keys[k - 1] - t), np.abs(own_keys[np.minimum(k, own_keys.size - 1)] - t))
                    off = np.nonzero(near > tol)[0]
                else:
                    off = np.arange(t.shape[0])
                if off.size:
                    keys = ", ".join(f"{x:g}" for x in own_keys[:8]) + (", ..." if own_keys.size > 8 else "")
                    raise SceneError(
                        f"--with {ref.label(self)}: its key {int(off[0])} at {float(t[off[0]]):g} s is not a key time "
                        f"of the target {target.label(self)} (keys at {keys} s); --with takes channels keyed only "
                        "at the target's key times"
                    )
                out.append(c)
        return out

    def driving_channels(self, target: Target, animation: Animation) -> list[Channel]:
        """Channels that move the target point: its node's and its ancestors'.

        The target node's rotation and scale move the point only when the
        point is off the node's origin; weights and pointer channels never
        do.  For a channel target: the channel itself.
        """
        if target.channel is not None:
            return self.channels_matching(target.channel, animation)
        chain = self.ancestors(target.node)  # type: ignore[arg-type]
        out = []
        off_centre = bool(np.any(target.offset != 0))
        for c in animation.channels:
            if c.node not in chain or not c.spatial:
                continue
            if c.node == target.node and c.path in ("rotation", "scale") and not off_centre:
                continue
            out.append(c)
        return out

    def target_channels(self, target: Target, animation: Animation) -> list[Channel]:
        """Every channel retimed with the target.

        A point target: its node's and its ancestors' (weights included).
        A channel target: the channel.  Then the ``--with`` channels
        (``target.follow``), which must be keyed only at those channels' key
        times (:class:`SceneError` otherwise).
        """
        if target.channel is not None:
            own = self.channels_matching(target.channel, animation)
        else:
            chain = set(self.ancestors(target.node))  # type: ignore[arg-type]
            own = [c for c in animation.channels if c.node in chain and c.node is not None]
        return own + self._followers(target, animation, own)


def _has_handles(c: Curve, k: int) -> bool:
    """Whether component ``k`` of a curve bends between its keys (a value handle off zero)."""
    return bool(np.any(c.in_dv[:, k] != 0) or np.any(c.out_dv[:, k] != 0))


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


# --------------------------------------------------------------------------- target and channel specs
_COMPONENTS = re.compile(r"^(?P<head>.*?)\[(?P<list>[^\[\]]*)\]$")
_NODE_POINTER = re.compile(r"^/nodes/(\d+)/(translation|rotation|scale|weights)$")

TARGET_SPECS_HELP = (
    "NODE (its origin), NODE@x,y,z (a point in its frame, scene units), NODE:weights (its morph target "
    "weights) or a KHR_animation_pointer such as /materials/0/pbrMetallicRoughness/baseColorFactor; a channel "
    "takes [i,j,k] to choose up to three of its components (default: the first three that change)"
)
"""What :func:`parse_target_spec` accepts, for a command line's help."""


def _split_components(spec: str, what: str) -> tuple[str, tuple[int, ...] | None]:
    m = _COMPONENTS.match(spec)
    if m is None:
        return spec, None
    try:
        comps = tuple(int(v) for v in m.group("list").split(","))
    except ValueError:
        comps = ()
    if not 1 <= len(comps) <= MAX_VALUE_COMPONENTS or min(comps) < 0 or len(set(comps)) != len(comps):
        raise SceneError(f"{what} {spec!r}: expected [i], [i,j] or [i,j,k] after the channel: up to "
                         f"{MAX_VALUE_COMPONENTS} different component indices, 0 or more")
    return m.group("head"), comps


def _animated_anywhere(scene: Scene, ref: ChannelRef) -> bool:
    return any(ref.matches(c) for a in scene.animations for c in a.channels)


def _all_channels(scene: Scene) -> str:
    seen: list[str] = []
    for a in scene.animations:
        for c in a.channels:
            lab = ChannelRef(c.node, c.path).label(scene)
            if lab not in seen:
                seen.append(lab)
    return ", ".join(seen[:12]) + (f", ... ({len(seen)} in all)" if len(seen) > 12 else "") if seen else "none"


def parse_channel_spec(scene: Scene, spec: str, what: str = "--with") -> ChannelRef:
    """A channel named on a command line: ``NODE:PATH`` or ``NODE.PATH`` (PATH one of :data:`PATHS`), or a pointer.

    ``/nodes/N/PATH`` is node ``N``'s PATH.  The channel must be animated
    in some animation of the scene.

    Raises
    ------
    SceneError
        Malformed, an unknown node, or a channel no animation has (one
        line listing the scene's channels).
    """
    text = spec.strip()
    if text.startswith("/"):
        m = _NODE_POINTER.match(text)
        if m is not None:
            i = int(m.group(1))
            if not 0 <= i < len(scene.nodes):
                raise SceneError(f"{what} {spec!r}: node {i} does not exist; the scene has {len(scene.nodes)} nodes")
            ref = ChannelRef(i, m.group(2))
        else:
            ref = ChannelRef(None, text)
    else:
        ref = None
        for sep in (":", "."):
            name, _, path = text.rpartition(sep)
            if name and path in PATHS:
                ref = ChannelRef(scene.node_index(name), path)
                break
        if ref is None:
            raise SceneError(f"{what} {spec!r}: expected NODE:PATH (PATH one of {', '.join(PATHS)}) or a "
                             "KHR_animation_pointer such as /materials/0/pbrMetallicRoughness/baseColorFactor")
    if not _animated_anywhere(scene, ref):
        raise SceneError(f"{what} {spec!r}: no animation of the scene animates {ref.label(scene)}; its channels are "
                         f"{_all_channels(scene)}")
    return ref


def parse_target_spec(scene: Scene, spec: str, follow: Iterable[str] = ()) -> Target:
    """A ``--target`` (see :data:`TARGET_SPECS_HELP`) and its ``--with`` channels to a :class:`Target`.

    Parameters
    ----------
    scene : Scene
    spec : str
        ``NODE``, ``NODE@x,y,z``, ``NODE:weights[i,j,k]`` or a pointer
        ``/...[i,j,k]`` (the component list optional).
    follow : iterable of str
        Channel specs (:func:`parse_channel_spec`) retimed with the target.

    Raises
    ------
    SceneError
        An unknown node or channel, a malformed point or component list:
        one line saying what was expected.
    """
    text = spec.strip()
    fol = tuple(parse_channel_spec(scene, f, "--with") for f in follow)
    base, comps = _split_components(text, "--target")
    channel: ChannelRef | None = None
    if base.startswith("/"):
        channel = parse_channel_spec(scene, base, "--target")
    else:
        name, sep, path = base.rpartition(":")
        if sep and path == "weights" and name:
            channel = parse_channel_spec(scene, base, "--target")
        elif sep and path in PATHS and name:
            raise SceneError(f"--target {spec!r}: a node's {path} moves it in space: give the node itself "
                             f"(--target {name}), or NODE:weights / a pointer for values")
    if channel is not None:
        if channel.path in _DIM:  # /nodes/N/translation: the node itself
            if comps is not None:
                raise SceneError(f"--target {spec!r}: a node's {channel.path} is a point target; components are for "
                                 "weights and pointer channels")
            return Target(channel.node, follow=fol)
        return Target(channel.node, channel=channel, components=comps, follow=fol)
    if comps is not None:
        raise SceneError(f"--target {spec!r}: [components] are for NODE:weights and pointer channels")
    name, _, off = text.partition("@")
    node = scene.node_index(name)
    if not off:
        return Target(node, follow=fol)
    try:
        vals = [float(v) for v in off.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 3 or not np.all(np.isfinite(vals)):
        raise SceneError(f"--target {spec!r}: expected NODE or NODE@x,y,z with three numbers for the point")
    return Target(node, np.array(vals), follow=fol)
