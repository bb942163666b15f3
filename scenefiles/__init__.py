"""scenefiles: scene files beside the pure numeric core.

Reading and writing the animated scenes that :mod:`retime` retimes:
glTF 2.0 (:mod:`scenefiles.gltf`, ``.gltf`` and ``.glb``) and the native
perftime JSON format (:mod:`scenefiles.native`, ``.perftime.json``), chosen
by suffix in :mod:`scenefiles.registry`.

This package imports :mod:`retime` (the scene model and its errors) and the
standard library; like the core it never imports a device, replay, pygame,
OpenCV or the front end.
"""

from scenefiles.registry import GLTF_SUFFIXES, NATIVE_SUFFIXES, SceneFile, load_scene, render_scene, save_scene

__all__ = ["GLTF_SUFFIXES", "NATIVE_SUFFIXES", "SceneFile", "load_scene", "render_scene", "save_scene"]
