"""Vendor quirks as data: each quirk class at the wire, real bytes, mixed units, past-maximum values, empty takes.

Descriptors of models that are not in the shared descriptor set (KYE, Waltop, XP-Pen G430,
Huion H58L) are rebuilt here from their published layouts (bit positions, sizes, ranges, units
as the DIGImend database's descriptors declare them); see tests/fixtures/tablets/quirks/PROVENANCE.txt.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from capture.hid.device import HidTabletDevice
from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import CaptureFileError, ProfileError, ReportError
from capture.hid.layout import PenLayout, layouts_from_descriptor
from capture.hid.pen import PenDecoder
from capture.hid.quirks import QUIRKS_PATH, apply_quirks, layout_from_spec, load_quirks, resolve_layouts, validate_quirks
from capture.hid.recording import decode_capture, write_capture
from capture.hid.sim import FakeHidBackend, FakeHidDevice, PenTrajectory, demo_trajectory, encode_trajectory
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE
from test_hid_helpers import DESCRIPTORS, FIXTURES
from _devices import read_until

REAL_REPORTS = FIXTURES / "quirks" / "real-reports.txt"
BOUNDED = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


# -- rebuilding descriptors from published layouts ---------------------------------------------
def _item(prefix: int, value: int | None = None, size: int | None = None) -> bytes:
    """One short item: ``prefix`` with its size bits cleared, ``value`` little-endian in 0, 1, 2 or 4 bytes."""
    if value is None:
        return bytes([prefix])
    if size is None:
        size = 1 if -128 <= value <= 255 else 2 if -32768 <= value <= 65535 else 4
    code = {1: 1, 2: 2, 4: 3}[size]
    return bytes([prefix | code]) + (value & ((1 << (8 * size)) - 1)).to_bytes(size, "little")


UP, U, COLL, END, RID, LMIN, LMAX, PMIN, PMAX, UEXP, UNIT, RSIZE, RCOUNT, INPUT, UMIN, UMAX = (
    0x04, 0x08, 0xA0, 0xC0, 0x84, 0x14, 0x24, 0x34, 0x44, 0x54, 0x64, 0x74, 0x94, 0x80, 0x18, 0x28,
)


def _bits(usages: list[int], page: int = 0x0D) -> bytes:
    out = _item(UP, page) + _item(LMIN, 0) + _item(LMAX, 1) + _item(RSIZE, 1) + _item(RCOUNT, 1)
    for u in usages:
        out += _item(U, u) + _item(INPUT, 0x02)
    return out


def _pad(bits: int) -> bytes:
    return _item(RSIZE, 1) + _item(RCOUNT, bits) + _item(INPUT, 0x03)


def _axis16(usage: int, lmax: int, pmax: int | None = None, unit: int | None = None, exp: int | None = None, page: int = 0x01) -> bytes:
    out = _item(UP, page) + _item(U, usage) + _item(LMIN, 0) + _item(LMAX, lmax, 2 if lmax > 127 else 1)
    if unit is not None:
        out += _item(UNIT, unit) + _item(UEXP, exp & 0xF) + _item(PMIN, 0) + _item(PMAX, pmax, 2)
    return out + _item(RSIZE, 16) + _item(RCOUNT, 1) + _item(INPUT, 0x02)


def _app(page: int, usage: int, rid: int, body: bytes, inner: int | None = 0x20) -> bytes:
    head = _item(UP, page) + _item(U, usage) + _item(COLL, 1) + _item(RID, rid)
    if inner is None:
        return head + body + bytes([END])
    return head + _item(U, inner) + _item(COLL, 0) + body + bytes([END, END])


def waltop_0052_descriptor() -> bytes:
    """Waltop PID 0052's pen report 16 as its descriptor declares it: tip, barrel, invert, eraser,
    in range (bits 0-4 of byte 1), 3 padding bits, X 0..12544, Y 0..7936 and Tip Pressure 0..1023,
    16 bits each, with the unit 0x33 (not a length)."""
    body = _bits([0x42, 0x44, 0x3C, 0x45, 0x32]) + _pad(3)
    body += _axis16(0x30, 12544, 12544, 0x33, -3) + _axis16(0x31, 7936, 7936, 0x33, -3) + _axis16(0x30, 1023, page=0x0D)
    return _app(0x0D, 0x02, 16, body)


def g430_descriptor() -> bytes:
    """XP-Pen G430's report 9 as declared: Buttons 1-3, 5 padding bits, X/Y 0..32767, Tip Pressure 0..1023, no units."""
    body = _bits([1, 2, 3], page=0x09) + _pad(5) + _axis16(0x30, 32767) + _axis16(0x31, 32767) + _axis16(0x30, 1023, page=0x0D)
    return _app(0x0D, 0x02, 9, body)


