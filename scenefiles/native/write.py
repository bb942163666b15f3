"""Writing the native scene format: the shortest JSON that loads back bit for bit, written atomically."""

from __future__ import annotations

import copy
import json
import os
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from atomicio import write_atomic
from retime.curves import Interp, TangentMode
from retime.errors import SceneError
from retime.scene import Camera, Channel, Scene
from scenefiles.native.read import scene_from_dict
from scenefiles.native.schema import INDEX_REF, INTERP_NAMES, MODE_NAMES, FORMAT, SUFFIX, VERSION, loc_field, loc_index, default_handles


def _jsonable(x: Any, loc: str) -> Any:
    """``x`` as plain JSON data, or a :class:`SceneError` naming ``loc``."""
    if isinstance(x, np.ndarray):
        x = x.tolist()
    elif isinstance(x, np.generic):
        x = x.item()
    if x is None or isinstance(x, (bool, int, str)):
        return x
    if isinstance(x, float):
        if not np.isfinite(x):
            raise SceneError(f"scene: {loc}: {x!r} cannot be written; JSON has no NaN or infinity")
        return x
    if isinstance(x, dict):
        out = {}
        for k, v in x.items():
            if not isinstance(k, str):
                raise SceneError(f"scene: {loc}: key {k!r} is not a string, so it cannot be written as JSON")
            out[k] = _jsonable(v, loc_field(loc, k))
        return out
    if isinstance(x, (list, tuple)):
        return [_jsonable(v, loc_index(loc, i)) for i, v in enumerate(x)]
    raise SceneError(f"scene: {loc}: a {type(x).__name__} cannot be written as JSON")


def _refs(names: list[str]) -> list[str]:
    """How to refer to each entry: its name if unique and not '#N'-like, else '#i'."""
    count = Counter(names)
    return [n if count[n] == 1 and not INDEX_REF.match(n) else f"#{i}" for i, n in enumerate(names)]


