"""Write ``pendulum.gltf`` + ``pendulum.bin``: a small "foreign" scene made with pygltflib.

The scene, in glTF units (metres, seconds, +Y up):

``Pivot`` (node 0, at (0, 2, 0))
    rotates about +Z with ``CUBICSPLINE`` keys: angle ``A cos(2 pi t / T)``,
    ``A = 0.6`` rad, ``T = 2`` s, nine keys over one period, tangents the
    exact derivative of the quaternion.
``Bob`` (node 1, child of Pivot)
    an octahedron mesh with a "Brass" material, 1.5 m below the pivot.
``Marker`` (node 2)
    unrelated to the pendulum: translation ``LINEAR`` and scale ``STEP``.
``Camera`` (node 3)
    a perspective camera at (0, 1.2, 6) looking down -Z.

Run ``python recordings/foreign/make_pendulum.py [OUT_DIR]`` (default: this
script's folder).  The tests call :func:`build` to make a fresh copy.
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np
import pygltflib as g

AMPLITUDE = 0.6  # rad
PERIOD = 2.0  # s
ROD = 1.5  # m


def _pendulum_keys() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Key times (9,), quaternions (9, 4) and their time derivatives (9, 4), per second."""
    t = np.linspace(0.0, PERIOD, 9)
    w = 2 * np.pi / PERIOD
    th = AMPLITUDE * np.cos(w * t)
    dth = -AMPLITUDE * w * np.sin(w * t)
    q = np.zeros((9, 4))
    q[:, 2] = np.sin(th / 2)
    q[:, 3] = np.cos(th / 2)
    dq = np.zeros((9, 4))
    dq[:, 2] = 0.5 * np.cos(th / 2) * dth
    dq[:, 3] = -0.5 * np.sin(th / 2) * dth
    return t, q, dq


def build(out_dir: str | pathlib.Path, name: str = "pendulum") -> pathlib.Path:
    """Write ``<name>.gltf`` and ``<name>.bin`` into ``out_dir``; return the .gltf path."""
    out_dir = pathlib.Path(out_dir)
    blob = bytearray()
    views: list[g.BufferView] = []
    accessors: list[g.Accessor] = []

    def add(arr: np.ndarray, ctype: int, atype: str, *, target: int | None = None, minmax: bool = False) -> int:
        while len(blob) % 4:
            blob.append(0)
        data = np.ascontiguousarray(arr).tobytes()
        views.append(g.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(data), target=target))
        blob.extend(data)
        a2 = np.asarray(arr, dtype=np.float64).reshape(arr.shape[0], -1)
        acc = g.Accessor(bufferView=len(views) - 1, componentType=ctype, count=int(arr.shape[0]), type=atype)
        if minmax:
            acc.min = a2.min(axis=0).tolist()
            acc.max = a2.max(axis=0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    # octahedron, 0.15 m "radius"
    r = 0.15
    pos = np.array([[r, 0, 0], [-r, 0, 0], [0, r, 0], [0, -r, 0], [0, 0, r], [0, 0, -r]], dtype=np.float32)
    tris = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                     [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], dtype=np.uint16).reshape(-1)
    a_pos = add(pos, g.FLOAT, g.VEC3, target=g.ARRAY_BUFFER, minmax=True)
    a_idx = add(tris, g.UNSIGNED_SHORT, g.SCALAR, target=g.ELEMENT_ARRAY_BUFFER, minmax=True)

    t, q, dq = _pendulum_keys()
    spline = np.empty((27, 4), dtype=np.float32)
    spline[0::3], spline[1::3], spline[2::3] = dq, q, dq
    a_t = add(t.astype(np.float32), g.FLOAT, g.SCALAR, minmax=True)
    a_q = add(spline, g.FLOAT, g.VEC4)

    mt = np.array([0.0, 0.5, 1.0, 1.5], dtype=np.float32)
    mv = np.array([[2, 0, 0], [2, 0.5, 0], [2.5, 0.5, 0], [2, 0, 0]], dtype=np.float32)
    ms = np.array([[1, 1, 1], [1.5, 1.5, 1.5], [1, 1, 1], [0.5, 0.5, 0.5]], dtype=np.float32)
    a_mt = add(mt, g.FLOAT, g.SCALAR, minmax=True)
    a_mv = add(mv, g.FLOAT, g.VEC3)
    a_ms = add(ms, g.FLOAT, g.VEC3)

    doc = g.GLTF2(
        asset=g.Asset(generator="perftime recordings/foreign/make_pendulum.py (pygltflib)", version="2.0"),
        scene=0,
        scenes=[g.Scene(name="Pendulum", nodes=[0, 2, 3])],
        nodes=[
            g.Node(name="Pivot", translation=[0.0, 2.0, 0.0], children=[1]),
            g.Node(name="Bob", translation=[0.0, -ROD, 0.0], mesh=0),
            g.Node(name="Marker", translation=[2.0, 0.0, 0.0], mesh=0),
            g.Node(name="Camera", translation=[0.0, 1.2, 6.0], camera=0),
        ],
        meshes=[g.Mesh(name="Octahedron", primitives=[
            g.Primitive(attributes=g.Attributes(POSITION=a_pos), indices=a_idx, material=0)])],
        materials=[g.Material(name="Brass", pbrMetallicRoughness=g.PbrMetallicRoughness(
            baseColorFactor=[0.78, 0.57, 0.11, 1.0], metallicFactor=1.0, roughnessFactor=0.35))],
        cameras=[g.Camera(name="Camera", type="perspective",
                          perspective=g.Perspective(yfov=0.7, aspectRatio=16 / 9, znear=0.05, zfar=100.0))],
        animations=[
            g.Animation(name="Swing", samplers=[g.AnimationSampler(input=a_t, output=a_q, interpolation="CUBICSPLINE")],
                        channels=[g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=0, path="rotation"))]),
            g.Animation(name="MarkerBounce", samplers=[
                g.AnimationSampler(input=a_mt, output=a_mv, interpolation="LINEAR"),
                g.AnimationSampler(input=a_mt, output=a_ms, interpolation="STEP")],
                channels=[g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=2, path="translation")),
                          g.AnimationChannel(sampler=1, target=g.AnimationChannelTarget(node=2, path="scale"))]),
        ],
        accessors=accessors,
        bufferViews=views,
        buffers=[g.Buffer(byteLength=len(blob), uri=f"{name}.bin")],
    )
    (out_dir / f"{name}.bin").write_bytes(bytes(blob))
    path = out_dir / f"{name}.gltf"
    doc.save(str(path))
    return path


if __name__ == "__main__":
    target = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent
    print(build(target))