def kye_descriptor() -> bytes:
    """KYE EasyPen M406 as declared: report 9 under a mouse (Buttons 1-3, 4 padding bits, In Range at bit 7
    of byte 1, X 0..15360, Y 0..10240, no units) and the pen report 16 the tablet does not send by default."""
    mouse = _bits([1, 2, 3], page=0x09) + _pad(4) + _bits([0x32]) + _axis16(0x30, 15360) + _axis16(0x31, 10240)
    pen = _bits([0x42, 0x44, 0x3C, 0x45]) + _pad(3) + _bits([0x32]) + _axis16(0x30, 15360) + _axis16(0x31, 10240) + _axis16(0x30, 1023, page=0x0D)
    return _app(0x01, 0x02, 9, mouse, inner=0x01) + _app(0x0D, 0x02, 16, pen)


def h58l_descriptor() -> bytes:
    """Huion H58L's report 7 as declared: tip, barrel, eraser, invert, secondary tip, barrel (bits 0-5),
    In Range (bit 6), bit 7 constant; X 0..32000 over 8.000 in, Y 0..20000 over 5.000 in, pressure 0..2047."""
    body = _bits([0x42, 0x44, 0x45, 0x3C, 0x43, 0x44, 0x32]) + _pad(1)
    body += _axis16(0x30, 32000, 8000, 0x13, -3) + _axis16(0x31, 20000, 5000, 0x13, -3) + _axis16(0x30, 2047, page=0x0D)
    return _app(0x0D, 0x02, 7, body)


def _shared(name: str) -> bytes:
    return next(DESCRIPTORS.rglob(name)).read_bytes()


def _real_lines() -> list[tuple[str, int, int, bytes, dict[str, int]]]:
    out = []
    for line in REAL_REPORTS.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        qid, ids, hx, want = (x.strip() for x in line.split("|"))
        vid, pid = (int(v, 16) for v in ids.split(":"))
        out.append((qid, vid, pid, bytes.fromhex(hx), {k: int(v) for k, v in (kv.split("=") for kv in want.split())}))
    return out


DESCRIPTOR_OF = {
    (0x256C, 0x006E): h58l_descriptor,
    (0x5543, 0x004D): lambda: _shared("0003_5543_004D.000D.hid.bin"),  # Pnboo PN10: the same UC-Logic v1 report 7
    (0x172F, 0x0052): waltop_0052_descriptor,
    (0x28BD, 0x0075): g430_descriptor,
    (0x28BD, 0x0905): lambda: _shared("0003_28BD_0905.0031.hid.bin"),  # XP-Pen Deco 01 V2: declares report 1 only
    (0x0458, 0x5005): kye_descriptor,
}


# -- the data file ---------------------------------------------------------------------------------
def test_quirks_file_is_well_formed_and_every_class_is_used() -> None:
    doc = json.loads(QUIRKS_PATH.read_text())
    assert validate_quirks(doc) == []
    qs = load_quirks()
    assert {q.cls for q in qs} == set(doc["classes"])
    assert all(q.source and q.models for q in qs)


def test_validate_quirks_names_problems() -> None:
    doc = json.loads(QUIRKS_PATH.read_text())
    doc["quirks"].append(dict(doc["quirks"][0]))  # a duplicate id that also collides
    doc["quirks"].append({"id": "x", "class": "nope", "match": {"vendor_id": "ABCD"}, "source": ""})
    problems = " | ".join(validate_quirks(doc))
    assert "duplicate id" in problems and "collides" in problems
    assert "'nope' is not one of" in problems and "4 lower-case hex digits" in problems and "no 'source'" in problems
    assert validate_quirks({"format": "x"}) != []


