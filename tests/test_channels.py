"""Non-spatial targets: morph target weights and KHR_animation_pointer channels, their values as the path.

The glTF fixtures are built from raw JSON (tests/gltf_helpers.py) with the published structure of two
Khronos glTF-Sample-Assets models (CC0): AnimatedMorphCube (one node "AnimatedMorphCube", rotation
(0, 0.7071067, -0.7071068, 0), scale 100, a mesh with the morph targets "thin" and "angle", one LINEAR
weights sampler of 127 keys over 0-4.2 s in the animation "Square") and AnimatedColorsCube (a node
"TestCube" whose translation and rotation are keyed, and a LINEAR KHR_animation_pointer channel of
/materials/0/pbrMetallicRoughness/baseColorFactor, VEC4, 151 keys over 0-2.5 s, in "Cube Animation").
The key values are ours (the .bin files are not copied): weights along an arc of an ellipse, colours
around a loop.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gltf_helpers import FLOAT, RawGltf
from perftime.cli import main
from replay.load import load_performance
from retime.camera import make_view, values_view, view_spec_for
from retime.curves import Curve, Interp
from retime.errors import SceneError
from retime.scene import Animation, Channel, Node, Scene, parse_target_spec

#: "no key changes" (the issue's 5 ms), and a warped take's keys against the warp (the issue's 10 ms)
KEEP_TOL = 5e-3
WARP_TOL = 10e-3


# ----------------------------------------------------------------------------- fixtures
def morph_weights(t: np.ndarray) -> np.ndarray:
    """Our weights (thin, angle) at times t: an arc of an ellipse inside [0, 1]^2, shape (n, 2)."""
    u = 0.85 * t / 4.2
    return np.column_stack([0.5 - 0.5 * np.cos(2 * np.pi * u), 0.5 + 0.45 * np.sin(2 * np.pi * u)])


def morph_cube(path):
    """AnimatedMorphCube's structure (see the module docstring), our weights."""
    g = RawGltf()
    pos = g.accessor(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float), minmax=True)
    thin = g.accessor(np.array([[0, 0.02, 0]] * 3, dtype=float), minmax=True)
    angle = g.accessor(np.array([[0, 0, 0.02]] * 3, dtype=float), minmax=True)
    g.add("meshes", {"name": "Cube", "weights": [0.0, 0.0], "primitives": [
        {"attributes": {"POSITION": pos}, "targets": [{"POSITION": thin}, {"POSITION": angle}]}]})
    g.add("nodes", {"name": "AnimatedMorphCube", "mesh": 0, "rotation": [0.0, 0.7071067, -0.7071068, 0.0],
                    "scale": [100.0, 100.0, 100.0]})
    g.add("scenes", {"nodes": [0]})
    g.js["scene"] = 0
    t = np.arange(127) / 30.0
    inp = g.accessor(t, minmax=True)
    out = g.accessor(morph_weights(t).reshape(-1))
    s = g.sampler(0, inp, out, "LINEAR")
    g.channel(0, s, 0, "weights")
    g.js["animations"][0]["name"] = "Square"
    return g.write_gltf(path)


def weights_scene() -> Scene:
    """A node that moves and whose two weights are keyed at the same times (Bezier), in memory."""
    t = np.array([0.0, 0.6, 1.2, 2.0, 2.5])
    w = np.array([[0.0, 0.0], [1.0, 0.2], [0.6, 1.0], [0.0, 0.7], [0.3, 0.1]])
    tr = np.column_stack([t, np.sin(2 * t), 0 * t])
    ch_w = Channel(0, "weights", Curve.from_keys(t, w, Interp.BEZIER))
    ch_t = Channel(0, "translation", Curve.from_keys(t, tr, Interp.BEZIER))
    return Scene(nodes=[Node("Blob"), Node("Other")], animations=[Animation("go", [ch_t, ch_w])])


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def retimed(tmp_path, capsys, scene, take, *extra):
    out = tmp_path / f"out{scene.suffix}"
    code, o, err = run(["retime", scene, take, "-o", out, "--force", "-q", "--report", tmp_path / "rep.json",
                        *extra], capsys)
    assert code == 0, err
    return json.loads((tmp_path / "rep.json").read_text())["keys"], out


