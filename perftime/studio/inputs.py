"""Where the studio's takes come from: the mouse, any device URL, or a simulated pen on the path.

Every input hands out samples (``SAMPLE_DTYPE``) in the session's logical
viewport pixels (2-D) — a tablet's millimetres or a webcam's image pixels
are fitted onto the viewport, keeping their aspect — or, for a 3-D wand,
metres with x, y also shown as a cursor.  What an input can do (contact,
depth, pixels to use as given) is what its device says in
:attr:`capture.device.Device.capabilities`; nothing here asks for a scheme's name.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import numpy as np

from capture.clock import HostClock
from capture.info import Capabilities, DeviceInfo
from capture.samples import FLAG_VALID, empty_samples

#: the studio's own simulated pen that traces the motion path being performed
SIM_PATH_PREFIX = "sim:path"


class StudioInput:
    """Base: a sample source for takes.

    Attributes
    ----------
    name : str
        What the panel shows.
    has_contact : bool
        The source reports pen contact (a take is a contact span); else Space starts and stops it.
    three_d : bool
        Samples carry a depth (z, metres).
    capabilities : Capabilities or None
        What the open device says its samples carry (None before a device is open).
    """

    name = "input"
    has_contact = True
    three_d = False
    capabilities: Capabilities | None = None

    def __init__(self, viewport: tuple[int, int], clock: HostClock) -> None:
        self.viewport = viewport
        self.clock = clock
        self.cursor: tuple[float, float] | None = None
        self.ended = False

    def arm(self, path_screen: np.ndarray) -> None:
        """Get ready for a take of ``path_screen`` (shape (n, 2), viewport pixels)."""

    def poll(self, events: list[Any]) -> np.ndarray:
        """New samples since the last poll, mapped; ``events`` are this frame's pygame events."""
        raise NotImplementedError

    def disarm(self) -> None:
        """The take ended or was cancelled."""

    def close(self) -> None:
        """Release the device."""

    def info(self) -> DeviceInfo:
        """What the recording's header says produced the (mapped) samples."""
        raise NotImplementedError


class MouseInput(StudioInput):
    """The mouse in the studio window; ``to_view`` maps window pixels to viewport pixels."""

    name = "mouse"

    def __init__(self, viewport: tuple[int, int], clock: HostClock, to_view: Callable[[float, float], tuple[float, float]]):
        super().__init__(viewport, clock)
        from capture.mouse.device import MouseDevice

        self.to_view = to_view
        self.dev = MouseDevice("mouse:", clock=clock)
        self.dev.open()
        self.capabilities = self.dev.capabilities
        self.has_contact = self.capabilities.contact

    def poll(self, events: list[Any]) -> np.ndarray:
        s = self.dev.feed(events)
        if s.shape[0]:
            xs, ys = s["x"].copy(), s["y"].copy()
            for k in range(s.shape[0]):
                s["x"][k], s["y"][k] = self.to_view(float(xs[k]), float(ys[k]))
            self.cursor = (float(s["x"][-1]), float(s["y"][-1]))
        self.dev.take_other_events()
        return s

    def info(self) -> DeviceInfo:
        w, h = self.viewport
        return dataclasses.replace(
            self.dev.info, ranges={"x": (0.0, float(w - 1)), "y": (0.0, float(h - 1))},
            extra={**self.dev.info.extra, "mapped": "window pixels mapped to the studio's viewport pixels"},
        )

    def close(self) -> None:
        try:
            self.dev._own_window = False  # the window is the studio's
            self.dev.close()
        except Exception:
            pass


