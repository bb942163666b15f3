"""Reading and writing glTF 2.0 (``.gltf`` and ``.glb``) for retiming.

:func:`load_gltf` turns a glTF file into a :class:`~retime.scene.Scene` and
keeps the parsed file in a :class:`GltfDocument`.  :func:`save_gltf` writes
a copy of that document in which only what retiming changes is changed:
the key times (sampler inputs) of the given channels and, for
``CUBICSPLINE`` samplers, their tangents.  Everything else (meshes,
materials, images, extras, extensions, unknown properties, other
animations, the key order of the JSON) comes out as it went in.

Facts of the format used here (glTF 2.0 specification):

* accessor element ``k`` starts at ``bufferView.byteOffset +
  accessor.byteOffset + k * byteStride`` (``byteStride`` defaults to the
  element size); data is little-endian;
* a sparse accessor starts from its bufferView's data (or zeros) and
  replaces the elements listed in ``sparse.indices`` by ``sparse.values``;
* normalized integers decode as ``max(c / 127, -1)`` (BYTE),
  ``c / 255`` (UNSIGNED_BYTE), ``max(c / 32767, -1)`` (SHORT) and
  ``c / 65535`` (UNSIGNED_SHORT);
* a ``CUBICSPLINE`` sampler's output holds, per key, the in-tangent, the
  value and the out-tangent; tangents are derivatives in value units per
  second;
* a GLB is a 12-byte header (``glTF``, version 2, total length) then a
  JSON chunk and an optional BIN chunk, each 4-byte aligned; buffer 0
  without a ``uri`` is the BIN chunk.
"""

from __future__ import annotations

import base64
import binascii
import copy
import json
import os
import pathlib
import re
import struct
import tempfile
import urllib.parse
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

from retime.curves import Curve, Interp, TangentMode
from retime.errors import CurveError, SceneError
from retime.scene import Animation, Camera, Channel, Node, Scene

__all__ = ["GltfDocument", "load_gltf", "render_gltf", "save_gltf"]

_GLB_MAGIC = 0x46546C67  # b"glTF"
_CHUNK_JSON = 0x4E4F534A  # b"JSON"
_CHUNK_BIN = 0x004E4942  # b"BIN\0"

FLOAT = 5126
_COMPONENTS: dict[int, tuple[str, int]] = {
    5120: ("<i1", 1),  # BYTE
    5121: ("<u1", 1),  # UNSIGNED_BYTE
    5122: ("<i2", 2),  # SHORT
    5123: ("<u2", 2),  # UNSIGNED_SHORT
    5125: ("<u4", 4),  # UNSIGNED_INT
    5126: ("<f4", 4),  # FLOAT
}
_NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
#: normalized integer component types the spec allows for rotation / weights outputs
_NORMALIZED_OK = (5120, 5121, 5122, 5123)
_PATH_TYPE = {"translation": "VEC3", "rotation": "VEC4", "scale": "VEC3", "weights": "SCALAR"}
_INTERP = {"LINEAR": Interp.LINEAR, "STEP": Interp.STEP, "CUBICSPLINE": Interp.BEZIER}


@dataclass
class GltfDocument:
    """A glTF file as read: enough to write a faithful copy.

    Attributes
    ----------
    path : pathlib.Path
        The file read.
    json : dict
        The parsed JSON, in file key order.  Never modified by this module.
    buffers : list of bytes
        The data of each ``json["buffers"][i]`` (the BIN chunk for a GLB's
        buffer 0 without ``uri``; ``b""`` for a buffer whose data is not
        available, e.g. an EXT_meshopt_compression fallback buffer).
    is_glb : bool
        Whether the file was binary glTF.
    buffer_files : list of pathlib.Path or None
        For each buffer, the external file its data came from, else None.
    glb_extra_chunks : list of (int, bytes)
        Chunks of unknown type after a GLB's BIN chunk, kept for GLB output.
    json_text : bytes or None
        The JSON exactly as read, reused when the JSON does not change.
    """

    path: pathlib.Path
    json: dict
    buffers: list[bytes]
    is_glb: bool
    buffer_files: list[pathlib.Path | None] = field(default_factory=list)
    glb_extra_chunks: list[tuple[int, bytes]] = field(default_factory=list)
    json_text: bytes | None = None


# =====================================================================
# reading
# =====================================================================


