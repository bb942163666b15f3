"""Simulated pen tablets at the wire: a fake hidapi device.

:class:`FakeHidDevice` behaves like a ``hid.device()`` of the ``hidapi``
package (``open``, ``open_path``, ``read``, ``get_report_descriptor``,
``send_feature_report``, ``write``, ``set_nonblocking``, strings,
``close``): it hands out a *real* report descriptor and report bytes in the
format that descriptor declares, encoding a pen trajectory (hover, touch,
pressure, tilt, buttons, out of range).  The transport
(:mod:`capture.hid.device`) and the decoder (:mod:`capture.hid.pen`) then
run exactly the code they run for a real tablet.

:class:`FakeHidBackend` stands in for the ``hid`` module (``enumerate`` and
``device``) so the transport can be pointed at fake devices, including
unplugging and plugging them back.

:data:`BUILTIN_DESCRIPTORS` holds a few real descriptors (from the
linuxwacom wacom-hid-descriptors database, ODbL 1.0) so ``hid://sim``
works without files.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import HidError
from capture.hid.layout import PenLayout, layouts_from_descriptor

#: real descriptors: name -> (vendor id, product id, product string, hex).  Source:
#: github.com/linuxwacom/wacom-hid-descriptors @ 3dd4a3d4 (ODbL 1.0), files named in the comment.
BUILTIN_DESCRIPTORS: dict[str, tuple[int, int, str, str]] = {
    # XP-Pen Deco L/sysinfo.y9iVOhZiPM/0003:28BD:0935.000A.hid.bin (tests/fixtures: 0003_28BD_0935.000A.hid.bin)
    "xppen-deco-l": (
        0x28BD,
        0x0935,
        "XP-Pen Deco L (simulated)",
        "050d0901a10185020920a1000942094409467501950314250181029502810309329501810295028103751095013500a4050109306513550d2770c60000"
        "471027000081020931271077000047701700008102b40930450027ff1f0000750d95018102750195038101093d35c3453c15c3253c750895018102093e"
        "35c3453c15c3253c8102c0c005010907a10185f7050d0939a0750195088101050919012a0800950a142501810295468101c0c0",
    ),
}


@dataclass
class PenTrajectory:
    """A pen's path over time, in physical units.

    Attributes
    ----------
    t : numpy.ndarray, shape (n,)
        Seconds from the start, non-decreasing.
    x, y : numpy.ndarray, shape (n,)
        Millimetres (or counts for a layout in counts) from the tablet origin.
    pressure : numpy.ndarray, shape (n,)
        0..1.
    tilt_x, tilt_y : numpy.ndarray, shape (n,)
        Degrees.
    in_range, contact, eraser, barrel, secondary_barrel : numpy.ndarray of bool, shape (n,)
        Pen states.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    pressure: np.ndarray
    tilt_x: np.ndarray
    tilt_y: np.ndarray
    in_range: np.ndarray
    contact: np.ndarray
    eraser: np.ndarray
    barrel: np.ndarray
    secondary_barrel: np.ndarray

    def __len__(self) -> int:
        return int(self.t.shape[0])


def demo_trajectory(width: float, height: float, *, rate: float = 200.0, duration: float = 3.0, seed: int = 0) -> PenTrajectory:
    """A pen that comes into range, hovers, draws two strokes with pressure, tilt and a
    barrel-button press, flips to the eraser, and leaves.

    Parameters
    ----------
    width, height : float
        Active area in the layout's units (mm); the path keeps inside 10..90 % of it.
    rate : float
        Reports per second.
    duration : float
        Seconds.
    seed : int
        Random seed of the small wobble added to the path.

    Returns
    -------
    PenTrajectory
    """
    n = max(int(round(duration * rate)), 10)
    t = np.arange(n) / rate
    u = t / duration
    rng = np.random.default_rng(seed)
    wob = np.cumsum(rng.standard_normal((n, 2)), axis=0) * 0.002
    x = width * (0.5 + 0.35 * np.sin(2 * np.pi * u) + wob[:, 0])
    y = height * (0.5 + 0.3 * np.sin(4 * np.pi * u) + wob[:, 1])
    x = np.clip(x, 0.1 * width, 0.9 * width)
    y = np.clip(y, 0.1 * height, 0.9 * height)
    in_range = (u >= 0.05) & (u < 0.95)
    contact = ((u >= 0.15) & (u < 0.45)) | ((u >= 0.55) & (u < 0.8))
    pressure = np.where(contact, 0.2 + 0.75 * np.sin(np.pi * ((u - 0.15) / 0.3 % 1.0)) ** 2, 0.0)
    tilt_x = 40.0 * np.sin(2 * np.pi * u * 1.5)
    tilt_y = -30.0 * np.cos(2 * np.pi * u)
    barrel = (u >= 0.3) & (u < 0.4)
    eraser = (u >= 0.85) & (u < 0.95)
    return PenTrajectory(t, x, y, pressure, tilt_x, tilt_y, in_range, contact & in_range, eraser, barrel & in_range, np.zeros(n, dtype=bool))


