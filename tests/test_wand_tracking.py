"""The wand's trackers over rendered frames: accuracy in 2D and 3D, gates, lost/found, smoothing."""

from __future__ import annotations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from capture.wand.sim import Trajectory, WandScene, default_camera  # noqa: E402
from capture.wand.tracking import ArucoTracker, BlobTracker, WindowSmoother, ball_from_blob, square_centre  # noqa: E402

CAM = default_camera()


def _run(scene: WandScene, tracker) -> tuple[list, list]:
    obs, truth = [], []
    for i in range(scene.n_frames):
        obs.append(tracker.track(scene.render(i)))
        truth.append(scene.truth(i))
    return obs, truth


def _scene(marker: str, z: float, n: int = 24, **kw) -> WandScene:
    size = 0.08 if marker == "aruco" else 0.07
    traj = Trajectory.lissajous(centre=(0.0, 0.0, z), amplitude=(0.25 * z, 0.15 * z, 0.05))
    return WandScene(CAM, marker=marker, size=size, trajectory=traj, n_frames=n, seed=int(z * 10), **kw)


@pytest.mark.parametrize("marker", ["aruco", "ball"])
def test_2d_error_below_0_3_px_rms_on_sharp_frames(marker: str) -> None:
    errs = []
    for z in (0.6, 1.2):
        sc = _scene(marker, z)
        tr = ArucoTracker("4X4_50", 7, camera=CAM) if marker == "aruco" else BlobTracker("orange", camera=CAM)
        obs, truth = _run(sc, tr)
        assert all(o.found for o in obs)
        errs += [np.linalg.norm(o.px - g["px"]) for o, g in zip(obs, truth)]
    rms = float(np.sqrt(np.mean(np.square(errs))))
    assert rms < 0.3, rms


def test_2d_without_intrinsics_is_the_quad_centre() -> None:
    traj = Trajectory.lissajous(centre=(0.0, 0.0, 0.8), amplitude=(0.2, 0.12, 0.05))
    sc_nodist = WandScene(default_camera(distortion=False), marker="aruco", size=0.08, trajectory=traj, n_frames=10)
    obs, truth = _run(sc_nodist, ArucoTracker("4X4_50", 7))
    err = [np.linalg.norm(o.px - g["px"]) for o, g in zip(obs, truth)]
    assert np.sqrt(np.mean(np.square(err))) < 0.3


@pytest.mark.parametrize("marker", ["aruco", "ball"])
@pytest.mark.parametrize("z", [0.5, 1.0, 1.5])
def test_3d_error_below_1_percent_of_distance(marker: str, z: float) -> None:
    sc = _scene(marker, z, n=16)
    if marker == "aruco":
        tr = ArucoTracker("4X4_50", 7, camera=CAM, size=sc.size)
    else:
        tr = BlobTracker("orange", camera=CAM, size=sc.size)
    obs, truth = _run(sc, tr)
    rel = [np.linalg.norm(o.xyz - g["xyz"]) / np.linalg.norm(g["xyz"]) for o, g in zip(obs, truth)]
    assert all(o.found for o in obs)
    assert max(rel) < 0.01, (max(rel), float(np.mean(rel)))


def test_3d_bright_ball_and_blurred_noisy_frames_stay_close() -> None:
    sc = _scene("ball", 1.0, n=12, emissive=True, color=(245, 245, 240), noise=4.0, blur=0.8, lighting=0.15)
    obs, truth = _run(sc, BlobTracker("bright", camera=CAM, size=sc.size))
    rel = [np.linalg.norm(o.xyz - g["xyz"]) / np.linalg.norm(g["xyz"]) for o, g in zip(obs, truth)]
    assert max(rel) < 0.02


def test_motion_blur_and_lighting_change_still_tracked() -> None:
    sc = _scene("aruco", 0.8, n=12, exposure=1 / 120, blur_steps=4, lighting=0.25, noise=3.0)
    obs, truth = _run(sc, ArucoTracker("4X4_50", 7, camera=CAM))
    assert sum(o.found for o in obs) >= 11
    err = [np.linalg.norm(o.px - g["px"]) for o, g in zip(obs, truth) if o.found]
    assert np.sqrt(np.mean(np.square(err))) < 1.0


def test_lost_and_found_with_the_search_window() -> None:
    sc = _scene("aruco", 0.9, n=30, hidden=[(0.3, 0.5)])
    tr = ArucoTracker("4X4_50", 7, camera=CAM)
    obs, truth = _run(sc, tr)
    for o, g in zip(obs, truth):
        assert o.found == g["visible"]
        if not o.found:
            assert np.all(np.isnan(o.px)) and o.reason == "not seen"
    # once locked, frames are found in the window; after the gap the full frame finds it again
    vis = [i for i, g in enumerate(truth) if g["visible"]]
    assert obs[vis[1]].searched == "window"
    first_back = next(i for i in range(10, 30) if truth[i]["visible"] and not truth[i - 1]["visible"])
    assert obs[first_back].found


