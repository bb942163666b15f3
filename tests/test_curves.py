"""Curve evaluation against independent formulas, and retiming of single curves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retime.curves import Curve, Interp, TangentMode, slerp
from retime.errors import CurveError
from tests.scenes import random_curve, random_times


def hermite(p0, p1, m0, m1, h, u):
    return ((2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * h * m0
            + (-2 * u**3 + 3 * u**2) * p1 + (u**3 - u**2) * h * m1)


def test_hermite_matches_the_gltf_formula():
    rng = np.random.default_rng(0)
    t = np.array([0.0, 0.7, 2.0])
    v = rng.normal(size=(3, 2))
    a = rng.normal(size=(3, 2))
    b = rng.normal(size=(3, 2))
    c = Curve.from_hermite(t, v, a, b)
    q = np.linspace(0.7, 2.0, 50)
    u = (q - 0.7) / 1.3
    expect = hermite(v[1], v[2], b[1], a[2], 1.3, u[:, None])
    np.testing.assert_allclose(c.evaluate(q), expect, atol=1e-12)
    assert c.is_hermite()


def test_bezier_2d_handles_match_de_casteljau():
    """Sample the Bézier parametrically in (t, v) and compare with evaluation at those times."""
    t = np.array([0.0, 1.0])
    c = Curve(times=t, values=[[0.0], [1.0]], interp=Interp.BEZIER, in_dt=[0, -0.1], in_dv=[[0], [0.3]],
              out_dt=[0.7, 0], out_dv=[[0.9], [0]], mode=TangentMode.FIXED, joined=False)
    s = np.linspace(0, 1, 101)[:, None]
    P = np.array([[0.0, 0.0], [0.7, 0.9], [0.9, 1.3], [1.0, 1.0]])
    pts = ((1 - s) ** 3 * P[0] + 3 * (1 - s) ** 2 * s * P[1] + 3 * (1 - s) * s**2 * P[2] + s**3 * P[3])
    np.testing.assert_allclose(c.evaluate(pts[:, 0])[:, 0], pts[:, 1], atol=1e-11)


def test_step_linear_and_hold_outside_range():
    c = Curve.from_keys([1.0, 2.0, 3.0], [[0.0], [10.0], [20.0]], [Interp.STEP, Interp.LINEAR, Interp.LINEAR])
    np.testing.assert_allclose(c.evaluate([0.0, 1.5, 2.0, 2.5, 3.0, 9.0])[:, 0], [0, 0, 10, 15, 20, 20])


def test_slerp_is_constant_speed_on_the_short_arc():
    q0 = np.array([[0, 0, 0, 1.0]])
    q1 = np.array([[0, 0, -np.sin(0.5), -np.cos(0.5)]])  # same rotation as +1 rad about z, negated
    u = np.linspace(0, 1, 11)
    q = slerp(np.repeat(q0, 11, 0), np.repeat(q1, 11, 0), u)
    ang = 2 * np.arctan2(np.abs(q[:, 2]), np.abs(q[:, 3]))
    np.testing.assert_allclose(ang, u * 1.0, atol=1e-12)


def test_validation_messages():
    with pytest.raises(CurveError, match="strictly increasing"):
        Curve.from_keys([0.0, 0.0], [[0.0], [1.0]])
    with pytest.raises(CurveError, match="NaN"):
        Curve.from_keys([0.0, 1.0], [[0.0], [np.nan]])
    with pytest.raises(CurveError, match="overlap in time"):
        Curve(times=[0, 1], values=[[0], [1]], interp=Interp.BEZIER, in_dt=[0, -0.6], in_dv=0,
              out_dt=[0.6, 0], out_dv=0, mode=1, joined=False)


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), style=st.sampled_from(["step", "linear", "auto", "hermite", "bezier2d", "mixed"]),
       quat=st.booleans())
def test_retimed_segment_is_an_affine_reparametrisation(seed, style, quat):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 9))
    t = random_times(rng, n, rng.uniform(-2, 2), rng.uniform(0.5, 5))
    c = random_curve(rng, t, 4 if quat else 3, style, kind="quaternion" if quat else "vector")
    new = random_times(rng, n, rng.uniform(-2, 2), rng.uniform(0.1, 20))
    c2, notes = c.retimed(new)
    assert np.all(np.diff(c2.times) > 0)
    # map each old sample time to the new time through its segment's affine map
    # interior points of every segment (a STEP curve jumps at the keys themselves)
    k = rng.integers(0, n - 1, 777)
    f = rng.uniform(1e-6, 1 - 1e-6, 777)
    q = t[k] + f * (t[k + 1] - t[k])
    Q = new[k] + f * (new[k + 1] - new[k])
    np.testing.assert_allclose(c2.evaluate(Q), c.evaluate(q), atol=1e-9)
    # value handles never change; time handles scale with their segment
    np.testing.assert_array_equal(c2.out_dv, c.out_dv)
    np.testing.assert_array_equal(c2.in_dv, c.in_dv)
    assert np.all(c2.mode == TangentMode.FIXED)


def test_tangent_rule_of_the_paper():
    """tan θnew = lold tan θold / lnew for a fixed tangent."""
    c = Curve.from_hermite([0.0, 2.0], [[0.0], [1.0]], [[0.5], [0.25]], [[0.75], [0.0]])
    c2, _ = c.retimed([0.0, 0.5])
    assert c2.out_slopes()[0, 0] == pytest.approx(0.75 * 2.0 / 0.5)
    assert c2.in_slopes()[1, 0] == pytest.approx(0.25 * 2.0 / 0.5)
    assert c2.is_hermite()


def test_joined_handles_rejoin_only_where_still_collinear():
    c = Curve.from_keys([0.0, 1.0, 2.0, 3.0], [[0.0], [1.0], [0.5], [2.0]], Interp.BEZIER)
    uniform, notes = c.retimed([0.0, 2.0, 4.0, 6.0])
    assert uniform.joined.all() and notes["broken"] == []
    skew, notes = c.retimed([0.0, 0.5, 2.5, 3.0])
    assert notes["broken"] == [1, 2] and not skew.joined[1]
    assert notes["frozen_auto"] == [0, 1, 2, 3]
