"""The studio window driven headless: real pygame events posted to the queue, one frame at a time.

Every test builds a :class:`Studio` on a copy of the bundled bouncing ball
with a :class:`ManualClock`, so a take of ``period`` seconds lasts
``60 * period`` frames however fast the machine is, and the results do not
depend on timing.
"""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pathlib import Path

import numpy as np
import pygame
import pytest

from perftime.studio.app import ARMED, EDIT, LOOK, ORBIT, RECORDING, SPAN, Studio
from perftime.studio.session import Session
from perftime.studio.tour import Driver, ManualClock, bundled_scene_copy
from replay.load import load_performance
from scenefiles import load_scene
from retime.scene import Target

SIM = "sim:path?period=2&profile=ease&rate=200&seed=1"
SIM_SHORT = "sim:path?period=1&profile=ease&rate=200&seed=2"


# ---------------------------------------------------------------------- harness
@pytest.fixture
def scene(tmp_path: Path) -> Path:
    return bundled_scene_copy(tmp_path)


@pytest.fixture
def open_studio():
    """``open_studio(session, **kw) -> (studio, driver)``; closes the window afterwards."""
    made: list[Studio] = []

    def make(session: Session, **kw) -> tuple[Studio, Driver]:
        kw.setdefault("clock", ManualClock())
        st = Studio(session, **kw)
        pygame.event.clear()
        made.append(st)
        d = Driver(st)
        d.frames(1)
        return st, d

    yield make
    for st in made:
        st.close()
    pygame.display.quit()


def perform(st: Studio, d: Driver, max_frames: int = 1000) -> None:
    """P, then let the simulated pen trace the path until the take is matched."""
    d.key("p")
    assert st.mode in (ARMED, RECORDING)
    d.wait_until(lambda: st.mode == LOOK, max_frames)
    d.frames(1)
    assert st.s.result is not None, st.message


def pair_at_key(s: Session, nth: int = 0) -> tuple[int, int]:
    """(correspondence number, key number) of the ``nth`` inner correspondence on a key."""
    keys = {int(i): k for k, i in enumerate(s.key_index)}
    found = [(n, keys[p[0]]) for n, p in enumerate(s.pairs()[1:-1], start=1) if p[0] in keys]
    assert len(found) > nth, s.pairs()
    return found[nth]


def saved_keys(path: Path, name: str = "Ball") -> tuple[np.ndarray, object]:
    sf = load_scene(path)
    anim = sf.scene.animation(None)
    chans = sf.scene.target_channels(Target(sf.scene.node_index(name)), anim)
    return np.unique(np.concatenate([c.curve.times for c in chans])), sf


def check_saved(s: Session, path: Path) -> None:
    """The file has the session's new key times and the original spatial path."""
    keys, sf = saved_keys(path, s.target_name)
    np.testing.assert_allclose(keys, s.current_key_times(), atol=1e-6)
    lo, hi = s.time_range(retimed=False)
    t = np.linspace(lo, hi, 401)
    tg = Target(s.scene.node_index(s.target_name))
    old = s.scene.world_points(tg, t, s.animation)
    new = sf.scene.world_points(Target(sf.scene.node_index(s.target_name)), s.warp(t), sf.scene.animation(None))
    np.testing.assert_allclose(new, old, atol=1e-5 * float(np.ptp(old, axis=0).max()))


def _centre(rect) -> tuple[int, int]:
    x, y, w, h = rect
    return int(x + w / 2), int(y + h / 2)


def pixels(st: Studio, rect=None) -> np.ndarray:
    a = pygame.surfarray.array3d(st.surface)  # (w, h, 3)
    if rect is None:
        return a
    x, y, w, h = (int(v) for v in rect)
    return a[x : x + w, y : y + h]