def test_other_marker_ids_are_ignored() -> None:
    sc = _scene("aruco", 0.8, n=3)
    obs, _ = _run(sc, ArucoTracker("4X4_50", 3))
    assert not any(o.found for o in obs)


def test_blob_shape_gate_rejects_a_square_patch() -> None:
    img = np.full((240, 320, 3), 90, np.uint8)
    img[100:140, 150:190] = (30, 110, 240)
    o = BlobTracker("orange").track(img)
    assert not o.found and o.reason == "shape"
    yy, xx = np.mgrid[0:240, 0:320]
    disc = (xx - 170.3) ** 2 + (yy - 120.6) ** 2 < 20**2
    img2 = np.full((240, 320, 3), 90, np.uint8)
    img2[disc] = (30, 110, 240)
    o2 = BlobTracker("orange").track(img2)
    assert o2.found and abs(o2.px[0] - 170.3) < 0.2 and abs(o2.px[1] - 120.6) < 0.2


def test_blob_cut_by_the_frame_edge_is_not_measured() -> None:
    yy, xx = np.mgrid[0:240, 0:320]
    img = np.full((240, 320, 3), 90, np.uint8)
    img[(xx - 5) ** 2 + (yy - 120) ** 2 < 15**2] = (30, 110, 240)
    o = BlobTracker("orange").track(img)
    assert not o.found and o.reason == "at edge"


def test_size_jump_gate_then_gives_up() -> None:
    def disc(r: float) -> np.ndarray:
        yy, xx = np.mgrid[0:240, 0:320]
        img = np.full((240, 320, 3), 90, np.uint8)
        img[(xx - 160) ** 2 + (yy - 120) ** 2 < r * r] = (30, 110, 240)
        return img

    tr = BlobTracker("orange")
    assert tr.track(disc(10)).found
    bad = tr.track(disc(30))
    assert not bad.found and bad.reason == "size jump"
    results = [tr.track(disc(30)).found for _ in range(4)]
    assert results[-1]  # a real change of size is accepted after a few frames


def test_square_centre_is_the_projective_centre() -> None:
    obj = np.array([[-0.04, 0.04, 0], [0.04, 0.04, 0], [0.04, -0.04, 0], [-0.04, -0.04, 0]])
    rvec, tvec = np.array([2.6, 0.4, 0.3]), np.array([0.2, -0.1, 0.7])
    corners = CAM.project(obj, rvec, tvec)
    centre = CAM.project(np.zeros((1, 3)), rvec, tvec)[0]
    assert np.linalg.norm(square_centre(corners, CAM) - centre) < 1e-6


def test_ball_from_blob_inverts_the_cone_exactly() -> None:
    from capture.wand.camera import CameraModel

    cam = CameraModel.from_fov((640, 480), 70)
    C = np.array([0.35, -0.2, 0.8])
    R = 0.04
    # analytic ellipse of the cone on z=1, then back to pixels
    d = C / np.linalg.norm(C)
    th = np.arccos(d[2])
    al = np.arcsin(R / np.linalg.norm(C))
    A = np.cos(al) ** 2 - np.sin(th) ** 2
    rho = np.sin(th) * np.cos(th) / A
    area_n = np.pi * np.cos(al) * np.sin(al) ** 2 / A**1.5
    phi = np.arctan2(d[1], d[0])
    centre_px = cam.pixel_of_ray(np.array([[rho * np.cos(phi), rho * np.sin(phi)]]))[0]
    xyz, px = ball_from_blob(cam, centre_px, area_n * cam.fx * cam.fy, 2 * R)
    assert np.linalg.norm(xyz - C) < 1e-6
    assert np.linalg.norm(px - cam.project(C.reshape(1, 3))[0]) < 1e-6


def test_smoother_adds_no_timing_bias_and_reports_its_lag() -> None:
    sm = WindowSmoother(5)
    assert sm.lag_frames == 2.0
    out = [sm.push(i / 30, np.array([3.0 * i / 30, 1.0]), True) for i in range(20)]
    for t, p in out:
        assert p[0] == pytest.approx(3.0 * t)  # on the line at its stamped time
    ts = [t for t, _ in out]
    assert np.all(np.diff(ts) > 0)
    t, p = sm.push(1.0, np.array([np.nan, np.nan]), False)
    assert t == 1.0 and np.isnan(p[0])
    assert sm.push(1.1, np.array([5.0, 5.0]), True)[0] == 1.1  # restarted after the gap