# ----------------------------------------------------------------------------- the core
def test_channel_target_parses_and_its_values_are_the_path():
    sc = weights_scene()
    an = sc.animations[0]
    tg = parse_target_spec(sc, "Blob:weights")
    assert not tg.spatial and tg.label(sc) == "Blob.weights" and tg.spec(sc) == "Blob:weights"
    t = np.linspace(0, 2.5, 50)
    p = sc.world_points(tg, t, an)
    assert p.shape == (50, 3) and np.all(p[:, 2] == 0)
    np.testing.assert_array_equal(p[:, :2], an.channels[1].curve.evaluate(t))
    assert sc.driving_channels(tg, an) == [an.channels[1]]
    assert sc.target_channels(tg, an) == [an.channels[1]]
    one = parse_target_spec(sc, "Blob:weights[1]")
    np.testing.assert_array_equal(sc.world_points(one, t, an)[:, 0], an.channels[1].curve.evaluate(t)[:, 1])
    # a point target's channels leave out the weights from what moves it, as before
    pt = parse_target_spec(sc, "Blob")
    assert sc.driving_channels(pt, an) == [an.channels[0]]
    with_w = parse_target_spec(sc, "Blob:weights", ["Blob:translation"])
    assert sc.target_channels(with_w, an) == [an.channels[1], an.channels[0]]


@pytest.mark.parametrize("spec, message", [
    ("Other:weights", "no animation of the scene animates Other.weights"),
    ("/materials/0/pbrMetallicRoughness/baseColorFactor", "no animation of the scene animates /materials/0"),
    ("Blob:weights[0,0]", "different component indices"),
    ("Blob:weights[5]", "component 5 does not exist"),
    ("Blob:translation", "give the node itself"),
    ("Blob[0]", "[components] are for"),
])
def test_bad_channel_targets_say_what_was_expected(spec, message):
    sc = weights_scene()
    with pytest.raises(SceneError, match=None) as e:
        tg = parse_target_spec(sc, spec)
        sc.world_points(tg, np.array([0.0]), sc.animations[0])
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_with_a_channel_keyed_elsewhere_is_refused():
    sc = weights_scene()
    an = sc.animations[0]
    an.channels.append(Channel(1, "translation", Curve.from_keys(np.array([0.0, 0.9]), np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]],
                                                                 Interp.LINEAR)))
    tg = parse_target_spec(sc, "Blob", ["Other:translation"])
    with pytest.raises(SceneError, match=r"--with Other.translation: its key 1 at 0.9 s is not a key time"):
        sc.target_channels(tg, an)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_values_view_fills_the_viewport(k):
    rng = np.random.default_rng(k)
    vals = np.zeros((200, 3))
    vals[:, :k] = np.cumsum(rng.normal(0, 1, (200, k)), axis=0) * [1.0, 0.01, 50.0][:k]
    v = values_view(vals, 1000, 500)
    s = v.project(vals)
    assert v.name == "values"
    lo, hi = s.min(axis=0), s.max(axis=0)
    assert lo[0] == pytest.approx(100) and hi[0] == pytest.approx(900)
    if k == 1:
        assert np.allclose(s[:, 1], 250)
    else:  # each screen axis fills the viewport inside the margin, however unlike the components' ranges
        assert lo[1] == pytest.approx(50) and hi[1] == pytest.approx(450)


def test_a_channel_target_refuses_a_scene_camera_and_defaults_to_values():
    sc = weights_scene()
    tg = parse_target_spec(sc, "Blob:weights")
    assert view_spec_for(tg, None) == "values" and view_spec_for(parse_target_spec(sc, "Blob"), None) == "front"
    assert view_spec_for(tg, "orbit:10,10") == "orbit:10,10"
    with pytest.raises(Exception, match="not a position a camera could see"):
        view_spec_for(tg, "Main", sc)
    assert make_view(sc, "values", np.eye(3), 640, 480).name == "values"


# ----------------------------------------------------------------------------- the commands
@pytest.fixture()
def cube(tmp_path):
    return morph_cube(tmp_path / "AnimatedMorphCube.gltf")


