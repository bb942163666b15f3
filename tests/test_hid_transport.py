"""The ``hid:`` transport, run against fake hidapi devices at the wire."""

from __future__ import annotations

import sys
import time
import types

import numpy as np
import pytest

from capture import open_device
from capture.hid.access import UDEV_RULE, load_hidapi
from capture.hid.device import HidTabletDevice
from capture.errors import CaptureError, DeviceDisconnectedError, DeviceNotFoundError, DeviceURLError
from capture.hid.errors import HidAccessError
from capture.hid.pen import PenDecoder, strokes
from capture.hid.recording import read_capture
from capture.hid.sim import FakeHidBackend, FakeHidDevice, builtin_tablet, simulated_tablet
from capture.registry import scheme_class
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE
from test_hid_helpers import CAPTURES, descriptor_files, rel
from _devices import read_until

PENPARTNER = CAPTURES / "wacom-penpartner.hidrecord.txt"


def _drain(dev, timeout: float = 5.0) -> np.ndarray:
    parts = []
    t0 = time.monotonic()
    while not dev.ended and time.monotonic() - t0 < timeout:
        b = dev.read()
        if b.shape[0]:
            parts.append(b)
        else:
            time.sleep(0.002)
    return np.concatenate(parts) if parts else np.empty(0)


_take = read_until


def test_scheme_is_registered() -> None:
    assert scheme_class("hid") is HidTabletDevice


def test_sim_url_streams_in_real_time() -> None:
    dev = open_device("hid://sim?duration=0.5&rate=200")
    try:
        info = dev.info
        assert info.scheme == "hid" and info.units == "mm" and info.has_pressure and info.has_tilt
        assert info.ranges["x"] == (0.0, 254.0) and info.extra["simulated"]
        s = _drain(dev)
    finally:
        dev.close()
    assert s.shape[0] == 100
    assert np.all(np.diff(s["t"]) >= 0)
    rate = 1.0 / np.median(np.diff(s["t"]))
    assert 150 < rate < 260  # host stamps at read, on the read thread
    assert ((s["flags"] & FLAG_CONTACT) != 0).any() and ((s["flags"] & FLAG_IN_RANGE) == 0).any()


def test_capture_replay_matches_offline_decoding() -> None:
    dev = open_device(f"hid://{PENPARTNER}?realtime=0")
    try:
        s = _drain(dev)
        assert dev.info.extra["profile"] == "wacom-056a-0061"
        assert dev.info.vendor_id == 0x056A and dev.info.units == "mm"
    finally:
        dev.close()
    cap = read_capture(PENPARTNER)
    assert s.shape[0] == 757
    from capture.hid.profiles import find_profile

    ref = PenDecoder([find_profile(0x56A, 0x61).pen_layout()]).decode(cap.reports, cap.times)
    for k in ("x", "y", "pressure", "flags", "buttons"):
        assert np.array_equal(s[k], ref[k], equal_nan=True), k


def _tablet(**kw) -> tuple[FakeHidDevice, FakeHidBackend]:
    dev, _, _ = builtin_tablet(realtime=True, rate=200, duration=kw.pop("duration", 1.0), **kw)
    return dev, FakeHidBackend([dev])


def test_open_by_ids_and_serial_through_a_backend() -> None:
    fake, backend = _tablet()
    dev = HidTabletDevice("hid://28bd:0935", target=("ids", 0x28BD, 0x0935), backend=backend, serial="SIM0001").open()
    try:
        assert dev.info.name.endswith("XP-Pen Deco L (simulated)")
        assert dev.info.extra["serial"] == "SIM0001"
    finally:
        dev.close()
    with pytest.raises(DeviceNotFoundError, match="no tablet 28bd:0935"):
        HidTabletDevice("hid://28bd:0935", target=("ids", 0x28BD, 0x0935), backend=backend, serial="other").open()
    with pytest.raises(DeviceNotFoundError, match="28bd:0935"):
        HidTabletDevice("hid://056a:0001", target=("ids", 0x056A, 0x0001), backend=backend).open()


def test_unplug_and_replug_recovers() -> None:
    fake, backend = _tablet(duration=1.5)
    dev = HidTabletDevice("hid://28bd:0935", target=("ids", 0x28BD, 0x0935), backend=backend).open()
    try:
        time.sleep(0.25)
        before = dev.read().shape[0]
        fake.unplug()
        time.sleep(0.15)
        dev.read()
        assert any(e.startswith("unplugged") for _, e in dev.events)
        fake.replug()
        time.sleep(0.5)
        after = dev.read().shape[0]
        assert any(e == "replugged" for _, e in dev.events)
    finally:
        dev.close()
    assert before > 10 and after > 10


