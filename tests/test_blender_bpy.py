"""perftime inside real Blender (the ``bpy`` wheel, headless).

Skipped unless ``bpy`` imports.  Run in a Python with ``bpy`` 5.0 and perftime installed::

    python -m venv /tmp/bpyenv && /tmp/bpyenv/bin/pip install -e . 'bpy==5.0.*' pytest hypothesis
    /tmp/bpyenv/bin/python -m pytest tests/test_blender_bpy.py

Each test builds a scene, makes a take by retiming a *copy* of the action
by hand (key frames moved, handle frame offsets scaled per segment, in
plain code here, not perftime's) and sampling the copy through the scene
camera with Blender's own ``frame_set`` and ``world_to_camera_view``, then
retimes the original from that take and checks: key frames recovered
within half a frame, key values unchanged, and the world path Blender
evaluates unchanged (< 1e-4 units) at the warped times.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

from bpy_extras.object_utils import world_to_camera_view  # noqa: E402

from perftime.blender import bridge, run  # noqa: E402

FPS = 24


# ----------------------------------------------------------------------------- scene building
def new_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.fps = FPS
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 1280, 720, 50
    cd = bpy.data.cameras.new("Cam")
    cam = bpy.data.objects.new("Cam", cd)
    sc.collection.objects.link(cam)
    cam.location = (4.0, -22.0, 2.0)
    cam.rotation_euler = (math.radians(86), 0.0, math.radians(3))
    sc.camera = cam
    bpy.context.view_layer.update()
    return sc


def add_empty(sc, name, parent=None):
    ob = bpy.data.objects.new(name, None)
    sc.collection.objects.link(ob)
    if parent is not None:
        ob.parent = parent
    return ob


def key_locations(ob, keys):
    for f, p in keys:
        ob.location = p
        ob.keyframe_insert("location", frame=f)


def fcurves(ob):
    return bridge.action_fcurves(ob)


def activate(ob):
    bpy.context.view_layer.objects.active = ob
    ob.select_set(True)


def world_at(sc, ob, frames, bone=None):
    return bridge.blender_world_points(sc, ob, np.asarray(frames, dtype=np.float64), bone)


def retime_copy_by_hand(ob, mapping):
    """A copy of ``ob`` whose action has key frames moved by ``mapping`` (old frame -> new frame).

    Handle frame offsets are scaled by their segment's ratio; values untouched.
    """
    cp = ob.copy()
    bpy.context.scene.collection.objects.link(cp)
    cp.animation_data.action = ob.animation_data.action.copy()
    for fc in fcurves(cp):
        kp = fc.keyframe_points
        old = [k.co[0] for k in kp]
        new = [mapping(f) for f in old]
        rec = []
        for i, k in enumerate(kp):
            rl = (new[i] - new[i - 1]) / (old[i] - old[i - 1]) if i > 0 else None
            rr = (new[i + 1] - new[i]) / (old[i + 1] - old[i]) if i + 1 < len(kp) else None
            rl = rl if rl is not None else rr
            rr = rr if rr is not None else rl
            hl = (new[i] + (k.handle_left[0] - old[i]) * rl, k.handle_left[1])
            hr = (new[i] + (k.handle_right[0] - old[i]) * rr, k.handle_right[1])
            rec.append((new[i], k.co[1], hl, hr))
        for k, (f, v, hl, hr) in zip(kp, rec):
            k.handle_left_type = "FREE"
            k.handle_right_type = "FREE"
            k.co = (f, v)
            k.handle_left = hl
            k.handle_right = hr
    return cp


def camera_take(sc, ob, f0, f1, path: Path, rate=120.0, bone=None):
    """Sample ``ob`` from frame f0 to f1 through the scene camera at ``rate`` Hz; write a CSV take."""
    w = sc.render.resolution_x * sc.render.resolution_percentage // 100
    h = sc.render.resolution_y * sc.render.resolution_percentage // 100
    t = np.arange(f0 / FPS, f1 / FPS + 1e-9, 1.0 / rate)
    pts = world_at(sc, ob, t * FPS, bone)
    from mathutils import Vector

    rows = []
    for ti, p in zip(t, pts):
        q = world_to_camera_view(sc, sc.camera, Vector(p))
        rows.append(f"{ti + 3.0:.9f},{q.x * w:.6f},{(1 - q.y) * h:.6f}")  # any time origin
    path.write_text("t,x,y\n" + "\n".join(rows) + "\n")
    return path


def key_table(ob):
    return {(fc.data_path, fc.array_index): [(k.co[0], k.co[1]) for k in fc.keyframe_points] for fc in fcurves(ob)}


def piecewise(old_keys, new_keys):
    old = np.asarray(old_keys, dtype=np.float64)
    new = np.asarray(new_keys, dtype=np.float64)
    return lambda f: np.interp(f, old, new)


# ----------------------------------------------------------------------------- tests
@pytest.fixture(scope="module", autouse=True)
def registered():
    import perftime.blender as pb

    pb.register()
    yield
    pb.unregister()


def _mixed_ball(sc):
    ob = add_empty(sc, "Ball")
    key_locations(ob, [(1, (0, 0, 0)), (13, (2, 0, 3)), (25, (4, 1, 0.5)), (37, (6, 0, 2.5)), (49, (8, 0, 0))])
    x, _y, z = fcurves(ob)
    # mixed handle types: VECTOR on key 1 of x, FREE (moved) on key 2 of z, ALIGNED on key 3 of z,
    # LINEAR leaving key 3 of x, AUTO left on the rest (Blender's default AUTO_CLAMPED)
    k = x.keyframe_points[1]
    k.handle_left_type = k.handle_right_type = "VECTOR"
    x.keyframe_points[3].interpolation = "LINEAR"
    k = z.keyframe_points[2]
    k.handle_left_type = k.handle_right_type = "FREE"
    k.handle_left = (k.co[0] - 2.0, k.co[1] - 0.8)
    k.handle_right = (k.co[0] + 5.0, k.co[1] + 0.3)
    k = z.keyframe_points[3]
    k.handle_left_type = k.handle_right_type = "ALIGNED"
    for fc in (x, z):
        fc.update()
    return ob


def test_camera_view_matches_blender_projection(tmp_path):
    sc = new_scene()
    ob = _mixed_ball(sc)
    from mathutils import Vector

    from perftime.blender.model import camera_view

    v = camera_view(bridge.camera_data(sc))
    assert (v.width, v.height) == (640, 360)
    pts = world_at(sc, ob, [1, 7.25, 20.5, 44])
    mine = v.project(pts)
    for p, m in zip(pts, mine):
        q = world_to_camera_view(sc, sc.camera, Vector(p))
        assert np.allclose(m, [q.x * 640, (1 - q.y) * 360], atol=1e-3)


def test_rig_matches_blender_and_handles_convert(tmp_path):
    sc = new_scene()
    ob = _mixed_ball(sc)
    br = bridge.build_rig(sc, ob)
    err = bridge.check_rig(sc, br, ob)
    assert err < 1e-5
    # the pure evaluator agrees with FCurve.evaluate on these (no easing) curves
    from perftime.blender.model import evaluate_fcurve

    f = np.linspace(-3, 55, 301)
    for fcd in br.fcurves_data():
        bl = np.array([br.fcurves[id(fcd)].evaluate(x) for x in f])
        assert np.allclose(evaluate_fcurve(fcd, f), bl, atol=2e-5), fcd.label


@pytest.mark.parametrize("method", ["AUTO", "CONTOUR"])
def test_retime_operator_recovers_hand_retimed_take(tmp_path, method):
    sc = new_scene()
    ob = _mixed_ball(sc)
    before = key_table(ob)
    old_keys, new_keys = [1, 13, 25, 37, 49], [1, 8, 30, 41, 52]
    cp = retime_copy_by_hand(ob, piecewise(old_keys, new_keys))
    take = camera_take(sc, cp, 1, 52, tmp_path / "take.csv")
    bpy.data.objects.remove(cp)
    orig = world_at(sc, ob, np.linspace(1, 49, 600))
    activate(ob)
    assert bpy.ops.perftime.retime(filepath=str(take), method=method) == {"FINISHED"}
    after = key_table(ob)
    for key, ks in before.items():
        got = after[key]
        assert [v for _f, v in got] == [v for _f, v in ks], f"{key}: values changed"
        assert np.max(np.abs(np.array([f for f, _v in got]) - new_keys)) < 0.5, (key, got)
    # the path Blender evaluates is the same at the warped times (the warp is affine per key segment)
    got_keys = [f for f, _v in after[("location", 0)]]
    newf = np.interp(np.linspace(1, 49, 600), old_keys, got_keys)
    assert np.max(np.linalg.norm(world_at(sc, ob, newf) - orig, axis=1)) < 1e-4
    # no AUTO handles are left to recompute, and Blender recomputing handles does not move the path
    for fc in fcurves(ob):
        for k in fc.keyframe_points:
            assert k.handle_left_type not in ("AUTO", "AUTO_CLAMPED")
            assert k.handle_right_type not in ("AUTO", "AUTO_CLAMPED")
        fc.update()
    assert np.max(np.linalg.norm(world_at(sc, ob, newf) - orig, axis=1)) < 1e-4
    # VECTOR and FREE handles keep their type
    x = next(fc for fc in fcurves(ob) if fc.array_index == 0)
    assert x.keyframe_points[1].handle_left_type == "VECTOR"
    assert x.keyframe_points[3].interpolation == "LINEAR"
    assert sc.perftime.last_confidence > 0.3


def test_auto_clamped_handles_become_aligned_or_free_keeping_positions(tmp_path):
    sc = new_scene()
    ob = add_empty(sc, "Ball")
    key_locations(ob, [(1, (0, 0, 0)), (13, (2, 0, 3)), (25, (4, 0, 1)), (37, (6, 0, 2.5)), (49, (8, 0, 0))])
    assert all(k.handle_left_type == "AUTO_CLAMPED" for fc in fcurves(ob) for k in fc.keyframe_points)
    old_keys, new_keys = [1, 13, 25, 37, 49], [1, 7, 31, 37, 49]
    cp = retime_copy_by_hand(ob, piecewise(old_keys, new_keys))
    take = camera_take(sc, cp, 1, 49, tmp_path / "take.csv")
    bpy.data.objects.remove(cp)
    orig = world_at(sc, ob, np.linspace(1, 49, 500))
    out = run.retime_object(sc, ob, run.load_take(take))
    assert out.deviation < 1e-4
    types = {(k.handle_left_type, k.handle_right_type) for fc in fcurves(ob) for k in fc.keyframe_points}
    assert types <= {("ALIGNED", "ALIGNED"), ("FREE", "FREE")}
    assert ("FREE", "FREE") in types  # keys between segments sped up differently
    newf = out.rr.result.warp(np.linspace(1, 49, 500) / FPS) * FPS
    assert np.max(np.linalg.norm(world_at(sc, ob, newf) - orig, axis=1)) < 1e-4


def test_child_of_moving_parent(tmp_path):
    sc = new_scene()
    parent = add_empty(sc, "Parent")
    parent.rotation_euler = (0.0, 0.0, math.radians(25))
    key_locations(parent, [(1, (0, 0, 0)), (25, (1, 0, 2)), (49, (3, 0, 0))])
    child = add_empty(sc, "Child", parent)
    child.matrix_parent_inverse = parent.matrix_world.inverted()
    key_locations(child, [(1, (0, 0, 0)), (13, (1, 0, 1)), (25, (2, 0, -1)), (37, (3, 0, 1)), (49, (4, 0, 0))])
    # only 1, 25, 49 can be knots (13 and 37 sit inside the parent's moving segments)
    f_map = piecewise([1, 25, 49], [1, 33, 49])
    cp_parent = retime_copy_by_hand(parent, f_map)
    cp_child = retime_copy_by_hand(child, f_map)
    cp_child.parent = cp_parent
    take = camera_take(sc, cp_child, 1, 49, tmp_path / "take.csv")
    for o in (cp_child, cp_parent):
        bpy.data.objects.remove(o)
    orig = world_at(sc, child, np.linspace(1, 49, 500))
    before_values = {k: [v for _f, v in ks] for k, ks in key_table(child).items()}
    activate(child)
    assert bpy.ops.perftime.retime(filepath=str(take), method="AUTO") == {"FINISHED"}
    for ob, old in ((parent, [1, 25, 49]), (child, [1, 13, 25, 37, 49])):
        for key, ks in key_table(ob).items():
            assert np.max(np.abs(np.array([f for f, _v in ks]) - f_map(np.array(old)))) < 0.5, (ob.name, key, ks)
    assert {k: [v for _f, v in ks] for k, ks in key_table(child).items()} == before_values
    got = [f for f, _v in key_table(parent)[("location", 0)]]
    newf = np.interp(np.linspace(1, 49, 500), [1, 25, 49], got)
    assert np.max(np.linalg.norm(world_at(sc, child, newf) - orig, axis=1)) < 1e-4


SWING = [(1, 0.0, (0, 0, 0)), (13, 40.0, (0.3, 0, 0)), (25, -30.0, (0, 0.5, 0)), (37, 20.0, (0, 0, 0)),
         (49, 0.0, (0.2, 0, 0))]  # a pendulum: the arc is traced back and forth
SWEEP = [(1, -60.0, (0, 0, 0)), (13, -20.0, (0.3, 0, 0)), (25, 15.0, (0, 0.5, 0)), (37, 50.0, (0, 0, 0.4)),
         (49, 95.0, (0.2, 0, 0))]  # one way round: no point of the path is passed twice


def _arm_scene(sc, keys=SWEEP):
    arm_data = bpy.data.armatures.new("Rig")
    arm = bpy.data.objects.new("Rig", arm_data)
    sc.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    b1 = arm_data.edit_bones.new("Upper")
    b1.head, b1.tail = (0, 0, 0), (0, 0, 2)
    b2 = arm_data.edit_bones.new("Lower")
    b2.head, b2.tail = (0, 0, 2), (0, 0, 3.5)
    b2.parent = b1
    b2.use_connect = False
    bpy.ops.object.mode_set(mode="OBJECT")
    up, lo = arm.pose.bones["Upper"], arm.pose.bones["Lower"]
    up.rotation_mode = "QUATERNION"
    lo.rotation_mode = "XYZ"
    for f, a, loc in keys:
        q = (math.cos(math.radians(a) / 2), 0.0, math.sin(math.radians(a) / 2), 0.0)
        up.rotation_quaternion = q
        up.keyframe_insert("rotation_quaternion", frame=f)
        lo.location = loc
        lo.keyframe_insert("location", frame=f)
        lo.rotation_euler = (math.radians(a / 2), 0.0, 0.0)
        lo.keyframe_insert("rotation_euler", frame=f)
    arm.location = (1.0, 0.0, 0.5)
    return arm


@pytest.mark.parametrize("keys", [
    SWEEP,
    SWING,
], ids=["sweep", "pendulum"])
def test_bone_target(tmp_path, keys):
    sc = new_scene()
    arm = _arm_scene(sc, keys)
    br = bridge.build_rig(sc, arm, "Lower")
    assert bridge.check_rig(sc, br, arm, "Lower") < 1e-5
    old_keys, new_keys = [1, 13, 25, 37, 49], [1, 16, 24, 40, 49]
    cp = retime_copy_by_hand(arm, piecewise(old_keys, new_keys))
    take = camera_take(sc, cp, 1, 49, tmp_path / "take.csv", bone="Lower")
    bpy.data.objects.remove(cp)
    orig = world_at(sc, arm, np.linspace(1, 49, 400), "Lower")
    out = run.retime_object(sc, arm, run.load_take(take), bone="Lower")
    assert out.deviation < 1e-4
    for fc in fcurves(arm):
        frames = np.array([k.co[0] for k in fc.keyframe_points])
        assert np.max(np.abs(frames - new_keys)) < 0.5, (fc.data_path, frames)
    got = [k.co[0] for k in fcurves(arm)[0].keyframe_points]
    newf = np.interp(np.linspace(1, 49, 400), old_keys, got)
    assert np.max(np.linalg.norm(world_at(sc, arm, newf, "Lower") - orig, axis=1)) < 1e-4


def test_perftime_undo_restores_the_action(tmp_path):
    sc = new_scene()
    ob = _mixed_ball(sc)
    before = {k: v for k, v in key_table(ob).items()}
    handles = [(tuple(k.handle_left), tuple(k.handle_right), k.handle_left_type) for fc in fcurves(ob)
               for k in fc.keyframe_points]
    cp = retime_copy_by_hand(ob, piecewise([1, 13, 25, 37, 49], [1, 10, 28, 40, 49]))
    take = camera_take(sc, cp, 1, 49, tmp_path / "take.csv")
    bpy.data.objects.remove(cp)
    activate(ob)
    assert bpy.ops.perftime.retime(filepath=str(take)) == {"FINISHED"}
    assert key_table(ob) != before
    assert bpy.ops.perftime.undo_retime() == {"FINISHED"}
    assert key_table(ob) == before
    assert [(tuple(k.handle_left), tuple(k.handle_right), k.handle_left_type) for fc in fcurves(ob)
            for k in fc.keyframe_points] == handles


def test_blender_undo_step(tmp_path):
    """The operator is one undo step (``REGISTER``, ``UNDO``); Blender's undo needs a window, so headless
    ``ed.undo`` cannot run and this only checks the flags."""
    from perftime.blender.operators import PERFTIME_OT_perform, PERFTIME_OT_retime

    assert {"REGISTER", "UNDO"} <= PERFTIME_OT_retime.bl_options
    assert {"REGISTER", "UNDO"} <= PERFTIME_OT_perform.bl_options


def test_bad_take_reports_error(tmp_path):
    sc = new_scene()
    ob = _mixed_ball(sc)
    activate(ob)
    with pytest.raises(RuntimeError, match="perftime"):
        bpy.ops.perftime.retime(filepath=str(tmp_path / "missing.csv"))
    assert key_table(ob) == key_table(ob)


def test_perform_session_in_blender_then_retime_and_command_line(tmp_path):
    """The modal operator's logic (PerformSession) on a Blender rig, fed synthetic events; Enter's path
    (save the take, load it, retime through the same code as ``perftime.retime``) and the command line on
    the scene exported beside the take give the same keys."""
    import json
    import subprocess
    import sys

    from perftime.blender.model import camera_view
    from perftime.blender.perform import PerformSession, PixelMap

    sc = new_scene()
    ob = _mixed_ball(sc)
    x = next(fc for fc in fcurves(ob) if fc.array_index == 0)
    x.keyframe_points[3].interpolation = "BEZIER"  # keep the scene within what a perftime scene can hold
    br = bridge.build_rig(sc, ob)
    cam = bridge.camera_data(sc)
    view = camera_view(cam)
    pm = PixelMap(40, 30, 320, 180, cam.width, cam.height)  # the camera frame at half size in the region
    ses = PerformSession(br.rig, br.target, view, pm, playback_speed=0.5, values=br.sampler())
    old_keys, new_keys = [1, 13, 25, 37, 49], [1, 9, 29, 40, 49]
    cp = retime_copy_by_hand(ob, piecewise(old_keys, new_keys))
    take_csv = camera_take(sc, cp, 1, 49, tmp_path / "hand.csv", rate=60.0)
    bpy.data.objects.remove(cp)
    rows = np.loadtxt(take_csv, delimiter=",", skiprows=1)
    reg = pm.to_region(rows[:, 1:])
    t = 500.0 + (rows[:, 0] - rows[0, 0]) / 0.5  # performed at half speed
    ses.press(t[0], *reg[0])
    for ti, (px, py) in zip(t[1:-1], reg[1:-1]):
        ses.move(ti, px, py)
    ses.release(t[-1], *reg[-1])
    assert ses.error is None, ses.error
    live = {fc.label: fc.co[:, 0].copy() for _i, fc0, fc in ses.result.fcurves}
    for frames in live.values():
        assert np.max(np.abs(frames - new_keys)) < 0.5
    path = ses.save(tmp_path / "shot.takes", target="Ball")
    assert ses.scene_file is not None, ses.scene_note
    activate(ob)
    assert bpy.ops.perftime.retime(filepath=str(path), method="AUTO") == {"FINISHED"}
    for fc in fcurves(ob):
        got = np.array([k.co[0] for k in fc.keyframe_points])
        assert np.allclose(got, live[f"{fc.data_path}[{fc.array_index}]"], atol=1e-4)
    out, report = tmp_path / "out.perftime.json", tmp_path / "report.json"
    r = subprocess.run([sys.executable, "-m", "perftime", "retime", str(ses.scene_file), str(path), "--target", "Ball",
                        "-o", str(out), "--report", str(report), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    cli = sorted({k["new"] * FPS for k in json.loads(report.read_text())["keys"]})
    blender = sorted({float(f) for frames in live.values() for f in frames})
    print("command line vs Blender, largest key difference (frames):", np.max(np.abs(np.array(cli) - blender)))
    assert np.allclose(cli, blender, atol=1e-4), (cli, blender)  # 1.3e-7 frames when written


def test_extension_zip_installs_in_blender(tmp_path):
    """``python -m perftime.blender build`` makes a zip Blender 5 installs and enables (in a private user folder)."""
    import os
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "perftime.blender", "build", "-o", str(tmp_path / "dist")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (z,) = (tmp_path / "dist").glob("perftime-*.zip")
    code = (
        "import bpy, sys\n"
        "r = bpy.ops.extensions.package_install_files(filepath=sys.argv[1], repo='user_default', "
        "enable_on_install=True)\n"
        "print(r, 'bl_ext.user_default.perftime' in bpy.context.preferences.addons.keys(), "
        "bpy.ops.perftime.retime.get_rna_type().identifier)\n"
    )
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    r = subprocess.run([sys.executable, "-c", code, str(z)], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "{'FINISHED'} True PERFTIME_OT_retime" in r.stdout
    site = tmp_path / "user" / "extensions" / ".local" / "lib" / "python3.11" / "site-packages"
    assert (site / "retime" / "curves.py").exists() and (site / "perftime" / "blender" / "operators.py").exists()


class _FakeOp:
    """The perform operator's methods on a plain object (Blender builds operator instances only for a window)."""

    def __init__(self):
        from perftime.blender.operators import PERFTIME_OT_perform as Op

        for name in ("invoke", "modal", "_finish", "_apply", "_start_playback", "_stop_playback"):
            setattr(self, name, Op.__dict__[name].__get__(self))
        self._handle = self._timer = self.session = None
        self.reports = []

    def report(self, kind, msg):
        self.reports.append((next(iter(kind)), msg))


