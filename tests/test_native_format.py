"""Tests of the native perftime scene format (scenefiles.native)."""

from __future__ import annotations

import copy
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retime.curves import Curve, Interp, TangentMode
from retime.errors import SceneError
from scenefiles.native import (
    FORMAT,
    VERSION,
    dumps_native,
    load_native,
    save_native,
    scene_from_dict,
    scene_to_dict,
)
from retime.scene import Animation, Camera, Channel, Node, Scene, Target

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "recordings" / "examples" / "two-keys.perftime.json"
DOC = ROOT / "docs" / "scene-format.md"

CURVE_ARRAYS = ("times", "values", "interp", "in_dt", "in_dv", "out_dt", "out_dv", "mode", "joined")


# ------------------------------------------------------------------ helpers
def bits_equal(a: np.ndarray, b: np.ndarray) -> bool:
    a = np.asarray(a)
    b = np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def assert_scenes_equal(a: Scene, b: Scene) -> None:
    """Equal bit for bit in every field the format holds."""
    assert len(a.nodes) == len(b.nodes)
    for na, nb in zip(a.nodes, b.nodes):
        assert na.name == nb.name and na.parent == nb.parent and na.camera == nb.camera
        for f in ("translation", "rotation", "scale"):
            assert bits_equal(getattr(na, f), getattr(nb, f)), (na.name, f)
        assert (na.matrix is None) == (nb.matrix is None)
        if na.matrix is not None:
            assert bits_equal(na.matrix, nb.matrix)
    assert len(a.cameras) == len(b.cameras)
    for ca, cb in zip(a.cameras, b.cameras):
        for f in ("name", "type", "yfov", "aspect", "znear", "zfar", "xmag", "ymag"):
            va, vb = getattr(ca, f), getattr(cb, f)
            assert type(va) is type(vb) and (va == vb or bits_equal(va, vb)), f
            if isinstance(va, float):
                assert bits_equal(np.float64(va), np.float64(vb)), f
    assert [x.name for x in a.animations] == [x.name for x in b.animations]
    for aa, ab in zip(a.animations, b.animations):
        assert len(aa.channels) == len(ab.channels)
        for ca, cb in zip(aa.channels, ab.channels):
            assert (ca.node, ca.path, ca.component, ca.meta) == (cb.node, cb.path, cb.component, cb.meta)
            assert ca.curve.kind == cb.curve.kind
            assert ca.curve.meta == cb.curve.meta
            for f in CURVE_ARRAYS:
                assert bits_equal(getattr(ca.curve, f), getattr(cb.curve, f)), (ca.label(a), f)
    ta, tb = a.meta.get("targets"), b.meta.get("targets")
    assert (ta is None) == (tb is None)
    if ta is not None:
        assert list(ta) == list(tb)
        for k in ta:
            assert ta[k].node == tb[k].node and bits_equal(ta[k].offset, tb[k].offset)
    assert a.meta.get("extras") == b.meta.get("extras")


def roundtrip(scene: Scene) -> Scene:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.perftime.json"
        save_native(scene, p)
        assert sorted(os.listdir(d)) == ["s.perftime.json"]
        return load_native(p)


