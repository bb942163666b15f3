"""glTF 2.0 reading and writing (scenefiles.gltf).

Files are built in each test: with pygltflib (recordings/foreign/make_pendulum.py)
and from raw JSON (tests/gltf_helpers.py).  The Khronos validator test runs
the npm package ``gltf-validator`` when Node.js and npm are available.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import pathlib
import shutil
import struct
import subprocess

import numpy as np
import pygltflib
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gltf_helpers import BYTE, FLOAT, SHORT, UBYTE, USHORT, RawGltf, dequantize, hermite_output, quantize, rich_scene, unit_quats
from retime.curves import Curve, Interp
from retime.errors import SceneError
from scenefiles.gltf import GltfDocument, load_gltf, save_gltf

REPO = pathlib.Path(__file__).resolve().parents[1]
FORMS = ("external", "data", "glb")


def _make_pendulum_module():
    spec = importlib.util.spec_from_file_location("make_pendulum", REPO / "recordings/foreign/make_pendulum.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


make_pendulum = _make_pendulum_module()


def write(g: RawGltf, folder: pathlib.Path, form: str, name: str = "scene") -> pathlib.Path:
    if form == "glb":
        return g.write_glb(folder / f"{name}.glb")
    return g.write_gltf(folder / f"{name}.gltf", mode=form)


def retime_all(scene, factor: float = 1.5, shift: float = 0.25, anim: int = 0) -> list:
    chans = scene.animations[anim].channels
    for c in chans:
        c.curve = c.curve.retimed(c.curve.times * factor + shift)[0]
    return chans


def accessor_bytes(doc: GltfDocument, idx: int) -> bytes:
    """The bytes a plain (non-sparse) accessor covers, for comparing untouched data."""
    acc = doc.json["accessors"][idx]
    bv = doc.json["bufferViews"][acc["bufferView"]]
    start = bv.get("byteOffset", 0) + acc.get("byteOffset", 0)
    return doc.buffers[bv["buffer"]][start: bv.get("byteOffset", 0) + bv["byteLength"]]


def sampler_accessors(js: dict, anim: int = 0) -> set[int]:
    out = set()
    for s in js["animations"][anim]["samplers"]:
        out |= {s["input"], s["output"]}
    return out


# ======================================================================
# reading
# ======================================================================


def test_pendulum_written_by_pygltflib(tmp_path):
    path = make_pendulum.build(tmp_path)
    scene, doc = load_gltf(path)
    assert not doc.is_glb and scene.meta["source"] == str(path) and scene.meta["format"] == "gltf"
    assert [n.name for n in scene.nodes] == ["Pivot", "Bob", "Marker", "Camera"]
    assert scene.nodes[1].parent == 0 and scene.nodes[0].parent is None
    assert np.allclose(scene.nodes[1].translation, [0, -make_pendulum.ROD, 0])
    cam = scene.cameras[scene.nodes[3].camera]
    assert cam.type == "perspective" and cam.yfov == pytest.approx(0.7) and cam.aspect == pytest.approx(16 / 9)
    assert cam.znear == pytest.approx(0.05) and cam.zfar == pytest.approx(100.0)
    assert [a.name for a in scene.animations] == ["Swing", "MarkerBounce"]
    (ch,) = scene.animations[0].channels
    c = ch.curve
    assert ch.path == "rotation" and c.kind == "quaternion" and c.meta["gltf_interpolation"] == "CUBICSPLINE"
    assert ch.meta == {"gltf_animation": 0, "gltf_channel": 0, "gltf_sampler": 0}
    t, q, dq = make_pendulum._pendulum_keys()
    assert np.allclose(c.times, t) and np.allclose(c.values, q, atol=1e-7)
    assert np.allclose(c.in_slopes()[1:], dq[1:], atol=1e-6) and np.allclose(c.out_slopes()[:-1], dq[:-1], atol=1e-6)
    assert np.allclose(c.meta["gltf_first_in_tangent"], dq[0], atol=1e-7)
    assert np.allclose(c.meta["gltf_last_out_tangent"], dq[-1], atol=1e-7)
    # between keys the Hermite spline follows the swing closely
    tt = np.linspace(0, 2, 41)
    th = make_pendulum.AMPLITUDE * np.cos(np.pi * tt)
    got = c.evaluate(tt)
    assert np.allclose(got[:, 2], np.sin(th / 2), atol=2e-3)
    # the bob hangs ROD below the pivot, swinging
    from retime.scene import Target
    p = scene.world_points(Target(1), np.array([0.0, 0.5]), scene.animations[0])
    assert np.allclose(p[0], [make_pendulum.ROD * np.sin(0.6), 2 - make_pendulum.ROD * np.cos(0.6), 0], atol=1e-6)
    assert np.allclose(p[1], [0, 2 - make_pendulum.ROD, 0], atol=1e-6)
    tr, sc = scene.animations[1].channels
    assert tr.curve.meta["gltf_interpolation"] == "LINEAR" and np.all(tr.curve.interp[:-1] == Interp.LINEAR)
    assert sc.curve.meta["gltf_interpolation"] == "STEP" and np.all(sc.curve.interp[:-1] == Interp.STEP)
    assert np.allclose(sc.curve.evaluate([0.75]), [[1.5, 1.5, 1.5]])


@pytest.mark.filterwarnings("ignore:Conversion will leave")
def test_glb_written_by_pygltflib(tmp_path):
    path = make_pendulum.build(tmp_path)
    g = pygltflib.GLTF2().load(str(path))
    g.convert_buffers(pygltflib.BufferFormat.BINARYBLOB)
    glb = tmp_path / "pendulum_pyg.glb"
    g.save_binary(str(glb))
    s1, _ = load_gltf(path)
    s2, doc = load_gltf(glb)
    assert doc.is_glb and s2.meta["format"] == "glb"
    for a1, a2 in zip(s1.animations, s2.animations):
        for c1, c2 in zip(a1.channels, a2.channels):
            assert np.array_equal(c1.curve.times, c2.curve.times)
            assert np.array_equal(c1.curve.values, c2.curve.values)
            assert np.array_equal(c1.curve.out_dv, c2.curve.out_dv)


@pytest.mark.parametrize("form", FORMS)
def test_every_accessor_form(tmp_path, form):
    g, exp = rich_scene()
    scene, doc = load_gltf(write(g, tmp_path, form))
    assert doc.is_glb == (form == "glb")
    assert [n.name for n in scene.nodes] == ["Root", "node1", "Cam", "Morph", "Strided", "Sparse"]
    assert scene.meta["unnamed_nodes"] == [1]
    assert [scene.nodes[i].parent for i in range(6)] == [None, 0, 0, 0, 0, 0]
    m = scene.nodes[2].matrix
    assert m is not None and np.allclose(m[:3, 3], [1, 2, 3]) and np.allclose(m[:3, :3], np.eye(3))
    assert scene.cameras[0].type == "perspective" and scene.cameras[0].name == "persp"
    o = scene.cameras[scene.nodes[4].camera]
    assert (o.type, o.xmag, o.ymag, o.znear, o.zfar, o.name) == ("orthographic", 2.0, 1.5, 0.1, 50.0, "camera1")
    chans = {scene.nodes[c.node].name: c for c in scene.animations[0].channels}
    assert set(chans) == set(exp)
    for name, (t, v) in exp.items():
        c = chans[name].curve
        assert np.array_equal(c.times, t.astype(np.float64)), name
        if c.meta["gltf_interpolation"] == "CUBICSPLINE":
            assert np.allclose(c.values, v[1::3], rtol=0, atol=1e-12), name
            assert np.allclose(c.in_slopes()[1:], v[0::3][1:], atol=1e-12), name
            assert np.allclose(c.out_slopes()[:-1], v[2::3][:-1], atol=1e-12), name
            assert np.allclose(c.meta["gltf_first_in_tangent"], v[0], atol=1e-12)
            assert np.allclose(c.meta["gltf_last_out_tangent"], v[-1], atol=1e-12)
        else:
            assert np.allclose(c.values, v, rtol=0, atol=1e-12), name
    assert chans["node1"].curve.kind == "quaternion" and chans["Morph"].curve.dim == 2
    assert chans["Strided"].curve.meta["gltf_interpolation"] == "STEP"
    assert chans["Sparse"].curve.meta["gltf_interpolation"] == "LINEAR"
    assert chans["Root"].curve.meta["gltf_interpolation"] == "LINEAR"
    assert scene.meta["notes"] == []


@pytest.mark.parametrize("ctype", [BYTE, UBYTE, SHORT, USHORT])
@pytest.mark.parametrize("path", ["rotation", "weights"])
def test_normalized_outputs(tmp_path, ctype, path):
    g = RawGltf()
    if path == "rotation":
        q = np.abs(unit_quats(3))  # non-negative so unsigned types can hold it
        vals = q / np.linalg.norm(q, axis=1, keepdims=True)
        g.add("nodes", {"name": "N"})
    else:
        vals = np.array([[0.0, 1.0, 0.5], [1.0, 0.25, 0.0], [0.5, 0.5, 0.5]])
        pa = g.accessor(np.zeros((3, 3), np.float32), minmax=True)
        g.add("meshes", {"primitives": [{"attributes": {"POSITION": pa},
                                          "targets": [{"POSITION": pa}, {"POSITION": pa}, {"POSITION": pa}]}]})
        g.add("nodes", {"name": "N", "mesh": 0})
    raw = quantize(vals.reshape(-1) if path == "weights" else vals, ctype)
    t = np.array([0.0, 1.0, 3.0], np.float32)
    si = g.sampler(0, g.accessor(t, minmax=True), g.accessor(raw, ctype, normalized=True), "LINEAR")
    g.channel(0, si, 0, path)
    scene, _ = load_gltf(g.write_gltf(tmp_path / "n.gltf"))
    got = scene.animations[0].channels[0].curve.values
    assert np.array_equal(got.reshape(-1), dequantize(raw, ctype).reshape(-1))
    if ctype in (BYTE, SHORT):  # the spec's clamp: the most negative code decodes to -1
        g2 = RawGltf()
        g2.add("nodes", {"name": "N"})
        low = np.array([[np.iinfo(raw.dtype).min, 0, 0, np.iinfo(raw.dtype).max]] * 2, raw.dtype)
        if path == "weights":
            return
        si = g2.sampler(0, g2.accessor(t[:2], minmax=True), g2.accessor(low, ctype, normalized=True), "STEP")
        g2.channel(0, si, 0, "rotation")
        s2, _ = load_gltf(g2.write_gltf(tmp_path / "low.gltf"))
        assert s2.animations[0].channels[0].curve.values[0, 0] == -1.0


@pytest.mark.parametrize("interp", ["LINEAR", "STEP", "CUBICSPLINE"])
def test_single_key_sampler(tmp_path, interp):
    g = RawGltf()
    g.add("nodes", {"name": "N"})
    v = np.array([[1.0, 2.0, 3.0]], np.float32)
    out = hermite_output(v * 0 + 7, v, v * 0 - 7) if interp == "CUBICSPLINE" else v
    si = g.sampler(0, g.accessor(np.array([0.5], np.float32), minmax=True), g.accessor(out.astype(np.float32)), interp)
    g.channel(0, si, 0, "translation")
    path = g.write_gltf(tmp_path / "one.gltf")
    scene, doc = load_gltf(path)
    c = scene.animations[0].channels[0]
    assert c.curve.n_keys == 1 and np.allclose(c.curve.evaluate([0, 9]), [[1, 2, 3]] * 2)
    c.curve = c.curve.retimed(np.array([1.25]))[0]
    save_gltf(doc, scene, tmp_path / "one_rt.gltf", channels=[c])
    s2, d2 = load_gltf(tmp_path / "one_rt.gltf")
    c2 = s2.animations[0].channels[0].curve
    assert c2.times.tolist() == [1.25]
    if interp == "CUBICSPLINE":
        assert c2.meta["gltf_first_in_tangent"] == [7.0] * 3 and c2.meta["gltf_last_out_tangent"] == [-7.0] * 3


def test_pointer_channels_read_retimed_and_written_back(tmp_path):
    """A FLOAT KHR_animation_pointer channel is a channel of no node; others are kept untouched with a note."""
    g, _ = rich_scene()
    ptr = "/materials/0/pbrMetallicRoughness/baseColorFactor"
    acc_t = g.accessor(np.array([0.0, 1.0], np.float32), minmax=True)
    acc_v = g.accessor(np.array([[1, 0, 0, 1], [0, 1, 0, 1]], np.float32))
    si = g.sampler(0, acc_t, acc_v, "LINEAR")
    g.channel(0, si, None, "pointer", extensions={"KHR_animation_pointer": {"pointer": ptr}})
    acc_u = g.accessor(np.array([[255, 0, 0, 255], [0, 255, 0, 255]], np.uint8), UBYTE, normalized=True)
    su = g.sampler(0, acc_t, acc_u, "LINEAR")  # not FLOAT: not read
    g.channel(0, su, None, "pointer", extensions={"KHR_animation_pointer": {"pointer": "/materials/0/emissiveFactor"}})
    g.js["extensionsUsed"] = ["KHR_animation_pointer"]
    path = write(g, tmp_path, "external")
    scene, doc = load_gltf(path)
    chans = scene.animations[0].channels
    assert len(chans) == 6
    pc = chans[5]
    assert pc.node is None and pc.path == ptr and pc.label(scene) == ptr and pc.meta["gltf_pointer"] == ptr
    assert np.allclose(pc.curve.values, [[1, 0, 0, 1], [0, 1, 0, 1]])
    assert any("channel 6" in n and "KHR_animation_pointer" in n for n in scene.meta["notes"])
    # untouched when not retimed
    save_gltf(doc, scene, tmp_path / "same.gltf", channels=retime_all(scene)[:5])
    js = json.loads((tmp_path / "same.gltf").read_text())
    assert js["animations"][0]["channels"][5:] == doc.json["animations"][0]["channels"][5:]
    assert js["animations"][0]["samplers"][si] == doc.json["animations"][0]["samplers"][si]
    assert js["accessors"][acc_t] == doc.json["accessors"][acc_t]
    # retimed: the pointer target written back as it was, its keys at the new times, its values kept
    pc.curve = pc.curve.retimed(np.array([0.5, 2.0]))[0]
    save_gltf(doc, scene, tmp_path / "out.gltf", channels=[pc])
    s2, _ = load_gltf(tmp_path / "out.gltf")
    js = json.loads((tmp_path / "out.gltf").read_text())
    assert js["animations"][0]["channels"][5]["target"] == doc.json["animations"][0]["channels"][5]["target"]
    c2 = s2.animations[0].channels[5].curve
    assert c2.times.tolist() == [0.5, 2.0] and np.allclose(c2.values, [[1, 0, 0, 1], [0, 1, 0, 1]])


# ---------------------------------------------------------------- errors


def _bad(g: RawGltf, tmp_path: pathlib.Path, mutate) -> SceneError:
    mutate(g)
    path = write(g, tmp_path, "external", name="bad")
    with pytest.raises(SceneError) as ei:
        load_gltf(path)
    msg = str(ei.value)
    assert msg.startswith("bad.gltf: ") and "\n" not in msg
    return ei.value


def _acc_of(g: RawGltf, sampler: int, part: str) -> dict:
    return g.js["accessors"][g.js["animations"][0]["samplers"][sampler][part]]


@pytest.mark.parametrize("mutate, expect", [
    (lambda g: _acc_of(g, 0, "input").update(componentType=USHORT),
     "accessor 4 (animation 0 sampler 0 input) has componentType 5123; animation inputs must be FLOAT"),
    (lambda g: g.js["animations"][0]["samplers"][0].update(input=g.accessor(np.array([0, 1, 1, 2], np.float32))),
     "strictly increasing"),
    (lambda g: g.js["animations"][0]["samplers"][0].update(input=g.accessor(np.array([0, 1, 2], np.float32))),
     "needs 3 elements, but has 4"),
    (lambda g: g.js["animations"][0]["channels"][0].update(sampler=9),
     "animation 0 channel 0 uses sampler 9; animation 0 has 5 samplers"),
    (lambda g: g.js["animations"][0]["samplers"][1].update(output=99),
     "animation 0 sampler 1 output refers to accessor 99"),
    (lambda g: g.js["animations"][0]["samplers"][1].update(interpolation="BEZIER"),
     "interpolation 'BEZIER'; expected LINEAR, STEP or CUBICSPLINE"),
    (lambda g: _acc_of(g, 0, "output").update(componentType=SHORT, normalized=True),
     "translation outputs must be FLOAT"),
    (lambda g: _acc_of(g, 1, "output").pop("normalized"),
     "rotation outputs must be FLOAT or normalized"),
    (lambda g: _acc_of(g, 0, "output").update(count=40),
     "needs"),
    (lambda g: g.js["animations"][0]["channels"][0]["target"].update(node=42),
     "targets node 42"),
    (lambda g: g.js["animations"][0]["channels"][1]["target"].update(node=2),
     "which has a matrix"),
    (lambda g: g.js["nodes"][1].update(children=[0]),
     "cycle"),
    (lambda g: g.js["asset"].update(version="1.0"),
     "expected a glTF 2.x file"),
    (lambda g: g.js["cameras"][0].update(type="fisheye"),
     "camera 0 has type 'fisheye'"),
    (lambda g: _acc_of(g, 4, "input")["sparse"]["indices"].update(componentType=FLOAT),
     "sparse.indices componentType"),
])
def test_load_errors(tmp_path, mutate, expect):
    g, _ = rich_scene()
    err = _bad(g, tmp_path, mutate)
    assert expect in str(err)


def test_sparse_index_out_of_range(tmp_path):
    g, _ = rich_scene()
    acc = _acc_of(g, 4, "input")
    acc["sparse"]["indices"]["bufferView"] = g.view(np.array([1, 2, 9], np.uint16).tobytes())
    assert "sparse index 9 is out of range" in str(_bad(g, tmp_path, lambda g: None))


def test_missing_buffer_file(tmp_path):
    g, _ = rich_scene()
    path = g.write_gltf(tmp_path / "m.gltf")
    (tmp_path / "m.bin").unlink()
    with pytest.raises(SceneError, match=r"^m\.gltf: buffer 0 file 'm\.bin' cannot be read"):
        load_gltf(path)


def test_invalid_json(tmp_path):
    p = tmp_path / "j.gltf"
    p.write_text('{"asset": {"version": "2.0"}, "nodes": [}')
    with pytest.raises(SceneError, match=r"^j\.gltf: invalid JSON at line 1 column"):
        load_gltf(p)


@pytest.mark.parametrize("damage, expect", [
    (lambda b: b"glTX" + b[4:], "not a GLB file"),
    (lambda b: b[:4] + struct.pack("<I", 1) + b[8:], "GLB container version 1"),
    (lambda b: b[:-8], "GLB header says"),
    (lambda b: b[:8] + struct.pack("<I", len(b) + 4) + b[12:] + b"\0" * 4, "is cut off"),
    (lambda b: b[:12] + struct.pack("<I", 10**6) + b[16:], "past the end of the file"),
    (lambda b: b[:16] + b"BIN\0" + b[20:], "the first GLB chunk must be JSON"),
    (lambda b: b[:10], "too short"),
])
def test_bad_glb(tmp_path, damage, expect):
    g, _ = rich_scene()
    p = g.write_glb(tmp_path / "x.glb")
    p.write_bytes(damage(p.read_bytes()))
    with pytest.raises(SceneError, match=r"^x\.glb: ") as ei:
        load_gltf(p)
    assert expect in str(ei.value)


# ======================================================================
# writing
# ======================================================================


@pytest.mark.parametrize("form", FORMS)
def test_unchanged_round_trip(tmp_path, form):
    g, _ = rich_scene()
    src = write(g, tmp_path, form)
    scene, doc = load_gltf(src)
    before = copy.deepcopy(doc.json)
    out = tmp_path / ("copy" + src.suffix)
    save_gltf(doc, scene, out, channels=[c for a in scene.animations for c in a.channels])
    assert doc.json == before
    s2, d2 = load_gltf(out)
    assert d2.json == doc.json
    assert d2.buffers == doc.buffers
    if form != "external":
        assert out.read_bytes() == src.read_bytes()
    else:  # the unchanged buffer is not copied: the copy refers to the input's .bin
        assert d2.json["buffers"][0]["uri"] == "scene.bin" and not (tmp_path / "copy.bin").exists()
        assert out.read_bytes() == src.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")) == []


def _expected_slopes(c_old: Curve, new_times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r = np.diff(new_times) / np.diff(c_old.times)
    a = c_old.in_slopes().copy()
    b = c_old.out_slopes().copy()
    a[1:] /= r[:, None]
    b[:-1] /= r[:, None]
    return a, b


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("out_suffix", [".gltf", ".glb"])
def test_retime_round_trip(tmp_path, form, out_suffix):
    g, _ = rich_scene()
    src = write(g, tmp_path, form)
    scene, doc = load_gltf(src)
    old = {c.meta["gltf_sampler"]: c.curve.copy() for c in scene.animations[0].channels}
    chans = retime_all(scene, 1.5, 0.25)
    out = tmp_path / f"retimed{out_suffix}"
    save_gltf(doc, scene, out, channels=chans)
    s2, d2 = load_gltf(out)
    for c in s2.animations[0].channels:
        o = old[c.meta["gltf_sampler"]]
        nt = (o.times * 1.5 + 0.25).astype(np.float32).astype(np.float64)
        assert np.array_equal(c.curve.times, nt)
        # exact, except normalized CUBICSPLINE outputs, now FLOAT: rounded to float32 once
        assert np.allclose(c.curve.values, o.values, rtol=0, atol=1e-12 if c.path != "rotation" and
                           c.path != "weights" else 1e-7)
        assert c.curve.meta["gltf_interpolation"] == o.meta["gltf_interpolation"]
        if o.meta["gltf_interpolation"] == "CUBICSPLINE":
            a, b = _expected_slopes(o, o.times * 1.5 + 0.25)
            assert np.allclose(c.curve.in_slopes()[1:], a[1:], rtol=1e-6, atol=1e-7)
            assert np.allclose(c.curve.out_slopes()[:-1], b[:-1], rtol=1e-6, atol=1e-7)
            # unchanged (to float32 precision where a normalized output became FLOAT)
            assert np.allclose(c.curve.meta["gltf_first_in_tangent"], o.meta["gltf_first_in_tangent"], atol=1e-7)
            assert np.allclose(c.curve.meta["gltf_last_out_tangent"], o.meta["gltf_last_out_tangent"], atol=1e-7)
        # the spatial path is the same, only reparametrised in time
        tt = np.linspace(o.start, o.end, 37)
        if o.meta["gltf_interpolation"] != "STEP":
            assert np.allclose(c.curve.evaluate(tt * 1.5 + 0.25), o.evaluate(tt), atol=1e-5)
    # everything unrelated is identical, key order included
    old_js, new_js = doc.json, d2.json
    assert list(new_js) == list(old_js)
    for key in old_js:
        if key not in ("accessors", "bufferViews", "buffers", "animations"):
            assert json.dumps(new_js[key]) == json.dumps(old_js[key]), key
    touched = sampler_accessors(old_js)
    for i, acc in enumerate(old_js["accessors"]):
        if i not in touched:
            assert new_js["accessors"][i] == acc
            if "sparse" not in acc:
                assert accessor_bytes(d2, i) == accessor_bytes(doc, i)
    for i, bv in enumerate(old_js["bufferViews"]):
        assert new_js["bufferViews"][i] == bv
    assert new_js["animations"][0]["channels"] == old_js["animations"][0]["channels"]
    for s_old, s_new in zip(old_js["animations"][0]["samplers"], new_js["animations"][0]["samplers"]):
        assert {k: v for k, v in s_old.items() if k not in ("input", "output")} == \
               {k: v for k, v in s_new.items() if k not in ("input", "output")}
    # retimed input accessors carry exact min/max
    for c in s2.animations[0].channels:
        acc = new_js["accessors"][new_js["animations"][0]["samplers"][c.meta["gltf_sampler"]]["input"]]
        assert acc["min"] == [c.curve.times[0]] and acc["max"] == [c.curve.times[-1]]
    # new data is 4-byte aligned
    for bv in new_js["bufferViews"]:
        assert bv.get("byteOffset", 0) % 4 == 0
    if out_suffix == ".glb":
        data = out.read_bytes()
        assert struct.unpack_from("<I", data, 8)[0] == len(data) and len(data) % 4 == 0
        jlen = struct.unpack_from("<I", data, 12)[0]
        assert jlen % 4 == 0 and struct.unpack_from("<I", data, 20 + jlen)[0] % 4 == 0
    if form == "external":  # never written into
        assert (tmp_path / "scene.bin").read_bytes() == bytes(g.bin)


def test_in_place_versus_new_accessors(tmp_path):
    g, _ = rich_scene()
    scene, doc = load_gltf(write(g, tmp_path, "external"))
    chans = retime_all(scene)
    save_gltf(doc, scene, tmp_path / "o.gltf", channels=chans)
    js = json.loads((tmp_path / "o.gltf").read_text())
    old_s, new_s = doc.json["animations"][0]["samplers"], js["animations"][0]["samplers"]
    # Root (plain FLOAT, LINEAR): input overwritten in place, output untouched
    assert new_s[0] == old_s[0]
    # unnamed rotation: normalized SHORT output must change -> new FLOAT accessor; input in place
    assert new_s[1]["input"] == old_s[1]["input"] and new_s[1]["output"] >= len(doc.json["accessors"])
    assert js["accessors"][new_s[1]["output"]]["componentType"] == FLOAT
    assert "normalized" not in js["accessors"][new_s[1]["output"]]
    # strided interleaved STEP: input overwritten inside the strided view, output bytes untouched
    assert new_s[3] == old_s[3]
    # sparse input -> new accessor, without sparse
    assert new_s[4]["input"] >= len(doc.json["accessors"]) and "sparse" not in js["accessors"][new_s[4]["input"]]
    assert new_s[4]["output"] == old_s[4]["output"]
    # a changed buffer is written beside the output as <stem>.bin
    assert js["buffers"][0]["uri"] == "o.bin" and (tmp_path / "o.bin").exists()
    s2, d2 = load_gltf(tmp_path / "o.gltf")
    strided = d2.json["accessors"][old_s[3]["output"]]
    assert strided == doc.json["accessors"][old_s[3]["output"]]
    assert np.array_equal(s2.animations[0].channels[3].curve.values, scene.animations[0].channels[3].curve.values)


def test_shared_input_accessor(tmp_path):
    """MarkerBounce's two samplers share one input accessor."""
    path = make_pendulum.build(tmp_path)
    n_acc = len(json.loads(path.read_text())["accessors"])

    def run(new_tr, new_sc, name):
        scene, doc = load_gltf(path)
        tr, sc = scene.animations[1].channels
        chans = []
        if new_tr is not None:
            tr.curve = tr.curve.retimed(new_tr)[0]
            chans.append(tr)
        if new_sc is not None:
            sc.curve = sc.curve.retimed(new_sc)[0]
            chans.append(sc)
        save_gltf(doc, scene, tmp_path / name, channels=chans)
        s2, d2 = load_gltf(tmp_path / name)
        return s2, d2.json

    t = np.array([0.0, 0.5, 1.0, 1.5])
    # only the translation: it gets a new input accessor, the scale keeps the old times
    s2, js = run(t * 2, None, "a.gltf")
    smp = js["animations"][1]["samplers"]
    assert smp[1]["input"] == 4 and smp[0]["input"] == n_acc and len(js["accessors"]) == n_acc + 1
    assert np.allclose(s2.animations[1].channels[0].curve.times, t * 2)
    assert np.allclose(s2.animations[1].channels[1].curve.times, t)
    assert np.allclose(s2.animations[0].channels[0].curve.times, np.linspace(0, 2, 9))
    # both, same times: overwritten in place
    s2, js = run(t * 2, t * 2, "b.gltf")
    assert [s["input"] for s in js["animations"][1]["samplers"]] == [4, 4] and len(js["accessors"]) == n_acc
    assert js["accessors"][4]["min"] == [0.0] and js["accessors"][4]["max"] == [3.0]
    assert all(np.allclose(c.curve.times, t * 2) for c in s2.animations[1].channels)
    # both, different times: neither overwrites the shared accessor
    s2, js = run(t * 2, t + 1, "c.gltf")
    ins = [s["input"] for s in js["animations"][1]["samplers"]]
    assert 4 not in ins and len(set(ins)) == 2
    assert np.allclose(s2.animations[1].channels[0].curve.times, t * 2)
    assert np.allclose(s2.animations[1].channels[1].curve.times, t + 1)
    assert js["accessors"][4] == json.loads(path.read_text())["accessors"][4]


