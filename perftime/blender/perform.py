"""The recording and matching logic of the modal ``perftime.perform`` operator, without Blender.

The operator turns Blender events into calls on a :class:`PerformSession`
(:meth:`~PerformSession.press`, :meth:`~PerformSession.move`,
:meth:`~PerformSession.release`) and draws what
:meth:`PerformSession.overlay` returns; tests drive the same session with
synthetic events.

Times: Blender's Python events carry no timestamp, so the operator stamps
each event with ``time.perf_counter()`` as its handler receives it (seconds,
monotonic).  With the animation played at ``playback_speed`` (0.25–1) beside
the stroke, performance times are multiplied by that speed to give
animation time (written in the take's header, as every perftime recording
does, so ``perftime retime`` scales them back the same way).

Positions: region pixels of the 3D viewport (Blender: origin bottom-left)
are mapped by :class:`PixelMap` into pixels of the view the path is
matched in (the scene camera's render frame, or the region itself),
origin top-left, y down.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples

PLAYBACK_SPEEDS = (0.25, 0.5, 0.75, 1.0)


@dataclass
class PixelMap:
    """Region pixels (origin bottom-left, y up) to view pixels (origin top-left, y down).

    ``view = (region - origin) * scale`` with the y axis flipped inside the
    frame: ``x_v = (x_r - x0) * sx``, ``y_v = (y0 + h - y_r) * sy`` where
    ``(x0, y0, w, h)`` is the frame in region pixels and ``sx = W / w``,
    ``sy = H / h`` for a view of ``W x H`` pixels.

    Attributes
    ----------
    x0, y0, w, h : float
        The view's frame inside the region, region pixels (bottom-left corner, size).
    width, height : int
        The view's size, pixels.
    """

    x0: float
    y0: float
    w: float
    h: float
    width: int
    height: int

    @classmethod
    def identity(cls, width: int, height: int) -> "PixelMap":
        """The region is the view."""
        return cls(0.0, 0.0, float(width), float(height), int(width), int(height))

    def to_view(self, x: float, y: float) -> tuple[float, float]:
        """Region pixel to view pixel."""
        return (x - self.x0) * self.width / self.w, (self.y0 + self.h - y) * self.height / self.h

    def to_region(self, xy: np.ndarray) -> np.ndarray:
        """View pixels (m, 2) to region pixels (m, 2)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.column_stack([self.x0 + xy[:, 0] * self.w / self.width,
                                self.y0 + self.h - xy[:, 1] * self.h / self.height])