def test_a_broken_quirks_file_is_a_profile_error(tmp_path: Path) -> None:
    p = tmp_path / "q.json"
    p.write_text('{"format": "perftime-tablet-quirks", "version": 1, "classes": {}, "quirks": [{}]}')
    with pytest.raises(ProfileError, match="problem"):
        load_quirks(p)


# -- real bytes ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("qid,vid,pid,report,want", _real_lines(), ids=[f"{q}-{r.hex()}" for q, _, _, r, _ in _real_lines()])
def test_real_reports_decode_as_recorded(qid: str, vid: int, pid: int, report: bytes, want: dict[str, int]) -> None:
    desc = parse_descriptor(DESCRIPTOR_OF[(vid, pid)]())
    lays, applied = apply_quirks(desc, layouts_from_descriptor(desc), vid, pid)
    assert qid in {q.id for q in applied}
    lay = next(l for l in lays if l.report_id == report[0])
    row = np.frombuffer(report[: lay.report_length], dtype=np.uint8).reshape(1, -1)
    got = {"in_range": int(lay.in_range.truth(row)[0]) if lay.in_range is not None else 1} if "in_range" in want else {}
    if "tip" in want:  # without a tip bit (G430 report 9: Buttons only) contact is pressure > 0, as the decoder does
        got["tip"] = int(lay.tip.truth(row)[0]) if lay.tip is not None else int(lay.pressure.counts(row)[0] > 0)
    if want.get("in_range", 1):
        got.update(x=int(lay.x.counts(row)[0]), y=int(lay.y.counts(row)[0]))
        if "pressure" in want:
            got["pressure"] = int(lay.pressure.counts(row)[0])
    assert got == want, report.hex(" ")


def test_without_quirks_these_reports_fail_as_the_issue_says() -> None:
    """The failures measured on the real captures: invalid samples, big-endian pressure misread, ignored ids."""
    lines = _real_lines()
    h58l = [r for q, v, p, r, w in lines if (v, p) == (0x256C, 0x006E)]
    dec = PenDecoder(layouts_from_descriptor(parse_descriptor(h58l_descriptor())))
    s = dec.decode(h58l)
    assert not (s["flags"][:2] & FLAG_IN_RANGE).any()  # bit 6 clear: "out of range" while the pen draws
    assert s["flags"][2] & FLAG_IN_RANGE  # 0xC0 (leaving) reads "in range"
    waltop = next(r for q, v, p, r, w in lines if (v, p) == (0x172F, 0x0052))
    lay = layouts_from_descriptor(parse_descriptor(waltop_0052_descriptor()))[0]
    assert lay.pressure.counts(np.frombuffer(waltop, dtype=np.uint8).reshape(1, -1))[0] == 65283
    kye = [r for q, v, p, r, w in lines if (v, p) == (0x0458, 0x5005)]
    dec = PenDecoder(layouts_from_descriptor(parse_descriptor(kye_descriptor())))
    assert dec.decode(kye).shape == (0,)
    msg = dec.empty_take_problem()
    assert msg is not None and "report ids seen: 9 (3 reports)" in msg and "expect report id(s) 16" in msg


# -- each quirk class at the wire ---------------------------------------------------------------------------
def _open(dev: FakeHidDevice, **opts) -> HidTabletDevice:
    d = HidTabletDevice("hid://test", target=("ids", dev.vendor_id, dev.product_id), backend=FakeHidBackend([dev]), **opts)
    d.open()
    return d


def _drain(d: HidTabletDevice, n: int) -> np.ndarray:
    try:
        return read_until(d, n)
    finally:
        d.close()


def _encode_v1_out_of_range(reports: list[bytes], traj: PenTrajectory) -> list[bytes]:
    """A UC-Logic v1 tablet sends 0xC0 in byte 1 once the pen leaves (then nothing)."""
    out, was_in = [], False
    for r, inr in zip(reports, traj.in_range):
        if inr:
            out.append(r)
        elif was_in:
            out.append(bytes([r[0], 0xC0]) + r[2:])
        was_in = bool(inr)
    return out