def test_perform_operator_methods_with_a_fake_window(tmp_path):
    """invoke / modal / Enter of ``perftime.perform`` in real Blender with a stand-in window, region and events
    (``View: Current viewport``), events fed in real time so the operator's own timestamps are used."""
    import time
    from types import SimpleNamespace

    from mathutils import Matrix

    sc = new_scene()
    ob = _mixed_ball(sc)
    activate(ob)
    sc.perftime.view = "VIEWPORT"
    cam = sc.camera
    W, H = 640, 360
    f = 2 * (W * 50 / 36) / W  # the camera's projection as the viewport's: P[0,0] = 2 fx / W
    P = Matrix(((f, 0, 0, 0), (0, f * W / H, 0, 0), (0, 0, -1.002, -0.2002), (0, 0, -1, 0)))
    timers = []
    wm = SimpleNamespace(event_timer_add=lambda *_a, **_k: timers.append(1) or "timer",
                         event_timer_remove=lambda _t: timers.pop(), modal_handler_add=lambda _op: None)
    ctx = SimpleNamespace(
        scene=sc, active_object=ob, active_pose_bone=None, window=None, window_manager=wm,
        region=SimpleNamespace(width=W, height=H),
        region_data=SimpleNamespace(view_matrix=cam.matrix_world.normalized().inverted(), window_matrix=P,
                                    view_perspective="PERSP"),
        area=SimpleNamespace(type="VIEW_3D", tag_redraw=lambda: None),
        screen=SimpleNamespace(is_animation_playing=False),
    )
    op = _FakeOp()
    assert op.invoke(ctx, None) == {"RUNNING_MODAL"}, op.reports
    ses = op.session
    # the same view as the camera's: a take drawn through the camera fits it
    cp = retime_copy_by_hand(ob, piecewise([1, 13, 25, 37, 49], [1, 9, 29, 40, 49]))
    rows = np.loadtxt(camera_take(sc, cp, 1, 49, tmp_path / "hand.csv", rate=60.0), delimiter=",", skiprows=1)
    bpy.data.objects.remove(cp)

    def ev(kind, value, x, y):
        return SimpleNamespace(type=kind, value=value, mouse_region_x=int(round(x)), mouse_region_y=int(round(H - y)),
                               pressure=1.0, tilt=(0.0, 0.0), is_tablet=False)

    t0 = time.perf_counter() - rows[0, 0]
    for k, (t, x, y) in enumerate(rows):
        while time.perf_counter() - t0 < t:
            time.sleep(0.001)
        kind, value = ("LEFTMOUSE", "PRESS") if k == 0 else (
            ("LEFTMOUSE", "RELEASE") if k == len(rows) - 1 else ("MOUSEMOVE", "NOTHING"))
        assert op.modal(ctx, ev(kind, value, x, y)) == {"RUNNING_MODAL"}
    assert ses.state == "done" and ses.error is None, ses.error
    assert op.modal(ctx, ev("RET", "PRESS", 0, 0)) == {"FINISHED"}, op.reports
    assert timers == []
    frames = np.array([k.co[0] for k in next(fc for fc in fcurves(ob) if fc.array_index == 0).keyframe_points])
    print("perform operator frames", frames)
    assert np.max(np.abs(frames - [1, 9, 29, 40, 49])) < 1.0  # event-loop timestamps, integer pixels
    msgs = [m for _k, m in op.reports]
    assert any(m.startswith("perftime: take saved as") for m in msgs)
    assert any("confidence" in m for m in msgs)
    saved = Path(next(m for m in msgs if m.startswith("perftime: take saved as")).split(" as ", 1)[1])
    assert saved.exists() and saved.name.startswith("take-")
    # the take remembers the free viewport it was drawn in, so retime-from-file uses that view
    rebuilt = run.view_from_take(sc, run.load_take(saved))
    pts = world_at(sc, ob, [1, 20, 40])
    assert rebuilt.name == "viewport" and np.allclose(rebuilt.project(pts), ses.view.project(pts))
    # Esc cancels and changes nothing
    before = key_table(ob)
    op2 = _FakeOp()
    assert op2.invoke(ctx, None) == {"RUNNING_MODAL"}
    op2.modal(ctx, ev("LEFTMOUSE", "PRESS", 100, 100))
    assert op2.modal(ctx, ev("ESC", "PRESS", 0, 0)) == {"CANCELLED"}
    assert key_table(ob) == before


