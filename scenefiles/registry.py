"""Scene formats by suffix: the one table every read, write and accepted-suffix check goes through.

:data:`FORMATS` maps a format's name to a :class:`SceneFormat` -- its
suffixes, how it is read and rendered, what it can keep.  Today it holds
glTF 2.0 (``.gltf``, ``.glb``) and the native perftime JSON (``.json``).  A
new format (USD, FBX, ...) is one more :class:`SceneFormat` passed to
:func:`register`: a module with a reader returning ``(Scene, document)``
and a renderer returning the files to write; the CLI, the studio and their
error messages pick it up from here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from retime.errors import SceneError
from retime.scene import Channel, Scene

__all__ = [
    "FORMATS",
    "SceneFile",
    "SceneFormat",
    "accepted_suffixes",
    "find_format",
    "format_for_output",
    "load_scene",
    "register",
    "render_scene",
    "save_scene",
    "suffix_list",
]


@dataclass
class SceneFile:
    """A loaded scene and what is needed to write it back faithfully.

    Attributes
    ----------
    path : Path
    kind : str
        The name of its format in :data:`FORMATS` (``"gltf"`` or ``"native"``).
    scene : Scene
    doc : object
        The format's document as read (a glTF's :class:`~scenefiles.gltf.GltfDocument`),
        or ``None`` when the scene is all the format keeps.
    """

    path: Path
    kind: str
    scene: Scene
    doc: Any = None

    def input_files(self) -> list[Path]:
        """The files this scene was read from (the scene and any external buffers)."""
        files = [self.path.resolve()]
        extra = FORMATS[self.kind].extra_inputs
        if extra is not None:
            files += extra(self)
        return files


#: ``render(src, scene, out, channels, force) -> [(path, bytes), ...]``, the files to write, the scene file last
Renderer = Callable[[SceneFile, Scene, Path, list[Channel], bool], list[tuple[Path, bytes]]]


@dataclass(frozen=True)
class SceneFormat:
    """One scene file format.

    Attributes
    ----------
    name : str
        Key in :data:`FORMATS`; also :attr:`SceneFile.kind`.
    title : str
        For "expected ..." messages, e.g. ``"glTF 2.0"``.
    noun : str
        What its files are called in a sentence, e.g. ``"glTF"``.
    suffixes : tuple of str
        Lower-case file name endings, with the dot.
    keeps : str
        What a written file keeps, in one sentence (for docs and help).
    load : callable
        ``load(path) -> (Scene, document or None)``; raises SceneError.
    render : callable
        See :data:`Renderer`; raises SceneError.
    writes_from : frozenset of str or None
        The input formats it can be written from; None for any (it holds
        the whole scene), ``{"gltf"}`` for a copy of the source document.
    negative_times : bool
        Whether it can hold keys before 0 s.
    handles_2d : bool
        Whether it holds free 2-D Bezier handles (else only Hermite tangents).
    sidecars : callable
        ``sidecars(out) -> [Path]``: files an output may write beside itself.
    extra_inputs : callable or None
        ``extra_inputs(scene_file) -> [Path]``: files besides the scene file it was read from.
    """

    name: str
    title: str
    noun: str
    suffixes: tuple[str, ...]
    keeps: str
    load: Callable[[Path], tuple[Scene, Any]]
    render: Renderer
    writes_from: frozenset[str] | None = None
    negative_times: bool = True
    handles_2d: bool = True
    sidecars: Callable[[Path], list[Path]] = field(default=lambda out: [])
    extra_inputs: Callable[[SceneFile], list[Path]] | None = None


FORMATS: dict[str, SceneFormat] = {}
"""Every scene format, by name, in the order they were registered."""


def register(fmt: SceneFormat) -> SceneFormat:
    """Add a format to :data:`FORMATS`.

    Raises
    ------
    ValueError
        Its name or one of its suffixes is taken, or a suffix is not lower case with a dot.
    """
    if fmt.name in FORMATS:
        raise ValueError(f"scene format {fmt.name!r} is already registered")
    for s in fmt.suffixes:
        if not s.startswith(".") or s != s.lower():
            raise ValueError(f"scene format {fmt.name!r}: suffix {s!r} must be lower case and start with a dot")
        other = find_format(Path("x" + s))
        if other is not None:
            raise ValueError(f"scene format {fmt.name!r}: suffix {s!r} is already {other.name!r}'s")
    FORMATS[fmt.name] = fmt
    return fmt


def accepted_suffixes() -> tuple[str, ...]:
    """Every suffix some format reads and writes, in registry order."""
    return tuple(s for f in FORMATS.values() for s in f.suffixes)


def suffix_list() -> str:
    """The accepted suffixes for a message: ``".gltf, .glb or .json"``."""
    s = accepted_suffixes()
    return s[0] if len(s) == 1 else ", ".join(s[:-1]) + " or " + s[-1]


def _expected() -> str:
    """``"glTF 2.0 (.gltf, .glb) or a perftime scene (.json)"``."""
    parts = [f"{f.title} ({', '.join(f.suffixes)})" for f in FORMATS.values()]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " or " + parts[-1]


def find_format(path: str | os.PathLike) -> SceneFormat | None:
    """The format a file name's suffix names, or None."""
    suf = Path(path).suffix.lower()
    for f in FORMATS.values():
        if suf in f.suffixes:
            return f
    return None


