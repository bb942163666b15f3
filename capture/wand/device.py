"""``wand:`` — a webcam wand: one marker (ArUco or a ball) tracked in 2D or 3D.

URLs::

    wand://0?marker=aruco&id=7                  camera 0, ArUco marker 7, image pixels
    wand://0?marker=aruco&size=0.08&calib=cam.yaml&mode=3d
                                                metres in the camera frame
    wand://0?marker=blob&color=orange           an orange ball (or color=bright, HLO:HHI:SMIN:VMIN)
    wand:///path/take.mp4?marker=blob           a video file (its own timestamps)
    wand://sim?marker=aruco&frames=300          the built-in rendering simulator

The driver is a transport (a :class:`cv2.VideoCapture`, or anything with
its interface such as :class:`~capture.wand.sim.SimulatedCapture`)
and a pure tracker from :mod:`capture.wand.tracking` (``frame ->
Observation``).  Each frame gives one sample: the marker centre, flagged
``FLAG_VALID | FLAG_IN_RANGE`` when found, flags 0 and NaN positions when
not (never invented); the first sample after the marker is found again
carries :data:`FLAG_WAND_FOUND`, the first one without it
:data:`FLAG_WAND_LOST`.

Timing.  A file's samples are stamped with the file's own presentation
times (``timestamp_source="device"``), from 0 unless ``realtime=1``.  A
camera is read on a background thread; each frame is stamped with the
driver's capture timestamp when it is on the monotonic clock (V4L2
buffers are), otherwise with the host time right after ``grab()`` minus
``latency`` seconds.  Gaps longer than 1.5 frame intervals count as
dropped frames; :meth:`WandDevice.frame_stats` reports them with the
achieved frame rate and the tracker's own time per frame.  With
``exposure=-1`` (default) the camera's automatic exposure is locked after
a short warm-up where the driver allows, so motion blur stays short.
"""

from __future__ import annotations

import collections
import contextlib
import glob
import math
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import cv2
import numpy as np

from capture.clock import HostClock
from capture.device import Device, Option, ParsedURL
from capture.errors import DeviceDisconnectedError, DeviceURLError
from capture.info import Capabilities, DeviceInfo
from capture.samples import FLAG_FOUND, FLAG_IN_RANGE, FLAG_LOST, FLAG_VALID, empty_samples
from capture.wand.camera import CameraModel, load_calibration
from capture.wand.errors import MarkerNeverSeenError, VideoSourceError, WandError
from capture.wand.tracking import ArucoTracker, BlobTracker, Observation, WindowSmoother
from capture.wand.videoio import open_video_capture, quiet_opencv

#: driver-specific flag bits (above the core's FLAG_* bits)
FLAG_WAND_FOUND = FLAG_FOUND  #: the marker was found again (or for the first time) in this frame
FLAG_WAND_LOST = FLAG_LOST  #: the marker was lost in this frame (first frame without it)

CAMERA_FRAME = "OpenCV camera frame: x right, y down, z forward along the optical axis, metres"


