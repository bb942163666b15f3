"""The studio's pointer room: clicks, drags and what is under the mouse.

:class:`PointerRoom` is one part of :class:`~perftime.studio.app.Studio`
(a mixin): a press, a motion and a release of the left button, read by
the mode — scrub the timeline, click a panel row, pick a target, select a
span's keys, turn the orbit, select / move / add correspondences, tap —
and the hit tests they need (viewport pixels throughout).
"""

from __future__ import annotations

import numpy as np

from perftime.studio.draw import match_label_positions
from perftime.studio.layout import Layout
from perftime.studio.modes import ARMED, EDIT, MATCHING, ORBIT, RECORDING, SPAN, TAP
from perftime.studio.session import StudioError


class PointerRoom:
    """Mouse input and hit testing (part of :class:`~perftime.studio.app.Studio`).

    Attributes
    ----------
    selected : int or None
        The correspondence picked in fix mode.
    drag : (int, str) or None
        The correspondence being dragged and on which path ("motion" or "take").
    pending : (str, int) or None
        ("motion" | "take", sample) of a half-made correspondence.
    hover : (int, str) or None
        The correspondence under the mouse.
    """

    def init_pointer(self) -> None:
        self.selected: int | None = None
        self.drag: tuple[int, str] | None = None
        self.drag_pos: tuple[float, float] | None = None
        self.drag_from: tuple[float, float] | None = None
        self.pending: tuple[str, int] | None = None
        self.hover: tuple[int, str] | None = None
        self.scrubbing = False
        self.orbit_drag: tuple[float, float] | None = None
        self._timing_cache: tuple[object, np.ndarray] | None = None
        self._labels_cache: tuple[tuple, list] | None = None

    # ------------------------------------------------------------------ the timeline's time axis
    def timeline_range(self, current_keys: np.ndarray | None = None) -> tuple[float, float]:
        """The timeline's time range, seconds: the original and the current key times (if known), padded 3 %."""
        lo0, hi0 = self.s.time_range(False)
        if current_keys is None:
            lo1, hi1 = self.s.time_range(True)
        else:
            lo1, hi1 = float(current_keys[0]), float(current_keys[-1])
        lo, hi = min(lo0, lo1), max(hi0, hi1)
        pad = 0.03 * max(hi - lo, 1e-6)
        return lo - pad, hi + pad

    def timeline_time(self, pos) -> float:
        """The current-timing seconds under window point ``pos`` of the timeline (clamped to the animation)."""
        x, y, w, h = self.layout.timeline
        lo, hi = self.timeline_range()
        m = int(60 * self.layout.ui)
        f = (pos[0] - x - m) / max(w - 2 * m, 1)
        lo1, hi1 = self.s.time_range()
        return float(min(hi1, max(lo1, lo + f * (hi - lo))))

    # ------------------------------------------------------------------ events
    def press(self, pos) -> None:
        """The left button went down at window point ``pos``."""
        if self.mode in (ARMED, RECORDING, MATCHING):
            return  # the take's own samples
        if self.help:
            self.help = False
            return
        L = self.layout
        if self.mode == TAP:
            if L.inside(L.canvas, pos) and self.input.name == "mouse":
                self.tap(self.clock.now(), "click")
            return
        if L.inside(L.timeline, pos):
            if self.mode == SPAN:
                self.span_click_time(self.timeline_time(pos))
            else:
                self.scrubbing = True
                self.playing = False
                self.preview_t = self.timeline_time(pos)
            return
        if L.inside(L.panel, pos):
            self.panel_click(pos)
            return
        if not L.inside(L.canvas, pos):
            return
        v = self.to_view_from_window(*pos)
        if self.mode == ORBIT:
            self.orbit_drag = (float(pos[0]), float(pos[1]))
            return
        if self.mode == SPAN:
            k = self.nearest_key(v)
            if k is None:
                raise StudioError("click on a key (white diamond)")
            self.span_click_key(k)
            return
        if self.mode == EDIT:
            self._edit_press(pos, v)
            return
        # look: click a grey path to choose that target
        name = self.s.pick_target(v, radius=14 / self.layout.scale)
        if name is not None and name != self.s.target_name:
            self.set_target(name)

    def _edit_press(self, pos, v) -> None:
        hit = self.hit_marker(v)
        if hit is not None:
            self.selected, _side = hit
            self.drag = hit
            self.drag_pos = v
            self.drag_from = (float(pos[0]), float(pos[1]))
            self.pending = None
            self.say(f"correspondence {hit[0]} selected: drag to move it, Del deletes it")
            return
        side, sample, d = self.nearest_on_paths(v)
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
            self.after_change()

    def motion(self, pos, buttons) -> None:
        """The mouse moved to window point ``pos`` with ``buttons`` (left, middle, right) held."""
        if self.scrubbing and buttons and buttons[0]:
            self.preview_t = self.timeline_time(pos)
        elif self.mode == EDIT:
            v = self.to_view_from_window(*pos)
            if self.drag is not None and buttons and buttons[0]:
                self.drag_pos = v
            else:
                self.hover = self.hit_marker(v)
        elif self.mode == ORBIT and self.orbit_drag is not None and buttons and buttons[0]:
            dx = pos[0] - self.orbit_drag[0]
            dy = pos[1] - self.orbit_drag[1]
            self.orbit_preview = (self.orbit[0] + 0.4 * dx, self.orbit[1] + 0.4 * dy)

    def release(self, pos) -> None:
        """The left button went up at window point ``pos``."""
        self.scrubbing = False
        if self.mode == ORBIT and self.orbit_drag is not None:
            dx = pos[0] - self.orbit_drag[0]
            dy = pos[1] - self.orbit_drag[1]
            self.orbit_drag = None
            if abs(dx) + abs(dy) > 2:
                self.set_orbit(self.orbit[0] + 0.4 * dx, self.orbit[1] + 0.4 * dy)
            return
        if self.mode == EDIT and self.drag is not None:
            n, side = self.drag
            self.drag = None
            v = self.to_view_from_window(*pos)
            self.drag_pos = None
            fx, fy = self.drag_from if self.drag_from is not None else (pos[0], pos[1])
            if np.hypot(pos[0] - fx, pos[1] - fy) < 4:
                return  # a click (it selects), not a drag
            if side == "motion":
                i = self.nearest_sample(self.s.motion.screen, v, self.span_range())
                n2 = self.s.move_pair(n, motion_sample=i)
            else:
                j = self.nearest_sample(self.timing_screen(), v)
                n2 = self.s.move_pair(n, take_sample=j)
            self.selected = n2
            self.say(f"correspondence {n} moved (now {n2}, pinned); the rest matched again")
            self.after_change()

    def panel_click(self, pos) -> None:
        """A click on a panel row: choose that target, or the next view or method."""
        for rect, action in self.renderer.panel_hits:
            if Layout.inside(rect, pos):
                if action[0] == "target" and action[1] != self.s.target_name:
                    self.set_target(action[1])
                elif action[0] == "view":
                    self.next_view()
                elif action[0] == "method":
                    self.next_method()
                return

    @property
    def panel_hits(self) -> list:
        """Window rectangles of the panel's clickable rows and their actions (as drawn last)."""
        return self.renderer.panel_hits

    # ------------------------------------------------------------------ hit testing
    def timing_screen(self) -> np.ndarray:
        """The current take as drawn (viewport pixels, (n, 2)); empty without a take."""
        st = self.s.state
        if st.take is None:
            return np.zeros((0, 2))
        if self._timing_cache is None or self._timing_cache[0] is not st.take:
            self._timing_cache = (st.take, self.s.editor.timing.screen)
        return self._timing_cache[1]

    def span_range(self) -> tuple[int, int]:
        """Path samples the current take performs (all of them for a whole take)."""
        take = self.s.state.take
        if take is None:
            return 0, len(self.s.motion.t) - 1
        return self.s.span_limits(take.span, take.overlap)

    @staticmethod
    def nearest_sample(pts: np.ndarray, v, rng: tuple[int, int] | None = None) -> int:
        """Index of the point of ``pts`` (n, 2) nearest ``v`` (2,), searched within ``rng`` (first, last)."""
        lo, hi = rng if rng is not None else (0, len(pts) - 1)
        seg = pts[lo : hi + 1]
        return lo + int(np.argmin((seg[:, 0] - v[0]) ** 2 + (seg[:, 1] - v[1]) ** 2))

    def nearest_on_paths(self, v) -> tuple[str, int, float]:
        """The nearest sample to ``v`` on the path or the take: (side, sample, distance in viewport pixels)."""
        m = self.nearest_sample(self.s.motion.screen, v, self.span_range())
        dm = float(np.hypot(*(self.s.motion.screen[m] - v)))
        ts = self.timing_screen()
        if ts.shape[0]:
            j = self.nearest_sample(ts, v)
            dt = float(np.hypot(*(ts[j] - v)))
            if dt < dm:
                return "take", j, dt
        return "motion", m, dm

    def match_labels(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Where each correspondence's two number labels are drawn (viewport pixels), never on each other.

        Cached per state and scale (:func:`perftime.studio.draw.match_label_positions`).
        """
        pairs = self.s.pairs()
        ts = self.timing_screen()
        key = (id(self.s.state), len(pairs), tuple((m, t) for m, t, _c, _p in pairs), self.layout.scale, ts.shape[0])
        if self._labels_cache is not None and self._labels_cache[0] == key:
            return self._labels_cache[1]
        out = match_label_positions(self.s.motion.screen, ts, pairs, self.layout.scale)
        self._labels_cache = (key, out)
        return out

    def hit_marker(self, v) -> tuple[int, str] | None:
        """The correspondence whose point or number is within 11 window pixels of ``v``: (number, side)."""
        best, bd = None, 11.0 / self.layout.scale
        labels = self.match_labels()
        for n, (m, t, _c, _p) in enumerate(self.s.pairs()):
            for side, p, lab in (("motion", self.s.motion.screen[m], labels[n][0]),
                                 ("take", self.timing_screen()[t], labels[n][1])):
                for q in (p, lab):  # the point, and its number label
                    dd = float(np.hypot(q[0] - v[0], q[1] - v[1]))
                    if dd < bd:
                        best, bd = (n, side), dd
        return best

    def nearest_key(self, v, radius: float = 16.0) -> int | None:
        """The key within ``radius`` window pixels of ``v``, or None."""
        pts = self.s.motion.screen[self.s.key_index]
        d = np.hypot(pts[:, 0] - v[0], pts[:, 1] - v[1])
        k = int(np.argmin(d))
        return k if d[k] <= radius / self.layout.scale else None