class DeviceInput(StudioInput):
    """Any ``capture`` device URL (tablet, serial, wand, replay, sim shapes), fitted onto the viewport."""

    def __init__(self, url: str, viewport: tuple[int, int], clock: HostClock) -> None:
        super().__init__(viewport, clock)
        from capture.registry import open_device

        self.url = url
        self.dev = open_device(url, clock=clock)
        inf = self.dev.info
        self.capabilities = self.dev.capabilities
        self.name = inf.name or url
        self.three_d = self.capabilities.three_d
        self.has_contact = self.capabilities.contact
        self._fit(inf, self.capabilities)

    def _fit(self, inf: DeviceInfo, caps: Capabilities) -> None:
        """A scale and offset putting the device's x, y in the viewport.

        Pixels the device says are the path's own (``caps.scene_pixels``: a
        simulated or replayed take) are taken as viewport pixels; a device with an x, y range (a tablet in mm, a webcam image) has it
        fitted onto the viewport with a 10% margin, aspect kept; 3-D metres
        without a range get 1 m = 0.8 viewport heights, centred.
        """
        w, h = self.viewport
        rx, ry = inf.ranges.get("x"), inf.ranges.get("y")
        if inf.units == "pixels" and (caps.scene_pixels or rx is None or ry is None):
            self.scale, self.offset, how = 1.0, np.zeros(2), "as given (viewport pixels)"
        elif rx is None or ry is None:
            self.scale, self.offset, how = 0.8 * h, np.array([w / 2, h / 2]), "1 m = 0.8 viewport heights, centred"
        else:
            sx = (rx[1] - rx[0]) or 1.0
            sy = (ry[1] - ry[0]) or 1.0
            self.scale = float(min(0.8 * w / sx, 0.8 * h / sy))
            self.offset = np.array([w / 2 - self.scale * (rx[0] + rx[1]) / 2, h / 2 - self.scale * (ry[0] + ry[1]) / 2])
            how = f"device x, y range ({inf.units}) fitted onto the viewport, aspect kept"
        self.mapping = {"scale": self.scale, "offset": self.offset.tolist(), "how": how}

    def poll(self, events: list[Any]) -> np.ndarray:
        s = self.dev.read()
        if s.shape[0] == 0:
            self.ended = bool(getattr(self.dev, "ended", False))
            return s
        s = s.copy()
        if not self.three_d:
            s["x"] = s["x"] * self.scale + self.offset[0]
            s["y"] = s["y"] * self.scale + self.offset[1]
            cx, cy = s["x"], s["y"]
        else:
            cx = s["x"] * self.scale + self.offset[0]
            cy = s["y"] * self.scale + self.offset[1]
        ok = np.isfinite(cx) & np.isfinite(cy) & ((s["flags"] & FLAG_VALID) != 0)
        if np.any(ok):
            k = int(np.nonzero(ok)[0][-1])
            self.cursor = (float(cx[k]), float(cy[k]))
        self.ended = bool(getattr(self.dev, "ended", False))
        return s

    def info(self) -> DeviceInfo:
        inf = self.dev.info
        if self.three_d:
            return inf
        w, h = self.viewport
        return dataclasses.replace(
            inf, units="pixels", ranges={"x": (0.0, float(w - 1)), "y": (0.0, float(h - 1))},
            extra={**inf.extra, "mapped_from_units": inf.units, "mapping": self.mapping},
        )

    def close(self) -> None:
        try:
            self.dev.close()
        except Exception:
            pass


class SimPathInput(StudioInput):
    """A simulated pen tracing the path being performed (``sim:path?period=3&profile=ease&...``).

    Any :class:`capture.sim.device.SimDevice` option is accepted; by default
    one traversal of ``period`` seconds in real time, with the pen down.
    """

    def __init__(self, url: str, viewport: tuple[int, int], clock: HostClock) -> None:
        super().__init__(viewport, clock)
        from capture.sim.device import SimDevice
        from capture.errors import DeviceURLError

        from capture.device import split_url

        if url.split("?")[0].rstrip("/") not in (SIM_PATH_PREFIX, "sim://path"):
            raise DeviceURLError(f"{url!r}: expected sim:path[?OPTION=VALUE&...]")
        inner = url.replace("sim:path", "sim:", 1) if url.startswith("sim:path") else url.replace("sim://path", "sim:", 1)
        try:
            opts: dict[str, Any] = SimDevice.parse_options(split_url(inner))
        except DeviceURLError as exc:  # quote the URL as the user typed it
            raise DeviceURLError(str(exc).replace(repr(inner), repr(url)).replace(inner, url)) from None
        opts.setdefault("period", 3.0)
        opts.setdefault("duration", opts["period"])
        opts.setdefault("profile", "ease")
        self.opts = opts
        self.url = url
        self.name = f"simulated pen ({url})"
        self.dev = None
        self._cls = SimDevice
        self.has_contact = opts.get("pen", "down") != "hover"

    def arm(self, path_screen: np.ndarray) -> None:
        self.close()
        self.dev = self._cls.from_path(np.asarray(path_screen, dtype=np.float64), clock=self.clock,
                                       name="studio path", **self.opts)
        self.dev.open()
        self.capabilities = self.dev.capabilities
        self.ended = False

    def poll(self, events: list[Any]) -> np.ndarray:
        if self.dev is None:
            return empty_samples(0)
        s = self.dev.read()
        if s.shape[0]:
            self.cursor = (float(s["x"][-1]), float(s["y"][-1]))
        self.ended = bool(self.dev.ended)
        return s

    def disarm(self) -> None:
        self.close()

    def info(self) -> DeviceInfo:
        if self.dev is None:
            return DeviceInfo(scheme="sim", name="simulated pen", url=self.url)
        return self.dev.info

    def close(self) -> None:
        if self.dev is not None:
            try:
                self.dev.close()
            except Exception:
                pass
        self.dev = None


def is_mouse(url: str | None) -> bool:
    """Whether ``--device`` means the studio window's own mouse."""
    return url is None or url.split("?")[0] in ("mouse:", "mouse", "mouse://")


def open_input(url: str | None, viewport: tuple[int, int], clock: HostClock,
               to_view: Callable[[float, float], tuple[float, float]]) -> StudioInput:
    """The input for ``--device URL`` (None or ``mouse:`` for the mouse)."""
    if is_mouse(url):
        return MouseInput(viewport, clock, to_view)
    if url.startswith(SIM_PATH_PREFIX) or url.startswith("sim://path"):
        return SimPathInput(url, viewport, clock)
    return DeviceInput(url, viewport, clock)
