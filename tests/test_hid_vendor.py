"""Vendor-mode pen reports: real bytes decode as their sources say; init reports at the wire."""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from capture.hid.device import HidTabletDevice
from capture.errors import DeviceNotFoundError
from capture.hid.errors import ReportError
from capture.hid.profiles import find_profile, load_profiles, validate_profiles, PROFILES_PATH
from capture.hid.sim import FakeHidBackend, demo_trajectory, simulated_vendor_tablet
from capture.hid.vendor import VENDOR_LAYOUTS, UCLogicV2, VendorPenDecoder, VendorScale, XPPenV1
from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE
from test_hid_helpers import DESCRIPTORS, FIXTURES
from _devices import read_until

VENDOR = FIXTURES / "vendor"
HUION_FILES = sorted(VENDOR.glob("huion-*.txt"))
XPPEN_FILE = VENDOR / "xppen-artist16-gen2-hover.txt"


def _lines(path: Path) -> list[tuple[bytes, str]]:
    out = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        hexpart, said = line.split("|", 1)
        out.append((bytes.fromhex(hexpart), said.strip()))
    return out


def _descriptor(name: str) -> bytes:
    return next(DESCRIPTORS.rglob(name)).read_bytes()


# -- real bytes ---------------------------------------------------------------------------
def test_fixtures_are_there() -> None:
    assert len(HUION_FILES) == 3 and XPPEN_FILE.exists()
    assert sum(len(_lines(p)) for p in HUION_FILES) == 47
    assert len(_lines(XPPEN_FILE)) == 8


@pytest.mark.parametrize("path", HUION_FILES, ids=lambda p: p.stem)
def test_huion_v2_real_reports_decode_as_the_source_says(path: Path) -> None:
    lay = VENDOR_LAYOUTS["uclogic-v2"]
    for report, said in _lines(path):
        want = {k: int(v) for k, v in re.findall(r"(X|Y|PRES|TILT_X|TILT_Y):(-?\d+)", said)}
        c = lay.counts(np.frombuffer(report, dtype=np.uint8).reshape(1, -1))
        got = {"X": c["x"][0], "Y": c["y"][0], "PRES": c["pressure"][0], "TILT_X": c["tilt_x"][0], "TILT_Y": c["tilt_y"][0]}
        assert got == want, (path.name, report.hex(" "))
        assert c["pen"][0] and c["in_range"][0]
        assert c["tip"][0] == (report[1] & 1 == 1) and c["tip"][0]  # every quoted report touches (pressure > 0)


#: each fixture's tablet: its OpenTabletDriver configuration (tests/fixtures/tablets/otd-configurations/Huion/)
HUION_OTD = {
    "huion-hs611-uclogic-v2": "HS611.json",
    "huion-hs64-uclogic-v2": "HS64.json",
    "huion-kamvas-pro12-uclogic-v2": "Kamvas Pro 12.json",
}


@pytest.mark.parametrize("path", HUION_FILES, ids=lambda p: p.stem)
def test_huion_v2_real_reports_give_mm_pressure_and_contact(path: Path) -> None:
    import json

    from test_hid_helpers import OTD

    spec = json.loads((OTD / "Huion" / HUION_OTD[path.stem]).read_text())["Specifications"]
    dig, pmax = spec["Digitizer"], spec["Pen"]["MaxPressure"]
    dec = VendorPenDecoder("uclogic-v2", VendorScale(dig["Width"], dig["Height"], dig["MaxX"], dig["MaxY"], pmax))
    lines = _lines(path)
    reps = [r for r, _ in lines]
    s = dec.decode(reps, np.arange(len(reps), dtype=float) * 0.005)
    assert s.shape[0] == len(reps)
    for k, (_, said) in enumerate(lines):
        want = {a: int(b) for a, b in re.findall(r"\b(X|Y|PRES):(\d+)", said)}
        assert s["x"][k] == pytest.approx(want["X"] * dig["Width"] / dig["MaxX"])
        assert s["y"][k] == pytest.approx(want["Y"] * dig["Height"] / dig["MaxY"])
        assert s["pressure"][k] == pytest.approx(want["PRES"] / pmax)
    assert np.all(s["flags"] & FLAG_CONTACT) and np.all(s["flags"] & FLAG_IN_RANGE)
    assert np.all((s["x"] >= 0) & (s["x"] <= dig["Width"])) and np.all((s["y"] >= 0) & (s["y"] <= dig["Height"]))
    assert list(s["buttons"] & 4) == [4 if r[1] & 4 else 0 for r in reps]  # 0x85 in the GT-116 bytes: bit 2


