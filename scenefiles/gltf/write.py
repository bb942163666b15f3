"""A retimed copy of a glTF document: gather the new key data, encode it into buffers, write.

:func:`render_gltf` works in four steps, each a function below:

1. gather (:func:`_gather`, :func:`_assign_samplers`): what each retimed
   channel asks its sampler to hold -- new key times and, for
   ``CUBICSPLINE``, tangents -- copying a sampler shared by channels that
   must now differ;
2. encode (:func:`_place_accessors`): each new array overwrites its
   accessor in place when nothing else reads those bytes, else becomes a
   new FLOAT accessor (:mod:`scenefiles.gltf.buffers`);
3. lay out (:func:`_lay_out_buffers`): buffers packed into a ``.glb``'s
   BIN chunk, or written as ``.bin`` files / data URIs beside a ``.gltf``,
   relative URIs rewritten for the output's folder;
4. serialise (:func:`_serialise`): the JSON (as read, byte for byte, when
   it did not change) and the GLB container.

:func:`save_gltf` writes the files of :func:`render_gltf` atomically.
"""

from __future__ import annotations

import base64
import copy
import json
import os
import pathlib
import struct
import urllib.parse
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from atomicio import write_atomic_all
from retime.curves import Interp
from retime.errors import SceneError
from retime.scene import Channel, Scene
from retime.subdivide import INSERTED
from scenefiles.gltf.buffers import accessor_refs, pack_buffers, DocumentWriter
from scenefiles.gltf.document import (
    CHUNK_BIN,
    CHUNK_JSON,
    GLB_MAGIC,
    GltfDocument,
    Context,
    has_scheme,
    is_data_uri,
    uri_path,
)
from scenefiles.gltf.read import animation_pointer, read_input, read_output

# role of a sampler accessor: (animation, sampler, "input" | "output")
_Role = tuple[int, int, str]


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


