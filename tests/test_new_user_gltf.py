"""Issue 14, glTF rows: .glb buffer packing, KHR_animation_pointer, keys before 0 s -- through ``python -m perftime``.

The scenes are built here from the bundled bouncing ball (the project's own
data), so no third-party file is needed; when the Khronos glTF-Validator is
installed (``npm install gltf-validator``, found through ``GLTF_VALIDATOR_DIR``
or ``/tmp/gv``), its verdict is checked too.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

import recordings
from tests.test_new_user import one_line_error, perftime, snapshot

BOUNCE = recordings.path("bounce", "bounce.gltf")
PERF = recordings.path("bounce", "bounce-performance.csv")


def split_into_data_uri_buffers(dst: Path) -> Path:
    """The ball scene with each buffer view in its own ``data:`` buffer (as some exporters write it)."""
    doc = json.loads(BOUNCE.read_text())
    blob = recordings.path("bounce", "bounce.bin").read_bytes()
    bufs = []
    for bv in doc["bufferViews"]:
        chunk = blob[bv.get("byteOffset", 0): bv.get("byteOffset", 0) + bv["byteLength"]]
        bufs.append({"byteLength": len(chunk),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(chunk).decode()})
        bv["buffer"] = len(bufs) - 1
        bv["byteOffset"] = 0
    doc["buffers"] = bufs
    dst.write_text(json.dumps(doc, indent=1))
    return dst


def read_glb(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    assert data[:4] == b"glTF"
    (jlen,) = struct.unpack_from("<I", data, 12)
    js = json.loads(data[20: 20 + jlen])
    (blen,) = struct.unpack_from("<I", data, 20 + jlen)
    return js, data[28 + jlen: 28 + jlen + blen]


def accessor_values(path: Path) -> list[np.ndarray]:
    """Every accessor's values, through perftime's own reader (independent of how buffers are laid out)."""
    from scenefiles.gltf.document import Context, read_document

    doc, missing = read_document(path)
    ctx = Context(path.name, doc.json, doc.buffers, missing)
    return [ctx.accessor(i, f"accessor {i}")[0] for i in range(len(doc.json["accessors"]))]


def validator(path: Path) -> dict | None:
    """The Khronos validator's counts for ``path``, or None when it is not installed."""
    gv = Path(os.environ.get("GLTF_VALIDATOR_DIR", "/tmp/gv"))
    node = shutil.which("node")
    if node is None or not (gv / "node_modules" / "gltf-validator").is_dir():
        return None
    script = (
        "const v=require('gltf-validator'),fs=require('fs'),p=require('path');const f=process.argv[1];"
        "v.validateBytes(new Uint8Array(fs.readFileSync(f)),{uri:f,externalResourceFunction:u=>new Promise("
        "(ok,no)=>{try{ok(new Uint8Array(fs.readFileSync(p.join(p.dirname(f),decodeURIComponent(u)))))}"
        "catch(e){no(''+e)}})}).then(r=>{const c={};for(const m of r.issues.messages)c[m.code]=(c[m.code]||0)+1;"
        "console.log(JSON.stringify({errors:r.issues.numErrors,warnings:r.issues.numWarnings,codes:c}))})"
    )
    r = subprocess.run([node, "-e", script, str(path)], cwd=gv, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


# ---------------------------------------------------------------- .glb from several data-URI buffers
def test_glb_from_several_data_uri_buffers_packs_them_all(tmp_path: Path) -> None:
    src = split_into_data_uri_buffers(tmp_path / "split.gltf")
    shutil.copy(PERF, tmp_path / "take.csv")
    r = perftime("retime", "split.gltf", "take.csv", "-o", "out.glb", "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    js, bin_chunk = read_glb(tmp_path / "out.glb")
    assert len(js["buffers"]) == 1 and "uri" not in js["buffers"][0]
    assert "data:" not in json.dumps(js)
    assert js["buffers"][0]["byteLength"] <= len(bin_chunk)
    assert all(bv["buffer"] == 0 and bv.get("byteOffset", 0) + bv["byteLength"] <= len(bin_chunk)
               for bv in js["bufferViews"])
    # every accessor that was not retimed reads back byte for byte (the mesh, the ground, the camera's data)
    before, after = accessor_values(src), accessor_values(tmp_path / "out.glb")
    anim = {a for s in json.loads(src.read_text())["animations"][0]["samplers"] for a in (s["input"], s["output"])}
    for i, (a, b) in enumerate(zip(before, after)):
        if i not in anim:
            np.testing.assert_array_equal(a, b)
    # and the same keys as retiming the original two-file scene
    ref = perftime("retime", BOUNCE, "take.csv", "-o", "ref.glb", "-q", cwd=tmp_path)
    assert ref.returncode == 0
    from scenefiles import load_scene

    def key_times(p: Path) -> list[np.ndarray]:
        sc = load_scene(p).scene
        return [c.curve.times for c in sc.animations[0].channels]

    for a, b in zip(key_times(tmp_path / "out.glb"), key_times(tmp_path / "ref.glb")):
        np.testing.assert_allclose(a, b, atol=1e-6)
    v_in, v_out = validator(src), validator(tmp_path / "out.glb")
    if v_out is not None:
        assert v_out["errors"] == 0 and "DATA_URI_GLB" not in v_out["codes"], v_out
        assert v_out["warnings"] <= v_in["warnings"], (v_in, v_out)


def test_glb_from_a_glb_with_an_extra_data_uri_buffer(tmp_path: Path) -> None:
    """A .glb whose buffer 1 is a data URI: written back with one buffer, the BIN chunk."""
    src = split_into_data_uri_buffers(tmp_path / "split.gltf")
    shutil.copy(PERF, tmp_path / "take.csv")
    r = perftime("retime", "split.gltf", "take.csv", "-o", "a.glb", "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    js, chunk = read_glb(tmp_path / "a.glb")
    extra = b"\x01\x02\x03\x04" * 3
    js["buffers"].append({"byteLength": len(extra), "uri": "data:application/octet-stream;base64,"
                          + base64.b64encode(extra).decode()})
    js["bufferViews"].append({"buffer": 1, "byteLength": len(extra)})
    js["accessors"].append({"bufferView": len(js["bufferViews"]) - 1, "componentType": 5126, "count": 3,
                            "type": "SCALAR"})
    jb = json.dumps(js).encode()
    jb += b" " * ((-len(jb)) % 4)
    body = struct.pack("<II", len(jb), 0x4E4F534A) + jb + struct.pack("<II", len(chunk), 0x004E4942) + chunk
    (tmp_path / "two.glb").write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)
    r = perftime("retime", "two.glb", "take.csv", "-o", "b.glb", "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    js2, _ = read_glb(tmp_path / "b.glb")
    assert len(js2["buffers"]) == 1 and "data:" not in json.dumps(js2)
    np.testing.assert_array_equal(accessor_values(tmp_path / "b.glb")[-1], np.frombuffer(extra, "<f4")[:, None])
    assert src.exists()


# ---------------------------------------------------------------- KHR_animation_pointer
def with_pointers(dst: Path, pointers: list[str]) -> Path:
    """The ball scene with its channels' targets written as KHR_animation_pointer pointers."""
    doc = json.loads(BOUNCE.read_text())
    for ch, ptr in zip(doc["animations"][0]["channels"], pointers):
        ch["target"] = {"path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": ptr}}}
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {"KHR_animation_pointer"})
    dst.write_text(json.dumps(doc, indent=1))
    shutil.copy(recordings.path("bounce", "bounce.bin"), dst.parent / "bounce.bin")
    return dst


