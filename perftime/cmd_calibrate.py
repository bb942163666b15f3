"""``perftime calibrate``: camera intrinsics from a chessboard or ChArUco board.

From a folder of images (``--images DIR``) or live from a camera
(``--camera INDEX``: a view is kept whenever the board is found, at most
every ``--interval`` seconds, until ``--views`` are collected).  Writes an
OpenCV YAML file (:func:`capture.wand.camera.save_calibration`) for the
wand's ``calib=`` option and prints the reprojection error.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def register(subparsers: Any) -> None:
    """Add ``calibrate`` to the ``perftime`` parser."""
    p = subparsers.add_parser(
        "calibrate",
        help="calibrate a camera for the wand from chessboard or ChArUco board views",
        description="Find a calibration board in images (a folder, or live from a camera), fit the camera's "
        "intrinsics and lens distortion, write them as OpenCV YAML for wand:...&calib=FILE, and print the "
        "reprojection error (below ~0.5 px is good).",
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument("--images", metavar="DIR", help="folder of board photos (png, jpg, bmp, tif)")
    src.add_argument("--camera", type=int, metavar="INDEX", help="collect views live from camera INDEX")
    p.add_argument("-o", "--output", metavar="FILE", help="calibration file to write (.yaml)")
    p.add_argument("--board", choices=("chessboard", "charuco"), default="chessboard", help="board type (default chessboard)")
    p.add_argument("--cols", type=int, default=10, help="squares across (default 10; a 10x7 chessboard has 9x6 inner corners)")
    p.add_argument("--rows", type=int, default=7, help="squares down (default 7)")
    p.add_argument("--square", type=float, default=0.025, metavar="M", help="square side in metres (default 0.025)")
    p.add_argument("--marker", type=float, default=0.0, metavar="M", help="ChArUco marker side in metres (default 0.7 x square)")
    p.add_argument("--dict", default="4X4_50", help="ChArUco marker dictionary (default 4X4_50)")
    p.add_argument("--views", type=int, default=20, help="live: views to collect (default 20)")
    p.add_argument("--interval", type=float, default=0.7, metavar="S", help="live: least seconds between kept views (default 0.7)")
    p.add_argument("--timeout", type=float, default=120.0, metavar="S", help="live: give up after S seconds (default 120)")
    p.add_argument("--write-board", metavar="PNG", help="write a printable image of the board and exit")
    p.add_argument("--force", action="store_true", help="replace the output file if it exists")
    p.set_defaults(func=cmd_calibrate)


def _frames_from_folder(folder: Path) -> list[tuple[str, Any]]:
    import cv2

    from capture.wand.errors import VideoSourceError

    if not folder.is_dir():
        raise VideoSourceError(f"--images {folder}: not a folder")
    files = sorted(f for f in folder.iterdir() if f.suffix.lower() in IMAGE_EXTS)
    if not files:
        raise VideoSourceError(f"--images {folder}: no images ({', '.join(IMAGE_EXTS)}) in it")
    from capture.wand.videoio import quiet_opencv

    out = []
    for f in files:
        with quiet_opencv():
            img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        if img is None:
            print(f"  {f.name}: cannot be decoded, skipped", file=sys.stderr)
            continue
        out.append((f.name, img))
    return out


def cmd_calibrate(args: argparse.Namespace) -> int:
    import cv2

    from capture.wand.calibration import Board, BoardDetector, calibrate
    from capture.wand.camera import save_calibration
    from capture.wand.errors import CalibrationFailedError, VideoSourceError
    from perftime.cli import UserError

    board = Board(args.board, args.cols, args.rows, args.square, args.marker, args.dict)
    if args.write_board:
        if not cv2.imwrite(args.write_board, board.image()):
            raise UserError(f"--write-board {args.write_board}: cannot write the image (unknown extension or folder?)")
        print(f"wrote {args.write_board}: {board.kind} of {board.cols}x{board.rows} squares; print it flat, measure a square, pass --square")
        return 0
    if not args.output:
        raise UserError("-o/--output FILE.yaml is required (where to write the calibration)")
    out = Path(args.output)
    if out.exists() and not args.force:
        raise UserError(f"{out}: exists; refusing to overwrite (choose another name or pass --force)")
    if args.images is None and args.camera is None:
        raise UserError("give --images DIR (board photos) or --camera INDEX (live)")
    det = BoardDetector(board)
    views = []
    size = None
    if args.images is not None:
        for name, img in _frames_from_folder(Path(args.images)):
            if size is not None and (img.shape[1], img.shape[0]) != size:
                print(f"  {name}: {img.shape[1]}x{img.shape[0]} differs from {size[0]}x{size[1]}, skipped", file=sys.stderr)
                continue
            size = (img.shape[1], img.shape[0])
            found = det.detect(img)
            print(f"  {name}: {'board found, %d corners' % len(found[1]) if found else 'no board'}", file=sys.stderr)
            if found:
                views.append(found)
        total = "images"
    else:
        from capture.wand.videoio import open_video_capture

        cap = open_video_capture(args.camera)
        if not cap.isOpened():
            raise VideoSourceError(f"camera {args.camera} cannot be opened (not connected, in use, or no permission)")
        t0 = time.monotonic()
        last = -1e9
        try:
            while len(views) < args.views and time.monotonic() - t0 < args.timeout:
                ok, frame = cap.read()
                if not ok or frame is None:
                    raise VideoSourceError(f"camera {args.camera} stopped delivering frames")
                size = (frame.shape[1], frame.shape[0])
                now = time.monotonic()
                if now - last < args.interval:
                    continue
                found = det.detect(frame)
                if found:
                    views.append(found)
                    last = now
                    print(f"  view {len(views)}/{args.views}: {len(found[1])} corners; move the board to a new angle", file=sys.stderr)
        finally:
            cap.release()
        total = "camera views"
    if size is None:
        raise CalibrationFailedError("no image could be read")
    cam = calibrate(views, size, meta={"board": board.kind, "board_cols": board.cols, "board_rows": board.rows, "square_m": board.square})
    save_calibration(out, cam)
    print(f"calibrated from {len(views)} {total} ({size[0]}x{size[1]}): reprojection error {cam.rms:.3f} px RMS")
    print(f"  fx {cam.fx:.2f}  fy {cam.fy:.2f}  cx {cam.K[0, 2]:.2f}  cy {cam.K[1, 2]:.2f} px;  distortion {' '.join(f'{v:.4f}' for v in cam.dist)}")
    if cam.rms > 1.0:
        print("  warning: error above 1 px; check --square, that the board is flat, and the focus", file=sys.stderr)
    print(f"wrote {out}  (use it as wand://0?calib={out}&mode=3d&size=...)")
    return 0
