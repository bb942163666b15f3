"""3-D takes (issue 6, "3D performances"): projected into the view, or matched against the world path in 3-D."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from perftime.cli import main
from retime.camera import preset_view
from retime.contour import procrustes_nd
from retime.curves import Curve, Interp
from retime.errors import PerformanceError
from retime.retime import RetimeOptions, retime_animation
from retime.performance import Performance
from retime.scene import Animation, Channel, Node, Scene, Target
from retime.take3d import plane_projection, resolve_mode

DURATION = 3.5  # seconds of performance
HZ = 60.0


# --------------------------------------------------------------------------- scenes and takes
def helix(axis: str = "y", turns: float = 2.0) -> tuple[Scene, Target, np.ndarray]:
    """A helix keyed every 45 degrees; its axis along world ``axis`` (``y``: up the front view)."""
    n = int(turns * 8) + 1
    a = np.linspace(0, 2 * np.pi * turns, n)
    P = np.column_stack([np.cos(a), np.sin(a), np.linspace(0, turns, n)])
    if axis == "y":
        P = P[:, [0, 2, 1]]
    t = np.linspace(0, 4.0, n)
    c = Curve.from_keys(t, P, Interp.BEZIER)
    return Scene(nodes=[Node("Ball")], animations=[Animation("a", [Channel(0, "translation", c)])]), Target(0), t


def bounce3d() -> tuple[Scene, Target, np.ndarray]:
    """A ball bouncing left to right in the front view, drifting a little in depth."""
    heights = [2.0]
    h = 2.0
    for _ in range(4):
        h *= 0.7
        heights += [0.0, h]
    n = len(heights)
    x = np.linspace(-3, 3, n)
    vals = np.column_stack([x, np.array(heights) + 0.25, 0.4 * np.sin(1.3 * x)])
    t = np.arange(n) * 0.5
    c = Curve.from_keys(t, vals, Interp.BEZIER)
    return Scene(nodes=[Node("Ball")], animations=[Animation("bounce", [Channel(0, "translation", c)])]), Target(0), t


def _timing(c: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """The performed timing: new fraction of the take ``hu`` at old fraction ``uu`` of the animation."""
    uu = np.linspace(0, 1, 2001)
    return uu, uu + c * np.sin(2 * np.pi * uu) / (2 * np.pi)


def facing_rotation(rng: np.random.Generator, tilt_deg: float = 25.0) -> np.ndarray:
    """World -> camera for a performer who faces the camera and acts the front view out as they see it.

    The performer's (right, down, forward) is the front view's (x, −y, −z); the camera facing them sees
    their right as its −x and their forward as its −z.  Then any roll about the line of sight and a tilt.
    """
    base = np.diag([-1.0, -1.0, 1.0])
    roll = Rotation.from_rotvec([0, 0, rng.uniform(-np.pi, np.pi)]).as_matrix()
    ax = rng.normal(size=3)
    ax[2] = 0
    ax /= np.linalg.norm(ax)
    tilt = Rotation.from_rotvec(ax * np.radians(rng.uniform(0, tilt_deg))).as_matrix()
    return tilt @ roll @ base


def make_take(scene: Scene, target: Target, keys: np.ndarray, rng: np.random.Generator, *, facing: bool,
              mirror: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 3-D take of the path at the timing of :func:`_timing`, in a camera frame.

    Returns (times (n,) s, positions (n, 3) m in the camera frame, expected new key times (k,) s).
    """
    anim = scene.animations[0]
    uu, hu = _timing()
    tau = np.arange(0, DURATION + 1e-9, 1 / HZ)
    W = scene.world_points(target, keys[0] + np.interp(tau / DURATION, hu, uu) * (keys[-1] - keys[0]), anim)
    R = facing_rotation(rng) if facing else Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
    s = rng.uniform(0.3, 3.0)
    cam = s * W @ R.T + rng.normal(0, 1, 3) * 0.5 + np.array([0, 0, 4.0])
    size = float(np.linalg.norm(np.ptp(cam, axis=0)))
    cam = cam + rng.normal(0, 0.002 * size, cam.shape)
    if mirror:
        cam[:, 0] *= -1
    expected = keys[0] + np.interp((keys - keys[0]) / (keys[-1] - keys[0]), uu, hu) * DURATION
    return tau + 12.0, cam, expected


def retime3d(scene, target, tau, cam, mode: str):
    vf = lambda w: preset_view("front", w, 1280, 720)  # noqa: E731
    return retime_animation(scene, scene.animations[0], target, Performance(tau, cam[:, :2], z=cam[:, 2]),
                            RetimeOptions(take3d=mode), view_factory=vf)


def key_errors(res, expected: np.ndarray) -> np.ndarray:
    """|new − expected| of every key, as a fraction of the take's duration."""
    new = np.array([k.new for k in res.keys])
    return np.abs(new - expected) / DURATION