def test_unplug_without_reconnect_raises() -> None:
    fake, backend = _tablet()
    dev = HidTabletDevice("hid://28bd:0935", target=("ids", 0x28BD, 0x0935), backend=backend, reconnect=False).open()
    try:
        time.sleep(0.1)
        fake.unplug()
        time.sleep(0.1)
        assert dev.read().shape[0] > 5  # what arrived before the unplug is still handed out
        with pytest.raises(DeviceDisconnectedError, match="went away"):
            for _ in range(50):
                dev.read()
                time.sleep(0.01)
    finally:
        dev.close()


def test_init_report_is_sent_for_a_vendor_layout_profile(monkeypatch) -> None:
    import dataclasses

    from capture.hid import profiles

    cap = read_capture(PENPARTNER)
    pp = profiles.find_profile(0x56A, 0x61)
    with_init = dataclasses.replace(pp, init_report=("feature", b"\x02\x02"))
    monkeypatch.setattr("capture.hid.device.find_profile", lambda *a, **k: with_init)
    fake = FakeHidDevice(cap.descriptor, cap.reports[:50], None, vendor_id=0x56A, product_id=0x61)
    dev = HidTabletDevice("hid://056a:0061", target=("ids", 0x56A, 0x61), backend=FakeHidBackend([fake])).open()
    try:
        assert dev.info.extra["profile"] == "wacom-056a-0061"
        s = _take(dev, sum(r[0] == 2 for r in cap.reports[:50]))
    finally:
        dev.close()
    assert fake.feature_reports == [b"\x02\x02"]
    assert s.shape[0] == sum(r[0] == 2 for r in cap.reports[:50])


def test_init_report_not_sent_when_the_descriptor_decodes_the_pen() -> None:
    from capture.hid.profiles import load_profiles

    prof = next(p for p in load_profiles() if p.init_report and p.layout_name == "descriptor")
    pen = next(
        p for p in descriptor_files() if p.name.startswith(f"0003_{prof.vendor_id:04X}_{prof.product_id:04X}") and simulated_ok(p)
    )
    fake, _, _ = simulated_tablet(pen.read_bytes(), vendor_id=prof.vendor_id, product_id=prof.product_id, duration=0.2)
    dev = HidTabletDevice("hid://x", target=("ids", prof.vendor_id, prof.product_id), backend=FakeHidBackend([fake])).open()
    dev.close()
    assert dev.info.extra["profile"] == prof.id
    assert fake.feature_reports == [] and fake.output_reports == []


def simulated_ok(path) -> bool:
    try:
        simulated_tablet(path.read_bytes(), duration=0.05)
        return True
    except CaptureError:
        return False


def test_raw_capture_is_written_and_decodes_again(tmp_path) -> None:
    out = tmp_path / "take.txt"
    dev = open_device(f"hid://sim?duration=0.3&realtime=0&raw={out}")
    try:
        s = _drain(dev)
    finally:
        dev.close()
    cap = read_capture(out)
    assert len(cap.reports) == s.shape[0] == 60 and cap.bad_lines == 0
    assert (cap.vendor_id, cap.product_id) == (0x28BD, 0x0935)
    again = open_device(f"hid://{out}?realtime=0")
    try:
        s2 = _drain(again)
    finally:
        again.close()
    assert np.array_equal(s2["x"], s["x"], equal_nan=True)
    assert np.allclose(cap.times, s["t"], atol=2e-6)


def test_sim_from_a_descriptor_file() -> None:
    path = next(p for p in descriptor_files() if "Intuos Pro S (3rd-gen)" in rel(p))
    dev = open_device(f"hid://sim?descriptor={path}&realtime=0&duration=0.5")
    try:
        s = _drain(dev)
        assert dev.info.has_tilt
    finally:
        dev.close()
    assert len(strokes(s)) == 2