def test_shared_sampler_is_copied_when_channels_differ(tmp_path):
    g = RawGltf()
    g.add("nodes", {"name": "A"})
    g.add("nodes", {"name": "B"})
    si = g.sampler(0, g.accessor(np.array([0, 1, 2], np.float32), minmax=True),
                   g.accessor(np.arange(9, dtype=np.float32).reshape(3, 3)), "LINEAR")
    g.channel(0, si, 0, "translation")
    g.channel(0, si, 1, "translation")
    path = g.write_gltf(tmp_path / "s.gltf")
    scene, doc = load_gltf(path)
    a, b = scene.animations[0].channels
    a.curve = a.curve.retimed(np.array([0, 2.0, 3.0]))[0]
    save_gltf(doc, scene, tmp_path / "o.gltf", channels=[a])
    s2, d2 = load_gltf(tmp_path / "o.gltf")
    ch = d2.json["animations"][0]["channels"]
    assert ch[0]["sampler"] == 1 and ch[1]["sampler"] == 0 and len(d2.json["animations"][0]["samplers"]) == 2
    assert s2.animations[0].channels[0].curve.times.tolist() == [0, 2, 3]
    assert s2.animations[0].channels[1].curve.times.tolist() == [0, 1, 2]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    n=st.integers(2, 7),
    seed=st.integers(0, 2**31 - 1),
    scale=st.floats(0.2, 5.0),
    shift=st.floats(0.0, 3.0),
    kind=st.sampled_from(["translation", "rotation"]),
)
def test_cubicspline_retime_property(tmp_path, n, seed, scale, shift, kind):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 1.0, n)).astype(np.float32) - np.float32(0.05)
    d = 4 if kind == "rotation" else 3
    v = unit_quats(n, seed % 7) if kind == "rotation" else rng.normal(size=(n, d))
    a, b = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    g = RawGltf()
    g.add("nodes", {"name": "N"})
    si = g.sampler(0, g.accessor(t, minmax=True), g.accessor(hermite_output(a, v, b).astype(np.float32)), "CUBICSPLINE")
    g.channel(0, si, 0, kind)
    folder = tmp_path / f"p{seed}_{n}"
    folder.mkdir(exist_ok=True)
    src = g.write_glb(folder / "p.glb")
    scene, doc = load_gltf(src)
    ch = scene.animations[0].channels[0]
    old = ch.curve.copy()
    gaps = np.diff(old.times) * scale * rng.uniform(0.5, 1.5, n - 1)
    new_t = shift + np.concatenate([[0.0], np.cumsum(gaps)])
    ch.curve = old.retimed(new_t)[0]
    save_gltf(doc, scene, folder / "q.glb", channels=[ch])
    s2, d2 = load_gltf(folder / "q.glb")
    c2 = s2.animations[0].channels[0].curve
    assert np.array_equal(c2.times, new_t.astype(np.float32).astype(np.float64))
    ea, eb = _expected_slopes(old, new_t)
    assert np.allclose(c2.in_slopes()[1:], ea[1:], rtol=1e-5, atol=1e-6)
    assert np.allclose(c2.out_slopes()[:-1], eb[:-1], rtol=1e-5, atol=1e-6)
    raw_old = np.frombuffer(doc.buffers[0], "<f4")
    assert c2.meta["gltf_first_in_tangent"] == old.meta["gltf_first_in_tangent"]
    assert c2.meta["gltf_last_out_tangent"] == old.meta["gltf_last_out_tangent"]
    assert np.array_equal(c2.values, old.values) and raw_old.size > 0
    # FLOAT output, not shared: both accessors overwritten in place
    assert d2.json["accessors"] == [dict(x, **({"min": [float(c2.times[0])], "max": [float(c2.times[-1])]}
                                               if i == 0 else {})) for i, x in enumerate(doc.json["accessors"])]