def test_the_huion_profile_decodes_with_its_own_figures() -> None:
    prof = find_profile(0x256C, 0x0066)
    assert prof is not None and prof.layout_name == "uclogic-v2" and prof.init_string == 200
    dec = prof.vendor_decoder()
    s = dec.decode([r for r, _ in _lines(VENDOR / "huion-hs611-uclogic-v2.txt")])
    assert s["x"][0] == pytest.approx(29098 * prof.figures["width_mm"] / prof.figures["max_x"])


def test_xppen_real_hover_reports_decode_as_otd_says() -> None:
    scale = VendorScale(344.68, 215.42, 68920, 43078, 8191)
    dec = VendorPenDecoder("xppen-v1", scale)
    for report, said in _lines(XPPEN_FILE):
        s = dec.decode_report(report)
        assert s.shape == (1,)
        if "out of Range" in said:
            assert s["flags"][0] == 0 and np.isnan(s["x"][0])
            continue
        x, y = (int(v) for v in re.search(r"Position:\[(\d+),(\d+)\]", said).groups())
        tx, ty = (int(v) for v in re.search(r"Tilt:\[(-?\d+),(-?\d+)\]", said).groups())
        eraser = "Eraser:True" in said
        assert s["x"][0] == pytest.approx(x * 344.68 / 68920) and s["y"][0] == pytest.approx(y * 215.42 / 43078)
        assert (s["tilt_x"][0], s["tilt_y"][0]) == (tx, ty)
        assert bool(s["flags"][0] & FLAG_ERASER) == eraser and s["flags"][0] & FLAG_IN_RANGE
        assert s["pressure"][0] == 0.0 and not s["flags"][0] & FLAG_CONTACT  # hovering


def test_pad_reports_are_not_pen_samples() -> None:
    dec = VendorPenDecoder("uclogic-v2", VendorScale(100, 60, 20000, 12000, 8191))
    pad = bytes.fromhex("08 e0 01 01 01 00 00 00 00 00 00 00")  # real Huion pad-button report (DIGImend issue #77)
    s = dec.decode([pad, bytes(5), b"\x08" + bytes(11)])
    assert s.shape[0] == 0 and dec.ignored == 3
    with pytest.raises(ReportError, match="expected 12"):
        dec.decode([b"\x08\x80\x00"])
    with pytest.raises(ReportError, match="report id 2"):
        dec.decode_report(b"\x02" + bytes(11))


@pytest.mark.parametrize("layout", [UCLogicV2(), XPPenV1()], ids=lambda l: l.name)
def test_encode_inverts_counts(layout) -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        v = dict(
            x=int(rng.integers(0, 60000)),
            y=int(rng.integers(0, 40000)),
            pressure=int(rng.integers(0, 8192)),
            tilt_x=int(rng.integers(-60, 61)),
            tilt_y=int(rng.integers(-60, 61)),
            tip=bool(rng.integers(2)),
            barrel=bool(rng.integers(2)),
        )
        c = layout.counts(np.frombuffer(layout.encode(**v), dtype=np.uint8).reshape(1, -1))
        assert c["pen"][0] and c["in_range"][0]
        for k in ("x", "y", "pressure", "tilt_x", "tilt_y", "barrel"):
            assert c[k][0] == v[k], k
        assert c["tip"][0] == (v["tip"] or (layout.name == "xppen-v1" and v["pressure"] > 0))


# -- profiles --------------------------------------------------------------------------------
def test_vendor_layouts_in_profiles_are_known_and_say_what_is_verified() -> None:
    import json

    doc = json.loads(PROFILES_PATH.read_text())
    dec_layouts = {k: v for k, v in doc["layouts"].items() if "decoder" in v}
    assert set(dec_layouts) == set(VENDOR_LAYOUTS)
    assert dec_layouts["uclogic-v2"]["verified"].startswith("real bytes")
    assert dec_layouts["xppen-v1"]["verified"].startswith("partial")
    users = [p for p in load_profiles() if p.layout_name in VENDOR_LAYOUTS]
    assert {p.layout_name for p in users} == set(VENDOR_LAYOUTS)
    for p in users:
        assert p.init_report is not None or p.init_string is not None, p.id
        assert p.vendor_decoder() is not None
    bad = json.loads(PROFILES_PATH.read_text())
    bad["layouts"]["uclogic-v2"]["decoder"] = "nope"
    bad["layouts"]["xppen-v1"]["report_length"] = 10
    text = "\n".join(validate_profiles(bad))
    assert "'nope' is not one of" in text and "report_id/report_length" in text


