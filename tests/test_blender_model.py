"""The Blender extension's pure part, without Blender: F-curve conversion, rigs, views, takes, the build.

These run in the normal suite; tests/test_blender_bpy.py repeats the
important ones inside real Blender.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perftime.blender.fcurves import FCurveData, FCurveError, retimed_fcurve, to_curve
from perftime.blender.model import (
    CameraData, Rig, RigError, RigNode, camera_view, euler_matrices, evaluate_fcurve, quaternion_matrices,
    region_view, retime_rig, rig_to_scene,
)
from perftime.blender.perform import PerformSession, PixelMap, next_take_path, takes_dir

FPS = 24.0


def bez(path, index, frames, values, types="AUTO_CLAMPED", handle=3.0, interp="BEZIER"):
    f = np.asarray(frames, dtype=float)
    v = np.asarray(values, dtype=float)
    n = len(f)
    slope = np.gradient(v, f) if n > 2 else np.zeros(n)
    hl = np.column_stack([f - handle, v - handle * slope])
    hr = np.column_stack([f + handle, v + handle * slope])
    return FCurveData(path, index, np.column_stack([f, v]), hl, hr, [interp] * n, [types] * n, [types] * n)


# ----------------------------------------------------------------------------- conversion
def test_to_curve_units_and_handles():
    fc = FCurveData("location", 0, [[12, 1.0], [36, 3.0]], [[6, 0.5], [30, 2.0]], [[20, 1.5], [40, 4.0]],
                    ["BEZIER", "BEZIER"], ["FREE", "ALIGNED"], ["VECTOR", "AUTO"])
    c, notes = to_curve(fc, FPS)
    assert np.allclose(c.times, [0.5, 1.5])
    assert np.allclose(c.values[:, 0], [1.0, 3.0])
    assert np.allclose(c.out_dt, [8 / FPS, 4 / FPS]) and np.allclose(c.in_dt, [-6 / FPS, -6 / FPS])
    assert np.allclose(c.out_dv[:, 0], [0.5, 1.0]) and np.allclose(c.in_dv[:, 0], [-0.5, -1.0])
    assert list(c.mode) == [1, 0]  # FIXED, AUTO (the AUTO right handle of key 1)
    assert notes == []


def test_overlapping_handles_are_shortened_like_blender():
    # handles 20 + 15 frames long on a 24-frame segment: Blender scales both by 24/35
    fc = FCurveData("location", 2, [[0, 0.0], [24, 1.0]], [[-5, 0.0], [9, 0.4]], [[20, 0.5], [30, 1.0]],
                    ["BEZIER"] * 2, ["FREE"] * 2, ["FREE"] * 2)
    c, notes = to_curve(fc, FPS)
    fac = 24 / 35
    assert np.isclose(c.out_dt[0] * FPS, 20 * fac) and np.isclose(c.out_dv[0, 0], 0.5 * fac)
    assert np.isclose(c.in_dt[1] * FPS, -15 * fac) and np.isclose(c.in_dv[1, 0], -0.6 * fac)
    assert any("overlap" in n for n in notes)


def test_bad_fcurves_say_what_is_wrong():
    with pytest.raises(FCurveError, match="frames 5 and 5"):
        FCurveData("location", 0, [[5, 0], [5, 1]], [[4, 0], [4, 1]], [[6, 0], [6, 1]], ["BEZIER"] * 2,
                   ["FREE"] * 2, ["FREE"] * 2)
    with pytest.raises(FCurveError, match="unknown interpolation"):
        FCurveData("location", 0, [[1, 0], [5, 1]], [[0, 0], [4, 1]], [[2, 0], [6, 1]], ["BEZIER", "SPLINE"],
                   ["FREE"] * 2, ["FREE"] * 2)


def _affine_map(old, new, f):
    return np.interp(f, old, new)


@settings(max_examples=60, deadline=None)
@given(
    values=st.lists(st.floats(-5, 5), min_size=3, max_size=7),
    gaps=st.lists(st.floats(2, 30), min_size=6, max_size=6),
    ratios=st.lists(st.floats(0.2, 4), min_size=6, max_size=6),
    hfrac=st.lists(st.floats(0.0, 0.5), min_size=14, max_size=14),
    slopes=st.lists(st.floats(-2, 2), min_size=14, max_size=14),
    kinds=st.lists(st.sampled_from(["BEZIER", "BEZIER", "LINEAR", "CONSTANT"]), min_size=7, max_size=7),
)
def test_retimed_fcurve_keeps_values_and_path(values, gaps, ratios, hfrac, slopes, kinds):
    n = len(values)
    f = np.concatenate([[1.0], 1.0 + np.cumsum(gaps[: n - 1])])
    nf = np.concatenate([[3.0], 3.0 + np.cumsum(np.array(gaps[: n - 1]) * ratios[: n - 1])])
    h = np.diff(f)
    hl_len = np.concatenate([[2.0], h]) * np.array(hfrac[:n])
    hr_len = np.concatenate([h, [2.0]]) * np.array(hfrac[n: 2 * n])
    v = np.array(values)
    hl = np.column_stack([f - hl_len, v - hl_len * np.array(slopes[:n])])
    hr = np.column_stack([f + hr_len, v + hr_len * np.array(slopes[n: 2 * n])])
    fc = FCurveData("location", 1, np.column_stack([f, v]), hl, hr, kinds[:n], ["FREE"] * n, ["FREE"] * n)
    new, info = retimed_fcurve(fc, nf, FPS)
    assert np.array_equal(new.co[:, 1], fc.co[:, 1])  # values never change
    assert np.array_equal(new.co[:, 0], nf)
    assert new.interpolation == fc.interpolation and new.easing == fc.easing
    # per segment, the new curve is the old one under the affine map of that segment's time
    q = np.linspace(f[0], f[-1], 997)
    old_v = evaluate_fcurve(fc, q)
    new_v = evaluate_fcurve(new, _affine_map(f, nf, q))
    assert np.max(np.abs(new_v - old_v)) < 1e-9
    assert info["converted"] == []  # FREE stays FREE


def test_handle_types_after_retiming():
    frames = [1, 11, 21, 31, 41]
    fc = bez("location", 0, frames, [0, 2, 1, 3, 0], types="AUTO_CLAMPED")
    fc.handle_left_type[2] = fc.handle_right_type[2] = "VECTOR"
    fc.handle_left[2] = fc.co[2] + (fc.co[1] - fc.co[2]) / 3  # where Blender puts vector handles
    fc.handle_right[2] = fc.co[2] + (fc.co[3] - fc.co[2]) / 3
    fc.handle_left_type[3] = fc.handle_right_type[3] = "ALIGNED"
    # keys 0..1 and 3..4 keep their speed ratio on both sides; 1, 2 and 3 sit between different ratios
    new, info = retimed_fcurve(fc, [1, 6, 26, 36, 46], FPS)
    lt, rt = new.handle_left_type, new.handle_right_type
    assert (lt[0], rt[0]) == ("ALIGNED", "ALIGNED")  # end key: its unused handle scaled with the used one
    assert (lt[1], rt[1]) == ("FREE", "FREE")  # ratios 0.5 and 2 on each side: no longer collinear
    assert (lt[2], rt[2]) == ("VECTOR", "VECTOR")
    assert (lt[4], rt[4]) == ("ALIGNED", "ALIGNED")
    assert (2, "left", "VECTOR", "VECTOR") not in info["converted"]
    assert all(t not in ("AUTO", "AUTO_CLAMPED") for t in lt + rt)
    # a vector handle stays a third of the way to its neighbour, as Blender would recompute it
    assert np.allclose(new.handle_right[2] - new.co[2], (new.co[3] - new.co[2]) / 3)
    assert np.allclose(new.handle_left[2] - new.co[2], (new.co[1] - new.co[2]) / 3)


def test_same_speed_both_sides_keeps_aligned():
    fc = bez("location", 0, [1, 11, 21], [0, 2, 1], types="ALIGNED")
    new, info = retimed_fcurve(fc, [1, 21, 41], FPS)  # uniform slow-down: every key stays collinear
    assert new.handle_left_type == ["ALIGNED"] * 3 and info["converted"] == []


# ----------------------------------------------------------------------------- rigs and views
def test_euler_and_quaternion_rotations():
    from retime.scene import axis_angle_quat, quat_to_matrix

    e = np.array([[0.3, -0.7, 1.1]])
    Rx, Ry, Rz = (quat_to_matrix(axis_angle_quat(ax, [a]))[0] for ax, a in zip(np.eye(3), e[0]))
    assert np.allclose(euler_matrices(e, "XYZ")[0], Rz @ Ry @ Rx)
    assert np.allclose(euler_matrices(e, "ZYX")[0], Rx @ Ry @ Rz)
    q = axis_angle_quat([0, 1, 0], [0.8])[0]  # (x, y, z, w)
    assert np.allclose(quaternion_matrices(2 * np.array([[q[3], q[0], q[1], q[2]]]))[0], quat_to_matrix(q[None])[0])


def _camera(**kw):
    M = np.eye(4)
    M[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # looking down +Y, up +Z
    M[:3, 3] = [4, -20, 1]
    return CameraData("Cam", M, width=640, height=360, **kw)


def test_camera_view_conventions():
    v = camera_view(_camera())
    assert v.kind == "perspective" and np.isclose(v.fx, 640 * 50 / 36)
    assert np.allclose(v.project(np.array([[4, 0, 1]])), [[320, 180]])  # on the optical axis: the centre
    right_up = v.project(np.array([[5, 0, 2]]))[0]
    assert right_up[0] > 320 and right_up[1] < 180  # +X is right, +Z is up (y down in pixels)
    shifted = camera_view(_camera(shift_x=0.1))
    assert np.isclose(shifted.project(np.array([[4, 0, 1]]))[0, 0], 320 - 64)
    o = camera_view(_camera(type="ORTHO", ortho_scale=8.0))
    assert np.allclose(o.project(np.array([[8, 0, 1]])), [[320 + 80 * 4, 180]])
    tall = camera_view(CameraData("C", _camera().matrix_world, width=360, height=640, sensor_fit="AUTO"))
    assert np.isclose(tall.fy, 640 * 50 / 36)


def test_region_view_from_opengl_matrices():
    W, H, n, f = 800, 600, 0.1, 100.0
    fx = 700.0
    P = np.zeros((4, 4))
    P[0, 0], P[1, 1] = 2 * fx / W, 2 * fx / H
    P[2, 2], P[2, 3], P[3, 2] = (f + n) / (n - f), 2 * f * n / (n - f), -1
    V = np.eye(4)
    V[2, 3] = -10
    v = region_view("viewport", V, P, W, H)
    p = np.array([[1.0, 2.0, 0.0]])
    clip = P @ V @ np.array([1.0, 2.0, 0.0, 1.0])
    ndc = clip[:2] / clip[3]
    assert np.allclose(v.project(p)[0], [W / 2 * (1 + ndc[0]), H / 2 * (1 - ndc[1])])
    assert np.isclose(v.znear, n)


def ball_rig(frames=(1, 13, 25, 37, 49)):
    fx = bez("location", 0, frames, [0, 2, 4, 6, 8])
    fz = bez("location", 2, frames, [0, 3, 0.5, 2.5, 0])
    return Rig([RigNode("Ball", fcurves=[fx, fz])], FPS)


def take_of(rig, target, view, mapping, rate=120.0, f0=1, f1=49):
    """Retime each F-curve by hand (``mapping`` of frames) and sample the result at ``rate`` Hz."""
    nodes = []
    for nd in rig.nodes:
        new = [retimed_fcurve(fc, mapping(fc.co[:, 0]), rig.fps)[0] for fc in nd.fcurves]
        nodes.append(RigNode(**{**nd.__dict__, "fcurves": new}))
    hand = Rig(nodes, rig.fps)
    T = np.arange(mapping(np.array([f0]))[0] / FPS, mapping(np.array([f1]))[0] / FPS + 1e-9, 1 / rate)
    return T + 7.0, view.project(hand.world_points(target, T * FPS))


def test_retime_rig_recovers_a_hand_retimed_take():
    rig = ball_rig()
    view = camera_view(_camera())
    old, new = [1, 13, 25, 37, 49], [1, 8, 30, 41, 52]
    t, xy = take_of(rig, 0, view, lambda f: np.interp(f, old, new))
    rr = retime_rig(rig, 0, view, t, xy)
    for _i, fc, nfc in rr.fcurves:
        assert np.max(np.abs(nfc.co[:, 0] - new)) < 0.5
        assert np.array_equal(nfc.co[:, 1], fc.co[:, 1])
    assert rr.result.deviation["max_world"] < 1e-9
    assert 0 < rr.confidence <= 1


def test_child_of_moving_parent_pure():
    pre = np.eye(4)
    pre[:3, 3] = [0.5, 0, -0.25]
    parent = RigNode("Parent", rotation_euler=(0, 0, 0.4), fcurves=[bez("location", 0, [1, 25, 49], [0, 1, 3]),
                                                                    bez("location", 2, [1, 25, 49], [0, 2, 0])])
    child = RigNode("Child", parent=0, pre=pre, fcurves=[bez("location", 0, [1, 13, 25, 37, 49], [0, 1, 2, 3, 4]),
                                                          bez("location", 2, [1, 13, 25, 37, 49], [0, 1, -1, 1, 0])])
    rig = Rig([parent, child], FPS)
    view = camera_view(_camera())
    m = lambda f: np.interp(f, [1, 25, 49], [1, 33, 49])  # noqa: E731  (13 and 37 follow: they are not knots)
    t, xy = take_of(rig, 1, view, m)
    rr = retime_rig(rig, 1, view, t, xy)
    for _i, fc, nfc in rr.fcurves:
        assert np.max(np.abs(nfc.co[:, 0] - m(fc.co[:, 0]))) < 0.5, fc.label
    assert rr.result.deviation["max_world"] < 1e-9


# ----------------------------------------------------------------------------- perform session
def _session(tmp_path=None, speed=1.0):
    rig = ball_rig()
    cam = _camera()
    view = camera_view(cam)
    # the camera frame drawn at half size, 100 px in from the region's bottom-left corner
    pm = PixelMap(100, 50, 320, 180, 640, 360)
    return rig, view, pm, PerformSession(rig, 0, view, pm, playback_speed=speed)


def _events(ses, rig, view, pm, speed=1.0, start=1000.0):
    old, new = [1, 13, 25, 37, 49], [1, 8, 30, 41, 52]
    t, xy = take_of(rig, 0, view, lambda f: np.interp(f, old, new), rate=90.0)
    t = (t - t[0]) / speed + start  # the performer's clock runs 1/speed as long
    reg = pm.to_region(xy)
    ses.press(t[0], *reg[0])
    for ti, (x, y) in zip(t[1:-1], reg[1:-1]):
        ses.move(ti, x, y)
    ses.release(t[-1], *reg[-1])
    return new


def test_pixel_map_round_trip():
    pm = PixelMap(100, 50, 320, 180, 640, 360)
    xy = np.array([[0, 0], [640, 360], [10.5, 300.25]])
    back = np.array([pm.to_view(x, y) for x, y in pm.to_region(xy)])
    assert np.allclose(back, xy)
    assert pm.to_view(100, 230) == (0.0, 0.0)  # top-left of the frame (Blender's region y is up)


@pytest.mark.parametrize("speed", [1.0, 0.5])
def test_session_with_synthetic_events_matches_and_saves_a_take(tmp_path, speed):
    from perftime.blender.run import load_take

    rig, view, pm, ses = _session(speed=speed)
    assert ses.overlay()["status"].startswith("perftime: trace")
    new = _events(ses, rig, view, pm, speed)
    assert ses.state == "done" and ses.error is None, ses.error
    for _i, _fc, nfc in ses.result.fcurves:
        assert np.max(np.abs(nfc.co[:, 0] - new)) < 0.5
    ov = ses.overlay()
    assert len(ov["keys"]) == 5 and [k for k, _p in ov["keys"]] == [1, 2, 3, 4, 5]
    assert len(ov["links"]) == len(ses.result.result.correspondence.pairs)
    assert ov["stroke"].shape == (len(ses.samples), 2) and "confidence" in ov["status"]
    # saved as a native recording that the command line's loader reads back to the same take
    path = ses.save(tmp_path / "shot.takes", target="Ball")
    assert path.name == "take-001.perf" and next_take_path(path.parent).name == "take-002.perf"
    take = load_take(path)
    t, xy = ses.take_arrays()
    assert np.array_equal(take.t, t) and np.array_equal(take.xy, xy)
    assert take.viewport == (640, 360) and take.view == "Cam"
    again = retime_rig(rig, 0, view, take.t, take.xy)
    assert np.array_equal(again.result.warp.new, ses.result.result.warp.new)


def test_session_escape_and_bad_strokes():
    rig, view, pm, ses = _session()
    ses.press(0.0, 200, 100)
    ses.release(0.01, 200, 100)  # a click, not a stroke
    assert ses.result is None and ses.error
    assert ses.overlay()["status"].startswith("perftime: ")
    ses.cancel()
    assert ses.state == "cancelled"
    ses.press(1.0, 10, 10)
    assert ses.samples == [] or ses.state == "cancelled"
    with pytest.raises(ValueError, match="playback_speed"):
        PerformSession(rig, 0, view, pm, playback_speed=2.0)


def test_takes_dir_beside_the_blend():
    assert str(takes_dir("/a/b/shot.blend")) == "/a/b/shot.takes"


def test_command_line_retimes_the_exported_scene_the_same(tmp_path):
    """The take and the scene saved beside it give the same key times through ``perftime retime``."""
    rig, view, pm, ses = _session()
    _events(ses, rig, view, pm)
    path = ses.save(tmp_path / "shot.takes", target="Ball")
    assert ses.scene_file is not None and ses.scene_file.exists(), ses.scene_note
    out = tmp_path / "out.perftime.json"
    report = tmp_path / "report.json"
    r = subprocess.run([sys.executable, "-m", "perftime", "retime", str(ses.scene_file), str(path), "--target",
                        "Ball", "-o", str(out), "--report", str(report), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    keys = json.loads(report.read_text())["keys"]
    cli = sorted({round(k["new"] * FPS, 6) for k in keys})
    mine = sorted({round(float(f), 6) for _i, _fc, nfc in ses.result.fcurves for f in nfc.co[:, 0]})
    assert np.allclose(cli, mine, atol=1e-6)


def test_rig_to_scene_refuses_what_it_cannot_hold():
    rig = Rig([RigNode("Spinner", rotation_mode="XYZ", fcurves=[bez("rotation_euler", 2, [1, 20], [0, 3])])], FPS)
    with pytest.raises(RigError, match="Euler|XYZ"):
        rig_to_scene(rig, 0)
    scene, name = rig_to_scene(ball_rig(), 0, camera_view(_camera()))
    assert name == "Ball" and scene.cameras[0].type == "perspective"


# ----------------------------------------------------------------------------- packaging
def test_import_without_blender():
    code = "import sys, perftime.blender, perftime.blender.model, perftime.blender.perform; print('bpy' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_build_writes_an_installable_extension_zip(tmp_path):
    r = subprocess.run([sys.executable, "-m", "perftime.blender", "build", "-o", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (z,) = tmp_path.glob("perftime-*.zip")
    with zipfile.ZipFile(z) as zf:
        names = zf.namelist()
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
        shim = zf.read("__init__.py").decode()
        wheel = next(n for n in names if n.startswith("wheels/perftime-"))
        zf.extract(wheel, tmp_path)
    assert manifest["id"] == "perftime" and manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "5.0.0" and manifest["schema_version"] == "1.0.0"
    assert manifest["wheels"] == [f"./{wheel}"]
    assert "def register" in shim and "def unregister" in shim
    # the bundled wheel alone provides the core and the extension's module
    probe = ("import sys; sys.path.insert(0, sys.argv[1]); import retime.curves, perftime.blender.fcurves, "
             "replay.native, capture.samples; print(retime.curves.__file__)")
    r = subprocess.run([sys.executable, "-c", probe, str(tmp_path / wheel)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().startswith(str(tmp_path / wheel))
    with zipfile.ZipFile(tmp_path / wheel) as wf:
        assert "capture/hid/profiles.json" in wf.namelist()
        assert not any("__pycache__" in n for n in wf.namelist())


#: what the extension's modules may import besides the standard library and the source tree: Blender's own
#: modules, numpy (bundled with Blender), scipy (bundled by the build), numba (optional: the core falls back to
#: numpy without it) and matplotlib (only perftime.blender.draw.render_overlay_png, the screenshot tool's)
BLENDER_SIDE_EXTERNALS = {"bpy", "bpy_extras", "gpu", "gpu_extras", "blf", "mathutils", "numpy", "scipy", "numba",
                          "matplotlib"}


def test_extension_wheel_holds_every_module_the_extension_imports(tmp_path):
    """The bundled wheel holds every module of the tree that the Blender side imports, at the top or in a function.

    (A package added to the tree or moved -- ``scenefiles``, ``atomicio`` -- would otherwise be missing inside
    Blender only, where nothing else provides it.)
    """
    from pathlib import Path

    from perftime.blender.build import bundled_packages, import_closure, write_core_wheel

    root = Path(__file__).resolve().parents[1]
    mods, external = import_closure(root)
    assert {"perftime.blender.operators", "perftime.blender.perform", "retime.retime", "replay.load"} <= mods
    assert "recordings" not in {m.split(".")[0] for m in mods} and "recordings" not in bundled_packages(root)
    assert external - set(sys.stdlib_module_names) <= BLENDER_SIDE_EXTERNALS, sorted(external)
    wheel = write_core_wheel(tmp_path)
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    missing = [m for m in sorted(mods)
               if m.replace(".", "/") + ".py" not in names and m.replace(".", "/") + "/__init__.py" not in names]
    assert not missing, missing


def test_retime_runs_without_numba():
    """Blender bundles numpy but not numba: the extension uses the core's numpy path."""
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "import numpy as np, test_blender_model as T\n"
        "from perftime.blender.model import camera_view, retime_rig\n"
        "rig = T.ball_rig(); view = camera_view(T._camera())\n"
        "old, new = [1, 13, 25, 37, 49], [1, 8, 30, 41, 52]\n"
        "t, xy = T.take_of(rig, 0, view, lambda f: np.interp(f, old, new))\n"
        "for m in ('auto', 'contour', 'hybrid'):\n"
        "    rr = retime_rig(rig, 0, view, t, xy, __import__('retime.retime', fromlist=['x']).RetimeOptions(method=m))\n"
        "    assert max(abs(rr.fcurves[0][2].co[:, 0] - new)) < 0.5, (m, rr.fcurves[0][2].co[:, 0])\n"
        "print('numba' in sys.modules and sys.modules['numba'] is None)\n"
    )
    from pathlib import Path

    r = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "True"