@pytest.mark.parametrize(
    "url, words",
    [
        ("hid://zz:01", "VID:PID in hex"),
        ("hid://056a", "VID:PID"),
        ("hid://056a:0374/extra", "takes no path"),
        ("hid://sim/extra", "takes no path"),
        ("hid://sim?bogus=1", "unknown option"),
        ("hid:", "expected hid://VID:PID"),
    ],
)
def test_bad_urls(url: str, words: str) -> None:
    with pytest.raises(DeviceURLError, match=words):
        open_device(url)


def test_open_failure_shows_the_udev_rule(monkeypatch) -> None:
    fake, backend = _tablet()

    def refuse(path):
        raise OSError("open failed")

    handle = backend.device()
    monkeypatch.setattr(backend, "device", lambda: handle)
    monkeypatch.setattr(handle, "open_path", refuse)
    monkeypatch.setattr(sys, "platform", "linux")
    with pytest.raises(HidAccessError) as ei:
        HidTabletDevice("hid://28bd:0935", target=("ids", 0x28BD, 0x0935), backend=backend).open()
    msg = str(ei.value)
    assert "udev" in msg and 'KERNEL=="hidraw*"' in msg and "uaccess" in msg
    assert "KERNEL" in UDEV_RULE


def test_wrong_hid_package_is_named(monkeypatch) -> None:
    impostor = types.ModuleType("hid")
    impostor.Device = object  # the PyPI 'hid' package has Device, not device
    impostor.enumerate = lambda *a: []
    impostor.__file__ = "/site-packages/hid/__init__.py"
    monkeypatch.setitem(sys.modules, "hid", impostor)
    with pytest.raises(HidAccessError, match="pip uninstall hid"):
        load_hidapi()
    found = HidTabletDevice.enumerate()
    assert any("pip uninstall hid" in line for line in found)
    with pytest.raises(HidAccessError):
        open_device("hid://056a:0374")


def test_real_hidapi_is_the_right_package() -> None:
    hid = load_hidapi()
    assert hasattr(hid, "device")


def test_enumerate_lists_sim_and_does_not_fail() -> None:
    found = HidTabletDevice.enumerate()
    assert any(line.startswith("hid://sim") for line in found)


def test_enumerate_describes_known_tablets(monkeypatch) -> None:
    fake, backend = _tablet()
    fake.vendor_id, fake.product_id = 0x056A, 0x0061
    monkeypatch.setattr("capture.hid.device.load_hidapi", lambda: backend)
    found = HidTabletDevice.enumerate()
    assert any(line.startswith("hid://056a:0061") and "wacom-056a-0061" in line for line in found)


@pytest.mark.hardware
def test_a_real_tablet_streams() -> None:
    urls = [u.split()[0] for u in HidTabletDevice.enumerate() if u.startswith("hid://") and not u.startswith("hid://sim")]
    assert urls, "no tablet attached"
    dev = open_device(urls[0])
    try:
        time.sleep(2.0)
        dev.read()
    finally:
        dev.close()


def test_hidraw_path_url() -> None:
    fake, backend = _tablet(duration=0.3)
    fake.path = b"/dev/hidraw7"
    from capture.device import split_url

    dev = HidTabletDevice.from_url(split_url("hid:///dev/hidraw7"))
    assert dev.target == ("path", "/dev/hidraw7")
    dev._backend = backend
    dev.open()
    try:
        s = _take(dev, 60)
        assert dev.info.vendor_id == 0x28BD  # identity looked up from the enumeration
    finally:
        dev.close()
    assert s.shape[0] == 60


def test_decode_capture_offline() -> None:
    from capture.hid.recording import decode_capture

    s, about = decode_capture(PENPARTNER)
    assert s.shape[0] == 757 and about["profile"] == "wacom-056a-0061" and about["ignored"] == 117
    assert s["t"][0] >= 0 and about["units"] == "mm"


def test_perftime_devices_lists_hid(capsys) -> None:
    from perftime.cli_capture import cmd_devices

    assert cmd_devices(types.SimpleNamespace()) == 0
    out = capsys.readouterr().out
    assert "hid:  pen tablets through hidapi" in out and "hid://sim" in out


def test_unwritable_raw_file_is_reported_and_releases_the_tablet(tmp_path) -> None:
    fake, backend = _tablet()
    bad = tmp_path / "no" / "such" / "dir" / "take.txt"
    with pytest.raises(CaptureError, match="cannot write the raw capture"):
        HidTabletDevice("hid://28bd:0935", target=("ids", 0x28BD, 0x0935), backend=backend, raw=str(bad)).open()
    assert not fake.is_open
