"""atomicio: the one atomic writer -- temp file beside the target, fsync, rename, nothing left on error."""

from __future__ import annotations

import ast
import os
import stat
from pathlib import Path

import pytest

import atomicio
from atomicio import AtomicWriteError, write_atomic, write_atomic_all

ROOT = Path(__file__).resolve().parents[1]


def test_writes_bytes_and_text_and_replaces(tmp_path: Path) -> None:
    p = tmp_path / "a.txt"
    assert write_atomic(p, "héllo\n") == p
    assert p.read_bytes() == "héllo\n".encode("utf-8")
    write_atomic(p, b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_a_replaced_file_keeps_its_mode_and_a_new_one_follows_the_umask(tmp_path: Path) -> None:
    p = tmp_path / "script.sh"
    p.write_text("old")
    os.chmod(p, 0o750)
    write_atomic(p, "new")
    assert stat.S_IMODE(os.stat(p).st_mode) == 0o750
    um = os.umask(0o027)
    try:
        q = write_atomic(tmp_path / "fresh", "x")
    finally:
        os.umask(um)
    assert stat.S_IMODE(os.stat(q).st_mode) == 0o640


def test_no_overwrite_refuses_an_existing_file_and_leaves_it(tmp_path: Path) -> None:
    p = tmp_path / "keep.csv"
    p.write_text("mine")
    with pytest.raises(FileExistsError):
        write_atomic(p, "theirs", overwrite=False)
    assert p.read_text() == "mine" and os.listdir(tmp_path) == ["keep.csv"]


def test_no_overwrite_refuses_a_file_that_appears_while_writing(tmp_path: Path, monkeypatch) -> None:
    p = tmp_path / "race.perf"
    real_stage = atomicio._stage

    def stage_then_someone_writes(path: Path, data: bytes) -> Path:
        tmp = real_stage(path, data)
        path.write_text("appeared meanwhile")
        return tmp

    monkeypatch.setattr(atomicio, "_stage", stage_then_someone_writes)
    with pytest.raises(FileExistsError):
        write_atomic(p, "mine", overwrite=False)
    assert p.read_text() == "appeared meanwhile" and os.listdir(tmp_path) == ["race.perf"]


def test_without_hard_links_no_overwrite_still_writes_a_new_file(tmp_path: Path, monkeypatch) -> None:
    def no_links(src, dst):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_links)
    p = write_atomic(tmp_path / "new.json", "{}", overwrite=False)
    assert p.read_text() == "{}" and os.listdir(tmp_path) == ["new.json"]


def test_a_failed_rename_keeps_the_old_file_and_leaves_no_temporary(tmp_path: Path, monkeypatch) -> None:
    p = tmp_path / "out.gltf"
    p.write_text("old")

    def full_disk(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(p, "new")
    assert p.read_text() == "old" and os.listdir(tmp_path) == ["out.gltf"]


def test_data_and_folder_are_fsynced_before_and_after_the_rename(tmp_path: Path, monkeypatch) -> None:
    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))[1])
    write_atomic(tmp_path / "x", b"data")
    assert events[0] == "fsync" and "replace" in events
    if os.name == "posix":
        assert events[-1] == "fsync"  # the folder, so the rename survives a power cut


def test_write_all_writes_nothing_when_one_file_cannot_be_written(tmp_path: Path) -> None:
    good = tmp_path / "scene.gltf"
    bad = tmp_path / "no-such-folder" / "scene.bin"
    with pytest.raises(AtomicWriteError) as e:
        write_atomic_all([(good, b"json"), (bad, b"bin")])
    assert e.value.path == bad and e.value.strerror
    assert os.listdir(tmp_path) == []


def test_write_all_renames_in_order(tmp_path: Path, monkeypatch) -> None:
    order: list[str] = []
    real_replace = os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: (order.append(Path(b).name), real_replace(a, b))[1])
    got = write_atomic_all([(tmp_path / "x.bin", b"1"), (tmp_path / "x.gltf", b"2")])
    assert [p.name for p in got] == order == ["x.bin", "x.gltf"]
    assert (tmp_path / "x.bin").read_bytes() == b"1" and sorted(os.listdir(tmp_path)) == ["x.bin", "x.gltf"]


def test_atomicio_imports_only_the_standard_library() -> None:
    tree = ast.parse((ROOT / "atomicio" / "__init__.py").read_text(encoding="utf-8"))
    mods = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    mods |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert mods <= {"__future__", "os", "tempfile", "pathlib", "typing"}


def test_every_output_goes_through_atomicio() -> None:
    """No other module renames temporary files into place (the one writer, not several)."""
    allowed = {
        ROOT / "atomicio" / "__init__.py",
        ROOT / "capture" / "serial" / "sim.py",  # moves a pseudo-terminal's symlink into place, not an output
        ROOT / "perftime" / "blender" / "build.py",  # a zip built entry by entry, renamed when complete
    }
    hits = []
    for pkg in ("perftime", "replay", "retime", "scenefiles", "capture", "recordings"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            if f in allowed:
                continue
            text = f.read_text(encoding="utf-8")
            for needle in ("os.replace(", "os.rename(", "mkstemp(", "NamedTemporaryFile("):
                if needle in text:
                    hits.append(f"{f.relative_to(ROOT)}: {needle}")
    assert not hits, hits