def test_build_lists_platform_wheels(tmp_path):
    from perftime.blender.build import wheel_platforms

    assert wheel_platforms("manylinux_2_27_x86_64.manylinux_2_28_x86_64") == ["linux-x64"]
    assert wheel_platforms("manylinux_2_17_aarch64.manylinux2014_aarch64") == ["linux-arm64"]
    assert wheel_platforms("win_amd64") == ["windows-x64"] and wheel_platforms("macosx_12_0_arm64") == ["macos-arm64"]
    assert wheel_platforms("any") == []
    wheels = tmp_path / "wheels"
    wheels.mkdir()
    for name in ("scipy-1.17.1-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl",
                 "scipy-1.17.1-cp311-cp311-win_amd64.whl"):
        with zipfile.ZipFile(wheels / name, "w") as z:
            z.writestr("scipy/__init__.py", "")
    r = subprocess.run([sys.executable, "-m", "perftime.blender", "build", "-o", str(tmp_path / "dist"),
                        "--wheels", str(wheels)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (z,) = (tmp_path / "dist").glob("*.zip")
    with zipfile.ZipFile(z) as zf:
        m = tomllib.loads(zf.read("blender_manifest.toml").decode())
        assert all(w[2:] in zf.namelist() for w in m["wheels"])
    assert m["platforms"] == ["linux-x64", "windows-x64"] and len(m["wheels"]) == 3
