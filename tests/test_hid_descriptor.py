"""The HID report descriptor parser: real descriptors, the hidrd cross-check, the item grammar."""

from __future__ import annotations

import pytest

from capture.errors import CaptureError
from capture.hid.descriptor import (
    DIG_TIP_PRESSURE,
    GD_X,
    GD_Y,
    iter_items,
    parse_descriptor,
    usage_name,
)
from capture.hid.errors import DescriptorError, HidError
from capture.hid.layout import layouts_from_descriptor
from test_hid_helpers import descriptor_files, listed_mains, listings, rel

FILES = descriptor_files()


def test_fixture_set_is_complete() -> None:
    # 176 readable descriptors of the 74 tablet models (31 sysfs dumps in the database are empty)
    assert len(FILES) == 176
    assert len({rel(p).split("/")[0] for p in FILES}) == 74


@pytest.mark.parametrize("path", FILES, ids=rel)
def test_every_real_descriptor_parses(path) -> None:
    d = parse_descriptor(path.read_bytes())
    assert d.fields
    assert not d.warnings
    for r in d.reports.values():
        assert r.byte_length >= 1
        for f in r.fields:
            assert f.bit_offset + f.bit_length <= 8 * r.byte_length


@pytest.mark.parametrize("path", [p for p in FILES if rel(p) in listings()], ids=rel)
def test_fields_agree_with_hidrd_listing(path) -> None:
    """Every main item, as an independent decoder (hidrd-convert) lists it: kind, report id,
    size, count, flags, logical range, unit exponent, explicit usages, and the bit offsets
    summed from its sizes (counting the report-id byte)."""
    d = parse_descriptor(path.read_bytes())
    listed = listed_mains(listings()[rel(path)])
    mine = list(d.fields)
    assert len(listed) == len(mine)
    uses_ids = any(m.report_id for m in listed)
    running: dict[tuple[str, int], int] = {}
    for a, b in zip(listed, mine):
        where = f"listing line {a.line}"
        assert (a.kind, a.report_id, a.size, a.count, a.flags) == (b.kind, b.report_id, b.bit_size, b.count, b.flags), where
        assert a.logical_min == b.logical_min, where
        # hidrd prints the maximum as signed; we read "25 FF" after a minimum of 0 as 255
        assert a.logical_max == b.logical_max or (a.logical_max < b.logical_min and b.logical_max - a.logical_max in (1 << 8, 1 << 16, 1 << 32)), where
        nib = a.unit_exponent_nibble
        assert (nib - 16 if 8 <= nib <= 15 else nib) == b.unit_exponent, where
        if b.is_variable and a.usages and not a.ranges:
            assert [u & 0xFFFF for u in b.usages[: len(a.usages)]] == a.usages[: b.count], where
        key = (a.kind, a.report_id)
        start = running.get(key, 8 if uses_ids else 0)
        assert b.bit_offset == start, where
        running[key] = start + a.size * a.count


def test_pen_descriptors_found() -> None:
    with_pen = [p for p in FILES if layouts_from_descriptor(parse_descriptor(p.read_bytes()))]
    assert len(with_pen) >= 110
    assert len({rel(p).split("/")[0] for p in with_pen}) >= 60


def test_known_layout_xppen_deco_l() -> None:
    p = next(p for p in FILES if "XP-Pen Deco L/" in rel(p) and "0935.000A" in p.name)
    d = parse_descriptor(p.read_bytes())
    rep = d.input_report(2)
    assert rep.byte_length == 10
    (fx, ix), = rep.find(GD_X)
    (fy, iy), = rep.find(GD_Y)
    (fp, ip), = rep.find(DIG_TIP_PRESSURE)
    assert (fx.element_offset(ix), fx.bit_size, fx.logical_max) == (16, 16, 50800)
    assert (fy.element_offset(iy), fy.logical_max) == (32, 30480)
    assert (fp.element_offset(ip), fp.bit_size, fp.logical_max) == (48, 13, 8191)
    assert fx.unit == 0x13 and fx.unit_exponent == -3 and fx.physical_max == 10000  # inch, 10 inch wide
    assert usage_name(GD_X) == "X"


# -- item grammar --------------------------------------------------------------------------------
def _desc(*hexes: str) -> bytes:
    return bytes.fromhex("".join(hexes).replace(" ", ""))


PEN = (
    "05 0d 09 02 a1 01 85 07 09 20 a1 00"  # digitizer / pen / report 7 / stylus
    " 09 42 09 32 15 00 25 01 75 01 95 02 81 02"  # tip, in range: 2 bits
    " 95 06 81 03"  # 6 bits padding
    " 05 01 09 30 26 ff 7f 75 10 95 01 81 02"  # X 0..32767
    " c0 c0"
)


