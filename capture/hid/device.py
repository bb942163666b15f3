"""``hid:`` — pen tablets read through hidapi.

URLs::

    hid://056a:0374                     vendor:product id (hex); the interface whose descriptor has a pen
    hid://056a:0374?interface=2&serial=8BA00L1000123
    hid:///dev/hidraw3                  a hidraw node (any hidapi path)
    hid://sim[?tablet=xppen-deco-l]     a simulated tablet at the wire (real descriptor, real-format reports)
    hid://sim?descriptor=/path/x.hid.bin
    hid:///path/take.hidrec.txt         replay a hid-recorder capture (hid-tools text format)

The transport splits as the design asks: hidapi I/O here, pure parsing in
:mod:`capture.hid` (descriptor → :class:`~capture.hid.layout.PenLayout`,
corrected by the vendor quirks of :mod:`capture.hid.quirks` and sized from
a profile of :mod:`capture.hid.profiles` where the descriptor gives no
units; a profile's vendor layout where the descriptor does not describe the
pen; or, on a silent Huion / UC-Logic / XP-Pen interface, the UC-Logic
handshake of :mod:`capture.hid.uclogic`).  Interfaces are tried in this
order: a profile's vendor layout, a descriptor pen in millimetres, the
UC-Logic handshake, a descriptor pen in counts.  A take whose every report
is ignored is an error naming the report ids seen and expected
(:meth:`HidTabletDevice.take_report`, and :meth:`read` when a simulated or
replayed stream ends).  A read thread blocks in ``hid.device.read`` and stamps
each report with the host clock the moment it returns
(``timestamp_source="host"``); :meth:`HidTabletDevice.read` decodes what
has arrived.  When the tablet is unplugged the thread closes the handle,
notes the event and, with ``reconnect=1`` (default), reopens the same
tablet when it comes back (sending its init report again); with
``reconnect=0`` :meth:`read` raises
:class:`~capture.errors.DeviceDisconnectedError`.  ``raw=PATH`` also writes
every report to a hid-recorder capture, so a take can be decoded again or
attached to a bug report.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import os
import sys
import threading
import time
from pathlib import Path
from typing import IO, Any, Iterator

import numpy as np

from capture.clock import HostClock
from capture.device import Device, Option, ParsedURL
from capture.errors import CaptureError, DeviceDisconnectedError, DeviceNotFoundError, DeviceURLError
from capture.hid.access import access_advice, load_hidapi, unreadable_hidraw
from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import DescriptorError, HidAccessError, HidError
from capture.hid.layout import PenLayout
from capture.hid.pen import PenDecoder
from capture.hid.profiles import Profile, find_profile, load_profiles
from capture.hid.quirks import resolve_layouts
from capture.hid.recording import read_capture, write_capture
from capture.hid.sim import BUILTIN_DESCRIPTORS, BUILTIN_UCLOGIC, FakeHidBackend, FakeHidDevice, builtin_tablet, simulated_tablet
from capture.hid.uclogic import STRING_V1, STRING_V2, UCLOGIC_VENDOR_IDS, UCLogicParams, descriptor_text, read_params, v1_pen_layout
from capture.hid.vendor import UCLogicV2, VendorPenDecoder, VendorScale
from capture.info import Capabilities, DeviceInfo
from capture.samples import empty_samples

log = logging.getLogger(__name__)


def _parse_ids(text: str, url: str) -> tuple[int, int]:
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        vid, pid = (int(p, 16) for p in parts)
        if not (0 <= vid <= 0xFFFF and 0 <= pid <= 0xFFFF):
            raise ValueError
    except ValueError:
        raise DeviceURLError(
            f"{url!r}: location {text!r}: expected VID:PID in hex, e.g. hid://056a:0374, or a path as hid:///dev/hidraw3, "
            "or hid://sim for a simulated tablet"
        ) from None
    return vid, pid


def _is_capture_file(path: str) -> bool:
    p = Path(path)
    if not p.is_file():
        return False
    try:
        with p.open("rb") as fh:
            head = fh.read(64).lstrip()
    except OSError:
        return False
    return head[:2] in (b"D:", b"R:", b"N:", b"I:", b"E:") or head[:1] == b"#"


class HidTabletDevice(Device):
    """A pen tablet through hidapi (see the module docstring).

    Parameters
    ----------
    url : str, optional
        The URL (recorded in the info).
    target : tuple
        ``("ids", vid, pid)``, ``("path", path)``, ``("sim", None)`` or ``("capture", path)``.
    backend : module-like, optional
        Something with ``enumerate()`` and ``device()`` like the ``hid``
        module (tests pass a :class:`~capture.hid.sim.FakeHidBackend`);
        hidapi by default.
    clock : HostClock, optional
    **options
        See :attr:`OPTIONS`.
    """

    scheme = "hid"
    summary = "pen tablets through hidapi (mm, pressure 0..1, tilt degrees, host stamps at read); hid://sim simulates one"
    location_help = (
        "VID:PID in hex (hid://056a:0374), a hidraw/hidapi path (hid:///dev/hidraw3), a hid-recorder capture "
        "file to replay (hid:///path/take.txt), or 'sim' (hid://sim) for a simulated tablet"
    )
    OPTIONS = (
        Option("interface", "int", -1, "USB interface number; -1: the interface whose descriptor has a pen", minimum=-1, maximum=255),
        Option("serial", "str", "", "USB serial number, to pick one of several identical tablets"),
        Option("reconnect", "bool", True, "reopen the tablet when it is unplugged and plugged back (0: read() raises)"),
        Option("init", "bool", True, "send the profile's init report (native mode) when the profile decodes a vendor byte layout"),
        Option(
            "vendor",
            "choice",
            "verified",
            "vendor byte layouts on interfaces whose descriptor shows no pen: 'verified' (checked against real reports), "
            "'any' (also partly verified ones, e.g. XP-Pen), 'off' (descriptor only)",
            choices=("verified", "any", "off"),
        ),
        Option(
            "uclogic",
            "bool",
            True,
            "Huion/Gaomon/Ugee/XP-Pen interfaces that describe no pen: read the UC-Logic pen parameters (USB string 200, "
            "else 100), which switches the tablet to its vendor reports (0: never)",
        ),
        Option("raw", "str", "", "also write every report to this hid-recorder capture file"),
        Option(
            "tablet",
            "choice",
            "xppen-deco-l",
            "hid://sim: built-in tablet (a real descriptor; huion-uclogic-v2 answers the UC-Logic handshake)",
            choices=tuple(BUILTIN_DESCRIPTORS) + tuple(BUILTIN_UCLOGIC),
        ),
        Option("descriptor", "str", "", "hid://sim: path of a real report descriptor (.hid.bin) to simulate instead"),
        Option("duration", "float", 3.0, "hid://sim: seconds of pen trajectory", minimum=0.01),
        Option("rate", "float", 200.0, "hid://sim: reports per second", minimum=1.0, maximum=10000.0),
        Option("loop", "bool", False, "hid://sim and captures: start again at the end"),
        Option("realtime", "bool", True, "hid://sim and captures: pace reports by their times (0: as fast as possible)"),
    )

    def __init__(
        self,
        url: str | None = None,
        *,
        target: tuple = ("sim", None),
        backend: Any = None,
        clock: HostClock | None = None,
        **options: Any,
    ) -> None:
        super().__init__(url, clock=clock, **options)
        self.target = target
        self._backend = backend
        self._pen: PenLayout | None = None  # the layout the open stream is decoded with
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._queue: collections.deque[tuple[float, bytes]] = collections.deque()
        self._handle: Any = None
        self._disconnected = False
        self.events: list[tuple[float, str]] = []
        self.decoder: PenDecoder | None = None
        self.descriptor: bytes = b""
        self.profile: Profile | None = None
        self._raw: IO[str] | None = None
        self._source_done = False
        self.reports_read = 0
        self.notes: list[str] = []
        self.init_sent = 0
        self._vendor_mode = False
        self.quirks: list[str] = []
        self.uclogic: UCLogicParams | None = None
        self.samples_out = 0
        self._warned: list[str] = []
        self._mode = ""

    # -- URLs and listing ----------------------------------------------------------------
    @classmethod
    def from_url(cls, parsed: ParsedURL, *, clock: HostClock | None = None) -> "HidTabletDevice":
        opts = cls.parse_options(parsed)
        loc, path = parsed.location, parsed.path
        if loc.lower() == "sim":
            if path.strip("/"):
                raise DeviceURLError(f"{parsed.url!r}: hid://sim takes no path; use ?descriptor=/path/file.hid.bin")
            target: tuple = ("sim", None)
        elif loc:
            if path.strip("/"):
                raise DeviceURLError(f"{parsed.url!r}: hid://VID:PID takes no path; for a path write hid:///dev/hidraw3")
            vid, pid = _parse_ids(loc, parsed.url)
            target = ("ids", vid, pid)
        elif path:
            target = ("capture", path) if _is_capture_file(path) else ("path", path)
        else:
            raise DeviceURLError(f"{parsed.url!r}: expected hid://VID:PID, hid:///dev/hidrawN, hid:///capture.txt or hid://sim")
        return cls(parsed.url, target=target, clock=clock, **opts)

    @classmethod
    def enumerate(cls) -> list[str]:
        out: list[str] = []
        try:
            hid = load_hidapi()
            entries = hid.enumerate()
        except HidError as exc:
            out.append(f"(hidapi unavailable: {exc})")
            entries = []
        try:
            profiles = load_profiles()
        except HidError:
            profiles = []
        vendors = {p.vendor_id for p in profiles}
        for e in entries:
            vid, pid = int(e.get("vendor_id", 0)), int(e.get("product_id", 0))
            if vid not in vendors and e.get("usage_page") != 0x0D:
                continue
            iface = e.get("interface_number", -1)
            prof = find_profile(vid, pid, interface=iface if iface >= 0 else None, profiles=profiles)
            known = f"profile {prof.id}: {prof.name}" if prof else "no profile: decoded from its descriptor if it describes a pen"
            name = f"{e.get('manufacturer_string') or ''} {e.get('product_string') or ''}".strip() or "HID device"
            out.append(f"hid://{vid:04x}:{pid:04x}?interface={iface}  {name}  [{known}]  path {e.get('path', b'')!r}")
        if entries and not out and sys.platform.startswith("linux") and unreadable_hidraw():
            out.append(f"(some /dev/hidraw* nodes are unreadable: {access_advice()})")
        out.append("hid://sim  a simulated XP-Pen Deco L at the wire (real descriptor); ?descriptor=FILE for another")
        return out

    # -- opening -------------------------------------------------------------------------
    def _hid(self) -> Any:
        return self._backend if self._backend is not None else load_hidapi()

    def _candidates(self, hid: Any, target: tuple) -> list[dict[str, Any]]:
        kind = target[0]
        o = self.options
        if kind == "path":
            p = target[1]
            pb = p.encode() if isinstance(p, str) else p
            listed = [e for e in hid.enumerate() if e.get("path") == pb]
            return listed or [{"path": pb, "vendor_id": 0, "product_id": 0, "interface_number": -1}]
        vid, pid = target[1], target[2]
        cands = [e for e in hid.enumerate(vid, pid) if (e.get("vendor_id"), e.get("product_id")) == (vid, pid)]
        if o["interface"] >= 0:
            cands = [e for e in cands if e.get("interface_number") == o["interface"]]
        if o["serial"]:
            cands = [e for e in cands if (e.get("serial_number") or "") == o["serial"]]
        return cands

    def _open_handle(self, hid: Any, entry: dict[str, Any]) -> Any:
        h = hid.device()
        try:
            h.open_path(entry["path"])
        except (OSError, IOError) as exc:
            raise HidAccessError(
                f"{self.url}: cannot open {entry['path']!r} ({exc}). {access_advice()}"
            ) from None
        return h

    def _vendor_allowed(self, prof: Profile) -> bool:
        mode = self.options["vendor"]
        if mode == "off":
            return False
        return mode == "any" or prof.layout_verified.startswith("real")

    def _pick(self, hid: Any, target: tuple) -> tuple[list[tuple], list[str]]:
        """The interfaces worth opening, best first, and why the others were passed over.

        Each choice is ``(mode, entry, descriptor, layouts, profile, quirk ids)``,
        ``mode`` one of ``"profile"`` (a profile's vendor layout, after its
        init), ``"descriptor"`` (the descriptor's pen, corrected by quirks)
        or ``"uclogic"`` (the UC-Logic handshake decides, at open).  Order:
        profile, descriptor in mm, UC-Logic, descriptor in counts.
        """
        cands = self._candidates(hid, target)
        if not cands:
            vid, pid = target[1], target[2]
            others = [f"{e.get('vendor_id', 0):04x}:{e.get('product_id', 0):04x}" for e in hid.enumerate()]
            hint = f"; HID devices present: {', '.join(sorted(set(others)))}" if others else "; no HID devices are visible"
            if not others and sys.platform.startswith("linux") and unreadable_hidraw():
                hint += f". {access_advice()}"
            raise DeviceNotFoundError(f"{self.url}: no tablet {vid:04x}:{pid:04x} with the requested interface/serial{hint}")
        tried: list[str] = []
        by_profile: list[tuple] = []
        by_mm: list[tuple] = []
        by_uclogic: list[tuple] = []
        by_counts: list[tuple] = []
        for e in cands:
            h = self._open_handle(hid, e)
            try:
                desc = bytes(h.get_report_descriptor())
            except (OSError, IOError, ValueError, AttributeError) as exc:
                h.close()
                raise HidAccessError(
                    f"{self.url}: cannot read the report descriptor ({exc}); hidapi >= 0.14 is needed: pip install -U 'hidapi>=0.14'"
                ) from None
            h.close()
            vid, pid = int(e.get("vendor_id") or 0), int(e.get("product_id") or 0)
            iface = e.get("interface_number", -1)
            strings = {"product": e.get("product_string") or "", "manufacturer": e.get("manufacturer_string") or ""}
            prof = find_profile(vid, pid, interface=iface if iface >= 0 else None, strings=strings) if vid else None
            try:
                layouts, applied = resolve_layouts(parse_descriptor(desc), vid, pid, profile=prof)
            except DescriptorError as exc:
                layouts, applied = [], []
                tried.append(f"interface {iface}: bad descriptor ({exc})")
            qids = [q.id for q in applied]
            if layouts:
                (by_mm if layouts[0].units == "mm" else by_counts).append(("descriptor", e, desc, layouts, prof, qids))
                continue
            if prof is not None and prof.layout_spec is not None:
                if self._vendor_allowed(prof):
                    by_profile.append(("profile", e, desc, [], prof, qids))
                    continue
                tried.append(
                    f"interface {iface}: profile {prof.id} has the {prof.layout_name} vendor layout, but it is only "
                    f"{prof.layout_verified or 'unverified'}; open with ?vendor=any to use it"
                )
                continue
            if vid in UCLOGIC_VENDOR_IDS and self.options["uclogic"] and self.options["vendor"] != "off":
                by_uclogic.append(("uclogic", e, desc, [], prof, qids))
                continue
            tried.append(f"interface {iface}: no pen in its descriptor")
        return by_profile[:1] + by_mm[:1] + by_uclogic[:1] + by_counts[:1], tried

    def _uclogic_handshake(self, h: Any) -> tuple[UCLogicParams | None, list[str]]:
        """Read the UC-Logic parameter strings through an open handle (switches the tablet)."""
        getter = getattr(h, "get_indexed_string", None)
        if getter is None:
            return None, ["this hidapi cannot read USB string descriptors (get_indexed_string)"]
        return read_params(getter)

    def _choose(self, hid: Any, target: tuple) -> tuple[Any, dict[str, Any], bytes, Any, PenLayout, Profile | None, str, list[str]]:
        """Open the best interface and build its decoder: ``(handle, entry, descriptor, decoder, summary, profile, mode, quirk ids)``."""
        choices, tried = self._pick(hid, target)
        for mode, e, desc, layouts, prof, qids in choices:
            if mode == "descriptor":
                dec = PenDecoder(layouts, allow_padding=True)
                return self._open_handle(hid, e), e, desc, dec, dec.primary, prof, mode, qids
            if mode == "profile":
                assert prof is not None
                vdec = prof.vendor_decoder(allow_padding=True)
                if vdec is not None:
                    return self._open_handle(hid, e), e, desc, vdec, vdec.summary(), prof, mode, qids
                plays = prof.pen_layout()
                assert plays is not None
                dec = PenDecoder([plays], allow_padding=True)
                return self._open_handle(hid, e), e, desc, dec, dec.primary, prof, mode, qids
            h = self._open_handle(hid, e)
            params, lines = self._uclogic_handshake(h)
            iface = e.get("interface_number", -1)
            if params is not None and params.protocol == 2 and params.resolution:
                vdec = VendorPenDecoder(
                    UCLogicV2(),
                    VendorScale(params.width_mm, params.height_mm, params.max_x, params.max_y, params.max_pressure),  # type: ignore[arg-type]
                    source="UC-Logic protocol 2",
                    allow_padding=True,
                )
                vdec.size_source = params.source
                self.uclogic = params
                self._uclogic_lines = lines
                return h, e, desc, vdec, vdec.summary(), prof, mode, qids
            if params is not None and params.protocol == 1:
                dec = PenDecoder([v1_pen_layout(params)], allow_padding=True)
                self.uclogic = params
                self._uclogic_lines = lines
                return h, e, desc, dec, dec.primary, prof, mode, qids
            h.close()
            if params is not None:
                lines.append("protocol 2 without a resolution: no millimetres")
            tried.append(f"interface {iface}: UC-Logic handshake found no pen parameters ({'; '.join(lines)})")
        raise DeviceNotFoundError(
            f"{self.url}: found the device but no interface describes a pen and no profile knows it ({'; '.join(tried)}). "
            "Try another interface=N, or record a capture (hid-recorder) and open an issue with it."
        )

    def _open(self) -> DeviceInfo:
        kind = self.target[0]
        o = self.options
        self._stop.clear()
        self._queue.clear()
        self._disconnected = False
        self._source_done = False
        self.events = []
        self.uclogic = None
        self._uclogic_lines: list[str] = []
        self.samples_out = 0
        self._warned = []
        self.notes = []
        self.init_sent = 0
        if kind in ("sim", "capture"):
            dev = self._make_fake()
            self._backend = FakeHidBackend([dev])
            self._fake = dev
            h, entry, desc, decoder, summary, prof, mode, qids = self._choose(self._backend, ("ids", dev.vendor_id, dev.product_id))
        else:
            self._fake = None
            h, entry, desc, decoder, summary, prof, mode, qids = self._choose(self._hid(), self.target)
        self._handle, self._entry, self.descriptor, self.profile = h, entry, desc, prof
        self.decoder = decoder
        self.quirks = qids
        self._mode = mode
        self._vendor_mode = mode == "profile"
        if mode == "profile":
            assert prof is not None
            if not prof.layout_verified.startswith("real"):
                self._note(f"profile {prof.id}: the {prof.layout_name} layout is {prof.layout_verified or 'unverified'}")
        if mode == "uclogic":
            assert self.uclogic is not None
            idx = STRING_V2 if self.uclogic.protocol == 2 else STRING_V1
            self.init_sent += 1
            self.events.append((self.clock.now(), f"init sent: UC-Logic string {idx} read ({'; '.join(self._uclogic_lines)})"))
            log.info("%s: UC-Logic handshake: %s", self.url, "; ".join(self._uclogic_lines))
        self._send_init()
        if o["raw"]:
            try:
                self._raw = open(o["raw"], "w", encoding="utf-8")
            except OSError as exc:
                h.close()
                self._handle = None
                raise CaptureError(f"{self.url}: cannot write the raw capture {o['raw']} ({exc})") from None
            self._raw.write(f"# perftime hid capture of {self.url}\n")
            write_capture(
                self._raw,
                desc,
                [],
                name=str(entry.get("product_string") or ""),
                phys=repr(entry.get("path")),
                vendor_id=int(entry.get("vendor_id") or 0),
                product_id=int(entry.get("product_id") or 0),
                strings=(
                    {STRING_V2 if self.uclogic.protocol == 2 else STRING_V1: self.uclogic.raw} if self.uclogic is not None else None
                ),  # the pen parameters, so the capture decodes in mm later
            )
        self._read_len = summary.report_length + 64
        self._thread = threading.Thread(target=self._run, name=f"hid-reader {self.url}", daemon=True)
        self._thread.start()
        self._pen = summary
        return self._make_info(summary, entry, prof)

    def _make_fake(self) -> FakeHidDevice:
        o = self.options
        if self.target[0] == "capture":
            cap = read_capture(self.target[1])
            t = cap.times - (cap.times[0] if cap.times.shape[0] else 0.0)
            return FakeHidDevice(
                cap.descriptor,
                cap.reports,
                t if o["realtime"] else None,
                vendor_id=cap.vendor_id,
                product_id=cap.product_id,
                product=cap.name or "hid-recorder capture",
                manufacturer="",
                path=str(self.target[1]).encode(),
                loop=o["loop"],
                # the UC-Logic parameters a raw= capture kept: the handshake reads them back on replay
                strings={idx: descriptor_text(raw) for idx, raw in cap.strings.items()} if cap.strings else None,
            )
        kw = dict(realtime=o["realtime"], loop=o["loop"], rate=o["rate"], duration=o["duration"])
        if o["descriptor"]:
            try:
                data = Path(o["descriptor"]).read_bytes()
            except OSError as exc:
                raise DeviceNotFoundError(f"{self.url}: cannot read descriptor {o['descriptor']} ({exc})") from None
            dev, _, _ = simulated_tablet(data, product=f"simulated {Path(o['descriptor']).name}", vendor_id=0x1209, product_id=0x0001, **kw)
            return dev
        dev, _, _ = builtin_tablet(o["tablet"], **kw)
        return dev

    def _note(self, text: str) -> None:
        """Remember a note (events, ``info.extra['notes']``) and log it as a warning."""
        self.notes.append(text)
        self.events.append((self.clock.now(), f"note: {text}"))
        log.warning("%s: %s", self.url, text)

    def _send_init(self) -> None:
        """Send the profile's init report (or read its init string) if a vendor layout decodes this interface.

        Never sent when the interface's own descriptor decodes the pen:
        switching the tablet to its vendor mode would change the report
        format under us.  A refusal is noted (events, log), not raised: some
        tablets are already in native mode.
        """
        prof = self.profile
        if prof is None or not self._vendor_mode:
            return
        if prof.init_report is None and prof.init_string is None:
            return
        what = (
            f"{prof.init_report[0]} report {prof.init_report[1].hex(' ')}" if prof.init_report is not None else f"USB string {prof.init_string}"
        )
        if not self.options["init"]:
            self._note(
                f"init report not sent (init=0): the {what} of profile {prof.id} switches the tablet to the reports the "
                f"{prof.layout_name} layout decodes; without it this interface sends no pen reports"
            )
            return
        h = self._handle
        try:
            if prof.init_report is not None:
                kind, data = prof.init_report
                n = h.send_feature_report(data) if kind == "feature" else h.write(data)
                if isinstance(n, int) and n < 0:
                    raise OSError(f"hidapi returned {n}")
            else:
                getter = getattr(h, "get_indexed_string", None)
                if getter is None:
                    raise OSError("this hidapi cannot read USB string descriptors (get_indexed_string)")
                getter(prof.init_string)
        except (OSError, IOError, ValueError) as exc:
            self._note(
                f"the tablet refused the init {what} ({exc}); it may stay in its compatibility mode and send no pen reports "
                "here. On Linux a kernel driver (hid-uclogic, wacom) may already have switched it: try the interface whose "
                "descriptor describes the pen (interface=N), or init=0"
            )
            return
        self.init_sent += 1
        self.events.append((self.clock.now(), f"init sent: {what}"))
        log.info("%s: sent init %s (profile %s)", self.url, what, prof.id)

    def _make_info(self, lay: PenLayout, entry: dict[str, Any], prof: Profile | None) -> DeviceInfo:
        ranges: dict[str, tuple[float, float]] = {"x": (0.0, float(lay.width)), "y": (0.0, float(lay.height))}
        if lay.pressure is not None:
            ranges["pressure"] = (0.0, 1.0)
        for name in ("tilt_x", "tilt_y"):
            bf = getattr(lay, name)
            if bf is not None:
                a, b = bf.offset + bf.scale * bf.logical_min, bf.offset + bf.scale * bf.logical_max
                ranges[name] = (min(a, b), max(a, b))
        vid, pid = int(entry.get("vendor_id") or 0), int(entry.get("product_id") or 0)
        name = f"{entry.get('manufacturer_string') or ''} {entry.get('product_string') or ''}".strip() or "HID tablet"
        return DeviceInfo(
            scheme="hid",
            name=name,
            url=self.url,
            units=lay.units,
            dims=2,
            ranges=ranges,
            nominal_rate=None,  # tablets report only while the pen is in range: gaps are not losses
            timestamp_resolution=self.clock.resolution,
            timestamp_source="schedule" if self.target[0] == "capture" and not self.options["realtime"] else "host",
            vendor_id=vid or None,
            product_id=pid or None,
            has_pressure=lay.pressure is not None,
            has_tilt=lay.tilt_x is not None,
            extra={
                "layout": lay.source,
                "field_units": lay.field_units(),
                "size_source": lay.size_source,
                "layouts": {
                    str(rid): {"units": l.units, "source": l.source, "size_source": l.size_source, "quirks": list(l.quirks)}
                    for rid, l in getattr(self.decoder, "layouts", {}).items()
                },
                "quirks": list(self.quirks),
                "uclogic": (
                    None
                    if self.uclogic is None
                    else {"protocol": self.uclogic.protocol, "max_x": self.uclogic.max_x, "max_y": self.uclogic.max_y,
                          "max_pressure": self.uclogic.max_pressure, "resolution": self.uclogic.resolution}
                ),
                "profile": prof.id if prof else None,
                "report_id": lay.report_id,
                "report_length": lay.report_length,
                "interface": entry.get("interface_number"),
                "serial": entry.get("serial_number"),
                "descriptor": self.descriptor.hex(),
                "max_pressure_count": lay.max_pressure_count,
                "layout_verified": prof.layout_verified if prof is not None and self._vendor_mode else "descriptor",
                "init": (
                    f"UC-Logic string {STRING_V2 if self.uclogic.protocol == 2 else STRING_V1}"
                    if self.uclogic is not None
                    else None
                    if prof is None or not self._vendor_mode
                    else prof.init_report[0] + " " + prof.init_report[1].hex()
                    if prof.init_report is not None
                    else f"string {prof.init_string}"
                    if prof.init_string is not None
                    else None
                ),
                "notes": list(self.notes),
                "simulated": self.target[0] == "sim",
                "capture": str(self.target[1]) if self.target[0] == "capture" else None,
                "timestamps": "host clock when hidapi's read() returned, on a dedicated thread",
            },
        )

    # -- the read thread ----------------------------------------------------------------
    def _run(self) -> None:
        while not self._stop.is_set():
            h = self._handle
            if h is None:
                if not self._reopen():
                    time.sleep(0.05)
                continue
            try:
                data = h.read(self._read_len, 20)
            except (OSError, IOError, ValueError) as exc:
                self._lost(str(exc))
                continue
            if data:
                t = self.clock.now()
                self._queue.append((t, bytes(data)))
            elif self._fake is not None and self._fake.exhausted:
                self._source_done = True
                self._stop.wait(0.01)

    def _lost(self, why: str) -> None:
        self.events.append((self.clock.now(), f"unplugged: {why}"))
        try:
            self._handle.close()
        except Exception:  # a dead handle may fail to close; it is gone either way
            pass
        self._handle = None
        self._disconnected = True
        if not self.options["reconnect"]:
            self._stop.set()

    def _reopen(self) -> bool:
        hid = self._backend if self._backend is not None else load_hidapi()
        e = self._entry
        try:
            cands = [
                c
                for c in hid.enumerate(int(e.get("vendor_id") or 0), int(e.get("product_id") or 0))
                if c.get("interface_number") == e.get("interface_number")
                and (not e.get("serial_number") or c.get("serial_number") == e.get("serial_number"))
            ] if e.get("vendor_id") else [e]
            for c in cands:
                h = hid.device()
                h.open_path(c["path"])
                self._handle, self._entry = h, c
                self._disconnected = False
                if self._mode == "uclogic":  # the tablet lost its vendor mode with power: read the string again
                    params, lines = self._uclogic_handshake(h)
                    self.events.append((self.clock.now(), f"init sent: UC-Logic handshake again ({'; '.join(lines)})"))
                    if params is not None:
                        self.init_sent += 1
                else:
                    self._send_init()
                self.events.append((self.clock.now(), "replugged"))
                return True
        except (OSError, IOError, ValueError):
            pass
        self._stop.wait(0.2)
        return False

    # -- reading ------------------------------------------------------------------------
    @classmethod
    @contextlib.contextmanager
    def simulated(cls) -> Iterator[str | None]:
        """``hid://sim``: the built-in simulated tablet (a real descriptor, real-format reports)."""
        yield "hid://sim"

    def _capabilities(self, info: DeviceInfo) -> Capabilities:
        """Contact from the pen's tip switch or pressure; tablets report while hovering; barrel buttons if any.

        Every vendor layout (:mod:`capture.hid.vendor`) decodes the barrel buttons from its status byte.
        """
        lay = self._pen
        assert lay is not None  # set by _open before the info exists
        pen_down = lay.tip is not None or lay.pressure is not None
        barrel = lay.barrel is not None or lay.secondary_barrel is not None or isinstance(self.decoder, VendorPenDecoder)
        return Capabilities(contact=pen_down, hover=pen_down, pressure=info.has_pressure, tilt=info.has_tilt, buttons=barrel)

    def _read(self) -> np.ndarray:
        items = []
        q = self._queue
        while q:
            items.append(q.popleft())
        if items:
            self.reports_read += len(items)
            if self._raw is not None:
                for t, data in items:
                    self._raw.write(f"E: {t:.6f} {len(data)} {data.hex(' ')}\n")
            assert self.decoder is not None
            times = np.fromiter((t for t, _ in items), dtype=np.float64, count=len(items))
            batch = self.decoder.decode([d for _, d in items], times, strict=False)
            self.samples_out += batch.shape[0]
            for w in self.decoder.warnings + getattr(self.decoder, "notes", []):
                if w not in self._warned:
                    self._warned.append(w)
                    self.events.append((self.clock.now(), f"note: {w}"))
        else:
            batch = empty_samples(0)
        if not items and self._disconnected and not self.options["reconnect"]:
            raise DeviceDisconnectedError(
                f"{self.url}: the tablet went away ({self.events[-1][1] if self.events else 'read failed'}); "
                "plug it back and open it again, or use reconnect=1"
            )
        if self._source_done and not q:
            self.ended = True
            problem = self.empty_take_problem()
            if problem is not None:
                raise HidError(f"{self.url}: no pen sample: {problem}")
        return batch

    def empty_take_problem(self) -> str | None:
        """Why the take so far has no pen sample although reports came (None if it has samples or no report came).

        The sentence names the report ids seen and the ones the decoder expects.
        """
        if self.decoder is None or self.samples_out:
            return None
        return self.decoder.empty_take_problem()

    def take_report(self) -> dict[str, Any]:
        """Reports read, pen samples, ignored report ids, learned ranges; ``error`` when every report was ignored."""
        if self.decoder is None:
            return {}
        dec = self.decoder
        out: dict[str, Any] = {
            "reports": self.reports_read,
            "pen_samples": self.samples_out,
            "ignored": dec.ignored,
            "rejected": dec.rejected,
        }
        if dec.ignored_ids:
            out["ignored_ids"] = {str(k): v for k, v in sorted(dec.ignored_ids.items())}
        if dec.learned:
            out["learned"] = {f"{rid}:{name}": top for (rid, name), top in dec.learned.items()}
        if dec.warnings:
            out["warnings"] = list(dec.warnings)
        if getattr(dec, "notes", None):
            out["notes"] = list(dec.notes)
        quirks = sorted({q for lay in dec.layouts.values() for q in lay.quirks}) if isinstance(dec, PenDecoder) else []
        if quirks:
            out["quirks"] = quirks
        problem = self.empty_take_problem()
        if problem is not None:
            out["error"] = f"no pen sample: {problem}"
        return out

    def _close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self._handle is not None:
            try:
                self._handle.close()
            except Exception:  # closing a vanished device must not mask the caller's error
                pass
            self._handle = None
        if self._raw is not None:
            self._raw.close()
            self._raw = None

    @property
    def fake(self) -> FakeHidDevice | None:
        """The simulated device behind ``hid://sim`` or a capture replay (None for hardware)."""
        return self._fake


__all__ = ["HidTabletDevice"]
