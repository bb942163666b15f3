"""Where new key data goes in a glTF's buffers: accessor references, byte footprints and packing.

An accessor may be overwritten in place only when its bytes are shared with
nothing else; otherwise new data is appended as a tightly packed FLOAT
accessor.  A ``.glb`` carries every buffer in its one BIN chunk.
"""

from __future__ import annotations

import copy
import pathlib
from typing import Any

import numpy as np

from scenefiles.gltf.document import COMPONENTS, NCOMP, FLOAT, GltfDocument, Context

def accessor_refs(js: dict) -> dict[int, list[tuple]]:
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
    ncomp = NCOMP.get(acc.get("type"), 1)
    size = COMPONENTS.get(ctype, ("", 4))[1]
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
        for part, nbytes in (("indices", COMPONENTS.get((sp.get("indices") or {}).get("componentType"), ("", 4))[1]),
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


class DocumentWriter:
    """Accumulates changes to a deep copy of a document."""

    def __init__(self, ctx: Context, doc: GltfDocument, out_glb: bool) -> None:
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


def pack_buffers(w: DocumentWriter, buffers: list[bytes], files: list[pathlib.Path | None], missing: set[int],
                  ) -> tuple[list[bytes], list[pathlib.Path | None], set[int]]:
    """Move every buffer with data into buffer 0, the BIN chunk of a ``.glb`` being written.

    Each packed buffer starts on an 8-byte boundary after the previous one;
    its buffer views (and ``EXT_meshopt_compression`` views) are pointed at
    buffer 0 with their offsets shifted, and it is removed from the buffer
    list.  Buffers without data of their own (``missing``) stay, renumbered.

    Parameters
    ----------
    w : DocumentWriter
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