def _request(ctx: Context, doc: GltfDocument, scene: Scene, ch: Channel) -> _Req | None:
    """The new sampler data of a channel, or None when nothing changed."""
    label = ch.label(scene) if ch.node is None or 0 <= ch.node < len(scene.nodes) else f"node {ch.node}.{ch.path}"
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
        node_path = animation_pointer(tgt) or (None, None)
    if jc.get("sampler") != si or node_path != (ch.node, ch.path):
        raise ctx.err(f"channel {label} does not match animation {ai} channel {ci} of this document (wrong document?)")
    if ch.component is not None:
        raise ctx.err(f"channel {label} is a single-component curve; glTF samplers hold whole vectors")
    sampler = anims[ai]["samplers"][si]
    interp = sampler.get("interpolation", "LINEAR")
    old_t, _ = read_input(ctx, ai, si, sampler["input"])
    old_out, oacc = read_output(ctx, ai, si, sampler["output"], ch.path)
    c = ch.curve
    n = old_t.shape[0]
    cw = f"channel {label} (animation {ai} sampler {si}, {interp})"
    # keys inserted by an exact split (retime.subdivide, --ease of CUBICSPLINE): the others are the file's keys
    inserted = sorted(int(i) for i in c.meta.get(INSERTED, []))
    if c.n_keys != n + len(inserted):
        raise ctx.err(f"{cw}: the curve has {c.n_keys} keys, the sampler {n}; retiming must keep the keys"
                      + (f" (and {len(inserted)} were inserted)" if inserted else ""))
    orig = np.setdiff1d(np.arange(c.n_keys), inserted)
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
    if not _close(c.values[orig], old_vals):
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
        m = c.n_keys  # n, or more with inserted keys
        h32 = np.diff(t32.astype(np.float64))
        a = np.zeros((m, d))
        b = np.zeros((m, d))
        a[1:] = c.in_dv[1:] / (-h32 / 3.0)[:, None]
        b[:-1] = c.out_dv[:-1] / (h32 / 3.0)[:, None]
        old = old_out.reshape(n, 3, d)
        a[0] = np.asarray(c.meta.get("gltf_first_in_tangent", old[0, 0]), dtype=np.float64).reshape(d)
        b[-1] = np.asarray(c.meta.get("gltf_last_out_tangent", old[-1, 2]), dtype=np.float64).reshape(d)
        vals = c.values.copy()
        vals[orig] = old[:, 1]  # the file's keys exactly as stored
        new = np.stack([a, vals, b], axis=1)
        if inserted or not _close(new, old):
            out = new.reshape(m * 3 * d // old_out.shape[1], old_out.shape[1]).astype(np.float32)
            if not np.all(np.isfinite(out)):
                raise ctx.err(f"{cw}: a tangent overflows a 32-bit float")
    elif inserted:  # LINEAR / STEP: every key's value, the file's as stored
        vals = c.values.copy()
        vals[orig] = old_vals
        out = vals.reshape(c.n_keys * d // old_out.shape[1], old_out.shape[1]).astype(np.float32)
    if out is None and np.array_equal(t32, old_t.astype(np.float32)):
        return None
    return _Req(ai, ci, si, interp, t32.reshape(-1), out, oacc["type"], label)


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
        if isinstance(uri, str) and not is_data_uri(uri) and not has_scheme(uri):
            out.append(uri_path(doc.path.parent, uri))
    return out


def _rel_uri(target: pathlib.Path, out_dir: pathlib.Path) -> str:
    rel = os.path.relpath(os.path.realpath(target), os.path.realpath(out_dir))
    return urllib.parse.quote(rel.replace(os.sep, "/"))


def _dump_json(js: dict, pretty: bool) -> bytes:
    if pretty:
        return json.dumps(js, indent=2, ensure_ascii=False).encode("utf-8")
    return json.dumps(js, separators=(",", ":"), ensure_ascii=False).encode("utf-8")


def _glb_bytes(json_bytes: bytes, bin_data: bytes | None, extra: Iterable[tuple[int, bytes]]) -> bytes:
    jb = json_bytes + b" " * ((-len(json_bytes)) % 4)
    parts = [struct.pack("<II", len(jb), CHUNK_JSON), jb]
    if bin_data is not None:
        bb = bytes(bin_data) + b"\0" * ((-len(bin_data)) % 4)
        parts += [struct.pack("<II", len(bb), CHUNK_BIN), bb]
    for ct, cd in extra:
        cd = bytes(cd) + b"\0" * ((-len(cd)) % 4)
        parts += [struct.pack("<II", len(cd), ct), cd]
    body = b"".join(parts)
    return struct.pack("<III", GLB_MAGIC, 2, 12 + len(body)) + body


def save_gltf(doc: GltfDocument, scene: Scene, out_path: str | os.PathLike, *,
              channels: list[Channel], force: bool = False) -> None:
    """Write a copy of ``doc`` with the given channels' timing replaced.

    The files of :func:`render_gltf`, written atomically together (the
    buffer files first, the document last); see there for what is written.
    """
    write_atomic_all(render_gltf(doc, scene, out_path, channels=channels, force=force))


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
    out_glb = _check_output(doc, out, inputs, force)
    missing = {i for i, b in enumerate(doc.json.get("buffers", [])) if "uri" not in b and not (doc.is_glb and i == 0)}
    ctx = Context(doc.path.name, doc.json, doc.buffers, missing)
    w = DocumentWriter(ctx, doc, out_glb)
    reqs = _gather(ctx, doc, scene, channels)
    role_data, new_sampler_roles, copied_refs = _assign_samplers(ctx, doc, w, reqs)
    _place_accessors(ctx, doc, w, role_data, new_sampler_roles, copied_refs)
    bin_chunk, written = _lay_out_buffers(doc, w, out, out_glb, missing, inputs, force)
    return written + [(out, _serialise(doc, w.js, out_glb, bin_chunk))]


def _check_output(doc: GltfDocument, out: pathlib.Path, inputs: list[pathlib.Path], force: bool) -> bool:
    """Refuse an output that would overwrite an input, an image or a folder; True for ``.glb`` output."""
    if not force and any(_same_file(out, f) for f in inputs):
        raise SceneError(f"{out.name}: refusing to overwrite the input file or one of its buffers; pass force=True to do so")
    out_glb = _out_format(out)
    if any(_same_file(out, f) for f in _image_files(doc)):
        raise SceneError(f"{out.name}: refusing to overwrite an image the document uses")
    if not out.parent.is_dir():
        raise SceneError(f"{out.name}: the output folder {out.parent} does not exist")
    if out.is_dir():
        raise SceneError(f"{out}: is a folder; expected a file name such as {out.stem}-retimed{out.suffix}")
    return out_glb


def _gather(ctx: Context, doc: GltfDocument, scene: Scene, channels: list[Channel]) -> dict[tuple[int, int], _Req]:
    """What each changed channel asks its sampler to hold, by (animation, channel)."""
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
    return reqs


def _assign_samplers(ctx: Context, doc: GltfDocument, w: DocumentWriter, reqs: dict[tuple[int, int], _Req],
                     ) -> tuple[dict[_Role, tuple[np.ndarray, str, dict, int]], list[_Role], set[int]]:
    """Give every distinct request a sampler of its own, copying samplers that other channels still use.

    Returns
    -------
    role_data : dict
        ``(animation, sampler, "input"|"output")`` -> (new data, accessor type, original accessor JSON, its index).
    new_sampler_roles : list
        Roles of copied samplers (their data never goes in place).
    copied_refs : set of int
        Accessors that sampler copies still read unchanged.
    """
    js = w.js
    users: dict[tuple[int, int], list[int]] = {}
    for ai, a in enumerate(doc.json.get("animations", [])):
        for ci, c in enumerate(a.get("channels", [])):
            users.setdefault((ai, c.get("sampler")), []).append(ci)
    role_data: dict[_Role, tuple[np.ndarray, str, dict, int]] = {}
    new_sampler_roles: list[_Role] = []
    copied_refs: set[int] = set()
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
        old_t, _ = read_input(ctx, ai, si, orig["input"])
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
    return role_data, new_sampler_roles, copied_refs


def _place_accessors(ctx: Context, doc: GltfDocument, w: DocumentWriter, role_data: dict, new_sampler_roles: list[_Role],
                     copied_refs: set[int]) -> None:
    """Encode the new data: overwrite an accessor in place when that is safe, else append a new one."""
    js = w.js
    refs = accessor_refs(doc.json)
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
            and all(role_data[r][0].shape[0] == int(role_data[r][2].get("count", -1)) for r in roles)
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


def _lay_out_buffers(doc: GltfDocument, w: DocumentWriter, out: pathlib.Path, out_glb: bool, missing: set[int],
                     inputs: list[pathlib.Path], force: bool) -> tuple[bytes | None, list[tuple[pathlib.Path, bytes]]]:
    """Decide where each buffer's bytes go and rewrite URIs for the output's folder.

    Returns
    -------
    bin_chunk : bytes or None
        The BIN chunk of a ``.glb`` output.
    written : list of (Path, bytes)
        The ``.bin`` files to write beside a ``.gltf`` output, named so that
        none is a file the output still refers to (nor an input, unless ``force``).
    """
    js = w.js
    src_buffers, src_files = list(doc.buffers), list(doc.buffer_files)
    if out_glb:  # a .glb carries every buffer in its one BIN chunk
        src_buffers, src_files, missing = pack_buffers(w, src_buffers, src_files, missing)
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
        elif is_data_uri(uri):
            if changed:
                head = uri.partition(",")[0]
                mime = head[5:].removesuffix(";base64") or "application/octet-stream"
                jb["uri"] = f"data:{mime};base64," + base64.b64encode(data[: jb["byteLength"]]).decode("ascii")
        elif changed:
            files_to_write.append(i)
        elif moved and not has_scheme(uri) and not pathlib.Path(urllib.parse.unquote(uri)).is_absolute():
            jb["uri"] = _rel_uri(src_files[i], out_dir)
    if moved:
        for im in js.get("images", []) or []:
            uri = im.get("uri") if isinstance(im, dict) else None
            if isinstance(uri, str) and not is_data_uri(uri) and not has_scheme(uri) \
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
    return bin_chunk, written


def _serialise(doc: GltfDocument, js: dict, out_glb: bool, bin_chunk: bytes | None) -> bytes:
    """The output file's bytes: the JSON exactly as read when unchanged, in a GLB container for ``.glb``."""
    if js == doc.json and doc.json_text is not None:
        jtext = doc.json_text
    else:
        pretty = (not out_glb) and doc.json_text is not None and b"\n" in doc.json_text.strip()
        jtext = _dump_json(js, pretty)
    if out_glb:
        return _glb_bytes(jtext, bin_chunk, doc.glb_extra_chunks)
    return jtext