# --------------------------------------------------------------------------- geometry
def test_procrustes_nd_recovers_a_similarity_and_never_reflects():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(50, 3))
    R = Rotation.random(random_state=7).as_matrix()
    b = 2.5 * a @ R.T + np.array([1.0, -2.0, 0.5])
    tr = procrustes_nd(a, b)
    assert np.allclose(tr.R, R, atol=1e-10) and tr.scale == pytest.approx(2.5) and np.allclose(tr(a), b)
    # a mirror image cannot be reached: the best proper rotation leaves a residual
    m = b * np.array([-1.0, 1.0, 1.0])
    tr = procrustes_nd(a, m)
    assert np.linalg.det(tr.R) == pytest.approx(1.0)
    assert np.sqrt(np.mean(np.sum((tr(a) - m) ** 2, axis=1))) > 0.3 * np.std(m)


def test_plane_projection_is_the_performers_view_not_the_cameras():
    # a take in a plane facing the camera: the performer's right is the camera's −x, down is +y
    rng = np.random.default_rng(0)
    uv = rng.normal(size=(200, 2)) * np.array([0.3, 0.1])
    xyz = np.column_stack([uv, 2.0 + 0.001 * rng.normal(size=200)])
    proj = plane_projection(xyz, 500.0, np.array([640.0, 360.0]))
    assert np.allclose(proj.axes, [[-1, 0, 0], [0, 1, 0]], atol=1e-2)
    assert np.linalg.det(np.vstack([proj.axes, proj.normal])) == pytest.approx(1.0)
    sk = proj(xyz)
    assert np.corrcoef(sk[:, 0], -xyz[:, 0])[0, 1] > 0.999 and np.corrcoef(sk[:, 1], xyz[:, 1])[0, 1] > 0.999
    assert np.linalg.norm(np.ptp(sk, axis=0)) == pytest.approx(500.0)
    # tilted away by 60 degrees about the vertical: still unmirrored (same turning sense as the take itself)
    R = Rotation.from_rotvec([0, np.radians(60), 0]).as_matrix()
    t = np.linspace(0, 2 * np.pi, 100)
    circle = np.column_stack([np.cos(t), np.sin(t), np.zeros_like(t)]) * 0.2  # clockwise in the camera image
    proj = plane_projection(circle @ R.T + [0, 0, 2.0], 300.0, np.zeros(2))
    sk = proj(circle @ R.T + [0, 0, 2.0])
    area = 0.5 * np.sum(sk[:-1, 0] * sk[1:, 1] - sk[1:, 0] * sk[:-1, 1])
    # the camera image turns one way, the performer (and the sketch) see it turn the other
    assert area < 0


def test_modes_resolve_from_the_depth():
    z = np.full(100, 1.5)
    assert resolve_mode("auto", z) == "match3d"
    assert resolve_mode("auto", None) == "ignore"
    assert resolve_mode("auto", np.full(100, np.nan)) == "ignore"
    z[:5] = np.nan  # 95 % with depth is not a 3-D take
    assert resolve_mode("auto", z) == "ignore"
    with pytest.raises(PerformanceError, match="needs a 3-D take"):
        resolve_mode("project", z)
    with pytest.raises(PerformanceError, match="expected one of"):
        resolve_mode("sideways", z)


# --------------------------------------------------------------------------- retiming
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("mode", ["project", "match3d"])
def test_a_nearly_flat_path_is_retimed_both_ways(mode, seed):
    scene, target, keys = bounce3d()
    tau, cam, expected = make_take(scene, target, keys, np.random.default_rng(seed), facing=True)
    res = retime3d(scene, target, tau, cam, mode)
    err = key_errors(res, expected)
    assert np.median(err) <= 0.01 and err.max() <= 0.02, err
    assert res.correspondence.confidence > 0.9
    assert any(n.startswith(f"take3d: {mode}") for n in res.notes)
    assert res.deviation["relative"] < 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_match3d_recovers_the_timing_from_any_camera_frame(seed):
    # full random rotation (the performer anywhere, the path seen from any side), scale 0.3-3, offset, noise
    scene, target, keys = helix("z")
    tau, cam, expected = make_take(scene, target, keys, np.random.default_rng(10 + seed), facing=False)
    res = retime3d(scene, target, tau, cam, "auto")  # auto: a take with depth is matched in 3-D
    assert res.correspondence.method == "match3d"
    err = key_errors(res, expected)
    assert np.median(err) <= 0.005 and err.max() <= 0.02, err
    tr = res.correspondence.transform
    assert np.linalg.det(tr.R) == pytest.approx(1.0)
    assert 1 / 3.0 <= tr.scale <= 1 / 0.3  # take metres -> scene units undoes the scale the take was made at