def test_report_id_counts_in_bit_offsets() -> None:
    d = parse_descriptor(_desc(PEN))
    rep = d.input_report(7)
    assert d.uses_report_ids and rep.byte_length == 4
    offs = [(f.bit_offset, f.bit_size, f.count, f.is_constant) for f in rep.fields]
    assert offs == [(8, 1, 2, False), (10, 1, 6, True), (16, 16, 1, False)]
    assert rep.fields[2].extract(bytes([7, 0, 0x34, 0x12])) == 0x1234


def test_push_pop_restore_globals() -> None:
    d = parse_descriptor(_desc("05 01 09 02 a1 01 75 08 95 01 15 81 25 7f a4 75 10 26 ff 0f 09 30 81 02 b4 09 31 81 06 c0"))
    a, b = d.fields
    assert (a.bit_size, a.logical_min, a.logical_max) == (16, -127, 4095)
    assert (b.bit_size, b.logical_min, b.logical_max, b.bit_offset, b.is_relative) == (8, -127, 127, 16, True)
    assert b.signed and b.extract(bytes([0, 0, 0xFF])) == -1


def test_extended_usage_and_usage_ranges_and_arrays() -> None:
    d = parse_descriptor(_desc("05 09 a1 01 0b 30 00 01 00 19 01 29 03 15 00 25 01 75 01 95 04 81 02 19 01 29 05 25 05 75 04 95 01 81 00 c0"))
    var, arr = d.fields
    assert var.usages == (GD_X, 0x90001, 0x90002, 0x90003)
    assert arr.is_array and arr.usages == tuple(range(0x90001, 0x90006))


def test_unit_exponent_nibble_and_signed_forms() -> None:
    nib = parse_descriptor(_desc("05 01 09 30 55 0d 65 11 75 08 95 01 81 02"))
    wide = parse_descriptor(_desc("05 01 09 30 56 fd ff 65 11 75 08 95 01 81 02"))
    assert nib.fields[0].unit_exponent == -3 == wide.fields[0].unit_exponent
    assert nib.fields[0].unit == 0x11


def test_long_items_are_skipped_and_listed() -> None:
    d = parse_descriptor(_desc("fe 02 10 aa bb", "05 01 09 30 75 08 95 01 81 02"))
    assert d.items[0].kind == "long" and d.items[0].data == b"\xaa\xbb" and d.items[0].length == 5
    assert d.fields[0].bit_offset == 0
    assert any("long item" in w for w in d.warnings)


def test_physical_range_defaults_to_logical() -> None:
    d = parse_descriptor(_desc("05 01 09 30 15 00 26 e8 03 75 10 95 01 81 02"))
    assert (d.fields[0].physical_min, d.fields[0].physical_max) == (0, 1000)


@pytest.mark.parametrize(
    "data, offset, words",
    [
        (_desc("05 01 09"), 2, "truncated"),
        (_desc("05 01 26 ff"), 2, "truncated"),
        (_desc("fe 05 00 01"), 0, "long item truncated"),
        (_desc("b4"), 0, "Pop without"),
        (_desc("c0"), 0, "End Collection without"),
        (_desc("85 00"), 0, "Report ID 0"),
        (_desc("05 01 29 05"), 2, "Usage Maximum without"),
        (_desc("05 09 19 05 29 01"), 4, "below Usage Minimum"),
        (_desc("75 20 97 ff ff ff 00 81 02"), 7, "longer than"),
        (b"", 0, "empty"),
    ],
)
def test_malformed_descriptors_raise_with_offset(data: bytes, offset: int, words: str) -> None:
    with pytest.raises(DescriptorError) as ei:
        parse_descriptor(data)
    assert ei.value.offset == offset
    assert words in str(ei.value)
    assert isinstance(ei.value, HidError) and isinstance(ei.value, CaptureError)


def test_every_truncation_of_a_real_descriptor_is_handled() -> None:
    data = next(p for p in FILES if "Intuos Pro S" in rel(p)).read_bytes()
    for n in range(1, len(data)):
        try:
            parse_descriptor(data[:n])
        except DescriptorError as exc:
            assert exc.offset is not None and 0 <= exc.offset < n


def test_not_bytes() -> None:
    with pytest.raises(DescriptorError):
        parse_descriptor("05 01")  # type: ignore[arg-type]


def test_iter_items_names() -> None:
    names = [it.name for it in iter_items(_desc(PEN))][:6]
    assert names == ["Usage Page", "Usage", "Collection", "Report ID", "Usage", "Collection"]
