"""Pure serial parsers: framing, resync, counts, query replies, real Protocol IV bytes, fuzzing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE, FLAG_VALID, SAMPLE_DTYPE
from capture.serial import isdv4, lines, wacom4
from capture.serial.sim import uart_resample
from capture.serial.framing import PacketParser

FIXTURES = Path(__file__).parent / "fixtures" / "serial"
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def xxd_bytes(path: Path) -> bytes:
    """Bytes of an ``xxd -p``-style or grouped hex dump (whitespace ignored)."""
    return bytes.fromhex("".join(path.read_text().split()))


def feed_all(parser: PacketParser, pieces: list[bytes]) -> tuple[np.ndarray, np.ndarray, list]:
    samples, offsets, replies = [], [], []
    for p in pieces:
        r = parser.feed(p)
        samples.append(r.samples)
        offsets.append(r.offsets)
        replies += r.replies
    parser.flush()
    return np.concatenate(samples), np.concatenate(offsets), replies


def split(data: bytes, cuts: list[int]) -> list[bytes]:
    cuts = sorted({c % (len(data) + 1) for c in cuts})
    out, last = [], 0
    for c in cuts + [len(data)]:
        out.append(data[last:c])
        last = c
    return out


# -- Protocol IV: the real bytes --------------------------------------------------------
def test_real_artz2_bytes_decode_as_the_notes_say() -> None:
    raw = xxd_bytes(FIXTURES / "wacom_iv_artz2_raw_xxd.txt")
    assert len(raw) == 32
    p = wacom4.Wacom4Parser(model=wacom4.model_from_reply("~#UD-0608-R00 V1.4-3"))
    r = p.feed(raw)
    p.flush()
    s = r.samples
    assert s["x"].tolist() == [6585, 6577, 6570, 6562]
    assert s["y"].tolist() == [2974, 2971, 2971, 2972]
    assert s["pressure"].tolist() == [0, 0, 0, 0]  # hovering
    assert np.all(s["flags"] == FLAG_IN_RANGE | FLAG_VALID)  # in proximity, tip up
    assert r.offsets.tolist() == [0, 7, 14, 21]
    assert p.counts.packets == 4 and p.counts.truncated == 1 and p.counts.truncated_bytes == 4
    assert p.counts.garbage_bytes == 0 and p.counts.bad_packets == 0
    # stylus bit and proximity bit as the notes say, read straight off the bytes
    assert all(raw[k] & 0x40 and raw[k] & 0x20 for k in (0, 7, 14, 21))


@pytest.mark.parametrize("extra", [0, 1, 2])
def test_real_artz2_pressure_zero_whatever_the_pressure_bits(extra: int) -> None:
    raw = xxd_bytes(FIXTURES / "wacom_iv_artz2_raw_xxd.txt")
    model = wacom4.Model("UD", "x", (1, 4), extra, 4, True, "")
    s = wacom4.Wacom4Parser(model=model).feed(raw).samples
    assert np.all(s["pressure"] == 0)


def test_model_query_sets_pressure_bits() -> None:
    assert wacom4.model_from_reply("~#UD-1212-R00 V1.2-1").extra_z_bits == 0
    assert wacom4.model_from_reply("~#UD-1212-R00 V1.4-3").extra_z_bits == 1
    assert wacom4.model_from_reply("~#KT-0405-R00 V1.1-0").extra_z_bits == 1
    g = wacom4.model_from_reply("~#ET-0405-A00 V1.0-0")
    assert (g.extra_z_bits, g.eraser_mask, g.pressure_max) == (2, 0x08, 511)
    assert wacom4.model_from_reply("~#PL-550-R00 V2.0").extra_z_bits == 2
    junk = wacom4.model_from_reply("\x00\x7f~~#")
    assert not junk.known and junk.extra_z_bits == 1
    assert wacom4.model_from_reply("~#UD-1212-R00 V1.4-3").version == (1, 4)


@pytest.mark.parametrize("extra", [0, 1, 2])
def test_wacom4_round_trip_every_field(extra: int) -> None:
    zmax = (1 << (7 + extra)) - 1
    p = wacom4.Wacom4Parser(model=wacom4.Model("XX", "x", (1, 0), extra, 4, True, ""))
    rng = np.random.default_rng(extra)
    data, want = b"", []
    for _ in range(200):
        x, y, z, b = (int(v) for v in (rng.integers(0, 65536), rng.integers(0, 65536), rng.integers(0, zmax + 1), rng.integers(0, 16)))
        data += wacom4.encode_packet(x, y, z, buttons=b, extra_z_bits=extra)
        want.append((x, y, z, b))
    s = p.feed(data).samples
    got = list(zip(s["x"].astype(int), s["y"].astype(int), np.round(s["pressure"] * zmax).astype(int), s["buttons"].astype(int)))
    assert got == want
    assert np.all((s["flags"] & FLAG_CONTACT > 0) == (np.array([w[3] for w in want]) & 1 > 0))
    assert np.all((s["flags"] & FLAG_ERASER > 0) == (np.array([w[3] for w in want]) & 4 > 0))


def test_wacom4_replies_between_packets_and_cursor() -> None:
    p = wacom4.Wacom4Parser()
    data = b"~#UD-1212-R00 V1.2-1\r" + wacom4.encode_packet(100, 200, 0, stylus=False, buttons=3, extra_z_bits=0)
    data += b"~C15240,15240\r~RE202C900,002,02,2540,2540\r" + wacom4.encode_packet(20000, 10, 0, extra_z_bits=0)
    r = p.feed(data)
    assert [t for _, t in r.replies] == ["~#UD-1212-R00 V1.2-1", "~C15240,15240", "~RE202C900,002,02,2540,2540"]
    assert p.model.extra_z_bits == 0 and p.max_xy == (15240, 15240) and p.resolution == (2540, 2540)
    assert r.samples.shape[0] == 1 and np.isnan(r.samples["pressure"][0])  # the cursor has no pressure
    assert p.counts.bad_packets == 1  # x 20000 beyond the ~C maximum


# -- ISDV4 ----------------------------------------------------------------------------------
def test_isdv4_query_round_trip_and_plausible() -> None:
    q = isdv4.QueryReply(0, 26202, 16325, 1023, 60, 60, 0x0E10)
    assert isdv4.parse_query_reply(isdv4.encode_query_reply(q)) == q
    assert q.plausible


def test_isdv4_wrong_baud_query_is_nonsense() -> None:
    # the values libwacom issue 318 reports for a query read at the wrong rate
    bad = isdv4.QueryReply(0, 512, 61440, 0, 0, 0, 0)
    assert not bad.plausible
    assert any("pressure" in m for m in bad.problems()) and any("1000" in m for m in bad.problems())
    # and a real reply sent at 38400 and read at 19200 does not survive as a plausible one
    good = isdv4.encode_query_reply(isdv4.QueryReply(0, 26202, 16325, 1023, 0, 0, 0x0E10))
    for tx, rx in ((38400, 19200), (19200, 38400)):
        p = isdv4.ISDV4Parser()
        replies = [r for _, r in p.feed(uart_resample(good, tx, rx)).replies]
        assert not any(isinstance(r, isdv4.QueryReply) and r.plausible for r in replies)


def test_isdv4_pen_packets_and_limits() -> None:
    q = isdv4.QueryReply(0, 26202, 16325, 1023, 127, 127, 1)
    p = isdv4.ISDV4Parser(query=q)
    data = isdv4.encode_pen(1000, 2000, 1023, tip=True, side=True, tilt_x=64, tilt_y=0)
    data += isdv4.encode_pen(5, 6, 0, eraser=True, proximity=True)
    data += isdv4.encode_pen(7, 8, 0, proximity=False)
    data += isdv4.encode_pen(26203, 0, 0)  # beyond x max
    s = p.feed(data).samples
    assert s["x"].tolist() == [1000, 5, 7] and s["y"].tolist() == [2000, 6, 8]
    assert s["pressure"][0] == 1.0 and s["buttons"].tolist() == [3, 0, 0]
    assert s["flags"].tolist() == [FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT, FLAG_VALID | FLAG_IN_RANGE | FLAG_ERASER, 0]
    assert s["tilt_x"][0] == 0.0 and s["tilt_y"][0] == -64.0
    assert p.counts.bad_packets == 1


def test_isdv4_resync_counts() -> None:
    p = isdv4.ISDV4Parser()
    pen = isdv4.encode_pen(1234, 4321, 10)
    data = b"\x01\x02\x03" + pen[:4] + pen + pen[1:] + pen
    s, off, _ = feed_all(p, [data])
    assert s["x"].tolist() == [1234, 1234]
    assert off.tolist() == [7, 7 + 9 + 8]
    c = p.counts
    assert (c.garbage_bytes, c.truncated, c.truncated_bytes, c.packets) == (3 + 8, 1, 4, 2)


def test_isdv4_touch_reported_or_ignored() -> None:
    tq = isdv4.TouchQueryReply(1, 10, 1, 4095, 4095, 10, 5)
    q = isdv4.QueryReply(0, 26202, 16325, 1023, 0, 0, 1)
    data = isdv4.encode_touch_query_reply(tq) + isdv4.encode_touch(2048, 1024, True, length=7) + isdv4.encode_pen(1, 2, 3)
    off = isdv4.ISDV4Parser(query=q)
    assert off.feed(data).samples.shape[0] == 1 and off.counts.ignored == 1
    on = isdv4.ISDV4Parser(touch=True, query=q)
    r = on.feed(data)
    assert isinstance(r.replies[0][1], isdv4.TouchQueryReply) and on.touch_query == tq
    t = r.samples[0]
    assert t["buttons"] == isdv4.TOUCH_SAMPLE_BUTTON | 1 and np.isnan(t["pressure"])
    assert t["x"] == pytest.approx(2048 * 26202 / 4095) and t["y"] == pytest.approx(1024 * 16325 / 4095)


def test_uart_resample_identity_and_mangling() -> None:
    data = bytes(range(256))
    assert uart_resample(data, 9600, 9600) == data
    assert uart_resample(b"*", 19200, 38400) != b"*"


# -- line protocol -------------------------------------------------------------------------
def test_header_round_trip_and_errors() -> None:
    text = "#perftime-lines 1 fields=t,x,y,z,p,b units=mm clock=us wrap=4294967296 x=0:200 y=-5:150 z=0:1 p=0:1023 rate=250 name=imu_stick check=xor future=1"
    cfg = lines.parse_header(text)
    assert cfg.fields == ("t", "x", "y", "z", "p", "b") and cfg.tick == 1e-6 and cfg.wrap == 2**32 and cfg.dims == 3
    assert cfg.ranges["y"] == (-5.0, 150.0) and cfg.rate == 250 and cfg.name == "imu stick" and cfg.check
    assert cfg.extra == {"future": "1"}
    assert lines.parse_header(cfg.header_line()) == cfg
    for bad in ("#perftime-lines 2", "#perftime-lines 1 fields=x,y", "#perftime-lines 1 units=furlongs", "#perftime-lines 1 x=5:1", "#perftime-lines 1 clock=0", "#perftime-lines 1 junk"):
        with pytest.raises(lines.HeaderError):
            lines.parse_header(bad)


def test_lines_samples_checksums_and_bad_lines() -> None:
    cfg = lines.parse_header("#perftime-lines 1 fields=t,x,y,p,b units=mm clock=ms x=0:200 y=0:150 p=0:1000")
    p = lines.LineParser()
    text = "\r\n".join(
        [
            "10,1,2,3,1",  # before the header: dropped
            "# booting",
            cfg.header_line(),
            "20,10.5,20.25,500,1",
            lines.with_checksum("30,11,21,1000,0"),
            "40,11,21,1000,0*00",  # wrong checksum
            "50,11,21",  # too few values
            "60,abc,1,1,1",
            "70,999,1,1,1",  # x out of range
            "\x80\x81",
            "80,12,22,0,2",
        ]
    ) + "\n"
    s, off, replies = feed_all(p, [text.encode("latin-1")])
    assert s["device_t"].tolist() == pytest.approx([0.02, 0.03, 0.08])
    assert s["x"].tolist() == [10.5, 11, 12] and s["pressure"].tolist() == pytest.approx([0.5, 1.0, 0.0])
    assert s["flags"].tolist() == [FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT, FLAG_VALID | FLAG_IN_RANGE, FLAG_VALID | FLAG_IN_RANGE]
    c = p.counts.as_dict()
    assert c["before_header"] == 1 and c["comments"] == 1 and c["checksum_errors"] == 1 and c["out_of_range"] == 1
    assert c["bad_lines"] == 3 and c["bad_packets"] == 5
    assert isinstance(replies[0][1], lines.LineConfig)
    assert off[0] == text.encode("latin-1").index(b"20,")


def test_lines_wrap_and_reset() -> None:
    cfg = lines.LineConfig(fields=("t", "x", "y"), tick=1e-6, wrap=1000)
    p = lines.LineParser(cfg)
    s = p.feed(b"990,0,0\n10,0,0\n500,0,0\n20,0,0\n").samples
    assert s["device_t"].tolist() == pytest.approx([990e-6, 1010e-6, 1500e-6, 20e-6])
    assert p.counts.extra["clock_wraps"] == 1 and p.counts.extra["clock_resets"] == 1


def test_lines_required_checksum_and_overlong() -> None:
    p = lines.LineParser(lines.LineConfig(fields=("t", "x", "y"), check=True))
    s = p.feed(b"1,2,3\n" + b"9" * 1000 + b"\n" + lines.with_checksum("2,3,4").encode() + b"\n").samples
    assert s.shape[0] == 1 and s["t"].dtype == np.float64
    assert p.counts.extra["checksum_errors"] == 1 and p.counts.extra["overlong_lines"] == 1


# -- fuzzing: every parser, random bytes in random pieces ------------------------------------
def _parsers() -> list[PacketParser]:
    q = isdv4.QueryReply(0, 26202, 16325, 1023, 127, 127, 1)
    return [
        isdv4.ISDV4Parser(),
        isdv4.ISDV4Parser(touch=True, query=q),
        wacom4.Wacom4Parser(),
        lines.LineParser(),
        lines.LineParser(lines.LineConfig(fields=("t", "x", "y", "z", "p", "b"), wrap=1 << 16, ranges={"x": (0, 10)})),
    ]


def _valid_prefix_stream() -> st.SearchStrategy[bytes]:
    pieces = st.one_of(
        st.binary(max_size=40),
        st.builds(lambda x, y, p: isdv4.encode_pen(x, y, p, tip=True), st.integers(0, 65535), st.integers(0, 65535), st.integers(0, 1023)),
        st.builds(lambda x, y: wacom4.encode_packet(x, y, 10), st.integers(0, 65535), st.integers(0, 65535)),
        st.sampled_from([b"~#UD-1212-R00 V1.2-1\r", b"~C100,100\r", b"#perftime-lines 1 fields=t,x,y\n", b"1,2,3\n", b"5,1e400,2\n", b"3,nan,2*00\n"]),
        st.builds(lambda q: isdv4.encode_query_reply(q), st.builds(isdv4.QueryReply, st.integers(0, 63), st.integers(0, 65535), st.integers(0, 65535), st.integers(0, 1023), st.integers(0, 127), st.integers(0, 127), st.integers(0, 16383))),
    )
    return st.lists(pieces, max_size=30).map(b"".join)


@FUZZ
@given(data=_valid_prefix_stream(), cuts=st.lists(st.integers(0, 10_000), max_size=12))
def test_fuzz_parsers_never_crash_and_ignore_chunking(data: bytes, cuts: list[int]) -> None:
    for whole, pieces in zip(_parsers(), _parsers()):
        s1, o1, r1 = feed_all(whole, [data])
        s2, o2, r2 = feed_all(pieces, split(data, cuts))
        assert s1.dtype == SAMPLE_DTYPE
        assert s1.shape == s2.shape and s1.tobytes() == s2.tobytes()  # NaN-safe exact equality
        np.testing.assert_array_equal(o1, o2)
        assert whole.counts == pieces.counts
        assert whole.counts.bytes == len(data)
        assert whole.pending == 0
        assert np.all((o1 >= 0) & (o1 < max(len(data), 1)))
        assert np.all(np.diff(o1) > 0)
        valid = s1["flags"] & FLAG_VALID > 0
        assert np.all(np.isfinite(s1["x"][valid])) and np.all(np.isfinite(s1["y"][valid]))
        p = s1["pressure"]
        assert np.all(np.isnan(p) | ((p >= 0) & (p <= 1)))


@FUZZ
@given(st.binary(min_size=11, max_size=11))
def test_fuzz_query_reply_only_its_own_error(packet: bytes) -> None:
    try:
        reply = isdv4.parse_query_reply(packet)
    except ValueError:
        return
    reply.problems() if isinstance(reply, isdv4.QueryReply) else reply.packet_length


@FUZZ
@given(st.text(max_size=120))
def test_fuzz_header_and_model_only_their_own_errors(text: str) -> None:
    try:
        lines.parse_header("#perftime-lines 1 " + text)
    except lines.HeaderError:
        pass
    wacom4.model_from_reply(text)
    wacom4.parse_coordinates_reply(text)
    wacom4.parse_configuration_reply(text)
