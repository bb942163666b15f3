"""Blender operators, settings and the sidebar panel of the perftime extension.

Importing this module imports ``bpy``; :mod:`perftime.blender` imports it
only from ``register()``.
"""

# no ``from __future__ import annotations`` here: bpy reads the property annotations as objects
import time
from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, PointerProperty, StringProperty

from perftime.blender import run
from perftime.blender.model import RigError


def _method_items(_self=None, _context=None):
    from retime.correspondence import METHODS

    labels = {"auto": "Auto (robust)", "minmax": "Min-max", "curvature": "Curvature", "contour": "Contour",
              "hybrid": "Hybrid"}
    return [(m.upper(), labels.get(m, m), f"correspondence method {m}") for m in METHODS]


_METHOD_ITEMS = None


def method_items():
    """Enum items of the correspondence methods (``'AUTO'``, ``'MINMAX'``, ...), built once."""
    global _METHOD_ITEMS
    if _METHOD_ITEMS is None:
        _METHOD_ITEMS = _method_items()
    return _METHOD_ITEMS


def _target(context, bone: str = ""):
    ob = context.active_object
    if ob is None:
        raise RigError("no active object: select the object whose timing you perform")
    if not bone and ob.type == "ARMATURE" and ob.mode == "POSE" and context.active_pose_bone is not None:
        bone = context.active_pose_bone.name
    return ob, (bone or None)


class PerftimeSettings(bpy.types.PropertyGroup):
    """Scene settings of the perftime panel."""

    method: EnumProperty(name="Method", items=method_items(), default="AUTO",
                         description="How the stroke is matched to the motion path")
    view: EnumProperty(name="View", default="CAMERA", items=[
        ("CAMERA", "Scene camera", "Perform looking through the scene camera; the take is in its render pixels"),
        ("VIEWPORT", "Current viewport", "Perform in the viewport as it is; the take is in its region pixels"),
    ])
    playback: BoolProperty(name="Play animation", default=False,
                           description="Play the animation beside the stroke while you draw")
    playback_speed: FloatProperty(name="Speed", default=1.0, min=0.25, max=1.0, step=25,
                                  description="Playback speed while performing; take times are scaled back")
    bone: StringProperty(name="Bone", default="", description="Bone of the active armature to retime (optional)")
    last_confidence: FloatProperty(name="Last confidence", default=0.0, min=0.0, max=1.0)
    last_report: StringProperty(name="Last report", default="")
    last_take: StringProperty(name="Last take", default="", subtype="FILE_PATH")


def _store(context, out: run.BlenderRetime, take_path: str) -> None:
    s = context.scene.perftime
    s.last_confidence = out.confidence
    s.last_report = out.lines()[0]
    s.last_take = take_path


class PERFTIME_OT_retime(bpy.types.Operator):
    """Retime the active object's keys from a take (CSV or .perf) drawn in the scene camera's view"""

    bl_idname = "perftime.retime"
    bl_label = "Retime from take"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="Take", subtype="FILE_PATH", default="")
    filter_glob: StringProperty(default="*.perf;*.csv", options={"HIDDEN"})
    method: EnumProperty(name="Method", items=method_items(), default="AUTO")
    bone: StringProperty(name="Bone", default="")
    snap: BoolProperty(name="Snap to frames", default=False)
    others: BoolProperty(name="Move other F-curves", default=True,
                         description="Also move the keys of the object's other F-curves with the same warp")
    accept_low_confidence: BoolProperty(name="Accept low confidence", default=False,
                                        description="Write the result even when the take fits its path badly")

    def invoke(self, context, _event):
        if not self.filepath:
            context.window_manager.fileselect_add(self)
            return {"RUNNING_MODAL"}
        return self.execute(context)

    def execute(self, context):
        try:
            ob, bone = _target(context, self.bone)
            take = run.load_take(bpy.path.abspath(self.filepath))
            out = run.retime_object(context.scene, ob, take, method=self.method.lower(), bone=bone, snap=self.snap,
                                   others=self.others, accept_low_confidence=self.accept_low_confidence)
        except Exception as exc:  # every failure reaches the user as a report, not a traceback
            self.report({"ERROR"}, f"perftime: {exc}")
            return {"CANCELLED"}
        for line in out.lines():
            self.report({"INFO"}, line)
        _store(context, out, self.filepath)
        return {"FINISHED"}


