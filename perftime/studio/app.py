"""The studio window (pygame): look, perform, see the match, fix it, preview, save.

:class:`Studio` is driven one frame at a time by :meth:`Studio.step`, so the
same code runs interactively (:meth:`Studio.run`) and headless in the tests
(``SDL_VIDEODRIVER=dummy``, events posted to pygame's queue or handed to
``step``).  All state lives in a :class:`~perftime.studio.session.Session`;
this module is input handling and drawing.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from capture.clock import HostClock
from capture.samples import FLAG_CONTACT, FLAG_VALID
from perftime.studio.session import PLAYBACK_SPEEDS, LiveMatch, Session, StudioError

LOOK, ARMED, RECORDING, MATCHING, EDIT, SPAN, ORBIT = "look", "armed", "recording", "matching", "edit", "span", "orbit"

MODE_TITLES = {
    LOOK: "look",
    ARMED: "perform: ready",
    RECORDING: "perform: recording",
    MATCHING: "matching the take",
    EDIT: "fix the match",
    SPAN: "select keys for a partial retake",
    ORBIT: "orbit the view",
}

#: (keys, what they do) shown by the help overlay (H or F1); also the README's table
HELP = [
    ("H / F1", "show or hide this help"),
    ("Esc", "leave the current mode (cancels a take in progress, a pending edit, a selection)"),
    ("P", "perform: then draw with the mouse (press, trace, release) or the device's pen; "
          "devices without a pen: Space starts and stops"),
    ("[  ]", "playback speed while performing: 0.25, 0.5, 0.75, 1x (times are scaled back)"),
    ("G", "play the animation beside the stroke while performing (on/off)"),
    ("E", "fix the match: click a number to select it, drag it along either path to move it, "
          "Del to delete it; click the path then the take (or the take then the path) to add one"),
    ("K", "partial retake: click two keys (on the path or the timeline), then P performs only that span"),
    (",  .", "seam overlap of a partial retake: -/+ 0.1 s of animation time"),
    ("M", "next matching method (auto, minmax, curvature, contour, hybrid)"),
    ("T / click a grey path", "next target / choose that node as the target"),
    ("V", "next view: front, side, top, fit (the plane of the path), orbit, the scene's cameras"),
    ("O", "orbit: arrow keys or drag turn the view; Enter or Esc leaves"),
    ("Space", "play or pause the preview (the retimed animation)"),
    ("L / C", "loop the preview / compare with the original (hollow dot)"),
    ("-  =", "preview speed 0.25 .. 2x"),
    ("Left / Right, Home", "scrub the preview one frame; back to the start; click or drag the timeline"),
    ("Ctrl+Z / Ctrl+Y", "undo / redo (takes, edits, retakes, methods, views)"),
    ("Ctrl+S", "save the retimed scene beside the input as NAME-retimed.EXT (never over the input)"),
    ("Ctrl+E", "export the take as a performance CSV (next to its recording)"),
    ("Q / close", "quit (asks again if the retiming is not saved)"),
]

BG = (22, 24, 30)
PANEL = (32, 35, 44)
GRID = (44, 48, 60)
PATH = (80, 150, 255)
PATH_DIM = (70, 78, 98)
TAKE = (255, 150, 40)
LIVE = (255, 205, 120)
KEY = (240, 240, 240)
TEXT = (225, 228, 235)
DIM = (140, 146, 160)
SEL = (255, 255, 255)
SPANC = (120, 90, 200)
ORIG = (170, 170, 180)
GOOD, WARN, BAD = (90, 200, 110), (240, 200, 60), (235, 80, 70)


def confidence_colour(c: float) -> tuple[int, int, int]:
    """Red (0) through yellow (0.5) to green (1)."""
    c = float(min(max(c, 0.0), 1.0))
    if c < 0.5:
        a, b, f = BAD, WARN, c / 0.5
    else:
        a, b, f = WARN, GOOD, (c - 0.5) / 0.5
    return tuple(int(a[i] + (b[i] - a[i]) * f) for i in range(3))  # type: ignore[return-value]


@dataclass
class Layout:
    """Window areas in window pixels, recomputed from the window size every frame."""

    w: int
    h: int
    ui: float
    top: tuple[int, int, int, int]
    canvas: tuple[int, int, int, int]
    panel: tuple[int, int, int, int]
    timeline: tuple[int, int, int, int]
    scale: float
    ox: float
    oy: float


def _pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


def _warm_up(method: str):
    """Load the compiled matching kernels in the background while the user looks (~0.6 s from numba's cache)."""
    import threading

    def work() -> None:
        try:
            from retime.camera import preset_view
            from retime.correspondence import correspond
            from retime.paths import MotionPath, TimingPath, arc_length

            t = np.linspace(0.0, 1.0, 64)
            w = np.column_stack([t, np.sin(6 * t), 0 * t])
            v = preset_view("front", w, 640, 480)
            sc = v.project(w)
            correspond(method, MotionPath(t, w, sc, arc_length(sc), v), TimingPath.from_arrays(t ** 1.3, sc + 0.5))
        except Exception:  # only a warm-up: the real match reports its own errors
            pass

    th = threading.Thread(target=work, name="perftime-warm-up", daemon=True)
    th.start()
    return th


class Studio:
    """The studio window.

    Parameters
    ----------
    session : Session
    device : str, optional
        Device URL for takes (default the mouse); ``sim:path?...`` is a
        simulated pen tracing the path being performed.
    size : (int, int)
        Initial window size, pixels (resizable).
    record : bool
        Save every take as a recording in ``SCENE.takes/``.
    clock : HostClock, optional
        Time source (tests pass a controllable one).
    takes_dir : Path, optional
        Where takes are recorded (default ``SCENE.takes/``).
    output : Path, optional
        Where Ctrl+S saves (default ``SCENE-retimed.EXT`` beside the scene).
    force : bool
        Allow ``output`` to be the input scene.
    background_match : bool, optional
        Match a finished take on a worker thread while the window keeps
        drawing (default: yes, except on a :class:`~perftime.studio.tour.ManualClock`).
    """

    def __init__(self, session: Session, *, device: str | None = None, size: tuple[int, int] = (1400, 880),
                 record: bool = True, clock: Any = None, takes_dir: Path | None = None,
                 output: Path | None = None, force: bool = False, background_match: bool | None = None) -> None:
        pg = _pygame()
        self.pg = pg
        self.s = session
        self.clock = clock or HostClock()
        from perftime.studio.inputs import is_mouse, open_input

        # a device opens before the window, so a bad URL is reported without a window flashing up
        self.input = None if is_mouse(device) else open_input(device, session.viewport, self.clock, self.to_view_from_window)
        self.record = record
        self.takes_dir = takes_dir
        self.output = output
        self.force = force
        # a scripted session (a clock that moves only when told) matches in the frame, so every run is the same
        scripted = bool(getattr(self.clock, "scripted", False))
        self.background_match = (not scripted) if background_match is None else background_match
        self._matching = None
        self.mode = LOOK
        self.help = False
        self.running = True
        self.message = "P to perform over the path, H for help"
        self.message_level = "info"
        self._fonts: dict[int, Any] = {}
        # perform
        self.speed = 1.0
        self.ghost = True
        self.take_parts: list[np.ndarray] = []
        self.take_started = 0.0
        self.take_by_contact = True
        self.recorder = None
        self.live: LiveMatch | None = None
        self.span: tuple[float, float] | None = None
        self.span_first: int | None = None
        self.overlap = 0.2
        # edit
        self.selected: int | None = None
        self.drag: tuple[int, str] | None = None  # (number, "motion"|"take")
        self.drag_pos: tuple[float, float] | None = None
        self.drag_from: tuple[float, float] | None = None
        self.pending: tuple[str, int] | None = None  # ("motion"|"take", sample) of a half-made pair
        self.hover: tuple[int, str] | None = None
        # preview
        self.playing = False
        self.loop = True
        self.compare = False
        self.preview_speed = 1.0
        self.preview_t = session.time_range()[0]
        self.scrubbing = False
        # orbit
        self.orbit = (30.0, 20.0)
        self.orbit_drag: tuple[float, float] | None = None
        self.orbit_preview: tuple[float, float] | None = None
        self.quit_armed = False
        self._last = time.perf_counter()
        self._timing_cache: tuple[Any, np.ndarray] | None = None
        self._cand_cache: tuple[Any, dict] | None = None
        self.frame_times: list[float] = []
        pg.display.init()
        pg.font.init()
        self.surface = pg.display.set_mode(size, pg.RESIZABLE)
        pg.display.set_caption(f"perftime studio — {session.scene_path.name}")
        if self.input is None:
            self.input = open_input(device, session.viewport, self.clock, self.to_view_from_window)
        self.layout = self._layout()
        self._warm = _warm_up(session.method)

    # ------------------------------------------------------------------ geometry
    def _layout(self) -> Layout:
        w, h = self.surface.get_size()
        ui = max(0.6, min(w / 1400, h / 880))
        top_h = int(30 * ui)
        tl_h = max(int(110 * ui), 70)
        pw = int(min(max(0.24 * w, 230), 380))
        top = (0, 0, w, top_h)
        panel = (w - pw, top_h, pw, h - top_h)
        canvas = (0, top_h, w - pw, h - top_h - tl_h)
        timeline = (0, h - tl_h, w - pw, tl_h)
        W, H = self.s.viewport
        cw, ch = max(canvas[2], 1), max(canvas[3], 1)
        sc = min(cw / W, ch / H)
        ox = canvas[0] + (cw - sc * W) / 2
        oy = canvas[1] + (ch - sc * H) / 2
        return Layout(w, h, ui, top, canvas, panel, timeline, sc, ox, oy)

    def to_window(self, xy: np.ndarray) -> np.ndarray:
        """Viewport pixels (n, 2) -> window pixels (n, 2)."""
        L = self.layout
        xy = np.asarray(xy, dtype=np.float64)
        return np.column_stack([L.ox + L.scale * xy[..., 0], L.oy + L.scale * xy[..., 1]]) if xy.ndim == 2 else \
            np.array([L.ox + L.scale * xy[0], L.oy + L.scale * xy[1]])

    def to_view_from_window(self, x: float, y: float) -> tuple[float, float]:
        """Window pixels -> viewport pixels."""
        L = self.layout
        return ((x - L.ox) / L.scale, (y - L.oy) / L.scale)

    def window_of_view(self, x: float, y: float) -> tuple[int, int]:
        """Viewport pixels -> window pixels, rounded (for tests that click on things)."""
        p = self.to_window(np.array([x, y]))
        return int(round(p[0])), int(round(p[1]))

    def _font(self, size: float):
        n = max(9, int(size))
        if n not in self._fonts:
            self._fonts[n] = self.pg.font.Font(None, n)
        return self._fonts[n]

    # ------------------------------------------------------------------ messages
    def say(self, text: str, level: str = "info") -> None:
        self.message, self.message_level = text, level

    # ------------------------------------------------------------------ frames
    def step(self, events: list[Any] | None = None, dt: float | None = None) -> bool:
        """One frame: handle events, read the input, advance playback, draw. Returns False once quitting."""
        pg = self.pg
        t0 = time.perf_counter()
        if events is None:
            events = pg.event.get()
        if dt is None:
            dt = min(t0 - self._last, 0.1)
        self._last = t0
        cur = pg.display.get_surface()  # a resized window may hand out a new display surface
        if cur is not None:
            self.surface = cur
        self.layout = self._layout()
        for ev in events:
            try:
                self._handle(ev)
            except StudioError as exc:
                self.say(str(exc), "error")
            except Exception as exc:  # never lose the session to one bad action
                self.say(f"{type(exc).__name__}: {exc}", "error")
        self._poll(events)
        self._advance(dt)
        self.draw()
        pg.display.flip()
        self.frame_times.append(time.perf_counter() - t0)
        del self.frame_times[:-600]
        return self.running

    def run(self, fps: int = 60) -> int:
        """The interactive loop; returns an exit code."""
        clock = self.pg.time.Clock()
        try:
            while self.step():
                # while recording, poll as often as frames allow: mouse samples are stamped when polled
                clock.tick(max(fps, 500) if self.mode == RECORDING else fps)
        finally:
            self.close()
        return 0

    def close(self) -> None:
        """Stop a recording in progress (it stays on disk), release the input, close the window."""
        self._stop_recorder("studio closed")
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        try:
            self.input.close()
        except Exception:
            pass
        try:
            self.pg.display.quit()
        except Exception:
            pass

    def screenshot(self, path: str | Path) -> Path:
        """Write the window as a PNG (atomically)."""
        import io

        from atomicio import write_atomic

        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        png = io.BytesIO()
        self.pg.image.save(self.surface, png, "png")
        write_atomic(p, png.getvalue())
        return p

    # ------------------------------------------------------------------ input: keys and mouse
    def _handle(self, ev: Any) -> None:
        pg = self.pg
        if ev.type == pg.QUIT:
            self._quit()
        elif ev.type == pg.KEYDOWN:
            self._key(ev)
        elif ev.type == pg.MOUSEBUTTONDOWN and ev.button == 1:
            self._press(ev.pos)
        elif ev.type == pg.MOUSEMOTION:
            self._motion(ev.pos, getattr(ev, "buttons", (0, 0, 0)))
        elif ev.type == pg.MOUSEBUTTONUP and ev.button == 1:
            self._release(ev.pos)

    def _quit(self) -> None:
        if self.s.unsaved and not self.quit_armed:
            self.quit_armed = True
            self.say("the retiming is not saved: Ctrl+S saves it; Q (or close) again quits without saving", "warn")
            return
        self.running = False

    def _key(self, ev: Any) -> None:
        pg = self.pg
        k, mod = ev.key, getattr(ev, "mod", 0)
        ctrl = bool(mod & (pg.KMOD_CTRL | pg.KMOD_META))
        if k != pg.K_q:
            self.quit_armed = False
        if k == pg.K_ESCAPE:
            self._escape()
            return
        if k in (pg.K_h, pg.K_F1) and not ctrl:
            self.help = not self.help
            return
        if self.help:
            self.help = False
        if self.mode == MATCHING:
            self.say("matching the take ... (Esc cancels)", "warn")
            return
        if ctrl and self.mode in (ARMED, RECORDING):
            self.say("finish the take first (or Esc cancels it)", "warn")
            return
        if ctrl:
            if k == pg.K_z and mod & pg.KMOD_SHIFT or k == pg.K_y:
                self.say(f"redone: {self.s.redo()}")
                self._after_change()
            elif k == pg.K_z:
                self.say(f"undone: {self.s.undo()}")
                self._after_change()
            elif k == pg.K_s:
                self._save()
            elif k == pg.K_e:
                self._export()
            return
        if self.mode == RECORDING:
            if k == pg.K_SPACE and not self.take_by_contact:
                self._finish_take()
            return
        if self.mode == ARMED:
            if k == pg.K_SPACE:
                self._start_take(by_contact=False)
            return
        if self.mode == ORBIT:
            steps = {pg.K_LEFT: (-5, 0), pg.K_RIGHT: (5, 0), pg.K_UP: (0, 5), pg.K_DOWN: (0, -5)}
            if k in steps:
                da, de = steps[k]
                self._set_orbit(self.orbit[0] + da, self.orbit[1] + de)
                return
            if k in (pg.K_RETURN, pg.K_KP_ENTER, pg.K_o):
                self.mode = LOOK
                self.say(f"view {self.s.view_spec}")
                return
        if k == pg.K_q:
            self._quit()
        elif k == pg.K_p:
            self._arm()
        elif k == pg.K_e:
            if self.s.state.take is None:
                if self.s.result is not None:
                    raise StudioError("the take was matched in another view or for another target: "
                                      "Ctrl+Z goes back to it, or perform again (P)")
                raise StudioError("no take to fix yet: perform first (P)")
            self.mode = EDIT if self.mode != EDIT else LOOK
            self.selected = self.pending = None
            if self.mode == EDIT:
                self.say("click a number to select it (Del deletes, drag moves); click the path then the take to add one")
        elif k == pg.K_k:
            self.mode = SPAN
            self.span_first = None
            self.say("click the first key of the span (on the path or the timeline)")
        elif k == pg.K_o:
            self.mode = ORBIT
            self._set_orbit(*self.orbit)
            self.say("orbit: arrow keys or drag; Enter leaves")
        elif k == pg.K_v:
            self._next_view()
        elif k == pg.K_t:
            c = self.s.candidates
            i = c.index(self.s.target_name) if self.s.target_name in c else -1
            self._set_target(c[(i + 1) % len(c)])
        elif k == pg.K_m:
            self._next_method()
        elif k == pg.K_g:
            self.ghost = not self.ghost
            self.say(f"animation beside the stroke while performing: {'on' if self.ghost else 'off'}")
        elif k in (pg.K_LEFTBRACKET, pg.K_RIGHTBRACKET):
            sp = list(PLAYBACK_SPEEDS)
            i = min(range(len(sp)), key=lambda j: abs(sp[j] - self.speed))
            i = max(0, i - 1) if k == pg.K_LEFTBRACKET else min(len(sp) - 1, i + 1)
            self.speed = sp[i]
            self.say(f"playback speed while performing {self.speed:g}x")
        elif k in (pg.K_COMMA, pg.K_PERIOD):
            self.overlap = max(0.0, round(self.overlap + (0.1 if k == pg.K_PERIOD else -0.1), 3))
            self.say(f"seam overlap {self.overlap:.1f} s")
        elif k == pg.K_SPACE:
            self.playing = not self.playing
            lo, hi = self.s.time_range()
            if self.playing and self.preview_t >= hi:
                self.preview_t = lo
        elif k == pg.K_l:
            self.loop = not self.loop
            self.say(f"loop {'on' if self.loop else 'off'}")
        elif k == pg.K_c:
            self.compare = not self.compare
            self.say(f"compare with the original: {'on' if self.compare else 'off'}")
        elif k in (pg.K_MINUS, pg.K_EQUALS, pg.K_PLUS, pg.K_KP_MINUS, pg.K_KP_PLUS):
            f = 0.5 if k in (pg.K_MINUS, pg.K_KP_MINUS) else 2.0
            self.preview_speed = float(min(2.0, max(0.25, self.preview_speed * f)))
            self.say(f"preview speed {self.preview_speed:g}x")
        elif k in (pg.K_LEFT, pg.K_RIGHT):
            lo, hi = self.s.time_range()
            self.playing = False
            self.preview_t = float(min(hi, max(lo, self.preview_t + (1 / 24 if k == pg.K_RIGHT else -1 / 24))))
        elif k == pg.K_HOME:
            self.preview_t = self.s.time_range()[0]
        elif k in (pg.K_DELETE, pg.K_BACKSPACE) and self.mode == EDIT:
            if self.selected is None:
                raise StudioError("select a correspondence first (click its number)")
            n = self.selected
            self.s.remove_pair(n)
            self.selected = None
            self.say(f"correspondence {n} deleted; the rest matched again")
            self._after_change()

    def _escape(self) -> None:
        if self.help:
            self.help = False
        elif self.mode == MATCHING:
            self._matching = None  # its result is dropped when it arrives
            self.mode = LOOK
            self.take_parts = []
            self.say("match cancelled (the take's recording is kept)")
        elif self.mode == RECORDING:
            self._cancel_take()
        elif self.mode == ARMED:
            self.input.disarm()
            self.mode = LOOK
            self.say("perform cancelled")
        elif self.mode == EDIT:
            if self.pending is not None or self.selected is not None or self.drag is not None:
                self.pending = self.selected = self.drag = None
                self.say("selection cleared (Esc again leaves fixing)")
            else:
                self.mode = LOOK
                self.say("left fixing")
        elif self.mode == SPAN:
            self.mode = LOOK
            self.span_first = None
            self.say("left span selection" + (f"; P retakes {self._span_text()}" if self.span else ""))
        elif self.mode == ORBIT:
            self.mode = LOOK
        elif self.playing:
            self.playing = False
        elif self.span is not None:
            self.span = None
            self.say("span cleared: P performs the whole path")
        else:
            self.say("Esc leaves a mode; you are already looking (Q quits)")

    def _after_change(self) -> None:
        self.selected = None if self.selected is None or self.selected >= len(self.s.pairs()) else self.selected
        lo, hi = self.s.time_range()
        self.preview_t = float(min(hi, max(lo, self.preview_t)))

    # mouse
    def _in_canvas(self, pos) -> bool:
        x, y, w, h = self.layout.canvas
        return x <= pos[0] < x + w and y <= pos[1] < y + h

    def _in_panel(self, pos) -> bool:
        x, y, w, h = self.layout.panel
        return x <= pos[0] < x + w and y <= pos[1] < y + h

    def _panel_click(self, pos) -> None:
        """A click on a panel row: choose that target, or the next view or method."""
        for (x, y, w, h), action in getattr(self, "panel_hits", []):
            if x <= pos[0] < x + w and y <= pos[1] < y + h:
                if action[0] == "target" and action[1] != self.s.target_name:
                    self._set_target(action[1])
                elif action[0] == "view":
                    self._next_view()
                elif action[0] == "method":
                    self._next_method()
                return

    def _next_view(self) -> None:
        specs = self.s.view_specs()
        cur = self.s.view_spec
        i = specs.index(cur) if cur in specs else -1
        self._set_view(specs[(i + 1) % len(specs)])

    def _next_method(self) -> None:
        from retime.correspondence import METHODS

        i = METHODS.index(self.s.method) if self.s.method in METHODS else -1
        self.s.set_method(METHODS[(i + 1) % len(METHODS)])
        self.say(f"method {self.s.method}" + ("; the take was matched again" if self.s.state.take is not None else ""))
        self._after_change()

    def _in_timeline(self, pos) -> bool:
        x, y, w, h = self.layout.timeline
        return x <= pos[0] < x + w and y <= pos[1] < y + h

    def _press(self, pos) -> None:
        if self.mode in (ARMED, RECORDING, MATCHING):
            return  # the take's own samples
        if self.help:
            self.help = False
            return
        if self._in_timeline(pos):
            if self.mode == SPAN:
                self._span_click_time(self._timeline_time(pos))
            else:
                self.scrubbing = True
                self.playing = False
                self.preview_t = self._timeline_time(pos)
            return
        if self._in_panel(pos):
            self._panel_click(pos)
            return
        if not self._in_canvas(pos):
            return
        v = self.to_view_from_window(*pos)
        if self.mode == ORBIT:
            self.orbit_drag = (float(pos[0]), float(pos[1]))
            return
        if self.mode == SPAN:
            k = self._nearest_key(v)
            if k is None:
                raise StudioError("click on a key (white diamond)")
            self._span_click_key(k)
            return
        if self.mode == EDIT:
            hit = self._hit_marker(v)
            if hit is not None:
                self.selected, side = hit
                self.drag = hit
                self.drag_pos = v
                self.drag_from = (float(pos[0]), float(pos[1]))
                self.pending = None
                self.say(f"correspondence {hit[0]} selected: drag to move it, Del deletes it")
                return
            side, sample, d = self._nearest_on_paths(v)
            if d > 20 / self.layout.scale:
                self.pending = None
                return
            if self.pending is None or self.pending[0] == side:
                self.pending = (side, sample)
                other = "take" if side == "motion" else "path"
                self.say(f"now click the {other} where this happened")
            else:
                m = sample if side == "motion" else self.pending[1]
                t = sample if side == "take" else self.pending[1]
                self.pending = None
                n = self.s.add_pair(m, t)
                self.selected = n
                self.say(f"correspondence {n} added and pinned; the rest matched again")
                self._after_change()
            return
        # look: click a grey path to choose that target
        name = self.s.pick_target(v, radius=14 / self.layout.scale)
        if name is not None and name != self.s.target_name:
            self._set_target(name)

    def _motion(self, pos, buttons) -> None:
        if self.scrubbing and buttons and buttons[0]:
            self.preview_t = self._timeline_time(pos)
        elif self.mode == EDIT:
            v = self.to_view_from_window(*pos)
            if self.drag is not None and buttons and buttons[0]:
                self.drag_pos = v
            else:
                self.hover = self._hit_marker(v)
        elif self.mode == ORBIT and self.orbit_drag is not None and buttons and buttons[0]:
            dx = pos[0] - self.orbit_drag[0]
            dy = pos[1] - self.orbit_drag[1]
            self.orbit_preview = (self.orbit[0] + 0.4 * dx, self.orbit[1] + 0.4 * dy)

    def _release(self, pos) -> None:
        self.scrubbing = False
        if self.mode == ORBIT and self.orbit_drag is not None:
            dx = pos[0] - self.orbit_drag[0]
            dy = pos[1] - self.orbit_drag[1]
            self.orbit_drag = None
            if abs(dx) + abs(dy) > 2:
                self._set_orbit(self.orbit[0] + 0.4 * dx, self.orbit[1] + 0.4 * dy)
            return
        if self.mode == EDIT and self.drag is not None:
            n, side = self.drag
            self.drag = None
            v = self.to_view_from_window(*pos)
            self.drag_pos = None
            fx, fy = getattr(self, "drag_from", (pos[0], pos[1]))
            if np.hypot(pos[0] - fx, pos[1] - fy) < 4:
                return  # a click (it selects), not a drag
            if side == "motion":
                i = self._nearest_sample(self.s.motion.screen, v, self._span_range())
                n2 = self.s.move_pair(n, motion_sample=i)
            else:
                j = self._nearest_sample(self._timing_screen(), v)
                n2 = self.s.move_pair(n, take_sample=j)
            self.selected = n2
            self.say(f"correspondence {n} moved (now {n2}, pinned); the rest matched again")
            self._after_change()

    # ------------------------------------------------------------------ hit testing
    def _timing_screen(self) -> np.ndarray:
        """The current take as drawn (viewport pixels, (n, 2)); empty without a take."""
        st = self.s.state
        if st.take is None:
            return np.zeros((0, 2))
        if self._timing_cache is None or self._timing_cache[0] is not st.take:
            self._timing_cache = (st.take, self.s.editor.timing.screen)
        return self._timing_cache[1]

    def _span_range(self) -> tuple[int, int]:
        take = self.s.state.take
        if take is None:
            return 0, len(self.s.motion.t) - 1
        return self.s.span_limits(take.span, take.overlap)

    @staticmethod
    def _nearest_sample(pts: np.ndarray, v, rng: tuple[int, int] | None = None) -> int:
        lo, hi = rng if rng is not None else (0, len(pts) - 1)
        seg = pts[lo : hi + 1]
        return lo + int(np.argmin((seg[:, 0] - v[0]) ** 2 + (seg[:, 1] - v[1]) ** 2))

    def _nearest_on_paths(self, v) -> tuple[str, int, float]:
        m = self._nearest_sample(self.s.motion.screen, v, self._span_range())
        dm = float(np.hypot(*(self.s.motion.screen[m] - v)))
        ts = self._timing_screen()
        if ts.shape[0]:
            j = self._nearest_sample(ts, v)
            dt = float(np.hypot(*(ts[j] - v)))
            if dt < dm:
                return "take", j, dt
        return "motion", m, dm

    def _label_offset(self) -> float:
        return 16.0 / self.layout.scale

    def _match_labels(self, take_xy: np.ndarray | None = None,
                      pairs: list | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
        """Where each correspondence's two number labels are drawn (viewport pixels), never on each other.

        The motion path's label sits off its point against the take's side,
        the take's label the other way (``_label_offset`` away), moved round
        its point when that spot is taken.  Cached per match and scale.
        """
        from perftime.studio.draw import label_positions

        pairs = self.s.pairs() if pairs is None else pairs
        ts = self._timing_screen() if take_xy is None else take_xy
        key = (id(self.s.state), len(pairs), tuple((m, t) for m, t, _c, _p in pairs), self.layout.scale,
               ts.shape[0])
        cached = self.__dict__.get("_labels_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        off = self._label_offset()
        ok = [t < ts.shape[0] for _m, t, _c, _p in pairs]
        pts = np.array([self.s.motion.screen[m] for m, _t, _c, _p in pairs]).reshape(-1, 2)
        tks = np.array([ts[t] if good else self.s.motion.screen[m]
                        for (m, t, _c, _p), good in zip(pairs, ok)]).reshape(-1, 2)
        unit = np.ones((len(pairs), 2))  # first choice: the diagonal spot labels always had
        taken: list[np.ndarray] = []
        both = label_positions(np.vstack([pts, tks]), np.vstack([-unit, unit]), off, 22.0 / self.layout.scale,
                               taken)
        out = [(both[i], both[len(pairs) + i]) for i in range(len(pairs))]
        self._labels_cache = (key, out)
        return out

    def _hit_marker(self, v) -> tuple[int, str] | None:
        best, bd = None, 11.0 / self.layout.scale
        labels = self._match_labels()
        for n, (m, t, _c, _p) in enumerate(self.s.pairs()):
            for side, p, lab in (("motion", self.s.motion.screen[m], labels[n][0]),
                                 ("take", self._timing_screen()[t], labels[n][1])):
                for q in (p, lab):  # the point, and its number label
                    dd = float(np.hypot(q[0] - v[0], q[1] - v[1]))
                    if dd < bd:
                        best, bd = (n, side), dd
        return best

    def _nearest_key(self, v, radius: float = 16.0) -> int | None:
        pts = self.s.motion.screen[self.s.key_index]
        d = np.hypot(pts[:, 0] - v[0], pts[:, 1] - v[1])
        k = int(np.argmin(d))
        return k if d[k] <= radius / self.layout.scale else None

    # ------------------------------------------------------------------ views, targets
    def _set_view(self, spec: str) -> None:
        had_take = self.s.state.take is not None
        self.s.set_view(spec)
        self._cand_cache = None
        self.mode = LOOK if self.mode not in (ORBIT,) else self.mode
        self.say(f"view {spec}" + ("; the take keeps its timing but cannot be fixed in this view (Ctrl+Z goes back)"
                                   if had_take else ""))

    def _set_orbit(self, az: float, el: float) -> None:
        el = float(min(89.0, max(-89.0, el)))
        az = float((az + 180.0) % 360.0 - 180.0)
        self.orbit = (az, el)
        self.orbit_preview = None
        self._set_view(f"orbit:{az:g},{el:g}")
        self.mode = ORBIT

    def _set_target(self, name: str) -> None:
        if name == self.s.target_name:
            others = [c for c in self.s.candidates if c != name]
            self.say(f"{name} is already the target" + ("" if others else " (the only thing that moves)"))
            return
        previous = self.s.target_name
        self.s.set_target(name)
        self._cand_cache = None
        self.span = None
        self.mode = LOOK
        self.preview_t = self.s.time_range()[0]
        self.say(f"target {name}: its original timing (Ctrl+Z brings back {previous} and its timing)")

    # ------------------------------------------------------------------ span selection
    def _span_text(self) -> str:
        if self.span is None:
            return "the whole path"
        a, b = self.span
        ka = int(np.argmin(np.abs(self.s.key_times - a)))
        kb = int(np.argmin(np.abs(self.s.key_times - b)))
        return f"keys {ka}-{kb} ({a:.2f}-{b:.2f} s, overlap {self.overlap:.1f} s)"

    def _span_click_key(self, k: int) -> None:
        if self.span_first is None:
            self.span_first = k
            self.say(f"key {k} is one end; click the other end key")
            return
        a, b = sorted((self.span_first, k))
        if a == b:
            raise StudioError("the span needs two different keys")
        self.span = (float(self.s.key_times[a]), float(self.s.key_times[b]))
        self.span_first = None
        self.mode = LOOK
        self.say(f"span {self._span_text()} selected: P performs only it (Esc clears it)")

    def _span_click_time(self, t_current: float) -> None:
        # the key whose current time is nearest the click
        cur = self.s.current_key_times()
        self._span_click_key(int(np.argmin(np.abs(cur - t_current))))

    # ------------------------------------------------------------------ performing
    def _take_target_path(self) -> tuple[np.ndarray, tuple[int, int]]:
        i0, i1 = self.s.span_limits(self.span, self.overlap)
        return self.s.motion.screen[i0 : i1 + 1], (i0, i1)

    def _arm(self) -> None:
        if self.mode in (ARMED, RECORDING):
            return
        if self._warm is not None and self._warm.is_alive():
            # never record while the matcher compiles (first run after an install): a busy
            # interpreter would delay the polls that time-stamp the mouse
            self.say("preparing the matcher (the first run after an install compiles it; a few seconds) ...", "warn")
            self.draw()
            self.pg.display.flip()
            self._warm.join(120)
        self._warm = None
        path, _ = self._take_target_path()
        self.input.arm(path)
        self.mode = ARMED
        self.playing = False
        how = "press and trace with the mouse" if self.input.name == "mouse" else (
            "put the pen down and trace, or Space starts and stops" if self.input.has_contact
            else "Space starts, Space stops")
        self.say(f"perform {self._span_text()}: {how} (Esc cancels)")

    def _start_take(self, by_contact: bool = True) -> None:
        """Start recording; a take started by pen contact ends when it lifts, one started by Space with Space."""
        self.mode = RECORDING
        self.take_by_contact = by_contact
        self.say("recording: trace to the end, then " + ("lift the pen" if by_contact else "press Space")
                 + (f" (the animation plays beside it at {self.speed:g}x)" if self.ghost else "") + "; Esc cancels")
        self.take_parts = []
        self.live = None
        self.take_started = self.clock.now()
        self.recorder = None
        if self.record:
            try:
                from replay.recorder import Recorder

                path = self.s.next_take_path(self.takes_dir)
                path.parent.mkdir(parents=True, exist_ok=True)
                h = self.s.recording_header(self.span, self.overlap)
                self.recorder = Recorder(path, self.input.info(), clock=self.clock if isinstance(self.clock, HostClock) else None,
                                         playback_speed=self.speed, scene=h["scene"], target=h["target"],
                                         view=h["view"], viewport=h["viewport"], extra=h["extra"])
            except Exception as exc:
                self.recorder = None
                self.say(f"the take is not being recorded: {exc}", "warn")

    def _stop_recorder(self, why: str) -> Path | None:
        rec, self.recorder = self.recorder, None
        if rec is None:
            return None
        try:
            rec.close(reason=why)
        except Exception:
            pass
        return rec.path

    def _cancel_take(self) -> None:
        path = self._stop_recorder("cancelled")
        self.input.disarm()
        self.mode = LOOK
        self.take_parts = []
        self.live = None
        self.say("take cancelled" + (f" (its recording stays in {path})" if path else ""))

    def _samples_so_far(self) -> np.ndarray:
        if not self.take_parts:
            from capture.samples import empty_samples

            return empty_samples(0)
        if len(self.take_parts) > 1:
            self.take_parts = [np.concatenate(self.take_parts)]
        return self.take_parts[0]

    def _finish_take(self) -> None:
        samples = self._samples_so_far()
        path = self._stop_recorder("take ended")
        self.input.disarm()
        self.mode = LOOK
        self.live = None
        try:
            take = self.s.make_take(samples, speed=self.speed, span=self.span, overlap=self.overlap if self.span else 0.0,
                                    path=path, three_d=self.input.three_d)
        except Exception as exc:
            self.say(f"the take could not be used: {exc}" + (f" (recorded in {path})" if path else ""), "error")
            return
        t0 = time.perf_counter()
        if self.background_match:
            import concurrent.futures

            # the window keeps drawing while the whole take is matched (tens of ms, more on long takes)
            self._pool = getattr(self, "_pool", None) or concurrent.futures.ThreadPoolExecutor(1, "perftime-match")
            self._matching = (self._pool.submit(self.s.prepare, take), path, t0)
            self.mode = MATCHING
            self.say(f"matching the take ({self.s.method}) ... Esc cancels")
            return
        try:
            self._matched(self.s.prepare(take), path, t0)
        except Exception as exc:
            self.say(f"the take could not be matched: {exc}" + (f" (recorded in {path})" if path else ""), "error")

    def _check_matching(self) -> None:
        """Commit a background match once it is done."""
        fut, path, t0 = self._matching
        if not fut.done():
            return
        self._matching = None
        self.mode = LOOK
        try:
            self._matched(fut.result(), path, t0)
        except Exception as exc:
            self.say(f"the take could not be matched: {exc}" + (f" (recorded in {path})" if path else ""), "error")

    def _matched(self, prep, path, t0: float) -> None:
        res = self.s.commit(prep)
        ms = (time.perf_counter() - t0) * 1e3
        self.take_parts = []
        self.preview_t = self.s.time_range()[0]
        lo = min(p[2] for p in self.s.pairs()) if self.s.pairs() else 1.0
        doubts = self.s.fit_warnings()
        if doubts:  # the threshold perftime retime refuses a take by
            self.say(f"doubtful match: {doubts[0]}; check the view and target, or E to fix it"
                     + (f" (recorded {path.name})" if path else ""), "warn")
            return
        self.say(f"{len(res.correspondence.pairs)} correspondences ({res.correspondence.method}, {ms:.0f} ms); "
                 f"lowest confidence {lo:.2f}; E fixes, Space previews, Ctrl+S saves"
                 + (f"; recorded {path.name}" if path else ""), "info")

    def _poll(self, events: list[Any]) -> None:
        if self._matching is not None:
            self._check_matching()
        s = self.input.poll(events)
        if self.mode == ARMED:
            c = (s["flags"] & FLAG_CONTACT) != 0
            if self.input.name == "mouse" and s.shape[0]:
                W, H = self.s.viewport
                c &= (s["x"] >= 0) & (s["x"] < W) & (s["y"] >= 0) & (s["y"] < H)
            if np.any(c):
                k = int(np.argmax(c))
                self._start_take(by_contact=True)
                s = s[k:]
            elif self.input.ended:
                self.mode = LOOK
                self.input.disarm()
                self.say("the device stream ended before the take started", "error")
                return
        if self.mode != RECORDING:
            return
        if s.shape[0]:
            if self.take_by_contact:
                c = (s["flags"] & FLAG_CONTACT) != 0
                if not np.all(c):
                    k = int(np.argmin(c))
                    self._append(s[:k])
                    self._finish_take()
                    return
            self._append(s)
        if self.input.ended:
            self._finish_take()
            return
        xs = self._samples_so_far()
        ok = (xs["flags"] & FLAG_VALID) != 0
        xs = xs[ok]
        if xs.shape[0] >= 2 and not self.input.three_d:
            xy = np.column_stack([xs["x"], xs["y"]]).astype(np.float64)
            t = np.asarray(xs["t"], dtype=np.float64)
            keep = np.concatenate([np.diff(t) > 0, [True]])
            _, rng = self._take_target_path()
            self.live = self.s.live_match(xy[keep], t[keep], self.live.progress if self.live else rng[0], rng)

    def _append(self, s: np.ndarray) -> None:
        if s.shape[0] == 0:
            return
        self.take_parts.append(s)
        if self.recorder is not None:
            try:
                self.recorder.write(s)
            except Exception as exc:
                self.say(f"recording stopped: {exc}", "warn")
                self._stop_recorder("write failed")

    def ghost_time(self) -> float:
        """Current-timing seconds the animation beside the stroke has reached (from the performed span's start)."""
        s = self.s
        lo = s.span_limits(self.span, self.overlap)[0]
        t0 = float(s.warp(np.array([s.motion.t[lo]]))[0])
        return float(min(t0 + (self.clock.now() - self.take_started) * self.speed, s.time_range()[1]))

    def _advance(self, dt: float) -> None:
        if self.playing:
            lo, hi = self.s.time_range()
            self.preview_t += dt * self.preview_speed
            if self.preview_t > hi:
                if self.loop:
                    self.preview_t = lo + (self.preview_t - hi) % max(hi - lo, 1e-9)
                else:
                    self.preview_t, self.playing = hi, False

    def _save(self) -> None:
        p = self.s.save(self.output, force=self.force)
        self.quit_armed = False
        self.say(f"saved {p}")

    def _export(self) -> None:
        take = self.s.state.take
        if take is None:
            raise StudioError("no take to export: perform first")
        base = take.path.with_suffix(".csv") if take.path is not None else self.s.next_take_path().with_suffix(".csv")
        p = base
        n = 2
        while p.exists():
            p = base.with_name(f"{base.stem}-{n}.csv")
            n += 1
        p.parent.mkdir(parents=True, exist_ok=True)
        self.s.export_take(p)
        self.say(f"take exported to {p}")

    def _timeline_range(self) -> tuple[float, float]:
        lo0, hi0 = self.s.time_range(False)
        lo1, hi1 = self.s.time_range(True)
        lo, hi = min(lo0, lo1), max(hi0, hi1)
        pad = 0.03 * max(hi - lo, 1e-6)
        return lo - pad, hi + pad

    def _timeline_time(self, pos) -> float:
        x, y, w, h = self.layout.timeline
        lo, hi = self._timeline_range()
        m = int(60 * self.layout.ui)
        f = (pos[0] - x - m) / max(w - 2 * m, 1)
        lo1, hi1 = self.s.time_range()
        return float(min(hi1, max(lo1, lo + f * (hi - lo))))

    # ------------------------------------------------------------------ drawing
    def draw(self) -> None:
        from perftime.studio import draw

        draw.frame(self)