def encode_trajectory(layout: PenLayout, traj: PenTrajectory) -> list[bytes]:
    """Encode a trajectory into report bytes of a layout (one report per point).

    Values are rounded to the nearest device count and clipped to each
    field's logical range; out of range, every field but the report id is 0.
    An eraser without an Invert/Eraser field in the layout is sent as the pen.
    """
    out = []
    bx, by = layout.x, layout.y
    for k in range(len(traj)):
        buf = bytearray(layout.report_length)
        if layout.report_id:
            buf[0] = layout.report_id
        if traj.in_range[k]:
            if layout.in_range is not None:
                layout.in_range.encode(buf, layout.in_range.equals if layout.in_range.equals is not None else 1)
            bx.encode(buf, bx.to_count(traj.x[k]))
            by.encode(buf, by.to_count(traj.y[k]))
            touching = bool(traj.contact[k])
            if layout.pressure is not None:
                layout.pressure.encode(buf, layout.pressure.to_count(traj.pressure[k]) if touching else 0)
            if layout.tip is not None and touching:
                layout.tip.encode(buf, 1)
            for bf, val in ((layout.tilt_x, traj.tilt_x[k]), (layout.tilt_y, traj.tilt_y[k])):
                if bf is not None:
                    bf.encode(buf, bf.to_count(val))
            if layout.barrel is not None and traj.barrel[k]:
                layout.barrel.encode(buf, 1)
            if layout.secondary_barrel is not None and traj.secondary_barrel[k]:
                layout.secondary_barrel.encode(buf, 1)
            if traj.eraser[k]:
                ebf = layout.invert if layout.invert is not None else layout.eraser
                if ebf is not None:
                    ebf.encode(buf, ebf.equals if ebf.equals is not None else 1)
        out.append(bytes(buf))
    return out


