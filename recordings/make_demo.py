"""Regenerate the bundled demo: a ball bouncing five times, and a performance of it.

Run from the repository root:  python -m recordings.make_demo

The scene is written with pygltflib (not with perftime's own glTF writer), so
reading it also exercises a file made by another tool.  The performance is
synthetic: the ball's own path, traced with physically plausible timing
(time from apex to ground grows with the square root of the height), with
per-bounce timing variation, a slow tracing wobble of a few pixels, pointer
jitter and 125 Hz sampling with timestamp jitter, as a mouse delivers them.
"""

from __future__ import annotations

import base64
import struct
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent / "bounce"
HEIGHTS = [2.0, 0.0, 1.45, 0.0, 1.05, 0.0, 0.75, 0.0, 0.5, 0.0, 0.32]
KEY_SPACING = 0.5  # the novice's arbitrary, even timing: a key every half second
VIEWPORT = (1280, 720)


def ball_curves():
    from retime.curves import Curve, Interp, TangentMode
    from retime.scene import axis_angle_quat

    n = len(HEIGHTS)
    times = np.arange(n) * KEY_SPACING
    x = np.linspace(-3.0, 3.0, n)
    y = np.array(HEIGHTS) + 0.25  # the ball's radius: it touches the ground at y = 0
    vals = np.column_stack([x, y, np.zeros(n)]).astype(np.float32).astype(np.float64)
    c = Curve.from_keys(times, vals, Interp.BEZIER)
    # apexes flat; at each contact the ball leaves as fast as it arrived (broken tangents)
    slope_in = np.zeros((n, 3))
    slope_out = np.zeros((n, 3))
    vx = (x[-1] - x[0]) / (times[-1] - times[0])
    slope_in[:, 0] = slope_out[:, 0] = vx
    for i in range(1, n, 2):
        drop = HEIGHTS[i - 1]
        rise = HEIGHTS[i + 1] if i + 1 < n else 0.0
        slope_in[i, 1] = -2.0 * drop / KEY_SPACING
        slope_out[i, 1] = 2.0 * rise / KEY_SPACING
    slope_in = slope_in.astype(np.float32).astype(np.float64)
    slope_out = slope_out.astype(np.float32).astype(np.float64)
    tr = Curve.from_hermite(times, vals, slope_in, slope_out)
    del c, TangentMode
    angle = -np.linspace(0, 2 * np.pi * 2.5, n)
    q = axis_angle_quat([0, 0, 1], angle).astype(np.float32).astype(np.float64)
    rot = Curve.from_keys(times, q, Interp.LINEAR, kind="quaternion")
    return times, tr, rot, slope_in, slope_out


def sphere(r=0.25, nu=16, nv=10):
    us = np.linspace(0, 2 * np.pi, nu + 1)
    vs = np.linspace(0, np.pi, nv + 1)
    pts = []
    for v in vs:
        for u in us:
            pts.append([r * np.sin(v) * np.cos(u), r * np.cos(v), r * np.sin(v) * np.sin(u)])
    pts = np.array(pts, dtype=np.float32)
    idx = []
    w = nu + 1
    for j in range(nv):
        for i in range(nu):
            a, b, c, d = j * w + i, j * w + i + 1, (j + 1) * w + i, (j + 1) * w + i + 1
            idx += [a, c, b, b, c, d]
    return pts, np.array(idx, dtype=np.uint16)


