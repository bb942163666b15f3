"""A glTF 2.0 file as read: the document, accessor decoding, URIs and the GLB container.

Facts of the format used here (glTF 2.0 specification):

* accessor element ``k`` starts at ``bufferView.byteOffset +
  accessor.byteOffset + k * byteStride`` (``byteStride`` defaults to the
  element size); data is little-endian;
* a sparse accessor starts from its bufferView's data (or zeros) and
  replaces the elements listed in ``sparse.indices`` by ``sparse.values``;
* normalized integers decode as ``max(c / 127, -1)`` (BYTE),
  ``c / 255`` (UNSIGNED_BYTE), ``max(c / 32767, -1)`` (SHORT) and
  ``c / 65535`` (UNSIGNED_SHORT);
* a GLB is a 12-byte header (``glTF``, version 2, total length) then a
  JSON chunk and an optional BIN chunk, each 4-byte aligned; buffer 0
  without a ``uri`` is the BIN chunk.
"""

from __future__ import annotations

import base64
import binascii
import json
import pathlib
import re
import struct
import urllib.parse
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from retime.curves import Interp
from retime.errors import SceneError

GLB_MAGIC = 0x46546C67  # b"glTF"
CHUNK_JSON = 0x4E4F534A  # b"JSON"
CHUNK_BIN = 0x004E4942  # b"BIN\0"

FLOAT = 5126
COMPONENTS: dict[int, tuple[str, int]] = {
    5120: ("<i1", 1),  # BYTE
    5121: ("<u1", 1),  # UNSIGNED_BYTE
    5122: ("<i2", 2),  # SHORT
    5123: ("<u2", 2),  # UNSIGNED_SHORT
    5125: ("<u4", 4),  # UNSIGNED_INT
    5126: ("<f4", 4),  # FLOAT
}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
#: normalized integer component types the spec allows for rotation / weights outputs
NORMALIZED_OK = (5120, 5121, 5122, 5123)
PATH_TYPE = {"translation": "VEC3", "rotation": "VEC4", "scale": "VEC3", "weights": "SCALAR"}
INTERP = {"LINEAR": Interp.LINEAR, "STEP": Interp.STEP, "CUBICSPLINE": Interp.BEZIER}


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


class Context:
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
        if ctype not in COMPONENTS:
            raise self.err(f"{aw} has componentType {ctype!r}; expected one of {sorted(COMPONENTS)}")
        atype = acc.get("type")
        if atype not in NCOMP:
            raise self.err(f"{aw} has type {atype!r}; expected one of {', '.join(NCOMP)}")
        if atype.startswith("MAT"):
            raise self.err(f"{aw} has type {atype}; animation data must be SCALAR or VEC2..VEC4")
        count = acc.get("count")
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise self.err(f"{aw} has count {count!r}; expected a positive integer")
        dt, size = COMPONENTS[ctype]
        ncomp = NCOMP[atype]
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
            idt, isize = COMPONENTS[ict]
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


def is_data_uri(uri: str) -> bool:
    return uri.startswith("data:")


def has_scheme(uri: str) -> bool:
    return re.match(r"^[A-Za-z][A-Za-z0-9+.\-]*:", uri) is not None and not re.match(r"^[A-Za-z]:[\\/]", uri)


def _decode_data_uri(uri: str) -> bytes:
    head, sep, payload = uri.partition(",")
    if not sep:
        raise ValueError("data: URI without a comma")
    if head.endswith(";base64"):
        return base64.b64decode(payload, validate=False)
    return urllib.parse.unquote_to_bytes(payload)


def uri_path(base_dir: pathlib.Path, uri: str) -> pathlib.Path:
    """The file a relative URI names, resolved against ``base_dir``."""
    p = pathlib.Path(urllib.parse.unquote(uri))
    return p if p.is_absolute() else base_dir / p


def _parse_glb(name: str, data: bytes) -> tuple[bytes, bytes | None, list[tuple[int, bytes]]]:
    """Split a GLB into (JSON bytes, BIN bytes or None, other chunks)."""
    if len(data) < 20:
        raise SceneError(f"{name}: GLB file of {len(data)} bytes is too short; expected a 12-byte header and a JSON chunk")
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != GLB_MAGIC:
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
    if not chunks or chunks[0][0] != CHUNK_JSON:
        raise SceneError(f"{name}: the first GLB chunk must be JSON (type 0x4E4F534A)")
    bin_chunk = None
    rest = chunks[1:]
    if rest and rest[0][0] == CHUNK_BIN:
        bin_chunk = rest[0][1]
        rest = rest[1:]
    for ct, _ in rest:
        if ct in (CHUNK_JSON, CHUNK_BIN):
            raise SceneError(f"{name}: GLB has a second {'JSON' if ct == CHUNK_JSON else 'BIN'} chunk")
    return chunks[0][1], bin_chunk, rest


def read_document(path: pathlib.Path) -> tuple[GltfDocument, set[int]]:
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
        elif is_data_uri(uri):
            try:
                bdata = _decode_data_uri(uri)
            except (ValueError, binascii.Error) as e:
                raise SceneError(f"{name}: buffer {i} has a bad data: URI ({e})") from None
        elif has_scheme(uri):
            raise SceneError(f"{name}: buffer {i} uri {uri!r} is not a relative file name or a data: URI; only those can be read")
        else:
            fpath = uri_path(path.parent, uri)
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

