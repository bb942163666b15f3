"""The native recording format: round trips, cut-off files, corrupt input, CSV, load_performance."""

from __future__ import annotations

import json
import os
import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from capture import open_device
from capture.info import DeviceInfo
from capture.samples import SAMPLE_DTYPE, make_samples
from replay import (
    Recorder,
    ReplayError,
    convert,
    load_performance,
    make_header,
    read_performance_csv,
    read_recording,
    write_performance_csv,
    write_recording,
)
from replay.native import MAGIC, encode_chunk, encode_preamble

SIM = "sim://figure8?rate=1000&duration=3&jitter=0.2&noise=0.7&pen=updown&dropout=0.01&burst=3&seed=9&realtime=0&batch=333"


def record(url, path, **kw):
    with open_device(url) as dev, Recorder(path, dev.info, clock=dev.clock, **kw) as rec:
        while not dev.ended:
            rec.write(dev.read())
    return rec


def sim_samples(url=SIM):
    with open_device(url) as dev:
        parts = []
        while not dev.ended:
            parts.append(dev.read())
    return np.concatenate(parts)


def test_sim_record_replay_convert_round_trip_is_exact(tmp_path):
    a = tmp_path / "a.perf"
    record(SIM, a, playback_speed=0.5, scene="scenes/ball.gltf", target="ball", viewport=[800, 600])
    ra = read_recording(a)
    ref = sim_samples()
    assert ra.complete and not ra.truncated and ra.problem is None
    assert ra.samples.tobytes() == ref.tobytes()
    assert ra.header["device"]["url"] == SIM and ra.header["playback_speed"] == 0.5
    assert ra.header["scene"] == "scenes/ball.gltf" and ra.header["viewport"] == [800, 600]
    # replay (as fast as possible, recorded times) -> record again
    b = tmp_path / "b.perf"
    record(f"replay://{a}?realtime=0&batch=100", b)
    rb = read_recording(b)
    assert rb.samples.tobytes() == ref.tobytes()
    # native -> CSV -> native
    c, d = tmp_path / "c.csv", tmp_path / "d.perf"
    convert(b, c)
    convert(c, d)
    rd = read_recording(d)
    for name in SAMPLE_DTYPE.names:
        np.testing.assert_array_equal(rd.samples[name], ref[name], err_msg=name)
    assert np.abs(rd.samples["t"] - ref["t"]).max() < 1e-6  # to the microsecond (in fact exact)
    assert rd.header["device"] == rb.header["device"]
    # and the CSV reads as a performance with every field
    s = read_performance_csv(c)
    assert s.tobytes() == ref.tobytes()


def test_cut_off_file_reads_up_to_its_last_complete_chunk(tmp_path):
    p = tmp_path / "take.perf"
    rec = record(SIM, p, flush_interval=0.0)  # one chunk per write
    full = read_recording(p).samples
    data = p.read_bytes()
    cut_dir = tmp_path / "cuts"
    cut_dir.mkdir()
    rng = np.random.default_rng(0)
    hdr_size = data.index(b"SMPL")
    for cut in sorted(set(rng.integers(hdr_size, len(data), 60).tolist()) | {hdr_size, len(data) - 1}):
        q = cut_dir / f"{cut}.perf"
        q.write_bytes(data[:cut])
        r = read_recording(q)
        assert r.truncated and not r.complete and r.problem
        n = r.samples.shape[0]
        assert r.samples.tobytes() == full[:n].tobytes()
        # every chunk that ends before the cut is read: at most one write's worth (333 samples) is lost
        assert n >= full.shape[0] - (len(data) - cut) // SAMPLE_DTYPE.itemsize - 333
    assert rec.samples == full.shape[0]


@settings(max_examples=30, deadline=None)
@given(st.binary(min_size=1, max_size=64), st.integers(0, 10**6))
def test_garbage_after_the_last_chunk_is_reported_not_fatal(tmp_path_factory, junk, where):
    p = tmp_path_factory.mktemp("g") / "g.perf"
    s = make_samples(np.arange(10) * 0.01, np.arange(10.0), np.zeros(10))
    header = make_header(DeviceInfo(scheme="sim", name="x").to_dict())
    data = encode_preamble(header) + encode_chunk(b"SMPL", s.tobytes())
    p.write_bytes(data + junk)
    r = read_recording(p)
    assert r.samples.tobytes() == s.tobytes() and r.truncated


def test_damaged_middle_chunk_stops_reading_there(tmp_path):
    s = make_samples(np.arange(20) * 0.01, np.arange(20.0), np.zeros(20))
    header = make_header(DeviceInfo(scheme="sim", name="x").to_dict())
    c1, c2 = encode_chunk(b"SMPL", s[:10].tobytes()), encode_chunk(b"SMPL", s[10:].tobytes())
    pre = encode_preamble(header)
    bad = bytearray(pre + c1 + c2)
    bad[len(pre) + len(c1) + 20] ^= 0xFF
    p = tmp_path / "bad.perf"
    p.write_bytes(bytes(bad))
    r = read_recording(p)
    assert r.samples.shape[0] == 10 and "checksum" in r.problem