# ---------------------------------------------------------------- paths


def test_refuses_to_overwrite_inputs(tmp_path):
    path = make_pendulum.build(tmp_path)
    scene, doc = load_gltf(path)
    chans = retime_all(scene)
    for target in (path, tmp_path / "pendulum.bin", tmp_path / "." / "pendulum.gltf"):
        with pytest.raises(SceneError, match="refusing to overwrite"):
            save_gltf(doc, scene, target, channels=chans)
    assert load_gltf(path)[0].animations[0].channels[0].curve.times[1] == 0.25
    with pytest.raises(SceneError, match=r"output must end in \.gltf or \.glb"):
        save_gltf(doc, scene, tmp_path / "x.obj", channels=chans)
    save_gltf(doc, scene, path, channels=chans, force=True)
    s2, d2 = load_gltf(path)
    assert np.allclose(s2.animations[0].channels[0].curve.times, np.linspace(0, 2, 9) * 1.5 + 0.25)
    assert d2.json["buffers"][0]["uri"] == "pendulum.bin"


def test_never_writes_the_input_bin(tmp_path):
    g, _ = rich_scene()
    src = g.write_gltf(tmp_path / "a.gltf", bin_name="b.bin")
    scene, doc = load_gltf(src)
    chans = retime_all(scene)
    save_gltf(doc, scene, tmp_path / "b.gltf", channels=chans)
    assert (tmp_path / "b.bin").read_bytes() == bytes(g.bin)
    js = json.loads((tmp_path / "b.gltf").read_text())
    assert js["buffers"][0]["uri"] == "b_1.bin"
    assert np.allclose(load_gltf(tmp_path / "b.gltf")[0].animations[0].channels[0].curve.times,
                       np.array([0, 0.5, 1.25, 2.0]) * 1.5 + 0.25)


