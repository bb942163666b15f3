"""Issue 14: what a new user hits, run through the real entry point (``python -m perftime``) in a temp dir.

Each test checks the exit status, the one-line message, that no traceback is
printed and that nothing is left behind or overwritten.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import recordings

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


def perftime(*argv: object, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m perftime ARGV`` in ``cwd`` as a user would."""
    e = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", **(env or {}))
    return subprocess.run([sys.executable, "-m", "perftime", *map(str, argv)], cwd=cwd, capture_output=True,
                          text=True, env=e, timeout=300)


def snapshot(folder: Path) -> dict[str, str]:
    """Every file under ``folder`` (hidden ones too) with a hash of its bytes."""
    return {str(p.relative_to(folder)): (hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir")
            for p in sorted(folder.rglob("*"))}


def one_line_error(r: subprocess.CompletedProcess, *needles: str, code: int = 2) -> str:
    """Assert a refusal: exit ``code``, no traceback, one ``error:`` line containing every needle."""
    assert r.returncode == code, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and "Traceback" not in r.stdout, r.stderr
    errs = [ln for ln in r.stderr.splitlines() if "error:" in ln]
    assert len(errs) == 1, r.stderr
    for n in needles:
        assert n in errs[0], (n, errs[0])
    return errs[0]


@pytest.fixture()
def work(tmp_path: Path) -> Path:
    for name in ("bounce.gltf", "bounce.bin", "bounce-performance.csv"):
        shutil.copy(recordings.path("bounce", name), tmp_path / name)
    return tmp_path


RETIME = ("retime", "bounce.gltf", "bounce-performance.csv", "-q")


# ---------------------------------------------------------------- outputs that collide or fail late
@pytest.mark.parametrize("extra, needles", [
    (["-o", "out.gltf", "--report", "nodir/r.json"], ["--report nodir/r.json", "folder nodir does not exist"]),
    (["-o", "out.gltf", "--plot", "nodir/p.png"], ["--plot nodir/p.png", "folder nodir does not exist"]),
    (["-o", "nodir/out.gltf"], ["-o nodir/out.gltf", "folder nodir does not exist"]),
    (["-o", "x.gltf", "--report", "x.gltf"], ["--report x.gltf", "same file as -o x.gltf"]),
    (["-o", "x.gltf", "--report", "s.json", "--plot", "s.json"], ["--plot s.json", "same file as --report s.json"]),
    (["-o", "x.gltf", "--report", "x.bin"], ["--report x.bin", "written beside the -o output"]),
    (["-o", "x.glb", "--plot", "bounce-performance.csv"], ["--plot bounce-performance.csv", "input file"]),
    (["-o", "bounce.gltf"], ["-o bounce.gltf", "input file", "--force"]),
], ids=["report-folder", "plot-folder", "out-folder", "report-is-out", "plot-is-report", "report-is-bin",
        "plot-is-input", "out-is-input"])
def test_retime_outputs_checked_before_any_work(work: Path, extra: list[str], needles: list[str]) -> None:
    before = snapshot(work)
    r = perftime(*RETIME, *extra, cwd=work)
    one_line_error(r, *needles)
    assert snapshot(work) == before  # nothing written, nothing left behind (no .tmp, no .bin)


def test_retime_output_that_is_a_folder(work: Path) -> None:
    (work / "somedir.gltf").mkdir()
    before = snapshot(work)
    r = perftime(*RETIME, "-o", "somedir.gltf", cwd=work)
    one_line_error(r, "-o somedir.gltf", "is a folder")
    assert snapshot(work) == before and not (work / "somedir.bin").exists()


def test_retime_output_of_the_scenes_buffer_is_refused_even_late(work: Path) -> None:
    """bounce.bin is only known to be an input once the scene is read: still refused, nothing written."""
    before = snapshot(work)
    r = perftime(*RETIME, "-o", "bounce.bin", cwd=work)
    one_line_error(r, "-o bounce.bin")
    r = perftime(*RETIME, "-o", "bounce.bin", "--force", cwd=work)
    one_line_error(r, "bounce.bin")
    assert snapshot(work) == before


def test_existing_outputs_need_force_like_record_and_convert(work: Path) -> None:
    r = perftime(*RETIME, "-o", "x.glb", "--report", "r.json", "--plot", "p.png", cwd=work)
    assert r.returncode == 0, r.stderr
    first = snapshot(work)
    assert {"x.glb", "r.json", "p.png"} <= set(first)
    for extra, opt in ((["-o", "x.glb"], "-o x.glb"), (["-o", "y.glb", "--report", "r.json"], "--report r.json"),
                       (["-o", "y.glb", "--plot", "p.png"], "--plot p.png")):
        r = perftime(*RETIME, *extra, cwd=work)
        one_line_error(r, opt, "already exists", "--force")
        assert snapshot(work) == first
    r = perftime(*RETIME, "-o", "x.glb", "--report", "r.json", "--force", cwd=work)
    assert r.returncode == 0, r.stderr
    assert set(snapshot(work)) == set(first)  # replaced in place, no stray temporary files
    # the same rule in record and convert
    r = perftime("record", "sim://figure8?duration=0.2&realtime=0", "take.perf", "-q", cwd=work)
    assert r.returncode == 0, r.stderr
    r = perftime("record", "sim://figure8?duration=0.2&realtime=0", "take.perf", "-q", cwd=work)
    one_line_error(r, "take.perf", "--force")
    r = perftime("convert", "take.perf", "r.json.csv", cwd=work)
    assert r.returncode == 0, r.stderr
    r = perftime("convert", "take.perf", "r.json.csv", cwd=work)
    one_line_error(r, "r.json.csv", "--force")


# ---------------------------------------------------------------- convert / record without a traceback
@pytest.fixture()
def take(work: Path) -> Path:
    r = perftime("record", "sim://figure8?duration=0.3&realtime=0", "-o", "take.perf", "--quiet", cwd=work)
    assert r.returncode == 0, r.stderr
    return work / "take.perf"


@pytest.mark.parametrize("argv, needles", [
    (["convert", "take.perf", "nodir/x.csv"], ["nodir/x.csv", "folder nodir does not exist"]),
    (["convert", "take.perf", "existing.csv", "--force"], ["existing.csv", "is a folder"]),
    (["convert", "take.perf", "existingdir", "--force"], ["existingdir", "is a folder"]),
    (["record", "sim://figure8?duration=0.2", "nodir/t.perf"], ["nodir/t.perf", "folder nodir does not exist"]),
    (["record", "sim://figure8?duration=0.2", "a.perf", "-o", "b.perf"], ["two output files"]),
    (["record", "sim://figure8?duration=0.2"], ["no output file"]),
], ids=["convert-folder", "convert-to-dir-csv", "convert-to-dir", "record-folder", "record-two", "record-none"])
def test_convert_and_record_refuse_in_one_line(work: Path, take: Path, argv: list[str], needles: list[str]) -> None:
    (work / "existingdir").mkdir()
    (work / "existing.csv").mkdir()
    before = snapshot(work)
    one_line_error(perftime(*argv, cwd=work), *needles)
    assert snapshot(work) == before


def test_record_takes_the_file_after_the_url_as_the_docs_write_it(work: Path) -> None:
    r = perftime("record", "sim://figure8?duration=0.2&realtime=0", "t.perf", "-q", cwd=work)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    r2 = perftime("replay", "t.perf", cwd=work)
    assert r2.returncode == 0 and "samples:        41" in r2.stdout, r2.stdout


# ---------------------------------------------------------------- devices
def test_unknown_device_scheme_is_one_line(work: Path) -> None:
    before = snapshot(work)
    r = perftime("record", "foo://x", "a.perf", cwd=work)
    line = one_line_error(r, "'foo'", "perftime devices", "sim:")
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert line.startswith("perftime record: error:")
    assert snapshot(work) == before


def test_devices_prints_no_sdl_noise_and_has_a_description(work: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    r = subprocess.run([sys.executable, "-m", "perftime", "devices"], cwd=work, capture_output=True, text=True,
                       env=dict(env, SDL_VIDEODRIVER="dummy"), timeout=120)
    assert r.returncode == 0
    assert "XDG_RUNTIME_DIR" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert "sim:" in r.stdout and "mouse:" in r.stdout
    h = perftime("devices", "--help", cwd=work)
    assert "every option" in h.stdout  # a description, not just usage


# ---------------------------------------------------------------- studio --screenshot
def test_screenshot_of_a_scene_without_animation_leaves_nothing(work: Path) -> None:
    doc = json.loads((work / "bounce.gltf").read_text())
    doc.pop("animations")
    (work / "noanim.gltf").write_text(json.dumps(doc))
    before = snapshot(work)
    r = perftime("studio", "noanim.gltf", "--screenshot", "D", cwd=work)
    one_line_error(r, "noanim.gltf", "no animations")
    assert snapshot(work) == before and not (work / "D").exists()
    # into a folder that was there already: only what the call made is removed
    (work / "D").mkdir()
    (work / "D" / "mine.txt").write_text("keep")
    before = snapshot(work)
    one_line_error(perftime("studio", "noanim.gltf", "--screenshot", "D", cwd=work), "noanim.gltf")
    assert snapshot(work) == before


def test_screenshot_warns_about_options_it_ignores(work: Path, tmp_path: Path) -> None:
    from perftime.cli import build_parser

    args = build_parser().parse_args(["studio", "--screenshot", "D", "--device", "foo://bar", "--view", "bogus"])
    ignored = [o for o, v in (("--device", args.device), ("--view", args.view)) if v]
    assert ignored == ["--device", "--view"]  # parsed as given: the warnings below have something to say
    # the whole tour is slow; a scene that cannot be opened stops it right after the warnings
    doc = json.loads((work / "bounce.gltf").read_text())
    doc.pop("animations")
    (work / "noanim.gltf").write_text(json.dumps(doc))
    r = perftime("studio", "noanim.gltf", "--screenshot", "D", "--device", "foo://bar", "--view", "bogus", cwd=work)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "warning: --device has no effect with --screenshot" in r.stderr
    assert "warning: --view has no effect with --screenshot" in r.stderr


# ---------------------------------------------------------------- a studio take exported as CSV
def _session_with_take(tmp_path: Path, view: str, viewport: tuple[int, int]):
    from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples
    from perftime.studio.session import Session
    from perftime.studio.tour import bundled_scene_copy

    scene = bundled_scene_copy(tmp_path / "scene")
    s = Session(scene, view=view, viewport=viewport)
    m = s.motion
    tau = np.arange(0.0, 3.0, 1 / 200)
    a = m.arc[-1] * (3 * (tau / 3) ** 2 - 2 * (tau / 3) ** 3)
    smp = empty_samples(tau.shape[0])
    smp["t"] = 50 + tau
    smp["x"], smp["y"] = np.interp(a, m.arc, m.screen[:, 0]), np.interp(a, m.arc, m.screen[:, 1])
    smp["flags"] = FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT
    return s, scene, smp


def _keys(stdout: str) -> list[float]:
    return [float(ln.split()[3]) for ln in stdout.splitlines() if ln.startswith("Ball.translation")]


def test_exported_take_is_retimed_in_the_view_and_viewport_it_was_drawn_in(tmp_path: Path) -> None:
    from replay.context import PerformedAgainst
    from replay.load import load_performance

    s, scene, smp = _session_with_take(tmp_path, "top", (800, 600))
    s.perform(s.make_take(smp))
    out = s.export_take(tmp_path / "take.csv")
    _, meta = load_performance(out)
    ctx = PerformedAgainst.from_header(meta["header"])
    assert (ctx.view, ctx.viewport, ctx.span) == ("top", (800, 600), None)
    r = perftime("retime", scene, out, "-o", "o.gltf", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(_keys(r.stdout), s.current_key_times(), atol=1e-3)
    # the same take retimed in the default front view at 1280x720 (what happened before) gives other keys
    # (or is refused as a bad fit, exit 3, once retime checks the fit)
    r2 = perftime("retime", scene, out, "-o", "o2.gltf", "--view", "front", "--viewport", "1280x720", cwd=tmp_path)
    assert r2.returncode in (0, 3), r2.stderr
    if r2.returncode == 0:
        assert not np.allclose(_keys(r2.stdout), s.current_key_times(), atol=1e-3)
    else:
        assert not (tmp_path / "o2.gltf").exists()


def test_exported_partial_retake_is_refused(tmp_path: Path) -> None:
    s, scene, _ = _session_with_take(tmp_path, "front", (1280, 720))
    span, overlap = (2.0, 3.0), 0.2
    i0, i1 = s.span_limits(span, overlap)
    m = s.motion
    from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples

    tau = np.arange(0.0, 1.5, 1 / 200)
    a = np.interp(tau / tau[-1], [0, 1], [m.arc[i0], m.arc[i1]])
    smp = empty_samples(tau.shape[0])
    smp["t"] = tau
    smp["x"], smp["y"] = np.interp(a, m.arc, m.screen[:, 0]), np.interp(a, m.arc, m.screen[:, 1])
    smp["flags"] = FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT
    s.perform(s.make_take(smp, span=span, overlap=overlap))
    out = s.export_take(tmp_path / "part.csv")
    before = snapshot(tmp_path)
    r = perftime("retime", scene, out, "-o", "o.gltf", cwd=tmp_path)
    one_line_error(r, "partial retake", "2-3 s")
    assert snapshot(tmp_path) == before


def test_csv_exported_by_an_older_studio_is_read_too(work: Path) -> None:
    """The facts used to sit under "studio_export": still honoured (view, viewport, span)."""
    text = (work / "bounce-performance.csv").read_text()
    old = json.dumps({"studio_export": {"view": "top", "viewport": [800, 600], "span": [1.0, 2.0]}})
    (work / "old.csv").write_text(f"# perftime-recording {old}\n{text}")
    one_line_error(perftime("retime", "bounce.gltf", "old.csv", "-o", "o.gltf", cwd=work), "partial retake")
    old = json.dumps({"studio_export": {"view": "bogus-view", "viewport": [800, 600]}})
    (work / "old2.csv").write_text(f"# perftime-recording {old}\n{text}")
    one_line_error(perftime("retime", "bounce.gltf", "old2.csv", "-o", "o.gltf", cwd=work), "bogus-view")


# ---------------------------------------------------------------- option values and messages
@pytest.mark.parametrize("extra, needles", [
    (["--start", "-5"], ["--start -5", "cannot be negative"]),
    (["--pin", "3:1", "--pin", "1:3"], ["--pin 1:3 and --pin 3:1 cross", "animation time 1 s", "performance time 3 s"]),
    (["--pin", "1:-2"], ["--pin 1:-2", "cannot be negative"]),
    (["--fps", "0", "--snap"], ["--fps 0", "positive frame rate"]),
    (["--snap"], ["--snap needs --fps"]),
    (["--feature-gap", "-1"], ["--feature-gap -1", "0 or more"]),
], ids=["start", "pins-cross", "pin-negative", "fps0", "snap", "feature-gap"])
def test_option_values_are_validated_and_the_option_named(work: Path, extra: list[str], needles: list[str]) -> None:
    before = snapshot(work)
    line = one_line_error(perftime(*RETIME, "-o", "o.gltf", *extra, cwd=work), *needles)
    assert "bounce.gltf" not in line and "sample" not in line.split("error:")[1][:40]
    assert snapshot(work) == before


def test_fps_without_snap_warns_that_it_has_no_effect(work: Path) -> None:
    r = perftime(*RETIME, "-o", "o.gltf", "--fps", "24", cwd=work)
    assert r.returncode == 0 and "warning: --fps 24 has no effect without --snap" in r.stderr, r.stderr


def test_messages_print_plain_numbers(work: Path) -> None:
    """A file with two equal key times: the message quotes them as numbers, not numpy reprs."""
    doc = json.loads((work / "bounce.gltf").read_text())
    blob = bytearray((work / "bounce.bin").read_bytes())
    acc = doc["accessors"][doc["animations"][0]["samplers"][0]["input"]]
    off = doc["bufferViews"][acc["bufferView"]].get("byteOffset", 0) + acc.get("byteOffset", 0)
    t = np.frombuffer(bytes(blob[off: off + 4 * acc["count"]]), "<f4").copy()
    t[3] = t[2]
    blob[off: off + 4 * acc["count"]] = t.tobytes()
    (work / "dup.bin").write_bytes(bytes(blob))
    doc["buffers"][0]["uri"] = "dup.bin"
    (work / "dup.gltf").write_text(json.dumps(doc))
    line = one_line_error(perftime("retime", "dup.gltf", "bounce-performance.csv", "-o", "o.gltf", cwd=work),
                          "dup.gltf", "key 2 at 1 s is followed by 1 s")
    assert "np." not in line and "float" not in line


# ---------------------------------------------------------------- folders as inputs, replay's description, exit codes
def test_a_folder_given_as_scene_or_performance(work: Path) -> None:
    (work / "nobin").mkdir()
    before = snapshot(work)
    one_line_error(perftime("retime", "nobin", "bounce-performance.csv", "-o", "o.gltf", cwd=work),
                   "nobin", "is a folder", "scene file")
    one_line_error(perftime("retime", "bounce.gltf", "nobin", "-o", "o.gltf", cwd=work),
                   "nobin", "is a folder", "performance file")
    assert snapshot(work) == before


def test_replay_describes_a_csv_as_a_csv_and_invents_nothing(work: Path) -> None:
    r = perftime("replay", "bounce-performance.csv", cwd=work)
    assert r.returncode == 0, r.stderr
    assert "format:         CSV performance" in r.stdout
    assert "perftime-recording" not in r.stdout and "created:" not in r.stdout
    assert "samples:        513" in r.stdout


def test_exit_status_rule_for_files_with_no_samples(work: Path, take: Path) -> None:
    """Read but holding less than it should -- cut off, or no samples at all -- is exit 1, with a warning line."""
    (work / "header-only.csv").write_text("t,x,y\n")
    r = perftime("replay", "header-only.csv", cwd=work)
    assert r.returncode == 1 and "warning: header-only.csv: no samples" in r.stderr and "Traceback" not in r.stderr
    data = take.read_bytes()
    from replay.native import read_recording

    # cut right after the header's chunk: a recording with no samples and no end record
    for n in range(16, len(data)):
        (work / "cut.perf").write_bytes(data[:n])
        try:
            rec = read_recording(work / "cut.perf")
        except Exception:
            continue
        if rec.samples.shape[0] == 0:
            break
    r = perftime("replay", "cut.perf", cwd=work)
    assert r.returncode == 1 and "warning:" in r.stderr and "Traceback" not in r.stderr, r.stderr
    # unusable for retiming either way: a refusal (2), nothing written
    before = snapshot(work)
    for perf in ("header-only.csv", "cut.perf"):
        one_line_error(perftime("retime", "bounce.gltf", perf, "-o", "o.gltf", cwd=work), perf)
    assert snapshot(work) == before


def test_studio_takes_say_how_they_ended(tmp_path: Path) -> None:
    from perftime.studio.app import Studio
    from perftime.studio.session import Session
    from perftime.studio.tour import ManualClock, bundled_scene_copy

    scene = bundled_scene_copy(tmp_path / "scene")
    st = Studio(Session(scene), device="sim:path?period=1&rate=200&seed=1", size=(800, 500), clock=ManualClock())
    try:
        st.start_take(by_contact=False)
        path = st.stop_recorder("take ended")
    finally:
        st.close()
    assert path is not None and path.exists()
    r = perftime("replay", path, cwd=tmp_path)
    assert "ended:          take ended" in r.stdout, r.stdout


# ---------------------------------------------------------------- help
def test_help_is_consistent() -> None:
    import argparse

    from perftime.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        assert p.description, f"perftime {name} --help has no description"
        for a in p._actions:
            if not a.option_strings and a.dest != "help":
                assert a.help, f"perftime {name}: {a.metavar or a.dest} is undocumented"
            if "--quiet" in a.option_strings:
                assert "-q" in a.option_strings, f"perftime {name}: --quiet has no -q"
    studio_help = sub.choices["studio"].format_help()
    assert "replay:///" not in studio_help and "replay://take.perf" in studio_help  # as the README writes it


def test_every_help_runs_through_the_entry_point(tmp_path: Path) -> None:
    r = perftime("--help", cwd=tmp_path)
    assert r.returncode == 0
    for name in ("retime", "demo", "devices", "record", "replay", "convert", "studio", "calibrate"):
        h = perftime(name, "--help", cwd=tmp_path)
        assert h.returncode == 0 and "Traceback" not in h.stderr, (name, h.stderr)
