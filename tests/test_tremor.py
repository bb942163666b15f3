"""A trembling hand's turns: the tremor is found in the spectrum of the pen's way off the path and smoothed out.

:func:`retime.shake.tremor_level` on signals whose tremor is known, and
:func:`retime.anchors.tremor_free` on the performer model's takes
(``benchmarks/fidelity_scenes.py``), whose truth is when the hand passed
every key.  Errors in frames at 24 fps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import retime.anchors as anchors
from benchmarks.fidelity_scenes import FPS, all_scenes, make_take
from retime.shake import TREMOR_HZ, TREMOR_LEFT, tremor_level, tremor_sigma


def _tremor(t: np.ndarray, rms: float, rng: np.random.Generator, centre: float = 9.5, width: float = 1.0) -> np.ndarray:
    # narrow-band noise: forty waves of random phase about ``centre`` Hz (a hand's tremor wanders in frequency)
    f = rng.normal(centre, width, 40)
    ph = rng.uniform(0.0, 2.0 * np.pi, 40)
    x = np.sin(2.0 * np.pi * f[None, :] * t[:, None] + ph[None, :]).sum(axis=1)
    return rms * x / np.sqrt(np.mean(x * x))


def _clock(seconds: float, rate: float, rng: np.random.Generator) -> np.ndarray:
    # a device's reports, a little early or late (2 % of the interval)
    n = int(seconds * rate)
    return np.arange(n) / rate + rng.normal(0.0, 0.02 / rate, n)


@pytest.mark.parametrize("rms", [0.12, 0.5, 2.0])
def test_a_tremor_is_measured_through_a_wobble_and_a_sensors_noise(rms):
    rng = np.random.default_rng(3)
    t = np.sort(_clock(20.0, 200.0, rng))
    # a loose hand's slow wobble (0.8 Hz, 2 px) and a sensor's white noise (0.05 px) beside the tremor
    r = _tremor(t, rms, rng) + 2.0 * np.sin(2.0 * np.pi * 0.8 * t) + rng.normal(0.0, 0.05, t.shape[0])
    assert tremor_level(t, r) == pytest.approx(rms, rel=0.3)


def test_noise_a_wobble_and_hooks_are_not_a_tremor():
    rng = np.random.default_rng(4)
    t = np.sort(_clock(20.0, 200.0, rng))
    white = rng.normal(0.0, 0.3, t.shape[0])
    drift = np.cumsum(rng.normal(0.0, 0.05, t.shape[0]))  # (a random walk: power falling as 1/f², no peak)
    hooks = rng.normal(0.0, 0.02, t.shape[0])  # (a sensor's noise under them)
    for c in np.arange(0.5, 20.0, 0.7):  # a loose hand's hook of 1.5 px at every turn, 0.7 s apart, 0.2 s long
        hooks += 1.5 * np.exp(-0.5 * ((t - c) / 0.05) ** 2)
    for r in (white, drift, white + drift + 2.0 * np.sin(2.0 * np.pi * 0.8 * t)):
        assert tremor_level(t, r) == 0.0
    # (a stroke that turns as regularly puts some of its hooks' power in the band: under what a turn is read with)
    assert tremor_level(t, hooks) <= TREMOR_LEFT and tremor_sigma(tremor_level(t, hooks + white)) == 0.0


def test_a_short_take_shows_a_tremor_but_seldom_one_that_is_not_there():
    # four seconds (five segments): a careful hand's 0.12 px of tremor is seen; a zigzag's way off the path, 15 px
    # of slow swing and 1.5 px of a sensor's noise, is not (a quadratic trend alone dipped between the steep fall
    # below the band and the flat noise above it: 10 of 20 such takes read 0.26-0.36 px of tremor)
    seen, chance = [], 0
    for seed in range(50):
        rng = np.random.default_rng(100 + seed)
        t = np.sort(_clock(4.0, 200.0, rng))
        swing = 15.0 * np.sin(2.0 * np.pi * rng.uniform(0.75, 1.5) * t + rng.uniform(0.0, 2.0 * np.pi))
        chance += tremor_level(t, swing + rng.normal(0.0, 1.5, t.shape[0])) > 0
        seen.append(tremor_level(t, _tremor(t, 0.12, rng) + rng.normal(0.0, 0.05, t.shape[0])))
    assert chance <= 2
    assert np.median(seen) == pytest.approx(0.12, rel=0.3) and min(seen) > 0


def test_no_tremor_is_looked_for_in_too_few_or_too_slow_samples():
    rng = np.random.default_rng(5)
    t = np.sort(_clock(2.0, 200.0, rng))  # (two seconds: three segments of a second, half overlapping)
    assert tremor_level(t, _tremor(t, 0.5, rng)) == 0.0
    t = np.sort(_clock(20.0, 60.0, rng))  # (a 60 Hz device: the flanks above the band are past its Nyquist)
    assert tremor_level(t, _tremor(t, 0.5, rng)) == 0.0
    t = np.sort(_clock(20.0, 200.0, rng))
    assert tremor_level(t, _tremor(t, 0.5, rng)) > 0.3


def test_the_smoothing_leaves_the_tremor_left():
    for level in (0.1, 0.5, 3.0):
        s = tremor_sigma(level)
        assert level * math.exp(-0.5 * (2.0 * math.pi * TREMOR_HZ * s) ** 2) == pytest.approx(TREMOR_LEFT)
    assert tremor_sigma(TREMOR_LEFT) == 0.0 and tremor_sigma(0.0) == 0.0


def _by_name(name: str):
    return next(fs for fs in all_scenes() if fs.name == name)


def _turn_errors(name: str, preset: str, seeds: range) -> np.ndarray:
    e = []
    for s in seeds:
        case = make_take(_by_name(name), preset, s)
        err = (case.retimed("auto") - case.truth) * FPS
        e += [abs(x) for x, k in zip(err.tolist(), case.take.key_kind) if k == "turn"]
    return np.array(e)


def _spy(monkeypatch) -> list[bool]:
    smoothed: list[bool] = []
    real = anchors.tremor_free

    def spy(motion, timing, corr, X):
        out = real(motion, timing, corr, X)
        smoothed.append(out[0] is not X)
        assert (out[2] > 0) == smoothed[-1]
        return out

    monkeypatch.setattr(anchors, "tremor_free", spy)
    return smoothed


@pytest.mark.parametrize("name", ["pendulum-decay", "pendulum-retrace"])
def test_a_trembling_hands_turns_are_read_without_its_tremor(name, monkeypatch):
    # the sloppy hand trembles by 0.5 px at 8-12 Hz; read on its raw samples, the turns of a decaying swing (and of
    # one retracing its arc) were 0.15 frame off on average and up to 0.4 (0.6 on seeds 3-9), the tremor's
    # wobble about each turn's top moving the middle of its plateau; smoothed to 0.05 px, 0.05 and 0.14 (seeds
    # 3-9: 0.05 and 0.16)
    smoothed = _spy(monkeypatch)
    e = _turn_errors(name, "sloppy", range(3))
    assert smoothed and all(smoothed)
    assert e.size >= 15 and e.mean() <= 0.09 and e.max() <= 0.25


@pytest.mark.parametrize("preset", ["careful-steady", "sloppy-steady", "mouse"])
def test_a_hand_without_tremor_is_read_on_its_raw_samples(preset, monkeypatch):
    # the same hands without tremor (a loose hand's hooks and wobble stay), and a mouse's whole pixels: nothing
    # to smooth, the turns read on the samples as they came
    smoothed = _spy(monkeypatch)
    _turn_errors("pendulum-decay", preset, range(2))
    assert not any(smoothed)


@pytest.mark.parametrize("preset, trembles", [("sloppy", True), ("sloppy-steady", False)])
def test_the_retiming_says_when_it_read_the_turns_through_a_tremor(preset, trembles):
    from retime.performance import Performance
    from retime.retime import RetimeOptions, retime_animation

    fs = _by_name("pendulum-decay")
    case = make_take(fs, preset, 0)
    res = retime_animation(fs.scene, fs.animation, fs.target, Performance(case.take.t, case.take.xy[:, :2]),
                           RetimeOptions(), view_factory=fs.view_factory(), measure=False)
    said = [n for n in res.notes if "trembles" in n]
    assert len(said) == int(trembles)
    if trembles:  # (the sloppy hand's 0.5 px: about 34 ms of smoothing)
        assert "px at 8-12 Hz" in said[0] and " ms" in said[0]


def test_a_pass_is_read_without_the_tremor_only_where_the_pen_is_slow_for_it():
    # 0.5 px of tremor moves a crossing by 1 ms at 500 px/s (the tremor-free take's own bias on a pass is about
    # that: the take as it was) and by 10 ms at 50 px/s (the take without its tremor)
    t = np.arange(0.0, 4.0, 0.005)
    x = np.where(t < 2.0, 500.0 * t, 1000.0 + 50.0 * (t - 2.0))
    free = np.column_stack([x, np.zeros_like(x)])
    aligned = free + np.array([0.0, 1.0])
    out = anchors.slow_blend(t, aligned, free, 0.5)
    assert np.array_equal(out[t < 1.8], aligned[t < 1.8])
    assert np.allclose(out[t > 2.2], free[t > 2.2], atol=1e-9)


def test_a_trembling_hands_passes_into_a_turn_over_baked_keys_are_read_without_its_tremor():
    # a key on every frame, and the sloppy hand slowing into each turn: read on the lightly smoothed take, its
    # passes were 0.067-0.075 frame off on average, 0.15-0.18 at the 90th percentile (seeds 0-2); 0.043-0.053 and
    # 0.090-0.110 where the pen is slow for its tremor and they are read without it
    for seed in range(3):
        case = make_take(_by_name("baked-1000keys"), "sloppy", seed)
        err = (case.retimed("auto") - case.truth) * FPS
        e = np.abs(np.array([x for x, k in zip(err.tolist(), case.take.key_kind) if k == "pass"]))
        assert e.size > 900 and e.mean() <= 0.06 and np.percentile(e, 90) <= 0.13