def test_output_in_another_folder_rewrites_relative_uris(tmp_path):
    src_dir = tmp_path / "src"
    src_dir.mkdir()
    path = make_pendulum.build(src_dir)
    (src_dir / "tex").mkdir()
    (src_dir / "tex" / "brass 1.png").write_bytes(b"\x89PNG fake")
    js = json.loads(path.read_text())
    js["images"] = [{"uri": "tex/brass%201.png"}, {"uri": "data:image/png;base64,AAAA"}]
    path.write_text(json.dumps(js))
    scene, doc = load_gltf(path)
    out_dir = tmp_path / "deep" / "out"
    out_dir.mkdir(parents=True)
    # nothing retimed: the buffer stays where it is and is referred to relatively
    save_gltf(doc, scene, out_dir / "same.gltf", channels=[])
    j2 = json.loads((out_dir / "same.gltf").read_text())
    assert j2["buffers"][0]["uri"] == "../../src/pendulum.bin"
    assert j2["images"][0]["uri"] == "../../src/tex/brass%201.png" and j2["images"][1] == js["images"][1]
    s2, d2 = load_gltf(out_dir / "same.gltf")
    assert d2.buffers == doc.buffers
    # retimed, as .glb in the other folder: buffer 0 goes into the BIN chunk, images still resolve
    chans = retime_all(scene, anim=1)
    save_gltf(doc, scene, out_dir / "r.glb", channels=chans)
    s3, d3 = load_gltf(out_dir / "r.glb")
    assert d3.is_glb and "uri" not in d3.json["buffers"][0]
    assert (out_dir / urllib_unquote(d3.json["images"][0]["uri"])).resolve() == (src_dir / "tex" / "brass 1.png").resolve()
    assert np.allclose(s3.animations[1].channels[0].curve.times, np.array([0, .5, 1, 1.5]) * 1.5 + .25)
    assert np.array_equal(s3.animations[0].channels[0].curve.times, scene.animations[0].channels[0].curve.times)
    # and back to .gltf: the BIN chunk becomes <stem>.bin
    save_gltf(d3, s3, out_dir / "back.gltf", channels=[])
    j4 = json.loads((out_dir / "back.gltf").read_text())
    assert j4["buffers"][0]["uri"] == "back.bin"
    s4, d4 = load_gltf(out_dir / "back.gltf")
    assert d4.buffers[0][: j4["buffers"][0]["byteLength"]] == d3.buffers[0][: j4["buffers"][0]["byteLength"]]
    assert not any(p.name.endswith(".tmp") for p in out_dir.iterdir())