def test_path_of_a_weights_target_writes_its_values(tmp_path, capsys, cube):
    code, out, err = run(["path", cube, "--target", "AnimatedMorphCube:weights", "--rate", "100",
                          "-o", tmp_path / "w.csv"], capsys)
    assert code == 0, err
    assert "AnimatedMorphCube.weights" in out and "view values" in out
    s, meta = load_performance(tmp_path / "w.csv")
    assert meta["header"]["view"] == "values" and meta["header"]["target"] == "AnimatedMorphCube:weights"
    assert s["t"][0] == 0.0 and s["t"][-1] == pytest.approx(126 / 30, abs=1e-6)
    # the values themselves, scaled to the viewport: thin along x, angle up (y down on screen)
    tk = (np.arange(127) / 30.0).astype(np.float32).astype(float)
    wk = morph_weights(np.arange(127) / 30.0).astype(np.float32).astype(float)
    ts = np.asarray(s["t"], dtype=float)
    w = np.column_stack([np.interp(ts, tk, wk[:, 0]), np.interp(ts, tk, wk[:, 1])])  # LINEAR keys
    x, y = np.asarray(s["x"]), np.asarray(s["y"])
    kx = np.polyfit(w[:, 0], x, 1)
    ky = np.polyfit(w[:, 1], y, 1)
    assert kx[0] > 0 and ky[0] < 0
    assert np.max(np.abs(np.polyval(kx, w[:, 0]) - x)) < 1e-6  # an affine image of the weights
    assert np.max(np.abs(np.polyval(ky, w[:, 1]) - y)) < 1e-6
    assert x.min() == pytest.approx(128, abs=0.5) and x.max() == pytest.approx(1152, abs=0.5)


def test_retiming_weights_with_their_own_path_keeps_every_key(tmp_path, capsys, cube):
    code, out, err = run(["path", cube, "--target", "AnimatedMorphCube:weights", "-o", tmp_path / "w.csv"], capsys)
    assert code == 0, err
    keys, out = retimed(tmp_path, capsys, cube, tmp_path / "w.csv", "--target", "AnimatedMorphCube:weights")
    assert len(keys) == 127 and all(k["channel"] == "AnimatedMorphCube.weights" for k in keys)
    assert max(abs(k["new"] - k["old"]) for k in keys) <= KEEP_TOL


def test_morph_weights_retimed_from_a_warped_take_of_their_own_path(tmp_path, capsys, cube):
    code, out, err = run(["path", cube, "--target", "AnimatedMorphCube:weights", "-o", tmp_path / "w.csv"], capsys)
    assert code == 0, err
    s, _ = load_performance(tmp_path / "w.csv")
    warp = lambda t: t + 0.35 * math.sin(math.pi * t / 4.2) ** 2  # monotone: slope >= 1 - 0.35 pi / 4.2 > 0.7
    lines = ["t,x,y"] + [f"{warp(t)!r},{x!r},{y!r}" for t, x, y in zip(s["t"].tolist(), s["x"].tolist(),
                                                                       s["y"].tolist())]
    (tmp_path / "warped.csv").write_text("\n".join(lines) + "\n")
    keys, out = retimed(tmp_path, capsys, cube, tmp_path / "warped.csv", "--target", "AnimatedMorphCube:weights",
                        "--view", "values")
    err_ms = max(abs(k["new"] - warp(k["old"])) for k in keys)
    assert err_ms <= WARP_TOL
    # the file holds the new key times and the old values
    from scenefiles import load_scene

    new = load_scene(out).scene.animations[0].channels[0].curve
    old = load_scene(cube).scene.animations[0].channels[0].curve
    np.testing.assert_array_equal(new.values, old.values)
    np.testing.assert_allclose(new.times, [warp(t) for t in old.times], atol=WARP_TOL)


@pytest.mark.parametrize("spec, message", [
    ("AnimatedMorphCube:scale", "give the node itself"),
    ("Nope:weights", "no node named 'Nope'"),
    ("/materials/0/pbrMetallicRoughness/baseColorFactor", "no animation of the scene animates /materials/0"),
])
def test_an_unknown_channel_is_one_line_and_exit_2(tmp_path, capsys, cube, spec, message):
    (tmp_path / "t.csv").write_text("t,x,y\n0,1,1\n1,2,2\n")
    for argv in (["path", cube, "-o", tmp_path / "p.csv"], ["retime", cube, tmp_path / "t.csv", "-o", tmp_path / "o.gltf"]):
        code, out, err = run([*argv, "--target", spec], capsys)
        assert code == 2, err
        assert message in err and len(err.strip().splitlines()) == 1
        assert not (tmp_path / "p.csv").exists() and not (tmp_path / "o.gltf").exists()


