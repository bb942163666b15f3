"""``mouse:`` — pointer samples from a pygame window.

URLs::

    mouse:                      a window of the default size (or the studio's window)
    mouse:?size=1280x720&title=perform

The device reads the pygame event queue: each ``MOUSEMOTION``,
``MOUSEBUTTONDOWN``/``UP`` and window enter/leave event becomes one sample
in window pixels (origin top-left, y down) with the button bitmask (bit 0
left, 1 middle, 2 right, 3.. extra buttons) and ``FLAG_CONTACT`` while the
left button is held.  Leaving the window gives a sample without
``FLAG_IN_RANGE`` at the last position.

Timestamps, honestly: pygame 2 events carry no timestamp, so a sample is
stamped with the host clock when :meth:`read` takes it off the queue.  All
events taken in one read share that time, and each is late by up to one
poll interval; ``info.timestamp_source`` is ``"poll"`` and
``info.timestamp_resolution`` None.  Poll often (every frame at least).
If an event does carry a ``timestamp`` attribute in milliseconds (SDL
ticks, as some pygame builds provide), it is used as the device clock and
mapped onto the host clock with a :class:`~capture.clock.ClockMapping`
(``timestamp_source="device"``, resolution 1 ms).

If a pygame window already exists (the studio), the device uses it;
otherwise it opens its own window, and closing that window ends the
stream.  :meth:`MouseDevice.read` takes the *whole* event queue (pygame
hands out events filtered by type grouped by type, which would lose their
order) and keeps the events it does not use for the application in
:meth:`MouseDevice.take_other_events`; an application that owns its event
loop can instead pass its events to :meth:`MouseDevice.feed`.  Tests run it headless with ``SDL_VIDEODRIVER=dummy`` and
events posted with ``pygame.event.post``.
"""

from __future__ import annotations

import contextlib
import os
from typing import Any, Iterator

import numpy as np

from capture.clock import ClockMapping, HostClock
from capture.device import Device, Option
from capture.errors import CaptureError, DeviceNotFoundError
from capture.info import Capabilities, DeviceInfo
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples


def _pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame
    except ImportError as exc:  # pragma: no cover - pygame is a dependency
        raise CaptureError(f"mouse: pygame is not importable ({exc}); install pygame>=2.5") from None
    return pygame


