"""Drive the studio like a user, headless: the tests' harness and ``perftime studio --screenshot``.

:class:`Driver` posts real pygame events (keys, clicks, drags) to the
event queue and steps the window frame by frame on a :class:`ManualClock`,
so a 3-second take takes 180 frames however fast the machine is, and the
same session always gives the same result.  :func:`run_tour` plays one
whole session — open, perform with a simulated pen, fix the match,
retake a span, preview, save — and writes a screenshot of each state.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any, Callable

import numpy as np

from capture.clock import HostClock


class ManualClock(HostClock):
    """A host clock that moves only when told (seconds)."""

    #: a scripted session: the studio then does all its work in the frame (deterministic)
    scripted = True

    def __init__(self, start: float = 0.0) -> None:
        super().__init__()
        self.t = float(start)

    def now(self) -> float:
        return self.t

    def advance(self, dt: float) -> None:
        self.t += float(dt)


class Driver:
    """Inject events into a :class:`~perftime.studio.app.Studio` and step it.

    Parameters
    ----------
    studio : Studio
        Built with ``clock=ManualClock()``.
    dt : float
        Seconds per frame.
    """

    def __init__(self, studio: Any, dt: float = 1 / 60) -> None:
        self.st = studio
        self.pg = studio.pg
        self.dt = dt
        self.buttons = (0, 0, 0)

    def frames(self, n: int = 1) -> None:
        adv = getattr(self.st.clock, "advance", None)  # a real clock runs by itself
        for _ in range(n):
            if adv is not None:
                adv(self.dt)
            self.st.step(dt=self.dt)

    def post(self, type_: int, **attrs: Any) -> None:
        self.pg.event.post(self.pg.event.Event(type_, **attrs))

    def key(self, key: int | str, mod: int = 0, frames: int = 1) -> None:
        pg = self.pg
        k = pg.key.key_code(key) if isinstance(key, str) else key
        self.post(pg.KEYDOWN, key=k, mod=mod, unicode="", scancode=0)
        self.post(pg.KEYUP, key=k, mod=mod, unicode="", scancode=0)
        self.frames(frames)

    def ctrl(self, key: str) -> None:
        self.key(key, self.pg.KMOD_LCTRL)

    def window_pos(self, view_xy) -> tuple[int, int]:
        return self.st.window_of_view(float(view_xy[0]), float(view_xy[1]))

    def move(self, pos: tuple[int, int], frames: int = 1) -> None:
        self.post(self.pg.MOUSEMOTION, pos=pos, rel=(0, 0), buttons=self.buttons, touch=False, window=None)
        self.frames(frames)

    def press(self, pos: tuple[int, int], frames: int = 1) -> None:
        self.buttons = (1, 0, 0)
        self.post(self.pg.MOUSEBUTTONDOWN, pos=pos, button=1, touch=False, window=None)
        self.frames(frames)

    def release(self, pos: tuple[int, int], frames: int = 1) -> None:
        self.buttons = (0, 0, 0)
        self.post(self.pg.MOUSEBUTTONUP, pos=pos, button=1, touch=False, window=None)
        self.frames(frames)

    def click_view(self, view_xy, frames: int = 1) -> None:
        p = self.window_pos(view_xy)
        self.move(p, 0)
        self.press(p, 0)
        self.release(p, frames)

    def drag_view(self, a, b, steps: int = 6) -> None:
        pa, pb = self.window_pos(a), self.window_pos(b)
        self.move(pa, 0)
        self.press(pa, 1)
        for f in np.linspace(0, 1, steps)[1:]:
            self.move((int(round(pa[0] + f * (pb[0] - pa[0]))), int(round(pa[1] + f * (pb[1] - pa[1])))), 1)
        self.release(pb, 1)

    def draw_with_mouse(self, points: np.ndarray, seconds: float) -> None:
        """Trace ``points`` (viewport pixels, (n, 2)) with the left button held, over ``seconds``."""
        n = max(2, int(round(seconds / self.dt)))
        idx = np.linspace(0, points.shape[0] - 1, n).round().astype(int)
        self.move(self.window_pos(points[0]), 1)
        self.press(self.window_pos(points[0]), 1)
        for i in idx[1:]:
            self.move(self.window_pos(points[i]), 1)
        self.release(self.window_pos(points[-1]), 2)

    def wait_until(self, cond: Callable[[], bool], max_frames: int = 2000) -> int:
        for k in range(max_frames):
            if cond():
                return k
            self.frames(1)
        raise TimeoutError(f"condition not met after {max_frames} frames (mode {self.st.mode}, message {self.st.message!r})")


class TourError(RuntimeError):
    """A step of the scripted session did not do what it should."""


def _check(ok: bool, studio: Any) -> None:
    if not ok:
        raise TourError(f"studio tour: a step failed in mode {studio.mode!r}: {studio.message}")


def scene_copy(scene: Path, folder: Path, *, overwrite: bool = True) -> Path:
    """Copy ``scene`` and the files it reads (buffers, images beside it) into ``folder``; the copy's path.

    With ``overwrite=False`` files already in ``folder`` are left as they are.
    """
    from scenefiles import load_scene

    scene = Path(scene)
    base = scene.parent.resolve()
    folder.mkdir(parents=True, exist_ok=True)
    for f in load_scene(scene).input_files():
        f = Path(f).resolve()
        try:
            rel = f.relative_to(base)
        except ValueError:
            continue  # a file outside the scene's folder is read where it is
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        if overwrite or not (folder / rel).exists():
            shutil.copyfile(f, folder / rel)
    return folder / scene.name


def bundled_scene_copy(folder: Path) -> Path:
    """Copy the bundled bouncing-ball scene into ``folder`` and return the copy's path."""
    import recordings

    return scene_copy(recordings.path("bounce", "bounce.gltf"), folder)