class WandDevice(Device):
    """The webcam wand (see the module docstring).

    Parameters
    ----------
    url : str, optional
        The URL (recorded in the info).
    source : int or str
        Camera index, video file path, or ``"sim"``.
    capture : object, optional
        A ready transport with the :class:`cv2.VideoCapture` interface; used
        instead of opening ``source``.
    live : bool, optional
        Treat ``capture`` as a live camera (background thread, host-time
        stamps); default: True for a camera index, False otherwise.
    camera_model : CameraModel, optional
        Intrinsics instead of ``calib=``.
    clock : HostClock, optional
    **options
        See :attr:`OPTIONS`.
    """

    scheme = "wand"
    summary = "webcam wand: one ArUco marker or coloured/bright ball tracked by a camera or in a video, 2D pixels or 3D metres"
    location_help = "camera INDEX as wand://0, a video file as wand:///path/take.mp4, or wand://sim for the rendering simulator"
    OPTIONS = (
        Option("marker", "choice", "aruco", "what the wand carries", choices=("aruco", "blob")),
        Option("dict", "str", "4X4_50", "ArUco dictionary, e.g. 4X4_50, 5X5_100, 6X6_250"),
        Option("id", "int", -1, "ArUco marker id to follow; -1 = the first one seen", minimum=-1),
        Option("color", "str", "bright", "blob: bright, a preset (red, orange, yellow, green, blue, pink) or HLO:HHI:SMIN:VMIN in OpenCV HSV"),
        Option("threshold", "int", 200, "blob with color=bright: grey level 0..255 a bright pixel exceeds", minimum=0, maximum=255),
        Option("size", "float", 0.0, "marker side (black square) or ball diameter, metres; needed for mode=3d", minimum=0.0),
        Option("calib", "str", "", "OpenCV YAML calibration file (perftime calibrate); needed for mode=3d"),
        Option("mode", "choice", "2d", "2d: image pixels; 3d: metres in the camera frame", choices=("2d", "3d")),
        Option("smooth", "int", 1, "frames averaged (stamped at their mean time; adds (N-1)/2 frames of delivery lag)", minimum=1, maximum=31),
        Option("latency", "float", -1.0, "camera: seconds from exposure to grab; -1 = from the driver's frame timestamps if on the monotonic clock, else 0", minimum=-1.0, maximum=2.0),
        Option("fps", "float", 0.0, "camera: frame rate to ask for (Hz), 0 = the camera's default", minimum=0.0, maximum=1000.0),
        Option("res", "size", None, "camera: resolution to ask for, WxH pixels"),
        Option("exposure", "float", -1.0, "camera: -1 lock the automatic exposure after warm-up, 0 leave it automatic, >0 fixed exposure in driver units"),
        Option("realtime", "bool", False, "file/sim: pace frames at their timestamps like a live camera (0 = as fast as possible)"),
        Option("batch", "int", 16, "file/sim: most frames processed per read()", minimum=1),
        Option("frames", "int", 300, "sim: frames rendered", minimum=1),
    )

    def __init__(
        self,
        url: str | None = None,
        *,
        source: int | str = 0,
        capture: Any = None,
        live: bool | None = None,
        camera_model: CameraModel | None = None,
        clock: HostClock | None = None,
        **options: Any,
    ) -> None:
        super().__init__(url, clock=clock, **options)
        self.source = source
        self._given_capture = capture
        self.live = (isinstance(source, int) and capture is None) if live is None else bool(live)
        self._given_model = camera_model
        o = self.options
        if o["mode"] == "3d" and not o["size"] > 0:
            raise DeviceURLError(
                f"{self.url!r}: mode=3d needs size= (the marker's side or the ball's diameter in metres), e.g. size=0.08"
            )
        self.sim_scene = None

    # -- URL ------------------------------------------------------------------------------
    @classmethod
    def from_url(cls, parsed: ParsedURL, *, clock: HostClock | None = None) -> "WandDevice":
        opts = cls.parse_options(parsed)
        loc, path = parsed.location, parsed.path
        if loc:
            if path.strip("/"):
                raise DeviceURLError(
                    f"{parsed.url!r}: wand://{loc} takes no path; for a video file write wand:///absolute/path.mp4 (three slashes)"
                )
            if loc.lower() == "sim":
                return cls(parsed.url, source="sim", clock=clock, **opts)
            try:
                index = int(loc)
            except ValueError:
                raise DeviceURLError(
                    f"{parsed.url!r}: {loc!r} is not a camera index; expected wand://0 (camera), wand:///path/video.mp4 "
                    "(file) or wand://sim"
                ) from None
            return cls(parsed.url, source=index, clock=clock, **opts)
        if not path.strip("/"):
            raise DeviceURLError(f"{parsed.url!r}: no camera or file; expected wand://0, wand:///path/video.mp4 or wand://sim")
        return cls(parsed.url, source=path, clock=clock, **opts)

    @classmethod
    def enumerate(cls) -> list[str]:
        found = [f"wand://{int(p[len('/dev/video'):])}" for p in sorted(glob.glob("/dev/video[0-9]*")) if p[len("/dev/video"):].isdigit()]
        return found + ["wand://sim?marker=aruco", "wand:///path/to/video.mp4"]

    # -- open -----------------------------------------------------------------------------
    def _open_capture(self) -> Any:
        o = self.options
        if self._given_capture is not None:
            return self._given_capture
        if self.source == "sim":
            from capture.wand.sim import SimulatedCapture, Trajectory, WandScene, default_camera

            cam = default_camera()
            size = o["size"] or (0.08 if o["marker"] == "aruco" else 0.07)
            scene = WandScene(
                cam,
                marker="aruco" if o["marker"] == "aruco" else "ball",
                size=size,
                trajectory=Trajectory.lissajous(centre=(0, 0, 0.9), amplitude=(0.22, 0.14, 0.15)),
                n_frames=o["frames"],
                marker_id=max(o["id"], 0),
                dictionary=o["dict"],
                emissive=o["color"] == "bright",
                color=(245, 245, 240) if o["color"] == "bright" else (30, 110, 240),
            )
            self.sim_scene = scene
            if self._given_model is None:
                self._given_model = cam
            return SimulatedCapture(scene)  # served like a file; realtime=1 paces it in _read
        if isinstance(self.source, int):
            cap = open_video_capture(self.source)
            if not cap.isOpened():
                raise VideoSourceError(
                    f"camera {self.source} cannot be opened (not connected, in use by another program, or no permission); "
                    "'perftime devices' lists the cameras found"
                )
            if o["res"] is not None:
                cap.set(cv2.CAP_PROP_FRAME_WIDTH, o["res"][0])
                cap.set(cv2.CAP_PROP_FRAME_HEIGHT, o["res"][1])
            if o["fps"] > 0:
                cap.set(cv2.CAP_PROP_FPS, o["fps"])
            return cap
        p = Path(str(self.source))
        if not p.is_file():
            raise VideoSourceError(f"video file {p} does not exist")
        cap = open_video_capture(str(p))
        if not cap.isOpened():
            raise VideoSourceError(f"video file {p} cannot be decoded (not a video, or a codec this OpenCV build lacks)")
        return cap

    def _open(self) -> DeviceInfo:
        cap = self._open_capture()
        self._cap = cap
        self._exposure = self._set_exposure(cap) if self.live else "not a camera"
        self._first: tuple[np.ndarray, float, float] | None = None
        frame = self._first_frame(cap)
        h, w = frame.shape[:2]
        self._make_tracker(w, h)
        self.fps = self._frame_rate(cap)
        self._reset_counts()
        if self.live:
            self._thread = threading.Thread(target=self._run, name=f"wand-{self.source}", daemon=True)
            self._thread.start()
        return self._make_info(cap, w, h)

    def _first_frame(self, cap: Any) -> np.ndarray:
        """Read the first frame (kept for :meth:`_next_frame`); :class:`VideoSourceError` when there is none."""
        with quiet_opencv():
            ok = cap.grab()
            t_host = self.clock.now()
            frame = cap.retrieve()[1] if ok else None
        if frame is None:
            cap.release()
            what = f"camera {self.source}" if self.live else f"video {self.source}"
            raise VideoSourceError(f"{what}: no frame could be read or decoded")
        self._first = (frame, t_host, float(cap.get(cv2.CAP_PROP_POS_MSEC)))
        return frame

    def _make_tracker(self, w: int, h: int) -> None:
        """The camera model for a ``w`` x ``h`` image (from ``calib``), the marker or blob tracker and the smoother."""
        o = self.options
        model = self._given_model
        if o["calib"]:
            model = load_calibration(o["calib"])
        if model is not None:
            model = model.scaled_to((w, h))
        if o["mode"] == "3d" and model is None:
            raise WandError(f"{self.url}: mode=3d needs calib=FILE.yaml with the camera's intrinsics; make one with 'perftime calibrate'")
        self.camera_model = model
        size3 = o["size"] if o["mode"] == "3d" else None
        if o["marker"] == "aruco":
            self.tracker: ArucoTracker | BlobTracker = ArucoTracker(o["dict"], o["id"], camera=model, size=size3)
        else:
            self.tracker = BlobTracker(o["color"], o["threshold"], camera=model, size=size3)
        self.smoother = WindowSmoother(o["smooth"])

    def _frame_rate(self, cap: Any) -> float:
        """Frames per second: the source's own, else the ``fps`` option, else 30."""
        o = self.options
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not (math.isfinite(fps) and 0 < fps < 10000):
            fps = o["fps"] or 30.0
        return fps

    def _reset_counts(self) -> None:
        """Zero the per-take counters and timing state, and make the frame queue of the capture thread."""
        o = self.options
        self._was_found = False
        self._n_frames = 0
        self._n_valid = 0
        self._lost_events = 0
        self._found_events = 0
        self._dropped = 0
        self._t_prev: float | None = None
        self._t_first: float | None = None
        self._track_time = 0.0
        self._latency_measured: list[float] = []
        self._latency_source = "none"
        self._last_t = -math.inf
        self._tf_prev: float | None = None
        self._tf_fallbacks = 0
        self._t_offset = 0.0
        if not self.live and o["realtime"]:
            self._t_offset = self.clock.now()
        self._error: BaseException | None = None
        self._queue: collections.deque[np.ndarray] = collections.deque()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._src_ended = False

    def _make_info(self, cap: Any, w: int, h: int) -> DeviceInfo:
        """The stream's :class:`DeviceInfo`: units, image range, rate, and the tracking set-up in ``extra``."""
        o = self.options
        model, fps = self.camera_model, self.fps
        dims = 3 if o["mode"] == "3d" else 2
        ranges = {} if dims == 3 else {"x": (0.0, float(w - 1)), "y": (0.0, float(h - 1))}
        kind = "camera" if self.live else ("simulator" if self.source == "sim" else "file")
        marker = f"ArUco {o['dict']} id {o['id'] if o['id'] >= 0 else 'any'}" if o["marker"] == "aruco" else f"{o['color']} blob"
        extra: dict[str, Any] = {
            "source": kind,
            "backend": cap.getBackendName() if hasattr(cap, "getBackendName") else "",
            "image_size": [int(w), int(h)],
            "marker": o["marker"],
            "marker_size_m": o["size"] or None,
            "dict": o["dict"],
            "id": o["id"],
            "color": o["color"],
            "mode": o["mode"],
            "frame": CAMERA_FRAME if dims == 3 else "image pixels: x right, y down, pixel centres at integers",
            "calib": o["calib"] or None,
            "camera_matrix": None if model is None else model.K.tolist(),
            "distortion": None if model is None else model.dist.tolist(),
            "smoothing_frames": o["smooth"],
            "smoothing_lag_s": self.smoother.lag_frames / fps,
            "smoothing_timestamp_bias_s": 0.0,
            "latency_option_s": o["latency"],
            "exposure": self._exposure,
            "flag_found": FLAG_WAND_FOUND,
            "flag_lost": FLAG_WAND_LOST,
        }
        if kind == "file":
            n = cap.get(cv2.CAP_PROP_FRAME_COUNT)
            extra["file_frames"] = int(n) if n and n > 0 else None
        return DeviceInfo(
            scheme="wand",
            name=f"webcam wand ({marker}, {kind} {self.source})",
            url=self.url,
            units="metres" if dims == 3 else "pixels",
            dims=dims,
            ranges=ranges,
            nominal_rate=fps,
            timestamp_resolution=None,
            timestamp_source="host" if self.live else "device",
            has_device_clock=not self.live,
            extra=extra,
        )

    def _set_exposure(self, cap: Any) -> str:
        """Fix the exposure where the driver allows; return what happened, for the info."""
        val = self.options["exposure"]
        if val == 0:
            return "automatic (left alone)"
        backend = cap.getBackendName() if hasattr(cap, "getBackendName") else ""
        manual = 1.0 if backend == "V4L2" else 0.25  # V4L2 takes its menu value; DirectShow/MSMF take 0.25
        try:
            if val < 0:
                for _ in range(10):  # let the automatic exposure settle, then freeze it
                    cap.grab()
                cur = cap.get(cv2.CAP_PROP_EXPOSURE)
                ok = cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, manual)
                if ok and cur:
                    cap.set(cv2.CAP_PROP_EXPOSURE, cur)
                return f"locked at {cur:g}" if ok else "automatic (the camera refused manual exposure)"
            ok = cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, manual) and cap.set(cv2.CAP_PROP_EXPOSURE, val)
            got = cap.get(cv2.CAP_PROP_EXPOSURE)
            return f"fixed at {got:g}" if ok else "automatic (the camera refused manual exposure)"
        except cv2.error as exc:
            return f"automatic (setting exposure failed: {exc})"

    # -- per frame ---------------------------------------------------------------------------
    def _stamp(self, t_host: float, pos_msec: float) -> tuple[float, float]:
        """Capture time (s, recording clock) and the device timestamp (s) of a frame."""
        if not self.live:
            tf = pos_msec / 1000.0
            if self._tf_prev is not None and not tf > self._tf_prev:
                # a container without usable timestamps: fall back on the nominal frame rate
                tf = self._tf_prev + 1.0 / self.fps
                self._tf_fallbacks += 1
            self._tf_prev = tf
            return self._t_offset + tf, tf
        lat = self.options["latency"]
        if lat >= 0:
            self._latency_source = "configured"
            return t_host - lat, math.nan
        mono_now = time.monotonic()
        ts = pos_msec / 1000.0
        if pos_msec > 0 and mono_now - 2.0 < ts <= mono_now + 1e-3:
            t = float(self.clock.from_monotonic(ts))
            if t <= t_host:
                self._latency_source = "driver timestamps"
                self._latency_measured.append(t_host - t)
                return t, ts
        self._latency_source = "none (host time at grab)"
        return t_host, math.nan

    def _process(self, frame: np.ndarray, t_host: float, pos_msec: float) -> np.ndarray:
        t, dev_t = self._stamp(t_host, pos_msec)
        if t < self._last_t:
            t = self._last_t
        self._last_t = t
        if self._t_prev is not None:
            dt = t - self._t_prev
            if dt > 1.5 / self.fps:
                self._dropped += int(round(dt * self.fps)) - 1
        else:
            self._t_first = t
        self._t_prev = t
        self._n_frames += 1
        c0 = time.perf_counter()
        obs: Observation = self.tracker.track(frame)
        self._track_time += time.perf_counter() - c0
        out = empty_samples(1)
        if obs.found:
            pos = obs.xyz if self.options["mode"] == "3d" else obs.px
            ts, ps = self.smoother.push(t, pos, True)
            shift = ts - t
            out["t"] = ts
            out["device_t"] = dev_t + shift
            out["x"], out["y"] = ps[0], ps[1]
            if ps.shape[0] == 3:
                out["z"] = ps[2]
            fl = FLAG_VALID | FLAG_IN_RANGE
            if not self._was_found:
                fl |= FLAG_WAND_FOUND
                self._found_events += 1
            self._n_valid += 1
            self._was_found = True
        else:
            self.smoother.push(t, np.empty(0), False)
            out["t"] = t
            out["device_t"] = dev_t
            fl = 0
            if self._was_found:
                fl |= FLAG_WAND_LOST
                self._lost_events += 1
            self._was_found = False
        out["flags"] = fl
        return out

    def _next_frame(self) -> tuple[np.ndarray, float, float] | None:
        if self._first is not None:
            f, self._first = self._first, None
            return f
        cap = self._cap
        if not cap.grab():
            return None
        t_host = self.clock.now()
        pos = float(cap.get(cv2.CAP_PROP_POS_MSEC))
        ok, frame = cap.retrieve()
        if not ok or frame is None:
            raise VideoSourceError(f"{self.url}: a frame could not be decoded after {self._n_frames} frames")
        return frame, t_host, pos

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                nxt = self._next_frame()
                if nxt is None:
                    if self.live and self._given_capture is None:
                        self._error = DeviceDisconnectedError(f"camera {self.source} stopped delivering frames (unplugged?)")
                    self._src_ended = True
                    return
                self._queue.append(self._process(*nxt))
        except BaseException as exc:  # surfaced by read()
            self._error = exc
            self._src_ended = True

    def _end(self) -> None:
        self.ended = True
        if self._n_valid == 0:
            what = "video" if not self.live else "camera stream"
            raise MarkerNeverSeenError(
                f"{self.url}: the marker was never seen in the {what}'s {self._n_frames} frames; check marker=, "
                + ("dict= and id=" if self.options["marker"] == "aruco" else "color= or threshold=")
                + ", the lighting, and that the marker is in view"
            )

    @classmethod
    @contextlib.contextmanager
    def simulated(cls) -> Iterator[str | None]:
        """``wand://sim``: the rendering simulator (:mod:`capture.wand.sim`), a short take."""
        yield "wand://sim?marker=aruco&frames=30"

    def _capabilities(self, info: DeviceInfo) -> Capabilities:
        """Positions only: no contact (a take is started and stopped by the user), depth when tracked in 3-D."""
        return Capabilities(three_d=info.dims == 3)

    def _read(self) -> np.ndarray:
        if self.live:
            batches = []
            while self._queue:
                batches.append(self._queue.popleft())
            if self._error is not None and not batches:
                err, self._error = self._error, None
                self.ended = True
                raise err if isinstance(err, Exception) else DeviceDisconnectedError(str(err))
            if self._src_ended and not self._queue and not batches:
                self._end()
            return np.concatenate(batches) if batches else empty_samples(0)
        o = self.options
        out = []
        for _ in range(o["batch"]):
            if o["realtime"] and self._tf_prev is not None:
                # pace like a live camera: the next frame is not handed out before its time
                if self.clock.now() < self._t_offset + self._tf_prev + 1.0 / self.fps:
                    break
            nxt = self._next_frame()
            if nxt is None:
                self._src_ended = True
                break
            out.append(self._process(*nxt))
        batch = np.concatenate(out) if out else empty_samples(0)
        if self._src_ended and not out:
            self._end()
        return batch

    def _close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        try:
            self._cap.release()
        except Exception:
            pass

    # -- reporting --------------------------------------------------------------------------
    def frame_stats(self) -> dict[str, Any]:
        """Frame-level facts so far.

        Returns
        -------
        dict
            ``frames``, ``valid`` (marker found), ``lost_events``,
            ``found_events``, ``dropped`` (frames missing from gaps longer
            than 1.5 intervals), ``achieved_fps`` (Hz, frame times),
            ``tracker_ms`` (mean tracker time per frame), ``tracker_fps``
            (frames per second of tracker time), ``latency_source`` and
            ``latency_s`` (median measured latency or the configured one),
            ``timestamp_fallbacks`` (file frames whose timestamp did not
            advance and were stamped at the nominal rate instead).
        """
        span = (self._t_prev - self._t_first) if self._t_prev is not None and self._t_first is not None else 0.0
        n = self._n_frames
        lat = float(np.median(self._latency_measured)) if self._latency_measured else (self.options["latency"] if self.options["latency"] >= 0 else math.nan)
        return {
            "frames": n,
            "valid": self._n_valid,
            "lost_events": self._lost_events,
            "found_events": self._found_events,
            "dropped": self._dropped,
            "achieved_fps": (n - 1) / span if span > 0 and n > 1 else math.nan,
            "tracker_ms": 1e3 * self._track_time / n if n else math.nan,
            "tracker_fps": n / self._track_time if self._track_time > 0 else math.nan,
            "latency_source": self._latency_source if self.live else "file timestamps",
            "timestamp_fallbacks": self._tf_fallbacks,
            "latency_s": lat,
        }


__all__ = ["WandDevice", "FLAG_WAND_FOUND", "FLAG_WAND_LOST", "CAMERA_FRAME"]
