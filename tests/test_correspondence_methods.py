"""Every correspondence method recovers a known timing; auto survives rotation, scale and overshoot."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.bench_correspondence_accuracy import make_case, key_errors
from retime.correspondence import DEFAULT_METHOD, METHODS, correspond
from retime.errors import CorrespondenceError
from retime.paths import TimingPath, motion_path


def test_methods_and_default():
    assert METHODS == ("minmax", "curvature", "contour", "hybrid", "auto")
    assert DEFAULT_METHOD == "auto"
    with pytest.raises(CorrespondenceError, match="expected one of minmax, curvature"):
        c = make_case("wave", "clean", 0)
        mp = motion_path(c.scene, c.scene.animations[0], c.target, lambda w: c.view, 400)
        correspond("nope", mp, TimingPath.from_arrays(c.t, c.xy))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("shape", ["wave", "zigzag", "bounce", "spiral"])
def test_clean_timing_recovered(method, shape):
    """The projected path itself, performed at a known timing: keys land within 0.5 % of the take."""
    e = key_errors(make_case(shape, "clean", 0), method)
    assert np.median(e) <= 0.5, e
    assert np.max(e) <= 2.0, e


@pytest.mark.parametrize("shape, seed", [("circle_arc", 0), ("circle_arc", 1), ("spiral", 0), ("loops", 0),
                                         ("perspective3d", 0), ("perspective3d", 1)])
def test_auto_survives_rotation_scale_overshoot_where_minmax_fails(shape, seed):
    case = make_case(shape, "all", seed)  # rotated <= 45 deg, scaled 0.5-2x, 5-8 % overshoot, wobble, jitter
    auto = key_errors(case, "auto")
    mm = key_errors(case, "minmax")
    assert np.median(auto) <= 0.8 and np.percentile(auto, 90) <= 2.0, auto
    assert np.median(mm) >= 0.75 and np.median(mm) >= 3 * np.median(auto), (mm, auto)


def _case_paths(case, n=1500):
    mp = motion_path(case.scene, case.scene.animations[0], case.target, lambda w: case.view, n)
    return mp, TimingPath.from_arrays(case.t, case.xy)


@pytest.mark.parametrize("angle, scale", [(45.0, 0.5), (-45.0, 2.0), (30.0, 1.0), (0.0, 0.5)])
def test_auto_normalises_the_sketch(angle, scale):
    """The similarity auto finds undoes the one applied to the sketch (screen y is down: angles flip sign)."""
    case = make_case("loops", "clean", 0)
    mp, _ = _case_paths(case)
    a = np.deg2rad(angle)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    c = case.xy.mean(axis=0)
    xy = (case.xy - c) @ R.T * scale + c + [40.0, -25.0]
    corr = correspond("auto", mp, TimingPath.from_arrays(case.t, xy, smoothing=0))
    tr = corr.transform
    assert tr.scale == pytest.approx(1 / scale, rel=0.02)
    assert np.rad2deg(np.angle(np.exp(1j * (tr.angle + a)))) == pytest.approx(0.0, abs=1.0)
    assert corr.confidence > 0.9
    assert all(0.0 <= p.confidence <= 1.0 for p in corr.pairs)


def test_auto_cuts_overshoot_off_both_ends():
    case = make_case("wave", "overshoot", 0)
    mp, tp = _case_paths(case)
    corr = correspond("auto", mp, tp)
    start, end = corr.pairs[0], corr.pairs[-1]
    # the take starts early and runs long; the match starts and ends where the path does
    assert tp.t[start.timing] == pytest.approx(case.key_true[0], abs=0.01 * case.duration)
    assert tp.t[end.timing] == pytest.approx(case.key_true[-1], abs=0.01 * case.duration)
    assert start.timing > 0 and end.timing < len(tp.t) - 1
    assert any("cut off" in n for n in corr.notes)


def test_auto_is_zoom_invariant():
    """Scaling the whole picture (path and sketch) does not change the match."""
    case = make_case("spiral", "all", 1)
    e1 = key_errors(case, "auto")
    from dataclasses import replace

    from retime.camera import View

    v = case.view
    v2 = View(v.name, v.kind, v.world_to_camera, v.width * 3, v.height * 3, v.fx * 3, v.fy * 3, v.cx * 3, v.cy * 3,
              v.znear)
    case2 = replace(case, view=v2, xy=case.xy * 3)
    e2 = key_errors(case2, "auto")
    np.testing.assert_allclose(e1, e2, atol=0.2)


def test_curvature_features_are_corners_not_circles():
    from retime.features import FeatureKind, curvature_features
    from retime.paths import arc_length

    x = np.linspace(0, 8, 4001)
    zig = np.column_stack([x, np.abs((x % 2) - 1)]) * 100  # corners at every integer
    f = curvature_features(zig, arc_length(zig))
    assert len(f) == 7 and np.all(f.kind == FeatureKind.CURVE)
    np.testing.assert_allclose(x[f.index], np.arange(1, 8), atol=0.01)
    # the same at another zoom and sample rate
    z2 = zig[::3] * 0.3
    f2 = curvature_features(z2, arc_length(z2))
    np.testing.assert_allclose(x[::3][f2.index], x[f.index], atol=0.01)
    a = np.linspace(0, 1.5 * np.pi, 3000)
    circle = np.column_stack([np.cos(a), np.sin(a)]) * 200
    assert len(curvature_features(circle, arc_length(circle))) == 0