def urllib_unquote(s: str) -> str:
    import urllib.parse
    return urllib.parse.unquote(s)


@pytest.mark.parametrize("form", ["external", "data"])
def test_gltf_to_glb_and_back(tmp_path, form):
    g, _ = rich_scene()
    src = write(g, tmp_path, form)
    scene, doc = load_gltf(src)
    chans = retime_all(scene, 0.5, 0.0)
    save_gltf(doc, scene, tmp_path / "x.glb", channels=chans)
    s2, d2 = load_gltf(tmp_path / "x.glb")
    save_gltf(d2, s2, tmp_path / "y.gltf", channels=s2.animations[0].channels)
    s3, d3 = load_gltf(tmp_path / "y.gltf")
    for c2, c3 in zip(s2.animations[0].channels, s3.animations[0].channels):
        assert np.array_equal(c2.curve.times, c3.curve.times) and np.array_equal(c2.curve.values, c3.curve.values)
    assert d3.json["buffers"][0]["uri"] == "y.bin"
    if form == "data":
        # a changed data: buffer stays a data: URI when written as .gltf
        save_gltf(doc, scene, tmp_path / "z.gltf", channels=chans)
        assert json.loads((tmp_path / "z.gltf").read_text())["buffers"][0]["uri"].startswith(
            "data:application/octet-stream;base64,")
        assert not (tmp_path / "z.bin").exists()


