"""The native perftime scene format: versioned, documented, hand-writable JSON.

A ``.perftime.json`` file holds the full curve model of
:mod:`retime.curves` and :mod:`retime.scene` -- key times, values,
interpolation, 2D handles, tangent modes, joined / broken handles, curve
kinds -- so that ``save_native`` followed by ``load_native`` gives back
arrays equal bit for bit (floats are written with ``repr`` precision).
The format is described for users in ``docs/scene-format.md``; the short
version::

    {"format": "perftime-scene", "version": 1,
     "nodes": [{"name": "Ball", "translation": [0, 0.5, 0]}],
     "animations": [{"name": "bounce", "channels": [
         {"node": "Ball", "path": "translation", "interp": "bezier", "keys": [
             {"t": 0, "v": [0, 1, 0]},
             {"t": 1, "v": [2, 0, 0]}]}]}]}

Conventions are glTF's: seconds, metres, +Y up, quaternions ``(x, y, z, w)``.

Every problem found while reading raises :class:`retime.errors.SceneError`
with a message naming the file, the JSON location and what was expected,
e.g. ``walk.perftime.json: animations[0].channels[2].keys[5].t: 1.2 is not
after the previous key's 1.5; key times must increase``.

In memory, the file's ``targets`` live in ``Scene.meta["targets"]`` (a dict
of name to :class:`retime.scene.Target`), its ``extras`` in
``Scene.meta["extras"]``; loading also sets ``Scene.meta["source"]``.
Other ``Scene.meta`` entries are runtime information and are not written.

The modules: :mod:`scenefiles.native.schema` (the format's names, fields and
defaults, shared by both directions), :mod:`scenefiles.native.read` (JSON to a
validated scene) and :mod:`scenefiles.native.write` (a scene to the shortest
JSON that loads back bit for bit, written atomically).
"""

from scenefiles.native.read import load_native, scene_from_dict
from scenefiles.native.schema import FORMAT, SUFFIX, VERSION, default_handles
from scenefiles.native.write import dumps_native, render_native, save_native, scene_to_dict

__all__ = [
    "FORMAT",
    "VERSION",
    "SUFFIX",
    "load_native",
    "render_native",
    "save_native",
    "scene_to_dict",
    "scene_from_dict",
    "dumps_native",
    "default_handles",
]
