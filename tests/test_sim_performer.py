"""sim: with performer=careful|sloppy streams the human performer model's take of the path."""

from __future__ import annotations

import numpy as np
import pytest

from capture import open_device
from capture.sim.device import SimDevice
from capture.errors import DeviceURLError
from _devices import drain


def path() -> np.ndarray:
    x = np.linspace(100, 900, 800)
    return np.column_stack([x, 300 + 120 * np.sin((x - 100) / 800 * 2 * np.pi)])


def test_a_path_array_traced_by_a_careful_performer_is_its_take_whatever_the_batching():
    pts = path()
    with SimDevice.from_path(pts, performer="careful", realtime=False, duration=0, period=2.5, seed=4, batch=97) as d:
        s = drain(d)
        take = d.performed
    assert take is not None and d.info.extra["performer"] == "careful"
    assert s.shape[0] == take.t.shape[0]
    assert np.array_equal(s["t"], take.t) and np.array_equal(s["x"], take.xy[:, 0])
    # the pen sits at the start through the reaction lag, then traces the path to its end
    assert np.all(np.hypot(s["x"] - pts[0, 0], s["y"] - pts[0, 1])[s["t"] < take.lag * 0.9] < 1.0)
    assert np.hypot(s["x"][-1] - pts[-1, 0], s["y"][-1] - pts[-1, 1]) < 2.0
    assert take.truth[0] == pytest.approx(take.lag) and take.truth[-1] == pytest.approx(take.lag + 2.5, rel=0.1)
    with SimDevice.from_path(pts, performer="careful", realtime=False, duration=0, period=2.5, seed=4,
                             batch=4096) as d2:
        assert drain(d2).tobytes() == s.tobytes()
    for f in ("x", "y"):
        lo, hi = d.info.ranges[f]
        assert lo <= s[f].min() and s[f].max() <= hi


def test_sloppy_by_url_differs_from_careful_and_keeps_the_other_options():
    url = "sim://wave?performer={}&realtime=0&duration=0&period=2&seed=2&noise=0.5&dropout=0.05"
    with open_device(url.format("sloppy")) as d:
        a = drain(d)
        ta = d.performed
    with open_device(url.format("careful")) as d:
        b = drain(d)
    assert not np.array_equal(a["x"][:100], b["x"][:100])
    assert a.shape[0] < ta.t.shape[0]  # dropouts still apply
    assert set(np.round(a["t"], 12)) <= set(np.round(ta.t, 12))


def test_a_performer_streams_its_whole_take_unless_a_duration_is_given():
    # (the default of 2 s cut it: a user recording sim:///path.csv?performer=sloppy got a partial take, which
    # the retiming then refused as matching the path poorly)
    with open_device("sim://circle?performer=sloppy&realtime=0&period=2&seed=3") as d:
        s = drain(d)
        take = d.performed
    assert take.duration > 2.5 and s.shape[0] == take.t.shape[0]
    assert s["t"][-1] == pytest.approx(take.t[-1])


def test_duration_cuts_the_take_and_the_default_is_unchanged():
    with open_device("sim://circle?performer=careful&realtime=0&duration=0.5&period=2") as d:
        s = drain(d)
    assert s["t"][-1] <= 0.5 + 1e-9 and s.shape[0] > 50
    with open_device("sim://circle?rate=250&duration=4&realtime=0") as d:
        s = drain(d)
        assert d.performed is None
    assert s.shape[0] == 1001 and np.allclose(np.diff(s["t"]), 1 / 250)


def test_an_unknown_performer_is_an_error_listing_the_choices():
    with pytest.raises(DeviceURLError, match="careful"):
        open_device("sim://wave?performer=drunk")
