"""The replay: device (pacing, speed, gap shortening) and a recorder killed mid-take."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from capture import open_device
from capture.errors import CaptureError
from capture.info import DeviceInfo
from capture.samples import make_samples
from replay import Recorder, read_recording, write_performance_csv


def record_fast(url, path):
    with open_device(url) as dev, Recorder(path, dev.info, clock=dev.clock) as rec:
        while not dev.ended:
            rec.write(dev.read())
    return read_recording(path).samples


def test_replay_pacing_matches_the_recorded_times(tmp_path):
    p = tmp_path / "take.perf"
    src = record_fast("sim://wave?rate=200&duration=1.5&jitter=0.3&seed=4&realtime=0", p)
    speed = 2.0
    with open_device(f"replay://{p}?speed={speed}") as dev:
        sched = dev.scheduled_times
        t_open = sched[0]
        np.testing.assert_allclose(sched - t_open, (src["t"] - src["t"][0]) / speed, rtol=0, atol=1e-9)
        lateness = []
        got = []
        start = dev.clock.now()
        while not dev.ended:
            b = dev.read()
            now = dev.clock.now()
            if b.shape[0]:
                assert (b["t"] <= now).all(), "a sample was handed out before its time"
                lateness.append(now - b["t"])
                got.append(b)
            time.sleep(0.0005)
        wall = dev.clock.now() - start
    late = np.concatenate(lateness)
    out = np.concatenate(got)
    assert out.shape == src.shape
    np.testing.assert_array_equal(out["x"], src["x"])
    np.testing.assert_array_equal(out["t"], sched)
    expected_wall = (src["t"][-1] - src["t"][0]) / speed
    # tolerant: a shared, noisy machine may oversleep, but never run early
    assert wall >= expected_wall - 0.01
    # loose upper bounds: under load the scheduler may be late, and a timing test must not flake;
    # the exact schedule and "never early" above are the real checks
    assert wall < expected_wall + 1.5
    assert np.median(late) < 0.05
    assert np.percentile(late, 95) < 0.25
    assert dev.info.nominal_rate == pytest.approx(400.0)
    assert dev.info.extra["playback_speed"] == pytest.approx(2.0)


def test_max_gap_shortens_idle_gaps(tmp_path):
    t = np.array([0.0, 0.01, 0.02, 5.02, 5.03, 9.0])
    p = tmp_path / "gappy.csv"
    write_performance_csv(p, make_samples(t, np.arange(6.0), np.zeros(6)))
    with open_device(f"replay://{p}?realtime=0&max_gap=0.1&speed=0.5") as dev:
        s = dev.read()
    np.testing.assert_allclose(s["t"], np.array([0.0, 0.01, 0.02, 0.12, 0.13, 0.23]) / 0.5, atol=1e-12)
    assert dev.info.scheme == "replay" and dev.info.extra["source_device"]["scheme"] == "csv"


def test_replay_of_a_bad_file_is_a_capture_error_naming_it(tmp_path):
    p = tmp_path / "junk.perf"
    p.write_bytes(b"hello")
    with pytest.raises(CaptureError, match="junk.perf"):
        open_device(f"replay://{p}")


def test_replay_of_a_cut_off_recording_plays_what_is_there(tmp_path):
    p = tmp_path / "c.perf"
    with Recorder(p, DeviceInfo(scheme="sim", name="x"), flush_interval=0.0) as rec:
        rec.write(make_samples(np.arange(10) * 0.01, np.arange(10.0), np.zeros(10)))
    p.write_bytes(p.read_bytes()[:-10])
    with open_device(f"replay://{p}?realtime=0") as dev:
        assert dev.read().shape[0] == 10
        assert "cut off" in dev.info.extra["source_truncated"]


def _wait_for_samples(path: Path, n: int, proc: subprocess.Popen, timeout: float = 60.0) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        if path.exists():
            try:
                got = read_recording(path).samples.shape[0]
            except Exception:
                got = 0
            if got >= n:
                return got
        time.sleep(0.02)
    raise AssertionError(f"recorder did not reach {n} samples in {timeout} s")


def _perftime(*args: str, **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "perftime", *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, **kw)


SEED_URL = "sim://figure8?rate=2000&duration=0&seed=11&jitter=0.1&pen=updown"


def test_recorder_killed_with_sigkill_leaves_a_readable_file(tmp_path):
    out = tmp_path / "killed.perf"
    proc = _perftime("record", SEED_URL, "-o", str(out), "--quiet")
    try:
        seen = _wait_for_samples(out, 1500, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    rec = read_recording(out)
    assert rec.truncated and not rec.complete and "cut off" in rec.problem
    n = rec.samples.shape[0]
    assert n >= seen  # everything seen on disk before the kill is still there
    # and it is exactly the stream the simulation produces, up to that point
    with open_device(SEED_URL.replace("duration=0", "duration=100") + "&realtime=0") as dev:
        parts = []
        while sum(p.shape[0] for p in parts) < n:
            parts.append(dev.read())
    ref = np.concatenate(parts)[:n]
    for f in ("x", "y", "pressure", "buttons", "flags"):
        np.testing.assert_array_equal(rec.samples[f], ref[f], err_msg=f)
    np.testing.assert_allclose(np.diff(rec.samples["t"]), np.diff(ref["t"]), atol=1e-9)


def test_ctrl_c_stops_a_recording_cleanly(tmp_path):
    out = tmp_path / "int.perf"
    proc = _perftime("record", SEED_URL, "-o", str(out), "--quiet")
    try:
        _wait_for_samples(out, 500, proc)
        os.kill(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err.decode()
    rec = read_recording(out)
    assert rec.complete and rec.end["reason"] == "interrupted"
    assert rec.end["samples"] == rec.samples.shape[0]
    assert b"recorded" in err and b"[interrupted]" in err


def test_convert_reads_a_real_hid_recorder_capture(tmp_path):
    """`perftime convert` turns a hid-recorder capture (the real PenPartner one) into a recording."""
    from pathlib import Path

    from perftime.cli import main
    from replay.load import load_performance

    cap = Path(__file__).parent / "fixtures" / "tablets" / "captures" / "wacom-penpartner.hidrecord.txt"
    out = tmp_path / "pp.perf"
    assert main(["convert", str(cap), str(out)]) == 0
    s, meta = load_performance(out)
    assert meta["device"]["scheme"] == "hid" and meta["device"]["has_pressure"]
    assert s.shape[0] > 700 and 0 <= s["pressure"].min() and s["pressure"].max() <= 1
    gaps = np.diff(s["t"])
    assert gaps.max() > 4.0  # the one long out-of-range gap