def test_perform_operator_through_the_camera_frame(tmp_path):
    """``View: Scene camera``: the camera frame sits inside a larger region (zoomed and offset as Blender draws
    it); a stroke drawn there is mapped to the camera's render pixels and recovers the keys."""
    import time
    from types import SimpleNamespace

    from mathutils import Matrix

    from perftime.blender.model import camera_view

    sc = new_scene()
    ob = _mixed_ball(sc)
    activate(ob)
    sc.perftime.view = "CAMERA"
    cam = bridge.camera_data(sc)
    W, H = cam.width, cam.height
    Wr, Hr = 900, 560  # the region; the camera frame drawn at 700x393.75 px, 120 px in, 90 px up
    x0, y0, w = 120.0, 90.0, 700.0
    h = w * H / W
    v = camera_view(cam)
    n, fa = 0.1, 100.0
    Pc = Matrix(((2 * v.fx / W, 0, 0, 0), (0, 2 * v.fy / H, 0, 0), (0, 0, (fa + n) / (n - fa), 2 * fa * n / (n - fa)),
                 (0, 0, -1, 0)))
    S = Matrix(((w / Wr, 0, 0, (2 * x0 + w) / Wr - 1), (0, h / Hr, 0, (2 * y0 + h) / Hr - 1), (0, 0, 1, 0),
                (0, 0, 0, 1)))
    V = sc.camera.matrix_world.normalized().inverted()
    wm = SimpleNamespace(event_timer_add=lambda *_a, **_k: "timer", event_timer_remove=lambda _t: None,
                         modal_handler_add=lambda _op: None)
    ctx = SimpleNamespace(
        scene=sc, active_object=ob, active_pose_bone=None, window=None, window_manager=wm,
        region=SimpleNamespace(width=Wr, height=Hr),
        region_data=SimpleNamespace(view_matrix=V, window_matrix=S @ Pc, perspective_matrix=S @ Pc @ V,
                                    view_perspective="CAMERA"),
        area=SimpleNamespace(type="VIEW_3D", tag_redraw=lambda: None),
        screen=SimpleNamespace(is_animation_playing=False),
    )
    op = _FakeOp()
    assert op.invoke(ctx, None) == {"RUNNING_MODAL"}, op.reports
    pm = op.session.pixmap
    assert np.allclose([pm.x0, pm.y0, pm.w, pm.h], [x0, y0, w, h], atol=0.05)
    assert (op.session.view.width, op.session.view.height) == (W, H)
    cp = retime_copy_by_hand(ob, piecewise([1, 13, 25, 37, 49], [1, 10, 27, 41, 49]))
    rows = np.loadtxt(camera_take(sc, cp, 1, 49, tmp_path / "hand.csv", rate=60.0), delimiter=",", skiprows=1)
    bpy.data.objects.remove(cp)

    def ev(kind, value, px, py):  # camera pixels (y down) -> region pixels (y up), by the frame's placement
        xr, yr = x0 + px / W * w, y0 + (1 - py / H) * h
        return SimpleNamespace(type=kind, value=value, mouse_region_x=int(round(xr)), mouse_region_y=int(round(yr)),
                               pressure=0.8, tilt=(0.1, -0.2), is_tablet=True)

    t0 = time.perf_counter() - rows[0, 0]
    for k, (t, px, py) in enumerate(rows):
        while time.perf_counter() - t0 < t:
            time.sleep(0.001)
        kind, value = ("LEFTMOUSE", "PRESS") if k == 0 else (
            ("LEFTMOUSE", "RELEASE") if k == len(rows) - 1 else ("MOUSEMOVE", "NOTHING"))
        op.modal(ctx, ev(kind, value, px, py))
    assert op.session.error is None, op.session.error
    assert op.modal(ctx, ev("NUMPAD_ENTER", "PRESS", 0, 0)) == {"FINISHED"}, op.reports
    frames = np.array([k.co[0] for k in next(fc for fc in fcurves(ob) if fc.array_index == 0).keyframe_points])
    print("camera-frame perform frames", frames)
    assert np.max(np.abs(frames - [1, 10, 27, 41, 49])) < 1.0
    saved = Path(next(m for _k, m in op.reports if m.startswith("perftime: take saved as")).split(" as ", 1)[1])
    take = run.load_take(saved)
    assert take.viewport == (W, H) and take.view == "Cam"
    from replay.native import read_recording

    rec = read_recording(saved)
    assert np.allclose(rec.samples["pressure"], 0.8) and np.all(np.isfinite(rec.samples["tilt_x"]))
    assert rec.header["device"]["scheme"] == "blender" and rec.playback_speed == 1.0


