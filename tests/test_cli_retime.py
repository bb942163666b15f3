"""`perftime retime` and `perftime demo` as a user runs them: results, messages, exit codes, nothing overwritten."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import recordings
from perftime.cli import main

SCENE = recordings.path("bounce", "bounce.gltf")
PERF = recordings.path("bounce", "bounce-performance.csv")


@pytest.fixture()
def work(tmp_path):
    for name in ("bounce.gltf", "bounce.bin", "bounce-performance.csv"):
        shutil.copy(recordings.path("bounce", name), tmp_path / name)
    return tmp_path


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_demo_writes_what_it_says(tmp_path, capsys):
    code, out, err = run(["demo", "-o", tmp_path / "d"], capsys)
    assert code == 0, err
    for name in ("bounce-retimed.gltf", "bounce-report.json", "bounce-retimed.png"):
        assert (tmp_path / "d" / name).exists()
        assert str(tmp_path / "d" / name) in out
    rep = json.loads((tmp_path / "d" / "bounce-report.json").read_text())
    assert rep["deviation"]["relative"] < 1e-9
    # the default (auto) pairs every contact and apex and fills in between: at least min-max's 11
    assert len(rep["keys"]) == 22 and len(rep["correspondences"]) >= 11
    png = (tmp_path / "d" / "bounce-retimed.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # a copy to perform in the studio, so its takes land there and not in the installed package
    copy = tmp_path / "d" / "studio" / "bounce.gltf"
    assert copy.exists() and f"perftime studio {copy}" in out
    # every bounce's bottom is a key and a feature: the pen's own reading times the key, and the feature at it is
    # no correspondence lost (the note said "dropped: they fell inside a hold or out of order", of a take with none)
    assert "dropped" not in out
    assert "correspondence(s) fall on keys timed by the pen itself" in out


def test_retime_prints_every_key_and_writes_report(work, capsys):
    out_path = work / "out.glb"
    code, out, err = run(["retime", work / "bounce.gltf", work / "bounce-performance.csv", "-o", out_path,
                          "--target", "Ball", "--report", work / "r.json"], capsys)
    assert code == 0, err
    assert out.count("Ball.translation") == 11 and out.count("Ball.rotation") == 11
    rep = json.loads((work / "r.json").read_text())
    assert {k["channel"] for k in rep["keys"]} == {"Ball.translation", "Ball.rotation"}
    assert rep["deviation"]["max_pixels"] < 1e-6
    # the retimed glb reads back with the new key times
    from scenefiles import load_scene

    back = load_scene(out_path).scene
    got = back.animations[0].channels[0].curve.times
    want = [k["new"] for k in rep["keys"] if k["channel"] == "Ball.translation"]
    np.testing.assert_allclose(got, want, atol=1e-6)  # float32 in the file


def test_inputs_are_never_overwritten(work, capsys):
    before = (work / "bounce.gltf").read_bytes()
    code, out, err = run(["retime", work / "bounce.gltf", work / "bounce-performance.csv", "-o", work / "bounce.gltf"],
                         capsys)
    assert code == 2 and "input" in err and "--force" in err
    assert (work / "bounce.gltf").read_bytes() == before
    code, out, err = run(["retime", work / "bounce.gltf", work / "bounce-performance.csv", "-o",
                          work / "bounce-performance.csv"], capsys)
    assert code == 2


def write_csv(path: Path, rows: str) -> Path:
    path.write_text("t,x,y\n" + rows)
    return path


@pytest.mark.parametrize(
    "args, message",
    [
        (["--target", "Nobody"], "no node named 'Nobody'"),
        (["--target", "Ground"], "not animated"),
        (["--view", "Nocam"], "unknown camera 'Nocam'"),
        (["--viewport", "big"], "--viewport"),
        (["--snap"], "--snap needs --fps"),
        (["--target", "Ball@1,2"], "NODE@x,y,z"),
        (["--pin", "abc"], "--pin"),
    ],
)
def test_bad_options_get_one_clear_line(work, capsys, args, message):
    code, out, err = run(["retime", work / "bounce.gltf", work / "bounce-performance.csv", "-o", work / "o.gltf", *args],
                         capsys)
    assert code == 2
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (work / "o.gltf").exists()


@pytest.mark.parametrize(
    "rows, message",
    [
        ("0,1,2\n", "at least 2"),
        ("0,1,2\n1,2,3\n0.5,3,4\n", "backwards"),
        ("0,1,2\n1,nan,3\n", "finite"),
        ("0,1,2\n1,1,2\n2,1,2\n", "never moves"),
    ],
)
def test_bad_performances(work, capsys, rows, message):
    perf = write_csv(work / "bad.csv", rows)
    code, out, err = run(["retime", work / "bounce.gltf", perf, "-o", work / "o.gltf"], capsys)
    assert code == 2 and message in err and "bad.csv" in err


def test_invalid_gltf_and_missing_files(work, capsys):
    bad = work / "broken.gltf"
    bad.write_text("{ not json")
    code, out, err = run(["retime", bad, work / "bounce-performance.csv", "-o", work / "o.gltf"], capsys)
    assert code == 2 and "broken.gltf" in err
    code, out, err = run(["retime", work / "missing.gltf", work / "bounce-performance.csv", "-o", work / "o.gltf"],
                         capsys)
    assert code == 2 and "missing.gltf" in err
    code, out, err = run(["retime", work / "bounce.gltf", work / "none.csv", "-o", work / "o.gltf"], capsys)
    assert code == 2 and "none.csv" in err


def test_target_with_one_key(work, capsys):
    from retime.curves import Curve, Interp
    from scenefiles.native import save_native
    from retime.scene import Animation, Channel, Node, Scene

    scene = Scene([Node("Solo")], [Animation("a", [Channel(0, "translation",
                                                            Curve.from_keys([0.0], [[1.0, 2.0, 3.0]], Interp.LINEAR))])])
    path = work / "solo.json"
    save_native(scene, path)
    code, out, err = run(["retime", path, work / "bounce-performance.csv", "-o", work / "o.json", "--target", "Solo"],
                         capsys)
    assert code == 2 and "fewer than two keys" in err


def test_help_explains_each_option(capsys):
    with pytest.raises(SystemExit) as e:
        main(["retime", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for opt in ("--target", "--view", "--viewport", "--method", "--report", "--start", "--fps", "--snap", "--force"):
        assert opt in out


def test_python_dash_m_runs(tmp_path):
    r = subprocess.run([sys.executable, "-m", "perftime", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and "perftime" in r.stdout


def test_native_recording_and_slow_motion_take_give_the_csv_result(work, capsys):
    """A native recording retimes like its CSV; one performed at half speed is scaled back."""
    from replay.csvfile import read_performance_csv
    from replay.native import make_header, write_recording

    s = read_performance_csv(work / "bounce-performance.csv")
    dev = {"scheme": "test", "name": "converted CSV"}
    write_recording(work / "take.perf", s, make_header(dev, view="front", viewport=[1280, 720]))
    slow = s.copy()
    slow["t"] = slow["t"] * 2.0  # performed while the animation played at half speed: everything took twice as long
    write_recording(work / "slow.perf", slow, make_header(dev, playback_speed=0.5))
    news = {}
    for name in ("bounce-performance.csv", "take.perf", "slow.perf"):
        code, out, err = run(["retime", work / "bounce.gltf", work / name, "-o", work / f"{name}.gltf",
                              "--report", work / f"{name}.json", "-q"], capsys)
        assert code == 0, err
        news[name] = [k["new"] for k in json.loads((work / f"{name}.json").read_text())["keys"]]
        if name == "slow.perf":
            assert "0.5x playback speed" in err
    np.testing.assert_allclose(news["take.perf"], news["bounce-performance.csv"], atol=1e-12)
    np.testing.assert_allclose(news["slow.perf"], news["bounce-performance.csv"], atol=1e-9)


def test_cut_off_recording_still_retimes_with_a_warning(work, capsys):
    from replay.csvfile import read_performance_csv
    from replay.native import make_header, write_recording

    s = read_performance_csv(work / "bounce-performance.csv")
    write_recording(work / "take.perf", s, make_header({"scheme": "test", "name": "t"}))
    data = (work / "take.perf").read_bytes()
    (work / "cut.perf").write_bytes(data[: len(data) - 700])  # the end record and some samples lost
    code, out, err = run(["retime", work / "bounce.gltf", work / "cut.perf", "-o", work / "o.gltf", "-q"], capsys)
    assert code == 0, err
    assert "cut off" in err
