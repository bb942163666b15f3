"""The studio window (pygame): look, perform, see the match, fix it, preview, save.

:class:`Studio` is the window loop: it is driven one frame at a time by
:meth:`Studio.step`, so the same code runs interactively (:meth:`Studio.run`)
and headless in the tests (``SDL_VIDEODRIVER=dummy``, events posted to
pygame's queue or handed to ``step``).  The rest lives in rooms:

* the state in a :class:`~perftime.studio.session.Session` (no window);
* the keys in :mod:`~perftime.studio.keymap` (one table: dispatch, help, docs);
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
from perftime.studio.perform import PerformRoom
from perftime.studio.pointer import PointerRoom
from perftime.studio.session import PLAYBACK_SPEEDS, Session, StudioError
from perftime.studio.tapmode import TapRoom
from perftime.studio.theme import DIM, GOOD, TEXT, WARN, confidence_colour

__all__ = ["Studio", "HELP", "MODE_TITLES", "LOOK", "ARMED", "RECORDING", "MATCHING", "EDIT", "SPAN", "ORBIT", "TAP",
           "confidence_colour"]


def _pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


class Studio(PerformRoom, PointerRoom, TapRoom):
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

    # ------------------------------------------------------------------ actions of the key table
    def nothing(self) -> None:
        """A key with no action in this mode."""

    def toggle_help(self) -> None:
        self.help = not self.help

    def busy_matching(self) -> None:
        self.say("matching the take ... (Esc cancels)", "warn")

    def busy_take(self) -> None:
        if self.mode == TAP:
            self.say("finish the taps first (Enter applies them, Esc cancels)", "warn")
        else:
            self.say("finish the take first (or Esc cancels it)", "warn")

    def escape(self) -> None:
        """Leave the current mode (or close the help, stop the preview, clear the span)."""
        if self.help:
            self.help = False
        elif self.mode == MATCHING:
            self.cancel_matching()
        elif self.mode == RECORDING:
            self.cancel_take()
        elif self.mode == ARMED:
            self.cancel_armed()
        elif self.mode == TAP:
            self.cancel_taps()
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
            self.say("left span selection" + (f"; P retakes {self.span_text()}" if self.span else ""))
        elif self.mode == ORBIT:
            self.mode = LOOK
        elif self.playing:
            self.playing = False
        elif self.span is not None:
            self.span = None
            self.say("span cleared: P performs the whole path")
        else:
            self.say("Esc leaves a mode; you are already looking (Q quits)")

    def quit(self) -> None:
        if self.s.unsaved and not self.quit_armed:
            self.quit_armed = True
            self.say("the retiming is not saved: Ctrl+S saves it; Q (or close) again quits without saving", "warn")
            return
        self.running = False

    def undo(self) -> None:
        self.say(f"undone: {self.s.undo()}")
        self.after_change()

    def redo(self) -> None:
        self.say(f"redone: {self.s.redo()}")
        self.after_change()

    def toggle_edit(self) -> None:
        if self.s.state.take is None:
            if getattr(self.s.result, "tap", None) is not None:
                raise StudioError("the timing comes from taps: there is no match to fix (Ctrl+Z goes back)")
            if self.s.result is not None:
                raise StudioError("the take was matched in another view or for another target: "
                                  "Ctrl+Z goes back to it, or perform again (P)")
            raise StudioError("no take to fix yet: perform first (P)")
        self.mode = EDIT if self.mode != EDIT else LOOK
        self.selected = self.pending = None
        if self.mode == EDIT:
            self.say("click a number to select it (Del deletes, drag moves); click the path then the take to add one")

    def delete_selected(self) -> None:
        if self.selected is None:
            raise StudioError("select a correspondence first (click its number)")
        n = self.selected
        self.s.remove_pair(n)
        self.selected = None
        self.say(f"correspondence {n} deleted; the rest matched again")
        self.after_change()

    def select_span(self) -> None:
        self.mode = SPAN
        self.span_first = None
        self.say("click the first key of the span (on the path or the timeline)")

    def start_orbit(self) -> None:
        self.mode = ORBIT
        self.set_orbit(*self.orbit)
        self.say("orbit: arrow keys or drag; Enter leaves")

    def turn_orbit(self, da: float, de: float) -> None:
        self.set_orbit(self.orbit[0] + da, self.orbit[1] + de)

    def leave_orbit(self) -> None:
        self.mode = LOOK
        self.say(f"view {self.s.view_spec}")

    def next_target(self) -> None:
        c = self.s.candidates
        i = c.index(self.s.target_name) if self.s.target_name in c else -1
        self.set_target(c[(i + 1) % len(c)])

    def toggle_ghost(self) -> None:
        self.ghost = not self.ghost
        self.say(f"animation beside the stroke while performing: {'on' if self.ghost else 'off'}")

    def toggle_ease(self) -> None:
        self.ease = not self.ease
        self.say(f"ease from the performer's speed: {'on' if self.ease else 'off'} for the next take's match"
                 + (" (Bezier handles' time offsets only; the path does not move)" if self.ease else ""))

    def step_speed(self, d: int) -> None:
        sp = list(PLAYBACK_SPEEDS)
        i = min(range(len(sp)), key=lambda j: abs(sp[j] - self.speed))
        self.speed = sp[max(0, min(len(sp) - 1, i + d))]
        self.say(f"playback speed while performing {self.speed:g}x")

    def step_overlap(self, d: int) -> None:
        self.overlap = max(0.0, round(self.overlap + 0.1 * d, 3))
        self.say(f"seam overlap {self.overlap:.1f} s")

    def toggle_play(self) -> None:
        self.playing = not self.playing
        lo, hi = self.s.time_range()
        if self.playing and self.preview_t >= hi:
            self.preview_t = lo

    def toggle_loop(self) -> None:
        self.loop = not self.loop
        self.say(f"loop {'on' if self.loop else 'off'}")

    def toggle_compare(self) -> None:
        self.compare = not self.compare
        self.say(f"compare with the original: {'on' if self.compare else 'off'}")

    def scale_preview_speed(self, f: float) -> None:
        self.preview_speed = float(min(2.0, max(0.25, self.preview_speed * f)))
        self.say(f"preview speed {self.preview_speed:g}x")

    def scrub(self, frames: int) -> None:
        lo, hi = self.s.time_range()
        self.playing = False
        self.preview_t = float(min(hi, max(lo, self.preview_t + frames / 24)))

    def rewind(self) -> None:
        self.preview_t = self.s.time_range()[0]

    def save(self) -> None:
        p = self.s.save(self.output, force=self.force)
        self.quit_armed = False
        self.say(f"saved {p}")

    def export(self) -> None:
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

    def after_change(self) -> None:
        """After an edit, undo or redo: drop a selection that is gone, keep the preview inside the animation."""
        self.selected = None if self.selected is None or self.selected >= len(self.s.pairs()) else self.selected
        lo, hi = self.s.time_range()
        self.preview_t = float(min(hi, max(lo, self.preview_t)))

    # ------------------------------------------------------------------ views, targets, spans
    def next_view(self) -> None:
        specs = self.s.view_specs()
        cur = self.s.view_spec
        i = specs.index(cur) if cur in specs else -1
        self.set_view(specs[(i + 1) % len(specs)])

    def next_method(self) -> None:
        from retime.correspondence import METHODS

        i = METHODS.index(self.s.method) if self.s.method in METHODS else -1
        self.s.set_method(METHODS[(i + 1) % len(METHODS)])
        self.say(f"method {self.s.method}" + ("; the take was matched again" if self.s.state.take is not None else ""))
        self.after_change()

    def set_view(self, spec: str) -> None:
        had_take = self.s.state.take is not None
        self.s.set_view(spec)
        self._cand_cache = None
        self.mode = LOOK if self.mode not in (ORBIT,) else self.mode
        self.say(f"view {spec}" + ("; the take keeps its timing but cannot be fixed in this view (Ctrl+Z goes back)"
                                   if had_take else ""))

    def set_orbit(self, az: float, el: float) -> None:
        el = float(min(89.0, max(-89.0, el)))
        az = float((az + 180.0) % 360.0 - 180.0)
        self.orbit = (az, el)
        self.orbit_preview = None
        self.set_view(f"orbit:{az:g},{el:g}")
        self.mode = ORBIT

    def set_target(self, name: str) -> None:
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

    def span_text(self) -> str:
        """The span a take performs, in words."""
        if self.span is None:
            return "the whole path"
        a, b = self.span
        ka = int(np.argmin(np.abs(self.s.key_times - a)))
        kb = int(np.argmin(np.abs(self.s.key_times - b)))
        return f"keys {ka}-{kb} ({a:.2f}-{b:.2f} s, overlap {self.overlap:.1f} s)"

    def span_click_key(self, k: int) -> None:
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
        self.say(f"span {self.span_text()} selected: P performs only it (Esc clears it)")

    def span_click_time(self, t_current: float) -> None:
        cur = self.s.current_key_times()  # the key whose current time is nearest the click
        self.span_click_key(int(np.argmin(np.abs(cur - t_current))))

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
