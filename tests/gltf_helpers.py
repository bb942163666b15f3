"""Builders of small glTF files for the tests, written from raw JSON.

Nothing here uses :mod:`scenefiles.gltf`; the files are made from the glTF 2.0
specification directly, so the reader is checked against an independent
writer (besides the pygltflib-built files in the tests).
"""

from __future__ import annotations

import base64
import json
import pathlib
import struct
from typing import Any

import numpy as np

FLOAT, BYTE, UBYTE, SHORT, USHORT, UINT = 5126, 5120, 5121, 5122, 5123, 5125
_DT = {FLOAT: "<f4", BYTE: "<i1", UBYTE: "<u1", SHORT: "<i2", USHORT: "<u2", UINT: "<u4"}
_TYPE = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}


def quantize(x: np.ndarray, ctype: int) -> np.ndarray:
    """Floats to normalized integers (the inverse of the spec's decoding)."""
    scale = {BYTE: 127, UBYTE: 255, SHORT: 32767, USHORT: 65535}[ctype]
    return np.round(np.asarray(x) * scale).astype(_DT[ctype])


def dequantize(c: np.ndarray, ctype: int) -> np.ndarray:
    """The spec's decoding formulas, written independently of scenefiles.gltf."""
    c = np.asarray(c, dtype=np.float64)
    if ctype == BYTE:
        return np.maximum(c / 127.0, -1.0)
    if ctype == UBYTE:
        return c / 255.0
    if ctype == SHORT:
        return np.maximum(c / 32767.0, -1.0)
    return c / 65535.0