def test_unknown_chunks_and_notes(tmp_path):
    s = make_samples(np.arange(3) * 0.01, np.arange(3.0), np.zeros(3))
    header = make_header(DeviceInfo(scheme="sim", name="x").to_dict())
    data = (
        encode_preamble(header)
        + encode_chunk(b"FUTR", b"whatever a later writer adds")
        + encode_chunk(b"NOTE", json.dumps({"event": "hello"}).encode())
        + encode_chunk(b"SMPL", s.tobytes())
        + encode_chunk(b"END ", b'{"samples": 3}')
    )
    p = tmp_path / "u.perf"
    p.write_bytes(data)
    r = read_recording(p)
    assert r.complete and r.samples.shape[0] == 3 and r.notes == [{"event": "hello"}]


def test_older_sample_layouts_are_mapped_by_field_name(tmp_path):
    small = np.dtype([("t", "<f8"), ("x", "<f4"), ("y", "<f4")])
    rec = np.zeros(4, small)
    rec["t"] = [0, 1, 2, 3]
    rec["x"] = [1.5, 2.5, 3.5, 4.5]
    header = make_header(DeviceInfo(scheme="sim", name="x").to_dict())
    header["sample_fields"] = [["t", "<f8"], ["x", "<f4"], ["y", "<f4"]]
    p = tmp_path / "old.perf"
    p.write_bytes(encode_preamble(header) + encode_chunk(b"SMPL", rec.tobytes()) + encode_chunk(b"END ", b"{}"))
    r = read_recording(p)
    assert r.samples["x"].tolist() == [1.5, 2.5, 3.5, 4.5] and np.isnan(r.samples["pressure"]).all()


@pytest.mark.parametrize(
    "content, expect",
    [
        (b"", "empty file"),
        (b"t,x,y\n0,1,2\n", "not a perftime recording"),
        (MAGIC[:5], "cut off inside its preamble"),
        (MAGIC + struct.pack("<HHI", 7, 0, 2) + b"{}" + struct.pack("<I", zlib.crc32(b"{}")), "version 7 is newer"),
        (MAGIC + struct.pack("<HHI", 1, 0, 100) + b"{}", "cut off inside its header"),
        (MAGIC + struct.pack("<HHI", 1, 0, 2) + b"{}" + b"\0\0\0\0", "fails its checksum"),
        (MAGIC + struct.pack("<HHI", 1, 0, 2) + b"[]" + struct.pack("<I", zlib.crc32(b"[]")), "does not declare format"),
    ],
)
def test_bad_recordings_give_clear_errors(tmp_path, content, expect):
    p = tmp_path / "bad.perf"
    p.write_bytes(content)
    with pytest.raises(ReplayError, match=expect) as ei:
        read_recording(p)
    assert str(p) in str(ei.value)
    with pytest.raises(ReplayError):
        load_performance(p)


def test_missing_and_directory(tmp_path):
    with pytest.raises(ReplayError, match="no such recording"):
        read_recording(tmp_path / "nope.perf")
    with pytest.raises(ReplayError, match="directory"):
        read_recording(tmp_path)


def test_recorder_refuses_to_overwrite(tmp_path):
    p = tmp_path / "x.perf"
    p.write_bytes(b"precious")
    info = DeviceInfo(scheme="sim", name="x")
    with pytest.raises(ReplayError, match="exists; refusing"):
        Recorder(p, info)
    assert p.read_bytes() == b"precious"
    with Recorder(p, info, overwrite=True):
        pass
    assert read_recording(p).complete


def test_recorder_rejects_backwards_time_and_bad_dtype(tmp_path):
    info = DeviceInfo(scheme="sim", name="x")
    with Recorder(tmp_path / "x.perf", info) as rec:
        rec.write(make_samples([1.0, 2.0], [0, 0], [0, 0]))
        with pytest.raises(ReplayError, match="backwards"):
            rec.write(make_samples([1.5], [0], [0]))
        with pytest.raises(ReplayError, match="dtype"):
            rec.write(np.zeros(3))
    assert read_recording(tmp_path / "x.perf").samples.shape[0] == 2