def format_for_output(path: str | os.PathLike, option: str = "-o") -> SceneFormat:
    """The format to write ``path`` in.

    Raises
    ------
    SceneError
        ``"<option> <path>: unknown output format '.x'; expected .gltf, .glb or .json"``.
    """
    fmt = find_format(path)
    if fmt is None:
        raise SceneError(f"{option} {path}: unknown output format {Path(path).suffix.lower()!r}; "
                         f"expected {suffix_list()}")
    return fmt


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
        raise SceneError(f"{p}: is a folder; expected a scene file ({suffix_list()})")
    fmt = find_format(p)
    if fmt is None:
        raise SceneError(f"{p}: unknown scene format {p.suffix.lower()!r}; expected {_expected()}")
    scene, doc = fmt.load(p)
    return SceneFile(p, fmt.name, scene, doc)


def _writer_for(src: SceneFile, o: Path, force: bool) -> SceneFormat:
    """The output format, after refusing an input as output and a format pair that cannot be written."""
    if not force and o.resolve() in src.input_files():
        raise SceneError(f"-o {o}: that is an input file; refusing to overwrite it (pass --force to allow)")
    fmt = format_for_output(o)
    if fmt.writes_from is not None and src.kind not in fmt.writes_from:
        can = [s for f in FORMATS.values() if f.writes_from is None or src.kind in f.writes_from for s in f.suffixes]
        raise SceneError(f"-o {o}: a {FORMATS[src.kind].noun} scene can only be written as {', '.join(can)} "
                         f"({fmt.noun} output needs a {fmt.noun} input)")
    return fmt


def render_scene(
    src: SceneFile, scene: Scene, out: str | os.PathLike, channels: list[Channel], *, force: bool = False
) -> list[tuple[Path, bytes]]:
    """The files :func:`save_scene` would write, in memory, without writing anything.

    Returns
    -------
    list of (Path, bytes)
        Sidecar files (a ``.gltf`` output's changed external buffers) come first; the scene file is last.

    Raises
    ------
    SceneError
        As :func:`save_scene`.
    """
    o = Path(out)
    fmt = _writer_for(src, o, force)
    return fmt.render(src, scene, o, channels, force)


def save_scene(
    src: SceneFile, scene: Scene, out: str | os.PathLike, channels: list[Channel], *, force: bool = False
) -> Path:
    """Write a retimed scene, every file atomically (:func:`atomicio.write_atomic_all`).

    A glTF input may be written as ``.gltf`` or ``.glb`` (only key times and
    tangents of ``channels`` change) or as a native ``.json``; a native
    input is written as native.

    Raises
    ------
    SceneError
        OUT is one of the inputs (unless ``force``), a folder, in a missing
        folder, or the format pair is unsupported.
    OSError
        The file system refuses the write (:class:`atomicio.AtomicWriteError`
        naming the file); nothing was written.
    """
    from atomicio import write_atomic_all

    o = Path(out)
    files = render_scene(src, scene, o, channels, force=force)
    if o.is_dir():
        raise SceneError(f"{o}: is a folder; expected a file name such as {o.stem}-retimed{o.suffix}")
    if not o.parent.is_dir():
        raise SceneError(f"{o}: the folder {o.parent} does not exist")
    write_atomic_all(files)
    return o


# ----------------------------------------------------------------------------- the formats of today
def _load_gltf(p: Path) -> tuple[Scene, Any]:
    from scenefiles.gltf import load_gltf

    return load_gltf(p)


def _render_gltf(src: SceneFile, scene: Scene, o: Path, channels: list[Channel], force: bool) -> list[tuple[Path, bytes]]:
    from scenefiles.gltf import render_gltf

    return render_gltf(src.doc, scene, o, channels=channels, force=force)


def _gltf_buffer_files(sf: SceneFile) -> list[Path]:
    from urllib.parse import unquote

    files = []
    if sf.doc is not None:
        for b in sf.doc.json.get("buffers", []):
            uri = b.get("uri")
            if uri and not uri.startswith("data:"):
                files.append((sf.path.parent / unquote(uri)).resolve())
    return files


def _gltf_sidecars(out: Path) -> list[Path]:
    # a .gltf writes changed buffers beside it; the usual name is <stem>.bin (render_gltf avoids taken names)
    return [out.with_suffix(".bin")] if out.suffix.lower() == ".gltf" else []


def _load_native(p: Path) -> tuple[Scene, Any]:
    from scenefiles.native import load_native

    return load_native(p), None


def _render_native(src: SceneFile, scene: Scene, o: Path, channels: list[Channel], force: bool) -> list[tuple[Path, bytes]]:
    from scenefiles.native import render_native

    return [(o, render_native(scene, o).encode("utf-8"))]


GLTF = register(SceneFormat(
    name="gltf", title="glTF 2.0", noun="glTF", suffixes=(".gltf", ".glb"),
    keeps="the whole file as read (meshes, materials, images, extensions, JSON key order); only the key times "
          "and CUBICSPLINE tangents of the retimed channels change; key times >= 0, tangents but no free handles",
    load=_load_gltf, render=_render_gltf, writes_from=frozenset({"gltf"}), negative_times=False, handles_2d=False,
    sidecars=_gltf_sidecars, extra_inputs=_gltf_buffer_files,
))

NATIVE = register(SceneFormat(
    name="native", title="a perftime scene", noun="perftime .json", suffixes=(".json",),
    keeps="perftime's whole curve model bit for bit: key times, values, interpolation, 2-D handles, tangent "
          "modes, broken handles, curve kinds, targets and extras (docs/scene-format.md)",
    load=_load_native, render=_render_native,
))
