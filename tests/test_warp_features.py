"""Time warps, min-max features, views and the performance CSV reader."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from replay.csvfile import read_performance_csv
from replay.errors import ReplayError
from retime.camera import make_view, parse_viewport, preset_view
from retime.errors import RetimeError
from retime.features import minmax_features, turning_points
from retime.paths import arc_length
from retime.scene import Scene
from retime.warp import TimeWarp


def increasing(rng, n):
    return np.cumsum(rng.uniform(0.01, 1.0, n))


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_warp_compose_inverse_restrict(seed):
    rng = np.random.default_rng(seed)
    a = TimeWarp(increasing(rng, 6), increasing(rng, 6))
    b = TimeWarp(increasing(rng, 5), increasing(rng, 5))
    t = np.linspace(-1, 8, 300)
    np.testing.assert_allclose(a.then(b)(t), b(a(t)), atol=1e-9)
    np.testing.assert_allclose(a.inverse()(a(t)), t, atol=1e-9)
    assert np.all(np.diff(a(t)) > 0)
    lo, hi = a.domain
    r = a.restrict(lo + 0.1, hi - 0.1)
    inner = np.linspace(lo + 0.1, hi - 0.1, 50)
    np.testing.assert_allclose(r(inner), a(inner), atol=1e-12)


def test_warp_refuses_non_monotone_knots():
    with pytest.raises(RetimeError, match="strictly increasing"):
        TimeWarp([0, 1, 2], [0, 2, 1])


def test_turning_points_ignore_wobble_smaller_than_u():
    t = np.linspace(0, 3 * 2 * np.pi, 3000)
    v = 100 * np.sin(t) + 3 * np.sin(37 * t)
    idx, is_max = turning_points(v, 20)
    assert len(idx) == 6
    assert list(is_max) == [True, False] * 3
    np.testing.assert_allclose(t[idx] % (2 * np.pi), [np.pi / 2, 3 * np.pi / 2] * 3, atol=0.15)
    # with a tiny u, the wobble shows
    assert len(turning_points(v, 0.5)[0]) > 50


def test_minmax_features_are_zoom_and_rate_invariant():
    t = np.linspace(0, 1, 500)
    p = np.column_stack([t * 300, 100 * np.sin(2 * np.pi * 2 * t)])
    f1 = minmax_features(p, arc_length(p), 10)
    p2 = p[::3] * 2.5
    f2 = minmax_features(p2, arc_length(p2), 25)
    assert list(f1.kind) == list(f2.kind) and len(f1) == 4


def test_preset_views_frame_the_path_and_orient_it():
    world = np.array([[0, 0, 0], [2, 1, -1.0], [4, 3, 1]])
    scene = Scene()
    v = make_view(scene, "front", world, 1000, 500)
    s = v.project(world)
    assert s[:, 0].min() >= 0 and s[:, 0].max() <= 1000 and s[:, 1].min() >= 0 and s[:, 1].max() <= 500
    assert s[2, 0] > s[0, 0] and s[2, 1] < s[0, 1]  # +x right, +y up (screen y down)
    side = preset_view("side", world, 1000, 500).project(world)
    assert side[2, 0] < side[1, 0]  # side view: +z to the left
    top = preset_view("top", world, 1000, 500).project(world)
    assert top[2, 1] > top[1, 1]  # top view: +z down the screen
    for s2 in (side, top):
        assert s2.min() >= 0 and s2[:, 0].max() <= 1000 and s2[:, 1].max() <= 500
    with pytest.raises(Exception, match="unknown camera 'nope'"):
        make_view(scene, "nope", world, 100, 100)


def test_viewport_parsing():
    assert parse_viewport("1280x720") == (1280, 720)
    for bad in ("1280", "ax3", "0x10"):
        with pytest.raises(RetimeError, match="--viewport"):
            parse_viewport(bad)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty"),
        ("a,b\n1,2\n", "lacks column"),
        ("t,x,y\n0,1,2\n", "at least 2"),
        ("t,x,y\n0,1,2\n1,x,3\n", "holds 'x'"),
        ("t,x,y\n0,1,2\n1,nan,3\n", "finite"),
        ("t,x,y\n0,1,2\n1,inf,3\n", "finite"),
        ("t,x,y\n1,1,2\n0.5,2,3\n", "backwards"),
        ("t,x,y\n0,1,2\n1,2\n", "missing value"),
    ],
)
def test_csv_errors_name_the_file(tmp_path, text, message):
    p = tmp_path / "take.csv"
    p.write_text(text)
    with pytest.raises(ReplayError, match=message) as e:
        read_performance_csv(p)
    assert "take.csv" in str(e.value)


def test_csv_reads_optional_columns_and_comments(tmp_path):
    p = tmp_path / "take.csv"
    p.write_text("# a comment\nt,x,y,pressure\n0,1,2,0.5\n0.1,2,3,0\n")
    s = read_performance_csv(p)
    assert s.shape == (2,) and s["pressure"][0] == pytest.approx(0.5) and np.isnan(s["z"]).all()
