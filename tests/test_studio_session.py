"""The studio's state without a window: takes, the match and its editing, undo, retakes, saving.

Takes are made from synthetic samples: the motion path's own screen
positions visited at a chosen timing (an ease-in/out or a constant speed
along its arc length), so the timing the session must recover is known.
"""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

from pathlib import Path

import numpy as np
import pytest

from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples
from perftime.studio.session import PLAYBACK_SPEEDS, Session, StudioError
from perftime.studio.tour import bundled_scene_copy
from replay.load import load_performance
from retime.errors import RetimeError
from scenefiles import load_scene
from retime.scene import Target

RATE = 200.0  # synthetic samples per second
KEY_TOL = 0.01  # s: new key times vs the chosen timing (samples are 5 ms apart)


# ---------------------------------------------------------------------- helpers
def smoothstep(u: np.ndarray) -> np.ndarray:
    return 3 * u**2 - 2 * u**3


def smoothstep_inv(f: np.ndarray) -> np.ndarray:
    u = np.linspace(0.0, 1.0, 200001)
    return np.interp(f, smoothstep(u), u)


PROFILES = {"ease": (smoothstep, smoothstep_inv), "linear": (lambda u: u, lambda f: f)}


def synthetic_samples(screen: np.ndarray, arc: np.ndarray, duration: float, profile: str = "ease",
                      t0: float = 100.0) -> np.ndarray:
    """Samples visiting ``screen`` (a path with arc length ``arc``) in ``duration`` s, at ``RATE`` Hz."""
    fwd, _ = PROFILES[profile]
    tau = np.arange(0.0, duration + 1e-9, 1.0 / RATE)
    a = arc[0] + fwd(tau / duration) * (arc[-1] - arc[0])
    s = empty_samples(tau.shape[0])
    s["t"] = t0 + tau
    s["x"] = np.interp(a, arc, screen[:, 0])
    s["y"] = np.interp(a, arc, screen[:, 1])
    s["flags"] = FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT
    return s


def whole_take(session: Session, duration: float = 3.0, profile: str = "ease", **kw):
    m = session.motion
    return session.make_take(synthetic_samples(m.screen, m.arc, duration, profile), **kw)


def expected_key_times(session: Session, duration: float, profile: str = "ease") -> np.ndarray:
    """Where the chosen timing puts each key: the time the take reaches the key's arc length."""
    _, inv = PROFILES[profile]
    m = session.motion
    f = m.arc[session.key_index] / m.arc[-1]
    return session.key_times[0] + inv(f) * duration


def world_path(scene, animation, name: str, t: np.ndarray) -> np.ndarray:
    return scene.world_points(Target(scene.node_index(name)), np.asarray(t, dtype=np.float64), animation)


def saved_key_times(path: Path, name: str = "Ball") -> tuple[np.ndarray, object]:
    sf = load_scene(path)
    anim = sf.scene.animation(None)
    chans = sf.scene.target_channels(Target(sf.scene.node_index(name)), anim)
    return np.unique(np.concatenate([c.curve.times for c in chans])), sf


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    return bundled_scene_copy(tmp_path)


@pytest.fixture
def session(scene: Path) -> Session:
    return Session(scene)


@pytest.fixture
def performed(session: Session) -> Session:
    session.perform(whole_take(session))
    return session


# ---------------------------------------------------------------------- opening
def test_session_opens_the_bundled_scene(session: Session, scene: Path) -> None:
    assert session.target_name == "Ball"
    assert session.candidates == ["Ball"]
    np.testing.assert_allclose(session.key_times, np.linspace(0.0, 5.0, 11))
    W, H = session.viewport
    scr = session.motion.screen
    assert (scr[:, 0] >= 0).all() and (scr[:, 0] <= W).all() and (scr[:, 1] >= 0).all() and (scr[:, 1] <= H).all()
    assert session.result is None and session.state.take is None
    assert not session.unsaved and not session.can_undo() and not session.can_redo()
    assert session.pairs() == []
    np.testing.assert_array_equal(session.current_key_times(), session.key_times)
    assert session.default_output() == scene.with_name("bounce-retimed.gltf")
    assert session.takes_dir() == scene.with_name("bounce.takes")
    assert session.next_take_path() == scene.with_name("bounce.takes") / "take-001.perf"
    h = session.recording_header()
    assert h["view"] == "front" and h["viewport"] == [1280, 720] and h["target"] == "Ball"


