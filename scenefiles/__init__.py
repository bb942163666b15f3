"""scenefiles: scene files beside the pure numeric core.

Reading and writing the animated scenes that :mod:`retime` retimes:
glTF 2.0 (:mod:`scenefiles.gltf`, ``.gltf`` and ``.glb``) and the native
perftime JSON format (:mod:`scenefiles.native`, ``.perftime.json``).  Every
choice of format by file name goes through one table,
:data:`scenefiles.registry.FORMATS`: its suffixes, reader, renderer and what
it can keep.  A new format (USD, FBX, ...) is one more entry there.

Every file is written through :mod:`atomicio`.  This package imports
:mod:`retime` (the scene model and its errors), :mod:`atomicio` and the
standard library; like the core it never imports a device, replay, pygame,
OpenCV or the front end.
"""

from scenefiles.registry import FORMATS, SceneFile, SceneFormat, load_scene, render_scene, save_scene

__all__ = ["FORMATS", "SceneFile", "SceneFormat", "load_scene", "render_scene", "save_scene"]
