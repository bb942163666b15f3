"""Whatever the stroke, every method gives a valid correspondence and keys stay strictly increasing."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retime.camera import make_view
from retime.correspondence import METHODS, correspond
from retime.errors import CorrespondenceError, RetimeError
from retime.paths import TimingPath, motion_path
from retime.retime import RetimeOptions, retime_animation
from retime.performance import Performance
from tests.scenes import STYLES, random_scene

W, H = 1280, 720


def _stroke(rng, kind, mp):
    n = int(rng.integers(5, 300))
    t = np.cumsum(rng.uniform(0.001, 0.03, n))
    if kind == "random":
        xy = np.cumsum(rng.normal(size=(n, 2)) * 8, axis=0) + [W / 2, H / 2]
    elif kind == "backwards":  # the path traced the wrong way round
        xy = mp.screen[np.linspace(len(mp.t) - 1, 0, n).astype(int)] + rng.normal(0, 2, (n, 2))
    elif kind == "partial":  # only a piece of the path
        a, b = sorted(rng.uniform(0, 1, 2))
        idx = np.linspace(a, max(b, a + 0.05), n) * (len(mp.t) - 1)
        xy = mp.screen[np.clip(idx.astype(int), 0, len(mp.t) - 1)] + rng.normal(0, 1, (n, 2))
    else:  # a dot with jitter
        xy = np.array([W / 2, H / 2]) + rng.normal(0, 0.5, (n, 2))
    return t, xy


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), style=st.sampled_from(STYLES), method=st.sampled_from(METHODS),
       kind=st.sampled_from(["random", "backwards", "partial", "dot"]), pin=st.booleans())
def test_keys_strictly_increasing_whatever_the_match(seed, style, method, kind, pin):
    rng = np.random.default_rng(seed)
    scene, target = random_scene(rng, style, hierarchy=bool(rng.integers(2)), off_centre=True, shared_times=False)
    anim = scene.animations[0]
    vf = lambda w: make_view(scene, "front", w, W, H)  # noqa: E731
    try:
        mp = motion_path(scene, anim, target, vf, 600)
        if not mp.arc[-1] > 1e-6 * max(mp.size, 1.0):
            return
    except RetimeError:
        return
    t, xy = _stroke(rng, kind, mp)
    try:
        tp = TimingPath.from_arrays(t, xy)
    except RetimeError:
        return  # a stroke that never moves is refused up front
    pins = None
    if pin and len(tp.t) > 10:
        pins = [(int(len(mp.t) * 0.5), int(len(tp.t) * rng.uniform(0.2, 0.8)))]
    try:
        corr = correspond(method, mp, tp, pins=pins)
    except CorrespondenceError as exc:
        assert pins, exc  # only pins that leave no room may be refused
        return
    corr.validate(len(mp.t), len(tp.t))
    assert corr.pairs[0].motion == 0 and corr.pairs[-1].motion == len(mp.t) - 1
    assert all(0.0 <= p.confidence <= 1.0 for p in corr.pairs)
    if pins:
        assert [(p.motion, p.timing) for p in corr.pairs if p.pinned] == pins
    try:
        res = retime_animation(scene, anim, target, Performance(t, xy),
                               RetimeOptions(samples=600), view_factory=vf, correspondence=corr, motion=mp, measure=False)
    except RetimeError as exc:
        assert "shorter than the least key spacing" in str(exc) or "too short" in str(exc), exc
        return
    for old, new in zip(scene.target_channels(target, anim), res.channels):
        assert new.curve.n_keys == old.curve.n_keys
        assert np.all(np.diff(new.curve.times) > 0)


@pytest.mark.parametrize("seed,style,method,kind", [(353, "mixed", "minmax", "dot"), (1006, "hermite", "auto", "partial")])
def test_a_pin_inside_a_dwell_at_an_end_shortens_the_hold_instead_of_refusing(seed, style, method, kind):
    # Hypothesis (--hypothesis-seed 3016 and 3008): a take that dwells at an end (a dot of jitter; a piece of
    # the path) with the middle of the path pinned inside that dwell.  The hold at the end ran past the pin and
    # the retiming was refused ("pin ... crosses another pin or a hold at an end"); the pin is the user's, so
    # the hold now ends a least key gap before it (and a note says so).
    test_keys_strictly_increasing_whatever_the_match.hypothesis.inner_test(seed=seed, style=style, method=method,
                                                                           kind=kind, pin=True)


def test_an_end_read_on_the_pen_stays_after_the_last_pin():
    # Hypothesis (--hypothesis-seed 5118): a stroke drawn the wrong way round, the middle of the path pinned 0.38 s
    # into it; the end's reading on the pen (where it came to rest at the end) put the end at 0.36 s, before the
    # pin, and the retiming was refused ("pin ... crosses another pin or a hold at an end"); the end now stays
    # outside the pins, as it stays outside the keys and correspondences
    test_keys_strictly_increasing_whatever_the_match.hypothesis.inner_test(seed=152719, style="linear", method="auto",
                                                                           kind="backwards", pin=True)