def test_bad_method_and_unknown_target_are_studio_errors(scene: Path) -> None:
    with pytest.raises(StudioError, match="method"):
        Session(scene, method="nope")
    s = Session(scene)
    with pytest.raises(StudioError, match="nope"):
        s.set_target("nope")
    assert s.target_name == "Ball"
    with pytest.raises(StudioError, match="nope"):
        s.set_view("nope")
    assert s.view_spec == "front"
    with pytest.raises(StudioError, match="method"):
        s.set_method("nope")


# ---------------------------------------------------------------------- performing
@pytest.mark.parametrize("profile, duration", [("ease", 3.0), ("linear", 2.0)])
def test_perform_recovers_the_performed_timing(session: Session, profile: str, duration: float) -> None:
    take = whole_take(session, duration, profile)
    assert take.t[0] == 0.0 and take.t[-1] == pytest.approx(duration)  # seconds from the first sample
    res = session.perform(take)
    new = session.current_key_times()
    np.testing.assert_allclose(new, expected_key_times(session, duration, profile), atol=KEY_TOL)
    assert new[0] == pytest.approx(0.0, abs=1e-9)  # the first key keeps its time
    assert np.all(np.diff(new) > 0)
    assert res.deviation["max_pixels"] < 1e-6  # the path is unchanged
    pairs = session.pairs()
    assert len(pairs) >= 3
    m = [p[0] for p in pairs]
    t = [p[1] for p in pairs]
    assert m == sorted(m) and t == sorted(t)
    assert m[0] == 0 and m[-1] == len(session.motion.t) - 1
    assert not any(p[3] for p in pairs)
    assert session.unsaved and session.can_undo()
    summ = session.summary()
    assert summ["keys_new"] == pytest.approx(new.tolist())
    assert summ["correspondences"] == len(pairs)


def test_playback_speed_half_scales_take_times(session: Session) -> None:
    assert 0.5 in PLAYBACK_SPEEDS
    m = session.motion
    smp = synthetic_samples(m.screen, m.arc, 4.0, "ease")
    full = session.make_take(smp)
    half = session.make_take(smp, speed=0.5)
    np.testing.assert_allclose(half.t, 0.5 * full.t)
    np.testing.assert_array_equal(half.xy, full.xy)
    assert half.speed == 0.5
    session.perform(half)
    # performed over 4 s while the animation played at half speed: it means 2 s of animation
    np.testing.assert_allclose(session.current_key_times(), expected_key_times(session, 2.0), atol=KEY_TOL)


def test_make_take_rejects_bad_input(session: Session) -> None:
    m = session.motion
    smp = synthetic_samples(m.screen, m.arc, 1.0)
    with pytest.raises(StudioError, match="usable sample"):
        session.make_take(smp[:1])
    with pytest.raises(StudioError, match="speed"):
        session.make_take(smp, speed=0.0)
    with pytest.raises(StudioError, match="span"):
        session.make_take(smp, span=(2.0, 1.0))
    invalid = smp.copy()
    invalid["flags"] = 0  # nothing valid
    with pytest.raises(StudioError, match="usable sample"):
        session.make_take(invalid)