def minimal() -> dict:
    """A small valid scene dict that the error tests break one field at a time."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "nodes": [{"name": "Root"}, {"name": "Ball", "parent": "Root"}],
        "cameras": [{"name": "Cam"}],
        "animations": [
            {
                "name": "a",
                "channels": [
                    {
                        "node": "Ball",
                        "path": "translation",
                        "interp": "bezier",
                        "keys": [
                            {"t": 0.0, "v": [0, 0, 0]},
                            {"t": 1.0, "v": [1, 0, 0]},
                            {"t": 2.0, "v": [1, 1, 0]},
                        ],
                    },
                    {"node": "Ball", "path": "scale", "component": 1, "keys": [{"t": 0, "v": 1.0}]},
                ],
            }
        ],
        "targets": {"ball": {"node": "Ball"}},
    }


# ----------------------------------------------------------------- strategies
small = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
wide = st.one_of(small, st.floats(-1e100, 1e100, allow_nan=False, allow_infinity=False), st.sampled_from([0.0, -0.0, 5e-324, 0.1, 1 / 3]))


@st.composite
def unit_quats(draw) -> list[float]:
    q = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    nrm = np.linalg.norm(q)
    if nrm < 1e-3:
        return [0.0, 0.0, 0.0, 1.0]
    return (q / nrm).tolist()


@st.composite
def curves(draw, dim: int, kind: str) -> Curve:
    n = draw(st.integers(1, 6))
    t0 = draw(st.floats(-10, 10))
    incs = draw(st.lists(st.floats(1e-3, 5.0), min_size=n - 1, max_size=n - 1))
    times = t0 + np.cumsum([0.0] + incs)
    if kind == "quaternion" or dim == -4:  # -4: a vector-kind rotation channel, still unit quaternions
        values = np.array([draw(unit_quats()) for _ in range(n)])
        dim = 4
    else:
        values = np.array(draw(st.lists(st.lists(wide, min_size=dim, max_size=dim), min_size=n, max_size=n)))
    interp = np.array(draw(st.lists(st.sampled_from([0, 1, 2]), min_size=n, max_size=n)), dtype=np.uint8)
    mode = np.array(draw(st.lists(st.sampled_from([0, 1]), min_size=n, max_size=n)), dtype=np.uint8)
    c = Curve.from_keys(times, values, interp, kind=kind, mode=mode)
    c.joined[:] = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    h = np.diff(c.times)
    for i in range(n):
        # FIXED keys always, AUTO keys sometimes (stale handles), get arbitrary handles
        if c.mode[i] == TangentMode.FIXED or draw(st.booleans()):
            if i > 0 and draw(st.booleans()):
                c.in_dt[i] = -draw(st.floats(0, 0.5)) * h[i - 1]
                c.in_dv[i] = draw(st.lists(small, min_size=dim, max_size=dim))
            if i < n - 1 and draw(st.booleans()):
                c.out_dt[i] = draw(st.floats(0, 0.5)) * h[i]
                c.out_dv[i] = draw(st.lists(small, min_size=dim, max_size=dim))
    c.meta = draw(st.sampled_from([{}, {"hermite": True}, {"from": "blender", "ids": [1, 2]}]))
    c.validate()
    return c


@st.composite
def scenes(draw) -> Scene:
    n_nodes = draw(st.integers(1, 5))
    n_cams = draw(st.integers(0, 2))
    cameras = []
    for i in range(n_cams):
        typ = draw(st.sampled_from(["perspective", "orthographic"]))
        znear = draw(st.floats(1e-3, 10))
        cameras.append(
            Camera(
                name=draw(st.sampled_from(["Cam", "Cam", "Side", "#0"])),
                type=typ,
                yfov=draw(st.floats(0.01, 3.1)),
                aspect=draw(st.one_of(st.none(), st.floats(0.1, 10))),
                znear=znear,
                zfar=draw(st.one_of(st.none(), st.just(znear * 2 + 1))),
                xmag=draw(st.floats(0.1, 10)),
                ymag=draw(st.floats(0.1, 10)),
            )
        )
    nodes = []
    for i in range(n_nodes):
        has_matrix = draw(st.integers(0, 5)) == 0
        nodes.append(
            Node(
                name=draw(st.sampled_from(["Root", "Arm", "Ball", "Ball", "#1", "", "Ünïcode \"q\""])),
                parent=draw(st.one_of(st.none(), st.integers(0, i - 1))) if i else None,
                translation=draw(st.lists(wide, min_size=3, max_size=3)),
                rotation=draw(st.one_of(st.just([0.0, 0.0, 0.0, 1.0]), unit_quats())),
                scale=draw(st.one_of(st.just([1.0, 1.0, 1.0]), st.lists(small, min_size=3, max_size=3))),
                matrix=np.array(draw(st.lists(small, min_size=16, max_size=16))).reshape(4, 4) if has_matrix else None,
                camera=draw(st.one_of(st.none(), st.integers(0, n_cams - 1))) if n_cams else None,
            )
        )
    animations = []
    for a in range(draw(st.integers(0, 2))):
        chans = []
        for ni, nd in enumerate(nodes):
            paths = ["weights"] if nd.matrix is not None else ["translation", "rotation", "scale", "weights"]
            for path in paths:
                how = draw(st.sampled_from(["none", "none", "whole", "components"]))
                dim = {"translation": 3, "rotation": 4, "scale": 3}.get(path) or draw(st.integers(1, 3))
                if how == "whole":
                    kind = "vector"
                    if path == "rotation":
                        kind = draw(st.sampled_from(["quaternion", "quaternion", "vector"]))
                    meta = draw(st.sampled_from([{}, {"note": "x"}]))
                    cdim = -4 if path == "rotation" else dim
                    chans.append(Channel(ni, path, draw(curves(cdim, kind)), None, meta))
                elif how == "components":
                    comps = draw(st.lists(st.integers(0, dim - 1), min_size=1, max_size=dim, unique=True))
                    for comp in comps:
                        chans.append(Channel(ni, path, draw(curves(1, "vector")), comp))
        chans = draw(st.permutations(chans)) if chans else chans
        animations.append(Animation(name=draw(st.sampled_from(["walk", "run", "walk", ""])), channels=list(chans)))
    meta: dict = {}
    if draw(st.booleans()):
        meta["targets"] = {
            name: Target(draw(st.integers(0, n_nodes - 1)), draw(st.lists(small, min_size=3, max_size=3)))
            for name in draw(st.lists(st.sampled_from(["ball", "hand", "tip"]), unique=True))
        }
    if draw(st.booleans()):
        meta["extras"] = {"tool": "test", "nested": {"a": [1, 2.5, None, True, "x"]}, "f": draw(small)}
    return Scene(nodes=nodes, animations=animations, cameras=cameras, meta=meta)


# ---------------------------------------------------------------- round trip
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(scenes())
def test_random_scene_round_trip_is_exact(scene: Scene) -> None:
    back = roundtrip(scene)
    assert_scenes_equal(scene, back)
    assert back.meta["source"].endswith("s.perftime.json")
    # and a second trip writes the same text
    assert dumps_native(back) == dumps_native(scene)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(scenes())
def test_loaded_scene_evaluates_like_the_original(scene: Scene) -> None:
    back = scene_from_dict(json.loads(json.dumps(scene_to_dict(scene))), source="mem")
    with np.errstate(all="ignore"):
        for anim in scene.animations:
            if not anim.channels:
                continue
            t = np.linspace(anim.start - 0.5, anim.end + 0.5, 41)
            for i in range(len(scene.nodes)):
                np.testing.assert_array_equal(
                    scene.world_matrices(i, t, anim), back.world_matrices(i, t, back.animations[scene.animations.index(anim)])
                )
                for c0, c1 in zip(scene.channels_of([i], anim), back.channels_of([i], back.animations[scene.animations.index(anim)])):
                    assert bits_equal(c0.curve.evaluate(t), c1.curve.evaluate(t))
        for name, tg in scene.meta.get("targets", {}).items():
            for ai, anim in enumerate(scene.animations):
                np.testing.assert_array_equal(
                    scene.world_points(tg, np.array([0.0, 0.3]), anim),
                    back.world_points(back.meta["targets"][name], np.array([0.0, 0.3]), back.animations[ai]),
                )


def test_every_interpolation_mode_and_handle_state_round_trips() -> None:
    t = np.array([0.0, 0.1, 0.35, 1.0, 1.7])
    v = np.array([[0.0, 1.0], [2.0, -1.0], [0.5, 0.5], [3.0, 3.0], [-0.0, 1e-300]])
    c = Curve.from_keys(t, v, [Interp.STEP, Interp.LINEAR, Interp.BEZIER, Interp.BEZIER, Interp.STEP], mode=[0, 1, 0, 1, 0])
    c.joined[:] = [True, False, True, False, True]
    c.out_dt[3], c.out_dv[3] = 0.2, [1.0, -2.0]
    h = Curve.from_hermite(t, v, in_slopes=v * 0.5, out_slopes=-v)
    sc = Scene(
        nodes=[Node("N")],
        animations=[Animation("x", [Channel(0, "weights", c), Channel(0, "translation", Curve.from_keys(t, np.c_[v, v[:, :1]]))]),
                    Animation("h", [Channel(0, "weights", h)])],
    )
    back = roundtrip(sc)
    assert_scenes_equal(sc, back)
    assert back.animations[1].channels[0].curve.meta == {"hermite": True}
    assert back.animations[1].channels[0].curve.is_hermite()


def test_duplicate_and_hash_names_are_referenced_by_index() -> None:
    sc = Scene(
        nodes=[Node("Ball"), Node("Ball", parent=0), Node("#0", parent=1, camera=0)],
        cameras=[Camera("c"), Camera("c")],
        animations=[Animation("a", [Channel(1, "translation", Curve.from_keys([0, 1], np.eye(3)[:2]))])],
        meta={"targets": {"t": Target(2)}},
    )
    d = scene_to_dict(sc)
    assert d["nodes"][1]["parent"] == "#0" and d["nodes"][2]["parent"] == "#1"
    assert d["nodes"][2]["camera"] == "#0"
    assert d["animations"][0]["channels"][0]["node"] == "#1"
    assert d["targets"]["t"]["node"] == "#2"
    assert_scenes_equal(sc, roundtrip(sc))


def test_written_file_is_compact_and_omits_defaults() -> None:
    sc = Scene(nodes=[Node("A")], animations=[Animation("a", [Channel(0, "translation", Curve.from_keys([0, 1, 2], np.eye(3)))])])
    text = dumps_native(sc)
    d = json.loads(text)
    assert d["nodes"] == [{"name": "A"}]
    keys = d["animations"][0]["channels"][0]["keys"]
    assert keys[1] == {"t": 1.0, "v": [0.0, 1.0, 0.0]}  # auto handles and linear interp left out
    assert text.count("\n") < 25


# ------------------------------------------------------------ hand-written files
def test_example_file_loads_and_matches_the_documentation() -> None:
    sc = load_native(EXAMPLE)
    assert [n.name for n in sc.nodes] == ["Arm", "Ball", "Eye"]
    assert sc.nodes[1].parent == 0 and sc.nodes[2].camera == 0
    assert sc.cameras[0].yfov == 0.6 and sc.cameras[0].zfar == 100.0
    anim = sc.animation("swing")
    tr, rot, sy = anim.channels
    assert tr.curve.kind == "vector" and rot.curve.kind == "quaternion"
    assert list(tr.curve.interp) == [Interp.BEZIER, Interp.BEZIER]
    assert list(tr.curve.mode) == [TangentMode.FIXED] * 2  # handles given: fixed
    assert tr.curve.out_dt[0] == 0.5 and tr.curve.in_dt[1] == -0.5
    assert list(rot.curve.interp) == [Interp.LINEAR] * 2 and list(rot.curve.mode) == [TangentMode.AUTO] * 2
    assert sy.component == 1 and sy.curve.dim == 1
    assert list(sy.curve.joined) == [True, False, True]
    assert sy.curve.out_dv[1, 0] == -0.01
    # omitted handles of the auto end keys are computed: flat, a third of the segment
    assert sy.curve.out_dt[0] == 0.25 and sy.curve.out_dv[0, 0] == 0.0
    assert sc.meta["targets"]["ball"].node == 1
    assert sc.meta["extras"] == {"author": "perftime docs"}
    p = sc.world_points(sc.meta["targets"]["ball"], np.array([0.0]), anim)
    np.testing.assert_allclose(p, [[-1.0, 1.0, 0.0]])
    assert_scenes_equal(sc, roundtrip(sc))


def test_documentation_example_is_the_example_file() -> None:
    doc = DOC.read_text(encoding="utf-8")
    start = doc.index("```json\n", doc.index("<!-- example: two-keys.perftime.json -->")) + len("```json\n")
    block = doc[start : doc.index("```", start)]
    assert json.loads(block) == json.loads(EXAMPLE.read_text(encoding="utf-8"))


def test_omitted_auto_handles_are_computed_like_from_keys() -> None:
    d = {
        "format": FORMAT, "version": 1, "nodes": [{"name": "A"}],
        "animations": [{"name": "a", "channels": [{"node": "A", "path": "translation", "interp": "bezier", "keys": [
            {"t": 0, "v": [0, 0, 0]}, {"t": 0.5, "v": [1, 2, 0]}, {"t": 2, "v": [0, 1, 3]}, {"t": 3, "v": [1, 1, 1]}]}]}],
    }
    c = scene_from_dict(d, source="x").animations[0].channels[0].curve
    ref = Curve.from_keys([0, 0.5, 2, 3], [[0, 0, 0], [1, 2, 0], [0, 1, 3], [1, 1, 1]], Interp.BEZIER)
    for f in CURVE_ARRAYS:
        assert bits_equal(getattr(c, f), getattr(ref, f)), f


def test_mode_auto_with_explicit_handles_keeps_them() -> None:
    d = minimal()
    d["animations"][0]["channels"][0]["keys"][1].update({"mode": "auto", "out": [0.2, 1, 1, 1]})
    c = scene_from_dict(d, source="x").animations[0].channels[0].curve
    assert c.mode[1] == TangentMode.AUTO and c.out_dt[1] == 0.2 and list(c.out_dv[1]) == [1, 1, 1]
    assert c.in_dt[1] == -1 / 3  # the omitted side is computed


def test_comments_and_integers_are_accepted() -> None:
    d = minimal()
    d["_comment"] = "hello"
    d["nodes"][0]["_note"] = 1
    sc = scene_from_dict(d, source="x")
    assert sc.animations[0].channels[0].curve.times.dtype == np.float64
    assert "_comment" not in scene_to_dict(sc)


def test_load_accepts_a_dict() -> None:
    sc = load_native(minimal())
    assert sc.meta["source"] == "<dict>"
    with pytest.raises(SceneError, match=r"^<dict>: nodes\[1\]\.parent"):
        d = minimal()
        d["nodes"][1]["parent"] = "Nope"
        load_native(d)


# -------------------------------------------------------------------- errors
def _set(path: str, value):
    """A mutation of minimal(): set the field at a dotted path (``del`` removes it)."""

    def mutate(d: dict) -> None:
        parts = path.replace("]", "").replace("[", ".").split(".")
        obj = d
        for p in parts[:-1]:
            obj = obj[int(p)] if isinstance(obj, list) else obj[p]
        last = parts[-1]
        if isinstance(obj, list):
            last = int(last)
        if value == "del":
            del obj[last]
        else:
            obj[last] = value

    return mutate


KEYS = "animations[0].channels[0].keys"
ERRORS = [
    (lambda d: d.pop("format"), r"x\.perftime\.json: missing the field 'format'"),
    (lambda d: (d.pop("format"), d.update(asset={})), r"looks like glTF"),
    (_set("format", "gltf"), r"x\.perftime\.json: format: \"gltf\" is not 'perftime-scene'"),
    (_set("version", "del"), r"missing the field 'version'"),
    (_set("version", "1"), r"version: \"1\" is not a format version"),
    (_set("version", 0), r"version: 0 is not a format version"),
    (_set("version", True), r"version: true is not a format version"),
    (_set("nodes", "del"), r"a perftime scene is missing the required field 'nodes'"),
    (_set("nodez", []), r"x\.perftime\.json: nodez: unknown field in a perftime scene; expected one of"),
    (_set("nodes", {}), r"nodes: expected a list of nodes \(a JSON array\), got an object"),
    (_set("nodes[0]", 3), r"nodes\[0\]: expected a node \(a JSON object\), got a number 3"),
    (_set("nodes[0].name", "del"), r"nodes\[0\]: a node is missing the required field 'name'"),
    (_set("nodes[0].name", 5), r"nodes\[0\]\.name: expected a string, got a number 5"),
    (_set("nodes[0].translation", [1, 2]), r"nodes\[0\]\.translation: expected \[x, y, z\] in metres, got 2 number"),
    (_set("nodes[0].translation", [1, "2", 3]), r"nodes\[0\]\.translation\[1\]: expected a number, got a string \"2\""),
    (_set("nodes[0].translation", [1, float("nan"), 3]), r"nodes\[0\]\.translation\[1\]: nan is not a finite number"),
    (_set("nodes[0].rotation", [0, 0, 0, 2]), r"nodes\[0\]\.rotation: rotation \[0\.0, 0\.0, 0\.0, 2\.0\] has length 2; rotations are unit quaternions"),
    (_set("nodes[0].scale", [1, True, 1]), r"nodes\[0\]\.scale\[1\]: expected a number, got a boolean"),
    (_set("nodes[0].matrix", [[1, 0, 0, 0]] * 3), r"nodes\[0\]\.matrix: expected 4 rows of 4 numbers, got 3 entries"),
    (_set("nodes[0].matrix", [1.0] * 16), r"nodes\[0\]\.matrix: expected 4 rows of 4 numbers, got 16 entries .*column-major"),
    (_set("nodes[1].matrix", np.eye(4).tolist()), r"channels\[0\]\.node: node 'Ball' has a matrix, so its translation cannot be animated"),
    (_set("nodes[1].parent", "Nope"), r"nodes\[1\]\.parent: no node named 'Nope'; the nodes are 'Root', 'Ball'"),
    (_set("nodes[1].parent", "#7"), r"nodes\[1\]\.parent: '#7': there is no node #7; the file has 2"),
    (_set("nodes[1].parent", 0), r"nodes\[1\]\.parent: expected the name of a node \(a string, or '#N' for the N-th\), got 0"),
    (_set("nodes[1].parent", "Ball"), r"nodes\[1\]\.parent: node 'Ball' is its own parent"),
    (_set("nodes[0].parent", "Ball"), r"nodes\[0\]\.parent: the node hierarchy has a cycle: 'Root' -> 'Ball' -> 'Root'"),
    (lambda d: (d["nodes"][0].update(name="Ball"), d["nodes"][1].update(parent="Ball")), r"nodes\[1\]\.parent: 2 nodes are named 'Ball' \(#0 and #1\); refer to one as '#0'"),
    (_set("nodes[0].camera", "Cam2"), r"nodes\[0\]\.camera: no camera named 'Cam2'; the cameras are 'Cam'"),
    (_set("cameras[0].type", "fisheye"), r"cameras\[0\]\.type: \"fisheye\" is not allowed; expected 'perspective' or 'orthographic'"),
    (_set("cameras[0].yfov", 4.0), r"cameras\[0\]\.yfov: 4\.0 is not a vertical field of view; expected radians"),
    (_set("cameras[0].aspect", -1), r"cameras\[0\]\.aspect: -1\.0: the aspect ratio \(width / height\) must be positive"),
    (_set("cameras[0].znear", 0), r"cameras\[0\]\.znear: 0\.0: the near plane distance \(metres\) must be positive"),
    (_set("cameras[0].zfar", 0.001), r"cameras\[0\]\.zfar: 0\.001 is not beyond znear 0\.01"),
    (_set("cameras[0].xmag", 0), r"cameras\[0\]\.xmag: must not be zero"),
    (_set("cameras[0].fov", 1), r"cameras\[0\]\.fov: unknown field in a camera"),
    (_set("animations", {}), r"animations: expected a list of animations"),
    (_set("animations[0].name", "del"), r"animations\[0\]: an animation is missing the required field 'name'"),
    (_set("animations[0].channels[0].node", "Nope"), r"animations\[0\]\.channels\[0\]\.node: no node named 'Nope'"),
    (_set("animations[0].channels[0].path", "position"), r"channels\[0\]\.path: \"position\" is not allowed; expected 'translation' or 'rotation' or 'scale' or 'weights'"),
    (_set("animations[0].channels[0].keys", "del"), r"animations\[0\]\.channels\[0\]: a channel is missing the required field 'keys'"),
    (_set("animations[0].channels[0].keys", []), r"channels\[0\]\.keys: a channel needs at least one key"),
    (_set("animations[0].channels[1].component", 3), r"channels\[1\]\.component: 3 is not a component of scale; expected 0 to 2"),
    (_set("animations[0].channels[1].component", 1.5), r"channels\[1\]\.component: expected a component index"),
    (_set("animations[0].channels[1].component", "del"), r"channels\[1\]\.keys\[0\]\.v: expected \[x, y, z\] \(a JSON array\), got a number 1\.0"),
    (_set("animations[0].channels[1].keys[0].v", [1.0]), r"channels\[1\]\.keys\[0\]\.v: expected a number \(this channel animates one component\), got an array"),
    (_set("animations[0].channels[0].kind", "quaternion"), r"channels\[0\]\.kind: 'quaternion' is only for whole rotation channels, not translation"),
    (_set("animations[0].channels[0].kind", "euler"), r"channels\[0\]\.kind: \"euler\" is not allowed; expected 'vector' or 'quaternion'"),
    (_set("animations[0].channels[0].interp", "cubic"), r"channels\[0\]\.interp: \"cubic\" is not allowed; expected 'step' or 'linear' or 'bezier'"),
    (_set("animations[0].channels[0].meta", []), r"channels\[0\]\.meta: expected free-form data \(a JSON object\), got an array \[\]"),
    (_set(f"{KEYS}[1].t", -0.5), r"animations\[0\]\.channels\[0\]\.keys\[1\]\.t: -0\.5 is not after the previous key's 0\.0; key times must increase"),
    (_set(f"{KEYS}[2].t", 1.0), r"keys\[2\]\.t: 1\.0 is not after the previous key's 1\.0; key times must increase"),
    (_set(f"{KEYS}[1].t", "del"), r"keys\[1\]: a key is missing the required field 't'"),
    (_set(f"{KEYS}[1].v", "del"), r"keys\[1\]: a key is missing the required field 'v'"),
    (_set(f"{KEYS}[1].v", [1, 2]), r"keys\[1\]\.v: expected \[x, y, z\], got 2 number"),
    (_set(f"{KEYS}[1].tangent", "auto"), r"keys\[1\]\.tangent: unknown field in a key; expected one of 't', 'v'"),
    (_set(f"{KEYS}[1].interp", "smooth"), r"keys\[1\]\.interp: \"smooth\" is not allowed"),
    (_set(f"{KEYS}[1].mode", "aligned"), r"keys\[1\]\.mode: \"aligned\" is not allowed; expected 'auto' or 'fixed'"),
    (_set(f"{KEYS}[1].handles", "free"), r"keys\[1\]\.handles: \"free\" is not allowed; expected 'joined' or 'broken'"),
    (_set(f"{KEYS}[1].in", [0.1, 0, 0, 0]), r"keys\[1\]\.in\[0\]: 0\.1: an in handle points back in time; its dt must be <= 0 seconds"),
    (_set(f"{KEYS}[1].out", [-0.1, 0, 0, 0]), r"keys\[1\]\.out\[0\]: -0\.1: an out handle points forward in time; its dt must be >= 0"),
    (_set(f"{KEYS}[1].out", [0.1, 0, 0]), r"keys\[1\]\.out: expected \[dt, 3 value offsets\] \(4 numbers\), got 3"),
    (_set(f"{KEYS}[1].out", [0.8, 0, 0, 0]), r"keys\[1\]: its out handle \(0\.8 s\) and keys\[2\]'s in handle \(0\.3333333333333333 s back\) overlap in time"),
    (lambda d: d["animations"][0]["channels"].append(copy.deepcopy(d["animations"][0]["channels"][0])),
     r"channels\[2\]: Ball\.translation is already animated by channels\[0\]; merge the two"),
    (lambda d: d["animations"][0]["channels"].append({"node": "Ball", "path": "scale", "keys": [{"t": 0, "v": [1, 1, 1]}]}),
     r"channels\[2\]: Ball\.scale is animated per component by channels\[1\] and as a whole here"),
    (lambda d: d["animations"][0]["channels"].append({"node": "Ball", "path": "translation", "component": 0, "keys": [{"t": 0, "v": 1}]}),
     r"channels\[2\]: Ball\.translation is animated as a whole by channels\[0\] and per component here"),
    (lambda d: d["animations"][0]["channels"].append({"node": "Root", "path": "rotation", "keys": [{"t": 0, "v": [0, 0, 0, 0.5]}]}),
     r"channels\[2\]\.keys\[0\]\.v: rotation \[0\.0, 0\.0, 0\.0, 0\.5\] has length 0\.5"),
    (lambda d: d["animations"][0]["channels"].append({"node": "Root", "path": "weights", "keys": [{"t": 0, "v": [1, 2]}, {"t": 1, "v": [1]}]}),
     r"channels\[2\]\.keys\[1\]\.v: expected 2 weights, got 1 number"),
    (lambda d: d["animations"][0]["channels"].append({"node": "Root", "path": "weights", "keys": [{"t": 0, "v": []}]}),
     r"channels\[2\]\.keys\[0\]\.v: expected at least one weight"),
    (_set("targets.ball.node", "Nope"), r"targets\[\"ball\"\]\.node: no node named 'Nope'"),
    (_set("targets.ball.offset", [0, 0]), r"targets\[\"ball\"\]\.offset: expected \[x, y, z\] in the node's frame, metres, got 2"),
    (_set("targets", []), r"targets: expected a map of target names to targets \(a JSON object\), got an array"),
    (_set("extras", [1]), r"extras: expected free-form data \(a JSON object\), got an array"),
    (_set("targets.ball", [1]), r"targets\[\"ball\"\]: expected a target \(a JSON object\), got an array"),
    (_set("targets.ball.node", "del"), r"targets\[\"ball\"\]: a target is missing the required field 'node'"),
    (_set("nodes[0].translation", [10**400, 0, 0]), r"nodes\[0\]\.translation\[0\]: 1000.* is too large for a 64-bit float"),
    (_set("animations[0].channels[0].curve_meta", 3), r"channels\[0\]\.curve_meta: expected free-form data \(a JSON object\), got a number 3"),
    (lambda d: d["animations"][0]["channels"].append({"node": "Root", "path": "weights", "component": -1, "keys": [{"t": 0, "v": 1}]}),
     r"channels\[2\]\.component: -1 is not a component of weights; expected 0 or more"),
    (_set(f"{KEYS}[0]", {"t": 0, "v": [0, 0, 0], "t ": 1}), r"keys\[0\]\.t : unknown field in a key"),
]


@pytest.mark.parametrize("mutate,pattern", ERRORS)
def test_validation_errors_name_file_location_and_expectation(tmp_path: Path, mutate, pattern: str) -> None:
    d = minimal()
    scene_from_dict(copy.deepcopy(d), source="ok")  # the base is valid
    mutate(d)
    p = tmp_path / "x.perftime.json"
    p.write_text(json.dumps(d), encoding="utf-8")
    with pytest.raises(SceneError, match=pattern) as e:
        load_native(p)
    assert str(e.value).startswith(str(p) + ": ")


def test_message_example_from_the_brief() -> None:
    d = minimal()
    d["animations"][0]["channels"][0]["keys"][1]["t"] = 1.5
    d["animations"][0]["channels"][0]["keys"][2]["t"] = 1.2
    with pytest.raises(SceneError) as e:
        scene_from_dict(d, source="walk.perftime.json")
    assert str(e.value) == (
        "walk.perftime.json: animations[0].channels[0].keys[2].t: 1.2 is not after the previous key's 1.5; "
        "key times must increase"
    )


def test_newer_version_is_refused_clearly(tmp_path: Path) -> None:
    d = minimal()
    d["version"] = VERSION + 1
    d["a_field_from_the_future"] = {}
    p = tmp_path / "new.perftime.json"
    p.write_text(json.dumps(d))
    with pytest.raises(SceneError) as e:
        load_native(p)
    msg = str(e.value)
    assert f"version {VERSION + 1}" in msg and f"this perftime reads version {VERSION} only" in msg
    assert "newer perftime" in msg and msg.startswith(str(p))


def test_not_json_reports_line_and_column(tmp_path: Path) -> None:
    p = tmp_path / "bad.perftime.json"
    p.write_text('{\n  "format": "perftime-scene",\n  "version": 1\n  "nodes": []\n}\n')
    with pytest.raises(SceneError, match=r"bad\.perftime\.json: line 4, column 3: not valid JSON: Expecting ',' delimiter"):
        load_native(p)


def test_duplicate_json_key_is_reported(tmp_path: Path) -> None:
    p = tmp_path / "dup.perftime.json"
    p.write_text('{"format": "perftime-scene", "version": 1, "nodes": [{"name": "A", "name": "B"}]}')
    with pytest.raises(SceneError, match=r"dup\.perftime\.json: nodes\[0\]\.name: given twice"):
        load_native(p)


def test_nan_literal_in_file_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "nan.perftime.json"
    p.write_text('{"format": "perftime-scene", "version": 1, "nodes": [{"name": "A", "translation": [0, NaN, 0]}]}')
    with pytest.raises(SceneError, match=r"nodes\[0\]\.translation\[1\]: nan is not a finite number"):
        load_native(p)


def test_top_level_not_an_object_and_unreadable_files(tmp_path: Path) -> None:
    p = tmp_path / "list.perftime.json"
    p.write_text("[]")
    with pytest.raises(SceneError, match=r"list\.perftime\.json: expected a JSON object at the top level, got an array"):
        load_native(p)
    with pytest.raises(SceneError, match=r"missing\.perftime\.json: cannot read the scene file"):
        load_native(tmp_path / "missing.perftime.json")
    b = tmp_path / "latin1.perftime.json"
    b.write_bytes(b'{"format": "perftime-scene", "name": "\xe9"}')
    with pytest.raises(SceneError, match=r"not UTF-8 text"):
        load_native(b)


def test_bom_is_tolerated(tmp_path: Path) -> None:
    p = tmp_path / "bom.perftime.json"
    p.write_bytes(b"\xef\xbb\xbf" + json.dumps(minimal()).encode())
    assert load_native(p).nodes[1].name == "Ball"


# ------------------------------------------------------------------- saving
def test_save_refuses_to_overwrite_and_leaves_no_temp_files(tmp_path: Path) -> None:
    sc = load_native(EXAMPLE)
    p = tmp_path / "out.perftime.json"
    save_native(sc, p)
    first = p.read_bytes()
    with pytest.raises(SceneError, match=r"out\.perftime\.json: already exists; pass overwrite=True"):
        save_native(sc, p)
    assert p.read_bytes() == first
    sc.nodes[0].translation[0] = 9.0
    save_native(sc, p, overwrite=True)
    assert load_native(p).nodes[0].translation[0] == 9.0
    assert sorted(os.listdir(tmp_path)) == ["out.perftime.json"]


def test_failed_write_keeps_the_old_file_and_cleans_up(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sc = load_native(EXAMPLE)
    p = tmp_path / "out.perftime.json"
    p.write_text("old")

    def boom(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(SceneError, match=r"cannot write the scene file: No space left on device"):
        save_native(sc, p, overwrite=True)
    assert p.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["out.perftime.json"]


def test_save_into_missing_directory_or_onto_a_directory(tmp_path: Path) -> None:
    sc = load_native(EXAMPLE)
    with pytest.raises(SceneError, match=r"does not exist"):
        save_native(sc, tmp_path / "nope" / "x.perftime.json")
    with pytest.raises(SceneError, match=r"is a directory"):
        save_native(sc, tmp_path)


def test_save_refuses_scenes_it_could_not_read_back(tmp_path: Path) -> None:
    sc = load_native(EXAMPLE)
    sc.nodes[0].translation[1] = np.nan
    with pytest.raises(SceneError, match=r"nodes\[0\]\.translation\[1\]: nan is not a finite number"):
        save_native(sc, tmp_path / "x.perftime.json")
    sc = load_native(EXAMPLE)
    sc.meta["extras"] = {"obj": object()}
    with pytest.raises(SceneError, match=r"extras\.obj: a object cannot be written as JSON"):
        save_native(sc, tmp_path / "x.perftime.json")
    sc = load_native(EXAMPLE)
    sc.animations[0].channels[0].node = 17
    with pytest.raises(SceneError, match=r"channels\[0\]\.node: index 17 out of range"):
        save_native(sc, tmp_path / "x.perftime.json")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize(
    "breakit,pattern",
    [
        (lambda s: setattr(s.nodes[1], "parent", 9), r"^scene: nodes\[1\]\.parent: index 9 out of range \(3 nodes\)"),
        (lambda s: setattr(s.nodes[2], "camera", 4), r"^scene: nodes\[2\]\.camera: index 4 out of range \(1 cameras\)"),
        (lambda s: setattr(s.meta["targets"]["ball"], "node", 5), r"^scene: targets\[\"ball\"\]\.node: index 5 out of range"),
        (lambda s: s.meta["targets"].update({3: Target(0)}), r"^scene: targets\[\"3\"\]: target names must be strings"),
        (lambda s: s.meta.update(extras=[1, 2]), r"^scene: extras: expected a dict, got a list"),
        (lambda s: s.meta.update(extras={1: 2}), r"^scene: extras: key 1 is not a string"),
        (lambda s: s.animations[0].channels[1].curve.meta.update(x=float("inf")), r"^scene: animations\[0\]\.channels\[1\]\.curve_meta\.x: inf cannot be written"),
        (lambda s: setattr(s.animations[0].channels[2], "curve", Curve.from_keys([0, 1], np.zeros((2, 2)))),
         r"^scene: animations\[0\]\.channels\[2\]: a per-component channel \(component 1\) needs a 1-component curve, not 2"),
        (lambda s: setattr(s.cameras[0], "yfov", -1.0), r"\(scene being saved\): cameras\[0\]\.yfov: -1\.0 is not a vertical field of view"),
    ],
)
def test_save_errors_name_the_location(tmp_path: Path, breakit, pattern: str) -> None:
    sc = load_native(EXAMPLE)
    breakit(sc)
    with pytest.raises(SceneError, match=pattern):
        save_native(sc, tmp_path / "x.perftime.json")
    assert os.listdir(tmp_path) == []


def test_comment_keys_among_targets_are_ignored() -> None:
    d = minimal()
    d["targets"]["_why"] = "the ball is what the actor follows"
    assert list(scene_from_dict(d, source="x").meta["targets"]) == ["ball"]


def test_numpy_meta_is_written_as_lists() -> None:
    sc = load_native(EXAMPLE)
    sc.animations[0].channels[0].meta = {"a": np.arange(3), "b": np.float32(0.5)}
    back = roundtrip(sc)
    assert back.animations[0].channels[0].meta == {"a": [0, 1, 2], "b": 0.5}


def test_scene_file_package_stays_pure() -> None:
    files = sorted((ROOT / "scenefiles").rglob("*.py"))
    assert len(files) >= 8
    for f in files:
        src = f.read_text(encoding="utf-8")
        for mod in ("pygame", "cv2", "capture", "replay", "perftime", "pygltflib"):
            assert f"import {mod}" not in src and f"from {mod}" not in src, (f, mod)
