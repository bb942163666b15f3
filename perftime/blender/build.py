"""Build the Blender extension zip: ``python -m perftime.blender build -o dist/``.

The zip holds what ``blender --command extension build`` would put in one:

- ``blender_manifest.toml`` (from the template beside this file, with its
  ``wheels`` list filled in, and ``platforms`` when platform wheels are given);
- ``__init__.py``, a shim whose ``register()`` / ``unregister()`` call
  :mod:`perftime.blender`'s;
- ``wheels/perftime-VERSION-py3-none-any.whl``: perftime's pure-Python
  packages that the extension's modules import, eagerly or inside a
  function, found by reading their imports (:func:`bundled_packages`:
  today ``perftime``, ``retime``, ``replay``, ``capture``, ``scenefiles``
  and ``atomicio``; not the demo ``recordings``), written
  directly (no build step, nothing written into the source tree), with no
  declared dependencies: Blender installs bundled wheels without resolving
  any, and perftime inside Blender needs only numpy (bundled with Blender)
  and scipy;
- every ``.whl`` in ``--wheels DIR`` (scipy for each platform you build
  for; see docs/blender.md for the ``pip download`` line).
"""

from __future__ import annotations

import argparse
import ast
import base64
import hashlib
import os
import re
import sys
import tomllib
import zipfile
from pathlib import Path

#: The modules Blender loads: the extension's own, not its build and screenshot tools (they run outside Blender).
BLENDER_MODULES = (
    "perftime.blender",
    "perftime.blender.operators",
    "perftime.blender.perform",
    "perftime.blender.run",
    "perftime.blender.bridge",
    "perftime.blender.model",
    "perftime.blender.fcurves",
    "perftime.blender.draw",
)

SHIM = '''"""perftime as a Blender extension: the code lives in the bundled perftime wheel (perftime.blender)."""


def register():
    from perftime.blender import register as _register

    _register()


def unregister():
    from perftime.blender import unregister as _unregister

    _unregister()
'''


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("perftime")
    except metadata.PackageNotFoundError:
        return "0.1.0"


def _source_root() -> Path:
    """The folder holding the ``perftime`` package (and the other packages of the source tree)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "perftime" / "__init__.py").exists():
        raise SystemExit(f"build: cannot find the perftime package under {root}")
    return root


def _module_file(root: Path, name: str) -> Path | None:
    """The source file of module ``name`` under ``root`` (a package's ``__init__.py``), or None."""
    p = root.joinpath(*name.split("."))
    if (p / "__init__.py").is_file():
        return p / "__init__.py"
    if p.with_suffix(".py").is_file():
        return p.with_suffix(".py")
    return None


def import_closure(root: Path, start: tuple[str, ...] = BLENDER_MODULES) -> tuple[set[str], set[str]]:
    """The source tree's modules that ``start`` needs, and the other top-level modules they import.

    Every ``import`` statement counts, at the top of a module or inside a
    function, under ``try`` or not (read with :mod:`ast`; nothing is
    imported), followed transitively through the tree's own modules.

    Parameters
    ----------
    root : Path
        The source tree (the folder holding ``perftime/``).
    start : tuple of str
        Dotted module names to start from.

    Returns
    -------
    modules : set of str
        Dotted names of the tree's modules (and their parent packages).
    external : set of str
        Top-level names imported that are not the tree's (the standard
        library, numpy, scipy, bpy, ...).
    """
    seen: set[str] = set()
    external: set[str] = set()
    todo = list(start)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        f = _module_file(root, name)
        if f is None:
            continue
        seen.add(name)
        parts = name.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))  # parent packages run first
        pkg = parts if f.name == "__init__.py" else parts[:-1]
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"), filename=str(f))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
                names = [base] + [f"{base}.{a.name}" for a in node.names]
            else:
                continue
            for n in names:
                if not n:
                    continue
                if _module_file(root, n.split(".")[0]) is None:
                    external.add(n.split(".")[0])
                elif _module_file(root, n) is not None:
                    todo.append(n)
    return seen, external


