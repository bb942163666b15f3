"""The sim: device: determinism, shapes and paths, timing profiles, faults, device clock."""

from __future__ import annotations

import time

import numpy as np
import pytest

from capture import open_device
from capture.sim.device import SHAPES, SimDevice
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID
from _devices import drain


def take(url):
    with open_device(url) as dev:
        return drain(dev), dev


def test_same_seed_same_stream_whatever_the_batching():
    url = "sim://wave?rate=500&duration=20&jitter=0.2&noise=1.5&dropout=0.05&burst=3&profile=random&seed=42&realtime=0"
    a, _ = take(url + "&batch=1")
    b, _ = take(url + "&batch=777")
    c, _ = take(url.replace("seed=42", "seed=43"))
    assert a.tobytes() == b.tobytes()
    assert a.shape != c.shape or not np.array_equal(a["x"], c["x"])


def test_rate_and_duration():
    s, dev = take("sim://circle?rate=250&duration=4&realtime=0")
    assert s.shape[0] == 1001
    assert np.allclose(np.diff(s["t"]), 1 / 250)
    assert s["t"][0] == 0.0 and s["t"][-1] == pytest.approx(4.0)
    assert dev.info.nominal_rate == 250 and dev.info.units == "pixels" and dev.info.dims == 2
    assert dev.stats.dropped == 0


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_every_shape_stays_in_its_declared_range(shape):
    s, dev = take(f"sim://{shape}?rate=200&duration=2&realtime=0&noise=0.5")
    for f in ("x", "y") + (("z",) if dev.info.dims == 3 else ()):
        lo, hi = dev.info.ranges[f]
        assert lo <= s[f].min() and s[f].max() <= hi
    if dev.info.dims == 2:
        assert np.isnan(s["z"]).all()
    else:
        assert np.isfinite(s["z"]).all()
    assert (s["flags"] & FLAG_VALID).all()


def test_constant_profile_is_constant_speed_and_ease_slows_at_the_ends():
    def speeds(profile):
        s, _ = take(f"sim://line?rate=1000&duration=2&period=2&profile={profile}&realtime=0")
        v = np.hypot(np.diff(s["x"]), np.diff(s["y"])) / np.diff(s["t"])
        return v

    v = speeds("constant")
    assert v.std() / v.mean() < 1e-6
    e = speeds("ease")
    n = e.shape[0]
    assert e[: n // 20].mean() < 0.3 * e[n // 2 - 50 : n // 2 + 50].mean()
    r = speeds("random")
    assert r.std() / r.mean() > 0.1


def test_open_paths_go_back_and_forth():
    s, _ = take("sim://line?rate=100&duration=4&period=2&realtime=0")
    mid, end = s[200], s[-1]
    assert mid["x"] == pytest.approx(600.0) and end["x"] == pytest.approx(200.0)


def test_dropouts_are_counted_by_the_stream_monitor():
    s, dev = take("sim://figure8?rate=1000&duration=30&dropout=0.02&burst=6&seed=5&realtime=0")
    truth = dev.dropped_truth
    assert truth > 100
    assert s.shape[0] == 30001 - truth
    # runs of 1 lost sample (gap of 2 intervals) are below the gap threshold; the rest are counted exactly
    t_idx = np.rint(s["t"] * 1000).astype(int)
    runs = np.diff(t_idx) - 1
    assert dev.stats.dropped == runs[runs >= 2].sum()
    assert dev.stats.dropped >= 0.7 * truth


def test_pen_up_down_and_pressure():
    s, dev = take("sim://circle?rate=100&duration=2&period=1&pen=updown&realtime=0")
    contact = (s["flags"] & FLAG_CONTACT) != 0
    assert 0.75 < contact.mean() < 0.85
    assert ((s["flags"] & FLAG_IN_RANGE) != 0).all()
    assert (s["pressure"][~contact] == 0).all() and (s["pressure"][contact] > 0.2).all()
    assert (s["buttons"] == contact).all()
    s2, dev2 = take("sim://circle?rate=100&duration=1&pressure=0&pen=hover&realtime=0")
    assert np.isnan(s2["pressure"]).all() and not dev2.info.has_pressure
    assert not (s2["flags"] & FLAG_CONTACT).any()


def test_path_from_csv_and_from_array(tmp_path):
    pts = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 50.0]])
    f = tmp_path / "p.csv"
    f.write_text("# a path\nx,y\n" + "".join(f"{a},{b}\n" for a, b in pts))
    a, dev = take(f"sim://{f}?rate=100&duration=1&period=1&realtime=0&units=mm")
    assert dev.info.units == "mm" and dev.info.extra["shape"] == str(f)
    assert (a["x"][0], a["y"][0]) == (0.0, 0.0)
    assert a["x"][-1] == pytest.approx(100.0) and a["y"][-1] == pytest.approx(50.0)
    with SimDevice.from_path(pts, rate=100.0, duration=1.0, period=1.0, realtime=False, units="mm") as d2:
        b = drain(d2)
    assert a.tobytes() == b.tobytes()
    with SimDevice.from_path(np.column_stack([pts, [0, 1, 2]]), realtime=False) as d3:
        c = drain(d3)
        assert d3.info.dims == 3 and np.isfinite(c["z"]).all()


def test_device_clock_is_mapped_back_onto_host_time():
    s, dev = take("sim://circle?rate=500&duration=40&devclock=1&offset=-3600&drift=45&latency=0.001&stalls=0.03&realtime=0")
    truth = dev.true_times()
    assert dev.info.has_device_clock and dev.info.timestamp_source == "device"
    assert np.isfinite(s["device_t"]).all()
    err = s["t"] - (truth["t"] + 0.001)  # the 1 ms arrival floor is indistinguishable from offset
    assert np.abs(err[2000:]).max() < 50e-6
    assert abs(dev.mapping.drift - 45e-6) < 2e-6
    assert (np.diff(s["t"]) >= 0).all()
    # the raw arrival times are far worse than the mapped ones
    assert np.abs(truth["arrival"] - truth["t"] - 0.001).max() > 0.015


def test_realtime_sim_is_paced_by_the_host_clock():
    with open_device("sim://circle?rate=1000&duration=0.3") as dev:
        t0 = dev.clock.now()
        got = []
        late = []
        while not dev.ended:
            b = dev.read()
            now = dev.clock.now()
            if b.shape[0]:
                got.append(b)
                late.append(now - b["t"])
                assert (b["t"] <= now).all()  # never handed out ahead of its time
            time.sleep(0.0005)
        wall = dev.clock.now() - t0
    s = np.concatenate(got)
    assert s.shape[0] == 301
    assert wall >= 0.29  # it did take (about) the stream's duration
    assert np.median(np.concatenate(late)) < 0.02  # tolerant: a shared, noisy machine
