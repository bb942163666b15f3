"""Reading and writing glTF 2.0 (``.gltf`` and ``.glb``) for retiming.

:func:`load_gltf` turns a glTF file into a :class:`~retime.scene.Scene` and
keeps the parsed file in a :class:`GltfDocument`.  :func:`save_gltf` writes
a copy of that document in which only what retiming changes is changed:
the key times (sampler inputs) of the given channels and, for
``CUBICSPLINE`` samplers, their tangents.  Everything else (meshes,
materials, images, extras, extensions, unknown properties, other
animations, the key order of the JSON) comes out as it went in.

The modules, in the order data flows through them:

- :mod:`scenefiles.gltf.document`: the file as read (JSON, buffers, the GLB
  container), accessor decoding by the specification's formulas;
- :mod:`scenefiles.gltf.read`: the document to a scene (nodes, cameras,
  channels as curves);
- :mod:`scenefiles.gltf.buffers`: which bytes an accessor occupies, where new
  data may go, packing buffers into a GLB's BIN chunk;
- :mod:`scenefiles.gltf.write`: a retimed copy (gather, encode, lay out,
  serialise) and the atomic write.
"""

from scenefiles.gltf.document import GltfDocument
from scenefiles.gltf.read import load_gltf
from scenefiles.gltf.write import render_gltf, save_gltf

__all__ = ["GltfDocument", "load_gltf", "render_gltf", "save_gltf"]
