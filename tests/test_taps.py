"""Tap timing: keys land on taps exactly, the path stays, bad taps are refused with a count or an order."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import recordings
from capture.samples import make_samples
from perftime.cli import main
from replay.native import make_header, write_recording
from retime.camera import make_view
from retime.errors import PerformanceError
from retime.paths import motion_path
from retime.retime import RetimeOptions, apply_warp, warp_knots
from retime.taps import check_taps, expected_taps, feature_times, tap_timing, taps_from_buttons
from scenes import bouncing_ball, random_scene


def _motion(scene, target, view="front"):
    anim = scene.animations[0]
    return motion_path(scene, anim, target, lambda w: make_view(scene, view, w, 1280, 720, anim), 2000)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    style=st.sampled_from(["step", "linear", "auto", "hermite", "bezier2d", "mixed"]),
    hierarchy=st.booleans(),
    shared=st.booleans(),
    origin=st.floats(-100, 100),
    start=st.one_of(st.none(), st.floats(-3, 3)),
)
def test_keys_land_on_taps_and_the_path_stays(seed, style, hierarchy, shared, origin, start):
    rng = np.random.default_rng(seed)
    scene, target = random_scene(rng, style, hierarchy=hierarchy, off_centre=True, shared_times=shared)
    anim = scene.animations[0]
    knots = expected_taps(scene, anim, target, "keys")
    taps = origin + np.cumsum(rng.uniform(0.01, 1.5, knots.shape[0]))
    tt = tap_timing(scene, anim, target, taps, start=start)
    first = knots[0] if start is None else start
    assert tt.offset == pytest.approx(first - taps[0])
    motion = _motion(scene, target)
    ap = apply_warp(scene, anim, target, tt.warp, RetimeOptions(), motion=motion)
    # every free key on its tap, to rounding (the issue asks for 1 ms)
    new_of = {}
    for k in ap.keys:
        new_of.setdefault(k.old, set()).add(k.new)
    for old, tap in zip(knots, taps + tt.offset):
        assert all(abs(n - tap) <= 1e-9 * (1 + abs(tap)) for n in new_of[old])
    # keys monotone in every channel, and the path unchanged
    for ch in ap.channels:
        assert np.all(np.diff(ch.curve.times) > 0)
    assert ap.deviation["relative"] <= 1e-9


def test_keys_inside_another_channels_segment_are_not_tapped():
    rng = np.random.default_rng(3)
    for _ in range(20):
        scene, target = random_scene(rng, "auto", hierarchy=True, off_centre=False, shared_times=False)
        key_times, ok = warp_knots(scene, scene.animations[0], target)
        if not ok.all():
            break
    else:
        pytest.skip("no scene with a following key")
    assert expected_taps(scene, scene.animations[0], target).shape[0] == int(ok.sum()) < key_times.shape[0]


def test_feature_taps_on_a_bouncing_ball():
    scene, target = bouncing_ball()
    anim = scene.animations[0]
    motion = _motion(scene, target)
    ft = feature_times(motion)
    # start, every contact and apex turning point in y, end: as many as the keys
    assert ft[0] == 0.0 and ft[-1] == 5.0 and ft.shape[0] == 11
    assert np.all(np.diff(ft) > 0)
    taps = 2 + np.linspace(0, 7, 11) ** 1.2
    tt = tap_timing(scene, anim, target, taps, "features", motion=motion)
    assert np.allclose(tt.tapped, ft)
    # contacts are keys and features: they land on their taps exactly
    for f, tap in zip(ft, tt.taps):
        if np.any(np.isclose(f, tt.warp.old, atol=1e-12)):
            assert tt.warp(f)[0] == pytest.approx(tap, abs=1e-9)
    with pytest.raises(PerformanceError, match="expected 11, one per feature"):
        tap_timing(scene, anim, target, taps[:-1], "features", motion=motion)


@pytest.mark.parametrize("taps, message", [
    ([0, 1, 2], "3 tap(s), too few: expected 5"),
    ([0, 1, 2, 3, 4, 5], "6 tap(s), too many: expected 5"),
    ([0, 1, 3, 2, 4], "tap 4 (2 s) goes backwards (tap 3 was at 3 s)"),
    ([0, 1, 1, 2, 4], "taps 2 and 3 are both at 1 s"),
    ([0, 1, np.nan, 2, 4], "finite"),
])
def test_bad_taps(taps, message):
    with pytest.raises(PerformanceError) as exc:
        check_taps(taps, 5, "key time")
    assert message in str(exc.value)


def test_taps_from_buttons_are_presses():
    t = np.arange(8, dtype=float)
    b = np.array([1, 1, 0, 1, 0, 2, 3, 0])
    assert taps_from_buttons(t, b).tolist() == [3.0, 6.0]  # held at the start does not count
    assert taps_from_buttons(t, b, mask=2).tolist() == [5.0]
    # with both buttons counting, the primary pressed while the other is held is a tap too
    assert taps_from_buttons(t, b, mask=3).tolist() == [3.0, 5.0, 6.0]


# ------------------------------------------------------------------ the command line
@pytest.fixture()
def work(tmp_path):
    for name in ("bounce.gltf", "bounce.bin"):
        shutil.copy(recordings.path("bounce", name), tmp_path / name)
    return tmp_path


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


TAPS = [10.0, 10.4, 11.0, 11.3, 12.0, 12.5, 12.9, 13.6, 14.0, 14.2, 14.9]


def written_key_times(work):
    from scenefiles import load_scene

    sc = load_scene(work / "out.gltf").scene
    return [c.curve.times for c in sc.animations[0].channels]


def test_cli_keys_land_on_taps_within_a_millisecond(work, capsys):
    (work / "taps.csv").write_text("# tapped by hand\nt\n" + "\n".join(map(str, TAPS)) + "\n")
    code, out, err = run(["retime", work / "bounce.gltf", work / "taps.csv", "--taps", "-o", work / "out.gltf",
                          "--report", work / "r.json"], capsys)
    assert code == 0, err
    assert "11 taps (one per key time" in out
    want = np.array(TAPS) - TAPS[0]
    for times in written_key_times(work):  # as the file holds them: 32-bit floats
        assert np.max(np.abs(times - want)) <= 1e-3
    rep = json.loads((work / "r.json").read_text())
    assert rep["mode"] == "keys" and rep["offset"] == -10.0 and len(rep["keys"]) == 22


def test_cli_taps_from_a_recordings_button_presses(work, capsys):
    # a recording at half speed: button down at each tap, up in between; positions are irrelevant
    t = np.sort(np.concatenate([np.array(TAPS), np.array(TAPS) + 0.05, [9.0]])) / 0.5
    b = np.zeros(t.shape[0], dtype=np.uint32)
    b[1::2] = 1
    s = make_samples(t, np.zeros_like(t), np.zeros_like(t), buttons=b)
    write_recording(work / "taps.perf", s, make_header({"name": "test pen"}, playback_speed=0.5))
    code, out, err = run(["retime", work / "bounce.gltf", work / "taps.perf", "--taps", "-o", work / "out.gltf"],
                         capsys)
    assert code == 0, err
    assert "button presses" in out
    for times in written_key_times(work):
        assert np.max(np.abs(times - (np.array(TAPS) - TAPS[0]))) <= 1e-3


@pytest.mark.parametrize("content, extra, message", [
    ("t\n1\n2\n3\n", [], "3 tap(s), too few: expected 11, one per key time"),
    ("t\n" + "\n".join(map(str, TAPS[:5] + [10.1] + TAPS[6:])) + "\n", [], "goes backwards"),
    ("time\n1\n", [], "has no column t"),
    ("t\n1\nsoon\n", [], "data line 3"),
    ("t\n" + "\n".join(map(str, TAPS)) + "\n", ["--ease"], "--ease cannot be used with --taps"),
    ("t\n" + "\n".join(map(str, TAPS)) + "\n", ["--pin", "1:1"], "--pin cannot be used with --taps"),
    ("t\n" + "\n".join(map(str, TAPS)) + "\n", ["--target", "Nobody"], "Nobody"),
])
def test_cli_bad_taps_one_line_exit_2(work, capsys, content, extra, message):
    (work / "taps.csv").write_text(content)
    code, out, err = run(["retime", work / "bounce.gltf", work / "taps.csv", "--taps", "-o", work / "out.gltf",
                          *extra], capsys)
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (work / "out.gltf").exists()


def test_cli_taps_recorded_with_perftime_record(work, capsys):
    """End to end: a simulated pen lifted once per traversal, recorded by 'perftime record', taps the keys."""
    url = "sim://figure8?rate=500&period=0.1&duration=1.16&pen=updown"  # pen down again every 0.1 s: 11 presses
    code, out, err = run(["record", url, "-o", work / "taps.perf"], capsys)
    assert code == 0, err
    code, out, err = run(["retime", work / "bounce.gltf", work / "taps.perf", "--taps", "-o", work / "out.gltf"],
                         capsys)
    assert code == 0, err
    assert "11 taps (one per key time, from the button presses of taps.perf)" in out
    for times in written_key_times(work):  # the sim's clock: presses 0.1 s apart to within its sample period
        assert np.max(np.abs(np.diff(times) - 0.1)) <= 2.5e-3
