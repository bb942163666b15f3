"""glTF 2.0 to a :class:`~retime.scene.Scene`: nodes, cameras and animation channels as curves.

A ``CUBICSPLINE`` sampler's output holds, per key, the in-tangent, the
value and the out-tangent; tangents are derivatives in value units per
second, read here as Bezier handles a third of each segment long.
"""

from __future__ import annotations

import os
import pathlib
import re
from typing import Any

import numpy as np

from retime.curves import Curve, TangentMode
from retime.errors import CurveError
from retime.scene import Animation, Camera, Channel, Node, Scene
from scenefiles.gltf.document import INTERP, NORMALIZED_OK, PATH_TYPE, FLOAT, GltfDocument, Context, read_document

def load_gltf(path: str | os.PathLike) -> tuple[Scene, GltfDocument]:
    """Read a glTF 2.0 file (``.gltf`` with its buffers, or ``.glb``).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    scene : Scene
        Nodes (unnamed ones called ``node<N>``, listed in
        ``scene.meta["unnamed_nodes"]``), cameras, and one
        :class:`Animation` per glTF animation (same index) with one
        :class:`Channel` per translation/rotation/scale/weights channel.
        ``scene.meta`` has ``source`` (the path as a string), ``format``
        (``"gltf"`` or ``"glb"``) and ``notes`` (list of str).
    doc : GltfDocument
        The file as read, for :func:`save_gltf`.

    Raises
    ------
    SceneError
        One line naming the file and what was expected.
    """
    path = pathlib.Path(path)
    doc, missing = read_document(path)
    ctx = Context(path.name, doc.json, doc.buffers, missing)
    js = doc.json
    cameras = [_camera(ctx, ci, cam) for ci, cam in enumerate(js.get("cameras", []))]
    nodes, unnamed = _nodes(ctx, js, len(cameras))
    animations, unread, notes = _animations(ctx, js, nodes)
    _one_channel_per_target(ctx, animations, nodes)
    meta: dict[str, Any] = {"source": str(path), "format": "glb" if doc.is_glb else "gltf",
                            "notes": notes + ctx.notes, "unnamed_nodes": unnamed,
                            "unread_channels": {animations[ai].name: v for ai, v in unread.items()}}
    return Scene(nodes=nodes, animations=animations, cameras=cameras, meta=meta), doc


def _nodes(ctx: Context, js: dict, n_cameras: int) -> tuple[list[Node], list[int]]:
    """The node hierarchy (parents from ``children``, checked for cycles); also the indices of unnamed nodes."""
    jnodes = js.get("nodes", [])
    nodes: list[Node] = []
    unnamed: list[int] = []
    parents: dict[int, int] = {}
    for ni, jn in enumerate(jnodes):
        if not isinstance(jn, dict):
            raise ctx.err(f"node {ni} is not a JSON object")
        for ch in jn.get("children", []):
            if not isinstance(ch, int) or not 0 <= ch < len(jnodes):
                raise ctx.err(f"node {ni} has child {ch!r}; expected a node index below {len(jnodes)}")
            if ch in parents:
                raise ctx.err(f"node {ch} is a child of both node {parents[ch]} and node {ni}; a node has one parent")
            if ch == ni:
                raise ctx.err(f"node {ni} lists itself as a child")
            parents[ch] = ni
    for ni, jn in enumerate(jnodes):
        nm = jn.get("name")
        if not isinstance(nm, str):
            nm = f"node{ni}"
            unnamed.append(ni)
        try:
            kw: dict[str, Any] = {}
            for key, n in (("translation", 3), ("rotation", 4), ("scale", 3)):
                if key in jn:
                    kw[key] = _floats(ctx, jn[key], n, f"node {ni} {key}")
            if "matrix" in jn:
                m = _floats(ctx, jn["matrix"], 16, f"node {ni} matrix")
                kw["matrix"] = m.reshape(4, 4).T  # glTF stores column-major
        except ValueError:
            raise ctx.err(f"node {ni} has a malformed transform") from None
        cam = jn.get("camera")
        if cam is not None and (not isinstance(cam, int) or not 0 <= cam < n_cameras):
            raise ctx.err(f"node {ni} has camera {cam!r}; the file has {n_cameras} cameras")
        nodes.append(Node(name=nm, parent=parents.get(ni), camera=cam, **kw))
    for ni in range(len(nodes)):  # cycle check
        seen = set()
        i: int | None = ni
        while i is not None:
            if i in seen:
                raise ctx.err(f"the node hierarchy has a cycle through node {ni}")
            seen.add(i)
            i = parents.get(i)
    return nodes, unnamed