def _check_trajectory(s: np.ndarray, traj: PenTrajectory, lay: PenLayout) -> None:
    inr = traj.in_range
    assert s.shape == (len(traj),)
    assert np.array_equal((s["flags"] & FLAG_IN_RANGE) != 0, inr)
    assert np.max(np.abs(s["x"][inr] - traj.x[inr])) <= abs(lay.x.scale) + 1e-9
    assert np.max(np.abs(s["y"][inr] - traj.y[inr])) <= abs(lay.y.scale) + 1e-9
    assert np.array_equal((s["flags"] & FLAG_CONTACT) != 0, traj.contact & inr)


def _sim(vid: int, pid: int, desc: bytes, *, keep_out: bool = True, duration: float = 1.0) -> tuple[FakeHidDevice, PenTrajectory, PenLayout]:
    """A fake tablet sending the quirk's real report format (encoded with the corrected layout)."""
    from capture.hid.profiles import find_profile

    pd = parse_descriptor(desc)
    lays, applied = resolve_layouts(pd, vid, pid, profile=find_profile(vid, pid))
    lay = lays[0]
    traj = demo_trajectory(lay.width, lay.height, rate=200, duration=duration)
    if lay.in_range is None or not keep_out:
        traj = PenTrajectory(**{k: v[traj.in_range] for k, v in traj.__dict__.items()})
    reports = encode_trajectory(lay, traj)
    dev = FakeHidDevice(desc, reports, None, vendor_id=vid, product_id=pid, product="simulated quirk tablet")
    return dev, traj, lay


def test_in_range_bit_quirk_at_the_wire() -> None:
    desc = _shared("0003_5543_004D.000D.hid.bin")
    dev, traj, lay = _sim(0x5543, 0x004D, desc)
    assert lay.quirks == ("uclogic-v1-in-range",)
    dev.reports = _encode_v1_out_of_range(dev.reports, traj)
    assert {r[1] & 0xC0 for r in dev.reports} == {0x80, 0xC0}  # the real format: bit 7 set, 0xC0 when leaving
    sent = PenTrajectory(**{k: v[np.r_[traj.in_range[:1], traj.in_range[1:] | traj.in_range[:-1]]] for k, v in traj.__dict__.items()})
    d = _open(dev)
    assert d.info.extra["quirks"] == ["uclogic-v1-in-range"] and d.info.units == "mm"
    s = _drain(d, len(sent))
    _check_trajectory(s, sent, lay)


def test_big_endian_pressure_quirk_at_the_wire() -> None:
    dev, traj, lay = _sim(0x172F, 0x0052, waltop_0052_descriptor())
    assert lay.pressure.big_endian and lay.units == "mm" and lay.width == pytest.approx(406.4)
    touching = next(r for r, c, p in zip(dev.reports, traj.contact, traj.pressure) if c and p > 0.9)
    assert touching[6] in (3, 2)  # most significant byte first: 0x03ff reads 03 ff
    d = _open(dev)
    assert d.info.extra["field_units"] == {"x": "mm", "y": "mm", "pressure": "0..1"}
    assert "quirk waltop-0052-size" in d.info.extra["size_source"]
    s = _drain(d, len(traj))
    _check_trajectory(s, traj, lay)
    con = traj.contact
    assert np.max(np.abs(s["pressure"][con] - traj.pressure[con])) <= 1 / 1023 + 1e-9


def test_logical_max_quirk_at_the_wire_and_in_mm_from_opentabletdriver() -> None:
    dev, traj, lay = _sim(0x28BD, 0x0075, g430_descriptor())
    assert lay.pressure.logical_max == 2047 and (lay.width, lay.height) == (101.6, 76.2)
    assert max(int.from_bytes(r[6:8], "little") for r in dev.reports) > 1023  # sends past the declared 1023
    d = _open(dev)
    s = _drain(d, len(traj))
    _check_trajectory(s, traj, lay)
    con = traj.contact
    assert np.max(np.abs(s["pressure"][con] - traj.pressure[con])) <= 1 / 2047 + 1e-9
    assert s["pressure"].max() < 1.0 or traj.pressure.max() >= 1.0 - 1 / 2047  # nothing clamped