class FakeHidDevice:
    """A fake ``hid.device`` handing out a real descriptor and encoded reports.

    Parameters
    ----------
    descriptor : bytes
        A real report descriptor.
    reports : sequence of bytes
        Reports to hand out, in order.
    times : sequence of float, optional
        Seconds after :meth:`open` at which each report becomes readable
        (realtime pacing); None hands them out as fast as :meth:`read` is called.
    vendor_id, product_id : int
        Ids reported by :meth:`get_product_string` & co. and matched by :meth:`open`.
    product, manufacturer, serial : str
        USB strings.
    path : bytes
        What :meth:`open_path` accepts.
    loop : bool
        Start again from the first report after the last one.
    init : tuple, optional
        A vendor-mode tablet: ``("feature", bytes)``, ``("output", bytes)``
        or ``("string", index)``.  The device starts in its compatibility
        ("mouse") mode, handing out only ``mouse_reports`` (none: this
        interface is silent, as a real vendor interface is), and switches to
        ``reports`` (timed from that moment) when it receives exactly that
        init report or string request.  Unplugging resets it to mouse mode.
    mouse_reports : sequence of bytes
        What the device sends, over and over, before its init report.
    strings : dict of int to str, optional
        USB string descriptors by index, as hidapi's ``get_indexed_string``
        returns them (a UC-Logic tablet's pen parameters: see
        :mod:`capture.hid.uclogic`).  With it, an index not in the dict
        fails as hidapi does (``OSError``); without it every index reads
        ``"simulated parameters"``.
    """

    def __init__(
        self,
        descriptor: bytes,
        reports: Sequence[bytes],
        times: Sequence[float] | None = None,
        *,
        vendor_id: int = 0,
        product_id: int = 0,
        product: str = "simulated tablet",
        manufacturer: str = "perftime",
        serial: str = "SIM0001",
        path: bytes = b"sim:0",
        interface: int = 0,
        loop: bool = False,
        init: tuple[str, bytes | int] | None = None,
        mouse_reports: Sequence[bytes] = (),
        strings: dict[int, str] | None = None,
    ) -> None:
        self.descriptor = bytes(descriptor)
        self.strings = None if strings is None else dict(strings)
        self.init = init
        self.native = init is None
        self.mouse_reports = [bytes(r) for r in mouse_reports]
        self._mouse_next = 0
        self.strings_read: list[int] = []
        self.reports = [bytes(r) for r in reports]
        self.times = None if times is None else np.asarray(times, dtype=np.float64)
        self.vendor_id, self.product_id = vendor_id, product_id
        self.product, self.manufacturer, self.serial = product, manufacturer, serial
        self.path = path
        self.interface = interface
        self.loop = loop
        self.plugged = True
        self.is_open = False
        self.nonblocking = False
        self.feature_reports: list[bytes] = []
        self.output_reports: list[bytes] = []
        self._next = 0
        self._t0 = 0.0
        self._lock = threading.Lock()

    # -- the hidapi surface -----------------------------------------------------------
    def open(self, vendor_id: int = 0, product_id: int = 0, serial_number: str | None = None) -> None:
        if not self.plugged or (vendor_id, product_id) != (self.vendor_id, self.product_id):
            raise OSError("open failed")
        if serial_number is not None and serial_number != self.serial:
            raise OSError("open failed")
        self._start()

    def open_path(self, path: bytes) -> None:
        if not self.plugged or bytes(path) != self.path:
            raise OSError("open failed")
        self._start()

    def _start(self) -> None:
        self.is_open = True
        self._t0 = time.monotonic()

    def close(self) -> None:
        self.is_open = False

    def set_nonblocking(self, flag: int | bool) -> int:
        self.nonblocking = bool(flag)
        return 0

    def get_report_descriptor(self, max_length: int = 4096) -> list[int]:
        self._check()
        return list(self.descriptor[:max_length])

    def get_manufacturer_string(self) -> str:
        return self.manufacturer

    def get_product_string(self) -> str:
        return self.product

    def get_serial_number_string(self) -> str:
        return self.serial

    def send_feature_report(self, data: Sequence[int] | bytes) -> int:
        self._check()
        self.feature_reports.append(bytes(data))
        self._maybe_switch(("feature", bytes(data)))
        return len(data)

    def write(self, data: Sequence[int] | bytes) -> int:
        self._check()
        self.output_reports.append(bytes(data))
        self._maybe_switch(("output", bytes(data)))
        return len(data)

    def get_indexed_string(self, index: int) -> str:
        """A USB string descriptor (reading the init string switches a Huion-like tablet)."""
        self._check()
        self.strings_read.append(int(index))
        if self.strings is not None and int(index) not in self.strings:
            raise OSError(f"string descriptor {index} not found")
        self._maybe_switch(("string", int(index)))
        return "simulated parameters" if self.strings is None else self.strings[int(index)]

    def _maybe_switch(self, what: tuple[str, bytes | int]) -> None:
        if self.init is not None and not self.native and what == self.init:
            with self._lock:
                self.native = True
                self._next = 0
                self._t0 = time.monotonic()

    def read(self, max_length: int, timeout_ms: int = 0) -> list[int]:
        """Next report as a list of ints; ``[]`` when none is due within the timeout.

        Raises
        ------
        OSError
            The device was unplugged or is not open (as hidapi does).
        """
        self._check()
        if not self.native:
            if self.mouse_reports:
                time.sleep(0.005)
                r = self.mouse_reports[self._mouse_next % len(self.mouse_reports)]
                self._mouse_next += 1
                return list(r[:max_length])
            if timeout_ms:
                time.sleep(min(timeout_ms, 20) / 1000.0)
            return []
        with self._lock:
            if self._next >= len(self.reports):
                if not self.loop or not self.reports:
                    if timeout_ms:
                        time.sleep(min(timeout_ms, 20) / 1000.0)
                    return []
                self._next = 0
                self._t0 = time.monotonic() + 1.0 / 200
            k = self._next
            due = None if self.times is None else self._t0 + float(self.times[k])
        if due is not None:
            wait = due - time.monotonic()
            if wait > 0:
                if self.nonblocking or wait * 1000 > max(timeout_ms, 0):
                    time.sleep(min(wait, max(timeout_ms, 0) / 1000.0))
                    return []
                time.sleep(wait)
        self._check()
        with self._lock:
            self._next = k + 1
        return list(self.reports[k][:max_length])

    def _check(self) -> None:
        if not self.plugged:
            raise OSError("read error (device disconnected)")
        if not self.is_open:
            raise OSError("device is not open")

    # -- test controls -----------------------------------------------------------------
    def unplug(self) -> None:
        """Make every call fail as when the cable is pulled."""
        self.plugged = False
        self.is_open = False
        self.native = self.init is None  # a vendor-mode tablet loses its mode with power

    def replug(self) -> None:
        """Plug back in (must be opened again)."""
        self.plugged = True

    @property
    def exhausted(self) -> bool:
        """All reports handed out (and not looping); never before a vendor tablet's init."""
        return self.native and self._next >= len(self.reports) and not self.loop

    def info(self) -> dict[str, Any]:
        """An entry as ``hid.enumerate()`` returns it."""
        return {
            "path": self.path,
            "vendor_id": self.vendor_id,
            "product_id": self.product_id,
            "serial_number": self.serial,
            "manufacturer_string": self.manufacturer,
            "product_string": self.product,
            "interface_number": self.interface,
            "usage_page": 0x0D,
            "usage": 0x02,
            "release_number": 0x100,
        }