def test_node_trs_pointers_are_read_as_ordinary_channels(tmp_path: Path) -> None:
    with_pointers(tmp_path / "ptr.gltf", ["/nodes/0/translation", "/nodes/0/rotation"])
    shutil.copy(PERF, tmp_path / "take.csv")
    r = perftime("retime", "ptr.gltf", "take.csv", "-o", "out.gltf", cwd=tmp_path)
    ref = perftime("retime", BOUNCE, "take.csv", "-o", "ref.gltf", cwd=tmp_path)
    assert r.returncode == 0 and ref.returncode == 0, r.stderr
    table = [ln for ln in r.stdout.splitlines() if ln.startswith("Ball.")]
    assert len(table) == 22
    assert table == [ln for ln in ref.stdout.splitlines() if ln.startswith("Ball.")]
    out = json.loads((tmp_path / "out.gltf").read_text())
    assert [c["target"]["extensions"]["KHR_animation_pointer"]["pointer"] for c in out["animations"][0]["channels"]] \
        == ["/nodes/0/translation", "/nodes/0/rotation"]  # the targets are written back as they were


def test_an_animation_of_material_pointers_is_timed_through_its_values(tmp_path: Path) -> None:
    """Issue 17: KHR_animation_pointer channels of materials are read; the first is the default target, its values
    the path (the values view), and a retime with its own path keeps every key."""
    with_pointers(tmp_path / "mat.gltf", ["/materials/0/pbrMetallicRoughness/baseColorFactor",
                                          "/materials/0/emissiveFactor"])
    before = snapshot(tmp_path)
    r = perftime("path", "mat.gltf", "-o", "p.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "target /materials/0/pbrMetallicRoughness/baseColorFactor" in r.stdout and "view values" in r.stdout
    r = perftime("retime", "mat.gltf", "p.csv", "-o", "out.gltf", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = [ln.split() for ln in r.stdout.splitlines() if ln.startswith("/materials/0/pbrMetallicRoughness")]
    assert len(rows) == 11 and max(abs(float(row[-1])) for row in rows) <= 5e-3
    assert {k: v for k, v in snapshot(tmp_path).items() if k in before} == before  # the inputs untouched


# ---------------------------------------------------------------- keys before 0 s
def shifted_scene(src: Path, dst_dir: Path, by: float) -> Path:
    """A copy of a one-buffer .gltf scene with every animation's key times moved by ``by`` seconds."""
    doc = json.loads(src.read_text())
    if src == BOUNCE:  # a second animation, sharing the ball's key times, that turns the ground
        doc["animations"].append({"name": "Turn", "channels": [{"sampler": 0, "target": {"node": 1, "path": "rotation"}}],
                                  "samplers": [dict(doc["animations"][0]["samplers"][1])]})
    blob = bytearray((src.parent / doc["buffers"][0]["uri"]).read_bytes())
    inputs = sorted({s["input"] for a in doc["animations"] for s in a["samplers"]})
    for ai in inputs:
        acc = doc["accessors"][ai]
        bv = doc["bufferViews"][acc["bufferView"]]
        off = bv.get("byteOffset", 0) + acc.get("byteOffset", 0)
        t = np.frombuffer(bytes(blob[off: off + 4 * acc["count"]]), "<f4") + np.float32(by)
        blob[off: off + 4 * acc["count"]] = t.astype("<f4").tobytes()
        acc["min"], acc["max"] = [float(t.min())], [float(t.max())]
    doc["buffers"][0]["uri"] = f"{src.stem}-shifted.bin"
    (dst_dir / doc["buffers"][0]["uri"]).write_bytes(bytes(blob))
    dst = dst_dir / f"{src.stem}-shifted.gltf"
    dst.write_text(json.dumps(doc, indent=1))
    return dst


def test_keys_before_zero_refused_for_writing_unless_shift_to_zero(tmp_path: Path) -> None:
    from scenefiles import load_scene

    src = BOUNCE
    neg = shifted_scene(src, tmp_path, -1.25)
    shutil.copy(PERF, tmp_path / "take.csv")
    before = snapshot(tmp_path)
    r = perftime("retime", neg.name, "take.csv", "-o", "out.gltf", "-q", cwd=tmp_path)
    line = one_line_error(r, neg.name, "is negative", "--shift-to-zero")
    assert "np.float" not in line and "-1.25 s" in line
    assert snapshot(tmp_path) == before
    r = perftime("retime", neg.name, "take.csv", "-o", "out.gltf", "-q", "--shift-to-zero", cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "every animation moved by +1.25 s" in r.stderr
    orig, out = load_scene(src).scene, load_scene(tmp_path / "out.gltf").scene
    assert min(float(c.curve.times.min()) for a in out.animations for c in a.channels) == 0.0
    # the other animation ("Turn") is moved by the same offset (back to the original times), values unchanged
    assert [a.name for a in out.animations] == ["Bounce", "Turn"]
    turn = out.animations[1].channels[0]
    np.testing.assert_allclose(turn.curve.times, orig.animations[0].channels[1].curve.times, atol=1e-6)
    np.testing.assert_array_equal(turn.curve.values, orig.animations[0].channels[1].curve.values)