def test_extra_report_quirk_at_the_wire() -> None:
    desc = _shared("0003_28BD_0905.0031.hid.bin")
    assert layouts_from_descriptor(parse_descriptor(desc)) == []  # its descriptor does not declare report 7
    dev, traj, lay = _sim(0x28BD, 0x0905, desc)
    assert lay.report_id == 7 and lay.units == "mm" and (lay.width, lay.height) == (254.0, 158.75)
    d = _open(dev)
    s = _drain(d, len(traj))
    _check_trajectory(s, traj, lay)


def test_kye_absolute_report_quirk_at_the_wire() -> None:
    dev, traj, lay = _sim(0x0458, 0x5005, kye_descriptor())
    assert lay.report_id == 9 and lay.units == "mm" and (lay.width, lay.height) == (152.4, 101.6)
    assert lay.pressure is None  # report 9 carries none; contact comes from Button 1
    d = _open(dev)
    assert d.info.extra["layouts"]["9"]["quirks"] == ["kye-absolute-report-9", "kye-m406-size"]
    s = _drain(d, len(traj))
    _check_trajectory(s, traj, lay)


def test_size_from_opentabletdriver_profile_when_the_descriptor_has_no_units() -> None:
    desc = _shared("0003_256C_006B.0002.hid.bin")  # Huion Kamvas Pro 19: report 10 in counts
    assert layouts_from_descriptor(parse_descriptor(desc))[0].units == "counts"
    dev, traj, lay = _sim(0x256C, 0x006B, desc)
    from capture.hid.profiles import find_profile

    prof = find_profile(0x256C, 0x006B)
    lays, _ = resolve_layouts(parse_descriptor(desc), 0x256C, 0x006B, profile=prof)
    assert lays[0].units == "mm" and lays[0].width == prof.figures["width_mm"] and "OpenTabletDriver" in lays[0].size_source
    d = _open(dev)
    assert d.info.units == "mm" and "OpenTabletDriver" in d.info.extra["size_source"]
    s = _drain(d, len(traj))
    _check_trajectory(s, traj, lays[0])


def test_unknown_units_say_counts_per_field_never_mm() -> None:
    desc = _shared("0003_256C_006B.0002.hid.bin")
    dev, traj, lay = _sim(0x1209, 0x0001, desc)  # ids no profile or quirk knows
    d = _open(dev)
    assert d.info.units == "counts" and d.info.extra["field_units"]["x"] == "counts" and d.info.extra["size_source"] == ""
    d.close()


# -- mixed units within one descriptor ------------------------------------------------------------------------
def _mixed_descriptor() -> bytes:
    """A real inch-unit report 7 (Pnboo PN10) and a real unit-less report 9 (XP-Pen Artist 13.3 Pro) in one
    descriptor, as the Huion 580, H610, K58 declare theirs (Push/Pop keeps the globals apart)."""
    return b"\xa4" + _shared("0003_5543_004D.000D.hid.bin") + b"\xb4" + _shared("0003_28BD_091F.001A.hid.bin")


