"""Scene files by suffix: glTF 2.0 (``.gltf``, ``.glb``) and the native JSON format (``.json``)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from retime.errors import SceneError
from retime.scene import Channel, Scene

GLTF_SUFFIXES = (".gltf", ".glb")
NATIVE_SUFFIXES = (".json",)


@dataclass
class SceneFile:
    """A loaded scene and what is needed to write it back faithfully.

    Attributes
    ----------
    path : Path
    kind : {"gltf", "native"}
    scene : Scene
    doc : object
        The glTF document (for ``kind == "gltf"``), else ``None``.
    """

    path: Path
    kind: str
    scene: Scene
    doc: Any = None

    def input_files(self) -> list[Path]:
        """The files this scene was read from (the scene and any external buffers)."""
        files = [self.path.resolve()]
        if self.kind == "gltf" and self.doc is not None:
            for b in self.doc.json.get("buffers", []):
                uri = b.get("uri")
                if uri and not uri.startswith("data:"):
                    from urllib.parse import unquote

                    files.append((self.path.parent / unquote(uri)).resolve())
        return files


def load_scene(path: str | os.PathLike) -> SceneFile:
    """Read a scene file, choosing the format by suffix.

    Raises
    ------
    SceneError
        Missing file, unknown suffix, or an invalid file.
    """
    p = Path(path)
    if not p.exists():
        raise SceneError(f"{p}: no such scene file")
    if p.is_dir():
        raise SceneError(f"{p}: is a folder; expected a scene file (.gltf, .glb or a perftime .json)")
    suf = p.suffix.lower()
    if suf in GLTF_SUFFIXES:
        from scenefiles.gltf import load_gltf

        scene, doc = load_gltf(p)
        return SceneFile(p, "gltf", scene, doc)
    if suf in NATIVE_SUFFIXES:
        from scenefiles.native import load_native

        return SceneFile(p, "native", load_native(p))
    raise SceneError(
        f"{p}: unknown scene format {suf!r}; expected glTF 2.0 (.gltf, .glb) or a perftime scene (.json)"
    )


def render_scene(
    src: SceneFile, scene: Scene, out: str | os.PathLike, channels: list[Channel], *, force: bool = False
) -> list[tuple[Path, bytes]]:
    """The files :func:`save_scene` would write, in memory, without writing anything.

    Returns
    -------
    list of (Path, bytes)
        For a ``.gltf`` output its changed external buffers come first; the scene file is last.

    Raises
    ------
    SceneError
        As :func:`save_scene`.
    """
    o = Path(out)
    if not force and o.resolve() in src.input_files():
        raise SceneError(f"-o {o}: that is an input file; refusing to overwrite it (pass --force to allow)")
    suf = o.suffix.lower()
    if suf in NATIVE_SUFFIXES:
        from scenefiles.native import render_native

        return [(o, render_native(scene, o).encode("utf-8"))]
    if suf in GLTF_SUFFIXES:
        if src.kind != "gltf":
            raise SceneError(
                f"-o {o}: a perftime .json scene can only be written as .json (glTF output needs a glTF input)"
            )
        from scenefiles.gltf import render_gltf

        return render_gltf(src.doc, scene, o, channels=channels, force=force)
    raise SceneError(f"-o {o}: unknown output format {suf!r}; expected .gltf, .glb or .json")


def save_scene(
    src: SceneFile, scene: Scene, out: str | os.PathLike, channels: list[Channel], *, force: bool = False
) -> Path:
    """Write a retimed scene.

    A glTF input may be written as ``.gltf`` or ``.glb`` (only key times and
    tangents of ``channels`` change) or as a native ``.json``; a native
    input is written as native.

    Raises
    ------
    SceneError
        OUT is one of the inputs (unless ``force``), or the format pair is unsupported.
    """
    o = Path(out)
    if not force and o.resolve() in src.input_files():
        raise SceneError(f"-o {o}: that is an input file; refusing to overwrite it (pass --force to allow)")
    suf = o.suffix.lower()
    if suf in NATIVE_SUFFIXES:
        from scenefiles.native import save_native

        save_native(scene, o, overwrite=True)
        return o
    if suf in GLTF_SUFFIXES:
        if src.kind != "gltf":
            raise SceneError(
                f"-o {o}: a perftime .json scene can only be written as .json (glTF output needs a glTF input)"
            )
        from scenefiles.gltf import save_gltf

        save_gltf(src.doc, scene, o, channels=channels, force=force)
        return o
    raise SceneError(f"-o {o}: unknown output format {suf!r}; expected .gltf, .glb or .json")