def test_a_path_folding_in_depth_needs_match3d():
    # a helix standing up in the front view: on screen a wave, in space a spiral; a take of the spiral
    # flattened onto its own best plane is not the wave the view shows, matched in 3-D it is the path
    scene, target, keys = helix("y")
    tau, cam, expected = make_take(scene, target, keys, np.random.default_rng(1), facing=True)
    proj = retime3d(scene, target, tau, cam, "project")
    m3 = retime3d(scene, target, tau, cam, "match3d")
    e_p, e_m = np.median(key_errors(proj, expected)), np.median(key_errors(m3, expected))
    assert e_m <= 0.003 and m3.correspondence.confidence > 0.9
    assert e_p > 0.03 and e_p > 10 * e_m
    assert proj.correspondence.confidence < 0.5  # and it says so
    assert any("far from flat" in n for n in proj.notes)


def test_mirrored_takes_are_not_matches():
    # a helix is chiral: its mirror image is a helix of the other hand, no rotation takes one onto the other
    scene, target, keys = helix("z")
    tau, cam, _ = make_take(scene, target, keys, np.random.default_rng(10), facing=False)
    good = retime3d(scene, target, tau, cam, "match3d")
    cam_m = cam * np.array([-1.0, 1.0, 1.0])
    bad = retime3d(scene, target, tau, cam_m, "match3d")
    assert good.correspondence.confidence > 0.9
    assert bad.correspondence.confidence < 0.3
    assert np.linalg.det(bad.correspondence.transform.R) == pytest.approx(1.0)
    assert any("far from the path" in n for n in bad.correspondence.notes)
    # projected: the sketch of a mirrored take is mirrored, and the 2-D similarity does not reflect either
    scene, target, keys = bounce3d()
    tau, cam, expected = make_take(scene, target, keys, np.random.default_rng(0), facing=True, mirror=True)
    bad = retime3d(scene, target, tau, cam, "project")
    assert bad.correspondence.confidence < 0.5
    assert np.median(key_errors(bad, expected)) > 0.05


def test_ignore_and_a_take_without_depth_keep_the_2d_result():
    scene, target, keys = bounce3d()
    tau, cam, _ = make_take(scene, target, keys, np.random.default_rng(0), facing=True)
    xy = cam[:, :2] * 300 + 600  # some pixels
    vf = lambda w: preset_view("front", w, 1280, 720)  # noqa: E731
    anim = scene.animations[0]
    plain = retime_animation(scene, anim, target, Performance(tau, xy), RetimeOptions(), view_factory=vf)
    nan_z = retime_animation(scene, anim, target, Performance(tau, xy, z=np.full(len(tau), np.nan)),
                             RetimeOptions(), view_factory=vf)
    ign = retime_animation(scene, anim, target, Performance(tau, xy, z=cam[:, 2]),
                           RetimeOptions(take3d="ignore"), view_factory=vf)
    for r in (nan_z, ign):
        assert [k.new for k in r.keys] == [k.new for k in plain.keys]
    assert any("take3d: ignore" in n for n in ign.notes)


# --------------------------------------------------------------------------- command line
def _write_csv(path, tau, cam):
    rows = "\n".join(f"{a:.6f},{x:.6f},{y:.6f},{z:.6f}" for a, (x, y, z) in zip(tau, cam))
    path.write_text("t,x,y,z\n" + rows + "\n")


def test_cli_retimes_a_3d_csv(tmp_path, capsys):
    from scenefiles.native import save_native

    scene, target, keys = helix("y")
    save_native(scene, tmp_path / "helix.json")
    tau, cam, expected = make_take(scene, target, keys, np.random.default_rng(1), facing=True)
    _write_csv(tmp_path / "take.csv", tau, cam)
    for mode, tol in (("auto", 0.005), ("match3d", 0.005), ("project", None)):
        rep = tmp_path / f"{mode}.json"
        code = main([str(a) for a in ["retime", tmp_path / "helix.json", tmp_path / "take.csv", "-o",
                                      tmp_path / f"{mode}-out.json", "--take3d", mode, "--report", rep, "-q"]])
        out, err = capsys.readouterr()
        assert code == 0, err
        used = "project" if mode == "project" else "match3d"
        assert f"take3d={used}" in err and f"take3d: {used}" in out
        r = json.loads(rep.read_text())
        assert any(n.startswith(f"take3d: {used}") for n in r["notes"])
        if tol is not None:
            new = np.array([k["new"] for k in r["keys"]])
            assert np.median(np.abs(new - expected) / DURATION) <= tol
    # a 2-D take asked to be matched in 3-D: one clear line, exit 2
    (tmp_path / "flat.csv").write_text("t,x,y\n" + "\n".join(f"{a},{x * 100},{y * 100}" for a, (x, y, _z) in
                                                            zip(tau, cam)) + "\n")
    code = main([str(a) for a in ["retime", tmp_path / "helix.json", tmp_path / "flat.csv", "-o",
                                  tmp_path / "x.json", "--take3d", "match3d"]])
    out, err = capsys.readouterr()
    assert code == 2 and "needs a 3-D take" in err
