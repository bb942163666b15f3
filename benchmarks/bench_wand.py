"""Benchmark: wand tracking speed on 640x480 frames, one core.

Run with::

    python benchmarks/bench_wand.py            # 300 frames per case
    python benchmarks/bench_wand.py --quick    # 60 frames per case

For each tracker (bright blob, colour blob, ArUco in 2D and in 3D) it
renders a take with the simulator (the ball or marker moving over a
textured background, mild noise, lens distortion), then measures:

* tracker: :meth:`track` alone on the decoded frames (frames per second,
  milliseconds per frame);
* device: the whole ``wand:`` driver on the same frames served by a
  :class:`~capture.wand.sim.SimulatedCapture` (transport, stamping,
  sample building, stream statistics), with the tracker's share of its time;
* lost fps: the tracker on frames without the marker (every frame a
  full-frame search: the slow case);
* file: the driver reading the same take from an MJPG ``.avi`` (decode
  included), with the tracker's share.

``cv2.setNumThreads(1)`` keeps OpenCV on one core.  Figures are the best of
``--repeats`` runs (less disturbed by other load on the machine).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import cv2

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from capture.wand.device import WandDevice  # noqa: E402
from capture.wand.sim import SimulatedCapture, Trajectory, WandScene, default_camera, write_video  # noqa: E402
from capture.wand.tracking import ArucoTracker, BlobTracker  # noqa: E402

CASES = {
    "blob (bright)": dict(marker="ball", scene=dict(emissive=True, color=(245, 245, 240)), opts=dict(marker="blob", color="bright")),
    "blob (orange)": dict(marker="ball", scene={}, opts=dict(marker="blob", color="orange")),
    "aruco 2d": dict(marker="aruco", scene={}, opts=dict(marker="aruco", id=7)),
    "aruco 3d": dict(marker="aruco", scene={}, opts=dict(marker="aruco", id=7, mode="3d", size=0.08)),
}


def make_tracker(opts: dict, cam):
    if opts["marker"] == "blob":
        return BlobTracker(opts["color"], camera=cam)
    return ArucoTracker("4X4_50", 7, camera=cam, size=opts.get("size"))


def drain(dev: WandDevice) -> int:
    n = 0
    while not dev.ended:
        n += dev.read().shape[0]
    return n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="60 frames per case instead of 300")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    n = 60 if args.quick else 300
    cam = default_camera((640, 480))
    print(f"OpenCV {cv2.__version__}, cv2.getNumThreads() = {cv2.getNumThreads()}, {n} frames of 640x480 per case\n")
    print(f"{'case':16s} {'tracker fps':>12s} {'ms/frame':>9s} {'device fps':>11s} {'tracker share':>14s} {'file fps':>9s} {'tracker share':>14s} {'lost fps':>10s}")
    tmp = Path(tempfile.mkdtemp(prefix="bench_wand_"))
    for name, case in CASES.items():
        traj = Trajectory.lissajous(centre=(0, 0, 0.9), amplitude=(0.25, 0.15, 0.2), period=n / 30)
        scene = WandScene(cam, marker=case["marker"], size=0.08 if case["marker"] == "aruco" else 0.07, trajectory=traj, n_frames=n, **case["scene"])
        frames = scene.frames()
        best = float("inf")
        for _ in range(args.repeats):
            tr = make_tracker(case["opts"], cam)
            t0 = time.perf_counter()
            found = sum(tr.track(f).found for f in frames)
            best = min(best, time.perf_counter() - t0)
        tracker_fps = n / best
        # marker out of sight: every frame is a full-frame search
        empty = WandScene(cam, marker=case["marker"], n_frames=min(n, 60), hidden=[(0, 1e9)]).frames()
        lost_best = float("inf")
        for _ in range(args.repeats):
            tr = make_tracker(case["opts"], cam)
            t0 = time.perf_counter()
            for f in empty:
                tr.track(f)
            lost_best = min(lost_best, (time.perf_counter() - t0) / len(empty))
        dev_best, dev_share = float("inf"), float("nan")
        for _ in range(args.repeats):
            dev = WandDevice("wand:(bench)", capture=SimulatedCapture(frames, 30.0), camera_model=cam, batch=64, **case["opts"])
            dev.open()
            t0 = time.perf_counter()
            drain(dev)
            el = time.perf_counter() - t0
            dev.close()
            if el < dev_best:
                dev_best = el
                dev_share = dev._track_time / el
        video = write_video(frames, tmp / f"{name.split()[0]}_{len(name)}.avi", fps=30.0)
        file_best, file_share = float("inf"), float("nan")
        for _ in range(args.repeats):
            dev = WandDevice("wand:(bench file)", source=str(video), camera_model=cam, batch=64, **case["opts"])
            dev.open()
            t0 = time.perf_counter()
            drain(dev)
            el = time.perf_counter() - t0
            dev.close()
            if el < file_best:
                file_best = el
                file_share = dev._track_time / el
        print(
            f"{name:16s} {tracker_fps:12.0f} {1e3 / tracker_fps:9.2f} {n / dev_best:11.0f} {100 * dev_share:13.0f}% "
            f"{n / file_best:9.0f} {100 * file_share:13.0f}% {1 / lost_best:10.0f}   (found {found}/{n})"
        )
    print("\naim: blob >= 200 fps, ArUco >= 100 fps (device column)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
