"""`perftime path`: the motion path as a take; retiming a scene with its own path keeps every key."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

import recordings
from perftime.cli import main
from perftime.cmd_path import path_times
from replay.load import load_performance

# Tolerance of "no key changes": the issue asks for 5 ms.  What moves a key at all is the match,
# not the warp: the correspondence puts each feature on a sample of the take, so a feature may land
# one sample (2 ms at the default 500 Hz) off, and ``auto``'s similarity fit of an exact copy is
# within a few tenths of a degree of the identity.  Measured: <= 1.5 ms front/fit, 2.5 ms orbit:30,20.
KEY_TOL = 5e-3


@pytest.fixture()
def work(tmp_path):
    for name in ("bounce.gltf", "bounce.bin"):
        shutil.copy(recordings.path("bounce", name), tmp_path / name)
    shutil.copy(recordings.path("examples", "two-keys.perftime.json"), tmp_path / "two-keys.perftime.json")
    return tmp_path


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def retimed_keys(work, capsys, scene, take, *extra):
    code, out, err = run(["retime", work / scene, take, "-o", work / f"out{scene[scene.index('.'):]}", "--force",
                          "-q", "--report", work / "rep.json", *extra], capsys)
    assert code == 0, err
    return json.loads((work / "rep.json").read_text())["keys"]


@pytest.mark.parametrize("view", ["front", "fit", "orbit:30,20"])
def test_retiming_with_its_own_path_keeps_every_key(work, capsys, view):
    code, out, err = run(["path", work / "bounce.gltf", "--view", view, "-o", work / "p.csv"], capsys)
    assert code == 0, err
    assert "wrote" in out
    # the file says which view it was made in, so retime needs no --view
    keys = retimed_keys(work, capsys, "bounce.gltf", work / "p.csv")
    assert len(keys) == 22
    assert max(abs(k["new"] - k["old"]) for k in keys) <= KEY_TOL


def test_path_of_a_camera_view_with_a_parent(work, capsys):
    code, out, err = run(["path", work / "two-keys.perftime.json", "--target", "Ball", "--view", "Main",
                          "--viewport", "800x600", "--rate", "250", "-o", work / "k.csv"], capsys)
    assert code == 0, err
    s, meta = load_performance(work / "k.csv")
    assert meta["header"]["view"] == "Main" and meta["header"]["viewport"] == [800, 600]
    assert s["t"][0] == 0.0 and s["t"][-1] == 1.5 and s.shape[0] == 377
    assert 0.75 in s["t"]  # 376 samples at 250 Hz, and the key at 0.75 s, which falls between two
    assert np.all((s["x"] > 0) & (s["x"] < 800) & (s["y"] > 0) & (s["y"] < 600))
    keys = retimed_keys(work, capsys, "two-keys.perftime.json", work / "k.csv", "--target", "Ball")
    assert max(abs(k["new"] - k["old"]) for k in keys) <= KEY_TOL


def test_3d_path_is_a_3d_take(work, capsys):
    code, out, err = run(["path", work / "bounce.gltf", "--3d", "-o", work / "p3.csv"], capsys)
    assert code == 0, err
    s, meta = load_performance(work / "p3.csv")
    assert np.all(np.isfinite(s["z"]))
    assert "view" not in meta["header"]  # x, y are not pixels of a view
    keys = retimed_keys(work, capsys, "bounce.gltf", work / "p3.csv")
    assert max(abs(k["new"] - k["old"]) for k in keys) <= KEY_TOL


def test_a_warped_copy_of_the_path_retimes_to_the_warp(work, capsys):
    """The path as a test take: its times pushed through a known warp give keys at the warped times."""
    code, out, err = run(["path", work / "bounce.gltf", "-o", work / "p.csv"], capsys)
    assert code == 0, err
    s, _ = load_performance(work / "p.csv")
    warp = lambda t: t + 0.3 * math.sin(math.pi * t / 5.0) ** 2  # monotone: slope 1 + 0.3 pi/5 sin(2 pi t/5) >= 0.81
    lines = ["t,x,y"] + [f"{warp(t)!r},{x!r},{y!r}" for t, x, y in zip(s["t"].tolist(), s["x"].tolist(), s["y"].tolist())]
    (work / "w.csv").write_text("\n".join(lines) + "\n")
    keys = retimed_keys(work, capsys, "bounce.gltf", work / "w.csv")
    assert max(abs(k["new"] - warp(k["old"])) for k in keys) <= KEY_TOL


def test_path_times_include_both_ends():
    t = path_times(0.0, 1.0, 4.0)
    assert t.tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    t = path_times(0.0, 1.001, 4.0)
    assert t[-1] == 1.001 and np.all(np.diff(t) > 0)
    t = path_times(2.0, 2.1, 1.0)
    assert t.tolist() == [2.0, 2.1]


@pytest.mark.parametrize("args, message", [
    (["--rate", "0"], "--rate 0: expected a positive"),
    (["--rate", "1e9"], "at most"),
    (["--viewport", "12"], "--viewport '12'"),
    (["--target", "Nope"], "Nope"),
    (["--view", "orbit:x"], "orbit"),
])
def test_bad_options_one_line_exit_2(work, capsys, args, message):
    code, out, err = run(["path", work / "bounce.gltf", "-o", work / "p.csv", *args], capsys)
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (work / "p.csv").exists()


def test_existing_output_needs_force_and_the_scene_is_never_overwritten(work, capsys):
    (work / "p.csv").write_text("keep\n")
    code, out, err = run(["path", work / "bounce.gltf", "-o", work / "p.csv"], capsys)
    assert code == 2 and "--force" in err and (work / "p.csv").read_text() == "keep\n"
    code, out, err = run(["path", work / "bounce.gltf", "-o", work / "p.csv", "--force"], capsys)
    assert code == 0 and (work / "p.csv").read_text().startswith("# perftime-recording")
    before = (work / "bounce.gltf").read_bytes()
    code, out, err = run(["path", work / "bounce.gltf", "-o", work / "bounce.gltf", "--force"], capsys)
    assert code == 2 and (work / "bounce.gltf").read_bytes() == before
    assert not [p for p in work.iterdir() if ".tmp-" in p.name]


def test_every_command_in_the_taps_and_ease_docs_parses():
    """docs/taps-and-ease.md and the README section name only options the commands have."""
    import re
    import shlex
    from pathlib import Path

    from perftime.cli import build_parser

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "taps-and-ease.md").read_text(encoding="utf-8")
    readme = (root / "README.md").read_text(encoding="utf-8")
    text += readme[readme.index("## The path as a file, tap timing"):]
    lines = [m.group(1) for m in re.finditer(r"^\s*(perftime (?:path|retime) .*)$", text, flags=re.M)]
    assert len(lines) >= 8
    parser = build_parser()
    for line in lines:
        argv = shlex.split(line.split("#")[0])[1:]
        try:
            parser.parse_args(argv)
        except SystemExit:  # argparse's way of saying no
            pytest.fail(f"the docs' command does not parse: {line}")