def test_load_performance_applies_the_playback_speed(tmp_path):
    p = tmp_path / "slow.perf"
    record("sim://circle?rate=100&duration=2&realtime=0", p, playback_speed=0.25)
    s, meta = load_performance(p)
    raw = read_recording(p).samples
    assert meta["format"] == "perftime-recording" and meta["playback_speed"] == 0.25
    assert meta["complete"] and not meta["truncated"]
    np.testing.assert_array_equal(s["t"], raw["t"] * 0.25)
    np.testing.assert_array_equal(s["x"], raw["x"])
    # the CSV export carries the factor too
    c = tmp_path / "slow.csv"
    convert(p, c)
    s2, meta2 = load_performance(c)
    assert meta2["playback_speed"] == 0.25
    np.testing.assert_array_equal(s2["t"], s["t"])
    # a plain CSV has none
    plain = tmp_path / "plain.csv"
    write_performance_csv(plain, raw)
    s3, meta3 = load_performance(plain)
    assert meta3["playback_speed"] == 1.0 and meta3["format"] == "csv"
    np.testing.assert_array_equal(s3["t"], raw["t"])


def test_load_performance_of_a_cut_off_recording_says_so(tmp_path):
    p = tmp_path / "cut.perf"
    record("sim://circle?rate=100&duration=2&realtime=0", p, flush_interval=0.0)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) - 30])
    s, meta = load_performance(p)
    assert meta["truncated"] and "cut off" in meta["problem"]
    assert s.shape[0] > 100


def test_write_recording_is_atomic_and_refuses_existing(tmp_path):
    p = tmp_path / "w.perf"
    s = make_samples([0.0, 1.0], [1, 2], [3, 4])
    header = make_header(DeviceInfo(scheme="csv", name="w").to_dict())
    write_recording(p, s, header)
    assert read_recording(p).samples.tobytes() == s.tobytes()
    with pytest.raises(ReplayError, match="exists"):
        write_recording(p, s, header)
    assert not [q for q in tmp_path.iterdir() if q.name.startswith(".")]  # no temp files left


def test_convert_refuses_to_overwrite_its_input_or_an_existing_file(tmp_path):
    p = tmp_path / "a.perf"
    record("sim://line?rate=50&duration=1&realtime=0", p)
    before = p.read_bytes()
    with pytest.raises(ReplayError, match="input"):
        convert(p, p, overwrite=True)
    c = tmp_path / "a.csv"
    c.write_text("keep me")
    with pytest.raises(ReplayError, match="exists"):
        convert(p, c)
    assert c.read_text() == "keep me" and p.read_bytes() == before
    with pytest.raises(ReplayError, match="name it .csv or .perf"):
        convert(p, tmp_path / "a.txt")


@pytest.mark.parametrize(
    "text, expect",
    [
        ("t,x\n0,1\n1,2\n", "lacks column"),
        ("t,x,y\n0,1,abc\n1,2,3\n", "holds 'abc'"),
        ("t,x,y,buttons\n0,1,2,1.5\n1,2,3,0\n", "non-negative integer"),
        ("t,x,y,flags\n0,1,,8\n1,2,3,8\n", "flags marking it valid"),
        ("t,x,y\n1,1,2\n0,2,3\n", "backwards"),
        ("", "empty performance CSV"),
    ],
)
def test_csv_bad_input(tmp_path, text, expect):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ReplayError, match=expect):
        read_performance_csv(p)


def test_csv_empty_optional_cells_are_unknown(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("t,x,y,pressure,flags\n0,1,2,,8\n1,,,0.5,0\n")
    s = read_performance_csv(p)
    assert np.isnan(s["pressure"][0]) and np.isnan(s["x"][1]) and s["flags"].tolist() == [8, 0]


def _arbitrary_samples():
    f64 = st.floats(allow_nan=False, allow_infinity=False, width=64)
    opt64 = st.one_of(st.just(float("nan")), f64)
    opt32 = st.one_of(st.just(float("nan")), st.floats(allow_nan=False, allow_infinity=False, width=32))
    row = st.tuples(f64, opt64, f64, f64, opt64, opt32, opt32, opt32, st.integers(0, 2**32 - 1), st.integers(0, 2**16 - 1))
    return st.lists(row, min_size=2, max_size=40)


@settings(max_examples=60, deadline=None)
@given(rows=_arbitrary_samples())
def test_any_samples_survive_native_and_csv_round_trips_bit_for_bit(tmp_path_factory, rows):
    rows = sorted(rows, key=lambda r: r[0])  # times non-decreasing
    s = np.array(rows, dtype=SAMPLE_DTYPE)
    s["flags"] |= 8  # valid: x and y are numbers
    d = tmp_path_factory.mktemp("rt")
    header = make_header(DeviceInfo(scheme="sim", name="x").to_dict())
    write_recording(d / "a.perf", s, header)
    convert(d / "a.perf", d / "a.csv")
    convert(d / "a.csv", d / "b.perf")
    back = read_recording(d / "b.perf").samples
    assert back.tobytes() == s.tobytes()