def test_panel_draws_with_real_settings():
    """The sidebar panel's draw() against a recording stand-in layout: every property and operator it names exists."""
    from types import SimpleNamespace

    from perftime.blender.operators import VIEW3D_PT_perftime

    calls = []

    class Layout:
        def __getattr__(self, name):
            def call(*args, **kw):
                calls.append((name, args, kw))
                if name == "prop":
                    assert hasattr(args[0], args[1]), args[1]
                if name == "prop_search":
                    assert hasattr(args[0], args[1]) and hasattr(args[2], args[3])
                if name == "operator":
                    mod, op = args[0].split(".")
                    getattr(getattr(bpy.ops, mod), op).get_rna_type()
                    return SimpleNamespace()
                return Layout()
            return call

    sc = new_scene()
    sc.perftime.last_report = "perftime: 15 keys retimed"
    for ob in (_mixed_ball(sc), _arm_scene(sc)):
        calls.clear()
        fake = SimpleNamespace(layout=Layout())
        VIEW3D_PT_perftime.draw(fake, SimpleNamespace(scene=sc, active_object=ob))
        ops = [c[1][0] for c in calls if c[0] == "operator"]
        assert ops == ["perftime.perform", "perftime.retime", "perftime.undo_retime"]
        assert any(c[0] == "prop_search" for c in calls) == (ob.type == "ARMATURE")