class PERFTIME_OT_undo_retime(bpy.types.Operator):
    """Put back the keys the last perftime retiming changed"""

    bl_idname = "perftime.undo_retime"
    bl_label = "Undo retime"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return run.undo_depth(context.scene) > 0

    def execute(self, context):
        try:
            n = run.undo_last(context.scene)
        except RigError as exc:
            self.report({"ERROR"}, f"perftime: {exc}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"perftime: {n} F-curve(s) restored")
        return {"FINISHED"}


def _camera_frame_in_region(context, cam_ob):
    """(x0, y0, w, h) of the camera frame in region pixels when looking through ``cam_ob``."""
    from bpy_extras.view3d_utils import location_3d_to_region_2d

    region, rv3d = context.region, context.region_data
    corners = [cam_ob.matrix_world @ v for v in cam_ob.data.view_frame(scene=context.scene)]
    px = [location_3d_to_region_2d(region, rv3d, c) for c in corners]
    if any(p is None for p in px):
        raise RigError("cannot locate the camera frame in the viewport")
    xs = [p.x for p in px]
    ys = [p.y for p in px]
    return min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys)


class PERFTIME_OT_perform(bpy.types.Operator):
    """Trace the active object's motion path at the speed you want; Enter applies, Esc cancels"""

    bl_idname = "perftime.perform"
    bl_label = "Perform"
    bl_options = {"REGISTER", "UNDO", "BLOCKING"}

    _handle = None
    _timer = None
    session = None

    @classmethod
    def poll(cls, context):
        return context.area is not None and context.area.type == "VIEW_3D" and context.active_object is not None

    def invoke(self, context, _event):
        import numpy as np

        from perftime.blender import bridge
        from perftime.blender.model import camera_view, region_view
        from perftime.blender.perform import PerformSession, PixelMap

        s = context.scene.perftime
        try:
            ob, bone = _target(context, s.bone)
            br = bridge.build_rig(context.scene, ob, bone)
            bridge.check_rig(context.scene, br, ob, bone)
            region, rv3d = context.region, context.region_data
            if s.view == "CAMERA":
                if rv3d.view_perspective != "CAMERA":
                    raise RigError("look through the scene camera first (Numpad 0), or set View to Current viewport")
                cam = bridge.camera_data(context.scene)
                view = camera_view(cam)
                x0, y0, w, h = _camera_frame_in_region(context, context.scene.camera)
                pixmap = PixelMap(x0, y0, w, h, cam.width, cam.height)
            else:
                view = region_view("viewport", np.array(rv3d.view_matrix), np.array(rv3d.window_matrix),
                                   region.width, region.height)
                pixmap = PixelMap.identity(region.width, region.height)
            self.session = PerformSession(br.rig, br.target, view, pixmap, s.playback_speed,
                                          s.method.lower(), br.sampler())
        except Exception as exc:
            self.report({"ERROR"}, f"perftime: {exc}")
            return {"CANCELLED"}
        self._ob, self._bone, self._fps_base = ob, bone, context.scene.render.fps_base
        from perftime.blender.draw import draw_overlay_gpu

        self._handle = bpy.types.SpaceView3D.draw_handler_add(
            lambda: draw_overlay_gpu(self.session.overlay()), (), "WINDOW", "POST_PIXEL")
        self._timer = context.window_manager.event_timer_add(1 / 60, window=context.window)
        context.window_manager.modal_handler_add(self)
        context.area.tag_redraw()
        return {"RUNNING_MODAL"}

    def _finish(self, context) -> None:
        if self._handle is not None:
            bpy.types.SpaceView3D.draw_handler_remove(self._handle, "WINDOW")
            self._handle = None
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        self._stop_playback(context)
        if context.area is not None:
            context.area.tag_redraw()

    def _start_playback(self, context) -> None:
        s = context.scene.perftime
        if s.playback and not context.screen.is_animation_playing:
            context.scene.render.fps_base = self._fps_base / s.playback_speed
            context.scene.frame_set(int(self.session.rig.key_frames(self.session.target)[0]))
            bpy.ops.screen.animation_play()

    def _stop_playback(self, context) -> None:
        if context.screen is not None and context.screen.is_animation_playing:
            bpy.ops.screen.animation_cancel(restore_frame=True)
        context.scene.render.fps_base = self._fps_base

    def modal(self, context, event):
        ses = self.session
        now = time.perf_counter()
        x, y = event.mouse_region_x, event.mouse_region_y
        pressure = event.pressure if event.is_tablet else None
        tilt = tuple(event.tilt) if event.is_tablet else None
        if event.is_tablet:
            ses.tablet = True
        if event.type in {"MOUSEMOVE", "INBETWEEN_MOUSEMOVE"}:
            ses.move(now, x, y, pressure, tilt)
        elif event.type == "LEFTMOUSE" and event.value == "PRESS":
            ses.press(now, x, y, pressure, tilt)
            self._start_playback(context)
        elif event.type == "LEFTMOUSE" and event.value == "RELEASE":
            ses.release(now, x, y)
            self._stop_playback(context)
        elif event.type in {"RET", "NUMPAD_ENTER"} and event.value == "PRESS":
            if ses.result is None:
                self.report({"WARNING"}, "perftime: nothing to apply yet — trace the path first")
                return {"RUNNING_MODAL"}
            return self._apply(context)
        elif event.type == "ESC" and event.value == "PRESS":
            ses.cancel()
            self._finish(context)
            self.report({"INFO"}, "perftime: cancelled, nothing changed")
            return {"CANCELLED"}
        elif event.type in {"MIDDLEMOUSE", "WHEELUPMOUSE", "WHEELDOWNMOUSE"}:
            return {"PASS_THROUGH"}
        context.area.tag_redraw()
        return {"RUNNING_MODAL"}

    def _apply(self, context):
        ses = self.session
        blend = bpy.data.filepath
        if blend:
            from perftime.blender.perform import takes_dir

            folder = takes_dir(blend)
        else:
            folder = Path(bpy.app.tempdir or "/tmp") / "untitled.takes"
            self.report({"WARNING"}, f"perftime: the .blend is not saved; take kept in {folder}")
        self._finish(context)
        try:
            path = ses.save(folder, scene=Path(blend).name if blend else None,
                            target=self._ob.name + (f":{self._bone}" if self._bone else ""),
                            extra={"object": self._ob.name, "bone": self._bone or "",
                                   "method": ses.method, "blender": bpy.app.version_string})
            take = run.load_take(path)
            # Enter after seeing the match (and any fit warning in the overlay) accepts it
            out = run.retime_object(context.scene, self._ob, take, method=ses.method, bone=self._bone,
                                    view=ses.view, check=False, accept_low_confidence=True)
        except Exception as exc:
            self.report({"ERROR"}, f"perftime: {exc}")
            return {"CANCELLED"}
        for line in out.lines():
            self.report({"INFO"}, line)
        self.report({"INFO"}, f"perftime: take saved as {path}")
        _store(context, out, str(path))
        ses.state = "applied"
        return {"FINISHED"}


