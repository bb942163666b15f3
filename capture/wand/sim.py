"""A virtual camera that renders the wand: simulate at the wire.

:class:`WandScene` renders camera frames of a virtual camera with known
intrinsics and lens distortion, looking at an ArUco marker (drawn with
:func:`cv2.aruco.generateImageMarker`, on white paper) or a shaded ball
moving along a 3D :class:`Trajectory`, in front of a textured background,
with sensor noise, optical blur, motion blur over the exposure, lighting
changes and intervals where the marker is hidden.  Every frame comes with
its ground truth (:meth:`WandScene.truth`).

:class:`SimulatedCapture` serves the frames through the
:class:`cv2.VideoCapture` interface (``read``, ``grab``, ``retrieve``,
``get``, ``set``, ``isOpened``, ``release``), either as fast as they are
asked for or paced like a live camera (with frames the "camera" drops),
and :func:`write_video` writes them to a video file, so the driver's
camera path and its file path both run on rendered pixels.

Rendering: the pinhole (undistorted) image is drawn first, objects
supersampled ``ss`` times per axis and averaged down; the lens distortion
is then applied with :func:`cv2.remap` through a map built once with
:meth:`~capture.wand.camera.CameraModel.normalize`.  Pixel centres are at
integer coordinates throughout, as in OpenCV.

:func:`render_board_views` renders a chessboard or ChArUco board from
many poses, for calibration tests.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np

from capture.wand.camera import CameraModel
from capture.wand.errors import WandError
from capture.wand.tracking import aruco_dictionary

#: video containers/codecs that work in the opencv-python-headless wheel (FFmpeg backend)
WORKING_CODECS = {".avi": "MJPG", ".mp4": "mp4v", ".mkv": "FFV1"}


def default_camera(size: tuple[int, int] = (640, 480), hfov_deg: float = 62.0, distortion: bool = True) -> CameraModel:
    """A webcam-like camera: square pixels, slightly off-centre principal point, mild barrel distortion."""
    cam = CameraModel.from_fov(size, hfov_deg)
    K = cam.K.copy()
    K[0, 2] += 3.7
    K[1, 2] -= 2.3
    dist = np.array([-0.12, 0.06, 0.0008, -0.0005, 0.0]) if distortion else np.zeros(5)
    return CameraModel(K, dist, size)


# -- trajectories ---------------------------------------------------------------------------
@dataclass
class Trajectory:
    """A rigid motion: time (s) -> position (m, camera frame) and rotation (Rodrigues, marker-to-camera).

    Parameters
    ----------
    position : callable
        ``f(t) -> array of shape (3,)`` in metres.
    rotation : callable, optional
        ``g(t) -> array of shape (3,)``, Rodrigues vector; by default the
        marker faces the camera upright (its y axis up, its z towards the camera).
    """

    position: Callable[[float], np.ndarray]
    rotation: Callable[[float], np.ndarray] | None = None

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position (3,) and Rodrigues rotation (3,) at time ``t`` seconds."""
        p = np.asarray(self.position(t), dtype=np.float64).reshape(3)
        r = FACING if self.rotation is None else np.asarray(self.rotation(t), dtype=np.float64).reshape(3)
        return p, r

    @classmethod
    def lissajous(
        cls,
        centre: Sequence[float] = (0.0, 0.0, 1.0),
        amplitude: Sequence[float] = (0.18, 0.12, 0.0),
        period: float = 4.0,
        tilt_deg: float = 20.0,
    ) -> "Trajectory":
        """A smooth 1:2:3 Lissajous curve around ``centre`` (m) with a gently rocking marker (±``tilt_deg``)."""
        c = np.asarray(centre, dtype=np.float64)
        a = np.asarray(amplitude, dtype=np.float64)
        w = 2 * math.pi / period

        def pos(t: float) -> np.ndarray:
            return c + a * np.array([math.sin(w * t), math.sin(2 * w * t + 0.4), math.sin(3 * w * t + 1.1)])

        def rot(t: float) -> np.ndarray:
            k = math.radians(tilt_deg)
            R0 = cv2.Rodrigues(FACING)[0]
            Rt = cv2.Rodrigues(np.array([k * math.sin(0.7 * w * t), k * math.sin(1.3 * w * t + 0.5), 0.3 * k * math.sin(w * t)]))[0]
            return cv2.Rodrigues(Rt @ R0)[0].ravel()

        return cls(pos, rot)

    @classmethod
    def from_samples(cls, t: np.ndarray, positions: np.ndarray) -> "Trajectory":
        """Piecewise-linear trajectory through ``positions`` (n, 3) metres at times ``t`` (n,) seconds."""
        t = np.asarray(t, dtype=np.float64)
        p = np.asarray(positions, dtype=np.float64)
        if p.shape != (t.shape[0], 3) or t.shape[0] < 2 or np.any(np.diff(t) <= 0):
            raise WandError(f"Trajectory.from_samples: need increasing t (n,) and positions (n, 3), got {t.shape} and {p.shape}")
        return cls(lambda s: np.array([np.interp(s, t, p[:, j]) for j in range(3)]))