def _animations(ctx: Context, js: dict, nodes: list[Node],
                ) -> tuple[list[Animation], dict[int, list[tuple[int, str]]], list[str]]:
    """One :class:`Animation` per glTF animation, with a channel per node translation/rotation/scale/weights.

    Returns
    -------
    animations : list of Animation
    unread : dict
        Animation index -> (channel index, what it targets) of channels kept in the file but not retimed.
    notes : list of str
        One line per unread channel.
    """
    notes: list[str] = []
    animations: list[Animation] = []
    unread: dict[int, list[tuple[int, str]]] = {}  # animation -> (channel, what it targets) not read
    for ai, ja in enumerate(js.get("animations", [])):
        if not isinstance(ja, dict):
            raise ctx.err(f"animation {ai} is not a JSON object")
        anim = Animation(name=ja["name"] if isinstance(ja.get("name"), str) else f"animation{ai}")
        samplers = ja.get("samplers", [])
        if not isinstance(samplers, list):
            raise ctx.err(f"animation {ai}: samplers must be an array")
        for ci, jc in enumerate(ja.get("channels", [])):
            cw = f"animation {ai} channel {ci}"
            if not isinstance(jc, dict):
                raise ctx.err(f"{cw} is not a JSON object")
            si = jc.get("sampler")
            if not isinstance(si, int) or isinstance(si, bool) or not 0 <= si < len(samplers):
                raise ctx.err(f"{cw} uses sampler {si!r}; animation {ai} has {len(samplers)} samplers")
            tgt = jc.get("target")
            if not isinstance(tgt, dict):
                raise ctx.err(f"{cw} has no target object")
            p = tgt.get("path")
            node = tgt.get("node")
            via_pointer = False
            if p == "pointer":
                ptr = animation_pointer(tgt)
                if ptr is not None and isinstance(ptr[0], int):
                    node, p, via_pointer = ptr[0], ptr[1], True  # /nodes/N/translation: an ordinary channel
                elif ptr is not None and _pointer_readable(ctx, samplers[si]):
                    # a material's, a light's, a camera's property: a channel of no node (retimed as a values target)
                    curve = _sampler_curve(ctx, ai, si, samplers[si], ptr[1], -1)
                    anim.channels.append(Channel(node=None, path=ptr[1], curve=curve, meta={
                        "gltf_animation": ai, "gltf_channel": ci, "gltf_sampler": si, "gltf_pointer": ptr[1]}))
                    continue
                else:
                    unread.setdefault(ai, []).append(
                        (ci, f"KHR_animation_pointer {ptr[1] if ptr else None!r}"))
                    notes.append(f"{cw}: KHR_animation_pointer target {ptr[1] if ptr else None!r} is not retimed "
                                 "(only FLOAT SCALAR/VEC2/VEC3/VEC4 outputs are read); it is kept in the file untouched")
                    continue
            if p not in PATH_TYPE or node is None:
                ext = ", ".join(sorted((tgt.get("extensions") or {}).keys())) or "no extension"
                unread.setdefault(ai, []).append((ci, f"target path {p!r} ({ext})"))
                notes.append(
                    f"{cw}: target path {p!r} ({ext}) is not retimed; it is kept in the file untouched"
                )
                continue
            if not isinstance(node, int) or not 0 <= node < len(nodes):
                raise ctx.err(f"{cw} targets node {node!r}; the file has {len(nodes)} nodes")
            if p != "weights" and nodes[node].matrix is not None:
                raise ctx.err(
                    f"{cw} animates {p} of node {node} ({nodes[node].name!r}), which has a matrix; "
                    "glTF allows animating only nodes given as translation/rotation/scale"
                )
            curve = _sampler_curve(ctx, ai, si, samplers[si], p, node)
            cmeta = {"gltf_animation": ai, "gltf_channel": ci, "gltf_sampler": si}
            if via_pointer:
                cmeta["gltf_pointer"] = f"/nodes/{node}/{p}"
            anim.channels.append(Channel(node=node, path=p, curve=curve, meta=cmeta))
        animations.append(anim)
    return animations, unread, notes


def _one_channel_per_target(ctx: Context, animations: list[Animation], nodes: list[Node]) -> None:
    """glTF allows one channel per (node, path) in an animation."""
    for ai, anim in enumerate(animations):
        seen_t: dict[tuple[int | None, str], int] = {}
        for c in anim.channels:
            key = (c.node, c.path)
            if key in seen_t:
                what = c.path if c.node is None else f"{nodes[c.node].name}.{c.path}"
                raise ctx.err(
                    f"animation {ai} channels {seen_t[key]} and {c.meta['gltf_channel']} both animate "
                    f"{what}; glTF allows one channel per target"
                )
            seen_t[key] = c.meta["gltf_channel"]