def test_easing_and_rotating_parent_keep_the_path(tmp_path):
    """Easing interpolations (retimed by moving their keys) under a parent rotating with Euler keys."""
    sc = new_scene()
    parent = add_empty(sc, "Spinner")
    parent.rotation_mode = "ZXY"
    for f, a in [(1, 0.0), (25, 35.0), (49, 10.0)]:
        parent.rotation_euler = (math.radians(a / 3), 0.0, math.radians(a))
        parent.keyframe_insert("rotation_euler", frame=f)
    child = add_empty(sc, "Bob", parent)
    key_locations(child, [(1, (1, 0, 0)), (13, (2, 0, 2)), (25, (3, 1, 0)), (37, (4, 0, 2)), (49, (5, 0, 0))])
    for fc in fcurves(child):
        fc.keyframe_points[0].interpolation = "SINE"
        fc.keyframe_points[2].interpolation = "BACK"
        fc.keyframe_points[2].easing = "EASE_IN_OUT"
    f_map = piecewise([1, 25, 49], [1, 30, 49])
    cps = retime_copy_by_hand(parent, f_map), retime_copy_by_hand(child, f_map)
    cps[1].parent = cps[0]
    take = camera_take(sc, cps[1], 1, 49, tmp_path / "take.csv")
    for o in reversed(cps):
        bpy.data.objects.remove(o)
    orig = world_at(sc, child, np.linspace(1, 49, 500))
    out = run.retime_object(sc, child, run.load_take(take))
    assert out.deviation < 1e-4
    got = [k.co[0] for k in fcurves(parent)[0].keyframe_points]
    assert np.max(np.abs(np.array(got) - [1, 30, 49])) < 0.5, got
    newf = np.interp(np.linspace(1, 49, 500), [1, 25, 49], got)
    assert np.max(np.linalg.norm(world_at(sc, child, newf) - orig, axis=1)) < 1e-4
    assert [k.interpolation for k in fcurves(child)[0].keyframe_points][:3] == ["SINE", "BEZIER", "BACK"]
    assert fcurves(child)[0].keyframe_points[2].easing == "EASE_IN_OUT"