# ---------------------------------------------------------------------- a whole session
def test_a_whole_session_with_a_simulated_pen(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM)
    assert st.mode == LOOK and st.input.name.startswith("simulated pen")

    # perform: the pen traces the path in 2 s; the match is drawn while it moves
    d.key("p")
    d.frames(70)
    assert st.mode == RECORDING
    assert st.live is not None and st.live.pairs and st.live.progress > 0
    d.wait_until(lambda: st.mode == LOOK, 500)
    d.frames(1)
    assert s.result is not None and "correspondences" in st.message and st.message_level == "info"
    take_file = scene.with_name("bounce.takes") / "take-001.perf"
    assert take_file.exists() and s.state.take.path == take_file
    samples, meta = load_performance(take_file)
    assert samples.shape[0] >= 300 and meta["complete"]
    assert meta["header"]["view"] == "front" and meta["header"]["viewport"] == [1280, 720]
    assert meta["header"]["target"] == "Ball" and meta["header"]["scene"] == str(scene.resolve())
    keys = s.current_key_times()
    assert keys[0] == pytest.approx(0.0, abs=1e-9) and keys[-1] == pytest.approx(2.0, abs=0.02)
    assert np.all(np.diff(keys) > 0)
    pairs = s.pairs()
    assert len(pairs) >= 5 and not any(p[3] for p in pairs)

    # fix the match: drag a take marker (by its number) along the take
    d.key("e")
    assert st.mode == EDIT
    n, k = pair_at_key(s, 1)
    m, t, _c, _p = pairs[n]
    ts = st.timing_screen()
    j = t + 12
    d.drag_view(st.match_labels()[n][1], ts[j])  # where its number is drawn
    assert len(s.state.pins) == 1
    pm, pt = s.state.pins[0]
    assert pm == m and abs(pt - j) <= 2
    assert st.selected is not None and s.pairs()[st.selected][3]
    assert s.current_key_times()[k] == pytest.approx(s.state.take.t[pt], abs=1e-9)
    after_drag = s.current_key_times().copy()

    # select another one by clicking its point on the path, delete it
    n2, _k2 = pair_at_key(s, 3)
    before = [p[:2] for p in s.pairs()]
    depth = len(s._undo)
    d.click_view(s.motion.screen[s.pairs()[n2][0]])
    assert st.selected == n2 and len(s._undo) == depth  # a click selects, it does not edit
    d.key("delete")
    assert st.selected is None and len(s.pairs()) == len(before) - 1
    assert before[n2] not in [p[:2] for p in s.pairs()]
    after_delete = s.current_key_times().copy()

    # undo, redo
    d.ctrl("z")
    assert [p[:2] for p in s.pairs()] == before
    np.testing.assert_array_equal(s.current_key_times(), after_drag)
    assert st.message.startswith("undone")
    d.ctrl("y")
    np.testing.assert_array_equal(s.current_key_times(), after_delete)
    assert st.message.startswith("redone")
    d.key("escape")
    d.key("escape")
    assert st.mode == LOOK

    # preview: Space plays, frames advance the preview time at the preview speed
    lo, hi = s.time_range()
    d.key("home")
    assert st.preview_t == lo
    d.key("space")
    assert st.playing
    d.frames(30)
    assert st.preview_t == pytest.approx(lo + 31 / 60, abs=1e-9)
    d.key("-")
    assert st.preview_speed == 0.5
    t0 = st.preview_t
    d.frames(12)
    assert st.preview_t == pytest.approx(t0 + 12 / 120, abs=1e-9)
    d.key("space")
    assert not st.playing
    t1 = st.preview_t
    d.frames(5)
    assert st.preview_t == t1

    # compare: the original's hollow dot is drawn too
    plain = pixels(st, st.layout.canvas)
    d.key("c")
    assert st.compare
    assert not np.array_equal(pixels(st, st.layout.canvas), plain)
    d.key("c")
    assert np.array_equal(pixels(st, st.layout.canvas), plain)

    # save
    assert s.unsaved
    d.ctrl("s")
    out = scene.with_name("bounce-retimed.gltf")
    assert s.last_saved == out and out.exists() and not s.unsaved
    assert st.message == f"saved {out}"
    check_saved(s, out)
    d.key("q")
    assert not st.running  # saved: quits at once