def test_live_match_follows_the_pen(session: Session) -> None:
    m = session.motion
    smp = synthetic_samples(m.screen, m.arc, 3.0, "linear")
    half = smp[: smp.shape[0] // 2]
    xy = np.column_stack([half["x"], half["y"]])
    t = half["t"] - half["t"][0]
    live = None
    for n in range(10, half.shape[0] + 1, 10):  # as the window calls it: a few new samples each frame
        live = session.live_match(xy[:n], t[:n], live.progress if live else 0)
    # half the time at constant speed: half the arc length
    assert m.arc[live.progress] / m.arc[-1] == pytest.approx(0.5, abs=0.05)
    assert live.pairs, "the live match should find correspondences half way"
    assert all(0 <= mm <= live.progress and 0 <= tt < half.shape[0] for mm, tt, _c in live.pairs)


# ---------------------------------------------------------------------- editing the match
def pair_at_key(s: Session, nth: int = 0) -> tuple[int, int]:
    """(correspondence number, key number) of the ``nth`` inner correspondence that sits on a key."""
    keys = {int(i): k for k, i in enumerate(s.key_index)}
    found = [(n, keys[p[0]]) for n, p in enumerate(s.pairs()[1:-1], start=1) if p[0] in keys]
    assert len(found) > nth, "the bounce's keys (floor contacts, tops) should be matched features"
    return found[nth]


def test_a_correspondence_on_a_key_sets_its_time(performed: Session) -> None:
    s = performed
    n, k = pair_at_key(s, 1)
    take = s.state.take
    # the key's time is read off the take between samples (retime.follow); its correspondence sits on the
    # sample nearest to it
    half = 0.5 * float(np.max(np.diff(take.t)))
    assert s.current_key_times()[k] == pytest.approx(take.t[s.pairs()[n][1]], abs=half + 1e-9)


def test_move_pair_on_the_take_pins_it_and_changes_the_timing(performed: Session) -> None:
    s = performed
    before = s.current_key_times().copy()
    n0 = len(s.pairs())
    n, k = pair_at_key(s, 1)
    m, t, _c, _p = s.pairs()[n]
    n2 = s.move_pair(n, take_sample=t + 20)
    p = s.pairs()[n2]
    assert (p[0], p[1], p[3]) == (m, t + 20, True)
    assert s.state.pins == ((m, t + 20),)
    assert len(s.pairs()) == n0
    new = s.current_key_times()
    assert new[k] == pytest.approx(s.state.take.t[t + 20], abs=1e-9)  # a pin: exactly there
    # 0.1 s later than before, where the followed time lay within half a sample of the pair's sample
    half = 0.5 * float(np.max(np.diff(s.state.take.t)))
    assert new[k] - before[k] == pytest.approx(0.1, abs=half + 1e-6)
    assert s.state.label == f"move {n}"


def test_move_pair_on_the_path(performed: Session) -> None:
    s = performed
    before = s.current_key_times().copy()
    n, k = pair_at_key(s, 1)
    m, t, _c, _p = s.pairs()[n]
    n2 = s.move_pair(n, motion_sample=m - 30)
    assert s.pairs()[n2][:2] == (m - 30, t) and s.pairs()[n2][3]
    # the key is now reached after the moment the pin gives to an earlier point of the path
    assert s.current_key_times()[k] > before[k] + 1e-3


def test_add_pair_pins_a_new_correspondence(performed: Session) -> None:
    s = performed
    take = s.state.take
    pairs = s.pairs()
    # a new pair between two automatic ones, where they imply a slightly different moment
    (ma, ta, _, _), (mb, tb, _, _) = pairs[7], pairs[8]
    m, t = (ma + mb) // 2, (ta + tb) // 2 + 3
    n = s.add_pair(m, t)
    assert s.pairs()[n][:2] == (m, t) and s.pairs()[n][3]
    assert (m, t) in s.state.pins
    assert [p[:2] for p in s.pairs()[:5]] == [p[:2] for p in pairs[:5]]  # the match away from it stays
    assert s.result.correspondence.pairs[n].pinned
    # a pair added on a key gives that key the pinned take time
    n, k = pair_at_key(s, 2)
    kn = s.add_pair(int(s.key_index[k]), s.pairs()[n][1] + 8)
    assert s.current_key_times()[k] == pytest.approx(take.t[s.pairs()[kn][1]], abs=1e-9)
    assert len(s.state.pins) == 2


def test_remove_an_automatic_pair_drops_it(performed: Session) -> None:
    s = performed
    pairs = s.pairs()
    gone = pairs[4]
    s.remove_pair(4)
    after = s.pairs()
    assert len(after) == len(pairs) - 1
    assert gone[:2] not in [p[:2] for p in after]
    assert s.state.label == "delete 4"


def test_remove_a_pinned_pair_unpins_it(performed: Session) -> None:
    s = performed
    m5, t5, _c, _p = s.pairs()[5]
    n = s.move_pair(5, take_sample=t5 + 20)
    s.remove_pair(n)
    assert s.state.pins == ()
    assert (m5, t5 + 20) not in [p[:2] for p in s.pairs()]
    assert not any(p[3] for p in s.pairs())


def test_undo_and_redo_restore_exactly(performed: Session) -> None:
    s = performed

    def snap():
        return s.current_key_times().copy(), s.state.pins, [p[:2] for p in s.pairs()]

    history = [(s.key_times.copy(), (), []), snap()]  # opened, take
    pairs = s.pairs()
    n, _k = pair_at_key(s, 1)
    s.move_pair(n, take_sample=pairs[n][1] + 20)
    history.append(snap())
    s.add_pair((pairs[10][0] + pairs[11][0]) // 2, (pairs[10][1] + pairs[11][1]) // 2 + 4)
    history.append(snap())
    n, _k = pair_at_key(s, 3)
    s.remove_pair(n)
    history.append(snap())
    assert all(not np.array_equal(history[i][0], history[i + 1][0]) or history[i][1:] != history[i + 1][1:]
               for i in range(len(history) - 1))
    labels = []
    for k in range(len(history) - 1, 0, -1):
        labels.append(s.undo())
        keys, pins, pairs_k = history[k - 1]
        np.testing.assert_array_equal(s.current_key_times(), keys)
        assert s.state.pins == pins and [p[:2] for p in s.pairs()] == pairs_k
    assert labels == [f"delete {n}", "add correspondence", labels[2], "take"] and labels[2].startswith("move")
    assert s.result is None and s.state.take is None and not s.can_undo() and not s.unsaved
    with pytest.raises(StudioError, match="nothing to undo"):
        s.undo()
    for k in range(1, len(history)):
        s.redo()
        keys, pins, pairs_k = history[k]
        np.testing.assert_array_equal(s.current_key_times(), keys)
        assert s.state.pins == pins and [p[:2] for p in s.pairs()] == pairs_k
    with pytest.raises(StudioError, match="nothing to redo"):
        s.redo()
    # an edit after an undo drops the redo history
    s.undo()
    s.remove_pair(3)
    assert not s.can_redo()


def test_edits_that_cannot_be_done_raise_and_change_nothing(performed: Session) -> None:
    s = performed
    n5, _k = pair_at_key(s, 1)
    m5, t5, _c, _p = s.pairs()[n5]
    s.move_pair(n5, take_sample=t5 + 20)
    keys, pins, depth, state = s.current_key_times().copy(), s.state.pins, len(s._undo), s.state
    m3 = s.pairs()[n5 - 2][0]
    with pytest.raises(StudioError, match="cross"):
        s.add_pair(m3, t5 + 40)  # earlier on the path, later on the take than the pin
    with pytest.raises(StudioError, match="end of the match"):
        s.remove_pair(0)
    with pytest.raises(StudioError, match="end of the match"):
        s.remove_pair(len(s.pairs()) - 1)
    with pytest.raises(StudioError, match="no correspondence 99"):
        s.remove_pair(99)
    with pytest.raises(StudioError, match="outside the take"):
        s.move_pair(4, take_sample=10**6)
    with pytest.raises(StudioError, match="outside"):
        s.add_pair(10**6, 3)
    assert s.state is state and len(s._undo) == depth and s.state.pins == pins
    np.testing.assert_array_equal(s.current_key_times(), keys)
    # the editor was left as it was: the next edit works from the same pins
    s.remove_pair(2)
    assert s.state.pins == pins


def test_nothing_to_do_before_a_take(session: Session, tmp_path: Path) -> None:
    with pytest.raises(StudioError, match="nothing to undo"):
        session.undo()
    with pytest.raises(StudioError, match="nothing to redo"):
        session.redo()
    with pytest.raises(StudioError, match="nothing to save"):
        session.save()
    with pytest.raises(StudioError, match="no take"):
        session.export_take(tmp_path / "t.csv")
    with pytest.raises(StudioError, match="perform first"):
        session.add_pair(10, 1)
    with pytest.raises(StudioError, match="perform first"):
        session.remove_pair(1)
    assert not (tmp_path / "bounce-retimed.gltf").exists()


def test_set_method_rematches_and_keeps_pins(performed: Session) -> None:
    s = performed
    t5 = s.pairs()[5][1]
    s.move_pair(5, take_sample=t5 + 20)
    pins = s.state.pins
    s.set_method("minmax")
    assert s.method == "minmax" and s.result.correspondence.method == "minmax"
    assert s.state.pins == pins and pins[0] in [p[:2] for p in s.pairs() if p[3]]
    assert s.undo() == "method minmax"
    assert s.state.pins == pins


# ---------------------------------------------------------------------- saving
def test_save_writes_the_retimed_scene_beside_the_input(performed: Session, scene: Path) -> None:
    s = performed
    original = scene.read_bytes()
    s.move_pair(5, take_sample=s.pairs()[5][1] + 15)  # save an edited match, not only the take
    out = s.save()
    assert out == scene.with_name("bounce-retimed.gltf") and out.exists()
    assert s.last_saved == out and not s.unsaved and s.summary()["saved"] == str(out)
    assert scene.read_bytes() == original
    keys, sf = saved_key_times(out)
    np.testing.assert_allclose(keys, s.current_key_times(), atol=1e-6)  # glTF stores float32 times
    # the same spatial path: the retimed ball at warp(t) is where the original was at t
    t = np.linspace(0.0, 5.0, 501)
    old = world_path(s.scene, s.animation, "Ball", t)
    new = world_path(sf.scene, sf.scene.animation(None), "Ball", s.warp(t))
    size = float(np.ptp(old, axis=0).max())
    np.testing.assert_allclose(new, old, atol=1e-5 * size)
    # the session's own retimed scene is the one written
    mine = world_path(s.current_scene(), s.current_animation(), "Ball", s.warp(t))
    np.testing.assert_allclose(new, mine, atol=1e-5 * size)


def test_save_again_after_an_edit_overwrites_its_own_output(performed: Session) -> None:
    s = performed
    first = s.save()
    s.remove_pair(3)
    assert s.unsaved
    assert s.save() == first
    keys, _ = saved_key_times(first)
    np.testing.assert_allclose(keys, s.current_key_times(), atol=1e-6)
    s.undo()
    assert s.unsaved  # the state on disk is not this one
    s.redo()
    assert not s.unsaved


def test_save_refuses_the_input_file_unless_forced(performed: Session, scene: Path) -> None:
    s = performed
    original = scene.read_bytes()
    with pytest.raises((StudioError, RetimeError), match="input file"):
        s.save(scene)
    assert scene.read_bytes() == original and s.unsaved and s.last_saved is None
    assert s.save(scene, force=True) == scene
    keys, _ = saved_key_times(scene)
    np.testing.assert_allclose(keys, s.current_key_times(), atol=1e-6)


def test_export_take_writes_a_readable_performance_csv(session: Session, tmp_path: Path) -> None:
    m = session.motion
    session.perform(session.make_take(synthetic_samples(m.screen, m.arc, 4.0), speed=0.5))
    (tmp_path / "exports").mkdir()
    out = session.export_take(tmp_path / "exports" / "take.csv")
    assert out == tmp_path / "exports" / "take.csv"
    samples, meta = load_performance(out)
    take = session.state.take
    assert meta["format"] == "csv"
    np.testing.assert_allclose(samples["t"], take.t, atol=1e-9)  # already at full speed
    np.testing.assert_allclose(np.column_stack([samples["x"], samples["y"]]), take.xy, atol=1e-6)
    with pytest.raises(Exception):
        session.export_take(out)  # never over an existing file unless asked
    session.export_take(out, overwrite=True)


# ---------------------------------------------------------------------- partial retakes
def _retake(s: Session, span, overlap: float, duration: float):
    i0, i1 = s.span_limits(span, overlap)
    m = s.motion
    smp = synthetic_samples(m.screen[i0 : i1 + 1], m.arc[i0 : i1 + 1], duration, "linear")
    return s.make_take(smp, span=span, overlap=overlap), (i0, i1)


@pytest.mark.parametrize("from_take", [True, False], ids=["after-a-take", "from-the-original"])
def test_partial_retake_keeps_keys_before_and_shifts_keys_after(session: Session, from_take: bool) -> None:
    s = session
    if from_take:
        s.perform(whole_take(s, 3.0, "ease"))
    base = s.current_key_times().copy()
    span, overlap, duration = (2.0, 3.0), 0.2, 1.7
    take, (i0, i1) = _retake(s, span, overlap, duration)
    s.perform(take)
    new = s.current_key_times()
    kt = s.key_times
    before = kt < span[0] - overlap
    after = kt > span[1] + overlap
    assert before.sum() == 4 and after.sum() == 4  # keys 0..3 and 7..10
    np.testing.assert_array_equal(new[before], base[before])
    shift = new[after] - base[after]
    assert np.ptp(shift) < 1e-9, shift
    assert abs(shift[0]) > 0.05  # the span was performed at another speed: later keys moved
    # the span lasts as long as it was performed (constant speed over the sub-path)
    m = s.motion
    ka, kb = s.key_index[4], s.key_index[6]
    want = duration * (m.arc[kb] - m.arc[ka]) / (m.arc[i1] - m.arc[i0])
    assert new[6] - new[4] == pytest.approx(want, abs=0.02)
    # the match lies inside the performed sub-path, and can be edited there
    pairs = s.pairs()
    assert pairs and all(i0 <= p[0] <= i1 for p in pairs)
    assert s.state.take.span == span and s.state.label == "retake 2-3 s"
    with pytest.raises(StudioError, match="outside the span"):
        s.add_pair(10, 3)
    n = s.move_pair(2, take_sample=pairs[2][1] + 5)
    assert s.pairs()[n][3]
    np.testing.assert_array_equal(s.current_key_times()[before], base[before])
    s.undo()
    s.undo()
    np.testing.assert_array_equal(s.current_key_times(), base)


# ---------------------------------------------------------------------- views and targets
def test_set_view_keeps_the_timing_but_not_the_editable_take(performed: Session) -> None:
    s = performed
    keys = s.current_key_times().copy()
    front = s.motion.screen.copy()
    s.set_view("side")
    assert s.view_spec == "side" and not np.array_equal(s.motion.screen[:50], front[:50])
    np.testing.assert_array_equal(s.current_key_times(), keys)
    assert s.unsaved and s.pairs() == []
    with pytest.raises(StudioError, match="perform first"):
        s.remove_pair(2)
    for spec in ("top", "fit", "orbit:30,20", "Camera", "front"):
        s.set_view(spec)
        assert s.motion.arc[-1] > 0
    np.testing.assert_array_equal(s.current_key_times(), keys)


def test_undo_of_a_view_change_brings_its_view_back(performed: Session) -> None:
    s = performed
    front = s.motion.screen.copy()
    s.set_view("side")
    s.undo()
    assert s.state.take is not None and s.pairs()
    assert s.view_spec == "front"
    np.testing.assert_array_equal(s.motion.screen, front)


TWO_NODES = (Path(__file__).parent / "fixtures" / "studio" / "two-nodes.perftime.json").read_text()


@pytest.fixture
def two_nodes(tmp_path: Path) -> Session:
    p = tmp_path / "two.perftime.json"
    p.write_text(TWO_NODES)
    return Session(p)


def test_targets_of_a_two_node_scene(two_nodes: Session) -> None:
    s = two_nodes
    assert s.candidates == ["Ball", "Box"] and s.target_name == "Ball"  # Ball moves most
    paths = s.candidate_paths()
    assert set(paths) == {"Ball", "Box"}
    assert s.pick_target(tuple(paths["Box"][200])) == "Box"
    assert s.pick_target((5.0, 5.0)) is None
    s.perform(whole_take(s, 2.0))
    ball_path = s.motion.screen.copy()
    s.set_target("Box")
    assert s.target_name == "Box" and s.result is None and s.state.take is None
    np.testing.assert_array_equal(s.key_times, [0.0, 1.5, 3.0])
    assert not np.array_equal(s.motion.screen[:100], ball_path[:100])
    s.perform(whole_take(s, 1.0, "linear"))
    np.testing.assert_allclose(s.current_key_times(), expected_key_times(s, 1.0, "linear"), atol=KEY_TOL)
    out = s.save()
    assert out.name == "two.perftime-retimed.json"
    keys, _ = saved_key_times(out, "Box")
    np.testing.assert_allclose(keys, s.current_key_times(), atol=1e-9)


def test_undo_after_retargeting_brings_the_old_target_back(two_nodes: Session) -> None:
    s = two_nodes
    s.perform(whole_take(s, 2.0))
    keys = s.current_key_times().copy()
    s.set_target("Box")
    s.undo()
    assert s.target_name == "Ball"
    np.testing.assert_array_equal(s.current_key_times(), keys)


def test_work_of_an_old_target_counts_as_unsaved(two_nodes: Session) -> None:
    s = two_nodes
    s.perform(whole_take(s, 2.0))
    s.set_target("Box")
    assert s.result is None and s.unsaved  # undo can bring the Ball's retiming back: quitting must ask
    s.undo()
    s.save()
    s.redo()
    assert not s.unsaved  # the newest retiming (Ball's) is saved


def test_saving_over_the_input_says_how_to_allow_it(performed: Session) -> None:
    with pytest.raises(StudioError, match="never saves over it"):
        performed.save(performed.scene_path)


def test_a_take_of_another_path_is_flagged_as_retime_would_refuse_it(session: Session, performed: Session) -> None:
    # the studio shows the same doubts `perftime retime` exits 3 on (retime.retime.fit_warnings)
    assert performed.fit_warnings() == []
    m = session.motion
    # a circle where the path is a row of bounces
    a = np.linspace(0, 2 * np.pi, 600)
    c = m.screen.mean(axis=0)
    r = 0.3 * float(np.ptp(m.screen[:, 0]))
    circle = np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(circle, axis=0), axis=1))])
    session.perform(session.make_take(synthetic_samples(circle, arc, 3.0, "ease")))
    doubts = session.fit_warnings()
    assert doubts, "a circle traced over a bounce must look doubtful"