def run_tour(out: Path, *, scene: Path | None = None, size: tuple[int, int] = (1400, 880),
             viewport: tuple[int, int] = (1280, 720), progress: Callable[[str], None] | None = None,
             ) -> tuple[list[Path], dict]:
    """Play a whole studio session headless and write a screenshot of each state into ``out``.

    A copy of the scene (default: the bundled bouncing ball) in
    ``out/scene`` is opened (so its takes and the saved result land there), performed with a simulated pen that eases along the path,
    one correspondence is moved and one deleted, a span of keys is
    retaken, the result is previewed against the original and saved; then
    a few keys are tapped in tap mode (and the taps cancelled).

    Returns
    -------
    (list of Path, dict)
        The screenshots, and the session's summary at the end.
    """
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    from perftime.studio.app import Studio
    from perftime.studio.session import Session, StudioError

    say = progress or (lambda m: None)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StudioError(f"--screenshot {out}: is a file; expected a folder for the screenshots")
    # what this call creates is removed again if the scene cannot be opened: nothing is left behind
    made = [d for d in (out, out / "scene") if not d.exists()]
    before = set((out / "scene").rglob("*")) if (out / "scene").is_dir() else set()
    try:
        out.mkdir(parents=True, exist_ok=True)
        scene = bundled_scene_copy(out / "scene") if scene is None else scene_copy(Path(scene), out / "scene")
        session = Session(scene, viewport=viewport)
    except BaseException:
        new = set((out / "scene").rglob("*")) - before if (out / "scene").is_dir() else set()
        for f in sorted(new, key=lambda q: len(q.parts), reverse=True):
            f.rmdir() if f.is_dir() else f.unlink(missing_ok=True)
        for d in reversed(made):
            try:
                d.rmdir()
            except OSError:
                pass
        raise
    studio = Studio(session, device="sim:path?period=2.5&profile=ease&rate=200&seed=3", size=size,
                    clock=ManualClock())
    d = Driver(studio)
    shots: list[Path] = []

    def shot(name: str) -> None:
        shots.append(studio.screenshot(out / f"{len(shots) + 1:02d}-{name}.png"))
        say(f"  {name}: {studio.message}")

    try:
        d.frames(2)
        shot("look")
        d.key("h")
        shot("help")
        d.key("h")
        say("performing with a simulated pen ...")
        d.key("p")
        d.frames(80)
        shot("perform-live")
        d.wait_until(lambda: studio.mode == "look")
        d.frames(1)
        _check(session.result is not None, studio)
        shot("match")
        d.key("e")
        pairs = session.pairs()
        if len(pairs) > 3:
            n = len(pairs) // 2
            m, t, _c, _p = pairs[n]
            ts = studio.timing_screen()
            j = min(t + max(3, len(ts) // 40), len(ts) - 2)
            d.drag_view(studio.match_labels()[n][1], ts[j])
            shot("fix-moved")
            d.click_view(studio.match_labels()[1][0])
            d.key("delete")
            shot("fix-deleted")
            d.ctrl("z")
            d.ctrl("y")
        d.key("escape")
        d.key("escape")
        k = len(session.key_times)
        if k >= 4:
            d.key("k")
            d.click_view(session.motion.screen[session.key_index[1]])
            d.click_view(session.motion.screen[session.key_index[min(3, k - 1)]])
            shot("span-selected")
            say("retaking the span ...")
            d.key("p")
            d.wait_until(lambda: studio.mode == "look")
            d.frames(1)
            _check(session.state.take is not None and session.state.take.span is not None, studio)
            shot("span-retaken")
        d.key("c")
        d.key("space")
        d.frames(50)
        shot("preview-compare")
        d.key("space")
        d.ctrl("s")
        _check(session.last_saved is not None, studio)
        shot("saved")
        say("tapping the keys ...")
        d.key("a")
        for _ in range(min(4, studio.taps_expected - 1)):
            d.frames(25)
            d.key("space")
        _check(studio.mode == "tap" and len(studio.taps) >= 2, studio)
        shot("taps")
        d.key("escape")
    finally:
        studio.close()
    return shots, session.summary()