class MouseDevice(Device):
    """Mouse pointer in a pygame window (see the module docstring)."""

    scheme = "mouse"
    summary = "mouse pointer in a pygame window (window pixels, buttons; poll-time stamps)"
    location_help = "(none): write 'mouse:'"
    OPTIONS = (
        Option("size", "size", (800, 600), "window size in pixels when the device opens its own window"),
        Option("title", "str", "perftime: perform here", "window title of its own window"),
    )

    def __init__(self, url: str | None = None, *, clock: HostClock | None = None, **options: Any) -> None:
        super().__init__(url, clock=clock, **options)
        self._own_window = False
        self._buttons = 0
        self._pos = (np.nan, np.nan)
        self._in_range = True
        self._mapping: ClockMapping | None = None

    @classmethod
    def enumerate(cls) -> list[str]:
        pg = _pygame()
        was = pg.display.get_init()
        try:
            pg.display.init()
            driver = pg.display.get_driver()
            n = pg.display.get_num_displays()
        except pg.error as exc:
            return [f"(no display: {exc})"]
        finally:
            if not was:
                pg.display.quit()
        return [f"mouse:  (video driver {driver}, {n} display(s))"]

    def _open(self) -> DeviceInfo:
        pg = _pygame()
        self._pg = pg
        try:
            if not pg.display.get_init():
                pg.display.init()
            surf = pg.display.get_surface()
            if surf is None:
                surf = pg.display.set_mode(self.options["size"])
                pg.display.set_caption(self.options["title"])
                surf.fill((24, 24, 28))
                pg.display.flip()
                self._own_window = True
        except pg.error as exc:
            raise DeviceNotFoundError(
                f"{self.url!r}: cannot open a pygame window ({exc}); a display is needed "
                "(for headless use set SDL_VIDEODRIVER=dummy)"
            ) from None
        w, h = surf.get_size()
        self._size = (w, h)
        self._types = [pg.MOUSEMOTION, pg.MOUSEBUTTONDOWN, pg.MOUSEBUTTONUP]
        self._leave = getattr(pg, "WINDOWLEAVE", None)
        self._enter = getattr(pg, "WINDOWENTER", None)
        self._types += [e for e in (self._leave, self._enter) if e is not None]
        self._other: list[Any] = []
        self._buttons = 0
        self._mapping = None
        x, y = pg.mouse.get_pos()
        self._pos = (float(x), float(y))
        return self._make_info(device_clock=False)

    def _make_info(self, device_clock: bool) -> DeviceInfo:
        w, h = self._size
        pg = self._pg
        return DeviceInfo(
            scheme="mouse",
            name="mouse pointer",
            url=self.url,
            units="pixels",
            dims=2,
            ranges={"x": (0.0, float(w - 1)), "y": (0.0, float(h - 1))},
            nominal_rate=None,
            timestamp_resolution=1e-3 if device_clock else None,
            timestamp_source="device" if device_clock else "poll",
            has_device_clock=device_clock,
            extra={
                "window": [w, h],
                "own_window": self._own_window,
                "video_driver": pg.display.get_driver() if pg.display.get_init() else None,
                "timestamps": (
                    "SDL event ticks (ms) mapped onto the host clock"
                    if device_clock
                    else "pygame events carry no timestamp: stamped when read() polls the queue, late by up to one poll interval"
                ),
            },
        )

    def _close(self) -> None:
        if self._own_window and self._pg.display.get_init():
            self._pg.display.quit()
        self._own_window = False

    def feed(self, events: list[Any]) -> np.ndarray:
        """Turn pygame events into samples, without touching the queue.

        For applications that own the event loop; :meth:`read` uses it too.

        Parameters
        ----------
        events : list of pygame.event.Event
            Events in queue order; non-mouse events are ignored.

        Returns
        -------
        numpy.ndarray
            Shape ``(n,)``, dtype SAMPLE_DTYPE, one sample per mouse event.
        """
        pg = self._pg
        now = self.clock.now()
        out = empty_samples(len(events))
        ticks = np.full(len(events), np.nan)
        k = 0
        for ev in events:
            et = ev.type
            if et in (pg.QUIT, getattr(pg, "WINDOWCLOSE", -1)) and self._own_window:
                self.ended = True
                continue
            if et == pg.MOUSEMOTION:
                self._pos = (float(ev.pos[0]), float(ev.pos[1]))
                held = getattr(ev, "buttons", None)
                if held is not None:
                    mask = sum(1 << i for i, b in enumerate(held) if b)
                    self._buttons = (self._buttons & ~0b111) | mask
                self._in_range = True
            elif et in (pg.MOUSEBUTTONDOWN, pg.MOUSEBUTTONUP):
                if hasattr(ev, "pos"):
                    self._pos = (float(ev.pos[0]), float(ev.pos[1]))
                b = int(getattr(ev, "button", 1))
                if b in (4, 5):  # old-style wheel steps are not buttons
                    continue
                bit = 1 << (b - 1)
                self._buttons = self._buttons | bit if et == pg.MOUSEBUTTONDOWN else self._buttons & ~bit
            elif et == self._leave:
                self._in_range = False
            elif et == self._enter:
                self._in_range = True
            else:
                if len(self._other) < 10000:
                    self._other.append(ev)
                continue
            stamp = getattr(ev, "timestamp", None)
            if stamp is not None:
                ticks[k] = float(stamp) * 1e-3
            rec = out[k]
            rec["x"], rec["y"] = self._pos
            rec["buttons"] = self._buttons
            flags = FLAG_VALID if self._pos[0] == self._pos[0] else 0
            if self._in_range:
                flags |= FLAG_IN_RANGE
                if self._buttons & 1:
                    flags |= FLAG_CONTACT
            rec["flags"] = flags
            k += 1
        out, ticks = out[:k], ticks[:k]
        out["t"] = now
        have = np.isfinite(ticks)
        if have.any():
            if self._mapping is None:
                self._mapping = ClockMapping()
                self._info = self._make_info(device_clock=True)
            out["device_t"] = ticks
            # every event of this poll arrived by `now`; only the newest gives a tight bound
            self._mapping.add(ticks[have][-1:], np.array([now]))
            out["t"][have] = np.minimum(self._mapping.map(ticks[have]), now)
            out["t"] = np.maximum.accumulate(out["t"])
        return out

    @classmethod
    @contextlib.contextmanager
    def simulated(cls) -> Iterator[str | None]:
        """``mouse:`` itself: under ``SDL_VIDEODRIVER=dummy`` its window opens without a screen."""
        yield "mouse:"

    def _capabilities(self, info: DeviceInfo) -> Capabilities:
        """Contact is the left button held; the pointer moves without it; every button is reported."""
        return Capabilities(contact=True, hover=True, buttons=True)

    def _read(self) -> np.ndarray:
        pg = self._pg
        if not pg.display.get_init():
            from capture.errors import DeviceDisconnectedError

            raise DeviceDisconnectedError(f"{self.url!r}: the pygame display was closed")
        return self.feed(pg.event.get())

    def take_other_events(self) -> list[Any]:
        """Non-mouse events :meth:`read` took off the queue since the last call, in order (at most 10000 kept)."""
        out, self._other = self._other, []
        return out
