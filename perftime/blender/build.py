"""Build the Blender extension zip: ``python -m perftime.blender build -o dist/``.

The zip holds what ``blender --command extension build`` would put in one:

- ``blender_manifest.toml`` (from the template beside this file, with its
  ``wheels`` list filled in, and ``platforms`` when platform wheels are given);
- ``__init__.py``, a shim whose ``register()`` / ``unregister()`` call
  :mod:`perftime.blender`'s;
- ``wheels/perftime-VERSION-py3-none-any.whl``: perftime's pure-Python
  packages (``perftime``, ``retime``, ``replay``, ``capture``), written
  directly (no build step, nothing written into the source tree), with no
  declared dependencies: Blender installs bundled wheels without resolving
  any, and perftime inside Blender needs only numpy (bundled with Blender)
  and scipy;
- every ``.whl`` in ``--wheels DIR`` (scipy for each platform you build
  for; see docs/blender.md for the ``pip download`` line).
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import re
import sys
import tomllib
import zipfile
from pathlib import Path

PACKAGES = ("perftime", "retime", "replay", "capture")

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
    """The folder holding the ``perftime``, ``retime``, ``replay`` and ``capture`` packages."""
    root = Path(__file__).resolve().parents[2]
    missing = [p for p in PACKAGES if not (root / p / "__init__.py").exists()]
    if missing:
        raise SystemExit(f"build: cannot find the package(s) {', '.join(missing)} under {root}")
    return root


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
        for pkg in PACKAGES:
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
    with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("blender_manifest.toml", text)
        z.writestr("__init__.py", SHIM)
        for w in wheels:
            z.write(w, f"wheels/{w.name}")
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