def write_scene(path: Path) -> None:
    import pygltflib as g

    times, tr, rot, sin_, sout = ball_curves()
    pts, idx = sphere()
    ground = np.array([[-4, 0, -1.5], [4, 0, -1.5], [4, 0, 1.5], [-4, 0, 1.5]], dtype=np.float32)
    gidx = np.array([0, 2, 1, 0, 3, 2], dtype=np.uint16)
    cs = np.empty((len(times), 3, 3), dtype=np.float32)
    cs[:, 0], cs[:, 1], cs[:, 2] = sin_, tr.values, sout
    blobs = [
        pts.tobytes(), idx.tobytes(), ground.tobytes(), gidx.tobytes(),
        times.astype(np.float32).tobytes(), cs.tobytes(), rot.values.astype(np.float32).tobytes(),
    ]
    data = b""
    views = []
    for b in blobs:
        while len(data) % 4:
            data += b"\0"
        views.append((len(data), len(b)))
        data += b
    bv = [g.BufferView(buffer=0, byteOffset=o, byteLength=n) for o, n in views]
    acc = [
        g.Accessor(bufferView=0, componentType=g.FLOAT, count=len(pts), type=g.VEC3,
                   min=pts.min(0).tolist(), max=pts.max(0).tolist()),
        g.Accessor(bufferView=1, componentType=g.UNSIGNED_SHORT, count=len(idx), type=g.SCALAR),
        g.Accessor(bufferView=2, componentType=g.FLOAT, count=4, type=g.VEC3,
                   min=ground.min(0).tolist(), max=ground.max(0).tolist()),
        g.Accessor(bufferView=3, componentType=g.UNSIGNED_SHORT, count=6, type=g.SCALAR),
        g.Accessor(bufferView=4, componentType=g.FLOAT, count=len(times), type=g.SCALAR,
                   min=[float(times.min())], max=[float(times.max())]),
        g.Accessor(bufferView=5, componentType=g.FLOAT, count=3 * len(times), type=g.VEC3),
        g.Accessor(bufferView=6, componentType=g.FLOAT, count=len(times), type=g.VEC4),
    ]
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="pygltflib (perftime recordings/make_demo.py)"),
        scene=0,
        scenes=[g.Scene(name="Bounce", nodes=[0, 1, 2])],
        nodes=[
            g.Node(name="Ball", mesh=0, translation=tr.values[0].tolist()),
            g.Node(name="Ground", mesh=1),
            g.Node(name="Camera", camera=0, translation=[0.0, 1.2, 9.0]),
        ],
        meshes=[
            g.Mesh(name="BallMesh", primitives=[g.Primitive(attributes=g.Attributes(POSITION=0), indices=1, material=0)]),
            g.Mesh(name="GroundMesh", primitives=[g.Primitive(attributes=g.Attributes(POSITION=2), indices=3, material=1)]),
        ],
        materials=[
            g.Material(name="Red", pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[0.8, 0.1, 0.1, 1.0])),
            g.Material(name="Grey", pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[0.5, 0.5, 0.5, 1.0])),
        ],
        cameras=[g.Camera(name="CameraLens", type="perspective",
                          perspective=g.Perspective(yfov=0.75, aspectRatio=16 / 9, znear=0.1, zfar=100.0))],
        animations=[
            g.Animation(
                name="Bounce",
                samplers=[
                    g.AnimationSampler(input=4, output=5, interpolation="CUBICSPLINE"),
                    g.AnimationSampler(input=4, output=6, interpolation="LINEAR"),
                ],
                channels=[
                    g.AnimationChannel(sampler=0, target=g.AnimationChannelTarget(node=0, path="translation")),
                    g.AnimationChannel(sampler=1, target=g.AnimationChannelTarget(node=0, path="rotation")),
                ],
            )
        ],
        accessors=acc,
        bufferViews=bv,
        buffers=[g.Buffer(byteLength=len(data), uri=path.with_suffix(".bin").name)],
    )
    path.with_suffix(".bin").write_bytes(data)
    gltf.save_json(str(path))


def write_performance(path: Path, seed: int = 7) -> None:
    from retime.camera import make_view
    from retime.scene import Animation, Channel, Node, Scene, Target
    from retime.paths import motion_path

    rng = np.random.default_rng(seed)
    times, tr, rot, _, _ = ball_curves()
    scene = Scene(nodes=[Node("Ball")], animations=[Animation("Bounce", [Channel(0, "translation", tr)])])
    anim = scene.animations[0]
    W, H = VIEWPORT
    mp = motion_path(scene, anim, Target(0), lambda w: make_view(scene, "front", w, W, H))
    # the performer's timing: apex-to-ground time ~ sqrt(height), varied per bounce
    seg = []
    for i in range(len(HEIGHTS) - 1):
        h = max(HEIGHTS[i], HEIGHTS[i + 1])
        seg.append(0.42 * np.sqrt(h) * rng.uniform(0.9, 1.1))
    new_times = np.concatenate([[0.0], np.cumsum(seg)])
    tr2, _ = tr.retimed(new_times)
    s2 = Scene(nodes=[Node("Ball")], animations=[Animation("Bounce", [Channel(0, "translation", tr2)])])
    T = np.arange(0.0, new_times[-1], 1 / 125.0)
    T = np.append(T, new_times[-1])
    world = s2.world_points(Target(0), T, s2.animations[0])
    xy = mp.view.project(world)
    wob = 4.0 * np.column_stack([np.sin(2 * np.pi * 0.7 * T + 1.0), np.sin(2 * np.pi * 0.45 * T)])
    xy = xy + wob + rng.normal(0, 0.6, xy.shape)
    xy = np.round(xy)  # a mouse reports whole pixels
    stamp = 12.345 + T + rng.uniform(-0.001, 0.001, T.shape)
    stamp = np.maximum.accumulate(stamp)
    lines = ["# synthetic performance of bounce.gltf (see PROVENANCE.txt); view front, viewport 1280x720", "t,x,y"]
    lines += [f"{a:.6f},{b:.0f},{c:.0f}" for a, b, c in zip(stamp, xy[:, 0], xy[:, 1])]
    path.write_text("\n".join(lines) + "\n")
    print("performed key times:", np.round(new_times, 4).tolist())


if __name__ == "__main__":
    HERE.mkdir(exist_ok=True)
    write_scene(HERE / "bounce.gltf")
    write_performance(HERE / "bounce-performance.csv")
    print("wrote", HERE)