# -- the transport, at the wire ------------------------------------------------------------
_take = read_until


def _xppen(**kw):
    prof = find_profile(0x28BD, 0x0928)
    assert prof is not None and prof.layout_name == "xppen-v1" and prof.init_report == ("output", bytes.fromhex("02b004"))
    traj = demo_trajectory(prof.figures["width_mm"], prof.figures["height_mm"], rate=200, duration=1.0)
    fake, sent = simulated_vendor_tablet(prof, _descriptor("0003_28BD_0928.0009.hid.bin"), traj, realtime=False, **kw)
    return prof, fake, sent


def _open(prof, fake, **opts) -> HidTabletDevice:
    return HidTabletDevice(
        f"hid://{prof.vendor_id:04x}:{prof.product_id:04x}", target=("ids", prof.vendor_id, prof.product_id), backend=FakeHidBackend([fake]), **opts
    ).open()


def _check_roundtrip(prof, s: np.ndarray, sent) -> None:
    fig = prof.figures
    assert s.shape[0] == len(sent)
    inr = sent.in_range
    assert np.array_equal((s["flags"] & FLAG_IN_RANGE) != 0, inr)
    assert np.all(np.abs(s["x"][inr] - sent.x[inr]) <= fig["width_mm"] / fig["max_x"])
    assert np.all(np.abs(s["y"][inr] - sent.y[inr]) <= fig["height_mm"] / fig["max_y"])
    touch = sent.contact & inr
    assert np.array_equal((s["flags"] & FLAG_CONTACT) != 0, touch)
    assert np.all(np.abs(s["pressure"][touch] - sent.pressure[touch]) <= 1.0 / fig["max_pressure"])
    assert np.all(np.abs(s["tilt_x"][inr] - sent.tilt_x[inr]) <= 1.0)


def test_xppen_vendor_tablet_needs_vendor_any_because_it_is_partly_verified() -> None:
    prof, fake, _ = _xppen()
    with pytest.raises(DeviceNotFoundError, match="vendor=any"):
        _open(prof, fake)
    assert fake.output_reports == []


def test_xppen_init_report_sent_once_and_trajectory_round_trips() -> None:
    prof, fake, sent = _xppen()
    dev = _open(prof, fake, vendor="any")
    try:
        s = _take(dev, len(sent))
        info = dev.info
    finally:
        dev.close()
    assert fake.output_reports == [bytes.fromhex("02b004")] and fake.feature_reports == [] and dev.init_sent == 1
    assert any(e == "init sent: output report 02 b0 04" for _, e in dev.events)
    assert info.extra["init"] == "output 02b004" and info.extra["layout_verified"].startswith("partial")
    assert any("partial" in n for n in info.extra["notes"]) and info.units == "mm" and info.has_pressure
    _check_roundtrip(prof, s, sent)


def test_huion_init_string_read_once_and_trajectory_round_trips() -> None:
    prof = find_profile(0x256C, 0x0066)
    traj = demo_trajectory(prof.figures["width_mm"], prof.figures["height_mm"], rate=200, duration=1.0)
    fake, sent = simulated_vendor_tablet(prof, _descriptor("0003_256C_0066.0016.hid.bin"), traj, realtime=False)
    assert not sent.in_range.all() or len(sent) < len(traj)  # no in-range bit: nothing is sent while the pen is away
    dev = _open(prof, fake)  # verified layout: used by default
    try:
        s = _take(dev, len(sent))
    finally:
        dev.close()
    assert fake.strings_read == [200] and fake.output_reports == [] and fake.feature_reports == []
    assert dev.info.extra["notes"] == [] and dev.info.extra["layout_verified"].startswith("real bytes")
    _check_roundtrip(prof, s, sent)