def test_mixed_units_are_mapped_onto_one_unit() -> None:
    desc = parse_descriptor(_mixed_descriptor())
    raw = {l.report_id: l for l in layouts_from_descriptor(desc)}
    assert raw[7].units == "mm" and raw[9].units == "counts"
    dec = PenDecoder(list(raw.values()))
    assert {l.units for l in dec.layouts.values()} == {"mm"}
    mm, counts = raw[7], raw[9]
    # the same pen position (the middle of the tablet) in each report gives the same millimetres
    r7 = bytearray(mm.report_length)
    r7[0] = 7
    mm.x.encode(r7, mm.x.logical_max // 2)
    mm.y.encode(r7, mm.y.logical_max // 2)
    mm.in_range.encode(r7, 1)
    r9 = bytearray(counts.report_length)
    r9[0] = 9
    counts.x.encode(r9, counts.x.logical_max // 2)
    counts.y.encode(r9, counts.y.logical_max // 2)
    s = dec.decode([bytes(r7), bytes(r9)])
    assert s["x"][1] == pytest.approx(s["x"][0], abs=mm.width / 32767 + abs(mm.x.scale))
    assert s["y"][1] == pytest.approx(s["y"][0], abs=mm.height / 32767 + abs(mm.y.scale))
    assert s["x"][1] < mm.width  # not 16383 "mm"
    assert "mapped from report 7" in dec.layouts[9].size_source


def test_mixed_units_at_the_wire_both_reports_come_back_in_mm() -> None:
    data = _mixed_descriptor()
    lays = {l.report_id: l for l in PenDecoder(layouts_from_descriptor(parse_descriptor(data))).layouts.values()}
    traj = demo_trajectory(lays[7].width, lays[7].height, rate=200, duration=1.0)
    traj = PenTrajectory(**{k: v[traj.in_range] for k, v in traj.__dict__.items()})
    half = len(traj) // 2
    reports = encode_trajectory(lays[7], traj)[:half] + encode_trajectory(lays[9], traj)[half:]
    dev = FakeHidDevice(data, reports, None, vendor_id=0x1209, product_id=0x0002)
    d = _open(dev)
    s = _drain(d, len(traj))
    assert np.max(np.abs(s["x"] - traj.x)[:half]) <= abs(lays[7].x.scale) + 1e-9
    assert np.max(np.abs(s["x"] - traj.x)[half:]) <= abs(lays[9].x.scale) + 1e-9  # one count of the 0..32767 report
    assert np.max(np.abs(s["y"] - traj.y)) <= max(abs(lays[9].y.scale), abs(lays[7].y.scale)) + 1e-9


# -- past the declared maximum -------------------------------------------------------------------------
def test_past_maximum_pressure_warns_once_and_learns_the_range(caplog: pytest.LogCaptureFixture) -> None:
    lay = layouts_from_descriptor(parse_descriptor(g430_descriptor()))[0]  # declares 0..1023, no quirk here
    assert lay.pressure.logical_max == 1023
    rows = np.zeros((4, lay.report_length), dtype=np.uint8)
    rows[:, 0] = 9
    for k, p in enumerate((500, 1023, 1800, 2047)):
        rows[k, 6:8] = list(p.to_bytes(2, "little"))
    dec = PenDecoder([lay])
    with caplog.at_level(logging.WARNING, logger="capture.hid"):
        s = dec.decode_array(rows, None, lay)
        dec.decode_array(rows, None, lay)
    assert len(dec.warnings) == 1 and "pressure" in dec.warnings[0] and "2047" in dec.warnings[0] and "1023" in dec.warnings[0]
    assert sum("past the declared" in r.getMessage() for r in caplog.records) == 1
    assert dec.learned == {(9, "pressure"): 2047}
    assert s["pressure"] == pytest.approx(np.array([500, 1023, 1800, 2047]) / 2047)  # not clamped at 1.0


def test_past_maximum_position_warns_and_keeps_millimetres() -> None:
    lay = layouts_from_descriptor(parse_descriptor(h58l_descriptor()))[0]
    rows = np.zeros((1, lay.report_length), dtype=np.uint8)
    rows[0, 0], rows[0, 1] = 7, 0x40
    rows[0, 2:4] = list((33000).to_bytes(2, "little"))
    dec = PenDecoder([lay])
    s = dec.decode_array(rows, None, lay)
    assert s["x"][0] == pytest.approx(33000 * 8 * 25.4 / 32000)
    assert dec.learned == {(7, "x"): 33000} and "report 7 x" in dec.warnings[0]


# -- never a silent empty take ----------------------------------------------------------------------------
def _kye_capture(path: Path, vid: int = 0x1209, pid: int = 0x0005) -> None:
    reports = [r for q, v, p, r, w in _real_lines() if (v, p) == (0x0458, 0x5005)] * 20
    with path.open("w") as fh:
        write_capture(fh, kye_descriptor(), [(k * 0.008, r) for k, r in enumerate(reports)], name="KYE-like", vendor_id=vid, product_id=pid)


def test_decode_capture_refuses_an_empty_take_naming_ids(tmp_path: Path) -> None:
    cap = tmp_path / "kye.txt"
    _kye_capture(cap)
    with pytest.raises(CaptureFileError, match=r"report ids seen: 9 \(60 reports\).*expect report id\(s\) 16"):
        decode_capture(cap)
    _kye_capture(cap, 0x0458, 0x5005)  # with its real ids, the quirk decodes it
    s, about = decode_capture(cap)
    assert s.shape == (60,) and about["quirks"] == ["kye-absolute-report-9", "kye-m406-size"] and about["units"] == "mm"


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "perftime", *args], capture_output=True, text=True, cwd=cwd, timeout=120)


def test_convert_and_record_exit_non_zero_on_an_empty_take(tmp_path: Path) -> None:
    cap = tmp_path / "kye.txt"
    _kye_capture(cap)
    r = _cli("convert", str(cap), str(tmp_path / "out.perf"), cwd=tmp_path)
    assert r.returncode != 0 and "report ids seen: 9" in r.stderr and "16" in r.stderr, r.stderr
    assert not (tmp_path / "out.perf").exists()
    r = _cli("record", f"hid://{cap}?realtime=0", str(tmp_path / "rec.perf"), cwd=tmp_path)
    assert r.returncode != 0 and "report ids seen: 9" in r.stderr, r.stderr


def test_convert_keeps_units_and_their_source_in_the_header(tmp_path: Path) -> None:
    cap = tmp_path / "kye.txt"
    _kye_capture(cap, 0x0458, 0x5005)
    r = _cli("convert", str(cap), str(tmp_path / "out.perf"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    from replay.native import read_recording

    h = read_recording(tmp_path / "out.perf").header
    hc = h["extra"]["hid_capture"]
    assert (hc["field_units"]["x"], hc["field_units"]["y"]) == ("mm", "mm") and "kye-m406-size" in hc["size_source"] and hc["quirks"]
    assert hc["layouts"]["9"]["units"] == "mm"


def test_device_take_report_names_the_empty_take() -> None:
    """A tablet (here a fake one, read like hardware) whose every report is ignored: the take report says so."""
    import time

    reports = [r for q, v, p, r, w in _real_lines() if (v, p) == (0x0458, 0x5005)] * 5
    dev = FakeHidDevice(kye_descriptor(), reports, None, vendor_id=0x1209, product_id=0x0005)
    d = _open(dev)
    deadline = time.monotonic() + 5.0
    while d.reports_read < len(reports) and time.monotonic() < deadline:
        assert d.read().shape == (0,)
        time.sleep(0.002)
    rep = d.take_report()
    d.close()
    assert rep["reports"] == 15 and rep["pen_samples"] == 0 and rep["ignored_ids"] == {"9": 15}
    assert "report ids seen: 9 (15 reports)" in rep["error"] and "16" in rep["error"]


# -- fuzzing the new parsers ----------------------------------------------------------------------------------
QUIRK_DESCRIPTORS = [f() for f in DESCRIPTOR_OF.values()] + [_mixed_descriptor()]


@BOUNDED
@given(st.sampled_from(sorted(DESCRIPTOR_OF)), st.lists(st.binary(min_size=0, max_size=16), max_size=12), st.booleans())
def test_fuzz_quirk_layouts_decode_only_with_own_errors(ids: tuple[int, int], reports: list[bytes], strict: bool) -> None:
    desc = parse_descriptor(DESCRIPTOR_OF[ids]())
    lays, _ = resolve_layouts(desc, *ids)
    dec = PenDecoder(lays, allow_padding=not strict)
    try:
        s = dec.decode(reports, strict=strict)
    except ReportError:
        return
    assert s.shape[0] + dec.ignored + dec.rejected == len(reports)
    assert dec.decoded == s.shape[0]


@BOUNDED
@given(st.fixed_dictionaries({}, optional={
    "report_id": st.one_of(st.integers(-5, 300), st.text(max_size=2)),
    "report_length": st.integers(-2, 40),
    "max_x": st.integers(-1, 70000),
    "max_y": st.integers(-1, 70000),
    "max_pressure": st.integers(0, 9000),
    "width_mm": st.floats(0.1, 500),
    "height_mm": st.floats(0.1, 500),
    "fields": st.dictionaries(st.sampled_from(["x", "y", "pressure", "tip", "bogus"]),
                              st.fixed_dictionaries({"bit": st.integers(-4, 200), "size": st.integers(-1, 40)}), max_size=5),
}))
def test_fuzz_extra_report_specs_raise_only_report_errors(spec: dict) -> None:
    try:
        lay = layout_from_spec(spec, source="fuzz")
    except ReportError:
        return
    assert lay.report_length >= lay.needed_bytes


def test_docs_table_names_every_quirk_class_and_its_models() -> None:
    text = (Path(__file__).parents[1] / "docs" / "tablets.md").read_text()
    doc = json.loads(QUIRKS_PATH.read_text())
    rows = {line.split("|")[1].strip().strip("`"): line for line in text.splitlines() if line.startswith("| `")}
    for cls in doc["classes"]:
        assert cls in rows, f"docs/tablets.md has no row for the quirk class {cls}"
    for q in doc["quirks"]:
        brand_model = q["models"][0].split(" (")[0].split()[-1]  # e.g. "H58L", "0052", "G430", "M406"
        assert brand_model in rows[q["class"]], (q["id"], brand_model)
    assert "`uclogic=0`" in text


def test_in_range_polarity_is_told_apart_per_stream() -> None:
    """Same ids and descriptor, two behaviours: H58L-like (0x80 in range, 0xC0 leaving) and K26-like
    (0xC0 hovering, 0xC1 touching, 0x80 leaving); each stream is read the way it is sent."""
    desc = _shared("0003_5543_004D.000D.hid.bin")
    pd = parse_descriptor(desc)
    lays, _ = resolve_layouts(pd, 0x5543, 0x004D)
    lay = lays[0]
    traj = demo_trajectory(lay.width, lay.height, rate=200, duration=1.0)
    quirk_style = _encode_v1_out_of_range(encode_trajectory(lay, traj), traj)
    declared = [bytes([r[0], r[1] | 0x40]) + r[2:] if r[1] != 0xC0 else bytes([r[0], 0x80]) + r[2:] for r in quirk_style]
    assert {r[1] for r in declared} >= {0xC0, 0xC1, 0x80}
    for reports, uses_quirk in ((quirk_style, True), (declared, False)):
        dec = PenDecoder(lays)
        s = np.concatenate([dec.decode(reports[k : k + 3]) for k in range(0, len(reports), 3)])  # live-sized batches
        inr = (s["flags"] & FLAG_IN_RANGE) != 0
        assert inr.sum() == traj.in_range.sum()  # every point the pen was near; the leaving reports out
        assert ("as quirk uclogic-v1-in-range says" in dec.notes[0]) == uses_quirk
        assert ("uclogic-v1-in-range" in dec.layouts[7].quirks) == uses_quirk


def test_placeholder_physical_size_is_not_taken_for_millimetres() -> None:
    desc = _shared("0003_2FEB_0001.0006.hid.bin")  # VEIKK S640: report 2 declares 0.820 x 1.101 in
    raw = layouts_from_descriptor(parse_descriptor(desc))[0]
    assert raw.units == "mm" and raw.width == pytest.approx(20.828)
    lays, applied = resolve_layouts(parse_descriptor(desc), 0x2FEB, 0x0001)
    assert lays[0].units == "counts" and "uclogic-placeholder-size" in lays[0].quirks
    # a tablet whose size is known gets it from its size entry (VEIKK A30's ids on the same descriptor template)
    lays, applied = resolve_layouts(parse_descriptor(desc), 0x2FEB, 0x0002)
    assert lays[0].units == "mm" and (lays[0].width, lays[0].height) == (254.0, 158.75)
    assert [q.id for q in applied] == ["uclogic-placeholder-size", "veikk-a30-size"]
