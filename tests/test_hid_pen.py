"""Pen decoding: the real PenPartner capture, descriptor layouts, states, strokes, bad reports."""

from __future__ import annotations

import numpy as np
import pytest

from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import CaptureFileError, ReportError
from capture.hid.layout import equivalent_usage, layouts_from_descriptor
from capture.hid.pen import (
    STATE_CONTACT,
    STATE_ERASER_HOVER,
    STATE_HOVER,
    STATE_OUT,
    PenDecoder,
    pen_states,
    strokes,
    transitions,
)
from capture.hid.profiles import find_profile
from capture.hid.recording import parse_capture, read_capture, write_capture
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, SAMPLE_DTYPE
from test_hid_helpers import CAPTURES, descriptor_files, rel

PENPARTNER = CAPTURES / "wacom-penpartner.hidrecord.txt"


@pytest.fixture(scope="module")
def take() -> tuple[np.ndarray, object]:
    cap = read_capture(PENPARTNER)
    prof = find_profile(cap.vendor_id, cap.product_id)
    assert prof is not None and prof.layout_name == "wacom-graphire"
    dec = PenDecoder([prof.pen_layout()])
    return dec.decode(cap.reports, cap.times), (cap, dec, prof)


def test_penpartner_capture_reads_completely() -> None:
    cap = read_capture(PENPARTNER)
    assert (cap.vendor_id, cap.product_id) == (0x056A, 0x0061)
    assert cap.name == "WACOM FT-0203-UV1.4-2"
    assert len(cap.reports) == 874 and cap.bad_lines == 0
    assert len(cap.descriptor) == 110
    # its descriptor does not describe the pen: report 2 is seven vendor-defined bytes
    assert layouts_from_descriptor(parse_descriptor(cap.descriptor)) == []


def test_penpartner_take_is_plausible(take) -> None:
    s, (cap, dec, prof) = take
    assert s.dtype == SAMPLE_DTYPE
    assert s.shape[0] == 757 and dec.ignored == 117  # report 99 (0x63) carries nothing
    inr = (s["flags"] & FLAG_IN_RANGE) != 0
    w, h = prof.figures["width_mm"], prof.figures["height_mm"]
    # coordinates inside the tablet (65 x 46.4 mm)
    assert np.all((s["x"][inr] >= 0) & (s["x"][inr] <= w))
    assert np.all((s["y"][inr] >= 0) & (s["y"][inr] <= h))
    assert np.isnan(s["x"][~inr]).all()
    # pressure in range, and pressed while in contact
    assert np.all((s["pressure"] >= 0) & (s["pressure"] <= 1))
    con = (s["flags"] & FLAG_CONTACT) != 0
    assert con.sum() == 38 and np.all(s["pressure"][con] > 0)
    # about 125 Hz
    rate = 1.0 / np.median(np.diff(cap.times))
    assert 120 < rate < 130
    # one long out-of-range gap (4.8 s): the only interval above 0.1 s
    gaps = np.diff(cap.times)
    assert (gaps > 0.1).sum() == 1 and 4.7 < gaps.max() < 4.9
    # states: hover, some strokes, leaves range at the end
    st = pen_states(s)
    assert st[0] == STATE_HOVER and st[-1] == STATE_OUT
    assert len(strokes(s)) == 3
    tr = transitions(s)
    assert tr.shape[0] == 9 and np.all(np.diff(tr["t"]) > 0)


def test_states_and_strokes_by_contact() -> None:
    s = np.zeros(8, dtype=SAMPLE_DTYPE)
    s["t"] = np.arange(8.0)
    hov, con = FLAG_IN_RANGE | FLAG_VALID, FLAG_IN_RANGE | FLAG_VALID | FLAG_CONTACT
    s["flags"] = [0, hov, con, con, hov, con, hov | 4, 0]
    assert pen_states(s).tolist() == [STATE_OUT, STATE_HOVER, STATE_CONTACT, STATE_CONTACT, STATE_HOVER, STATE_CONTACT, STATE_ERASER_HOVER, STATE_OUT]
    assert strokes(s) == [(2, 4), (5, 6)]
    tr = transitions(s)
    assert tr["index"].tolist() == [1, 2, 4, 5, 6, 7]


