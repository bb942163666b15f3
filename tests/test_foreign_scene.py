"""A new user's flow: `perftime retime` on a glTF written by another tool (glTF-Transform) with a CSV take.

The retimed file must pass the Khronos validator and be unchanged but for its timing.
"""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

from perftime.cli import main
from retime.camera import make_view
from scenefiles import load_scene
from retime.paths import motion_path
from retime.scene import Animation, Target
from retime.warp import TimeWarp
from tests.test_gltf_io import gltf_validator  # noqa: F401  (fixture)

FIXTURE = Path(__file__).parent / "fixtures" / "foreign" / "swing.glb"


def glb_parts(path: Path) -> tuple[dict, bytes]:
    data = path.read_bytes()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2 and length == len(data)
    jlen, jtype = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20 : 20 + jlen])
    blen, btype = struct.unpack_from("<II", data, 20 + jlen)
    return doc, data[28 + jlen : 28 + jlen + blen]


def accessor_bytes(doc: dict, bin_: bytes, i: int) -> bytes:
    a = doc["accessors"][i]
    v = doc["bufferViews"][a["bufferView"]]
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    size = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]] * 4 * a["count"]
    return bin_[start : start + size]


@pytest.fixture()
def take(tmp_path):
    """The Tip's swing, performed in the front view at a new timing, written as CSV."""
    sf = load_scene(FIXTURE)
    scene = sf.scene
    anim = scene.animation("Swing")
    target = Target(scene.node_index("Tip"))
    view = motion_path(scene, anim, target, lambda w: make_view(scene, "front", w, 1280, 720)).view
    arm = [c for c in anim.channels if c.path == "rotation"][0]
    true_new = np.array([0.0, 0.6, 1.9, 2.5, 4.6])
    warp = TimeWarp(arm.curve.times, true_new)
    performed = Animation("p", [type(arm)(arm.node, arm.path, arm.curve.retimed(true_new)[0])])
    T = np.arange(0, 4.6, 1 / 200)
    xy = view.project(scene.world_points(target, T, performed))
    rng = np.random.default_rng(5)
    xy = xy + rng.normal(0, 0.3, xy.shape)
    csv = tmp_path / "take.csv"
    csv.write_text("t,x,y\n" + "".join(f"{t + 3.0:.6f},{x:.3f},{y:.3f}\n" for t, (x, y) in zip(T, xy)))
    shutil.copy(FIXTURE, tmp_path / "swing.glb")
    return tmp_path, true_new, warp


def test_retime_foreign_glb_changes_only_timing(take, capsys, gltf_validator):  # noqa: F811
    folder, true_new, _ = take
    src = folder / "swing.glb"
    out = folder / "swing-retimed.glb"
    before = src.read_bytes()
    code = main(["retime", str(src), str(folder / "take.csv"), "-o", str(out), "--target", "Tip",
                 "--animation", "Swing", "--report", str(folder / "r.json")])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert src.read_bytes() == before
    assert "Arm.rotation" in printed.out
    # the recovered timing
    rep = json.loads((folder / "r.json").read_text())
    new = np.array([k["new"] for k in rep["keys"] if k["channel"] == "Arm.rotation"])
    np.testing.assert_allclose(new, true_new, atol=0.02)
    assert rep["deviation"]["relative"] < 1e-9
    # only the Arm rotation's input times differ
    d0, b0 = glb_parts(src)
    d1, b1 = glb_parts(out)
    for key in ("nodes", "meshes", "materials", "scenes", "asset", "scene"):
        assert d1.get(key) == d0.get(key), key
    assert d1["animations"][1] == d0["animations"][1]  # "Other"
    rot_in = d0["animations"][0]["samplers"][d0["animations"][0]["channels"][0]["sampler"]]["input"]
    rot_in_new = d1["animations"][0]["samplers"][d1["animations"][0]["channels"][0]["sampler"]]["input"]
    times = np.frombuffer(accessor_bytes(d1, b1, rot_in_new), "<f4")
    np.testing.assert_allclose(times, new, atol=1e-6)
    for i, acc in enumerate(d0["accessors"]):
        if i != rot_in:
            assert d1["accessors"][i] == acc
            assert accessor_bytes(d1, b1, i) == accessor_bytes(d0, b0, i), f"accessor {i} changed"
    # the Khronos validator finds no error or warning
    report = gltf_validator(out)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, report["issues"]
    # and perftime reads its own output back with the same path
    back = load_scene(out).scene
    anim_new = back.animation("Swing")
    sf = load_scene(src)
    anim_old = sf.scene.animation("Swing")
    tgt = Target(sf.scene.node_index("Tip"))
    ts = np.linspace(0, 4, 500)
    w = TimeWarp(np.array(rep["warp"]["old"]), np.array(rep["warp"]["new"]))
    np.testing.assert_allclose(back.world_points(tgt, w(ts), anim_new), sf.scene.world_points(tgt, ts, anim_old),
                               atol=1e-5)  # float32 key times in the file
