"""The studio's tap room: time the keys by tapping, one tap per key, while the animation plays.

:class:`TapRoom` is one part of :class:`~perftime.studio.app.Studio` (a
mixin).  ``A`` enters tap mode and plays the preview from the start; each
Space, click on the canvas, or press of a device's pen tip / primary
button is one tap, stamped on the studio's clock; Backspace takes the last
one back; Enter applies them through :meth:`Session.apply_taps` — the code
``perftime retime SCENE TAPS.csv --taps`` runs (:mod:`retime.taps`), so each
key lands on its tap exactly.  A tap not later than the one before is
refused; too few or too many taps are said in the top bar with how many
were expected, and the mode stays open to fix them.
"""

from __future__ import annotations

import numpy as np

from perftime.studio.modes import LOOK, TAP
from perftime.studio.session import StudioError

#: which device buttons tap (bit 0: the primary button or the pen tip), as ``perftime retime --tap-buttons``
TAP_BUTTONS = 1


class TapRoom:
    """Tap timing (part of :class:`~perftime.studio.app.Studio`).

    Attributes
    ----------
    taps : list of float
        Tap times so far, seconds of the studio's clock, strictly increasing.
    taps_expected : int
        How many taps the target's keys need (0 outside tap mode).
    """

    def init_taps(self) -> None:
        self.taps: list[float] = []
        self.taps_expected = 0
        self._tap_buttons_down = False

    def start_taps(self) -> None:
        """Enter tap mode: the preview plays from the start; tap once per key."""
        n = int(self.s.expected_taps().shape[0])
        if n < 2:
            raise StudioError("the target has fewer than two key times that can move: nothing to tap")
        self.mode = TAP
        self.taps, self.taps_expected = [], n
        self._tap_buttons_down = True  # a button already held does not tap
        if self.input.name != "mouse":
            self.input.arm(self.take_target_path()[0])
        lo = self.s.time_range()[0]
        self.preview_t, self.playing = lo, True
        self.say(f"tap the keys: Space, a click or the pen, once per key ({n} keys), in order; "
                 "Enter applies, Backspace takes one back, Esc cancels")

    def tap(self, t: float, how: str = "Space") -> None:
        """One tap at ``t`` (seconds of the studio's clock); refused unless later than the one before."""
        if self.taps and not t > self.taps[-1]:
            self.say(f"tap refused: it is not after tap {len(self.taps)} ({t - self.taps[-1]:+.3f} s); "
                     "taps must come in the order of the keys", "error")
            return
        self.taps.append(float(t))
        n, want = len(self.taps), self.taps_expected
        if n < want:
            self.say(f"tap {n} of {want} ({how}); Enter applies when all {want} are tapped, Backspace takes one back")
        elif n == want:
            self.say(f"{n} of {want} taps: Enter applies them (each key lands on its tap), Backspace takes one back")
        else:
            self.say(f"{n} taps, too many: expected {want}, one per key time of the target; "
                     "Backspace takes the last back", "warn")

    def tap_key(self) -> None:
        """Space in tap mode."""
        self.tap(self.clock.now(), "Space")

    def untap(self) -> None:
        """Take the last tap back."""
        if not self.taps:
            raise StudioError("no tap to take back")
        self.taps.pop()
        self.say(f"{len(self.taps)} of {self.taps_expected} taps (the last one taken back)")

    def apply_taps(self) -> None:
        """Enter in tap mode: move the keys onto the taps (undoable); a wrong count keeps the mode open."""
        r = self.s.apply_taps(np.asarray(self.taps, dtype=np.float64))  # StudioError: said in the top bar
        self._leave_taps()
        self.preview_t = self.s.time_range()[0]
        d = r.deviation.get("max_pixels")
        self.say(f"{len(r.tap.taps)} keys moved onto the taps" + (f", path deviation {d:.1e} px" if d is not None else "")
                 + "; Space previews, Ctrl+S saves, Ctrl+Z undoes")

    def cancel_taps(self) -> None:
        n = len(self.taps)
        self._leave_taps()
        self.say(f"taps cancelled ({n} tapped); the timing is as it was")

    def _leave_taps(self) -> None:
        if self.input.name != "mouse":
            self.input.disarm()
        self.mode = LOOK
        self.playing = False
        self.taps, self.taps_expected = [], 0

    def poll_taps(self, s: np.ndarray) -> None:
        """A device's samples in tap mode: each press of the tapping buttons (or pen contact) is a tap, at its sample's time."""
        if self.input.name == "mouse" or s.shape[0] == 0:
            return  # mouse clicks arrive as events (PointerRoom.press)
        down = (np.asarray(s["buttons"]).astype(np.int64) & TAP_BUTTONS) != 0
        prev = np.concatenate([[self._tap_buttons_down], down[:-1]])
        for t in np.asarray(s["t"], dtype=np.float64)[down & ~prev]:
            self.tap(float(t), "pen")
        self._tap_buttons_down = bool(down[-1])

    def tap_marks(self) -> list[float]:
        """The taps so far on the timeline's current-time axis: the first at the first key, seconds."""
        if not self.taps:
            return []
        lo = float(self.s.key_times[0])
        return [lo + t - self.taps[0] for t in self.taps]

    def tap_hint(self) -> str:
        """What the canvas says in tap mode."""
        return f"tap each key: {len(self.taps)} of {self.taps_expected}"
