"""The studio window (pygame): look, perform, see the match, fix it, preview, save.

:class:`Studio` is the window loop: it is driven one frame at a time by
:meth:`Studio.step`, so the same code runs interactively (:meth:`Studio.run`)
and headless in the tests (``SDL_VIDEODRIVER=dummy``, events posted to
pygame's queue or handed to ``step``).  The rest lives in rooms:

* the state in a :class:`~perftime.studio.session.Session` (no window);
* the keys in :mod:`~perftime.studio.keymap` (one table: dispatch, help, docs),
  what they do in :mod:`~perftime.studio.commands`;
* taking a performance in :mod:`~perftime.studio.perform`, the mouse in
  :mod:`~perftime.studio.pointer`, tap timing in :mod:`~perftime.studio.tapmode`;
* drawing in :mod:`~perftime.studio.draw` (a renderer given a
  :class:`~perftime.studio.draw.Picture`), its look in :mod:`~perftime.studio.theme`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from capture.clock import HostClock
from perftime.studio import keymap
from perftime.studio.draw import Picture, Renderer, panel_row
from perftime.studio.keymap import HELP
from perftime.studio.layout import Layout
from perftime.studio.modes import ARMED, EDIT, LOOK, MATCHING, MODE_TITLES, ORBIT, RECORDING, SPAN, TAP
from perftime.studio.commands import CommandRoom
from perftime.studio.perform import PerformRoom
from perftime.studio.pointer import PointerRoom
from perftime.studio.session import Session, StudioError
from perftime.studio.tapmode import TapRoom
from perftime.studio.theme import DIM, GOOD, TEXT, WARN, confidence_colour

__all__ = ["Studio", "HELP", "MODE_TITLES", "LOOK", "ARMED", "RECORDING", "MATCHING", "EDIT", "SPAN", "ORBIT", "TAP",
           "confidence_colour"]


def _pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


class Studio(CommandRoom, PerformRoom, PointerRoom, TapRoom):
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
        self.mode = LOOK
        self.help = False
        self.running = True
        self.message = "P to perform over the path, H for help"
        self.message_level = "info"
        self.span: tuple[float, float] | None = None
        self.span_first: int | None = None
        self.overlap = 0.2
        # preview
        self.playing = False
        self.loop = True
        self.compare = False
        self.preview_speed = 1.0
        self.preview_t = session.time_range()[0]
        # orbit
        self.orbit = (30.0, 20.0)
        self.orbit_preview: tuple[float, float] | None = None
        self.quit_armed = False
        self._last = time.perf_counter()
        self._cand_cache: tuple[Any, dict] | None = None
        self.frame_times: list[float] = []
        self.init_pointer()
        self.init_taps()
        pg.display.init()
        pg.font.init()
        self.renderer = Renderer(pg)
        self.surface = pg.display.set_mode(size, pg.RESIZABLE)
        pg.display.set_caption(f"perftime studio — {session.scene_path.name}")
        if self.input is None:
            self.input = open_input(device, session.viewport, self.clock, self.to_view_from_window)
        self.layout = Layout.compute(self.surface.get_size(), self.s.viewport)
        self.init_perform()

    # ------------------------------------------------------------------ geometry
    def to_window(self, xy: np.ndarray) -> np.ndarray:
        """Viewport pixels (n, 2) -> window pixels (n, 2)."""
        return self.layout.to_window(xy)

    def to_view_from_window(self, x: float, y: float) -> tuple[float, float]:
        """Window pixels -> viewport pixels."""
        return self.layout.to_view(x, y)

    def window_of_view(self, x: float, y: float) -> tuple[int, int]:
        """Viewport pixels -> window pixels, rounded (for tests that click on things)."""
        p = self.to_window(np.array([x, y]))
        return int(round(p[0])), int(round(p[1]))

    def say(self, text: str, level: str = "info") -> None:
        """Show ``text`` in the top bar (level info, warn or error)."""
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
        self.layout = Layout.compute(self.surface.get_size(), self.s.viewport)
        for ev in events:
            try:
                self.handle(ev)
            except StudioError as exc:
                self.say(str(exc), "error")
            except Exception as exc:  # never lose the session to one bad action
                self.say(f"{type(exc).__name__}: {exc}", "error")
        samples = self.input.poll(events)
        if self.mode == TAP:
            self.poll_taps(samples)
        else:
            self.poll_take(samples)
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
                clock.tick(max(fps, 500) if self.mode in (RECORDING, TAP) else fps)
        finally:
            self.close()
        return 0

    def close(self) -> None:
        """Stop a recording in progress (it stays on disk), release the input, close the window."""
        self.close_perform()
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

    def _advance(self, dt: float) -> None:
        if self.playing:
            lo, hi = self.s.time_range()
            self.preview_t += dt * self.preview_speed
            if self.preview_t > hi:
                if self.loop:
                    self.preview_t = lo + (self.preview_t - hi) % max(hi - lo, 1e-9)
                else:
                    self.preview_t, self.playing = hi, False

    # ------------------------------------------------------------------ events
    def handle(self, ev: Any) -> None:
        """One pygame event: keys through the key table, the left button to the pointer room."""
        pg = self.pg
        if ev.type == pg.QUIT:
            self.quit()
        elif ev.type == pg.KEYDOWN:
            self.key(ev)
        elif ev.type == pg.MOUSEBUTTONDOWN and ev.button == 1:
            self.press(ev.pos)
        elif ev.type == pg.MOUSEMOTION:
            self.motion(ev.pos, getattr(ev, "buttons", (0, 0, 0)))
        elif ev.type == pg.MOUSEBUTTONUP and ev.button == 1:
            self.release(ev.pos)

    def key(self, ev: Any) -> None:
        """A key press: run the action :func:`perftime.studio.keymap.lookup` finds for it in this mode."""
        pg = self.pg
        mod = getattr(ev, "mod", 0)
        name = pg.key.name(ev.key).lower()
        ctrl, shift = bool(mod & (pg.KMOD_CTRL | pg.KMOD_META)), bool(mod & pg.KMOD_SHIFT)
        if name not in keymap.keys_of("quit"):
            self.quit_armed = False  # a quit that asked again is confirmed by the quit key alone
        b = keymap.lookup(name, ctrl, shift, self.mode)
        if b is None:
            return
        if self.help and not b.keeps_help:
            self.help = False  # any key closes the help (and still acts)
        getattr(self, b.action)(*b.args)

    # ------------------------------------------------------------------ what to draw
    def draw(self) -> None:
        """Draw the window (:class:`~perftime.studio.draw.Renderer`) from :meth:`picture`."""
        self.renderer.frame(self.surface, self.picture())

    def picture(self) -> Picture:
        """What the window shows now."""
        s, L, mode = self.s, self.layout, self.mode
        m = s.motion
        if self._cand_cache is None or self._cand_cache[0] is not m:
            self._cand_cache = (m, {k: v for k, v in s.candidate_paths().items() if k != s.target_name})
        base = (s.path_version, s.state.serial, mode, self.span, self.span_first, self.overlap)
        edit = (self.selected, self.hover, self.pending, self.drag) if mode == EDIT else None
        cur = s.current_key_times()  # once per frame: the lanes, the panel and the time range read it
        tl_range = self.timeline_range(cur)
        taps = self.tap_marks()
        p = Picture(
            layout=L, mode=mode, title=s.scene_path.name + ("  ·  ease on" if self.ease else ""),
            message=self.message, message_level=self.message_level, help_rows=HELP if self.help else None,
            viewport=s.viewport, path=m.screen, path_t=m.t, path_key=(s.path_version, s.target_spec),
            others=self._cand_cache[1], keys=m.screen[s.key_index], performed=self.take_target_path()[1],
            span=self.span, span_first=self.span_first, canvas_key=base + (edit,),
            timeline_key=base + (tl_range, tuple(taps)), tl_range=tl_range,
            old_keys=s.key_times.tolist(), new_keys=cur.tolist(), retimed=s.result is not None,
            taps=taps, panel_rows=self.panel_rows(cur),
        )
        has_take = s.state.take is not None
        if mode not in (RECORDING, MATCHING) and has_take:
            p.take, p.pairs, p.labels = self.timing_screen(), s.pairs(), self.match_labels()
        if mode == EDIT:
            p.selected, p.hover = self.selected, (self.hover[0] if self.hover is not None else None)
        if mode == EDIT and self.pending is not None:
            side, i = self.pending
            p.pending = m.screen[i] if side == "motion" else self.timing_screen()[i]
        if mode == EDIT and self.drag is not None and self.drag_pos is not None:
            n, side = self.drag
            pts = m.screen if side == "motion" else (self.timing_screen() if has_take else np.zeros((0, 2)))
            p.drag_point = pts[self.nearest_sample(pts, self.drag_pos, self.span_range() if side == "motion" else None)]
        if self.span is not None:
            p.span_new = tuple(s.warp(np.array(self.span)).tolist())
        if mode in (RECORDING, MATCHING):
            p.live = (self.samples_so_far(), self.take_view_points, self.take_started)
            if mode == RECORDING and self.live is not None:
                p.live_pairs, p.live_xy = list(self.live.pairs), self.live.xy
                p.live_progress = m.screen[self.live.progress]
        if mode == RECORDING and self.ghost:
            p.ghost = (s.position(self.ghost_time()), self.speed)
        elif mode not in (ARMED, RECORDING):
            if self.compare and s.result is not None:
                lo0, hi0 = s.time_range(False)
                p.original = s.position(min(max(self.preview_t - s.time_range()[0] + lo0, lo0), hi0), retimed=False)
            p.preview = s.position(self.preview_t)
        if self.input.name != "mouse" and self.input.cursor is not None:
            p.cursor = np.array(self.input.cursor, dtype=np.float64)
        if mode == ARMED:
            p.armed_hint = "perform now: " + ("press and trace" if self.input.name == "mouse" else
                                              "pen down and trace" if self.input.has_contact else "Space starts")
        elif mode == TAP:
            p.armed_hint = self.tap_hint()
        p.playhead = self.ghost_time() if mode == RECORDING and self.ghost else self.preview_t
        p.status = (f"{self.preview_t:.2f} s  {'playing' if self.playing else 'paused'} {self.preview_speed:g}x"
                    + ("  loop" if self.loop else "") + ("  compare" if self.compare else ""))
        return p

    def panel_rows(self, current_keys: np.ndarray | None = None) -> list[tuple]:
        """The panel's rows (:func:`perftime.studio.draw.panel_row`); a click on a row with an action does it:
        ``("target", name)``, ``("view",)``, ``("method",)``.  ``current_keys``: the current key times, if known."""
        s = self.s
        keys_now = s.current_key_times() if current_keys is None else current_keys
        out = [panel_row("target (click one, or T)", DIM, 13)]
        for name in s.candidates[:8]:
            cur = name == s.target_name
            out.append(panel_row(("> " if cur else "   ") + name, TEXT if cur else DIM, 15, 4, ("target", name)))
        if len(s.candidates) > 8:
            out.append(panel_row(f"   … {len(s.candidates) - 8} more (T)", DIM, 13))
        out += [panel_row("", DIM, 6),
                panel_row(f"view    {s.view_spec}  (V, O)", action=("view",)),
                panel_row(f"method  {s.method}  (M)", action=("method",)),
                panel_row(f"input   {self.input.name}"),
                panel_row(f"perform at {self.speed:g}x  ghost {'on' if self.ghost else 'off'}  ([ ] G)", TEXT, 14),
                panel_row(f"retake  {self.span_text()}", TEXT if self.span else DIM, 14),
                panel_row("", DIM, 6)]
        r = s.result
        if r is not None:
            pairs = s.pairs()
            conf = [q[2] for q in pairs]
            if getattr(r, "tap", None) is not None:
                out.append(panel_row(f"timed by {len(r.tap.taps)} taps"))
            else:
                out.append(panel_row(f"{len(pairs)} correspondences, {sum(q[3] for q in pairs)} pinned"))
            if conf:
                out.append(panel_row(f"confidence  min {min(conf):.2f}  mean {np.mean(conf):.2f}",
                                     confidence_colour(min(conf)), 14))
            dev = r.deviation.get("max_pixels")
            if dev is not None:
                out.append(panel_row(f"path deviation {dev:.1e} px", GOOD if dev < 1e-3 else WARN, 14))
            out.append(panel_row(("unsaved" if s.unsaved else f"saved {s.last_saved.name}" if s.last_saved else ""),
                                 WARN if s.unsaved else GOOD, 14))
        out += [panel_row(f"undo {s.undo_depth()}  redo {s.redo_depth()}  (Ctrl+Z, Ctrl+Y)", DIM, 13),
                panel_row("", DIM, 8), panel_row("key   old s    new s", DIM, 13)]
        for k, (o, n) in enumerate(zip(s.key_times.tolist(), keys_now.tolist())):
            out.append(panel_row(f"k{k:<3d} {o:7.3f}  {n:7.3f}", TEXT if abs(n - o) > 1e-6 else DIM, 14))
        return out
