"""perftime inside Blender: perform over the viewport and retime the active object's keys.

``register()`` / ``unregister()`` are what Blender calls for the extension
(see ``blender_manifest.toml`` beside this file, and ``python -m
perftime.blender build`` for the zip).  ``bpy`` is imported only there, so
``import perftime.blender`` works without Blender and the pure parts
(:mod:`perftime.blender.fcurves`, :mod:`perftime.blender.model`,
:mod:`perftime.blender.perform`) are tested without it.

Operators: ``bpy.ops.perftime.retime(filepath=TAKE, method='AUTO')``,
``bpy.ops.perftime.perform()`` (modal, 3D viewport),
``bpy.ops.perftime.undo_retime()``; panel: View3D › Sidebar › perftime.
"""

from __future__ import annotations

__all__ = ["register", "unregister"]


def register() -> None:
    """Register perftime's operators, settings and panel with Blender."""
    from perftime.blender import operators

    operators.register()


def unregister() -> None:
    """Remove what :func:`register` added."""
    from perftime.blender import operators

    operators.unregister()
