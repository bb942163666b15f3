"""The UC-Logic / Huion protocol: parameter strings in their published byte formats, the handshake at the wire."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from capture.hid.device import HidTabletDevice
from capture.errors import DeviceNotFoundError
from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import ReportError
from capture.hid.layout import layouts_from_descriptor
from capture.hid.sim import FakeHidBackend, simulated_uclogic_tablet
from capture.hid.uclogic import (
    descriptor_text,
    encode_params,
    parse_params_v1,
    parse_params_v2,
    read_params,
    string_descriptor_bytes,
    v1_pen_layout,
)
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE
from test_hid_helpers import DESCRIPTORS
from _devices import read_until

BOUNDED = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)

# String descriptors as the DIGImend database's probe.txt files record them (github.com/DIGImend/tablets
# @ 358a148): the published byte formats, quoted as facts.
H640P_200 = bytes.fromhex("13 03 00 7d 00 20 4e 00 ff 1f d8 13 03 06 00 00 04 00 40")  # Huion_H640P, string 0xC8
NEW1060PLUS_200 = bytes.fromhex("12 03 70 c6 00 06 7c 00 ff 1f d8 13 03 0c 10 00 01 00")  # Huion_New_1060_Plus, 0xC8
H58L_100 = bytes.fromhex("12 03 00 7d 20 4e 03 00 ff 07 a0 0f 08 00 00 00 00 00")  # Huion_H58L, string 0x64
G430_100 = bytes.fromhex("0c 03 98 b2 1a 72 03 00 ff 07 d8 13")  # XP-Pen_G430, string 0x64
G430_200 = bytes.fromhex("1c 03 56 00 32 00 2e 00 30 00 20 00 32 00 30 00 31 00 37 00 30 00 34 00 32 00 33 00")  # "V2.0 20170423"
DECO01V2_100 = bytes.fromhex("0c 03 38 63 03 3e 08 00 ff 1f ec 09")  # XP-Pen_Deco_01_v2_revb, string 0x64


def _desc(name: str) -> bytes:
    return next(DESCRIPTORS.rglob(name)).read_bytes()


# -- the parameter strings ------------------------------------------------------------------
@pytest.mark.parametrize(
    "raw,parse,want,mm",
    [
        (H640P_200, parse_params_v2, (32000, 20000, 8191, 5080), (160.0, 100.0)),
        (NEW1060PLUS_200, parse_params_v2, (50800, 31750, 8191, 5080), (254.0, 158.75)),
        (H58L_100, parse_params_v1, (32000, 20000, 2047, 4000), (203.2, 127.0)),
        (DECO01V2_100, parse_params_v1, (25400, 15875, 8191, 2540), (254.0, 158.75)),
    ],
    ids=["huion-h640p-v2", "huion-new1060plus-v2", "huion-h58l-v1", "xppen-deco01v2-v1"],
)
def test_published_parameter_strings_parse(raw: bytes, parse, want: tuple, mm: tuple) -> None:
    p = parse(raw)
    assert (p.max_x, p.max_y, p.max_pressure, p.resolution) == want
    assert (p.width_mm, p.height_mm) == pytest.approx(mm)
    # the same through hidapi's text form (an odd last byte is lost, as hidapi loses it)
    q = parse(string_descriptor_bytes(descriptor_text(raw)))
    assert (q.protocol, q.max_x, q.max_y, q.max_pressure, q.resolution) == (p.protocol, *want)


def test_a_text_string_200_is_not_protocol_2() -> None:
    assert descriptor_text(G430_200) == "V2.0 20170423"
    with pytest.raises(ReportError, match="plain text"):
        parse_params_v2(G430_200)
    p = parse_params_v1(G430_100)  # what the driver reads next
    assert (p.max_x, p.max_y, p.max_pressure, p.resolution) == (45720, 29210, 2047, 5080)


@pytest.mark.parametrize("bad,parse", [(b"\x04\x03\x00\x7d", parse_params_v1), (H640P_200[:12], parse_params_v2),
                                       (bytes([12, 1]) + G430_100[2:], parse_params_v1), (encode_params(1, 0, 10, 10, 10), parse_params_v1)])
def test_bad_parameter_strings_raise_report_errors(bad: bytes, parse) -> None:
    with pytest.raises(ReportError):
        parse(bad)


def test_encode_params_gives_the_published_formats() -> None:
    assert encode_params(2, 32000, 20000, 8191, 5080)[1:12] == H640P_200[1:12]  # the H640P sends one more trailing byte
    assert encode_params(1, 45720, 29210, 2047, 5080) == G430_100


def test_read_params_falls_back_from_200_to_100() -> None:
    answers = {200: descriptor_text(G430_200), 100: descriptor_text(G430_100)}
    asked: list[int] = []

    def get(i: int) -> str:
        asked.append(i)
        if i not in answers:
            raise OSError("not found")
        return answers[i]

    p, lines = read_params(get)
    assert p is not None and p.protocol == 1 and asked == [200, 100] and "plain text" in lines[0]
    del answers[200]
    asked.clear()
    p, lines = read_params(get)
    assert p is not None and p.protocol == 1 and "refused" in lines[0]
    answers.clear()
    p, lines = read_params(get)
    assert p is None and len(lines) == 2


def test_v1_layout_reads_the_published_report() -> None:
    lay = v1_pen_layout(parse_params_v1(H58L_100))
    rows = np.array([list(bytes.fromhex("07 81 4a 44 c0 25 b9 03")), list(bytes.fromhex("07 c0 71 43 06 26 00 00"))], dtype=np.uint8)
    assert lay.in_range.truth(rows).tolist() == [True, False]
    assert lay.x.counts(rows)[0] == 0x444A and lay.pressure.counts(rows)[0] == 0x03B9 and lay.tip.truth(rows)[0]


# -- the handshake at the wire ------------------------------------------------------------------
def _open(dev, **opts) -> HidTabletDevice:
    d = HidTabletDevice("hid://uclogic-test", target=("ids", dev.vendor_id, dev.product_id), backend=FakeHidBackend([dev]), **opts)
    d.open()
    return d


def _round_trip(d: HidTabletDevice, sent, mm_per_count_x: float, mm_per_count_y: float) -> None:
    try:
        s = read_until(d, len(sent))
    finally:
        d.close()
    inr = sent.in_range
    assert s.shape == (len(sent),)
    assert np.array_equal((s["flags"] & FLAG_IN_RANGE) != 0, inr)
    assert np.max(np.abs(s["x"][inr] - sent.x[inr])) <= mm_per_count_x + 1e-9
    assert np.max(np.abs(s["y"][inr] - sent.y[inr])) <= mm_per_count_y + 1e-9
    assert np.array_equal((s["flags"] & FLAG_CONTACT) != 0, sent.contact & inr)


@pytest.mark.parametrize(
    "name,vid,pid",
    [("0003_256C_0064.000D.hid.bin", 0x256C, 0x0064), ("0003_256C_006B.0001.hid.bin", 0x256C, 0x006E)],
    ids=["huion-h580x-vendor-interface", "shared-id-256c-006e"],
)
def test_protocol_2_tablet_switches_and_round_trips_in_mm(name: str, vid: int, pid: int) -> None:
    desc = _desc(name)
    assert layouts_from_descriptor(parse_descriptor(desc)) == []  # a vendor blob: "does not describe a pen" before
    dev, sent = simulated_uclogic_tablet(2, desc, max_x=50800, max_y=31750, max_pressure=8191, resolution=5080,
                                          vendor_id=vid, product_id=pid, realtime=False, duration=1.5)
    d = _open(dev)
    assert dev.strings_read == [200] and dev.native
    ex = d.info.extra
    assert d.info.units == "mm" and ex["uclogic"]["protocol"] == 2 and "string descriptor 200" in ex["size_source"]
    assert d.info.ranges["x"] == (0.0, pytest.approx(254.0)) and ex["init"] == "UC-Logic string 200"
    _round_trip(d, sent, 254.0 / 50800, 158.75 / 31750)


def test_protocol_1_tablet_after_a_text_string_200() -> None:
    desc = _desc("0003_28BD_0913.0007.hid.bin")  # XP-Pen G430S's vendor interface (report 2, vendor-defined)
    dev, sent = simulated_uclogic_tablet(1, desc, max_x=25400, max_y=15875, max_pressure=8191, resolution=2540,
                                          vendor_id=0x28BD, product_id=0x0913, realtime=False, duration=1.5,
                                          text_200=descriptor_text(G430_200))
    d = _open(dev)
    assert dev.strings_read == [200, 100]
    assert d.info.extra["uclogic"]["protocol"] == 1 and d.info.extra["layout"].startswith("UC-Logic protocol 1")
    _round_trip(d, sent, 254.0 / 25400, 158.75 / 15875)


def test_no_parameters_is_a_clear_error_naming_what_was_tried() -> None:
    dev, _ = simulated_uclogic_tablet(2, _desc("0003_256C_0064.000D.hid.bin"), max_x=50800, max_y=31750, max_pressure=8191,
                                       resolution=5080, vendor_id=0x256C, product_id=0x0064, realtime=False)
    dev.strings = {}
    with pytest.raises(DeviceNotFoundError, match="UC-Logic handshake found no pen parameters.*string 200: refused.*string 100: refused"):
        _open(dev)
    with pytest.raises(DeviceNotFoundError, match="no pen in its descriptor"):
        _open(dev, uclogic=False)


def test_handshake_repeated_after_unplug_and_replug() -> None:
    dev, sent = simulated_uclogic_tablet(2, _desc("0003_256C_0064.000D.hid.bin"), max_x=50800, max_y=31750, max_pressure=8191,
                                          resolution=5080, vendor_id=0x256C, product_id=0x0064, realtime=True, duration=3.0)
    d = _open(dev)
    try:
        time.sleep(0.2)
        d.read()
        dev.unplug()
        time.sleep(0.3)
        assert not dev.native
        dev.replug()
        deadline = time.monotonic() + 5.0
        while not dev.native and time.monotonic() < deadline:
            d.read()
            time.sleep(0.02)
        assert dev.native and dev.strings_read.count(200) == 2
        assert any("UC-Logic handshake again" in text for _, text in d.events)
    finally:
        d.close()


# -- fuzzing ---------------------------------------------------------------------------------------
@BOUNDED
@given(st.binary(max_size=40))
def test_fuzz_parameter_parsers_raise_only_report_errors(data: bytes) -> None:
    for parse in (parse_params_v1, parse_params_v2):
        try:
            p = parse(data)
        except ReportError:
            continue
        assert p.max_x > 0 and p.max_y > 0 and p.max_pressure > 0


@BOUNDED
@given(st.dictionaries(st.sampled_from([100, 200]), st.one_of(st.text(max_size=20), st.binary(max_size=30).map(
    lambda b: descriptor_text(bytes([len(b) + 2, 3]) + b))), max_size=2))
def test_fuzz_read_params_never_raises(answers: dict[int, str]) -> None:
    def get(i: int) -> str:
        if i not in answers:
            raise OSError("refused")
        return answers[i]

    p, lines = read_params(get)
    assert 1 <= len(lines) <= 2
    if p is not None:
        assert p.protocol in (1, 2)


# -- captures of a UC-Logic tablet ------------------------------------------------------------------
def test_raw_capture_keeps_the_parameters_and_converts_in_mm(tmp_path) -> None:
    from capture.hid.recording import decode_capture, read_capture

    raw = tmp_path / "take.hidrec.txt"
    dev, sent = simulated_uclogic_tablet(2, _desc("0003_256C_0064.000D.hid.bin"), max_x=50800, max_y=31750, max_pressure=8191,
                                          resolution=5080, vendor_id=0x256C, product_id=0x0064, realtime=False, duration=1.0)
    d = _open(dev, raw=str(raw))
    read_until(d, len(sent))
    d.close()
    cap = read_capture(raw)
    assert 200 in cap.strings and parse_params_v2(cap.strings[200]).max_x == 50800
    s, about = decode_capture(raw)
    assert about["units"] == "mm" and "string descriptor 200" in about["size_source"]
    inr = sent.in_range
    assert np.max(np.abs(s["x"][inr] - sent.x[inr])) <= 254.0 / 50800 + 1e-9


def test_capture_of_vendor_reports_without_parameters_decodes_in_counts(tmp_path) -> None:
    import io

    from capture.hid.recording import decode_capture, write_capture

    dev, sent = simulated_uclogic_tablet(2, _desc("0003_256C_0064.000D.hid.bin"), max_x=50800, max_y=31750, max_pressure=8191,
                                          resolution=5080, vendor_id=0x256C, product_id=0x006E, realtime=False, duration=1.0)
    buf = io.StringIO()
    write_capture(buf, dev.descriptor, [(k * 0.005, r) for k, r in enumerate(dev.reports)], vendor_id=0x256C, product_id=0x006E)
    p = tmp_path / "gt191-like.txt"
    p.write_text(buf.getvalue())
    s, about = decode_capture(p)
    assert about["units"] == "counts" and about["field_units"]["x"] == "counts" and about["size_source"] == ""
    assert "not the tablet's parameters" in about["warnings"][0]
    inr = sent.in_range
    assert np.max(np.abs(s["x"][inr] - np.round(sent.x[inr] * 50800 / 254.0))) <= 1


def test_builtin_simulated_uclogic_tablet_by_url() -> None:
    from capture.registry import open_device

    d = open_device("hid://sim?tablet=huion-uclogic-v2&realtime=0&duration=0.5")
    try:
        assert d.fake is not None and d.fake.strings_read == [200]
        assert d.info.units == "mm" and d.info.extra["uclogic"]["max_x"] == 50800
        s = read_until(d, 50)
        assert np.isfinite(s["x"]).any() and np.nanmax(s["x"]) <= 254.0
    finally:
        d.close()


def test_raw_capture_of_a_uclogic_take_replays_as_a_device(tmp_path) -> None:
    from capture.registry import open_device

    raw = tmp_path / "take.hidrec.txt"
    dev, sent = simulated_uclogic_tablet(2, _desc("0003_256C_0064.000D.hid.bin"), max_x=50800, max_y=31750, max_pressure=8191,
                                          resolution=5080, vendor_id=0x256C, product_id=0x0064, realtime=False, duration=0.5)
    d = _open(dev, raw=str(raw))
    read_until(d, len(sent))
    d.close()
    r = open_device(f"hid://{raw}?realtime=0")
    try:
        assert r.info.units == "mm" and r.info.extra["uclogic"]["max_x"] == 50800
        s = read_until(r, len(sent))
    finally:
        r.close()
    inr = sent.in_range
    assert np.max(np.abs(s["x"][inr] - sent.x[inr])) <= 254.0 / 50800 + 1e-9