#: marker facing the camera, upright: marker x -> camera x, marker y (up) -> camera -y, marker z -> camera -z
FACING = cv2.Rodrigues(np.diag([1.0, -1.0, -1.0]))[0].ravel()


# -- rendering helpers -------------------------------------------------------------------------
class _Lens:
    """Ideal (pinhole) canvas and the distortion map from it to the sensor."""

    _cache: dict[bytes, tuple] = {}

    def __init__(self, cam: CameraModel) -> None:
        self.cam = cam
        w, h = cam.size
        key = cam.K.tobytes() + cam.dist.tobytes() + np.array(cam.size).tobytes()
        hit = _Lens._cache.get(key)
        if hit is not None:  # the map takes ~0.1-0.5 s to build; scenes of one camera share it
            self.offset, self.canvas_size, self.map_x, self.map_y = hit
            return
        self._build(w, h)
        if len(_Lens._cache) > 8:
            _Lens._cache.clear()
        _Lens._cache[key] = (self.offset, self.canvas_size, self.map_x, self.map_y)

    def _build(self, w: int, h: int) -> None:
        cam = self.cam
        if cam.has_distortion:
            u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
            n = cam.normalize(np.column_stack([u.ravel(), v.ravel()]))
            ix = cam.K[0, 0] * n[:, 0] + cam.K[0, 1] * n[:, 1] + cam.K[0, 2]
            iy = cam.K[1, 1] * n[:, 1] + cam.K[1, 2]
            ox = int(math.floor(ix.min())) - 3
            oy = int(math.floor(iy.min())) - 3
            self.offset = (ox, oy)
            self.canvas_size = (int(math.ceil(ix.max())) - ox + 4, int(math.ceil(iy.max())) - oy + 4)
            self.map_x = (ix - ox).reshape(h, w).astype(np.float32)
            self.map_y = (iy - oy).reshape(h, w).astype(np.float32)
        else:
            self.offset = (0, 0)
            self.canvas_size = (w, h)
            self.map_x = self.map_y = None

    def ideal(self, pts_cam: np.ndarray) -> np.ndarray:
        """Canvas pixel coordinates (n, 2) of camera-frame points (n, 3) under the pinhole model."""
        p = np.asarray(pts_cam, dtype=np.float64).reshape(-1, 3)
        x = p[:, 0] / p[:, 2]
        y = p[:, 1] / p[:, 2]
        K = self.cam.K
        return np.column_stack([K[0, 0] * x + K[0, 1] * y + K[0, 2] - self.offset[0], K[1, 1] * y + K[1, 2] - self.offset[1]])

    def to_sensor(self, canvas: np.ndarray) -> np.ndarray:
        if self.map_x is None:
            return canvas
        return cv2.remap(canvas, self.map_x, self.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _roi(pts: np.ndarray, canvas_size: tuple[int, int], grow: int = 3) -> tuple[int, int, int, int] | None:
    x0 = max(int(math.floor(pts[:, 0].min())) - grow, 0)
    y0 = max(int(math.floor(pts[:, 1].min())) - grow, 0)
    x1 = min(int(math.ceil(pts[:, 0].max())) + grow + 1, canvas_size[0])
    y1 = min(int(math.ceil(pts[:, 1].max())) + grow + 1, canvas_size[1])
    if x1 <= x0 or y1 <= y0:
        return None
    return x0, y0, x1, y1


def draw_plane(
    canvas: np.ndarray,
    lens: _Lens,
    texture: np.ndarray,
    extent: tuple[float, float],
    rvec: np.ndarray,
    tvec: np.ndarray,
    ss: int = 4,
) -> None:
    """Composite a planar textured rectangle into the float canvas (in place).

    Parameters
    ----------
    canvas : numpy.ndarray, shape (H, W, 3), float32
        Ideal (pinhole) image.
    lens : _Lens
        Canvas geometry.
    texture : numpy.ndarray, shape (h, w) or (h, w, 3)
        What is printed on the plane; row 0 is the top (plane +y).
    extent : (float, float)
        Physical width and height of the texture in metres, centred on the plane origin.
    rvec, tvec : array_like, shape (3,)
        Plane-to-camera pose.
    ss : int
        Supersampling per axis.
    """
    W, H = extent
    th, tw = texture.shape[:2]
    corners3 = np.array([[-W / 2, H / 2, 0], [W / 2, H / 2, 0], [W / 2, -H / 2, 0], [-W / 2, -H / 2, 0]])
    R = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3))[0]
    cam_pts = corners3 @ R.T + np.asarray(tvec, dtype=np.float64).reshape(3)
    if np.any(cam_pts[:, 2] <= 0.01):
        return
    ideal = lens.ideal(cam_pts)
    roi = _roi(ideal, lens.canvas_size)
    if roi is None:
        return
    x0, y0, x1, y1 = roi
    dst = ((ideal - (x0, y0)) + 0.5) * ss - 0.5
    src = np.array([[-0.5, -0.5], [tw - 0.5, -0.5], [tw - 0.5, th - 0.5], [-0.5, th - 0.5]])
    M = cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32))
    size = ((x1 - x0) * ss, (y1 - y0) * ss)
    tex = texture.astype(np.float32)
    if tex.ndim == 2:
        tex = cv2.cvtColor(tex, cv2.COLOR_GRAY2BGR)
    # edge texels replicate outwards so the rim's colour is the paper's; the warped alpha does the blending
    big = cv2.warpPerspective(tex, M, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    alpha = cv2.warpPerspective(np.ones((th, tw), np.float32), M, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    small_a = cv2.resize(alpha, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)[:, :, None]
    small_t = cv2.resize(big * alpha[:, :, None], (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
    region = canvas[y0:y1, x0:x1]
    region *= 1.0 - small_a
    region += small_t


def draw_ball(
    canvas: np.ndarray,
    lens: _Lens,
    centre: np.ndarray,
    radius: float,
    color_bgr: Sequence[float],
    *,
    light: Sequence[float] = (-0.4, -0.6, -0.7),
    ambient: float = 0.5,
    emissive: bool = False,
    ss: int = 4,
) -> None:
    """Composite a ball (ray-traced, supersampled) into the float canvas (in place).

    Parameters
    ----------
    centre : array_like, shape (3,)
        Ball centre, metres, camera frame.
    radius : float
        Metres.
    color_bgr : sequence of 3 floats
        Albedo (0..255).
    light : sequence of 3 floats
        Direction towards the light (camera frame; normalised here).
    ambient : float
        Share of light that is not directional (0..1).
    emissive : bool
        A self-lit ball (an LED ball): no shading.
    """
    C = np.asarray(centre, dtype=np.float64)
    dist = float(np.linalg.norm(C))
    if C[2] <= radius * 1.01 or dist <= radius:
        return
    # bounding box: the silhouette's extreme rays lie within the cone of half-angle asin(R/|C|)
    a = math.asin(radius / dist)
    d = C / dist
    perp1 = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
    perp1 /= np.linalg.norm(perp1)
    perp2 = np.cross(d, perp1)
    ang = np.linspace(0, 2 * math.pi, 33)
    rim = (math.cos(a) * d)[None, :] + math.sin(a) * 1.02 * (np.cos(ang)[:, None] * perp1 + np.sin(ang)[:, None] * perp2)
    ideal = lens.ideal(rim)
    roi = _roi(ideal, lens.canvas_size)
    if roi is None:
        return
    x0, y0, x1, y1 = roi
    K = lens.cam.K
    gx = (np.arange((x1 - x0) * ss) + 0.5) / ss - 0.5 + x0 + lens.offset[0]
    gy = (np.arange((y1 - y0) * ss) + 0.5) / ss - 0.5 + y0 + lens.offset[1]
    ny = (gy - K[1, 2]) / K[1, 1]
    nx = (gx[None, :] - K[0, 2] - K[0, 1] * ny[:, None]) / K[0, 0]
    ny = np.broadcast_to(ny[:, None], nx.shape)
    # ray r = (nx, ny, 1); hit where |s r - C| = R
    rc = nx * C[0] + ny * C[1] + C[2]
    rr = nx * nx + ny * ny + 1.0
    disc = rc * rc - rr * (C @ C - radius * radius)
    hit = disc > 0
    cov = hit.astype(np.float32)
    if emissive:
        shade = np.ones_like(cov)
    else:
        s = (rc - np.sqrt(np.where(hit, disc, 0.0))) / rr
        nxp = (s * nx - C[0]) / radius
        nyp = (s * ny - C[1]) / radius
        nzp = (s - C[2]) / radius
        L = np.asarray(light, dtype=np.float64)
        L = L / np.linalg.norm(L)
        lam = np.clip(nxp * L[0] + nyp * L[1] + nzp * L[2], 0.0, 1.0)
        shade = (ambient + (1.0 - ambient) * lam).astype(np.float32)
    col = np.asarray(color_bgr, dtype=np.float32)
    small_a = cv2.resize(cov, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)[:, :, None]
    small_c = cv2.resize((cov * shade)[:, :, None] * col[None, None, :], (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
    region = canvas[y0:y1, x0:x1]
    region *= 1.0 - small_a
    region += small_c


def make_background(size: tuple[int, int], seed: int = 0, *, max_level: float = 165.0) -> np.ndarray:
    """A low-saturation room-like background (float32 BGR, shape (h, w, 3)): gradient and soft shapes."""
    w, h = size
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    base = 70 + 50 * (xx / w) + 25 * (yy / h)
    img = np.repeat(base[:, :, None], 3, axis=2)
    img[:, :, 0] += 12  # a slightly blue room
    for _ in range(8):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        rw, rh = rng.uniform(30, 200), rng.uniform(30, 160)
        level = rng.uniform(-35, 35)
        m = ((np.abs(xx - cx) < rw / 2) & (np.abs(yy - cy) < rh / 2)).astype(np.float32)
        m = cv2.GaussianBlur(m, (0, 0), 4.0)
        img += level * m[:, :, None]
    return np.clip(img, 20, max_level).astype(np.float32)


# -- the scene -----------------------------------------------------------------------------
@dataclass
class WandScene:
    """A rendered take: a virtual camera, a marker on a trajectory, and imaging conditions.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics and distortion of the virtual camera (the truth).
    marker : {"aruco", "ball"}
        What the wand carries.
    size : float
        Marker side (black square) or ball diameter, metres.
    trajectory : Trajectory
        Motion of the marker centre (camera frame, metres).
    fps : float
        Frame rate (Hz); frame ``i`` is exposed at ``t = i / fps`` seconds.
    n_frames : int
        Frames in the take.
    dictionary, marker_id : str, int
        ArUco marker drawn.
    color : sequence of 3 floats
        Ball colour, BGR 0..255.
    emissive : bool
        An LED ball (uniformly bright, unshaded).
    noise : float
        Std of sensor noise, grey levels.
    blur : float
        Std of Gaussian optical blur, pixels (0 = sharp).
    exposure : float
        Exposure time in seconds; motion blur is the average of
        ``blur_steps`` renders over it (0 = instantaneous).
    blur_steps : int
        Sub-frames averaged for motion blur.
    lighting : float
        Relative amplitude of a slow change of illumination (0.2 = ±20 %).
    lighting_period : float
        Seconds per cycle of the lighting change.
    hidden : sequence of (float, float)
        Time intervals (s) during which the marker is covered (not drawn).
    ss : int
        Supersampling per axis.
    seed : int
        Seed of the background and the noise.
    """

    camera: CameraModel = field(default_factory=default_camera)
    marker: str = "aruco"
    size: float = 0.06
    trajectory: Trajectory = field(default_factory=Trajectory.lissajous)
    fps: float = 30.0
    n_frames: int = 90
    dictionary: str = "4X4_50"
    marker_id: int = 7
    color: Sequence[float] = (30.0, 110.0, 240.0)
    emissive: bool = False
    noise: float = 1.5
    blur: float = 0.0
    exposure: float = 0.0
    blur_steps: int = 5
    lighting: float = 0.0
    lighting_period: float = 3.0
    hidden: Sequence[tuple[float, float]] = ()
    ss: int = 4
    seed: int = 0

    def __post_init__(self) -> None:
        if self.marker not in ("aruco", "ball"):
            raise WandError(f"WandScene: marker={self.marker!r}; expected 'aruco' or 'ball'")
        if not (self.size > 0 and self.fps > 0 and self.n_frames >= 1):
            raise WandError("WandScene: size (m), fps (Hz) and n_frames must be positive")
        self._lens = _Lens(self.camera)
        self._background = make_background(self._lens.canvas_size, self.seed)
        if self.marker == "aruco":
            cell = 16
            dic = aruco_dictionary(self.dictionary)
            bits = dic.markerSize + 2
            img = cv2.aruco.generateImageMarker(dic, int(self.marker_id), bits * cell, borderBits=1)
            quiet = cell  # one cell of white paper around the black border
            paper = np.full((img.shape[0] + 2 * quiet, img.shape[1] + 2 * quiet), 255, np.uint8)
            paper[quiet:-quiet, quiet:-quiet] = img
            self._texture = 35.0 + (215.0 - 35.0) * (paper.astype(np.float32) / 255.0)
            self._extent = self.size * paper.shape[1] / img.shape[1]

    @property
    def duration(self) -> float:
        """Seconds from the first frame to the end of the last frame interval."""
        return self.n_frames / self.fps

    def time(self, i: int) -> float:
        """Exposure time of frame ``i`` in seconds (the middle of the exposure)."""
        return i / self.fps

    def is_hidden(self, t: float) -> bool:
        """True when the marker is covered at time ``t`` (s)."""
        return any(a <= t < b for a, b in self.hidden)

    def truth(self, i: int) -> dict:
        """Ground truth of frame ``i``.

        Returns
        -------
        dict
            ``t`` (s), ``xyz`` (3,) metres, ``rvec`` (3,), ``px`` (2,) pixel
            of the centre's projection, ``corners`` (4, 2) pixels (ArUco,
            clockwise from top-left) or None, ``visible`` (bool: drawn and
            wholly inside the frame).
        """
        t = self.time(i)
        p, r = self.trajectory(t)
        px = self.camera.project(p.reshape(1, 3))[0]
        w, h = self.camera.size
        corners = None
        if self.marker == "aruco":
            L = self.size / 2
            obj = np.array([[-L, L, 0], [L, L, 0], [L, -L, 0], [-L, -L, 0]])
            corners = self.camera.project(obj, r, p)
            pts = corners
        else:
            rad = self.size / 2 / max(p[2], 1e-6) * self.camera.fx
            pts = np.array([px - rad, px + rad])
        inside = bool(p[2] > 0 and np.all(pts >= 2) and np.all(pts[:, 0] <= w - 3) and np.all(pts[:, 1] <= h - 3))
        return {"t": t, "xyz": p, "rvec": r, "px": px, "corners": corners, "visible": inside and not self.is_hidden(t)}

    def _draw(self, canvas: np.ndarray, t: float) -> None:
        if self.is_hidden(t):
            return
        p, r = self.trajectory(t)
        if self.marker == "aruco":
            draw_plane(canvas, self._lens, self._texture, (self._extent, self._extent), r, p, self.ss)
        else:
            draw_ball(canvas, self._lens, p, self.size / 2, self.color, emissive=self.emissive, ss=self.ss)

    def render(self, i: int) -> np.ndarray:
        """Frame ``i`` as the camera delivers it: uint8 BGR, shape (h, w, 3)."""
        t = self.time(i)
        if self.exposure > 0 and self.blur_steps > 1:
            acc = np.zeros_like(self._background)
            for k in range(self.blur_steps):
                canvas = self._background.copy()
                self._draw(canvas, t + self.exposure * ((k + 0.5) / self.blur_steps - 0.5))
                acc += canvas
            canvas = acc / self.blur_steps
        else:
            canvas = self._background.copy()
            self._draw(canvas, t)
        img = self._lens.to_sensor(canvas)
        if self.blur > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur)
        if self.lighting:
            img = img * (1.0 + self.lighting * math.sin(2 * math.pi * t / self.lighting_period))
        if self.noise > 0:
            rng = np.random.default_rng([self.seed, i])
            img = img + rng.normal(0.0, self.noise, img.shape).astype(np.float32)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)

    def frames(self) -> list[np.ndarray]:
        """Every frame, rendered (uint8 BGR)."""
        return [self.render(i) for i in range(self.n_frames)]


# -- served like cv2.VideoCapture -------------------------------------------------------------------
class SimulatedCapture:
    """A :class:`cv2.VideoCapture` look-alike serving a :class:`WandScene` (or a list of frames).

    Parameters
    ----------
    scene : WandScene or sequence of numpy.ndarray
        What to serve; a sequence of frames is served at ``fps``.
    fps : float, optional
        Rate for a frame sequence (ignored for a scene, which has its own).
    realtime : bool
        Pace like a live camera: :meth:`grab` waits for the next frame's
        time on :func:`time.monotonic` from the first grab; a reader that
        falls behind loses frames (the camera keeps one buffered), as a
        real camera does.
    drop : sequence of int
        Frame indices the camera itself never delivers.
    loop : bool
        Start again after the last frame (for benchmarks).
    latency : float
        Realtime only: seconds between a frame's exposure and its delivery.

    Notes
    -----
    ``get(cv2.CAP_PROP_POS_MSEC)`` is the exposure time of the last grabbed
    frame in milliseconds (a file's presentation time); in realtime mode it
    is on the :func:`time.monotonic` scale, as V4L2 buffer timestamps are.
    """

    def __init__(
        self,
        scene: "WandScene | Sequence[np.ndarray]",
        fps: float = 30.0,
        *,
        realtime: bool = False,
        drop: Sequence[int] = (),
        loop: bool = False,
        latency: float = 0.0,
    ) -> None:
        if isinstance(scene, WandScene):
            self.scene: WandScene | None = scene
            self._frames: Sequence[np.ndarray] | None = None
            self.fps = scene.fps
            self.n = scene.n_frames
            self.size = scene.camera.size
        else:
            self.scene = None
            self._frames = list(scene)
            if not self._frames:
                raise WandError("SimulatedCapture: no frames to serve")
            self.fps = float(fps)
            self.n = len(self._frames)
            self.size = (self._frames[0].shape[1], self._frames[0].shape[0])
        self.realtime = realtime
        self.drop = set(int(i) for i in drop)
        self.loop = loop
        self.latency = float(latency)
        self._next = 0
        self._grabbed: int | None = None
        self._served = 0
        self._open = True
        self._t0: float | None = None
        self._props: dict[int, float] = {cv2.CAP_PROP_AUTO_EXPOSURE: 3.0, cv2.CAP_PROP_EXPOSURE: 166.0}
        self.delivered: list[int] = []

    # VideoCapture API ------------------------------------------------------------------
    def isOpened(self) -> bool:
        return self._open

    def getBackendName(self) -> str:
        return "SIM"

    def _frame(self, i: int) -> np.ndarray:
        k = i % self.n
        if self._frames is not None:
            return self._frames[k]
        assert self.scene is not None
        return self.scene.render(k)

    def grab(self) -> bool:
        if not self._open:
            return False
        while True:
            if self._next >= self.n and not self.loop:
                self._grabbed = None
                return False
            i = self._next
            if self.realtime:
                if self._t0 is None:
                    self._t0 = time.monotonic() - i / self.fps
                due = self._t0 + i / self.fps + self.latency
                now = time.monotonic()
                if now < due:
                    time.sleep(due - now)
                else:
                    # a reader that is late finds only the newest frame buffered
                    newest = int(math.floor((now - self._t0 - self.latency) * self.fps))
                    if newest > i:
                        i = newest if (self.loop or newest < self.n) else self.n - 1
            self._next = i + 1
            if i in self.drop:
                continue
            self._grabbed = i
            self.delivered.append(i)
            return True

    def retrieve(self, image: np.ndarray | None = None, flag: int = 0) -> tuple[bool, np.ndarray | None]:
        if self._grabbed is None:
            return False, None
        return True, self._frame(self._grabbed).copy()

    def read(self, image: np.ndarray | None = None) -> tuple[bool, np.ndarray | None]:
        if not self.grab():
            return False, None
        return self.retrieve()

    def get(self, prop: int) -> float:
        if prop == cv2.CAP_PROP_FPS:
            return float(self.fps)
        if prop == cv2.CAP_PROP_FRAME_WIDTH:
            return float(self.size[0])
        if prop == cv2.CAP_PROP_FRAME_HEIGHT:
            return float(self.size[1])
        if prop == cv2.CAP_PROP_FRAME_COUNT:
            return -1.0 if self.realtime else float(self.n)
        if prop == cv2.CAP_PROP_POS_FRAMES:
            return float(self._next)
        if prop == cv2.CAP_PROP_POS_MSEC:
            if self._grabbed is None:
                return 0.0
            if self.realtime and self._t0 is not None:
                return (self._t0 + self._grabbed / self.fps) * 1000.0
            return self._grabbed / self.fps * 1000.0
        return float(self._props.get(prop, 0.0))

    def set(self, prop: int, value: float) -> bool:
        if prop in (cv2.CAP_PROP_AUTO_EXPOSURE, cv2.CAP_PROP_EXPOSURE):
            self._props[prop] = float(value)
            return True
        return False

    def release(self) -> None:
        self._open = False


def write_video(
    frames: "WandScene | Sequence[np.ndarray]",
    path: str | os.PathLike,
    fps: float | None = None,
    fourcc: str | None = None,
) -> Path:
    """Write frames to a video file the FFmpeg backend can read back.

    Parameters
    ----------
    frames : WandScene or sequence of numpy.ndarray
        A scene (all its frames, at its rate) or uint8 BGR frames.
    path : path-like
        Output; the extension picks the codec from :data:`WORKING_CODECS`
        (``.avi`` MJPG, ``.mp4`` mp4v, ``.mkv`` FFV1 lossless) unless
        ``fourcc`` is given.
    fps : float, optional
        Frame rate (default the scene's, or 30).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    WandError
        No codec for the extension, or the writer cannot be opened.
    """
    p = Path(path)
    ext = p.suffix.lower()
    code = fourcc or WORKING_CODECS.get(ext)
    if code is None:
        raise WandError(f"write_video: no codec known for {ext!r}; use one of {', '.join(WORKING_CODECS)} or pass fourcc=")
    if isinstance(frames, WandScene):
        rate = frames.fps if fps is None else fps
        size = frames.camera.size
        it = (frames.render(i) for i in range(frames.n_frames))
    else:
        rate = 30.0 if fps is None else fps
        first = frames[0]
        size = (first.shape[1], first.shape[0])
        it = iter(frames)
    writer = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*code), float(rate), size)
    if not writer.isOpened():
        raise WandError(f"write_video: cannot open a {code} writer for {p}")
    try:
        for f in it:
            writer.write(f)
    finally:
        writer.release()
    return p


# -- calibration boards -------------------------------------------------------------------------
def board_texture(board: str, cols: int, rows: int, *, px_per_square: int = 40, dictionary: str = "4X4_50", marker_ratio: float = 0.7) -> tuple[np.ndarray, "cv2.aruco.CharucoBoard | None"]:
    """Image of a calibration board (with one square of white margin) and the ChArUco board object.

    ``cols`` x ``rows`` are squares; a chessboard has (cols-1) x (rows-1) inner corners.
    """
    margin = px_per_square
    if board == "chessboard":
        yy, xx = np.mgrid[0:rows, 0:cols]
        cells = ((xx + yy) % 2 == 0).astype(np.uint8) * 255
        img = cv2.resize(255 - cells, (cols * px_per_square, rows * px_per_square), interpolation=cv2.INTER_NEAREST)
        cb = None
    elif board == "charuco":
        cb = cv2.aruco.CharucoBoard((cols, rows), 1.0, marker_ratio, aruco_dictionary(dictionary))
        img = cb.generateImage((cols * px_per_square, rows * px_per_square), marginSize=0, borderBits=1)
    else:
        raise WandError(f"board {board!r}: expected 'chessboard' or 'charuco'")
    out = np.full((img.shape[0] + 2 * margin, img.shape[1] + 2 * margin), 255, np.uint8)
    out[margin:-margin, margin:-margin] = img
    return out, cb


def render_board_views(
    camera: CameraModel,
    board: str = "chessboard",
    cols: int = 10,
    rows: int = 7,
    square: float = 0.03,
    n_views: int = 15,
    *,
    noise: float = 1.0,
    seed: int = 0,
    dictionary: str = "4X4_50",
) -> list[np.ndarray]:
    """Render a board from ``n_views`` poses spread over the image (uint8 grey frames).

    Parameters
    ----------
    camera : CameraModel
        The camera to render with (its intrinsics are what calibration must recover).
    board : {"chessboard", "charuco"}
    cols, rows : int
        Squares across and down.
    square : float
        Square side in metres.
    n_views : int
    noise : float
        Sensor noise std, grey levels.
    """
    rng = np.random.default_rng(seed)
    tex, _ = board_texture(board, cols, rows, dictionary=dictionary)
    tex_f = 30.0 + (220.0 - 30.0) * tex.astype(np.float32) / 255.0
    extent = ((cols + 2) * square, (rows + 2) * square)
    lens = _Lens(camera)
    w, h = camera.size
    views = []
    bw = cols * square
    for k in range(n_views):
        dist = rng.uniform(0.45, 0.8) * bw / 0.3
        ang = np.radians(rng.uniform(-35, 35, size=2))
        spin = np.radians(rng.uniform(-20, 20))
        Rt = cv2.Rodrigues(np.array([ang[0], ang[1], spin]))[0] @ cv2.Rodrigues(FACING)[0]
        # aim at a spread of image points
        u = rng.uniform(0.3, 0.7) * w
        v = rng.uniform(0.3, 0.7) * h
        ray = np.linalg.solve(camera.K, [u, v, 1.0])
        tvec = ray / np.linalg.norm(ray) * dist
        canvas = np.full((lens.canvas_size[1], lens.canvas_size[0], 3), 90.0, np.float32)
        draw_plane(canvas, lens, tex_f, extent, cv2.Rodrigues(Rt)[0].ravel(), tvec, ss=3)
        img = lens.to_sensor(canvas)[:, :, 0]
        img = img + rng.normal(0, noise, img.shape).astype(np.float32)
        views.append(np.clip(img + 0.5, 0, 255).astype(np.uint8))
    return views
