"""Make docs/img/blender-overlay.png: the perform overlay over a render through the scene camera.

Run in a Python with ``bpy`` (Blender as a module)::

    python -m perftime.blender screenshot -o docs/img/blender-overlay.png

Blender's ``gpu`` module does not draw in background mode, so the picture is
a Cycles render of the camera's view with the overlay the viewport would
draw (:meth:`PerformSession.overlay`, the same geometry
:func:`perftime.blender.draw.draw_overlay_gpu` submits) painted over it.
The take is a hand-retimed copy of the animation traced with a little
wobble, matched with ``auto``.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np


def build_demo_scene():
    """A bouncing ball seen by a camera, keyed every half second; returns (scene, ball)."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.fps = 24
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 1280, 720, 50
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    sc.collection.objects.link(cam)
    cam.location = (4.0, -18.0, 2.2)
    cam.rotation_euler = (math.radians(85), 0.0, 0.0)
    sc.camera = cam
    world = bpy.data.worlds.new("World")
    world.color = (0.35, 0.4, 0.5)
    sc.world = world
    light = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    light.rotation_euler = (math.radians(40), math.radians(20), 0)
    sc.collection.objects.link(light)
    bpy.ops.mesh.primitive_plane_add(size=30, location=(4, 4, -0.35))
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.35, location=(0, 0, 0))
    ball = bpy.context.active_object
    ball.name = "Ball"
    for f, p in [(1, (0, 0, 3)), (13, (1.6, 0, 0)), (25, (3.2, 0, 2.2)), (37, (4.8, 0, 0)), (49, (6.4, 0, 1.4)),
                 (61, (8.0, 0, 0))]:
        ball.location = p
        ball.keyframe_insert("location", frame=f)
    bpy.context.view_layer.update()
    return sc, ball


def make(out: Path) -> Path:
    """Render the picture to ``out``."""
    import bpy

    from perftime.blender import bridge
    from perftime.blender.draw import render_overlay_png
    from perftime.blender.model import Rig, RigNode, camera_view
    from perftime.blender.fcurves import retimed_fcurve
    from perftime.blender.perform import PerformSession, PixelMap

    sc, ball = build_demo_scene()
    br = bridge.build_rig(sc, ball)
    cam = bridge.camera_data(sc)
    view = camera_view(cam)
    old, new = [1, 13, 25, 37, 49, 61], [1, 9, 27, 35, 50, 58]
    hand = Rig([RigNode(**{**nd.__dict__, "fcurves": [retimed_fcurve(fc, np.interp(fc.co[:, 0], old, new), br.rig.fps)[0]
                                                       for fc in nd.fcurves]}) for nd in br.rig.nodes], br.rig.fps)
    T = np.arange(1 / 24, 58 / 24, 1 / 90)
    xy = view.project(hand.world_points(0, T * 24))
    rng = np.random.default_rng(3)
    xy = xy + [7.0, 9.0] + np.cumsum(rng.normal(0, 0.6, xy.shape), axis=0) * 0.25  # a hand: off by a few px, wobbly
    ses = PerformSession(br.rig, br.target, view, PixelMap.identity(cam.width, cam.height), values=br.sampler())
    reg = ses.pixmap.to_region(xy)
    ses.press(T[0], *reg[0])
    for t, (x, y) in zip(T[1:-1], reg[1:-1]):
        ses.move(t, x, y)
    ses.release(T[-1], *reg[-1])
    sc.frame_set(1)
    sc.render.engine = "CYCLES"
    sc.cycles.samples = 16
    sc.cycles.device = "CPU"
    with tempfile.TemporaryDirectory() as d:
        bg = Path(d) / "render.png"
        sc.render.filepath = str(bg)
        bpy.ops.render.render(write_still=True)
        return render_overlay_png(ses.overlay(), cam.width, cam.height, out,
                                  title="perftime in Blender: path, numbered keys, take, correspondences",
                                  background=bg)