def test_wacom_vendor_page_maps_onto_standard_usages() -> None:
    assert equivalent_usage(0xFF0D0130) == 0x00010030  # X
    assert equivalent_usage(0xFF0D0042) == 0x000D0042  # tip switch
    assert equivalent_usage(0x000D0042) == 0x000D0042
    p = next(p for p in descriptor_files() if "Intuos Pro S (3rd-gen)" in rel(p))
    lay = layouts_from_descriptor(parse_descriptor(p.read_bytes()))[0]
    assert lay.units == "mm" and lay.tilt_x is not None and lay.eraser is not None


def _deco_l():
    p = next(p for p in descriptor_files() if "0935.000A" in p.name)
    return layouts_from_descriptor(parse_descriptor(p.read_bytes()))[0]


def test_decode_one_report_by_hand() -> None:
    lay = _deco_l()
    # id 2; status: tip (bit 0) + barrel (bit 1) + in range (bit 5); X 25400 (127 mm); Y 15240; pressure 4095; tilt -20, 30
    rep = bytes([2, 0x23]) + (25400).to_bytes(2, "little") + (15240).to_bytes(2, "little") + (4095).to_bytes(2, "little") + bytes([256 - 20, 30])
    s = PenDecoder([lay]).decode_report(rep, 1.5)
    assert s.shape == (1,)
    assert s["x"][0] == pytest.approx(127.0) and s["y"][0] == pytest.approx(76.2)
    assert s["pressure"][0] == pytest.approx(4095 / 8191, rel=1e-6)
    assert (s["tilt_x"][0], s["tilt_y"][0]) == (-20.0, 30.0)
    assert s["buttons"][0] == 0b11 and s["flags"][0] == FLAG_IN_RANGE | FLAG_VALID | FLAG_CONTACT
    assert s["t"][0] == 1.5


def test_bad_reports_raise_report_errors() -> None:
    dec = PenDecoder([_deco_l()])
    with pytest.raises(ReportError, match="expected 10"):
        dec.decode_report(bytes([2, 0, 0]))
    with pytest.raises(ReportError, match="report id 9"):
        dec.decode_report(bytes([9] + [0] * 9))
    with pytest.raises(ReportError, match="empty"):
        dec.decode_report(b"")
    with pytest.raises(ReportError):
        dec.decode([bytes([2, 0])], [0.0])
    s = dec.decode([bytes([2, 0]), bytes(10), bytes([2] + [0] * 9)], None, strict=False)
    assert s.shape == (1,) and dec.rejected == 1 and dec.ignored == 1


def test_decoder_needs_a_layout() -> None:
    with pytest.raises(ReportError):
        PenDecoder([])


def test_capture_reader_skips_and_counts_bad_lines(tmp_path) -> None:
    text = PENPARTNER.read_text().splitlines()
    text[10] = "E: 0.1 8 zz 00"  # broken hex
    text[11] = "E: 0.2 9 02 00"  # length does not match
    text.insert(12, "X: what")  # unknown record
    cap = parse_capture("\n".join(text))
    assert cap.bad_lines == 3 and len(cap.reports) == 872
    assert cap.problems[0].startswith("line 11")
    with pytest.raises(CaptureFileError):
        parse_capture("E: 0.1 1 00\n")  # no descriptor
    with pytest.raises(CaptureFileError):
        parse_capture("")
    with pytest.raises(CaptureFileError):
        read_capture(tmp_path / "missing.txt")


def test_capture_write_read_round_trip(tmp_path) -> None:
    cap = read_capture(PENPARTNER)
    out = tmp_path / "again.txt"
    with out.open("w") as fh:
        n = write_capture(fh, cap.descriptor, zip(cap.times, cap.reports), name=cap.name, vendor_id=0x56A, product_id=0x61)
    assert n == 874
    back = read_capture(out)
    assert back.reports == cap.reports and np.allclose(back.times, cap.times, atol=1e-6)
    assert back.descriptor == cap.descriptor and back.name == cap.name