def test_constraints_are_refused_and_nothing_changes(tmp_path):
    sc = new_scene()
    ob = _mixed_ball(sc)
    c = ob.constraints.new("LIMIT_LOCATION")
    c.use_max_z, c.max_z = True, 1.0
    take = tmp_path / "take.csv"
    take.write_text("t,x,y\n0,10,10\n0.5,100,100\n1,200,120\n")
    before = key_table(ob)
    activate(ob)
    with pytest.raises(RuntimeError, match="constraints"):
        bpy.ops.perftime.retime(filepath=str(take))
    assert key_table(ob) == before


def test_other_fcurves_follow_the_warp(tmp_path):
    sc = new_scene()
    ob = _mixed_ball(sc)
    ob["glow"] = 0.0
    for f, v in [(1, 0.0), (19, 1.0), (30, 0.2), (49, 0.5)]:
        ob["glow"] = v
        ob.keyframe_insert('["glow"]', frame=f)
    glow = next(fc for fc in fcurves(ob) if fc.data_path == '["glow"]')
    before = [(k.co[0], k.co[1]) for k in glow.keyframe_points]
    cp = retime_copy_by_hand(ob, piecewise([1, 13, 25, 37, 49], [1, 8, 30, 41, 49]))
    take = camera_take(sc, cp, 1, 49, tmp_path / "take.csv")
    bpy.data.objects.remove(cp)
    out = run.retime_object(sc, ob, run.load_take(take))
    after = [(k.co[0], k.co[1]) for k in glow.keyframe_points]
    assert [v for _f, v in after] == [v for _f, v in before]
    expect = out.rr.result.warp(np.array([f for f, _v in before]) / FPS) * FPS
    assert np.allclose([f for f, _v in after], expect, atol=1e-4)
    assert any("other F-curve" in n for n in out.rr.notes)
    run.undo_last(sc)
    assert [(k.co[0], k.co[1]) for k in glow.keyframe_points] == before
    kept = run.retime_object(sc, ob, run.load_take(take), others=False)
    assert [(k.co[0], k.co[1]) for k in glow.keyframe_points] == before and kept.deviation < 1e-4