class VIEW3D_PT_perftime(bpy.types.Panel):
    """View3D › Sidebar › perftime."""

    bl_label = "perftime"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "perftime"

    def draw(self, context):
        s = context.scene.perftime
        lay = self.layout
        ob = context.active_object
        lay.label(text=f"Target: {ob.name if ob else '—'}", icon="OBJECT_DATA")
        if ob is not None and ob.type == "ARMATURE":
            lay.prop_search(s, "bone", ob.data, "bones")
        lay.prop(s, "method")
        lay.prop(s, "view")
        row = lay.row()
        row.prop(s, "playback")
        sub = row.row()
        sub.enabled = s.playback
        sub.prop(s, "playback_speed")
        lay.operator("perftime.perform", icon="GREASEPENCIL")
        op = lay.operator("perftime.retime", text="Retime from file…", icon="FILEBROWSER")
        op.method = s.method
        op.bone = s.bone
        lay.operator("perftime.undo_retime", icon="LOOP_BACK")
        if s.last_report:
            box = lay.box()
            box.label(text=f"Last take: confidence {s.last_confidence:.2f}")
            box.label(text=s.last_report[:80])


CLASSES = (PerftimeSettings, PERFTIME_OT_retime, PERFTIME_OT_undo_retime, PERFTIME_OT_perform, VIEW3D_PT_perftime)


def register() -> None:
    """Register the classes and ``Scene.perftime``."""
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.perftime = PointerProperty(type=PerftimeSettings)


def unregister() -> None:
    """Undo :func:`register`."""
    del bpy.types.Scene.perftime
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