class FakeHidBackend:
    """A stand-in for the ``hid`` module serving :class:`FakeHidDevice` s.

    ``backend.device()`` returns a handle that opens whichever fake device
    matches (by ids/serial or path), as ``hid.device()`` does.
    """

    def __init__(self, devices: Sequence[FakeHidDevice] = ()) -> None:
        self.devices = list(devices)

    def enumerate(self, vendor_id: int = 0, product_id: int = 0) -> list[dict[str, Any]]:
        return [
            d.info()
            for d in self.devices
            if d.plugged and (vendor_id in (0, d.vendor_id)) and (product_id in (0, d.product_id))
        ]

    def device(self) -> "_Handle":
        return _Handle(self)


class _Handle:
    """What ``FakeHidBackend.device()`` returns: forwards to the fake device it opens."""

    def __init__(self, backend: FakeHidBackend) -> None:
        self._backend = backend
        self._dev: FakeHidDevice | None = None

    def open(self, vendor_id: int = 0, product_id: int = 0, serial_number: str | None = None) -> None:
        for d in self._backend.devices:
            if (d.vendor_id, d.product_id) == (vendor_id, product_id) and d.plugged and serial_number in (None, d.serial):
                d.open(vendor_id, product_id, serial_number)
                self._dev = d
                return
        raise OSError("open failed")

    def open_path(self, path: bytes) -> None:
        for d in self._backend.devices:
            if d.path == bytes(path) and d.plugged:
                d.open_path(path)
                self._dev = d
                return
        raise OSError("open failed")

    def __getattr__(self, name: str) -> Callable[..., Any]:
        if self._dev is None:
            raise OSError("device is not open")
        return getattr(self._dev, name)