def test_save_rejects_curves_that_do_not_fit(tmp_path):
    g, _ = rich_scene()
    scene, doc = load_gltf(write(g, tmp_path, "external"))
    root = scene.animations[0].channels[0]
    rot = scene.animations[0].channels[1]
    keep = root.curve
    root.curve = Curve.from_keys(keep.times[:3], keep.values[:3], Interp.LINEAR)
    with pytest.raises(SceneError, match="the curve has 3 keys, the sampler 4"):
        save_gltf(doc, scene, tmp_path / "o.gltf", channels=[root])
    root.curve = Curve.from_keys(keep.times, keep.values + 1, Interp.LINEAR)
    with pytest.raises(SceneError, match="key values differ"):
        save_gltf(doc, scene, tmp_path / "o.gltf", channels=[root])
    root.curve = Curve.from_keys(keep.times, keep.values, Interp.BEZIER)
    with pytest.raises(SceneError, match="not all LINEAR"):
        save_gltf(doc, scene, tmp_path / "o.gltf", channels=[root])
    root.curve = keep.retimed(keep.times - 1)[0]
    with pytest.raises(SceneError, match="negative"):
        save_gltf(doc, scene, tmp_path / "o.gltf", channels=[root])
    c = rot.curve.retimed(rot.curve.times * 2)[0]
    c.out_dt[0] *= 0.5
    rot.curve = c
    with pytest.raises(SceneError, match="not a third of their segments"):
        save_gltf(doc, scene, tmp_path / "o.gltf", channels=[rot])
    foreign = copy.copy(root)
    foreign.meta = {}
    with pytest.raises(SceneError, match="was not loaded from a glTF file"):
        save_gltf(doc, scene, tmp_path / "o.gltf", channels=[foreign])
    assert not (tmp_path / "o.gltf").exists()


