"""The studio's perform room: arm the input, record a take, match it live, match it whole (on a worker).

:class:`PerformRoom` is one part of :class:`~perftime.studio.app.Studio`
(a mixin): it owns the take in progress — its samples, its recording, its
live match — and turns a finished take into the session's new state,
through :meth:`Session.prepare` / :meth:`Session.commit` (eased first when
the ease toggle is on).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from capture.clock import HostClock
from capture.samples import FLAG_CONTACT, FLAG_VALID
from perftime.studio.modes import ARMED, LOOK, MATCHING, RECORDING
from perftime.studio.session import LiveMatch, StudioError


def warm_up(method: str) -> threading.Thread:
    """Load the compiled matching kernels in the background while the user looks (~0.6 s from numba's cache)."""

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


class PerformRoom:
    """Taking a performance (part of :class:`~perftime.studio.app.Studio`).

    Attributes
    ----------
    speed : float
        Playback speed while performing (:data:`~perftime.studio.session.PLAYBACK_SPEEDS`).
    ghost : bool
        The animation plays beside the stroke.
    ease : bool
        Ease the next matched take's keys from its speed (:func:`perftime.taps_ease.ease_result`).
    take_parts : list of ndarray
        Samples of the take in progress (SAMPLE_DTYPE), in batches.
    live : LiveMatch or None
        Its live match.
    """

    def init_perform(self) -> None:
        self.speed = 1.0
        self.ghost = True
        self.ease = False
        self.take_parts: list[np.ndarray] = []
        self.take_started = 0.0
        self.take_by_contact = True
        self.recorder = None
        self.live: LiveMatch | None = None
        self._matching: tuple[Any, Path | None, float] | None = None
        self._pool = None
        self._ease_note: str | None = None
        self._warm: threading.Thread | None = warm_up(self.s.method)

    def take_target_path(self) -> tuple[np.ndarray, tuple[int, int]]:
        """The path (viewport pixels, (n, 2)) a take performs now, and its first and last sample."""
        i0, i1 = self.s.span_limits(self.span, self.overlap)
        return self.s.motion.screen[i0 : i1 + 1], (i0, i1)

    def arm(self) -> None:
        """Get ready to perform: the take starts with the pen (or Space)."""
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
        path, _ = self.take_target_path()
        self.input.arm(path)
        self.mode = ARMED
        self.playing = False
        how = "press and trace with the mouse" if self.input.name == "mouse" else (
            "put the pen down and trace, or Space starts and stops" if self.input.has_contact
            else "Space starts, Space stops")
        self.say(f"perform {self.span_text()}: {how} (Esc cancels)")

    def start_take_by_key(self) -> None:
        """Space while ready: start a take that Space ends."""
        self.start_take(by_contact=False)

    def end_take_by_key(self) -> None:
        """Space while recording: end a take that Space started."""
        if not self.take_by_contact:
            self.finish_take()

    def start_take(self, by_contact: bool = True) -> None:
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

    def stop_recorder(self, why: str) -> Path | None:
        """Close the take's recording (it stays on disk); its path, or None."""
        rec, self.recorder = self.recorder, None
        if rec is None:
            return None
        try:
            rec.close(reason=why)
        except Exception:
            pass
        return rec.path

    def cancel_take(self) -> None:
        path = self.stop_recorder("cancelled")
        self.input.disarm()
        self.mode = LOOK
        self.take_parts = []
        self.live = None
        self.say("take cancelled" + (f" (its recording stays in {path})" if path else ""))

    def cancel_armed(self) -> None:
        self.input.disarm()
        self.mode = LOOK
        self.say("perform cancelled")

    def cancel_matching(self) -> None:
        self._matching = None  # its result is dropped when it arrives
        self.mode = LOOK
        self.take_parts = []
        self.say("match cancelled (the take's recording is kept)")

    def samples_so_far(self) -> np.ndarray:
        """The take in progress, SAMPLE_DTYPE, shape (n,)."""
        if not self.take_parts:
            from capture.samples import empty_samples

            return empty_samples(0)
        if len(self.take_parts) > 1:
            self.take_parts = [np.concatenate(self.take_parts)]
        return self.take_parts[0]

    def _prepare(self, take):
        """Match and retime ``take`` (on the worker when matching in the background), eased when the toggle is on."""
        prep = self.s.prepare(take)
        self._ease_note = None
        if self.ease and take.span is not None:
            # the take covers only its span: keys outside it have no performed speed to ease from
            self._ease_note = "a partial retake is not eased (the ease reads the take's speed at every key)"
        elif self.ease:
            try:
                return self.s.ease_prepared(prep, self.output)
            except StudioError as exc:  # no key can ease: the plain match, and the reason in the top bar
                self._ease_note = str(exc)
        return prep

    def finish_take(self) -> None:
        samples = self.samples_so_far()
        path = self.stop_recorder("take ended")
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
            self._pool = self._pool or concurrent.futures.ThreadPoolExecutor(1, "perftime-match")
            self._matching = (self._pool.submit(self._prepare, take), path, t0)
            self.mode = MATCHING
            self.say(f"matching the take ({self.s.method}) ... Esc cancels")
            return
        try:
            self._matched(self._prepare(take), path, t0)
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
        if self._ease_note:
            self.say(f"{len(res.correspondence.pairs)} correspondences, not eased: {self._ease_note}", "warn")
            return
        eased = "; eased" if getattr(res, "ease", None) is not None else ""
        self.say(f"{len(res.correspondence.pairs)} correspondences ({res.correspondence.method}, {ms:.0f} ms); "
                 f"lowest confidence {lo:.2f}{eased}; E fixes, Space previews, Ctrl+S saves"
                 + (f"; recorded {path.name}" if path else ""), "info")

    def poll_take(self, s: np.ndarray) -> None:
        """This frame's samples ``s`` from the input: start, grow or end the take, and match it live."""
        if self._matching is not None:
            self._check_matching()
        if self.mode == ARMED:
            c = (s["flags"] & FLAG_CONTACT) != 0
            if self.input.name == "mouse" and s.shape[0]:
                W, H = self.s.viewport
                c &= (s["x"] >= 0) & (s["x"] < W) & (s["y"] >= 0) & (s["y"] < H)
            if np.any(c):
                k = int(np.argmax(c))
                self.start_take(by_contact=True)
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
                    self.finish_take()
                    return
            self._append(s)
        if self.input.ended:
            self.finish_take()
            return
        xs = self.samples_so_far()
        ok = (xs["flags"] & FLAG_VALID) != 0
        xs = xs[ok]
        if xs.shape[0] >= 2 and not self.input.three_d:
            xy = np.column_stack([xs["x"], xs["y"]]).astype(np.float64)
            t = np.asarray(xs["t"], dtype=np.float64)
            keep = np.concatenate([np.diff(t) > 0, [True]])
            _, rng = self.take_target_path()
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
                self.stop_recorder("write failed")

    def ghost_time(self) -> float:
        """Current-timing seconds the animation beside the stroke has reached (from the performed span's start)."""
        s = self.s
        lo = s.span_limits(self.span, self.overlap)[0]
        t0 = float(s.warp(np.array([s.motion.t[lo]]))[0])
        return float(min(t0 + (self.clock.now() - self.take_started) * self.speed, s.time_range()[1]))

    def take_view_points(self, v: np.ndarray) -> np.ndarray:
        """Viewport pixels (n, 2) of take samples: as given, or a 3-D take's x, y mapped like its cursor."""
        if self.input.three_d:
            return np.column_stack([v["x"] * self.input.scale + self.input.offset[0],
                                    v["y"] * self.input.scale + self.input.offset[1]]).astype(np.float64)
        return np.column_stack([v["x"], v["y"]]).astype(np.float64)

    def close_perform(self) -> None:
        """Stop a recording in progress (it stays on disk) and the matching worker."""
        self.stop_recorder("studio closed")
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
