"""Fuzzing (hypothesis, bounded): the parser, the decoder and the capture reader fail only with their own errors."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import CaptureFileError, DescriptorError, ReportError
from capture.hid.layout import layouts_from_descriptor
from capture.hid.pen import PenDecoder
from capture.hid.recording import parse_capture
from capture.samples import SAMPLE_DTYPE
from test_hid_helpers import CAPTURES, descriptor_files

REAL = [p.read_bytes() for p in descriptor_files()]
PEN_LAYOUTS = [ls for ls in (layouts_from_descriptor(parse_descriptor(d)) for d in REAL) if ls]
BOUNDED = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)


def _parse_or_own_error(data: bytes) -> None:
    try:
        d = parse_descriptor(data)
    except DescriptorError as exc:
        assert exc.offset is None or 0 <= exc.offset <= len(data)
        return
    for lay in layouts_from_descriptor(d):  # whatever parses yields usable layouts
        assert lay.report_length >= lay.needed_bytes


@BOUNDED
@given(st.binary(min_size=0, max_size=300))
def test_parser_on_random_bytes(data: bytes) -> None:
    _parse_or_own_error(data)


@BOUNDED
@given(st.sampled_from(REAL), st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=8), st.integers(0, 10**6))
def test_parser_on_mutated_real_descriptors(base: bytes, edits: list[tuple[int, int]], cut: int) -> None:
    buf = bytearray(base)
    for pos, val in edits:
        buf[pos % len(buf)] = val
    _parse_or_own_error(bytes(buf[: max(1, cut % (len(buf) + 1))]))


@BOUNDED
@given(st.sampled_from(PEN_LAYOUTS), st.lists(st.binary(min_size=0, max_size=70), min_size=0, max_size=20), st.booleans())
def test_decoder_on_random_reports(layouts, reports: list[bytes], strict: bool) -> None:
    dec = PenDecoder(layouts)
    try:
        s = dec.decode(reports, np.arange(len(reports), dtype=float), strict=strict)
    except ReportError:
        assert strict
        return
    assert s.dtype == SAMPLE_DTYPE and s.shape[0] <= len(reports)
    assert np.all((s["pressure"][~np.isnan(s["pressure"])] >= 0) & (s["pressure"][~np.isnan(s["pressure"])] <= 1))
    for r in reports:
        try:
            dec.decode_report(r)
        except ReportError:
            pass


@BOUNDED
@given(st.sampled_from(PEN_LAYOUTS))
def test_decoder_on_random_full_length_reports(layouts) -> None:
    lay = layouts[0]
    rng = np.random.default_rng(lay.report_length)
    data = rng.integers(0, 256, size=(64, lay.report_length), dtype=np.uint8)
    s = PenDecoder(layouts).decode_array(data)
    assert s.shape == (64,)


_CAPTURE_LINES = (CAPTURES / "wacom-penpartner.hidrecord.txt").read_text().splitlines()[:40]


@BOUNDED
@given(st.lists(st.one_of(st.sampled_from(_CAPTURE_LINES), st.text(max_size=40)), max_size=30))
def test_capture_reader_on_broken_text(lines: list[str]) -> None:
    try:
        cap = parse_capture("\n".join(lines))
    except CaptureFileError:
        return
    assert cap.bad_lines >= 0 and len(cap.reports) == cap.times.shape[0]


def _reference_count(row: bytes, bit: int, size: int, signed: bool, big_endian: bool) -> int:
    if big_endian:
        v = int.from_bytes(row[bit // 8 : bit // 8 + size // 8], "big")
    else:
        v = (int.from_bytes(row, "little") >> bit) & ((1 << size) - 1)
    if signed and v >> (size - 1):
        v -= 1 << size
    return v


@BOUNDED
@given(st.integers(0, 60), st.integers(1, 32), st.booleans(), st.booleans(), st.lists(st.binary(min_size=12, max_size=12), min_size=1, max_size=5))
def test_bitfield_counts_match_a_pure_python_reading(bit: int, size: int, signed: bool, big_endian: bool, rows: list[bytes]) -> None:
    """The vectorised reader (views of 1, 2, 4 or 8 bytes) agrees with int.from_bytes for every offset, size and byte order."""
    from capture.hid.layout import BitField

    if big_endian:
        bit, size = 8 * (bit // 8), max(8, 8 * (size // 8))
    if (bit + size + 7) // 8 > 12:
        return
    bf = BitField(bit, size, signed, big_endian=big_endian)
    data = np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(len(rows), 12)
    assert bf.counts(data).tolist() == [_reference_count(r, bit, size, signed, big_endian) for r in rows]
    if size == 1:
        assert bf.truth(data).tolist() == [bool(_reference_count(r, bit, 1, False, False)) for r in rows]