@dataclass
class PerformSession:
    """One performance over the viewport: record, match, apply or cancel.

    Attributes
    ----------
    rig : perftime.blender.model.Rig
    target : int
    view : retime.camera.View
        The view the take is matched (and saved) in.
    pixmap : PixelMap
    playback_speed : float
        Speed the animation plays at beside the stroke (0.25–1).
    method : str
        Correspondence method.
    values : callable, optional
        F-curve sampler (Blender's ``FCurve.evaluate`` in the operator).
    """

    rig: Any
    target: int
    view: Any
    pixmap: PixelMap
    playback_speed: float = 1.0
    method: str = "auto"
    values: Any = None
    tablet: bool = False
    samples: list[tuple] = field(default_factory=list)
    state: str = "ready"  # ready -> drawing -> done (-> applied | cancelled)
    result: Any = None
    error: str | None = None
    motion: Any = None
    scene_file: Path | None = None
    scene_note: str | None = None

    def __post_init__(self) -> None:
        if not 0.25 <= self.playback_speed <= 1.0:
            raise ValueError(f"playback_speed {self.playback_speed!r}: expected 0.25 to 1")
        from perftime.blender.model import rig_motion_path

        if self.motion is None:
            self.motion = rig_motion_path(self.rig, self.target, self.view, self.values)

    # ------------------------------------------------------------- events
    def _add(self, t: float, x: float, y: float, pressure: float | None, tilt: tuple[float, float] | None,
             down: bool) -> None:
        vx, vy = self.pixmap.to_view(x, y)
        self.samples.append((float(t), vx, vy, pressure, tilt, down))

    def press(self, t: float, x: float, y: float, pressure: float | None = None,
              tilt: tuple[float, float] | None = None) -> None:
        """Pen down / mouse button pressed at region pixel (x, y), time ``t`` seconds."""
        if self.state in ("applied", "cancelled"):
            return
        self.samples.clear()
        self.result = None
        self.error = None
        self.state = "drawing"
        self._add(t, x, y, pressure, tilt, True)

    def move(self, t: float, x: float, y: float, pressure: float | None = None,
             tilt: tuple[float, float] | None = None) -> None:
        """Pointer moved; recorded only while drawing."""
        if self.state == "drawing":
            if self.samples and t <= self.samples[-1][0]:
                t = self.samples[-1][0] + 1e-6  # two events stamped alike: keep order
            self._add(t, x, y, pressure, tilt, True)

    def release(self, t: float, x: float, y: float) -> None:
        """Pen up / button released: the stroke ends and is matched."""
        if self.state != "drawing":
            return
        self.move(t, x, y, self.samples[-1][3] if self.samples else None, self.samples[-1][4] if self.samples else None)
        self.state = "done"
        self.match()

    # ------------------------------------------------------------- matching
    def take_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(animation-time seconds (n,), any origin; view pixels (n, 2)) of the stroke."""
        if not self.samples:
            return np.zeros(0), np.zeros((0, 2))
        # exactly what load_performance gives back from the saved take (times x playback speed)
        t = np.array([s[0] for s in self.samples]) * self.playback_speed
        xy = np.array([[s[1], s[2]] for s in self.samples])
        return t, xy

    def match(self):
        """Match the stroke to the path (nothing is written); sets :attr:`result` or :attr:`error`."""
        from perftime.blender.model import retime_rig
        from retime.retime import RetimeOptions

        t, xy = self.take_arrays()
        try:
            self.result = retime_rig(self.rig, self.target, self.view, t, xy, RetimeOptions(method=self.method),
                                     values=self.values, motion=self.motion)
            self.error = None
        except Exception as exc:  # the overlay says what went wrong; Enter is refused
            self.result = None
            self.error = str(exc)
        return self.result

    def cancel(self) -> None:
        """Esc: nothing changes."""
        self.state = "cancelled"

    # ------------------------------------------------------------- takes
    def samples_array(self) -> np.ndarray:
        """The stroke as perftime samples (``SAMPLE_DTYPE``), times in seconds of the performer's clock."""
        s = empty_samples(len(self.samples))
        if not self.samples:
            return s
        s["t"] = [r[0] for r in self.samples]
        s["x"] = [r[1] for r in self.samples]
        s["y"] = [r[2] for r in self.samples]
        if self.tablet:
            s["pressure"] = [np.nan if r[3] is None else r[3] for r in self.samples]
            tilt = np.array([[np.nan, np.nan] if r[4] is None else r[4] for r in self.samples], dtype=np.float64)
            # Blender's tilt is -1..1 per axis (the sine of the pen's lean); stored in degrees
            s["tilt_x"] = np.degrees(np.arcsin(np.clip(tilt[:, 0], -1, 1)))
            s["tilt_y"] = np.degrees(np.arcsin(np.clip(tilt[:, 1], -1, 1)))
        s["buttons"] = 1
        s["flags"] = FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT
        return s

    def header(self, *, scene: str | None = None, target: str | None = None, extra: dict | None = None) -> dict:
        """A native-recording header that lets ``perftime retime`` reproduce the match."""
        from capture.info import DeviceInfo
        from replay.native import make_header

        dev = DeviceInfo(scheme="blender", name="Blender 3D viewport" + (" (tablet)" if self.tablet else " (mouse)"),
                         units="pixels", dims=2,
                         ranges={"x": (0.0, float(self.view.width)), "y": (0.0, float(self.view.height))},
                         timestamp_source="host", has_pressure=self.tablet, has_tilt=self.tablet,
                         extra={"timestamps": "time.perf_counter() when the modal handler received the event"})
        return make_header(dev.to_dict(), playback_speed=float(self.playback_speed), scene=scene, target=target,
                           view=self.view.name, viewport=[int(self.view.width), int(self.view.height)],
                           extra={"blender": {**dict(extra or {}), "view": self.view.describe()}})

    def save(self, folder: str | Path, *, export_scene: bool = True, **header_fields) -> Path:
        """Write the stroke as the next ``take-NNN.perf`` in ``folder`` (created if needed).

        With ``export_scene``, the target's rig and the view's camera are
        also written beside it as ``take-NNN.perftime.json`` (a perftime
        scene, before retiming) where perftime's scene model can hold them,
        so ``perftime retime take-NNN.perftime.json take-NNN.perf --target
        NAME`` retimes the same keys from the command line;
        :attr:`scene_file` is then its path, else None and
        :attr:`scene_note` says why.
        """
        from replay.native import write_recording

        d = Path(folder)
        d.mkdir(parents=True, exist_ok=True)
        path = next_take_path(d)
        write_recording(path, self.samples_array(), self.header(**header_fields))
        self.scene_file, self.scene_note = None, None
        if export_scene:
            from perftime.blender.model import RigError, rig_to_scene
            from scenefiles.native import save_native

            try:
                scene, _name = rig_to_scene(self.rig, self.target, self.view)
                self.scene_file = path.with_suffix(".perftime.json")
                save_native(scene, self.scene_file, overwrite=True)
            except RigError as exc:
                self.scene_note = str(exc)
        return path

    # ------------------------------------------------------------- drawing data
    def overlay(self) -> dict:
        """What the viewport shows, in region pixels (origin bottom-left).

        Returns
        -------
        dict
            ``path`` (m, 2) the motion path; ``keys`` list of (number, (x, y));
            ``stroke`` (n, 2); ``links`` list of (path xy, stroke xy, confidence, number);
            ``status`` a line of text.
        """
        pm = self.pixmap
        m = self.motion
        path = pm.to_region(m.screen)
        key_frames = self.rig.key_frames(self.target)
        key_t = key_frames / self.rig.fps
        idx = np.clip(np.searchsorted(m.t, key_t), 0, len(m.t) - 1)
        keys = [(k + 1, tuple(path[i])) for k, i in enumerate(idx)]
        stroke = pm.to_region(np.array([[s[1], s[2]] for s in self.samples])) if self.samples else np.zeros((0, 2))
        links = []
        if self.result is not None:
            res = self.result.result
            tp = res.timing
            for k, p in enumerate(res.correspondence.pairs):
                a = pm.to_region(m.screen[p.motion][None])[0]
                b = pm.to_region(tp.screen[p.timing][None])[0]
                links.append((tuple(a), tuple(b), float(p.confidence), k))
        if self.error:
            status = f"perftime: {self.error}"
        elif self.result is not None:
            from retime.retime import fit_warnings

            doubt = fit_warnings(self.result.result)
            status = (f"perftime: {len(links)} correspondences, confidence {self.result.confidence:.2f} — "
                      + (f"WARNING: {doubt[0]} — " if doubt else "")
                      + "Enter applies, draw again to retake, Esc cancels")
        elif self.state == "drawing":
            status = "perftime: drawing… release to match"
        else:
            status = (f"perftime: trace the path at the speed you want (playback {self.playback_speed:g}x) — "
                      "Esc cancels")
        return {"path": path, "keys": keys, "stroke": stroke, "links": links, "status": status}


def next_take_path(folder: Path) -> Path:
    """The next free ``take-NNN.perf`` in ``folder``."""
    n = 0
    for f in Path(folder).glob("take-*.perf"):
        m = re.fullmatch(r"take-(\d+)\.perf", f.name)
        if m:
            n = max(n, int(m.group(1)))
    return Path(folder) / f"take-{n + 1:03d}.perf"


def takes_dir(blend_path: str | Path) -> Path:
    """``NAME.takes/`` beside ``NAME.blend``."""
    p = Path(blend_path)
    return p.with_name(p.stem + ".takes")


def confidence_colour(c: float) -> tuple[float, float, float, float]:
    """Red (0) through yellow to green (1), RGBA in 0..1."""
    c = float(min(max(c, 0.0), 1.0))
    return (min(1.0, 2 * (1 - c)), min(1.0, 2 * c), 0.1, 1.0)