@pytest.mark.parametrize("slower", [0, 2], ids=["1x", "0.5x"])
def test_a_recorded_take_retimes_the_same_through_the_cli(scene: Path, open_studio, tmp_path: Path,
                                                          slower: int) -> None:
    from perftime.cli import main

    s = Session(scene)
    st, d = open_studio(s, device=SIM)
    for _ in range(slower):
        d.key("[")
    speed = [1.0, 0.75, 0.5][slower]
    assert st.speed == speed
    perform(st, d)
    take = s.state.take
    assert take.speed == speed and take.t[-1] == pytest.approx(2.0 * speed, abs=0.02)
    studio_keys = s.current_key_times().copy()
    _samples, meta = load_performance(take.path)
    assert meta["playback_speed"] == speed
    out = tmp_path / "cli-out.gltf"
    assert main(["retime", str(scene), str(take.path), "-o", str(out)]) == 0
    cli_keys, _ = saved_keys(out)
    np.testing.assert_allclose(cli_keys, studio_keys, atol=1e-6)


def test_a_take_drawn_with_the_mouse(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s)  # the default input: the mouse in the window
    assert st.input.name == "mouse"
    d.key("p")
    assert st.mode == ARMED  # waits for the button
    d.frames(10)
    assert st.mode == ARMED
    # trace the path evenly in sample index, i.e. at the animation's own (uniform) pace, in 2 s
    d.draw_with_mouse(s.motion.screen, 2.0)
    assert st.mode == LOOK and s.result is not None, st.message
    take = s.state.take
    dur = float(take.t[-1])
    assert dur == pytest.approx(2.0, abs=0.05)
    assert np.all(np.diff(take.t) >= 0) and take.t.shape[0] >= 100
    # the mouse's samples are where the path is (window pixels mapped back to the viewport)
    gap = take.xy[:, None, :] - s.motion.screen[None, :, :]
    assert np.hypot(gap[..., 0], gap[..., 1]).min(axis=1).max() < 1.5  # rounding to whole window pixels
    # keyed every 0.5 s at an even pace, traced at an even pace: the keys stay evenly spaced
    np.testing.assert_allclose(s.current_key_times(), s.key_times * dur / 5.0, atol=0.05)
    _samples, meta = load_performance(take.path)
    assert meta["header"]["device"]["scheme"] == "mouse"
    assert meta["header"]["view"] == "front"


def test_escape_leaves_every_mode(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s)
    path = s.motion.screen

    d.key("h")
    assert st.help
    d.key("escape")
    assert not st.help and st.mode == LOOK

    d.key("p")
    assert st.mode == ARMED
    d.key("escape")
    assert st.mode == LOOK and st.message == "perform cancelled"

    # recording, with the button still held: Esc cancels the take; releasing afterwards does nothing
    d.key("p")
    d.move(d.window_pos(path[0]))
    d.press(d.window_pos(path[0]))
    for i in range(10, 400, 10):
        d.move(d.window_pos(path[i]))
    assert st.mode == RECORDING
    d.key("escape")
    assert st.mode == LOOK and st.message.startswith("take cancelled")
    assert s.result is None and s.state.take is None and not s.can_undo() and st.take_parts == []
    d.move(d.window_pos(path[450]))
    d.release(d.window_pos(path[500]), 3)
    assert st.mode == LOOK and s.result is None and st.message.startswith("take cancelled")

    # a short take, to have something to fix
    d.key("p")
    d.draw_with_mouse(path, 1.0)
    assert s.result is not None
    d.key("e")
    assert st.mode == EDIT
    d.click_view(path[s.pairs()[2][0]])
    assert st.selected == 2
    d.key("escape")
    assert st.mode == EDIT and st.selected is None  # first Esc clears the selection
    d.key("escape")
    assert st.mode == LOOK

    d.key("k")
    assert st.mode == SPAN
    d.click_view(path[s.key_index[2]])
    assert st.span_first == 2
    d.key("escape")
    assert st.mode == LOOK and st.span_first is None and st.span is None

    d.key("o")
    assert st.mode == ORBIT and s.view_spec.startswith("orbit:")
    d.key("escape")
    assert st.mode == LOOK

    d.key("space")
    assert st.playing
    d.key("escape")
    assert not st.playing and st.mode == LOOK