_NODE_POINTER = re.compile(r"^/nodes/(\d+)/(translation|rotation|scale|weights)$")


def animation_pointer(target: dict) -> tuple[int | None, str] | None:
    """A ``KHR_animation_pointer`` target as ``(node, path)`` for ``/nodes/N/PATH``, ``(None, pointer)`` else.

    None when the target has no pointer string at all.
    """
    ext = (target.get("extensions") or {}).get("KHR_animation_pointer")
    ptr = ext.get("pointer") if isinstance(ext, dict) else None
    if not isinstance(ptr, str):
        return None
    m = _NODE_POINTER.match(ptr)
    if m is None:
        return None, ptr
    return int(m.group(1)), m.group(2)


def _floats(ctx: Context, v: Any, n: int, what: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise ctx.err(f"{what} must be an array of {n} numbers")
    return np.asarray(v, dtype=np.float64)


def _num(ctx: Context, obj: dict, key: str, what: str, default: float | None = None, required: bool = False) -> float | None:
    v = obj.get(key, default)
    if v is None:
        if required:
            raise ctx.err(f"{what} has no {key}; expected a number")
        return None
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        raise ctx.err(f"{what}: {key} is {v!r}; expected a number")
    return float(v)


def _camera(ctx: Context, ci: int, cam: Any) -> Camera:
    cw = f"camera {ci}"
    if not isinstance(cam, dict):
        raise ctx.err(f"{cw} is not a JSON object")
    typ = cam.get("type")
    name = cam["name"] if isinstance(cam.get("name"), str) else f"camera{ci}"
    if typ == "perspective":
        p = cam.get("perspective")
        if not isinstance(p, dict):
            raise ctx.err(f"{cw} is perspective but has no 'perspective' object")
        return Camera(name=name, type="perspective",
                      yfov=_num(ctx, p, "yfov", cw, required=True),
                      aspect=_num(ctx, p, "aspectRatio", cw),
                      znear=_num(ctx, p, "znear", cw, required=True),
                      zfar=_num(ctx, p, "zfar", cw))
    if typ == "orthographic":
        o = cam.get("orthographic")
        if not isinstance(o, dict):
            raise ctx.err(f"{cw} is orthographic but has no 'orthographic' object")
        return Camera(name=name, type="orthographic",
                      xmag=_num(ctx, o, "xmag", cw, required=True),
                      ymag=_num(ctx, o, "ymag", cw, required=True),
                      znear=_num(ctx, o, "znear", cw, required=True),
                      zfar=_num(ctx, o, "zfar", cw, required=True))
    raise ctx.err(f"{cw} has type {typ!r}; expected 'perspective' or 'orthographic'")


def _morph_target_count(js: dict, node: int) -> int | None:
    mi = js["nodes"][node].get("mesh")
    meshes = js.get("meshes", [])
    if not isinstance(mi, int) or not 0 <= mi < len(meshes):
        return None
    prims = meshes[mi].get("primitives") or []
    if not prims or not isinstance(prims[0], dict):
        return None
    t = prims[0].get("targets")
    return len(t) if isinstance(t, list) else None


def read_input(ctx: Context, ai: int, si: int, idx: Any) -> tuple[np.ndarray, dict]:
    what = f"animation {ai} sampler {si} input"
    raw, val, acc = ctx.accessor(idx, what)
    aw = f"accessor {idx} ({what})"
    if acc["componentType"] != FLOAT:
        raise ctx.err(f"{aw} has componentType {acc['componentType']}; animation inputs must be FLOAT (5126)")
    if acc["type"] != "SCALAR":
        raise ctx.err(f"{aw} has type {acc['type']}; animation inputs must be SCALAR")
    t = val[:, 0]
    if not np.all(np.isfinite(t)):
        raise ctx.err(f"{aw} holds NaN or infinite times")
    if t.shape[0] > 1 and not np.all(np.diff(t) > 0):
        k = int(np.argmax(~(np.diff(t) > 0)))
        raise ctx.err(
            f"{aw}: key times must be strictly increasing; key {k} at {float(t[k]):.9g} s is followed by {float(t[k + 1]):.9g} s"
        )
    return t, acc


#: output types of KHR_animation_pointer channels read (float, vec2, vec3 and vec4 properties)
_POINTER_TYPES = ("SCALAR", "VEC2", "VEC3", "VEC4")


def _pointer_readable(ctx: Context, sampler: Any) -> bool:
    """Whether a KHR_animation_pointer sampler's output is FLOAT SCALAR/VEC2/VEC3/VEC4 (read as a channel)."""
    accs = ctx.js.get("accessors", [])
    idx = sampler.get("output") if isinstance(sampler, dict) else None
    if not isinstance(idx, int) or isinstance(idx, bool) or not 0 <= idx < len(accs) or not isinstance(accs[idx], dict):
        return False
    return accs[idx].get("componentType") == FLOAT and accs[idx].get("type") in _POINTER_TYPES


def read_output(ctx: Context, ai: int, si: int, idx: Any, path: str) -> tuple[np.ndarray, dict]:
    what = f"animation {ai} sampler {si} output"
    raw, val, acc = ctx.accessor(idx, what)
    aw = f"accessor {idx} ({what})"
    ctype = acc["componentType"]
    if path.startswith("/"):  # a KHR_animation_pointer property (checked by _pointer_readable)
        if ctype != FLOAT or acc["type"] not in _POINTER_TYPES:
            raise ctx.err(f"{aw} is {acc['type']} of componentType {ctype}; {path} is read from FLOAT "
                          f"{'/'.join(_POINTER_TYPES)} outputs")
        if not np.all(np.isfinite(val)):
            raise ctx.err(f"{aw} holds NaN or infinite values")
        return val, acc
    if acc["type"] != PATH_TYPE[path]:
        raise ctx.err(f"{aw} has type {acc['type']}; {path} outputs must be {PATH_TYPE[path]}")
    if ctype != FLOAT:
        if path in ("translation", "scale"):
            raise ctx.err(f"{aw} has componentType {ctype}; {path} outputs must be FLOAT (5126)")
        if ctype not in NORMALIZED_OK or not acc.get("normalized", False):
            raise ctx.err(
                f"{aw} has componentType {ctype}{'' if acc.get('normalized') else ' (not normalized)'}; "
                f"{path} outputs must be FLOAT or normalized BYTE/UNSIGNED_BYTE/SHORT/UNSIGNED_SHORT"
            )
    if not np.all(np.isfinite(val)):
        raise ctx.err(f"{aw} holds NaN or infinite values")
    return val, acc


def _sampler_curve(ctx: Context, ai: int, si: int, sampler: Any, path: str, node: int) -> Curve:
    sw = f"animation {ai} sampler {si}"
    if not isinstance(sampler, dict):
        raise ctx.err(f"{sw} is not a JSON object")
    interp = sampler.get("interpolation", "LINEAR")
    if interp not in INTERP:
        raise ctx.err(f"{sw} has interpolation {interp!r}; expected LINEAR, STEP or CUBICSPLINE")
    t, _ = read_input(ctx, ai, si, sampler.get("input"))
    if t[0] < 0:
        ctx.notes.append(f"{sw}: first key at {t[0]} s; glTF requires times >= 0")
    out, oacc = read_output(ctx, ai, si, sampler.get("output"), path)
    n = t.shape[0]
    per_key = 3 if interp == "CUBICSPLINE" else 1
    m = out.shape[0]
    if path == "weights":
        if m % (n * per_key):
            raise ctx.err(
                f"{sw}: output accessor {sampler['output']} has {m} values, not a multiple of "
                f"{n * per_key} ({n} keys{' x 3 for CUBICSPLINE' if per_key == 3 else ''})"
            )
        d = m // (n * per_key)
        nt = _morph_target_count(ctx.js, node)
        if nt is not None and nt != d:
            raise ctx.err(f"{sw}: {d} weights per key, but node {node}'s mesh has {nt} morph targets")
        vals = out.reshape(n * per_key, d)
    else:
        if m != n * per_key:
            raise ctx.err(
                f"{sw}: input accessor {sampler['input']} has {n} keys, so output accessor "
                f"{sampler['output']} needs {n * per_key} elements, but has {m}"
            )
        vals = out
    kind = "quaternion" if path == "rotation" else "vector"
    try:
        if interp == "CUBICSPLINE":
            a = vals[0::3]
            v = vals[1::3]
            b = vals[2::3]
            curve = Curve.from_hermite(t, v, a, b, kind=kind)
            curve.meta.update({
                "gltf_interpolation": interp,
                "gltf_first_in_tangent": a[0].tolist(),
                "gltf_last_out_tangent": b[-1].tolist(),
            })
        else:
            curve = Curve.from_keys(t, vals, INTERP[interp], kind=kind, mode=TangentMode.FIXED)
            curve.meta["gltf_interpolation"] = interp
    except CurveError as e:
        raise ctx.err(f"{sw}: {e}") from None
    return curve