def simulated_tablet(
    descriptor: bytes,
    trajectory: PenTrajectory | None = None,
    *,
    vendor_id: int = 0,
    product_id: int = 0,
    product: str = "simulated tablet",
    realtime: bool = True,
    loop: bool = False,
    rate: float = 200.0,
    duration: float = 3.0,
    seed: int = 0,
    path: bytes = b"sim:0",
) -> tuple[FakeHidDevice, PenTrajectory, PenLayout]:
    """A fake device from a real descriptor encoding a trajectory.

    Parameters
    ----------
    descriptor : bytes
        A real report descriptor that describes a pen.
    trajectory : PenTrajectory, optional
        What the pen does; :func:`demo_trajectory` over the tablet's area by default.
    realtime : bool
        Pace reports at the trajectory's times after ``open`` (else as fast as read).

    Returns
    -------
    (FakeHidDevice, PenTrajectory, PenLayout)
        The device, the trajectory it encodes and the layout used.  A layout
        without an In Range field cannot report the pen leaving: the points
        out of range are dropped from the trajectory (the device sends
        nothing then, as such tablets do).

    Raises
    ------
    HidError
        The descriptor describes no pen.
    """
    layouts = layouts_from_descriptor(parse_descriptor(descriptor))
    if not layouts:
        raise HidError("simulated tablet: the descriptor describes no pen (absolute X/Y with tip, pressure or in-range)")
    lay = layouts[0]
    if trajectory is None:
        trajectory = demo_trajectory(lay.width or 100.0, lay.height or 100.0, rate=rate, duration=duration, seed=seed)
    if lay.in_range is None:  # such a pen cannot say "out of range": the device is silent instead
        keep = trajectory.in_range
        trajectory = PenTrajectory(**{k: v[keep] for k, v in trajectory.__dict__.items()})
    reports = encode_trajectory(lay, trajectory)
    dev = FakeHidDevice(
        descriptor,
        reports,
        trajectory.t if realtime else None,
        vendor_id=vendor_id,
        product_id=product_id,
        product=product,
        path=path,
        loop=loop,
    )
    return dev, trajectory, lay


def encode_vendor_trajectory(
    layout: Any, traj: PenTrajectory, *, width_mm: float, height_mm: float, max_x: float, max_y: float, max_pressure: float
) -> tuple[list[bytes], PenTrajectory]:
    """Encode a trajectory into vendor-layout reports (see :mod:`capture.hid.vendor`).

    Parameters
    ----------
    layout : capture.hid.vendor.VendorLayout
    traj : PenTrajectory
        Positions in mm, pressure 0..1, tilt in degrees.
    width_mm, height_mm, max_x, max_y, max_pressure : float
        The profile's figures (counts = mm * max / size, rounded).

    Returns
    -------
    (list of bytes, PenTrajectory)
        The reports and the points they carry.  A layout without an
        in-range bit sends nothing while the pen is away (those points are
        dropped); one with it sends one out-of-range report when the pen
        leaves, then nothing.  The eraser is sent as the pen where the
        layout has no eraser bit.
    """
    out: list[bytes] = []
    keep = np.zeros(len(traj), dtype=bool)
    was_in = False
    for k in range(len(traj)):
        if not traj.in_range[k]:
            if layout.in_range_bit and was_in:
                out.append(layout.encode(x=0, y=0, in_range=False))
                keep[k] = True
            was_in = False
            continue
        was_in = True
        touching = bool(traj.contact[k])
        out.append(
            layout.encode(
                x=round(traj.x[k] * max_x / width_mm),
                y=round(traj.y[k] * max_y / height_mm),
                pressure=round(traj.pressure[k] * max_pressure) if touching else 0,
                tilt_x=round(traj.tilt_x[k]),
                tilt_y=round(traj.tilt_y[k]),
                tip=touching,
                barrel=bool(traj.barrel[k]),
                secondary_barrel=bool(traj.secondary_barrel[k]),
                eraser=bool(traj.eraser[k]),
            )
        )
        keep[k] = True
    return out, PenTrajectory(**{k: v[keep] for k, v in traj.__dict__.items()})