def test_views_cycle_and_orbit(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s)
    specs = s.view_specs()
    assert specs[:5] == ["front", "side", "top", "fit", "orbit:30,20"] and "Camera" in specs
    seen = []
    for _ in specs:
        before = s.motion.screen.copy()
        d.key("v")
        assert st.message_level != "error", st.message
        seen.append(s.view_spec)
        assert s.motion.arc[-1] > 0
        assert not np.array_equal(s.motion.screen, before) or s.view_spec == "fit"  # fit = front here
    assert seen == specs[1:] + specs[:1]
    # orbit: arrows turn the view, a drag turns it, Enter leaves
    d.key("o")
    assert st.mode == ORBIT and s.view_spec == "orbit:30,20"
    d.key("left")
    d.key("up")
    assert s.view_spec == "orbit:25,25"
    c = st.layout.canvas
    a, b = (c[0] + 200, c[1] + 200), (c[0] + 260, c[1] + 220)
    d.move(a, 0)
    d.press(a)
    d.move(b)
    d.release(b)
    assert s.view_spec == "orbit:49,33" and st.mode == ORBIT
    d.key("return")
    assert st.mode == LOOK and s.view_spec == "orbit:49,33"
    # the orbit view is offered by V from now on
    assert "orbit:49,33" in s.view_specs()


def test_a_view_change_keeps_the_timing_but_the_take_cannot_be_fixed(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT, record=False)
    perform(st, d)
    keys = s.current_key_times().copy()
    assert s.state.take.path is None  # --no-record
    assert not s.takes_dir().exists()
    d.key("v")
    assert s.view_spec == "side" and "cannot be fixed in this view" in st.message
    np.testing.assert_array_equal(s.current_key_times(), keys)
    d.key("e")
    assert st.mode == LOOK and st.message_level == "error" and "Ctrl+Z goes back to it" in st.message
    d.ctrl("s")
    check_saved(s, s.last_saved)


TWO_NODES = (Path(__file__).parent / "fixtures" / "studio" / "two-nodes.perftime.json").read_text()


