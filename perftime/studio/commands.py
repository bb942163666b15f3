"""The studio's commands: what each key of :mod:`perftime.studio.keymap` does, and the view, target and span changes.

:class:`CommandRoom` is one part of :class:`~perftime.studio.app.Studio` (a
mixin): every ``action`` named in the key table is a public method here (or
in the perform and tap rooms), called with the binding's ``args``;
``tests/test_studio_docs.py`` checks that each one exists.
"""

from __future__ import annotations

import numpy as np

from perftime.studio.modes import ARMED, EDIT, LOOK, MATCHING, ORBIT, RECORDING, SPAN, TAP
from perftime.studio.session import PLAYBACK_SPEEDS, StudioError


class CommandRoom:
    """The key table's actions and the mode changes they make (part of :class:`~perftime.studio.app.Studio`)."""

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
                 + (" (handles' time offsets, CUBICSPLINE into glTF split exactly; the path does not move)"
                    if self.ease else ""))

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