def simulated_vendor_tablet(
    profile: Any,
    descriptor: bytes,
    trajectory: PenTrajectory | None = None,
    *,
    realtime: bool = True,
    loop: bool = False,
    rate: float = 200.0,
    duration: float = 3.0,
    seed: int = 0,
    path: bytes = b"sim:vendor",
    interface: int = 0,
    mouse_reports: Sequence[bytes] = (),
) -> tuple[FakeHidDevice, PenTrajectory]:
    """A fake vendor-mode tablet: silent (or ``mouse_reports``) until its profile's init report.

    Parameters
    ----------
    profile : capture.hid.profiles.Profile
        A profile with a vendor-decoder layout and an init report or init string.
    descriptor : bytes
        The real descriptor of the tablet's vendor interface (one that
        describes no pen, e.g. a vendor-defined blob).
    trajectory : PenTrajectory, optional
        Default: :func:`demo_trajectory` over the profile's area.

    Returns
    -------
    (FakeHidDevice, PenTrajectory)
        The device and the points its reports carry (see :func:`encode_vendor_trajectory`).

    Raises
    ------
    HidError
        The profile has no vendor layout or no init.
    """
    from capture.hid.vendor import VENDOR_LAYOUTS

    spec = profile.layout_spec or {}
    if spec.get("decoder") not in VENDOR_LAYOUTS:
        raise HidError(f"simulated vendor tablet: profile {profile.id} has no vendor-decoder layout (layout {profile.layout_name!r})")
    if profile.init_report is not None:
        init: tuple[str, bytes | int] = profile.init_report
    elif profile.init_string is not None:
        init = ("string", profile.init_string)
    else:
        raise HidError(f"simulated vendor tablet: profile {profile.id} has no init report or init string")
    fig = profile.figures
    if trajectory is None:
        trajectory = demo_trajectory(fig["width_mm"], fig["height_mm"], rate=rate, duration=duration, seed=seed)
    reports, sent = encode_vendor_trajectory(
        VENDOR_LAYOUTS[spec["decoder"]],
        trajectory,
        width_mm=fig["width_mm"],
        height_mm=fig["height_mm"],
        max_x=fig["max_x"],
        max_y=fig["max_y"],
        max_pressure=fig["max_pressure"],
    )
    dev = FakeHidDevice(
        descriptor,
        reports,
        sent.t - sent.t[0] if realtime and len(sent) else None,
        vendor_id=profile.vendor_id,
        product_id=profile.product_id,
        product=f"{profile.name} (simulated, vendor interface)",
        path=path,
        interface=interface,
        loop=loop,
        init=init,
        mouse_reports=mouse_reports,
    )
    return dev, sent


def simulated_uclogic_tablet(
    protocol: int,
    descriptor: bytes,
    *,
    max_x: int,
    max_y: int,
    max_pressure: int,
    resolution: int,
    trajectory: PenTrajectory | None = None,
    vendor_id: int = 0x256C,
    product_id: int = 0x006E,
    product: str = "simulated UC-Logic tablet",
    realtime: bool = True,
    rate: float = 200.0,
    duration: float = 3.0,
    seed: int = 0,
    path: bytes = b"sim:uclogic",
    interface: int = 0,
    text_200: str | None = None,
    loop: bool = False,
) -> tuple[FakeHidDevice, PenTrajectory]:
    """A fake tablet speaking the UC-Logic protocol (see :mod:`capture.hid.uclogic`).

    It answers USB string 200 (protocol 2) or 100 (protocol 1) with its pen
    parameters in the published byte format, stays silent on the pen
    interface until that string is read, then sends vendor-layout reports
    (id 8, 12 bytes for protocol 2; id 7, 8 bytes for protocol 1).

    Parameters
    ----------
    protocol : {1, 2}
    descriptor : bytes
        The interface's real descriptor (one that describes no pen: a
        vendor-defined blob).
    max_x, max_y, max_pressure, resolution : int
        What the parameter string says (resolution in counts per inch).
    trajectory : PenTrajectory, optional
        In mm (default :func:`demo_trajectory` over the area).
    text_200 : str, optional
        For protocol 1: what string 200 reads instead (e.g. a firmware
        version text, as an XP-Pen G430 answers); absent: string 200 is refused.

    Returns
    -------
    (FakeHidDevice, PenTrajectory)
        The device and the points its reports carry.
    """
    from capture.hid.uclogic import STRING_V1, STRING_V2, descriptor_text, encode_params, parse_params_v1, parse_params_v2, v1_pen_layout
    from capture.hid.vendor import UCLogicV2

    raw = encode_params(protocol, max_x, max_y, max_pressure, resolution)
    params = parse_params_v2(raw) if protocol == 2 else parse_params_v1(raw)
    w, h = params.width_mm or float(max_x), params.height_mm or float(max_y)
    if trajectory is None:
        trajectory = demo_trajectory(w, h, rate=rate, duration=duration, seed=seed)
    strings: dict[int, str] = {}
    if protocol == 2:
        strings[STRING_V2] = descriptor_text(raw)
        reports, sent = encode_vendor_trajectory(UCLogicV2(), trajectory, width_mm=w, height_mm=h, max_x=max_x, max_y=max_y, max_pressure=max_pressure)
        init: tuple[str, bytes | int] = ("string", STRING_V2)
    else:
        strings[STRING_V1] = descriptor_text(raw)
        if text_200 is not None:
            strings[STRING_V2] = text_200
        lay = v1_pen_layout(params)
        reports = encode_trajectory(lay, trajectory)
        sent = trajectory
        init = ("string", STRING_V1)
    dev = FakeHidDevice(
        descriptor,
        reports,
        sent.t - sent.t[0] if realtime and len(sent) else None,
        vendor_id=vendor_id,
        product_id=product_id,
        product=product,
        path=path,
        interface=interface,
        loop=loop,
        init=init,
        strings=strings,
    )
    return dev, sent


