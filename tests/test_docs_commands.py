"""Every ``perftime`` command in the README's and docs/*.md's shell blocks runs as written, or at least parses.

A command that needs no hardware is run through ``python -m perftime`` in a fresh
temporary folder holding the files it reads (the bundled ball as ``scene.gltf``,
its performance as ``take.csv`` and ``take.perf``, ...): it must exit 0 without a
traceback.  A command that needs a device, a window, photos or a file we cannot
make is parsed by the real argument parser (and its device URL by the real URL
parser, without opening anything) -- the check ``--help`` would make.

The README's set-up commands are not run here (they install); ``.ci/run`` must
call exactly the README's test command.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import recordings

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
HARDWARE_SCHEMES = ("hid", "serial", "wand", "mouse")
#: how long a recording from a simulated device runs when the docs leave it to Ctrl-C
SIM_DURATION = "0.3"


@dataclass(frozen=True)
class DocCommand:
    doc: str
    line: int
    text: str
    argv: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.doc}:{self.line}: {self.text}"


def shell_blocks(path: Path) -> list[tuple[int, str]]:
    """``(first line number, text)`` of every fenced block marked sh/bash/shell/console or unmarked."""
    out = []
    text = path.read_text(encoding="utf-8")
    for m in re.finditer(r"^([ \t]*)```(\w*)[ \t]*\n(.*?)^[ \t]*```", text, re.S | re.M):
        if m.group(2) in ("sh", "bash", "shell", "console", ""):
            indent = len(m.group(1))
            body = "\n".join(ln[indent:] if ln[:indent].strip() == "" else ln for ln in m.group(3).splitlines())
            out.append((text[: m.start(3)].count("\n") + 1, body))
    return out


def doc_commands() -> list[DocCommand]:
    """Every ``perftime ...`` command of the docs' shell blocks (``&&`` chains split, ``\\`` lines joined)."""
    cmds = []
    for path in DOCS:
        for first, body in shell_blocks(path):
            lines = body.splitlines()
            i = 0
            while i < len(lines):
                n0, ln = i, lines[i]
                while ln.rstrip().endswith("\\") and i + 1 < len(lines):
                    i += 1
                    ln = ln.rstrip()[:-1] + " " + lines[i].strip()
                i += 1
                try:
                    words = shlex.split(ln, comments=True)
                except ValueError:
                    continue
                chain: list[list[str]] = [[]]
                for w in words:
                    if w in ("&&", ";", "||"):
                        chain.append([])
                    else:
                        chain[-1].append(w)
                for argv in chain:
                    if argv and argv[0] == "perftime":
                        cmds.append(DocCommand(str(path.relative_to(ROOT)), first + n0, ln.strip(), tuple(argv[1:])))
    return cmds


COMMANDS = doc_commands()


def test_the_docs_have_commands_to_check() -> None:
    assert len(COMMANDS) > 20
    assert {c.doc for c in COMMANDS} >= {"README.md", "docs/tablets.md", "docs/line-protocol.md", "docs/cli.md"}


def test_ci_runs_exactly_the_readme_test_command() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    test_cmd = "python -m pip install -e '.[test]' && python -m pytest"
    assert test_cmd in readme
    ci = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    assert test_cmd in ci
    setup = readme[readme.index("## Set-up"): readme.index("## Retiming your own scene")]
    assert "virtual environment" in setup and "PEP 668" in setup and "python -m venv" in setup


# ---------------------------------------------------------------- what a command reads, and how to make it
def _make_take_perf(dst: Path) -> None:
    from replay.convert import convert

    convert(recordings.path("bounce", "bounce-performance.csv"), dst)


def _make_native(dst: Path) -> None:
    from scenefiles import load_scene
    from scenefiles.native import save_native

    save_native(load_scene(recordings.path("bounce", "bounce.gltf")).scene, dst)


def _make_gltf(dst: Path) -> None:
    doc = (recordings.path("bounce", "bounce.gltf")).read_text()
    shutil.copy(recordings.path("bounce", "bounce.bin"), dst.parent / "bounce.bin")
    dst.write_text(doc)


def _make_taps(dst: Path) -> None:
    dst.write_text("t\n" + "".join(f"{10 + 0.42 * i + 0.01 * i * i:.3f}\n" for i in range(11)))


def _make_path_csv(dst: Path) -> None:
    _make_gltf(dst.parent / "scene.gltf")
    r = _perftime(["path", "scene.gltf", "--target", "Ball", "--view", "front", "-o", dst.name], dst.parent)
    assert r.returncode == 0, r.stderr


def _make_negative_glb(dst: Path) -> None:
    """The ball as a .glb whose keys start at -1 s (as some exporters write them)."""
    import json
    import struct

    import numpy as np

    doc = json.loads(recordings.path("bounce", "bounce.gltf").read_text())
    blob = bytearray(recordings.path("bounce", "bounce.bin").read_bytes())
    for ai in {s["input"] for a in doc["animations"] for s in a["samplers"]}:
        acc = doc["accessors"][ai]
        off = doc["bufferViews"][acc["bufferView"]].get("byteOffset", 0) + acc.get("byteOffset", 0)
        t = np.frombuffer(bytes(blob[off: off + 4 * acc["count"]]), "<f4") - np.float32(1.0)
        blob[off: off + 4 * acc["count"]] = t.astype("<f4").tobytes()
        acc["min"], acc["max"] = [float(t.min())], [float(t.max())]
    del doc["buffers"][0]["uri"]
    blob += b"\0" * ((-len(blob)) % 4)
    jb = json.dumps(doc).encode()
    jb += b" " * ((-len(jb)) % 4)
    body = struct.pack("<II", len(jb), 0x4E4F534A) + jb + struct.pack("<II", len(blob), 0x004E4942) + bytes(blob)
    dst.write_bytes(struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body)