class _Ctx:
    """Error formatting and accessor decoding for one document."""

    def __init__(self, name: str, js: dict, buffers: list[bytes], missing: set[int] | None = None) -> None:
        self.name = name
        self.js = js
        self.buffers = buffers
        self.missing = missing or set()
        self.notes: list[str] = []

    def err(self, msg: str) -> SceneError:
        return SceneError(f"{self.name}: {msg}")

    # ------------------------------------------------------------ helpers
    def item(self, key: str, idx: Any, what: str) -> dict:
        """``js[key][idx]`` or a SceneError naming ``what``."""
        arr = self.js.get(key)
        if not isinstance(idx, int) or isinstance(idx, bool) or not isinstance(arr, list) or not 0 <= idx < len(arr):
            n = len(arr) if isinstance(arr, list) else 0
            raise self.err(f"{what} refers to {key[:-1]} {idx!r}, but the file has {n} {key}")
        obj = arr[idx]
        if not isinstance(obj, dict):
            raise self.err(f"{key[:-1]} {idx} is not a JSON object")
        return obj

    def _int(self, obj: dict, key: str, what: str, default: int | None = None) -> int:
        v = obj.get(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < 0:
            raise self.err(f"{what}: {key} is {v!r}; expected a non-negative integer")
        return v

    def view_bytes(self, bv_idx: Any, what: str) -> tuple[bytes, int, int, int | None, int]:
        """(buffer data, view start, view length, byteStride or None, buffer index)."""
        bv = self.item("bufferViews", bv_idx, what)
        bw = f"bufferView {bv_idx}"
        b = self._int(bv, "buffer", bw)
        self.item("buffers", b, bw)
        if b in self.missing:
            raise self.err(f"{what} needs buffer {b}, whose data is not available (it has no uri)")
        data = self.buffers[b]
        off = self._int(bv, "byteOffset", bw, 0)
        length = self._int(bv, "byteLength", bw)
        if off + length > len(data):
            raise self.err(
                f"{bw} ({what}) spans bytes {off}..{off + length} of buffer {b}, which has only {len(data)} bytes"
            )
        stride = bv.get("byteStride")
        if stride is not None and (not isinstance(stride, int) or stride < 1):
            raise self.err(f"{bw}: byteStride is {stride!r}; expected a positive integer")
        return data, off, length, stride, b

    def accessor(self, idx: Any, what: str) -> tuple[np.ndarray, np.ndarray, dict]:
        """Decode an accessor.

        Returns
        -------
        raw : ndarray, shape (count, ncomp)
            The stored components in their own dtype.
        value : ndarray of float64, shape (count, ncomp)
            Normalized integers decoded by the spec's formulas.
        acc : dict
            The accessor JSON.
        """
        acc = self.item("accessors", idx, what)
        aw = f"accessor {idx} ({what})"
        ctype = acc.get("componentType")
        if ctype not in _COMPONENTS:
            raise self.err(f"{aw} has componentType {ctype!r}; expected one of {sorted(_COMPONENTS)}")
        atype = acc.get("type")
        if atype not in _NCOMP:
            raise self.err(f"{aw} has type {atype!r}; expected one of {', '.join(_NCOMP)}")
        if atype.startswith("MAT"):
            raise self.err(f"{aw} has type {atype}; animation data must be SCALAR or VEC2..VEC4")
        count = acc.get("count")
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise self.err(f"{aw} has count {count!r}; expected a positive integer")
        dt, size = _COMPONENTS[ctype]
        ncomp = _NCOMP[atype]
        elem = size * ncomp
        if "bufferView" in acc:
            data, off, length, stride, _ = self.view_bytes(acc["bufferView"], aw)
            stride = elem if stride is None else stride
            if stride < elem:
                raise self.err(f"{aw}: byteStride {stride} is smaller than the element size {elem}")
            a_off = self._int(acc, "byteOffset", aw, 0)
            need = a_off + stride * (count - 1) + elem
            if need > length:
                raise self.err(
                    f"{aw} needs {need} bytes of bufferView {acc['bufferView']}, which has {length}"
                )
            raw = np.ndarray((count, ncomp), dtype=dt, buffer=data, offset=off + a_off,
                             strides=(stride, size)).copy()
        else:
            if "byteOffset" in acc and acc["byteOffset"] not in (0,):
                raise self.err(f"{aw} has a byteOffset but no bufferView")
            raw = np.zeros((count, ncomp), dtype=dt)
        sp = acc.get("sparse")
        if sp is not None:
            if not isinstance(sp, dict):
                raise self.err(f"{aw}: sparse is not an object")
            scount = sp.get("count")
            if not isinstance(scount, int) or scount < 1 or scount > count:
                raise self.err(f"{aw}: sparse.count is {scount!r}; expected 1..{count}")
            si = sp.get("indices")
            sv = sp.get("values")
            if not isinstance(si, dict) or not isinstance(sv, dict):
                raise self.err(f"{aw}: sparse needs 'indices' and 'values' objects")
            ict = si.get("componentType")
            if ict not in (5121, 5123, 5125):
                raise self.err(
                    f"{aw}: sparse.indices componentType is {ict!r}; expected 5121, 5123 or 5125"
                )
            idt, isize = _COMPONENTS[ict]
            idata, ioff, ilen, _, _ = self.view_bytes(si.get("bufferView"), f"{aw} sparse indices")
            io = self._int(si, "byteOffset", f"{aw} sparse.indices", 0)
            if io + isize * scount > ilen:
                raise self.err(f"{aw}: sparse indices overrun their bufferView")
            ind = np.frombuffer(idata, dtype=idt, count=scount, offset=ioff + io).astype(np.int64)
            vdata, voff, vlen, _, _ = self.view_bytes(sv.get("bufferView"), f"{aw} sparse values")
            vo = self._int(sv, "byteOffset", f"{aw} sparse.values", 0)
            if vo + elem * scount > vlen:
                raise self.err(f"{aw}: sparse values overrun their bufferView")
            vals = np.frombuffer(vdata, dtype=dt, count=scount * ncomp, offset=voff + vo).reshape(scount, ncomp)
            if np.any(ind >= count):
                raise self.err(f"{aw}: sparse index {int(ind.max())} is out of range (count {count})")
            if scount > 1 and not np.all(np.diff(ind) > 0):
                raise self.err(f"{aw}: sparse indices must be strictly increasing")
            raw[ind] = vals
        value = raw.astype(np.float64)
        if acc.get("normalized", False):
            if ctype == FLOAT:
                raise self.err(f"{aw} is FLOAT and normalized; only integer accessors may be normalized")
            value = _decode_normalized(raw, ctype)
        return raw, value, acc


def _decode_normalized(raw: np.ndarray, ctype: int) -> np.ndarray:
    """Normalized integers to float64 by the glTF 2.0 formulas."""
    c = raw.astype(np.float64)
    if ctype == 5120:
        return np.maximum(c / 127.0, -1.0)
    if ctype == 5121:
        return c / 255.0
    if ctype == 5122:
        return np.maximum(c / 32767.0, -1.0)
    if ctype == 5123:
        return c / 65535.0
    return c / 4294967295.0


def _is_data_uri(uri: str) -> bool:
    return uri.startswith("data:")


def _has_scheme(uri: str) -> bool:
    return re.match(r"^[A-Za-z][A-Za-z0-9+.\-]*:", uri) is not None and not re.match(r"^[A-Za-z]:[\\/]", uri)


def _decode_data_uri(uri: str) -> bytes:
    head, sep, payload = uri.partition(",")
    if not sep:
        raise ValueError("data: URI without a comma")
    if head.endswith(";base64"):
        return base64.b64decode(payload, validate=False)
    return urllib.parse.unquote_to_bytes(payload)


def _uri_path(base_dir: pathlib.Path, uri: str) -> pathlib.Path:
    """The file a relative URI names, resolved against ``base_dir``."""
    p = pathlib.Path(urllib.parse.unquote(uri))
    return p if p.is_absolute() else base_dir / p


def _parse_glb(name: str, data: bytes) -> tuple[bytes, bytes | None, list[tuple[int, bytes]]]:
    """Split a GLB into (JSON bytes, BIN bytes or None, other chunks)."""
    if len(data) < 20:
        raise SceneError(f"{name}: GLB file of {len(data)} bytes is too short; expected a 12-byte header and a JSON chunk")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != _GLB_MAGIC:
        raise SceneError(f"{name}: not a GLB file (magic {data[:4]!r}, expected b'glTF')")
    if version != 2:
        raise SceneError(f"{name}: GLB container version {version}; expected 2")
    if length != len(data):
        raise SceneError(f"{name}: GLB header says {length} bytes but the file has {len(data)}; it may be truncated")
    pos = 12
    chunks: list[tuple[int, bytes]] = []
    while pos < length:
        if pos + 8 > length:
            raise SceneError(f"{name}: GLB chunk header at byte {pos} is cut off")
        clen, ctype = struct.unpack_from("<II", data, pos)
        if pos + 8 + clen > length:
            raise SceneError(f"{name}: GLB chunk at byte {pos} claims {clen} bytes, past the end of the file")
        chunks.append((ctype, data[pos + 8: pos + 8 + clen]))
        pos += 8 + clen
    if not chunks or chunks[0][0] != _CHUNK_JSON:
        raise SceneError(f"{name}: the first GLB chunk must be JSON (type 0x4E4F534A)")
    bin_chunk = None
    rest = chunks[1:]
    if rest and rest[0][0] == _CHUNK_BIN:
        bin_chunk = rest[0][1]
        rest = rest[1:]
    for ct, _ in rest:
        if ct in (_CHUNK_JSON, _CHUNK_BIN):
            raise SceneError(f"{name}: GLB has a second {'JSON' if ct == _CHUNK_JSON else 'BIN'} chunk")
    return chunks[0][1], bin_chunk, rest


def _read_document(path: pathlib.Path) -> tuple[GltfDocument, set[int]]:
    name = path.name
    try:
        data = path.read_bytes()
    except OSError as e:
        raise SceneError(f"{name}: cannot read the file ({e.strerror or e})") from None
    is_glb = data[:4] == b"glTF"
    bin_chunk = None
    extra: list[tuple[int, bytes]] = []
    if is_glb:
        json_bytes, bin_chunk, extra = _parse_glb(name, data)
    else:
        if path.suffix.lower() == ".glb":
            raise SceneError(f"{name}: not a GLB file (it does not start with b'glTF')")
        json_bytes = data
    try:
        js = json.loads(json_bytes.rstrip(b"\0 ").decode("utf-8-sig"))
    except UnicodeDecodeError as e:
        raise SceneError(f"{name}: the glTF JSON is not valid UTF-8 ({e.reason} at byte {e.start})") from None
    except json.JSONDecodeError as e:
        raise SceneError(f"{name}: invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    if not isinstance(js, dict):
        raise SceneError(f"{name}: the glTF JSON must be an object, got {type(js).__name__}")
    asset = js.get("asset")
    ver = asset.get("version") if isinstance(asset, dict) else None
    if not isinstance(ver, str) or not ver.startswith("2."):
        raise SceneError(f"{name}: asset.version is {ver!r}; expected a glTF 2.x file")
    for key in ("nodes", "accessors", "bufferViews", "buffers", "animations", "cameras", "meshes"):
        if key in js and not isinstance(js[key], list):
            raise SceneError(f"{name}: '{key}' must be an array")
    buffers: list[bytes] = []
    files: list[pathlib.Path | None] = []
    missing: set[int] = set()
    for i, buf in enumerate(js.get("buffers", [])):
        if not isinstance(buf, dict):
            raise SceneError(f"{name}: buffer {i} is not a JSON object")
        blen = buf.get("byteLength")
        if not isinstance(blen, int) or blen < 0:
            raise SceneError(f"{name}: buffer {i} has byteLength {blen!r}; expected a non-negative integer")
        uri = buf.get("uri")
        fpath = None
        if uri is None:
            if is_glb and i == 0:
                if bin_chunk is None:
                    raise SceneError(f"{name}: buffer 0 has no uri but the GLB has no BIN chunk")
                bdata = bin_chunk
            elif buf.get("extensions"):
                bdata = b""  # e.g. EXT_meshopt_compression fallback; no data of its own
                missing.add(i)
                buffers.append(bdata)
                files.append(None)
                continue
            else:
                raise SceneError(
                    f"{name}: buffer {i} has no uri; only buffer 0 of a .glb file may omit it"
                )
        elif not isinstance(uri, str):
            raise SceneError(f"{name}: buffer {i} uri is {uri!r}; expected a string")
        elif _is_data_uri(uri):
            try:
                bdata = _decode_data_uri(uri)
            except (ValueError, binascii.Error) as e:
                raise SceneError(f"{name}: buffer {i} has a bad data: URI ({e})") from None
        elif _has_scheme(uri):
            raise SceneError(f"{name}: buffer {i} uri {uri!r} is not a relative file name or a data: URI; only those can be read")
        else:
            fpath = _uri_path(path.parent, uri)
            try:
                bdata = fpath.read_bytes()
            except OSError as e:
                raise SceneError(
                    f"{name}: buffer {i} file {uri!r} cannot be read ({e.strerror or e}); expected it beside the .gltf at {fpath}"
                ) from None
        if len(bdata) < blen:
            raise SceneError(f"{name}: buffer {i} has {len(bdata)} bytes; its byteLength says {blen}")
        buffers.append(bytes(bdata))
        files.append(fpath)
    doc = GltfDocument(path=path, json=js, buffers=buffers, is_glb=is_glb, buffer_files=files,
                       glb_extra_chunks=extra, json_text=bytes(json_bytes))
    return doc, missing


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
    doc, missing = _read_document(path)
    ctx = _Ctx(path.name, doc.json, doc.buffers, missing)
    js = doc.json
    notes: list[str] = []

    # cameras
    cameras: list[Camera] = []
    for ci, cam in enumerate(js.get("cameras", [])):
        cameras.append(_camera(ctx, ci, cam))

    # nodes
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
        if cam is not None and (not isinstance(cam, int) or not 0 <= cam < len(cameras)):
            raise ctx.err(f"node {ni} has camera {cam!r}; the file has {len(cameras)} cameras")
        nodes.append(Node(name=nm, parent=parents.get(ni), camera=cam, **kw))
    for ni in range(len(nodes)):  # cycle check
        seen = set()
        i: int | None = ni
        while i is not None:
            if i in seen:
                raise ctx.err(f"the node hierarchy has a cycle through node {ni}")
            seen.add(i)
            i = parents.get(i)

    # animations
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
                ptr = _animation_pointer(tgt)
                if ptr is not None and isinstance(ptr[0], int):
                    node, p, via_pointer = ptr[0], ptr[1], True  # /nodes/N/translation: an ordinary channel
                else:
                    unread.setdefault(ai, []).append(
                        (ci, f"KHR_animation_pointer {ptr[1] if ptr else None!r}"))
                    notes.append(f"{cw}: KHR_animation_pointer target {ptr[1] if ptr else None!r} is not retimed; "
                                 "it is kept in the file untouched")
                    continue
            if p not in _PATH_TYPE or node is None:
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
    for ai, anim in enumerate(animations):
        seen_t: dict[tuple[int, str], int] = {}
        for c in anim.channels:
            key = (c.node, c.path)
            if key in seen_t:
                raise ctx.err(
                    f"animation {ai} channels {seen_t[key]} and {c.meta['gltf_channel']} both animate "
                    f"{nodes[c.node].name}.{c.path}; glTF allows one channel per target"
                )
            seen_t[key] = c.meta["gltf_channel"]

    meta: dict[str, Any] = {"source": str(path), "format": "glb" if doc.is_glb else "gltf",
                            "notes": notes + ctx.notes, "unnamed_nodes": unnamed,
                            "unread_channels": {animations[ai].name: v for ai, v in unread.items()}}
    return Scene(nodes=nodes, animations=animations, cameras=cameras, meta=meta), doc


_NODE_POINTER = re.compile(r"^/nodes/(\d+)/(translation|rotation|scale|weights)$")


def _animation_pointer(target: dict) -> tuple[int | None, str] | None:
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


def _floats(ctx: _Ctx, v: Any, n: int, what: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        raise ctx.err(f"{what} must be an array of {n} numbers")
    return np.asarray(v, dtype=np.float64)


def _num(ctx: _Ctx, obj: dict, key: str, what: str, default: float | None = None, required: bool = False) -> float | None:
    v = obj.get(key, default)
    if v is None:
        if required:
            raise ctx.err(f"{what} has no {key}; expected a number")
        return None
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        raise ctx.err(f"{what}: {key} is {v!r}; expected a number")
    return float(v)


def _camera(ctx: _Ctx, ci: int, cam: Any) -> Camera:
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


def _read_input(ctx: _Ctx, ai: int, si: int, idx: Any) -> tuple[np.ndarray, dict]:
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


def _read_output(ctx: _Ctx, ai: int, si: int, idx: Any, path: str) -> tuple[np.ndarray, dict]:
    what = f"animation {ai} sampler {si} output"
    raw, val, acc = ctx.accessor(idx, what)
    aw = f"accessor {idx} ({what})"
    ctype = acc["componentType"]
    if acc["type"] != _PATH_TYPE[path]:
        raise ctx.err(f"{aw} has type {acc['type']}; {path} outputs must be {_PATH_TYPE[path]}")
    if ctype != FLOAT:
        if path in ("translation", "scale"):
            raise ctx.err(f"{aw} has componentType {ctype}; {path} outputs must be FLOAT (5126)")
        if ctype not in _NORMALIZED_OK or not acc.get("normalized", False):
            raise ctx.err(
                f"{aw} has componentType {ctype}{'' if acc.get('normalized') else ' (not normalized)'}; "
                f"{path} outputs must be FLOAT or normalized BYTE/UNSIGNED_BYTE/SHORT/UNSIGNED_SHORT"
            )
    if not np.all(np.isfinite(val)):
        raise ctx.err(f"{aw} holds NaN or infinite values")
    return val, acc


def _sampler_curve(ctx: _Ctx, ai: int, si: int, sampler: Any, path: str, node: int) -> Curve:
    sw = f"animation {ai} sampler {si}"
    if not isinstance(sampler, dict):
        raise ctx.err(f"{sw} is not a JSON object")
    interp = sampler.get("interpolation", "LINEAR")
    if interp not in _INTERP:
        raise ctx.err(f"{sw} has interpolation {interp!r}; expected LINEAR, STEP or CUBICSPLINE")
    t, _ = _read_input(ctx, ai, si, sampler.get("input"))
    if t[0] < 0:
        ctx.notes.append(f"{sw}: first key at {t[0]} s; glTF requires times >= 0")
    out, oacc = _read_output(ctx, ai, si, sampler.get("output"), path)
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
            curve = Curve.from_keys(t, vals, _INTERP[interp], kind=kind, mode=TangentMode.FIXED)
            curve.meta["gltf_interpolation"] = interp
    except CurveError as e:
        raise ctx.err(f"{sw}: {e}") from None
    return curve


# =====================================================================
# writing
# =====================================================================


@dataclass
class _Req:
    """What one channel asks its sampler to hold."""

    ai: int
    ci: int
    si: int
    interp: str
    times: np.ndarray  # float32, shape (n,)
    output: np.ndarray | None  # float32, shape (m, ncomp), or None = unchanged
    out_type: str
    label: str

    def key(self) -> tuple[bytes, bytes | None]:
        return self.times.tobytes(), None if self.output is None else self.output.tobytes()


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-9 * np.maximum(1.0, np.abs(b))))


def _request(ctx: _Ctx, doc: GltfDocument, scene: Scene, ch: Channel) -> _Req | None:
    """The new sampler data of a channel, or None when nothing changed."""
    label = ch.label(scene) if 0 <= ch.node < len(scene.nodes) else f"node {ch.node}.{ch.path}"
    try:
        ai, ci, si = (int(ch.meta[k]) for k in ("gltf_animation", "gltf_channel", "gltf_sampler"))
    except (KeyError, TypeError, ValueError):
        raise ctx.err(f"channel {label} was not loaded from a glTF file (its meta lacks gltf_animation/gltf_channel/gltf_sampler)") from None
    anims = doc.json.get("animations", [])
    if not 0 <= ai < len(anims) or not 0 <= ci < len(anims[ai].get("channels", [])):
        raise ctx.err(f"channel {label} names animation {ai} channel {ci}, which this document does not have")
    jc = anims[ai]["channels"][ci]
    tgt = jc.get("target", {}) if isinstance(jc.get("target"), dict) else {}
    node_path = (tgt.get("node"), tgt.get("path"))
    if tgt.get("path") == "pointer":
        node_path = _animation_pointer(tgt) or (None, None)
    if jc.get("sampler") != si or node_path != (ch.node, ch.path):
        raise ctx.err(f"channel {label} does not match animation {ai} channel {ci} of this document (wrong document?)")
    if ch.component is not None:
        raise ctx.err(f"channel {label} is a single-component curve; glTF samplers hold whole vectors")
    sampler = anims[ai]["samplers"][si]
    interp = sampler.get("interpolation", "LINEAR")
    old_t, _ = _read_input(ctx, ai, si, sampler["input"])
    old_out, oacc = _read_output(ctx, ai, si, sampler["output"], ch.path)
    c = ch.curve
    n = old_t.shape[0]
    cw = f"channel {label} (animation {ai} sampler {si}, {interp})"
    if c.n_keys != n:
        raise ctx.err(f"{cw}: the curve has {c.n_keys} keys, the sampler {n}; retiming must keep the keys")
    t32 = c.times.astype(np.float32)
    if np.any(t32 < 0):
        raise ctx.err(f"{cw}: key time {float(c.times.min()):.6g} s is negative; glTF needs times >= 0 "
                      "(perftime retime --shift-to-zero moves every animation so the first key is at 0 s)")
    if n > 1 and not np.all(np.diff(t32) > 0):
        k = int(np.argmax(~(np.diff(t32) > 0)))
        raise ctx.err(f"{cw}: keys {k} and {k + 1} ({c.times[k]} s, {c.times[k + 1]} s) are not strictly increasing as 32-bit floats")
    per_key = 3 if interp == "CUBICSPLINE" else 1
    d = old_out.shape[0] // (n * per_key) * old_out.shape[1]
    if c.dim != d:
        raise ctx.err(f"{cw}: the curve has {c.dim} components, the sampler {d}")
    old_vals = old_out.reshape(n * per_key, d)[per_key // 2::per_key]
    if not _close(c.values, old_vals):
        raise ctx.err(f"{cw}: key values differ from the file's; save_gltf writes only key times and tangents")
    want = {"LINEAR": Interp.LINEAR, "STEP": Interp.STEP, "CUBICSPLINE": Interp.BEZIER}[interp]
    if n > 1 and np.any(c.interp[:-1] != want):
        raise ctx.err(f"{cw}: the curve's segments are not all {want.name}; a {interp} sampler cannot hold them")
    out = None
    if interp == "CUBICSPLINE":
        if not c.is_hermite(rtol=1e-7):
            raise ctx.err(f"{cw}: the curve's handles are not a third of their segments, so CUBICSPLINE cannot hold it")
        # slope = handle dv / handle dt, with the segment lengths the file will hold
        # (float32 times), so each stored segment has exactly the curve's handle values
        h32 = np.diff(t32.astype(np.float64))
        a = np.zeros((n, d))
        b = np.zeros((n, d))
        a[1:] = c.in_dv[1:] / (-h32 / 3.0)[:, None]
        b[:-1] = c.out_dv[:-1] / (h32 / 3.0)[:, None]
        old = old_out.reshape(n, 3, d)
        a[0] = np.asarray(c.meta.get("gltf_first_in_tangent", old[0, 0]), dtype=np.float64).reshape(d)
        b[-1] = np.asarray(c.meta.get("gltf_last_out_tangent", old[-1, 2]), dtype=np.float64).reshape(d)
        new = np.stack([a, old[:, 1], b], axis=1)  # values exactly as stored
        if not _close(new, old):
            out = new.reshape(n * 3, -1).reshape(old_out.shape).astype(np.float32)
            if not np.all(np.isfinite(out)):
                raise ctx.err(f"{cw}: a tangent overflows a 32-bit float")
    if np.array_equal(t32, old_t.astype(np.float32)) and out is None:
        return None
    return _Req(ai, ci, si, interp, t32.reshape(-1), out, oacc["type"], label)


def _accessor_refs(js: dict) -> dict[int, list[tuple]]:
    """Every known reference to each accessor index."""
    refs: dict[int, list[tuple]] = {}

    def add(i: Any, who: tuple) -> None:
        if isinstance(i, int):
            refs.setdefault(i, []).append(who)

    for ai, a in enumerate(js.get("animations", []) or []):
        for si, s in enumerate(a.get("samplers", []) or []):
            add(s.get("input"), ("anim", ai, si, "input"))
            add(s.get("output"), ("anim", ai, si, "output"))
    for mi, m in enumerate(js.get("meshes", []) or []):
        for pi, p in enumerate(m.get("primitives", []) or []):
            for k, v in (p.get("attributes") or {}).items():
                add(v, ("mesh", mi, pi, k))
            add(p.get("indices"), ("mesh", mi, pi, "indices"))
            for ti, t in enumerate(p.get("targets") or []):
                for k, v in t.items():
                    add(v, ("target", mi, pi, ti, k))
    for ki, s in enumerate(js.get("skins", []) or []):
        add(s.get("inverseBindMatrices"), ("skin", ki))
    for ni, n in enumerate(js.get("nodes", []) or []):
        inst = (n.get("extensions") or {}).get("EXT_mesh_gpu_instancing") or {}
        for k, v in (inst.get("attributes") or {}).items():
            add(v, ("instancing", ni, k))
    return refs


def _byte_spans(js: dict, idx: int, ends_only: bool = False) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Byte intervals an accessor occupies: [(buffer, starts, ends)].

    With ``ends_only`` each part is one interval from its first to its last byte.
    """
    acc = js["accessors"][idx]
    out = []
    ctype = acc.get("componentType")
    ncomp = _NCOMP.get(acc.get("type"), 1)
    size = _COMPONENTS.get(ctype, ("", 4))[1]
    elem = size * ncomp
    count = int(acc.get("count", 0))
    views = js.get("bufferViews", [])
    if isinstance(acc.get("bufferView"), int) and acc["bufferView"] < len(views):
        bv = views[acc["bufferView"]]
        stride = bv.get("byteStride") or elem
        s0 = bv.get("byteOffset", 0) + acc.get("byteOffset", 0)
        if ends_only:
            out.append((bv.get("buffer", 0), np.array([s0]), np.array([s0 + stride * max(count - 1, 0) + elem])))
        else:
            st = s0 + stride * np.arange(count, dtype=np.int64)
            out.append((bv.get("buffer", 0), st, st + elem))
    sp = acc.get("sparse")
    if isinstance(sp, dict):
        for part, nbytes in (("indices", _COMPONENTS.get((sp.get("indices") or {}).get("componentType"), ("", 4))[1]),
                             ("values", elem)):
            o = sp.get(part) or {}
            if isinstance(o.get("bufferView"), int) and o["bufferView"] < len(views):
                bv = views[o["bufferView"]]
                s0 = bv.get("byteOffset", 0) + o.get("byteOffset", 0)
                out.append((bv.get("buffer", 0), np.array([s0]), np.array([s0 + nbytes * int(sp.get("count", 0))])))
    return out


def _footprint(js: dict, idx: int) -> list[tuple[int, int, int]]:
    """(buffer, first byte, end byte) ranges an accessor's data lies within."""
    return [(b, int(s[0]), int(e[-1])) for b, s, e in _byte_spans(js, idx, ends_only=True) if s.size]


def _overlaps(spans_a: list, spans_b: list) -> bool:
    for ba, sa, ea in spans_a:
        for bb, sb, eb in spans_b:
            if ba != bb or sa.size == 0 or sb.size == 0:
                continue
            if ea.max() <= sb.min() or eb.max() <= sa.min():
                continue
            # exact test: sort b's intervals, check each of a's
            order = np.argsort(sb, kind="stable")
            sbs = sb[order]
            run_max = np.maximum.accumulate(eb[order])
            pos = np.searchsorted(sbs, ea, side="left")  # b intervals starting before each a ends
            hit = (pos > 0) & (run_max[np.maximum(pos - 1, 0)] > sa)
            if np.any(hit):
                return True
    return False


class _Writer:
    """Accumulates changes to a deep copy of a document."""

    def __init__(self, ctx: _Ctx, doc: GltfDocument, out_glb: bool) -> None:
        self.ctx = ctx
        self.doc = doc
        self.js = copy.deepcopy(doc.json)
        self.bufs: dict[int, bytearray] = {}
        self.out_glb = out_glb
        self._footprints: list[list[tuple[int, int, int]]] | None = None

    def buf(self, i: int) -> bytearray:
        if i not in self.bufs:
            self.bufs[i] = bytearray(self.doc.buffers[i])
        return self.bufs[i]

    def append_accessor(self, data: np.ndarray, atype: str, like: dict, home_buffer: int, is_input: bool) -> int:
        """Append a tightly packed FLOAT accessor, returning its index."""
        b = 0 if self.out_glb else home_buffer
        jbuf = self.js["buffers"][b]
        raw = np.ascontiguousarray(data, dtype="<f4").tobytes()
        ba = self.buf(b)
        end = int(jbuf["byteLength"])
        del ba[end:]
        ba.extend(b"\0" * ((-end) % 4))
        off = len(ba)
        ba.extend(raw)
        jbuf["byteLength"] = len(ba)
        views = self.js.setdefault("bufferViews", [])
        views.append({"buffer": b, "byteOffset": off, "byteLength": len(raw)})
        acc: dict[str, Any] = {"bufferView": len(views) - 1, "componentType": FLOAT,
                               "count": int(data.shape[0]), "type": atype}
        if is_input:
            acc["min"] = [float(data.min())]
            acc["max"] = [float(data.max())]
        if isinstance(like.get("name"), str):
            acc["name"] = like["name"]
        accs = self.js.setdefault("accessors", [])
        accs.append(acc)
        return len(accs) - 1

    def writable_in_place(self, idx: int) -> bool:
        """Whether accessor ``idx`` is plain FLOAT data whose bytes nothing else uses."""
        acc = self.js["accessors"][idx]
        if "sparse" in acc or not isinstance(acc.get("bufferView"), int):
            return False
        if acc.get("componentType") != FLOAT or acc.get("normalized"):
            return False
        if self.doc.json["bufferViews"][acc["bufferView"]].get("buffer") in self.ctx.missing:
            return False
        js0 = self.doc.json
        if self._footprints is None:
            self._footprints = [_footprint(js0, j) for j in range(len(js0.get("accessors", [])))]
        fps = self._footprints
        mine = _byte_spans(js0, idx)
        for j in range(len(fps)):
            if j == idx or not any(b1 == b2 and lo1 < hi2 and lo2 < hi1
                                   for b1, lo1, hi1 in fps[idx] for b2, lo2, hi2 in fps[j]):
                continue  # cheap reject: the byte ranges do not even meet
            if _overlaps(mine, _byte_spans(js0, j)):
                return False
        used_views = set()
        for a in js0.get("accessors", []):
            used_views.add(a.get("bufferView"))
            sp = a.get("sparse") or {}
            used_views.add((sp.get("indices") or {}).get("bufferView"))
            used_views.add((sp.get("values") or {}).get("bufferView"))
        for vi, bv in enumerate(js0.get("bufferViews", [])):
            if vi in used_views:
                continue  # views not used by accessors belong to images or extensions: protect them
            s = bv.get("byteOffset", 0)
            span = [(bv.get("buffer", 0), np.array([s]), np.array([s + bv.get("byteLength", 0)]))]
            if _overlaps(mine, span):
                return False
        return True

    def overwrite(self, idx: int, data: np.ndarray, is_input: bool) -> None:
        acc = self.js["accessors"][idx]
        bv = self.js["bufferViews"][acc["bufferView"]]
        ncomp = data.shape[1]
        stride = bv.get("byteStride") or 4 * ncomp
        ba = self.buf(bv["buffer"])
        view = np.ndarray(data.shape, dtype="<f4", buffer=ba,
                          offset=bv.get("byteOffset", 0) + acc.get("byteOffset", 0), strides=(stride, 4))
        view[...] = data
        del view
        if is_input or "min" in acc or "max" in acc:
            acc["min"] = [float(x) for x in data.min(axis=0)]
            acc["max"] = [float(x) for x in data.max(axis=0)]


def _pack_buffers(w: _Writer, buffers: list[bytes], files: list[pathlib.Path | None], missing: set[int],
                  ) -> tuple[list[bytes], list[pathlib.Path | None], set[int]]:
    """Move every buffer with data into buffer 0, the BIN chunk of a ``.glb`` being written.

    Each packed buffer starts on an 8-byte boundary after the previous one;
    its buffer views (and ``EXT_meshopt_compression`` views) are pointed at
    buffer 0 with their offsets shifted, and it is removed from the buffer
    list.  Buffers without data of their own (``missing``) stay, renumbered.

    Parameters
    ----------
    w : _Writer
        Its ``js`` and ``bufs`` are changed in place.
    buffers, files : list
        The source bytes and file of each buffer, by index.
    missing : set of int
        Buffers with no data (extension fallbacks).

    Returns
    -------
    (buffers, files, missing)
        The same, indexed by the new buffer numbers.
    """
    js = w.js
    jbufs = js.get("buffers", [])
    if len(jbufs) < 2 or 0 in missing:
        return buffers, files, missing
    packed = [i for i in range(1, len(jbufs)) if i not in missing]
    if not packed:
        return buffers, files, missing
    ba = w.buf(0)
    del ba[int(jbufs[0]["byteLength"]):]
    base: dict[int, int] = {}
    for i in packed:
        ba.extend(b"\0" * ((-len(ba)) % 8))
        base[i] = len(ba)
        data = bytes(w.bufs[i]) if i in w.bufs else buffers[i]
        ba.extend(data[: int(jbufs[i]["byteLength"])])
    jbufs[0]["byteLength"] = len(ba)
    keep = [i for i in range(len(jbufs)) if i not in base]
    renumber = {old: new for new, old in enumerate(keep)}

    def repoint(obj: dict, offset_key: str) -> None:
        b = obj.get("buffer", 0)
        if not isinstance(b, int):
            return
        if b in base:
            obj[offset_key] = int(obj.get(offset_key, 0)) + base[b]
            obj["buffer"] = 0
        elif b in renumber:
            obj["buffer"] = renumber[b]

    for bv in js.get("bufferViews", []) or []:
        if not isinstance(bv, dict):
            continue
        repoint(bv, "byteOffset")
        mo = (bv.get("extensions") or {}).get("EXT_meshopt_compression")
        if isinstance(mo, dict):
            repoint(mo, "byteOffset")
    js["buffers"] = [jbufs[i] for i in keep]
    w.bufs = {renumber[i]: b for i, b in w.bufs.items() if i in renumber}
    return ([buffers[i] for i in keep], [files[i] for i in keep],
            {renumber[i] for i in missing if i in renumber})


def _out_format(out: pathlib.Path) -> bool:
    suf = out.suffix.lower()
    if suf not in (".gltf", ".glb"):
        raise SceneError(f"{out.name}: output must end in .gltf or .glb")
    return suf == ".glb"


def _same_file(a: pathlib.Path, b: pathlib.Path) -> bool:
    try:
        return os.path.realpath(a) == os.path.realpath(b)
    except OSError:
        return False


def _image_files(doc: GltfDocument) -> list[pathlib.Path]:
    out = []
    for im in doc.json.get("images", []) or []:
        uri = im.get("uri") if isinstance(im, dict) else None
        if isinstance(uri, str) and not _is_data_uri(uri) and not _has_scheme(uri):
            out.append(_uri_path(doc.path.parent, uri))
    return out


def _rel_uri(target: pathlib.Path, out_dir: pathlib.Path) -> str:
    rel = os.path.relpath(os.path.realpath(target), os.path.realpath(out_dir))
    return urllib.parse.quote(rel.replace(os.sep, "/"))


def _atomic_write(path: pathlib.Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        try:
            mode = os.stat(path).st_mode & 0o7777
        except OSError:
            um = os.umask(0)
            os.umask(um)
            mode = 0o666 & ~um
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _dump_json(js: dict, pretty: bool) -> bytes:
    if pretty:
        return json.dumps(js, indent=2, ensure_ascii=False).encode("utf-8")
    return json.dumps(js, separators=(",", ":"), ensure_ascii=False).encode("utf-8")


def _glb_bytes(json_bytes: bytes, bin_data: bytes | None, extra: Iterable[tuple[int, bytes]]) -> bytes:
    jb = json_bytes + b" " * ((-len(json_bytes)) % 4)
    parts = [struct.pack("<II", len(jb), _CHUNK_JSON), jb]
    if bin_data is not None:
        bb = bytes(bin_data) + b"\0" * ((-len(bin_data)) % 4)
        parts += [struct.pack("<II", len(bb), _CHUNK_BIN), bb]
    for ct, cd in extra:
        cd = bytes(cd) + b"\0" * ((-len(cd)) % 4)
        parts += [struct.pack("<II", len(cd), ct), cd]
    body = b"".join(parts)
    return struct.pack("<III", _GLB_MAGIC, 2, 12 + len(body)) + body


def save_gltf(doc: GltfDocument, scene: Scene, out_path: str | os.PathLike, *,
              channels: list[Channel], force: bool = False) -> None:
    """Write a copy of ``doc`` with the given channels' timing replaced.

    The files of :func:`render_gltf`, each written atomically (the buffer
    files first, the document last); see there for what is written.
    """
    for p, data in render_gltf(doc, scene, out_path, channels=channels, force=force):
        _atomic_write(p, data)


def render_gltf(doc: GltfDocument, scene: Scene, out_path: str | os.PathLike, *,
                channels: list[Channel], force: bool = False) -> list[tuple[pathlib.Path, bytes]]:
    """The files of a copy of ``doc`` with the given channels' timing replaced, not yet written.

    For each channel (from ``scene.animations[...]``, its ``.curve``
    replaced by a retimed curve with the same number of keys and values),
    the sampler's input times are written and, for ``CUBICSPLINE``, the
    tangents (slope = handle dv / handle dt; the first key's in-tangent
    and the last key's out-tangent as loaded).  Nothing else changes.

    An accessor is overwritten in place only when every reference to it is
    being rewritten with the same data and its bytes are shared with
    nothing else; otherwise a new FLOAT accessor and bufferView are
    appended (to the BIN chunk for ``.glb`` output).  A sampler shared by
    channels that must differ is copied.

    Parameters
    ----------
    doc : GltfDocument
        From :func:`load_gltf`; not modified.
    scene : Scene
        The scene loaded with ``doc`` (used for channel names in messages).
    out_path : str or path-like
        ``.gltf`` or ``.glb``; the format follows the suffix.  Changed
        external buffers are written beside it as ``<stem>.bin`` (or
        ``<stem>_<i>.bin``); relative URIs of unchanged buffers and images
        are rewritten to resolve from its folder.
    channels : list of Channel
        The channels to write.
    force : bool
        Allow ``out_path`` to be the input file or one of its buffer files.

    Returns
    -------
    list of (Path, bytes)
        Every file to write: the external buffers first, ``out_path`` last.

    Raises
    ------
    SceneError
        A channel that does not fit its sampler, or a refused output path.
    """
    out = pathlib.Path(out_path)
    inputs = [doc.path] + [f for f in doc.buffer_files if f is not None]
    if not force and any(_same_file(out, f) for f in inputs):
        raise SceneError(f"{out.name}: refusing to overwrite the input file or one of its buffers; pass force=True to do so")
    out_glb = _out_format(out)
    if any(_same_file(out, f) for f in _image_files(doc)):
        raise SceneError(f"{out.name}: refusing to overwrite an image the document uses")
    if not out.parent.is_dir():
        raise SceneError(f"{out.name}: the output folder {out.parent} does not exist")
    if out.is_dir():
        raise SceneError(f"{out}: is a folder; expected a file name such as {out.stem}-retimed{out.suffix}")
    missing = {i for i, b in enumerate(doc.json.get("buffers", [])) if "uri" not in b and not (doc.is_glb and i == 0)}
    ctx = _Ctx(doc.path.name, doc.json, doc.buffers, missing)
    w = _Writer(ctx, doc, out_glb)
    js = w.js

    # ---- requests, grouped by sampler
    reqs: dict[tuple[int, int], _Req] = {}
    seen: dict[tuple[int, int], tuple | None] = {}
    for ch in channels:
        r = _request(ctx, doc, scene, ch)
        k = (int(ch.meta["gltf_animation"]), int(ch.meta["gltf_channel"]))
        key = None if r is None else r.key()
        if k in seen and seen[k] != key:
            raise ctx.err(f"channel {ch.label(scene)} is given twice with different curves")
        seen[k] = key
        if r is not None:
            reqs[k] = r
    users: dict[tuple[int, int], list[int]] = {}
    for ai, a in enumerate(doc.json.get("animations", [])):
        for ci, c in enumerate(a.get("channels", [])):
            users.setdefault((ai, c.get("sampler")), []).append(ci)

    # role -> new data; role = (ai, si, "input"|"output")
    role_data: dict[tuple, tuple[np.ndarray, str, dict, int]] = {}
    new_sampler_roles: list[tuple] = []
    copied_refs: set[int] = set()  # accessors that sampler copies still read unchanged
    by_sampler: dict[tuple[int, int], list[_Req]] = {}
    for r in reqs.values():
        by_sampler.setdefault((r.ai, r.si), []).append(r)
    for (ai, si), rs in sorted(by_sampler.items()):
        variants: dict[tuple, list[_Req]] = {}
        for r in rs:
            variants.setdefault(r.key(), []).append(r)
        persist = len(rs) < len(users.get((ai, si), []))
        samplers = js["animations"][ai]["samplers"]
        orig = doc.json["animations"][ai]["samplers"][si]
        old_t, _ = _read_input(ctx, ai, si, orig["input"])
        for vi, (_, group) in enumerate(variants.items()):
            r0 = group[0]
            if vi == 0 and not persist:
                target_si = si
            else:
                samplers.append(copy.deepcopy(orig))
                target_si = len(samplers) - 1
                for r in group:
                    js["animations"][ai]["channels"][r.ci]["sampler"] = target_si
            roles = []
            if not np.array_equal(r0.times, old_t.astype(np.float32)):
                roles.append(((ai, target_si, "input"), r0.times[:, None], "SCALAR", orig["input"]))
            if r0.output is not None:
                roles.append(((ai, target_si, "output"), r0.output, r0.out_type, orig["output"]))
            for role, data, atype, acc_idx in roles:
                role_data[role] = (data, atype, doc.json["accessors"][acc_idx], acc_idx)
                if target_si != si:
                    new_sampler_roles.append(role)
            if target_si != si:
                rewritten = {role[2] for role, *_ in roles}
                for part in ("input", "output"):
                    if part not in rewritten:
                        copied_refs.add(orig[part])

    # ---- accessors: in place or new
    refs = _accessor_refs(doc.json)
    new_acc: dict[tuple, int] = {}  # (bytes, type) -> new accessor index

    def home(acc: dict) -> int:
        bv = acc.get("bufferView")
        if isinstance(bv, int):
            return int(doc.json["bufferViews"][bv].get("buffer", 0))
        sp = acc.get("sparse") or {}
        bv = (sp.get("values") or {}).get("bufferView")
        return int(doc.json["bufferViews"][bv].get("buffer", 0)) if isinstance(bv, int) else 0

    if role_data and not js.get("buffers"):
        raise ctx.err("the document has no buffer to write new key data to")
    by_acc: dict[int, list[tuple]] = {}
    for role, (data, atype, acc, acc_idx) in role_data.items():
        if role not in new_sampler_roles:
            by_acc.setdefault(acc_idx, []).append(role)
    for role in new_sampler_roles:
        by_acc.setdefault(-1 - len(by_acc), []).append(role)  # never in place
    for acc_idx, roles in by_acc.items():
        datas = {role_data[r][0].tobytes() for r in roles}
        all_refs = refs.get(acc_idx, []) if acc_idx >= 0 else []
        in_place = (
            acc_idx >= 0
            and acc_idx not in copied_refs
            and len(datas) == 1
            and all(("anim",) + r in all_refs for r in roles)
            and len(all_refs) == len(roles)
            and w.writable_in_place(acc_idx)
        )
        if in_place:
            data, atype, acc, _ = role_data[roles[0]]
            w.overwrite(acc_idx, data, roles[0][2] == "input")
            continue
        for r in roles:
            data, atype, acc, orig_idx = role_data[r]
            key = (data.tobytes(), data.shape, atype)
            if key not in new_acc:
                new_acc[key] = w.append_accessor(data, atype, acc, home(acc), r[2] == "input")
            js["animations"][r[0]]["samplers"][r[1]][r[2]] = new_acc[key]

    # ---- buffers and URIs
    src_buffers, src_files = list(doc.buffers), list(doc.buffer_files)
    if out_glb:  # a .glb carries every buffer in its one BIN chunk
        src_buffers, src_files, missing = _pack_buffers(w, src_buffers, src_files, missing)
    out_dir = out.parent.resolve()
    in_dir = doc.path.parent.resolve()
    moved = out_dir != in_dir
    bin_chunk: bytes | None = None
    files_to_write: list[int] = []
    for i, jb in enumerate(js.get("buffers", [])):
        changed = i in w.bufs
        data = bytes(w.bufs[i]) if changed else src_buffers[i]
        uri = jb.get("uri")
        if i in missing:
            continue
        if out_glb and i == 0:
            bin_chunk = data[: jb["byteLength"]]
            jb.pop("uri", None)
            continue
        if uri is None:  # from a GLB's BIN chunk, going to a .gltf
            files_to_write.append(i)
        elif _is_data_uri(uri):
            if changed:
                head = uri.partition(",")[0]
                mime = head[5:].removesuffix(";base64") or "application/octet-stream"
                jb["uri"] = f"data:{mime};base64," + base64.b64encode(data[: jb["byteLength"]]).decode("ascii")
        elif changed:
            files_to_write.append(i)
        elif moved and not _has_scheme(uri) and not pathlib.Path(urllib.parse.unquote(uri)).is_absolute():
            jb["uri"] = _rel_uri(src_files[i], out_dir)
    if moved:
        for im in js.get("images", []) or []:
            uri = im.get("uri") if isinstance(im, dict) else None
            if isinstance(uri, str) and not _is_data_uri(uri) and not _has_scheme(uri) \
                    and not pathlib.Path(urllib.parse.unquote(uri)).is_absolute():
                im["uri"] = _rel_uri(in_dir / urllib.parse.unquote(uri), out_dir)

    # names for written buffers: never a file the output still refers to
    keep_files = [f for i, f in enumerate(src_files) if f is not None and i not in files_to_write]
    keep_files += _image_files(doc) + [out]
    avoid = keep_files + ([] if force else inputs)
    taken: list[pathlib.Path] = []
    written: list[tuple[pathlib.Path, bytes]] = []
    for i in files_to_write:
        stem = out.stem if len(files_to_write) == 1 else f"{out.stem}_{i}"
        cand = out.parent / f"{stem}.bin"
        k = 1
        while any(_same_file(cand, f) for f in avoid + taken):
            cand = out.parent / f"{stem}_{k}.bin"
            k += 1
        taken.append(cand)
        jb = js["buffers"][i]
        data = bytes(w.bufs[i]) if i in w.bufs else src_buffers[i]
        written.append((cand, data[: jb["byteLength"]]))
        jb["uri"] = urllib.parse.quote(cand.name)

    # ---- serialise
    if js == doc.json and doc.json_text is not None:
        jtext = doc.json_text
    else:
        pretty = (not out_glb) and doc.json_text is not None and b"\n" in doc.json_text.strip()
        jtext = _dump_json(js, pretty)
    if out_glb:
        return written + [(out, _glb_bytes(jtext, bin_chunk, doc.glb_extra_chunks))]
    return written + [(out, jtext)]
