"""Bundled demo data: scenes and the performances that time them (see PROVENANCE.txt in each folder)."""

from pathlib import Path

HERE = Path(__file__).resolve().parent


def path(*parts: str) -> Path:
    """Path of a bundled file, e.g. ``path("bounce", "bounce.gltf")``."""
    return HERE.joinpath(*parts)