#: built-in UC-Logic tablets: name -> (vendor id, product id, product, descriptor hex, protocol,
#: (max X, max Y, max pressure, counts per inch)).  The descriptor is a real vendor-interface one
#: (linuxwacom wacom-hid-descriptors @ 3dd4a3d4, ODbL 1.0: Huion H580X 0003:256C:0064.000D, a
#: vendor-defined 12-byte report 8); the parameters are those a Huion New 1060 Plus sends in its
#: string descriptor 200 (DIGImend tablets probe.txt).
BUILTIN_UCLOGIC: dict[str, tuple[int, int, str, str, int, tuple[int, int, int, int]]] = {
    "huion-uclogic-v2": (
        0x256C,
        0x0064,
        "Huion tablet (simulated, UC-Logic protocol 2)",
        "0600ff0901a10185087558950109018102c0",
        2,
        (50800, 31750, 8191, 5080),
    ),
}


def builtin_tablet(name: str = "xppen-deco-l", **kw: Any) -> tuple[FakeHidDevice, PenTrajectory, PenLayout]:
    """:func:`simulated_tablet` from one of :data:`BUILTIN_DESCRIPTORS`, or :func:`simulated_uclogic_tablet` from :data:`BUILTIN_UCLOGIC`.

    For a UC-Logic tablet the layout returned describes the stream (its
    units and extent), as the transport's device info does.
    """
    if name in BUILTIN_UCLOGIC:
        from capture.hid.vendor import UCLogicV2, VendorPenDecoder, VendorScale

        vid, pid, product, hx, protocol, (mx, my, mp, res) = BUILTIN_UCLOGIC[name]
        dev, traj = simulated_uclogic_tablet(
            protocol, bytes.fromhex(hx), max_x=mx, max_y=my, max_pressure=mp, resolution=res, vendor_id=vid, product_id=pid,
            product=product, path=f"sim:{name}".encode(), **kw,
        )
        w, h = mx / res * 25.4, my / res * 25.4
        return dev, traj, VendorPenDecoder(UCLogicV2(), VendorScale(w, h, mx, my, mp), source="UC-Logic protocol 2").summary()
    if name not in BUILTIN_DESCRIPTORS:
        known = ", ".join(list(BUILTIN_DESCRIPTORS) + list(BUILTIN_UCLOGIC))
        raise HidError(f"unknown built-in simulated tablet {name!r}; expected one of {known}")
    vid, pid, product, hx = BUILTIN_DESCRIPTORS[name]
    return simulated_tablet(bytes.fromhex(hx), vendor_id=vid, product_id=pid, product=product, **kw)


__all__ = [
    "PenTrajectory",
    "demo_trajectory",
    "encode_trajectory",
    "FakeHidDevice",
    "FakeHidBackend",
    "simulated_tablet",
    "simulated_vendor_tablet",
    "simulated_uclogic_tablet",
    "encode_vendor_trajectory",
    "builtin_tablet",
    "BUILTIN_DESCRIPTORS",
    "BUILTIN_UCLOGIC",
]
