"""``perftime studio``: the scripted headless session, and the errors a user gets before any window."""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pathlib import Path

import numpy as np
import pygame
import pytest

from perftime.cli import main
from perftime.studio.tour import bundled_scene_copy
from replay.load import load_performance
from scenefiles import load_scene
from retime.scene import Target


@pytest.fixture(autouse=True)
def _close_display():
    yield
    pygame.display.quit()


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    return bundled_scene_copy(tmp_path / "scene")


def one_line_error(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err
    assert lines and lines[0].startswith("perftime studio: error: "), err
    return lines[0]


def test_screenshot_runs_the_scripted_session(tmp_path: Path, capsys) -> None:
    out = tmp_path / "shots"
    assert main(["studio", "--screenshot", str(out), "--size", "1000x640"]) == 0
    printed = capsys.readouterr().out
    shots = sorted(out.glob("*.png"))
    listed = [Path(ln.split("screenshot: ", 1)[1]) for ln in printed.splitlines() if ln.startswith("screenshot: ")]
    assert len(shots) >= 8 and sorted(listed) == shots
    names = [p.stem.split("-", 1)[1] for p in shots]
    for want in ("look", "help", "perform-live", "match", "span-retaken", "preview-compare", "saved"):
        assert want in names, names
    colours = set()
    for p in shots:
        img = pygame.image.load(str(p))
        assert img.get_size() == (1000, 640)
        a = pygame.surfarray.array3d(img).reshape(-1, 3).astype(np.int64)
        uniq = np.unique(a[:, 0] << 16 | a[:, 1] << 8 | a[:, 2])
        assert len(uniq) > 20, f"{p.name} is (nearly) one colour"
        colours.add(a[::97].tobytes())
    assert len(colours) == len(shots)  # every state looks different
    # the session it played: a copy of the bundled scene, two takes, a saved retiming
    saved = out / "scene" / "bounce-retimed.gltf"
    assert f"saved: {saved}" in printed and saved.exists()
    takes = sorted((out / "scene" / "bounce.takes").glob("take-*.perf"))
    assert [t.name for t in takes] == ["take-001.perf", "take-002.perf"]
    for t in takes:
        samples, meta = load_performance(t)
        assert samples.shape[0] >= 2 and meta["header"]["viewport"] == [1280, 720]
    sf = load_scene(saved)
    anim = sf.scene.animation(None)
    keys = np.unique(np.concatenate([c.curve.times for c in sf.scene.target_channels(Target(sf.scene.node_index("Ball")), anim)]))
    assert keys.shape == (11,) and keys[0] == pytest.approx(0.0, abs=1e-6) and np.all(np.diff(keys) > 0)
    assert not np.allclose(keys, np.linspace(0, 5, 11), atol=1e-3)  # it was retimed


def test_missing_scene_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    missing = tmp_path / "nope.gltf"
    assert main(["studio", str(missing)]) == 2
    err = capsys.readouterr().err
    line = one_line_error(err)
    assert str(missing) in line and "no such scene file" in line
    assert len([ln for ln in err.splitlines() if ln.strip()]) == 1


def test_no_scene_without_screenshot(capsys) -> None:
    assert main(["studio"]) == 2
    assert "SCENE is required" in one_line_error(capsys.readouterr().err)


@pytest.mark.parametrize("url, expect", [
    ("bogus://x", "unknown device scheme 'bogus'"),
    ("sim:path?period=abc", "expected a number"),
    ("sim:path?nosuch=1", "unknown option 'nosuch'"),
    ("sim:pathx", "expected sim:path"),
    ("replay://does-not-exist.perf", "does-not-exist.perf"),
])
def test_a_bad_device_url_exits_2_with_the_device_error(scene: Path, capsys, url: str, expect: str) -> None:
    assert main(["studio", str(scene), "--device", url]) == 2
    err = capsys.readouterr().err
    assert expect in one_line_error(err) or expect in err
    assert "Traceback" not in err


def test_a_bad_sim_path_option_quotes_the_url_typed(scene: Path, capsys) -> None:
    assert main(["studio", str(scene), "--device", "sim:path?period=abc"]) == 2
    assert "'sim:path?period=abc'" in one_line_error(capsys.readouterr().err)


@pytest.mark.parametrize("args, expect", [
    (["--view", "nope"], "unknown camera 'nope'"),
    (["--target", "nope"], "no node named 'nope'"),
    (["--animation", "nope"], "no animation 'nope'"),
    (["--viewport", "0x5"], "--viewport"),
    (["--size", "axb"], "--size"),
    (["-o", "out.txt"], "expected a .gltf, .glb or .json"),
])
def test_bad_options_exit_2_with_one_line(scene: Path, capsys, args: list[str], expect: str) -> None:
    assert main(["studio", str(scene), *args]) == 2
    assert expect in one_line_error(capsys.readouterr().err)


def test_output_may_not_be_the_input_unless_forced(scene: Path, capsys) -> None:
    assert main(["studio", str(scene), "-o", str(scene)]) == 2
    assert "refusing to overwrite" in one_line_error(capsys.readouterr().err)
    assert main(["studio", str(scene), "--takes", str(scene)]) == 2
    assert "not a folder" in one_line_error(capsys.readouterr().err)


def test_bad_viewport_message_names_the_option_once(scene: Path, capsys) -> None:
    assert main(["studio", str(scene), "--viewport", "0x5"]) == 2
    assert one_line_error(capsys.readouterr().err).count("--viewport '0x5'") == 1


def test_help_mentions_the_options(capsys) -> None:
    with pytest.raises(SystemExit) as ex:
        main(["studio", "--help"])
    assert ex.value.code == 0
    out = capsys.readouterr().out
    for opt in ("--device", "--view", "--screenshot", "--viewport", "--takes", "--no-record", "sim:path"):
        assert opt in out, opt