# ---------------------------------------------------------------- validator


_VALIDATE_JS = r"""
const fs = require('fs');
const path = require('path');
const validator = require(process.argv[2]);
const file = process.argv[3];
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
  uri: path.basename(file),
  maxIssues: 0,
  writeTimestamp: false,
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)),
                (err, data) => err ? reject(err.toString()) : resolve(new Uint8Array(data)));
  }),
}).then((report) => { process.stdout.write(JSON.stringify(report)); },
        (err) => { process.stderr.write(String(err)); process.exit(2); });
"""


@pytest.fixture(scope="session")
def gltf_validator(tmp_path_factory):
    """A function running the Khronos glTF validator on a file, returning its report."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if not node or not npm:
        pytest.skip("Node.js and npm are needed for the Khronos gltf-validator test")
    prefix = REPO / ".cache" / "npm"
    pkg = prefix / "node_modules" / "gltf-validator"
    if not (pkg / "package.json").exists():
        try:
            r = subprocess.run([npm, "install", "--prefix", str(prefix), "--no-audit", "--no-fund", "gltf-validator"],
                               capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired) as e:
            pytest.skip(f"could not install the npm package gltf-validator: {e}")
        if r.returncode != 0 or not (pkg / "package.json").exists():
            tail = (r.stderr or r.stdout).strip().splitlines()[-1:] or ["no output"]
            pytest.skip(f"npm install gltf-validator failed: {tail[0]}")
    script = tmp_path_factory.mktemp("validator") / "validate.js"
    script.write_text(_VALIDATE_JS)

    def run(path: pathlib.Path) -> dict:
        r = subprocess.run([node, str(script), str(pkg), str(path)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, f"validator could not run on {path.name}: {r.stderr.strip()}"
        return json.loads(r.stdout)

    return run


def _errors(report: dict) -> list[str]:
    return [f"{m['code']} at {m.get('pointer')}: {m['message']}" for m in report["issues"]["messages"]
            if m["severity"] == 0]


@pytest.mark.parametrize("out_suffix", [".gltf", ".glb"])
def test_khronos_validator_accepts_written_files(tmp_path, gltf_validator, out_suffix):
    path = make_pendulum.build(tmp_path)
    rep = gltf_validator(path)
    assert rep["issues"]["numErrors"] == 0, _errors(rep)
    scene, doc = load_gltf(path)
    chans = retime_all(scene, 1.3, 0.1) + retime_all(scene, 0.7, 0.0, anim=1)[:1]
    out = tmp_path / f"pendulum_rt{out_suffix}"
    save_gltf(doc, scene, out, channels=chans)
    rep = gltf_validator(out)
    assert rep["issues"]["numErrors"] == 0, _errors(rep)
    assert rep["issues"]["numWarnings"] == 0, rep["issues"]["messages"]
    # the accessor-form scene (without byteStride on animation data, which the validator rejects)
    g, _ = rich_scene(strided=False)
    for form in FORMS:
        src = write(g, tmp_path, form, name=f"rich_{form}")
        assert gltf_validator(src)["issues"]["numErrors"] == 0
        s, d = load_gltf(src)
        out = tmp_path / f"rich_{form}_rt{out_suffix}"
        save_gltf(d, s, out, channels=retime_all(s, 2.0, 0.5))
        rep = gltf_validator(out)
        assert rep["issues"]["numErrors"] == 0, _errors(rep)
        assert rep["issues"]["numWarnings"] == 0, rep["issues"]["messages"]


def test_sparse_cubicspline_output_gets_a_new_float_accessor(tmp_path):
    g = RawGltf()
    g.add("nodes", {"name": "N"})
    t = np.array([0.0, 1.0, 2.0], np.float32)
    base = hermite_output(np.ones((3, 3)), np.zeros((3, 3)), np.ones((3, 3)) * 2).astype(np.float32)
    out = g.sparse(9, np.array([4]), np.array([[5.0, 6.0, 7.0]]), base=base, ncomp=3)
    si = g.sampler(0, g.accessor(t, minmax=True), out, "CUBICSPLINE")
    g.channel(0, si, 0, "translation")
    scene, doc = load_gltf(g.write_gltf(tmp_path / "sp.gltf"))
    ch = scene.animations[0].channels[0]
    assert np.allclose(ch.curve.values[1], [5, 6, 7])
    ch.curve = ch.curve.retimed(np.array([0.0, 2.0, 3.0]))[0]
    save_gltf(doc, scene, tmp_path / "o.gltf", channels=[ch])
    s2, d2 = load_gltf(tmp_path / "o.gltf")
    new_out = d2.json["animations"][0]["samplers"][0]["output"]
    assert new_out == len(doc.json["accessors"]) + 0 and "sparse" not in d2.json["accessors"][new_out]
    assert d2.json["accessors"][out] == doc.json["accessors"][out]
    c2 = s2.animations[0].channels[0].curve
    assert np.allclose(c2.values[1], [5, 6, 7])
    assert np.allclose(c2.out_slopes()[:-1], [[1, 1, 1], [2, 2, 2]])  # 2 / (2/1), 2 / (1/1)
    assert np.allclose(c2.in_slopes()[1:], [[0.5, 0.5, 0.5], [1, 1, 1]])


def test_unknown_properties_extensions_and_extras_survive(tmp_path):
    g, _ = rich_scene()
    g.js["extensionsUsed"] = ["EXT_perftime_test"]
    g.js["zz_unknown"] = {"nested": [1, 2.5, "x", None]}
    g.js["nodes"][0]["extensions"] = {"EXT_perftime_test": {"a": [1, 2]}}
    g.js["animations"][0]["extras"] = {"author": "me"}
    g.js["animations"][0]["samplers"][0]["extras"] = {"s": 1}
    g.js["accessors"][0]["name"] = "positions"
    src = write(g, tmp_path, "glb")
    scene, doc = load_gltf(src)
    before = copy.deepcopy(doc.json)
    save_gltf(doc, scene, tmp_path / "o.glb", channels=retime_all(scene))
    assert doc.json == before
    js = load_gltf(tmp_path / "o.glb")[1].json
    assert list(js) == list(before)
    for k in ("zz_unknown", "extensionsUsed", "nodes", "materials", "meshes", "extras", "scenes"):
        assert json.dumps(js[k]) == json.dumps(before[k])
    assert js["animations"][0]["extras"] == {"author": "me"}
    assert js["animations"][0]["samplers"][0]["extras"] == {"s": 1}


def test_channel_given_twice_with_different_curves(tmp_path):
    g, _ = rich_scene()
    scene, doc = load_gltf(write(g, tmp_path, "external"))
    c = scene.animations[0].channels[0]
    twin = copy.copy(c)
    twin.curve = c.curve.retimed(c.curve.times * 3)[0]
    with pytest.raises(SceneError, match="given twice"):
        save_gltf(doc, scene, tmp_path / "o.gltf", channels=[c, twin])
    # unnamed nodes keep no name in the written file
    save_gltf(doc, scene, tmp_path / "o.gltf", channels=[twin])
    assert "name" not in json.loads((tmp_path / "o.gltf").read_text())["nodes"][1]