def test_a_take_of_another_path_is_refused_unless_accepted(tmp_path):
    sc = new_scene()
    ob = _mixed_ball(sc)
    take = tmp_path / "circle.csv"
    a = np.linspace(0, 2 * np.pi, 200)
    take.write_text("t,x,y\n" + "\n".join(f"{i / 100:.3f},{320 + 100 * np.cos(x):.3f},{180 + 100 * np.sin(x):.3f}"
                                          for i, x in enumerate(a)) + "\n")
    before = key_table(ob)
    activate(ob)
    with pytest.raises(RuntimeError, match="nothing changed"):
        bpy.ops.perftime.retime(filepath=str(take))
    assert key_table(ob) == before
    assert bpy.ops.perftime.retime(filepath=str(take), accept_low_confidence=True) == {"FINISHED"}
    assert key_table(ob) != before


def test_take_naming_another_camera_uses_it(tmp_path):
    from perftime.blender.model import camera_view
    from perftime.blender.perform import PerformSession, PixelMap

    sc = new_scene()
    ob = _mixed_ball(sc)
    side = bpy.data.objects.new("Side", bpy.data.cameras.new("Side"))
    sc.collection.objects.link(side)
    side.location = (30.0, 2.0, 2.0)
    side.rotation_euler = (math.radians(88), 0.0, math.radians(90))
    bpy.context.view_layer.update()
    br = bridge.build_rig(sc, ob)
    view = camera_view(bridge.camera_data(sc, side))
    ses = PerformSession(br.rig, br.target, view, PixelMap.identity(view.width, view.height), values=br.sampler())
    ses.press(0.0, 10, 10)
    ses.move(0.5, 200, 200)
    ses.release(1.0, 300, 100)
    take = run.load_take(ses.save(tmp_path / "t.takes", export_scene=False))
    assert take.view == "Side"
    pts = world_at(sc, ob, [1, 30])
    assert np.allclose(run.view_from_take(sc, take).project(pts), view.project(pts))
    take.view = "Nowhere"  # not a camera of this scene: the scene camera
    assert run.view_from_take(sc, take).name == "Cam"