def bundled_packages(root: Path) -> tuple[str, ...]:
    """Top-level packages of the tree the extension needs (:func:`import_closure`), ``perftime`` first."""
    mods, _ext = import_closure(root)
    tops = {m.split(".")[0] for m in mods}
    return ("perftime",) + tuple(sorted(tops - {"perftime"}))


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def write_core_wheel(out_dir: Path, version: str | None = None) -> Path:
    """Write ``perftime-VERSION-py3-none-any.whl`` of the pure packages into ``out_dir``.

    Package data (``capture/hid/profiles.json``) goes in; ``__pycache__``
    and the bundled demo recordings do not.
    """
    version = version or _version()
    root = _source_root()
    name = f"perftime-{version}-py3-none-any.whl"
    dist = f"perftime-{version}.dist-info"
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / name
    records = []
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for pkg in bundled_packages(root):
            for f in sorted((root / pkg).rglob("*")):
                if f.is_dir() or "__pycache__" in f.parts or f.suffix in (".pyc", ".pyo"):
                    continue
                if f.suffix not in (".py", ".json", ".toml"):
                    continue
                arc = f.relative_to(root).as_posix()
                data = f.read_bytes()
                z.writestr(arc, data)
                records.append(_record_line(arc, data))
        meta = (f"Metadata-Version: 2.1\nName: perftime\nVersion: {version}\n"
                "Summary: perftime core for Blender (numpy and scipy come from Blender / bundled wheels)\n")
        wheel = "Wheel-Version: 1.0\nGenerator: perftime.blender.build\nRoot-Is-Purelib: true\nTag: py3-none-any\n"
        for fname, text in (("METADATA", meta), ("WHEEL", wheel)):
            arc = f"{dist}/{fname}"
            z.writestr(arc, text)
            records.append(_record_line(arc, text.encode()))
        records.append(f"{dist}/RECORD,,")
        z.writestr(f"{dist}/RECORD", "\n".join(records) + "\n")
    return path


def wheel_platforms(tag: str) -> list[str]:
    """Blender platform names of a wheel's platform tag (``any`` -> [])."""
    out = set()
    for t in tag.split("."):
        if t == "any":
            continue
        if "linux" in t:
            out.add("linux-arm64" if "aarch64" in t else "linux-x64")
        elif t.startswith("win"):
            out.add("windows-arm64" if "arm64" in t else "windows-x64")
        elif t.startswith("macosx"):
            if t.endswith("universal2"):
                out.update(("macos-arm64", "macos-x64"))
            else:
                out.add("macos-arm64" if t.endswith("arm64") else "macos-x64")
        else:
            raise SystemExit(f"build: cannot tell the Blender platform of wheel tag {t!r}")
    return sorted(out)


def _platforms(wheels: list[Path]) -> list[str]:
    plats: set[str] = set()
    for w in wheels:
        plats.update(wheel_platforms(w.stem.split("-")[-1]))
    return sorted(plats)


def manifest_text(wheels: list[str], platforms: list[str]) -> str:
    """The manifest template with ``wheels`` (and ``platforms``) filled in."""
    tpl = (Path(__file__).with_name("blender_manifest.toml")).read_text(encoding="utf-8")
    listing = "wheels = [\n" + "".join(f'  "./wheels/{w}",\n' for w in wheels) + "]"
    text = re.sub(r"^wheels = \[\]$", listing, tpl, flags=re.M)
    if platforms:
        text = text.replace(listing, listing + "\nplatforms = [" + ", ".join(f'"{p}"' for p in platforms) + "]")
    tomllib.loads(text)  # still valid TOML
    return text


def build(out_dir: Path, extra_wheels: Path | None = None) -> Path:
    """Build the extension zip in ``out_dir``; returns its path."""
    version = _version()
    staging = out_dir / ".perftime-wheels"
    core = write_core_wheel(staging, version)
    wheels = [core]
    if extra_wheels is not None:
        found = sorted(Path(extra_wheels).glob("*.whl"))
        if not found:
            raise SystemExit(f"build: --wheels {extra_wheels}: no .whl files there")
        wheels += found
    plats = _platforms(wheels)
    text = manifest_text([w.name for w in wheels], plats)
    suffix = "" if len(plats) != 1 else f"-{plats[0]}"
    zpath = out_dir / f"perftime-{version}{suffix}.zip"
    part = zpath.with_name(f".{zpath.name}.{os.getpid()}.part")  # written whole, then renamed into place
    try:
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("blender_manifest.toml", text)
            z.writestr("__init__.py", SHIM)
            for w in wheels:
                z.write(w, f"wheels/{w.name}")
        os.replace(part, zpath)
    finally:
        part.unlink(missing_ok=True)
    core.unlink()
    try:
        staging.rmdir()
    except OSError:
        pass
    return zpath


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m perftime.blender",
                                description="Tools for perftime's Blender extension.")
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="build the extension zip (install it with Edit > Preferences > Get Extensions "
                                     "> Install from Disk, or blender --command extension install-file)")
    b.add_argument("-o", "--output", default="dist", metavar="DIR", help="folder for the zip (default dist/)")
    b.add_argument("--wheels", default=None, metavar="DIR",
                   help="also bundle every .whl in DIR (scipy for each platform; see docs/blender.md)")
    sh = sub.add_parser("screenshot", help="render the perform overlay over the camera view to a PNG (needs bpy)")
    sh.add_argument("-o", "--output", default="docs/img/blender-overlay.png", metavar="PNG")
    args = p.parse_args(argv)
    if args.cmd == "screenshot":
        from perftime.blender.screenshot import make

        print(f"wrote {make(Path(args.output))}")
        return 0
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    z = build(out, Path(args.wheels) if args.wheels else None)
    print(f"wrote {z}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