def test_changing_the_target(scene: Path, tmp_path: Path, open_studio) -> None:
    # the bounce has one movable node: nothing to choose there
    assert Session(scene).candidates == ["Ball"]
    p = tmp_path / "two.perftime.json"
    p.write_text(TWO_NODES)
    s = Session(p)
    assert s.candidates == ["Ball", "Box"] and s.target_name == "Ball"
    st, d = open_studio(s, device=SIM_SHORT)
    d.key("t")
    assert s.target_name == "Box" and st.message.startswith("target Box")
    np.testing.assert_array_equal(s.key_times, [0.0, 1.5, 3.0])
    d.key("t")
    assert s.target_name == "Ball"
    # click the other node's row in the panel, then the current one's (nothing happens)
    rows = {a: r for r, a in st.panel_hits}
    assert {("target", "Ball"), ("target", "Box"), ("view",), ("method",)} <= set(rows)
    d.press(_centre(rows[("target", "Box")]))
    d.release(_centre(rows[("target", "Box")]))
    assert s.target_name == "Box"
    rows = {a: r for r, a in st.panel_hits}
    d.press(_centre(rows[("target", "Box")]))
    d.release(_centre(rows[("target", "Box")]))
    assert s.target_name == "Box"
    d.press(_centre(rows[("view",)]))
    d.release(_centre(rows[("view",)]))
    assert s.view_spec == "side"
    d.press(_centre(rows[("method",)]))
    d.release(_centre(rows[("method",)]))
    assert s.method == "minmax"
    d.key("t")
    assert s.target_name == "Ball"
    s.set_view("front")
    d.frames(1)
    # click on the dim path of the other node
    box = s.candidate_paths()["Box"]
    d.click_view(box[len(box) // 2])
    assert s.target_name == "Box"
    # ... and perform it
    perform(st, d)
    assert s.result is not None and s.state.take.path.parent == p.with_name("two.perftime.takes")
    d.ctrl("s")
    assert s.last_saved == p.with_name("two.perftime-retimed.json")
    check_saved(s, s.last_saved)


def test_t_with_a_single_movable_node_keeps_the_retiming(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT, record=False)
    perform(st, d)
    keys = s.current_key_times().copy()
    d.key("t")
    assert s.result is not None and s.can_undo()
    np.testing.assert_array_equal(s.current_key_times(), keys)


def test_quit_with_unsaved_work_asks_once(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT, record=False)
    perform(st, d)
    assert s.unsaved
    d.key("q")
    assert st.running and st.quit_armed and st.message_level == "warn" and "not saved" in st.message
    d.key("space")  # anything else in between: the question is asked again
    assert not st.quit_armed
    d.post(pygame.QUIT)  # closing the window asks too
    d.frames(1)
    assert st.running and st.quit_armed
    d.post(pygame.QUIT)
    d.st.clock.advance(d.dt)
    assert st.step(dt=d.dt) is False
    assert not s.last_saved


def test_quit_without_a_take_does_not_ask(scene: Path, open_studio) -> None:
    st, d = open_studio(Session(scene))
    d.key("q")
    assert not st.running


def test_resizing_the_window_redraws_and_relayouts(scene: Path, open_studio, tmp_path: Path) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT, record=False)
    perform(st, d)
    big = st.layout
    assert (big.w, big.h) == (1400, 880)
    for size in [(800, 500), (1700, 1000), (640, 900)]:
        pygame.display.set_mode(size, pygame.RESIZABLE)
        d.frames(1)
        L = st.layout
        assert (L.w, L.h) == size and st.message_level == "info", st.message
        assert L.canvas[0] + L.canvas[2] <= L.panel[0] and L.canvas[1] + L.canvas[3] <= L.timeline[1]
        # the whole viewport (and the path in it) is inside the canvas
        for corner in [(0, 0), s.viewport]:
            x, y = st.to_window(np.array(corner, dtype=float))
            assert L.canvas[0] - 1 <= x <= L.canvas[0] + L.canvas[2] + 1
            assert L.canvas[1] - 1 <= y <= L.canvas[1] + L.canvas[3] + 1
        shot = pygame.image.load(str(st.screenshot(tmp_path / f"{size[0]}x{size[1]}.png")))
        assert shot.get_size() == size
    assert st.layout.scale != big.scale and st.layout.ui != big.ui
    # hit testing follows the new layout: drag a take marker in the resized window
    d.key("e")
    n, _k = pair_at_key(s, 1)
    m, t, _c, _p = s.pairs()[n]
    ts = st.timing_screen()
    d.drag_view(st.match_labels()[n][1], ts[t + 10])  # where its number is drawn
    assert len(s.state.pins) == 1 and s.state.pins[0][0] == m and abs(s.state.pins[0][1] - (t + 10)) <= 3


def test_screenshot_is_a_png_of_the_window(scene: Path, open_studio, tmp_path: Path) -> None:
    st, d = open_studio(Session(scene), size=(1000, 700))
    d.key("h")
    out = st.screenshot(tmp_path / "shots" / "help.png")
    assert out == tmp_path / "shots" / "help.png"
    img = pygame.image.load(str(out))
    assert img.get_size() == (1000, 700) == st.surface.get_size()
    a = pygame.surfarray.array3d(img).reshape(-1, 3).astype(np.int64)
    assert len(np.unique(a[:, 0] << 16 | a[:, 1] << 8 | a[:, 2])) > 20  # text, paths: not one colour
    assert not list(out.parent.glob(".*tmp*"))  # written atomically, nothing left behind


def test_partial_retake_in_the_window(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT)
    perform(st, d)
    base = s.current_key_times().copy()
    d.key("k")
    assert st.mode == SPAN
    d.click_view(s.motion.screen[s.key_index[4]])
    d.click_view(s.motion.screen[s.key_index[6]])
    assert st.mode == LOOK and st.span == (2.0, 3.0) and st.overlap == pytest.approx(0.2)
    d.key(".")
    assert st.overlap == pytest.approx(0.3)
    d.key(",")
    assert st.overlap == pytest.approx(0.2)
    perform(st, d)
    take = s.state.take
    assert take.span == (2.0, 3.0) and take.overlap == pytest.approx(0.2)
    assert take.path == scene.with_name("bounce.takes") / "take-002.perf"
    new = s.current_key_times()
    before, after = s.key_times < 1.8, s.key_times > 3.2
    np.testing.assert_array_equal(new[before], base[before])
    shift = new[after] - base[after]
    assert np.ptp(shift) < 1e-9
    i0, i1 = s.span_limits((2.0, 3.0), 0.2)
    assert all(i0 <= p[0] <= i1 for p in s.pairs())
    _samples, meta = load_performance(take.path)
    assert meta["header"]["extra"]["studio"]["span"] == [2.0, 3.0]
    assert meta["header"]["extra"]["studio"]["overlap"] == pytest.approx(0.2)
    # on its own it cannot time the whole animation: the command line says so instead of retiming wrongly
    from perftime.cli import main

    assert main(["retime", str(scene), str(take.path), "-o", str(scene.with_name("x.gltf"))]) == 2
    assert not scene.with_name("x.gltf").exists()
    d.key("escape")  # clears the span
    assert st.span is None
    d.ctrl("z")
    np.testing.assert_array_equal(s.current_key_times(), base)


def test_export_delete_without_selection_and_method_cycle(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT)
    perform(st, d)
    d.ctrl("e")
    csv = scene.with_name("bounce.takes") / "take-001.csv"
    assert csv.exists() and st.message == f"take exported to {csv}"
    samples, _meta = load_performance(csv)
    np.testing.assert_allclose(samples["t"], s.state.take.t, atol=1e-9)
    d.ctrl("e")
    assert (csv.parent / "take-001-2.csv").exists()
    d.key("e")
    d.key("delete")
    assert st.message_level == "error" and "select a correspondence first" in st.message
    keys = s.current_key_times().copy()
    d.key("m")
    assert s.method == "minmax" and st.message.startswith("method minmax")
    assert s.result.correspondence.method == "minmax"
    d.ctrl("z")
    assert s.method == "minmax"  # the method setting stays; the match goes back
    np.testing.assert_array_equal(s.current_key_times(), keys)


def test_clicking_a_number_only_selects_it(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT, record=False)
    perform(st, d)
    d.key("e")
    n, _k = pair_at_key(s, 1)
    m, t, _c, _p = s.pairs()[n]
    depth = len(s._undo)
    keys = s.current_key_times().copy()
    d.click_view(st.match_labels()[n][1])
    assert st.selected == n
    assert len(s._undo) == depth and s.state.pins == ()
    np.testing.assert_array_equal(s.current_key_times(), keys)


def test_space_starts_and_stops_a_take_on_an_input_without_contact(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device="sim:path?period=1.5&pen=hover&rate=200&seed=4", record=False)
    assert not st.input.has_contact
    d.key("p")
    d.frames(10)
    assert st.mode == ARMED  # hovering: nothing starts by itself
    d.key("space")
    assert st.mode == RECORDING
    d.frames(40)
    assert st.mode == RECORDING
    d.key("space")
    assert st.mode == LOOK and s.result is not None, st.message
    # from Space to Space: 42 frames of a pen that left 10 frames before
    assert s.state.take.t[-1] == pytest.approx(41 / 60, abs=0.02)


def test_timeline_scrubbing_and_frame_steps(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device=SIM_SHORT, record=False)
    perform(st, d)
    lo, hi = s.time_range()
    x, y, w, h = st.layout.timeline
    tl0, tl1 = st.timeline_range()  # the original's keys and the retimed ones
    mgn = 60 * st.layout.ui

    def at(t: float) -> tuple[int, int]:
        return int(round(x + mgn + (t - tl0) / (tl1 - tl0) * (w - 2 * mgn))), int(y + h / 2)

    a, b = at(lo + 0.3 * (hi - lo)), at(lo + 0.6 * (hi - lo))
    d.move(a, 0)
    d.press(a)
    ta = st.preview_t
    assert ta == pytest.approx(lo + 0.3 * (hi - lo), abs=0.02) and not st.playing
    d.move(b)
    tb = st.preview_t
    assert tb == pytest.approx(lo + 0.6 * (hi - lo), abs=0.02)
    d.release(b)
    d.move((b[0] + 40, b[1]))
    assert st.preview_t == tb  # the button is up: no more scrubbing
    d.key("right")
    assert st.preview_t == pytest.approx(tb + 1 / 24)
    d.key("left")
    d.key("left")
    assert st.preview_t == pytest.approx(tb - 1 / 24)
    d.key("home")
    assert st.preview_t == lo
    d.key("left")
    assert st.preview_t == lo  # clamped to the animation
    d.key("l")
    assert not st.loop
    d.key("space")
    d.frames(int(60 * (hi - lo)) + 10)
    assert not st.playing and st.preview_t == hi  # without loop the preview stops at the end


def test_ctrl_s_saves_where_the_studio_was_told(scene: Path, open_studio, tmp_path: Path) -> None:
    s = Session(scene)
    out = tmp_path / "elsewhere" / "mine.glb"
    out.parent.mkdir()
    st, d = open_studio(s, device=SIM_SHORT, record=False, output=out)
    d.ctrl("s")
    assert st.message_level == "error" and "nothing to save" in st.message
    perform(st, d)
    d.ctrl("s")
    assert s.last_saved == out and out.exists() and not scene.with_name("bounce-retimed.gltf").exists()
    check_saved(s, out)


def test_ctrl_shortcuts_wait_for_the_take(scene: Path, open_studio) -> None:
    s = Session(scene)
    st, d = open_studio(s, device="sim:path?period=2&profile=ease&rate=200&seed=2", record=False)
    d.key("p")
    d.frames(20)
    assert st.mode == "recording"
    d.ctrl("s")
    d.ctrl("z")
    assert st.mode == "recording" and st.message_level == "warn" and s.last_saved is None


def test_a_bad_device_fails_before_a_window_opens(scene: Path) -> None:
    from capture.errors import CaptureError

    pygame.display.quit()
    with pytest.raises(CaptureError):
        Studio(Session(scene), device="sim:path?period=abc", clock=ManualClock())
    assert not pygame.display.get_init()


def test_a_take_matched_in_the_background_keeps_the_window_drawing(scene: Path, open_studio) -> None:
    from perftime.studio.app import MATCHING

    s = Session(scene)
    st, d = open_studio(s, device="sim:path?period=1&profile=ease&rate=200&seed=2", record=False,
                        background_match=True)
    d.key("p")
    d.wait_until(lambda: st.mode != RECORDING and st.mode != ARMED)
    seen = st.mode
    d.wait_until(lambda: st.mode == LOOK, 100000)
    assert s.result is not None, st.message
    assert seen in (MATCHING, LOOK)
    # the same take matched in the frame gives the same keys
    prep = s.prepare(s.state.take)
    np.testing.assert_array_equal(prep.result.warp(s.key_times), s.current_key_times())


def test_escape_drops_a_background_match(scene: Path, open_studio) -> None:
    from perftime.studio.app import MATCHING

    s = Session(scene)
    st, d = open_studio(s, device="sim:path?period=1&profile=ease&rate=200&seed=2", record=False,
                        background_match=True)
    gate = __import__("threading").Event()
    real = s.prepare

    def slow(take):
        gate.wait(10)
        return real(take)

    s.prepare = slow
    d.key("p")
    d.wait_until(lambda: st.mode == MATCHING)
    d.key("e")  # keys wait while matching
    assert st.mode == MATCHING and "matching" in st.message
    d.key("escape")
    assert st.mode == LOOK
    gate.set()
    st._pool.shutdown(wait=True)
    d.frames(2)
    assert s.result is None and not s.can_undo()