def test_a_weights_only_animation_defaults_to_its_weights(tmp_path, capsys, cube):
    code, out, err = run(["path", cube, "-o", tmp_path / "w.csv"], capsys)
    assert code == 0, err
    assert "target AnimatedMorphCube.weights" in out


def test_a_camera_view_of_a_channel_is_refused(tmp_path, capsys, cube):
    code, out, err = run(["path", cube, "--target", "AnimatedMorphCube:weights", "--view", "Cam",
                          "-o", tmp_path / "w.csv"], capsys)
    assert code == 2 and "not a position a camera could see" in err and len(err.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- KHR_animation_pointer
POINTER = "/materials/0/pbrMetallicRoughness/baseColorFactor"


def colours(t: np.ndarray, span: float) -> np.ndarray:
    """Our base colours (r, g, b, 1) at times t: around a loop of hues, shape (n, 4)."""
    u = 0.8 * 2 * np.pi * t / span
    rgb = np.column_stack([0.5 + 0.4 * np.cos(u), 0.5 + 0.4 * np.cos(u - 2.1), 0.5 + 0.3 * np.cos(u + 2.1)])
    return np.column_stack([rgb, np.ones(len(t))])


def colors_cube(path, colour_keys: str = "own"):
    """AnimatedColorsCube's structure (see the module docstring): the motion keyed at 60 Hz over 3 s, the colour
    at 60 Hz over 2.5 s (``"own"``: its keys a subset of the motion's); ``"motion"``: the colour on the motion's own
    input accessor; ``"elsewhere"``: at 40 Hz, between the motion's keys (our variants)."""
    g = RawGltf()
    pos = g.accessor(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float), minmax=True)
    g.add("materials", {"name": "AnimatedColorMaterial",
                        "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.02, 0.02, 1.0]}})
    g.add("meshes", {"name": "Cube", "primitives": [{"attributes": {"POSITION": pos}, "material": 0}]})
    g.add("nodes", {"name": "TestCube", "mesh": 0, "translation": [-3.0, 3.0, 0.0]})
    g.add("scenes", {"nodes": [0]})
    g.js["scene"] = 0
    g.js["extensionsUsed"] = ["KHR_animation_pointer"]
    tm = np.linspace(0.0, 3.0, 181)
    u = 2 * np.pi * tm / 3.0 * 0.9
    tr = np.column_stack([-3 + 2.0 * np.sin(u), 3 + 1.2 * np.sin(2 * u), 0 * u])
    ang = 0.5 * u
    rot = np.column_stack([0 * ang, 0 * ang, np.sin(ang / 2), np.cos(ang / 2)])
    tin = g.accessor(tm, minmax=True)
    g.channel(0, g.sampler(0, tin, g.accessor(tr), "LINEAR"), 0, "translation")
    g.channel(0, g.sampler(0, tin, g.accessor(rot), "LINEAR"), 0, "rotation")
    if colour_keys == "motion":
        tc, cin = tm, tin
    else:
        tc = np.linspace(0.0, 2.5, 151 if colour_keys == "own" else 101)
        cin = g.accessor(tc, minmax=True)
    g.channel(0, g.sampler(0, cin, g.accessor(colours(tc, tc[-1])), "LINEAR"), None, "pointer",
              extensions={"KHR_animation_pointer": {"pointer": POINTER}})
    g.js["animations"][0]["name"] = "Cube Animation"
    return g.write_gltf(path)


def test_a_material_colour_is_a_target_of_its_own(tmp_path, capsys):
    cube = colors_cube(tmp_path / "AnimatedColorsCube.gltf")
    code, out, err = run(["path", cube, "--target", POINTER, "-o", tmp_path / "c.csv"], capsys)
    assert code == 0, err
    assert f"target {POINTER}" in out and "view values" in out
    s, meta = load_performance(tmp_path / "c.csv")
    assert meta["header"]["target"] == POINTER and s["t"][-1] == pytest.approx(2.5)
    keys, out = retimed(tmp_path, capsys, cube, tmp_path / "c.csv", "--target", POINTER)
    assert len(keys) == 151 and {k["channel"] for k in keys} == {POINTER}
    assert max(abs(k["new"] - k["old"]) for k in keys) <= KEEP_TOL
    # the written file: the pointer target as it was, the motion untouched
    js = json.loads(out.read_text())
    assert js["animations"][0]["channels"][2]["target"]["extensions"]["KHR_animation_pointer"]["pointer"] == POINTER


def test_with_a_colour_keyed_elsewhere_is_one_line_exit_2(tmp_path, capsys):
    cube = colors_cube(tmp_path / "AnimatedColorsCube.gltf", colour_keys="elsewhere")
    code, out, err = run(["path", cube, "--target", "TestCube", "-o", tmp_path / "m.csv"], capsys)
    assert code == 0, err
    code, out, err = run(["retime", cube, tmp_path / "m.csv", "--target", "TestCube", "--with", POINTER,
                          "-o", tmp_path / "o.gltf"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert f"--with {POINTER}: its key 1 at 0.025 s is not a key time of the target TestCube" in err
    assert not (tmp_path / "o.gltf").exists()


@pytest.mark.parametrize("colour_keys", ["own", "motion"])
def test_a_colour_keyed_with_the_motion_follows_it(tmp_path, capsys, colour_keys):
    cube = colors_cube(tmp_path / "Colours.gltf", colour_keys=colour_keys)
    code, out, err = run(["path", cube, "--target", "TestCube", "-o", tmp_path / "m.csv"], capsys)
    assert code == 0, err
    s, _ = load_performance(tmp_path / "m.csv")
    warp = lambda t: t + 0.25 * math.sin(math.pi * t / 3.0) ** 2
    lines = ["t,x,y"] + [f"{warp(t)!r},{x!r},{y!r}" for t, x, y in zip(s["t"].tolist(), s["x"].tolist(),
                                                                       s["y"].tolist())]
    (tmp_path / "w.csv").write_text("\n".join(lines) + "\n")
    keys, out = retimed(tmp_path, capsys, cube, tmp_path / "w.csv", "--target", "TestCube", "--with", POINTER)
    by = {}
    for k in keys:
        by.setdefault(k["channel"], []).append(k["new"])
    assert set(by) == {"TestCube.translation", "TestCube.rotation", POINTER}  # the node's channels, and the colour
    n_c = len(by[POINTER])
    assert by[POINTER] == by["TestCube.translation"][:n_c]  # the colour's keys land with the motion's
    from scenefiles import load_scene

    new = load_scene(out).scene.animations[0]
    old = load_scene(cube).scene.animations[0]
    np.testing.assert_array_equal(new.channels[2].curve.values, old.channels[2].curve.values)
    np.testing.assert_allclose(new.channels[2].curve.times, new.channels[0].curve.times[:n_c], atol=1e-6)
    assert max(abs(n - warp(o)) for n, o in zip(new.channels[2].curve.times, old.channels[2].curve.times)) <= WARP_TOL


def test_a_pointer_channel_cannot_go_into_a_perftime_scene(tmp_path, capsys):
    cube = colors_cube(tmp_path / "AnimatedColorsCube.gltf")
    code, out, err = run(["path", cube, "--target", POINTER, "-o", tmp_path / "c.csv"], capsys)
    code, out, err = run(["retime", cube, tmp_path / "c.csv", "--target", POINTER, "-o", tmp_path / "o.perftime.json"],
                         capsys)
    assert code == 2 and "does not hold" in err and len(err.strip().splitlines()) == 1


def test_the_studio_opens_a_weights_only_scene_in_the_values_view(cube):
    # the studio used to refuse it ("nothing in animation 'Square' moves": it only looked for moving nodes)
    from perftime.studio.session import Session

    s = Session(cube)
    assert s.target_spec == "AnimatedMorphCube:weights" and not s.target.spatial
    assert s.view_spec == "values" and s.view_specs()[0] == "values"
    lo, hi = s.motion.screen.min(axis=0), s.motion.screen.max(axis=0)
    assert np.all(hi - lo > 0.5 * np.array(s.viewport))  # each axis fills the viewport
    s.set_view("front")  # a preset still shows the values as coordinates
    assert s.view_spec == "front"