def test_without_the_init_report_no_pen_samples_and_a_note() -> None:
    prof, fake, _ = _xppen()
    dev = _open(prof, fake, vendor="any", init=False)
    try:
        time.sleep(0.3)
        s = dev.read()
        notes = dev.info.extra["notes"]
    finally:
        dev.close()
    assert s.shape[0] == 0 and fake.output_reports == [] and dev.init_sent == 0
    assert any("init report not sent (init=0)" in n and "no pen reports" in n for n in notes)


def test_mouse_mode_reports_before_init_are_not_pen_samples() -> None:
    prof, fake, _ = _xppen(mouse_reports=[bytes.fromhex("09 01 00 40 00 40 00 00")])
    dev = _open(prof, fake, vendor="any", init=False)
    try:
        time.sleep(0.2)
        s = dev.read()
    finally:
        dev.close()
    assert s.shape[0] == 0 and dev.decoder.ignored > 0


def test_refused_init_report_is_a_clear_note_not_a_crash() -> None:
    prof, fake, _ = _xppen()

    def refuse(data):
        raise OSError("Broken pipe")

    fake.write = refuse
    dev = _open(prof, fake, vendor="any")
    try:
        notes = dev.info.extra["notes"]
    finally:
        dev.close()
    assert dev.init_sent == 0
    assert any("refused the init output report 02 b0 04 (Broken pipe)" in n for n in notes)


def test_init_report_resent_after_unplug_and_replug() -> None:
    prof, fake, sent = _xppen(loop=True)
    dev = _open(prof, fake, vendor="any")
    try:
        assert _take(dev, 50).shape[0] >= 50
        fake.unplug()
        t0 = time.monotonic()
        while not any(e.startswith("unplugged") for _, e in dev.events) and time.monotonic() - t0 < 3:
            time.sleep(0.01)
        assert not fake.native  # power lost: back in mouse mode
        fake.replug()
        while not any(e == "replugged" for _, e in dev.events) and time.monotonic() - t0 < 5:
            time.sleep(0.01)
        dev.read()
        after = _take(dev, 50)
    finally:
        dev.close()
    assert any(e == "replugged" for _, e in dev.events)
    assert fake.output_reports == [bytes.fromhex("02b004")] * 2 and dev.init_sent == 2
    assert after.shape[0] >= 50 and fake.native


def test_descriptor_pen_interface_never_gets_an_init_report() -> None:
    # a Huion 256c:0066 interface whose descriptor describes the pen (HID compatibility report) is read as
    # described, without switching the tablet (which would change the report format under us)
    from capture.hid.sim import simulated_tablet

    prof = find_profile(0x256C, 0x0066)
    fake, _, _ = simulated_tablet(_descriptor("0003_256C_0066.0017.hid.bin"), vendor_id=0x256C, product_id=0x0066, duration=0.2)
    dev = _open(prof, fake)
    dev.close()
    assert fake.strings_read == [] and dev.init_sent == 0 and dev.info.extra["layout_verified"] == "descriptor"


# -- fuzzing --------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(sorted(VENDOR_LAYOUTS)),
    reports=st.lists(st.binary(min_size=0, max_size=20), max_size=12),
    strict=st.booleans(),
)
def test_fuzz_vendor_decoders_raise_only_their_own_errors(name: str, reports: list[bytes], strict: bool) -> None:
    dec = VendorPenDecoder(name, VendorScale(200.0, 120.0, 40000, 24000, 8191), allow_padding=True)
    lay = VENDOR_LAYOUTS[name]
    reports = [r if k % 2 else bytes([lay.report_id]) + r for k, r in enumerate(reports)]
    try:
        s = dec.decode(reports, strict=strict)
    except ReportError:
        return
    assert s.shape[0] <= len(reports)
    ok = np.isfinite(s["pressure"])
    assert np.all((s["pressure"][ok] >= 0) & (s["pressure"][ok] <= 1))


@settings(max_examples=100, deadline=None)
@given(data=st.binary(min_size=0, max_size=64), rows=st.integers(0, 4))
def test_fuzz_decode_array_shapes(data: bytes, rows: int) -> None:
    dec = VendorPenDecoder("uclogic-v2", VendorScale(200.0, 120.0, 40000, 24000, 8191))
    arr = np.frombuffer(data[: rows * (len(data) // rows if rows else 0)], dtype=np.uint8)
    arr = arr.reshape(rows, -1) if rows and arr.size else arr.reshape(1, -1) if arr.size else arr
    try:
        dec.decode_array(arr)
    except ReportError:
        pass