def _floats(a: np.ndarray) -> list[float]:
    return [float(x) for x in np.asarray(a, dtype=np.float64).reshape(-1)]


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bitwise equality (so -0.0 differs from 0.0)."""
    return np.asarray(a, dtype=np.float64).tobytes() == np.asarray(b, dtype=np.float64).tobytes()


def scene_to_dict(scene: Scene) -> dict:
    """The native JSON form of a scene, as plain dicts, lists, strings and numbers.

    Fields equal to their documented defaults are left out (handles that
    loading would recompute bit for bit, identity rotations, ...), so the
    result reads like a hand-written file yet loads back exactly.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    dict
        Ready for :func:`json.dumps`; :func:`scene_from_dict` inverts it.

    Raises
    ------
    SceneError
        An index out of range or a ``meta`` entry that JSON cannot hold.
    """
    node_refs = _refs([n.name for n in scene.nodes])
    cam_refs = _refs([c.name for c in scene.cameras])
    dflt_cam = Camera(name="")

    cameras = []
    for c in scene.cameras:
        cd: dict[str, Any] = {"name": c.name, "type": c.type}
        for f in ("yfov", "aspect", "znear", "zfar", "xmag", "ymag"):
            v = getattr(c, f)
            dv = getattr(dflt_cam, f)
            if v is None and dv is None:
                continue
            if v is None or dv is None or not _same(v, dv):
                cd[f] = None if v is None else float(v)
        cameras.append(cd)

    nodes = []
    for i, n in enumerate(scene.nodes):
        loc = loc_index("nodes", i)
        nd: dict[str, Any] = {"name": n.name}
        if n.parent is not None:
            if not 0 <= n.parent < len(scene.nodes):
                raise SceneError(f"scene: {loc}.parent: index {n.parent} out of range ({len(scene.nodes)} nodes)")
            nd["parent"] = node_refs[n.parent]
        for f, dv in (("translation", np.zeros(3)), ("rotation", np.array([0.0, 0.0, 0.0, 1.0])), ("scale", np.ones(3))):
            v = getattr(n, f)
            if not _same(v, dv):
                nd[f] = _floats(v)
        if n.matrix is not None:
            nd["matrix"] = [_floats(row) for row in np.asarray(n.matrix, dtype=np.float64).reshape(4, 4)]
        if n.camera is not None:
            if not 0 <= n.camera < len(scene.cameras):
                raise SceneError(f"scene: {loc}.camera: index {n.camera} out of range ({len(scene.cameras)} cameras)")
            nd["camera"] = cam_refs[n.camera]
        nodes.append(nd)

    animations = []
    for ai, a in enumerate(scene.animations):
        chans = []
        for ci, ch in enumerate(a.channels):
            loc = f"animations[{ai}].channels[{ci}]"
            if ch.node is None:
                raise SceneError(f"scene: {loc} animates {ch.path}, a KHR_animation_pointer property of no node, "
                                 "which the perftime scene format does not hold; write the result as glTF (.gltf/.glb)")
            if not 0 <= ch.node < len(scene.nodes):
                raise SceneError(f"scene: {loc}.node: index {ch.node} out of range ({len(scene.nodes)} nodes)")
            chans.append(_channel_to_dict(ch, node_refs[ch.node], loc))
        animations.append({"name": a.name, "channels": chans})

    d: dict[str, Any] = {"format": FORMAT, "version": VERSION, "nodes": nodes}
    if cameras:
        d["cameras"] = cameras
    d["animations"] = animations
    targets = scene.meta.get("targets")
    if targets is not None:
        td = {}
        for name, t in targets.items():
            tloc = f"targets[{json.dumps(str(name))}]"
            if not isinstance(name, str):
                raise SceneError(f"scene: {tloc}: target names must be strings, got {name!r}")
            if not 0 <= t.node < len(scene.nodes):
                raise SceneError(f"scene: {tloc}.node: index {t.node} out of range ({len(scene.nodes)} nodes)")
            e: dict[str, Any] = {"node": node_refs[t.node]}
            if not _same(t.offset, np.zeros(3)):
                e["offset"] = _floats(t.offset)
            td[name] = e
        d["targets"] = td
    if "extras" in scene.meta:
        ex = _jsonable(scene.meta["extras"], "extras")
        if not isinstance(ex, dict):
            raise SceneError(f"scene: extras: expected a dict, got a {type(scene.meta['extras']).__name__}")
        d["extras"] = ex
    return d


def _channel_to_dict(ch: Channel, node_ref: str, loc: str) -> dict:
    c = ch.curve
    n, d = c.values.shape
    if ch.component is not None and d != 1:
        raise SceneError(f"scene: {loc}: a per-component channel (component {ch.component}) needs a 1-component curve, not {d}")
    cd: dict[str, Any] = {"node": node_ref, "path": ch.path}
    if ch.component is not None:
        cd["component"] = int(ch.component)
    dflt_kind = "quaternion" if (ch.path == "rotation" and ch.component is None) else "vector"
    if c.kind != dflt_kind:
        cd["kind"] = c.kind
    counts = Counter(int(x) for x in c.interp)
    common = max(sorted(counts), key=lambda k: counts[k])
    if common != Interp.LINEAR:
        cd["interp"] = INTERP_NAMES[Interp(common)]
    if ch.meta:
        cd["meta"] = _jsonable(ch.meta, loc_field(loc, "meta"))
    if c.meta:
        cd["curve_meta"] = _jsonable(c.meta, loc_field(loc, "curve_meta"))
    in_dt, in_dv, out_dt, out_dv = default_handles(c.times, c.values, c.mode)
    scalar = ch.component is not None
    keys = []
    for i in range(n):
        k: dict[str, Any] = {"t": float(c.times[i])}
        k["v"] = float(c.values[i, 0]) if scalar else _floats(c.values[i])
        if int(c.interp[i]) != common:
            k["interp"] = INTERP_NAMES[Interp(int(c.interp[i]))]
        w_in = not (_same(c.in_dt[i], in_dt[i]) and _same(c.in_dv[i], in_dv[i]))
        w_out = not (_same(c.out_dt[i], out_dt[i]) and _same(c.out_dv[i], out_dv[i]))
        inferred = TangentMode.FIXED if (w_in or w_out) else TangentMode.AUTO
        if int(c.mode[i]) != inferred:
            k["mode"] = MODE_NAMES[TangentMode(int(c.mode[i]))]
        if w_in:
            k["in"] = [float(c.in_dt[i])] + _floats(c.in_dv[i])
        if w_out:
            k["out"] = [float(c.out_dt[i])] + _floats(c.out_dv[i])
        if not c.joined[i]:
            k["handles"] = "broken"
        keys.append(k)
    cd["keys"] = keys
    return cd


def _is_scalar(x: Any) -> bool:
    return x is None or isinstance(x, (bool, int, float, str))


def _is_flat(x: Any) -> bool:
    return isinstance(x, list) and all(_is_scalar(v) for v in x)


def _inline(x: Any) -> bool:
    """Whether ``x`` is written on one line."""
    if _is_scalar(x) or _is_flat(x):
        return True
    if isinstance(x, list):
        return all(_is_flat(v) for v in x)
    if isinstance(x, dict):
        return all(_is_scalar(v) or _is_flat(v) for v in x.values()) and len(x) <= 12
    return False


def _render(x: Any, depth: int) -> str:
    if _inline(x):
        return json.dumps(x, ensure_ascii=False, allow_nan=False, separators=(", ", ": "))
    pad = "  " * (depth + 1)
    end = "  " * depth
    if isinstance(x, dict):
        if not x:
            return "{}"
        items = [f"{pad}{json.dumps(k, ensure_ascii=False)}: {_render(v, depth + 1)}" for k, v in x.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if not x:
        return "[]"
    return "[\n" + ",\n".join(pad + _render(v, depth + 1) for v in x) + "\n" + end + "]"


def dumps_native(scene: Scene) -> str:
    """The text of a native scene file: one key, node or camera per line.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    str
        JSON text ending in a newline.
    """
    return _render(scene_to_dict(scene), 0) + "\n"


def render_native(scene: Scene, path: str | os.PathLike = "scene.perftime.json") -> str:
    """The text :func:`save_native` writes, checked by reading it back, without writing anything.

    Parameters
    ----------
    scene : Scene
    path : str or path-like
        Only named in messages.

    Returns
    -------
    str

    Raises
    ------
    SceneError
        The scene cannot be written validly.
    """
    d = scene_to_dict(scene)
    scene_from_dict(copy.deepcopy(d), source=f"{path} (scene being saved)")
    return _render(d, 0) + "\n"


def save_native(scene: Scene, path: str | os.PathLike, *, overwrite: bool = False) -> None:
    """Write a scene as a native ``.perftime.json`` file, atomically.

    The scene is checked by reading the produced JSON back before anything
    is written; the text is then written by :func:`atomicio.write_atomic`
    (a temporary file in the same folder, fsync, rename), so readers see
    either the old file or the complete new one.

    Parameters
    ----------
    scene : Scene
    path : str or path-like
        Destination; ``.perftime.json`` is the conventional ending.
    overwrite : bool
        Replace an existing file.  Without it an existing file is an error,
        even one that appears while the file is written.

    Raises
    ------
    SceneError
        The file exists (and ``overwrite`` is false), the directory is
        missing or unwritable, or the scene cannot be written validly.
    """
    dst = Path(os.fspath(path))
    text = render_native(scene, dst)
    if dst.is_dir():
        raise SceneError(f"{dst}: is a directory; give a file name such as scene{SUFFIX}")
    if not overwrite and dst.exists():
        raise SceneError(f"{dst}: already exists; pass overwrite=True to replace it")
    parent = dst.parent
    if not parent.is_dir():
        raise SceneError(f"{dst}: the directory {str(parent)!r} does not exist")
    try:
        write_atomic(dst, text, overwrite=overwrite)
    except FileExistsError:
        raise SceneError(f"{dst}: already exists; pass overwrite=True to replace it") from None
    except OSError as e:
        raise SceneError(f"{dst}: cannot write the scene file: {e.strerror or e}") from e
