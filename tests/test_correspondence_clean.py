"""A clean take (the projected path itself, played at a new timing) is recovered by every method.

No noise, no overshoot: there is nothing to cut off the take and every
corner and reversal is where the path has it.  ``auto`` used to cut real
parts of such a take off its ends where the path ends straight (a copy of
the path scaled up about a sharp corner and trimmed lies on the path as
well as the take does) and so mismatch the reversal between them.
"""

from __future__ import annotations

import numpy as np
import pytest

from retime.correspondence import METHODS, correspond
from retime.paths import TimingPath, motion_path
from retime.retime import RetimeOptions, retime_animation
from retime.performance import Performance
from retime.robust import robust_match
from tests.scenes import traced_exactly

W, H = 1280, 720

# (seed, style, hierarchy, shared key times): random scenes of tests/scenes.py with sharp corners and
# reversals; the first four are takes auto used to cut (5468: two near-straight segments and a reversal)
CASES = [
    (5468, "linear", False, True),
    (2609950229, "linear", False, True),
    (2481771860, "linear", False, True),
    (727847231, "bezier2d", True, True),
    (3, "linear", True, False),
    (11, "linear", False, True),
    (1, "auto", False, True),
    (7, "auto", True, False),
    (2, "hermite", False, True),
    (5, "hermite", True, False),
    (4, "bezier2d", False, True),
    (6, "mixed", True, False),
]


def clean_take(seed: int, style: str, hierarchy: bool, shared: bool):
    """A random scene and its path performed at a random monotone timing, in the path's own view.

    Returns
    -------
    scene, anim, target, view, t, xy, true
        ``true`` maps old animation time to the take's time.
    """
    scene, anim, target, t, xy, view, true = traced_exactly(seed, style, hierarchy=hierarchy, shared_times=shared,
                                                            width=W, height=H)
    return scene, anim, target, view, t, xy, true


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[1]}-{c[0]}-h{int(c[2])}s{int(c[3])}")
def take(request):
    return clean_take(*request.param)


@pytest.mark.parametrize("method", METHODS)
def test_clean_take_recovered(take, method):
    """Keys land within 0.5 % of the take's duration (median over keys), whatever the method."""
    scene, anim, target, view, t, xy, true = take
    res = retime_animation(scene, anim, target, Performance(t, xy),
                           RetimeOptions(samples=4000, smoothing=0, method=method), view_factory=lambda w: view)
    dur = true.new[-1] - true.new[0]
    errs = np.array([abs(k.new - float(true(np.array([k.old]))[0])) for k in res.keys])
    assert np.median(errs) <= 0.005 * dur, (method, errs / dur)
    if method == "auto":  # nothing overshoots: the whole take is used
        assert res.correspondence.pairs[0].timing == 0
        assert res.correspondence.pairs[-1].timing == len(t) - 1
        assert not any("cut off" in n for n in res.correspondence.notes)


def _v_path(k: int = 1500) -> np.ndarray:
    """Two near-straight strokes meeting at a reversal (they almost retrace each other), pixels."""
    u = np.linspace(0.0, 1.0, k)
    a = np.column_stack([500 + 280 * u, 390 - 320 * u + 6 * np.sin(np.pi * u)])
    b = np.column_stack([780 - 50 * u, 70 + 580 * u + 4 * np.sin(np.pi * u)])
    return np.vstack([a, b[1:]])


def _arc(p: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])


def test_robust_match_keeps_the_ends_of_a_clean_take_of_a_reversal():
    """The take is the path: the similarity is the identity and no end is cut."""
    P = _v_path()
    sP = _arc(P)
    # the same path at another pace: a take's samples are not the path's
    q = sP[-1] * np.linspace(0.0, 1.0, 2300) ** 1.3
    X = np.column_stack([np.interp(q, sP, P[:, 0]), np.interp(q, sP, P[:, 1])])
    dm = robust_match(P, sP, X, _arc(X), n=400)
    assert dm.s_timing[0] == pytest.approx(0.0, abs=1e-9)
    assert dm.s_timing[-1] == pytest.approx(_arc(X)[-1], rel=1e-9)
    assert dm.transform.scale == pytest.approx(1.0, abs=0.01)
    assert abs(dm.transform.angle) < np.deg2rad(0.5)
    # the reversal (sharpest point of the path) is matched to the take's own
    corner = int(np.argmin(P[:, 1]))
    got = np.interp(sP[corner], dm.s_motion, dm.s_timing)
    assert got == pytest.approx(_arc(X)[int(np.argmin(X[:, 1]))], abs=0.005 * sP[-1])


def test_robust_match_keeps_the_ends_of_a_moved_clean_take_of_a_reversal():
    """Drawn turned, smaller and elsewhere: no end is cut and the similarity undoes the move."""
    P = _v_path()
    sP = _arc(P)
    q = sP[-1] * np.linspace(0.0, 1.0, 2300) ** 0.8
    X = np.column_stack([np.interp(q, sP, P[:, 0]), np.interp(q, sP, P[:, 1])])
    a, k = np.deg2rad(20.0), 0.7
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    Y = (X - X.mean(axis=0)) @ R.T * k + X.mean(axis=0) + [60.0, -40.0]
    sY = _arc(Y)
    dm = robust_match(P, sP, Y, sY, n=400)
    assert dm.s_timing[0] == pytest.approx(0.0, abs=1e-9)
    assert dm.s_timing[-1] == pytest.approx(sY[-1], rel=1e-9)
    assert dm.transform.scale == pytest.approx(1 / k, rel=0.01)
    corner = int(np.argmin(P[:, 1]))
    got = np.interp(sP[corner], dm.s_motion, dm.s_timing)
    assert got == pytest.approx(sY[int(np.argmin(X[:, 1]))], abs=0.005 * sY[-1])


def test_robust_match_still_cuts_real_overshoot_of_a_reversal():
    """Overshoot the path at its ends (not in proportion to its strokes): it is cut, not stretched in."""
    P = _v_path()
    sP = _arc(P)
    L = sP[-1]
    d0 = (P[0] - P[10]) / np.linalg.norm(P[0] - P[10])
    d1 = (P[-1] - P[-11]) / np.linalg.norm(P[-1] - P[-11])
    pre = P[0] + d0 * np.linspace(0.08 * L, 0.0, 120, endpoint=False)[:, None]
    post = P[-1] + d1 * np.linspace(0.0, 0.03 * L, 60)[1:, None]
    X = np.vstack([pre, P, post])
    sX = _arc(X)
    dm = robust_match(P, sP, X, sX, n=400)
    assert dm.s_timing[0] == pytest.approx(sX[len(pre)], abs=0.01 * L)
    assert dm.s_timing[-1] == pytest.approx(sX[len(pre) + len(P) - 1], abs=0.01 * L)


def test_clean_take_of_a_reversal_through_correspond():
    """The same through the public entry point: the match spans the whole take."""
    scene, anim, target, view, t, xy, true = clean_take(5468, "linear", False, True)
    mp = motion_path(scene, anim, target, lambda w: view, 4000)
    corr = correspond("auto", mp, TimingPath.from_arrays(t, xy, smoothing=0))
    assert corr.pairs[0].timing == 0 and corr.pairs[-1].timing == len(t) - 1
    assert corr.transform.scale == pytest.approx(1.0, abs=0.01)
