"""Clocks: the device -> host mapping, gap detection and jitter statistics."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from capture.clock import ClockMapping, HostClock, StreamMonitor, fit_lower_envelope
from capture.errors import CaptureError


def simulated_pairs(offset, drift, n=3000, span=60.0, seed=0, stall_frac=0.03, glitch_frac=0.005):
    """Device stamps and host arrival times: floor 0.5 ms + exponential 0.7 ms + stalls + glitches."""
    rng = np.random.default_rng(seed)
    d = np.sort(rng.uniform(0.0, span, n)) + 5000.0
    host_true = offset + (1.0 + drift) * d
    h = host_true + 0.0005 + rng.exponential(0.0007, n)
    stall = rng.random(n) < stall_frac
    h[stall] += rng.uniform(0.02, 0.2, stall.sum())
    glitch = rng.random(n) < glitch_frac
    h[glitch] -= rng.uniform(0.05, 1.0, glitch.sum())  # device stamps that jumped ahead
    return d, h, host_true + 0.0005


@settings(max_examples=40, deadline=None)
@given(
    offset=st.floats(-1e5, 1e5),
    drift_ppm=st.floats(-300, 300),
    seed=st.integers(0, 2**31),
)
def test_lower_envelope_recovers_offset_and_drift(offset, drift_ppm, seed):
    d, h, expected = simulated_pairs(offset, drift_ppm * 1e-6, seed=seed)
    fit = fit_lower_envelope(d, h)
    # the map reproduces the host time (plus the latency floor, which no fit can tell from offset)
    err = np.abs(fit(d) - expected)
    assert err.max() < 30e-6, err.max()
    assert abs(fit.drift - drift_ppm * 1e-6) < 1e-6
    assert fit.n_rejected >= 1  # the glitches were seen and thrown out


def test_lower_envelope_ignores_stalls_that_least_squares_would_follow():
    d, h, expected = simulated_pairs(2.0, 50e-6, stall_frac=0.2, glitch_frac=0.0, seed=3)
    fit = fit_lower_envelope(d, h)
    slope, icpt = np.polyfit(d, h, 1)
    ls_err = np.abs(icpt + slope * d - expected).max()
    env_err = np.abs(fit(d) - expected).max()
    assert env_err < 50e-6
    assert ls_err > 10 * env_err


def test_online_mapping_with_thinning_tracks_the_truth():
    d, h, expected = simulated_pairs(-123.456, 80e-6, n=40000, span=100.0, seed=7)
    m = ClockMapping(window=1000.0, max_points=512, refit_every=10**9)
    for i in range(0, d.shape[0], 97):
        m.add(d[i : i + 97], h[i : i + 97])
    assert m._d.shape[0] <= 512
    err = np.abs(m.fit(d) - expected)
    assert err.max() < 100e-6
    assert abs(m.drift - 80e-6) < 3e-6


def test_mapping_window_forgets_old_pairs():
    m = ClockMapping(window=10.0)
    m.add(np.arange(0, 100, 0.5), np.arange(0, 100, 0.5) + 1.0)
    assert m._d.min() >= 89.5


def test_mapping_errors():
    with pytest.raises(CaptureError, match="no pairs"):
        ClockMapping().fit
    with pytest.raises(CaptureError, match="window"):
        ClockMapping(window=0)
    with pytest.raises(CaptureError, match="shape"):
        ClockMapping().add([1.0, 2.0], [1.0])
    with pytest.raises(CaptureError, match="equal-length"):
        fit_lower_envelope(np.zeros(3), np.zeros(2))


def test_single_pair_gives_offset_only():
    fit = fit_lower_envelope(np.array([10.0]), np.array([12.5]))
    assert fit.drift == 0.0 and fit(10.0) == pytest.approx(12.5)


def test_monitor_counts_dropped_samples_in_gaps():
    rate = 100.0
    t = np.arange(1000) / rate
    keep = np.ones(1000, dtype=bool)
    keep[100:103] = False  # 3 lost -> interval of 4 -> counted
    keep[500:510] = False  # 10 lost
    keep[700] = False  # 1 lost -> interval of 2 < 2.5 intervals: not a gap
    mon = StreamMonitor(rate)
    tk = t[keep]
    for i in range(0, tk.shape[0], 37):  # batch boundaries must not matter
        mon.update(tk[i : i + 37])
    s = mon.stats()
    assert s.samples == keep.sum()
    assert s.gaps == 2 and s.dropped == 13
    assert [round(g[1] * rate) for g in mon.gap_list] == [4, 11]
    assert s.longest_gap == pytest.approx(0.11)


def test_monitor_jitter_matches_interval_std():
    rng = np.random.default_rng(1)
    dt = 0.005 + rng.normal(0, 0.0002, 5000)
    t = np.cumsum(dt)
    mon = StreamMonitor(200.0, window=10000)
    mon.update(t[:2500])
    mon.update(t[2500:])
    s = mon.stats()
    intervals = np.diff(t)
    assert s.jitter == pytest.approx(intervals.std(), rel=1e-6)
    assert s.interval_std == pytest.approx(intervals.std(), rel=1e-3)
    assert s.rate == pytest.approx((t.shape[0] - 1) / (t[-1] - t[0]))
    assert s.dropped == 0 and s.backwards == 0
    assert "samples" in s.status_line() and "jitter" in s.status_line()


def test_monitor_without_nominal_rate_counts_no_drops():
    mon = StreamMonitor(None)
    mon.update(np.array([0.0, 0.01, 5.0, 5.01]))
    s = mon.stats()
    assert s.dropped == 0 and s.gaps == 0 and s.longest_gap == pytest.approx(4.99)


def test_monitor_reports_time_going_backwards():
    mon = StreamMonitor(100.0)
    mon.update(np.array([0.0, 0.01, 0.02]))
    mon.update(np.array([0.015, 0.03]))
    assert mon.stats().backwards == 1


def test_host_clock_is_monotonic_from_its_origin():
    c = HostClock()
    a = c.now()
    time.sleep(0.002)
    b = c.now()
    assert 0 <= a < b
    assert b - a >= 0.0015
    assert abs(c.origin_wall - time.time()) < 60
    shared = HostClock(origin_ns=c.origin_ns)
    assert abs(shared.now() - c.now()) < 0.01