def _make_tap_perf(dst: Path) -> None:
    """A recording with one press of the primary button per key of the ball (11), as a tapping pen makes."""
    import numpy as np

    from capture.info import DeviceInfo
    from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples
    from replay.native import make_header, write_recording

    t = np.arange(0.0, 5.0, 0.005)
    s = empty_samples(t.shape[0])
    s["t"], s["x"], s["y"] = t, 100.0, 100.0
    s["flags"] = FLAG_VALID | FLAG_IN_RANGE
    for k in range(11):
        down = (t >= 0.2 + 0.43 * k) & (t < 0.25 + 0.43 * k)
        s["buttons"][down] = 1
        s["flags"][down] |= FLAG_CONTACT
    info = DeviceInfo(scheme="sim", name="tapping pen", url="sim://taps", units="pixels", dims=2)
    write_recording(dst, s, make_header(info.to_dict()), end={"reason": "made by tests/test_docs_commands.py"})


FIXTURES = {
    "scene.gltf": _make_gltf,
    "bounce.gltf": _make_gltf,
    "take.csv": lambda d: shutil.copy(recordings.path("bounce", "bounce-performance.csv"), d),
    "take.perf": _make_take_perf,
    "taps.perf": _make_tap_perf,
    "taps.csv": _make_taps,
    "scene.perftime.json": _make_native,
    "ball.perftime.json": _make_native,
    "shot.takes/take-001.perftime.json": _make_native,
    "shot.takes/take-001.perf": _make_take_perf,
    "ball-path.csv": _make_path_csv,
    "exported.glb": _make_negative_glb,
}


def _perftime(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    return subprocess.run([sys.executable, "-m", "perftime", *argv], cwd=cwd, capture_output=True, text=True,
                          env=env, timeout=600)


def _parsed(cmd: DocCommand):
    from perftime.cli import build_parser

    try:
        return build_parser().parse_args(list(cmd.argv))
    except SystemExit as exc:
        pytest.fail(f"{cmd}: the parser refuses it (exit {exc.code})")


def _outputs(args) -> set[str]:
    out = set()
    for name in ("output", "report", "plot", "file", "screenshot", "output_dir"):
        v = getattr(args, name, None)
        if isinstance(v, str) and not (args.command == "replay" and name == "file"):
            out.add(v.rstrip("/"))
    return out


def _inputs(cmd: DocCommand, args) -> list[str]:
    outs = _outputs(args)
    return [w for w in cmd.argv if w in FIXTURES and w not in outs] + \
        [w for w in cmd.argv if w not in FIXTURES and w not in outs and "/" not in w and "." in w
         and not w.startswith("-") and ":" not in w and w != "0"]


def why_not_run(cmd: DocCommand, args) -> str | None:
    """Why a command cannot run here (hardware, a window, photos, an input we cannot make), or None."""
    from capture.device import split_url

    c = args.command
    if c == "studio" and not args.screenshot:
        return "opens a window"
    urls = [args.url] if c == "record" else ([args.device] if c == "studio" and args.device else [])
    for url in urls:
        u = split_url(url)
        if u.scheme in HARDWARE_SCHEMES and "sim" not in (u.location, u.path.strip("/")):
            return f"needs a device ({u.scheme}:)"
    if c == "calibrate" and not getattr(args, "write_board", None):
        return "needs a camera or photos of a board"
    missing = [w for w in _inputs(cmd, args) if w not in FIXTURES]
    if missing:
        return f"reads {', '.join(missing)}, which this test does not make"
    return None


def _check_urls(cmd: DocCommand, args) -> None:
    from capture.registry import open_device

    c = args.command
    urls = [args.url] if c == "record" else ([args.device] if c == "studio" and args.device else [])
    for url in urls:
        try:
            open_device(url, do_open=False)  # the scheme and every option are checked; nothing is opened
        except Exception as exc:
            if "does not exist" in str(exc) or "No such file" in str(exc) or "cam.yaml" in str(exc):
                continue  # a file named in the URL that only the user has (a calibration, a video)
            pytest.fail(f"{cmd}: its device URL is refused: {exc}")


@pytest.mark.parametrize("cmd", COMMANDS, ids=[f"{c.doc}:{c.line}" for c in COMMANDS])
def test_doc_command(cmd: DocCommand, tmp_path: Path) -> None:
    args = _parsed(cmd)
    _check_urls(cmd, args)
    reason = why_not_run(cmd, args)
    if reason is not None:
        return  # parsed, its URL checked: as far as a machine without it can go
    for w in _inputs(cmd, args):
        (tmp_path / w).parent.mkdir(parents=True, exist_ok=True)
        if not (tmp_path / w).exists():
            taps = getattr(args, "taps", None) and w.endswith(".perf")
            (_make_tap_perf if taps else FIXTURES[w])(tmp_path / w)
    argv = list(cmd.argv)
    if args.command == "record" and args.duration is None:
        argv += ["--duration", SIM_DURATION]  # the docs stop it with Ctrl-C
    r = _perftime(argv, tmp_path)
    assert "Traceback" not in r.stderr, f"{cmd}\n{r.stderr}"
    assert r.returncode == 0, f"{cmd}: exit {r.returncode}\n{r.stderr}"
