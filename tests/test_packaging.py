"""What ``pip install .`` (not editable) ships: every data file inside a package must be package data.

An editable install reads the source tree, so a data file left out of
``[tool.setuptools.package-data]`` goes unnoticed until a user installs with
the README's first command: ``capture/hid/quirks.json`` was missing, and no
HID tablet (not even ``hid://sim``) could be opened.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _package_data() -> dict[str, list[str]]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return cfg["tool"]["setuptools"]["package-data"]


def _packages() -> list[str]:
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    include = cfg["tool"]["setuptools"]["packages"]["find"]["include"]
    return sorted({p.rstrip("*") for p in include})


def test_every_data_file_in_a_package_is_package_data():
    data = _package_data()
    missing = []
    for pkg in _packages():
        base = ROOT / pkg
        for f in base.rglob("*"):
            if not f.is_file() or f.suffix in (".py", ".pyc") or "__pycache__" in f.parts:
                continue
            # (setuptools globs each pattern relative to the package's folder)
            if not any(f in set(base.glob(pat)) for pat in data.get(pkg, [])):
                missing.append(f"{pkg}/{f.relative_to(base).as_posix()}")
    assert not missing, f"not in [tool.setuptools.package-data] of pyproject.toml: {missing}"

