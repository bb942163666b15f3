"""The wand: driver over rendered video files and a paced simulated camera; calibration; bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")

from capture import open_device  # noqa: E402
from capture.wand.device import FLAG_WAND_FOUND, FLAG_WAND_LOST, WandDevice  # noqa: E402
from capture.errors import CaptureError  # noqa: E402
from capture.samples import FLAG_VALID  # noqa: E402
from capture.wand.calibration import Board, BoardDetector, calibrate  # noqa: E402
from capture.wand.camera import CameraModel, load_calibration, save_calibration  # noqa: E402
from capture.wand.errors import CalibrationFileError, MarkerNeverSeenError, VideoSourceError  # noqa: E402
from capture.wand.sim import SimulatedCapture, Trajectory, WandScene, default_camera, render_board_views, write_video  # noqa: E402
from perftime.cli import main  # noqa: E402

CAM = default_camera()


def _drain(dev) -> np.ndarray:
    import time

    out = []
    while not dev.ended:
        out.append(dev.read())
        if dev.live:
            time.sleep(0.002)  # as a recording loop does; do not starve the capture thread
    return np.concatenate(out)


def _scene(marker: str = "aruco", n: int = 40, **kw) -> WandScene:
    size = 0.08 if marker == "aruco" else 0.07
    traj = Trajectory.lissajous(centre=(0.0, 0.0, 0.9), amplitude=(0.2, 0.12, 0.1))
    return WandScene(CAM, marker=marker, size=size, trajectory=traj, n_frames=n, **kw)


@pytest.fixture(scope="module")
def calib_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("calib") / "cam.yaml"
    save_calibration(p, CAM)
    return p


@pytest.mark.parametrize("ext", [".avi", ".mp4"])
def test_video_file_path_2d(tmp_path: Path, ext: str, calib_file: Path) -> None:
    sc = _scene(hidden=[(0.4, 0.6)])
    path = write_video(sc, tmp_path / f"take{ext}")
    dev = open_device(f"wand://{path}?marker=aruco&id=7&calib={calib_file}")
    assert dev.info.units == "pixels" and dev.info.dims == 2 and dev.info.timestamp_source == "device"
    s = _drain(dev)
    assert s.shape[0] == sc.n_frames
    assert np.allclose(s["t"], np.arange(sc.n_frames) / sc.fps, atol=1e-6)  # the file's own timestamps
    truth = [sc.truth(i) for i in range(sc.n_frames)]
    valid = (s["flags"] & FLAG_VALID) > 0
    assert np.array_equal(valid, [g["visible"] for g in truth])
    assert np.all(np.isnan(s["x"][~valid]))  # never invented
    err = np.hypot(s["x"] - [g["px"][0] for g in truth], s["y"] - [g["px"][1] for g in truth])[valid]
    assert np.sqrt(np.mean(err**2)) < 0.5  # compressed video: a little worse than sharp frames
    lost = np.flatnonzero(s["flags"] & FLAG_WAND_LOST)
    found = np.flatnonzero(s["flags"] & FLAG_WAND_FOUND)
    assert len(lost) == 1 and len(found) == 2 and found[0] == 0 and found[1] > lost[0]
    st = dev.frame_stats()
    assert st["frames"] == sc.n_frames and st["lost_events"] == 1 and st["dropped"] == 0
    assert st["achieved_fps"] == pytest.approx(sc.fps, rel=1e-3)
    dev.close()


def test_video_file_path_3d_ball_in_metres(tmp_path: Path, calib_file: Path) -> None:
    sc = _scene("ball", n=20)
    path = write_video(sc, tmp_path / "ball.mkv")  # FFV1: lossless
    dev = open_device(f"wand://{path}?marker=blob&color=orange&size=0.07&calib={calib_file}&mode=3d")
    assert dev.info.units == "metres" and dev.info.dims == 3 and "camera frame" in dev.info.extra["frame"]
    s = _drain(dev)
    truth = np.array([sc.truth(i)["xyz"] for i in range(sc.n_frames)])
    got = np.column_stack([s["x"], s["y"], s["z"]])
    rel = np.linalg.norm(got - truth, axis=1) / np.linalg.norm(truth, axis=1)
    assert rel.max() < 0.01


def test_simulated_camera_live_path_timing_and_drops() -> None:
    sc = _scene(n=45)
    drop = [20, 21, 22, 35]  # (the first 10 frames go to settling the exposure)
    cap = SimulatedCapture(sc.frames(), sc.fps, realtime=True, drop=drop, latency=0.02)  # pre-rendered: delivery is quick
    dev = WandDevice("wand:(sim camera)", capture=cap, live=True, marker="aruco", id=7)
    dev.open()
    s = _drain(dev)
    dev.close()
    st = dev.frame_stats()
    assert st["latency_source"] == "driver timestamps"
    assert st["latency_s"] == pytest.approx(0.02, abs=0.015)
    assert st["dropped"] >= len(drop) and st["dropped"] <= len(drop) + 3
    assert dev.info.timestamp_source == "host"
    # stamped with the capture (exposure) time: intervals are whole frame periods
    k = np.diff(s["t"]) * sc.fps
    assert np.allclose(k, np.round(k), atol=0.05)
    assert np.all(s["flags"] & FLAG_VALID)


def test_configured_latency_is_subtracted() -> None:
    sc = _scene(n=10)
    cap = SimulatedCapture(sc.frames(), sc.fps, realtime=True)
    dev = WandDevice("wand:(sim)", capture=cap, live=True, latency=0.05, exposure=0)
    clock_before = dev.clock.now()
    dev.open()
    s = _drain(dev)
    dev.close()
    assert dev.frame_stats()["latency_source"] == "configured"
    assert s["t"][0] >= clock_before - 0.06 and np.isnan(s["device_t"]).all()


def test_file_realtime_pacing() -> None:
    import time

    dev = open_device("wand://sim?frames=12&marker=aruco&realtime=1")
    t0 = time.monotonic()
    s = _drain(dev)
    took = time.monotonic() - t0
    assert s.shape[0] == 12 and took >= 11 / 30 - 0.02
    assert np.allclose(np.diff(s["t"]), 1 / 30, atol=1e-6)


def test_wand_sim_url_and_smoothing_info() -> None:
    dev = open_device("wand://sim?frames=20&marker=aruco&id=7&smooth=5&size=0.08&mode=3d")
    assert dev.info.extra["smoothing_frames"] == 5
    assert dev.info.extra["smoothing_lag_s"] == pytest.approx(2 / 30)
    s = _drain(dev)
    assert s.shape[0] == 20 and np.all(np.diff(s["t"]) >= 0)


def test_bad_inputs_give_one_clear_error(tmp_path: Path, calib_file: Path) -> None:
    junk = tmp_path / "junk.mp4"
    junk.write_text("not a video\n")
    with pytest.raises(VideoSourceError, match="cannot be decoded|no frame"):
        open_device(f"wand://{junk}")
    with pytest.raises(VideoSourceError, match="does not exist"):
        open_device(f"wand://{tmp_path}/missing.mp4")
    with pytest.raises(CaptureError, match="size="):
        open_device("wand://sim?mode=3d")
    with pytest.raises(CaptureError, match="calib="):
        WandDevice("wand:", source=str(write_video(_scene(n=3), tmp_path / "a.avi")), mode="3d", size=0.08).open()
    with pytest.raises(CaptureError, match="camera index"):
        open_device("wand://front")
    with pytest.raises(CaptureError, match="unknown ArUco dictionary"):
        open_device("wand://sim?dict=9X9_1")


def test_camera_that_cannot_be_opened() -> None:
    with pytest.raises(VideoSourceError, match="camera 97 cannot be opened"):
        open_device("wand://97")


def test_marker_never_seen(tmp_path: Path) -> None:
    path = write_video(_scene(n=8, hidden=[(0, 10)]), tmp_path / "empty.avi")
    dev = open_device(f"wand://{path}?marker=aruco")
    with pytest.raises(MarkerNeverSeenError, match="never seen"):
        _drain(dev)


def test_calibration_file_round_trip_and_missing_keys(tmp_path: Path) -> None:
    p = tmp_path / "c.yaml"
    cam = CameraModel(CAM.K, CAM.dist, CAM.size, 0.12, {"board": "chessboard"})
    save_calibration(p, cam)
    back = load_calibration(p)
    assert np.allclose(back.K, cam.K) and np.allclose(back.dist, cam.dist) and back.size == cam.size and back.rms == pytest.approx(0.12)
    assert back.scaled_to((1280, 960)).fx == pytest.approx(2 * cam.fx)
    with pytest.raises(CalibrationFileError, match="aspect"):
        back.scaled_to((640, 360))
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n")
    with pytest.raises(CalibrationFileError, match="camera_matrix"):
        load_calibration(bad)
    fs = cv2.FileStorage(str(bad), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", CAM.K)
    fs.write("image_width", 640)
    fs.write("image_height", 480)
    fs.release()
    with pytest.raises(CalibrationFileError, match="distortion_coefficients"):
        load_calibration(bad)
    with pytest.raises(CalibrationFileError, match="does not exist"):
        load_calibration(tmp_path / "nope.yaml")
    garbage = tmp_path / "g.yaml"
    garbage.write_text("{{{ not yaml")
    with pytest.raises(CalibrationFileError):
        load_calibration(garbage)


@pytest.mark.parametrize("kind", ["chessboard", "charuco"])
def test_calibration_from_rendered_boards_recovers_focal_length(kind: str) -> None:
    views = render_board_views(CAM, kind, 10, 7, 0.03, n_views=14, seed=3)
    det = BoardDetector(Board(kind, 10, 7, 0.03))
    found = [v for v in (det.detect(im) for im in views) if v is not None]
    assert len(found) >= 12
    cam = calibrate(found, CAM.size)
    assert abs(cam.fx / CAM.fx - 1) < 0.005 and abs(cam.fy / CAM.fy - 1) < 0.005
    assert cam.rms < 0.3


def test_perftime_calibrate_command(tmp_path: Path, capsys) -> None:
    folder = tmp_path / "shots"
    folder.mkdir()
    for i, im in enumerate(render_board_views(CAM, "chessboard", 10, 7, 0.03, n_views=10, seed=5)):
        cv2.imwrite(str(folder / f"v{i:02d}.png"), im)
    (folder / "broken.png").write_bytes(b"nope")
    out = tmp_path / "cam.yaml"
    rc = main(["calibrate", "--images", str(folder), "--square", "0.03", "-o", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "reprojection error" in text
    assert abs(load_calibration(out).fx / CAM.fx - 1) < 0.005
    assert main(["calibrate", "--images", str(folder), "-o", str(out)]) == 2  # exists, no --force
    empty = tmp_path / "none"
    empty.mkdir()
    assert main(["calibrate", "--images", str(empty), "-o", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err
    assert "no images" in err


def test_perftime_calibrate_live_from_a_simulated_camera(tmp_path: Path, monkeypatch, capsys) -> None:
    views = [cv2.cvtColor(v, cv2.COLOR_GRAY2BGR) for v in render_board_views(CAM, "charuco", 10, 7, 0.03, n_views=8, seed=9)]
    opened = []

    def fake_capture(index: int) -> SimulatedCapture:
        opened.append(index)
        return SimulatedCapture(views, 30.0, loop=True)

    monkeypatch.setattr(cv2, "VideoCapture", fake_capture)
    out = tmp_path / "live.yaml"
    rc = main(["calibrate", "--camera", "2", "--board", "charuco", "--square", "0.03", "--views", "8", "--interval", "0", "-o", str(out)])
    assert rc == 0 and opened == [2]
    assert "reprojection error" in capsys.readouterr().out
    assert abs(load_calibration(out).fx / CAM.fx - 1) < 0.01


def test_perftime_record_of_a_bad_video_is_one_line(tmp_path: Path, capsys) -> None:
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"\x00" * 100)
    rc = main(["record", f"wand://{junk}", "-o", str(tmp_path / "t.perf")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "cannot be decoded" in err[0]


@pytest.mark.hardware
def test_real_camera_delivers_frames() -> None:
    dev = open_device("wand://0?marker=aruco")
    import time

    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < 2.0:
        n += dev.read().shape[0]
        time.sleep(0.01)
    dev.close()
    assert n > 10 and math.isfinite(dev.frame_stats()["achieved_fps"])
