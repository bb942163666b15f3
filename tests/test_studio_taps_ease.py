"""The studio's tap mode (A) and ease toggle (I), driven headless with synthetic events."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import numpy as np
import pytest

pygame = pytest.importorskip("pygame")

from perftime.studio.app import LOOK, TAP, Studio
from perftime.studio.session import Session
from perftime.studio.tour import Driver, ManualClock, bundled_scene_copy


@pytest.fixture
def scene(tmp_path):
    return bundled_scene_copy(tmp_path / "scene")


def _studio(scene, **kw):
    st = Studio(Session(scene), size=(1000, 640), clock=ManualClock(), **kw)
    return st, Driver(st)


def _space(d: Driver, n: int = 1) -> None:
    """``n`` Space presses in one frame (the clock does not move between them)."""
    for _ in range(n):
        d.post(pygame.KEYDOWN, key=pygame.K_SPACE, mod=0, unicode=" ", scancode=0)
    d.frames(1)


def test_tap_mode_lands_keys_on_the_taps_and_says_what_is_wrong(scene, tmp_path):
    st, d = _studio(scene, output=tmp_path / "studio.gltf")
    try:
        s = st.s
        d.frames(2)
        d.key("a")
        assert st.mode == TAP and st.playing
        n = st.taps_expected
        assert n == len(s.expected_taps()) >= 3
        gaps = np.linspace(0.3, 0.7, n - 1)  # seconds between taps, uneven on purpose
        _space(d)
        for g in gaps[:-1]:
            d.frames(int(round(g * 60)) - 1)
            _space(d)
        # one tap short: Enter says how many were expected and stays in tap mode
        d.key("return")
        assert st.mode == TAP and st.message_level == "error"
        assert f"{n - 1} tap(s), too few: expected {n}" in st.message, st.message
        # two taps in one frame: the second is not after the first, and is refused
        d.frames(int(round(gaps[-1] * 60)) - 1)
        _space(d, 2)
        assert len(st.taps) == n and st.message_level == "error" and "refused" in st.message
        # one too many, then taken back
        d.frames(20)
        _space(d)
        assert st.message_level == "warn" and f"too many: expected {n}" in st.message
        d.key("backspace")
        assert len(st.taps) == n
        taps = np.array(st.taps)
        d.key("return")
        assert st.mode == LOOK and st.message_level == "info", st.message
        want = s.key_times[0] + (taps - taps[0])
        got = s.current_key_times()
        assert np.max(np.abs(got - want)) < 1e-3  # keys land on the taps (to rounding)
        assert s.result.deviation["max_pixels"] < 1e-6  # the path does not move
        d.ctrl("s")
        assert s.last_saved == tmp_path / "studio.gltf", st.message
        d.ctrl("z")
        assert np.allclose(s.current_key_times(), s.key_times)
    finally:
        st.close()
    # the same taps through 'perftime retime --taps' give the same keys
    from perftime.cli import main
    from scenefiles import load_scene

    csv = tmp_path / "taps.csv"
    csv.write_text("t\n" + "".join(f"{t!r}\n" for t in taps.tolist()))
    assert main(["retime", str(scene), str(csv), "--taps", "-o", str(tmp_path / "cli.gltf"), "-q"]) == 0
    a = load_scene(tmp_path / "studio.gltf").scene.animations[0].channels
    b = load_scene(tmp_path / "cli.gltf").scene.animations[0].channels
    for ca, cb in zip(a, b):
        assert np.array_equal(ca.curve.times, cb.curve.times)


def test_tap_mode_is_left_with_esc_and_pen_presses_tap(scene):
    st, d = _studio(scene)
    try:
        d.key("a")
        _space(d)
        d.key("escape")
        assert st.mode == LOOK and st.taps == [] and st.s.result is None and "cancelled" in st.message
        # a device's primary button / pen tip going down taps, at its sample's time
        from capture.samples import empty_samples

        d.key("a")
        st.input.name = "pen (test)"  # as a device input: its samples are read for presses
        smp = empty_samples(6)
        smp["t"] = [10.0, 10.1, 10.2, 10.3, 10.4, 10.5]
        smp["buttons"] = [0, 1, 1, 0, 1, 0]
        st.poll_taps(smp[:3])
        st.poll_taps(smp[3:])
        assert st.taps == [10.1, 10.4]
    finally:
        st.input.name = "mouse"
        st.close()


def test_ease_toggle_changes_only_handle_time_offsets(scene, tmp_path):
    """With ease on, the next take's keys keep their times and values; only the handles' time offsets move."""
    out = tmp_path / "eased.perftime.json"  # a perftime scene holds the eased 2-D handles of CUBICSPLINE keys
    st = Studio(Session(scene), device="sim:path?period=2&profile=ease&rate=200&seed=4", size=(1000, 640),
                clock=ManualClock(), record=False, output=out)
    d = Driver(st)
    try:
        d.key("i")
        assert st.ease and "ease from the performer's speed: on" in st.message
        d.key("h")
        assert ("I", next(w for k, w in st.picture().help_rows if k == "I")) in st.picture().help_rows
        d.key("h")
        assert "ease on" in st.picture().title  # shown in the top bar
        d.key("p")
        d.wait_until(lambda: st.mode == LOOK, 600)
        s = st.s
        eased = s.result
        assert getattr(eased, "ease", None) is not None, st.message
        plain = s.prepare(s.state.take).result  # the same take, not eased
        assert eased.deviation["max_pixels"] < 1e-6
        changed = False
        for ce, cp in zip(eased.channels, plain.channels):
            a, b = ce.curve, cp.curve
            assert np.array_equal(a.times, b.times) and np.array_equal(a.values, b.values)
            assert np.allclose(a.in_dv, b.in_dv, atol=1e-12) and np.allclose(a.out_dv, b.out_dv, atol=1e-12)
            changed |= not (np.allclose(a.in_dt, b.in_dt) and np.allclose(a.out_dt, b.out_dt))
        assert changed  # some handle's time offset moved
        d.ctrl("s")
        assert s.last_saved == out, st.message
        d.key("i")
        assert not st.ease and "ease on" not in st.picture().title
    finally:
        st.close()


def test_ease_that_cannot_apply_says_why_and_keeps_the_plain_match(tmp_path):
    """LINEAR keys cannot ease: the take is matched without it and the top bar says so."""
    from retime.curves import Curve, Interp
    from retime.scene import Animation, Channel, Node, Scene
    from scenefiles.native import save_native

    t = np.array([0.0, 1.0, 2.0, 3.0])
    c = Curve.from_keys(t, np.array([[0, 0, 0], [1, 1, 0], [2, 0, 0], [3, 1, 0.0]]), Interp.LINEAR)
    save_native(Scene(nodes=[Node("Box")], animations=[Animation("a", [Channel(0, "translation", c)])]),
                tmp_path / "lin.perftime.json")
    st = Studio(Session(tmp_path / "lin.perftime.json"), device="sim:path?period=2&profile=ease&rate=200&seed=4",
                size=(1000, 640), clock=ManualClock(), record=False)
    d = Driver(st)
    try:
        d.key("i")
        d.key("p")
        d.wait_until(lambda: st.mode == LOOK, 600)
        assert st.s.result is not None and getattr(st.s.result, "ease", None) is None
        assert st.message_level == "warn" and "not eased" in st.message and "LINEAR" in st.message, st.message
    finally:
        st.close()


def test_a_partial_retake_is_not_eased(scene, tmp_path):
    st = Studio(Session(scene), device="sim:path?period=2&profile=ease&rate=200&seed=4", size=(1000, 640),
                clock=ManualClock(), record=False, output=tmp_path / "o.perftime.json")
    d = Driver(st)
    try:
        s = st.s
        d.key("i")
        d.key("k")
        d.click_view(s.motion.screen[s.key_index[1]])
        d.click_view(s.motion.screen[s.key_index[3]])
        assert st.span is not None
        d.key("p")
        d.wait_until(lambda: st.mode == LOOK, 600)
        assert s.state.take.span is not None and getattr(s.result, "ease", None) is None
        assert st.message_level == "warn" and "partial retake is not eased" in st.message, st.message
    finally:
        st.close()