class RawGltf:
    """A glTF document under construction, one binary buffer."""

    def __init__(self) -> None:
        self.js: dict[str, Any] = {"asset": {"version": "2.0", "generator": "perftime tests (raw JSON)"}}
        self.bin = bytearray()

    def _list(self, key: str) -> list:
        return self.js.setdefault(key, [])

    def add(self, key: str, obj: dict) -> int:
        lst = self._list(key)
        lst.append(obj)
        return len(lst) - 1

    def view(self, data: bytes, *, stride: int | None = None, target: int | None = None) -> int:
        """Append bytes (4-aligned) as a new bufferView."""
        self.bin.extend(b"\0" * ((-len(self.bin)) % 4))
        bv: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if stride is not None:
            bv["byteStride"] = stride
        if target is not None:
            bv["target"] = target
        self.bin.extend(data)
        return self.add("bufferViews", bv)

    def accessor(self, values: np.ndarray, ctype: int = FLOAT, *, normalized: bool = False,
                 minmax: bool = False, target: int | None = None, byte_offset: int = 0) -> int:
        """A tightly packed accessor of ``values`` (shape (n,) or (n, d)), optionally after ``byte_offset`` pad bytes."""
        v = np.asarray(values)
        v2 = v.reshape(v.shape[0], -1)
        raw = v2.astype(_DT[ctype]).tobytes()
        bv = self.view(b"\xee" * byte_offset + raw, target=target)
        acc: dict[str, Any] = {"bufferView": bv, "componentType": ctype, "count": int(v2.shape[0]),
                               "type": _TYPE[v2.shape[1]]}
        if byte_offset:
            acc["byteOffset"] = byte_offset
        if normalized:
            acc["normalized"] = True
        if minmax:
            f = v2.astype(_DT[ctype]).astype(np.float64)
            acc["min"] = f.min(axis=0).tolist()
            acc["max"] = f.max(axis=0).tolist()
        return self.add("accessors", acc)

    def interleaved(self, times: np.ndarray, values: np.ndarray) -> tuple[int, int]:
        """Times and VEC3 values interleaved in one strided bufferView: (input, output)."""
        t = np.asarray(times, dtype="<f4")
        v = np.asarray(values, dtype="<f4").reshape(len(t), 3)
        rec = np.zeros((len(t), 4), dtype="<f4")
        rec[:, 0] = t
        rec[:, 1:] = v
        bv = self.view(rec.tobytes(), stride=16)
        i = self.add("accessors", {"bufferView": bv, "componentType": FLOAT, "count": len(t), "type": "SCALAR",
                                   "min": [float(t[0])], "max": [float(t[-1])]})
        o = self.add("accessors", {"bufferView": bv, "byteOffset": 4, "componentType": FLOAT,
                                   "count": len(t), "type": "VEC3"})
        return i, o

    def sparse(self, count: int, indices: np.ndarray, values: np.ndarray, *, base: np.ndarray | None = None,
               ncomp: int = 1, minmax: bool = False, index_type: int = USHORT) -> int:
        """A FLOAT sparse accessor; ``base`` None means no bufferView (zeros)."""
        vals = np.asarray(values, dtype="<f4").reshape(-1, ncomp)
        acc: dict[str, Any] = {"componentType": FLOAT, "count": count, "type": _TYPE[ncomp]}
        full = np.zeros((count, ncomp))
        if base is not None:
            b = np.asarray(base, dtype="<f4").reshape(count, ncomp)
            acc["bufferView"] = self.view(b.tobytes())
            full[:] = b
        full[np.asarray(indices)] = vals
        acc["sparse"] = {
            "count": len(indices),
            "indices": {"bufferView": self.view(np.asarray(indices, dtype=_DT[index_type]).tobytes()),
                        "componentType": index_type},
            "values": {"bufferView": self.view(vals.tobytes())},
        }
        if minmax:
            f = full.astype("<f4").astype(np.float64)
            acc["min"] = f.min(axis=0).tolist()
            acc["max"] = f.max(axis=0).tolist()
        return self.add("accessors", acc)

    def sampler(self, anim: int, inp: int, out: int, interp: str | None) -> int:
        s: dict[str, Any] = {"input": inp, "output": out}
        if interp is not None:
            s["interpolation"] = interp
        return self._anim(anim)["samplers"].append(s) or len(self._anim(anim)["samplers"]) - 1

    def channel(self, anim: int, sampler: int, node: int | None, path: str, **target_extra: Any) -> int:
        tgt: dict[str, Any] = {"path": path}
        if node is not None:
            tgt["node"] = node
        tgt.update(target_extra)
        ch = self._anim(anim)["channels"]
        ch.append({"sampler": sampler, "target": tgt})
        return len(ch) - 1

    def _anim(self, i: int) -> dict:
        anims = self._list("animations")
        while len(anims) <= i:
            anims.append({"channels": [], "samplers": []})
        return anims[i]

    # ------------------------------------------------------------- output
    def buffer_bytes(self) -> bytes:
        return bytes(self.bin) + b"\0" * ((-len(self.bin)) % 4)

    def write_gltf(self, path: pathlib.Path, *, mode: str = "external", bin_name: str | None = None) -> pathlib.Path:
        """Write ``.gltf`` with the buffer as an external file or a data: URI."""
        js = json.loads(json.dumps(self.js))
        data = bytes(self.bin)
        if mode == "external":
            name = bin_name or (path.stem + ".bin")
            (path.parent / name).write_bytes(data)
            js["buffers"] = [{"byteLength": len(data), "uri": name}]
        else:
            js["buffers"] = [{"byteLength": len(data),
                              "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}]
        path.write_text(json.dumps(js, indent=2))
        return path

    def write_glb(self, path: pathlib.Path) -> pathlib.Path:
        js = json.loads(json.dumps(self.js))
        data = self.buffer_bytes()
        js["buffers"] = [{"byteLength": len(self.bin)}]
        jb = json.dumps(js).encode()
        jb += b" " * ((-len(jb)) % 4)
        body = struct.pack("<II", len(jb), 0x4E4F534A) + jb + struct.pack("<II", len(data), 0x004E4942) + data
        path.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
        return path


def hermite_output(a: np.ndarray, v: np.ndarray, b: np.ndarray) -> np.ndarray:
    """CUBICSPLINE output rows [a_0, v_0, b_0, a_1, ...], shape (3n, d)."""
    n = v.shape[0]
    out = np.empty((3 * n,) + v.shape[1:])
    out[0::3], out[1::3], out[2::3] = a, v, b
    return out


def unit_quats(n: int, seed: int = 0) -> np.ndarray:
    """``n`` unit quaternions turning smoothly about a tilted axis, shape (n, 4)."""
    ang = np.linspace(0.0, 2.0, n) + 0.1 * seed
    axis = np.array([0.3, 0.9, 0.3])
    axis /= np.linalg.norm(axis)
    q = np.column_stack([np.outer(np.sin(ang / 2), axis), np.cos(ang / 2)])
    return q


def rich_scene(interp_rot: str = "CUBICSPLINE", *, strided: bool = True) -> tuple[RawGltf, dict[str, Any]]:
    """A scene using every accessor form scenefiles.gltf must read.

    Node 0 ``Root`` (translation LINEAR, accessors with byteOffset), node 1
    unnamed (rotation, normalized SHORT), node 2 ``Cam`` (matrix, camera 0),
    node 3 ``Morph`` (weights CUBICSPLINE, normalized UBYTE, 2 targets),
    node 4 ``Strided`` (translation STEP; times and values interleaved in one
    strided bufferView unless ``strided`` is False; orthographic camera 1),
    node 5 ``Sparse`` (scale LINEAR; sparse input without bufferView, sparse
    output over a base).  Animation 0, samplers and channels in that order.

    Returns the builder and the expected data (keys: times and values per
    node name).
    """
    g = RawGltf()
    exp: dict[str, Any] = {}
    # mesh: one triangle with two morph targets, indices, a material
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32)
    pa = g.accessor(pos, minmax=True, target=34962)
    t1 = g.accessor(np.array([[0, 0, 1], [0, 0, 0], [0, 0, 0]], np.float32), minmax=True)
    t2 = g.accessor(np.array([[0, 0, 0], [0, 0, 1], [0, 0, 0]], np.float32), minmax=True)
    ia = g.accessor(np.array([0, 1, 2], np.uint16), USHORT, target=34963)
    g.js["accessors"][ia]["componentType"] = USHORT
    g.add("materials", {"name": "Red", "pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]},
                        "extras": {"keep": [1, 2, 3]}})
    g.add("meshes", {"name": "Tri", "primitives": [{"attributes": {"POSITION": pa}, "indices": ia, "material": 0,
                                                    "targets": [{"POSITION": t1}, {"POSITION": t2}]}],
                     "weights": [0, 0]})
    g.add("cameras", {"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.05, "zfar": 100.0,
                                                              "aspectRatio": 1.5}, "name": "persp"})
    g.add("cameras", {"type": "orthographic", "orthographic": {"xmag": 2.0, "ymag": 1.5, "znear": 0.1, "zfar": 50.0}})
    # nodes
    g.add("nodes", {"name": "Root", "children": [1, 2, 3, 4, 5], "translation": [0, 1, 0], "extras": {"x": 1}})
    g.add("nodes", {"rotation": [0, 0, 0, 1]})  # unnamed, rotation anim
    mat = np.eye(4)
    mat[:3, 3] = [1, 2, 3]
    g.add("nodes", {"name": "Cam", "camera": 0, "matrix": mat.T.reshape(-1).tolist()})
    g.add("nodes", {"name": "Morph", "mesh": 0})
    g.add("nodes", {"name": "Strided", "camera": 1})
    g.add("nodes", {"name": "Sparse", "scale": [1, 1, 1]})
    g.js["scenes"] = [{"nodes": [0], "name": "main", "extras": {"k": "v"}}]
    g.js["scene"] = 0
    g.js["extras"] = {"top": True}

    # 0: Root translation LINEAR, accessor byteOffset
    t = np.array([0.0, 0.5, 1.25, 2.0], np.float32)
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1]], np.float32)
    si = g.sampler(0, g.accessor(t, minmax=True, byte_offset=8), g.accessor(v, byte_offset=4), None)
    g.channel(0, si, 0, "translation")
    exp["Root"] = (t, v)
    # 1: unnamed rotation, normalized SHORT (CUBICSPLINE by default)
    q = unit_quats(4)
    if interp_rot == "CUBICSPLINE":
        a = np.full((4, 4), 0.1)
        b = np.full((4, 4), -0.2)
        out = hermite_output(a, q, b)
    else:
        out = q
    qs = quantize(out, SHORT)
    t = np.array([0.0, 0.4, 0.9, 2.0], np.float32)
    si = g.sampler(0, g.accessor(t, minmax=True), g.accessor(qs, SHORT, normalized=True), interp_rot)
    g.channel(0, si, 1, "rotation")
    exp["node1"] = (t, dequantize(qs, SHORT))
    # 2: Morph weights CUBICSPLINE normalized UBYTE, 2 targets
    w = np.array([[0, 0], [1, 0.5], [0.2, 1.0]])
    wa = np.zeros_like(w) + 0.25
    wb = np.zeros_like(w) + 0.5
    wq = quantize(hermite_output(wa, w, wb).reshape(-1), UBYTE)
    t = np.array([0.0, 1.0, 2.0], np.float32)
    si = g.sampler(0, g.accessor(t, minmax=True), g.accessor(wq, UBYTE, normalized=True), "CUBICSPLINE")
    g.channel(0, si, 3, "weights")
    exp["Morph"] = (t, dequantize(wq, UBYTE).reshape(-1, 2))
    # 3: Strided translation STEP, interleaved times/values
    t = np.array([0.0, 0.3, 0.6, 1.0, 1.5], np.float32)
    v = np.arange(15, dtype=np.float32).reshape(5, 3)
    if strided:  # the Khronos validator rejects byteStride on animation data; readers still meet it
        i, o = g.interleaved(t, v)
    else:
        i, o = g.accessor(t, minmax=True), g.accessor(v)
    si = g.sampler(0, i, o, "STEP")
    g.channel(0, si, 4, "translation")
    exp["Strided"] = (t, v)
    # 4: Sparse scale LINEAR: input sparse without bufferView, output sparse over a base
    t = np.array([0.0, 0.5, 1.0, 1.5], np.float32)
    inp = g.sparse(4, np.array([1, 2, 3]), t[1:], minmax=True)
    base = np.ones((4, 3), np.float32)
    sv = np.array([[2, 2, 2], [3, 1, 1]], np.float32)
    outp = g.sparse(4, np.array([1, 3]), sv, base=base, ncomp=3)
    si = g.sampler(0, inp, outp, "LINEAR")
    g.channel(0, si, 5, "scale")
    full = base.copy()
    full[[1, 3]] = sv
    exp["Sparse"] = (t, full)
    return g, exp
