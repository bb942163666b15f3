"""Between Blender data and the pure model: read F-curves, objects, bones and cameras; write keys back.

Only this module, :mod:`perftime.blender.operators` and
:mod:`perftime.blender.draw` import ``bpy``, and only when called.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from perftime.blender.fcurves import FCurveData
from perftime.blender.model import CameraData, Rig, RigError, RigNode, render_size


def _np_matrix(m: Any) -> np.ndarray:
    return np.array([[float(m[i][j]) for j in range(4)] for i in range(4)])


# ============================================================================ F-curves
def action_fcurves(idblock: Any) -> list[Any]:
    """The F-curves animating an ID through its active action and slot (Blender 4.4+ slotted actions).

    Returns an empty list when the ID has no action.
    """
    ad = getattr(idblock, "animation_data", None)
    if ad is None or ad.action is None:
        return []
    action = ad.action
    slot = getattr(ad, "action_slot", None)
    if slot is not None:
        from bpy_extras import anim_utils

        cb = anim_utils.action_get_channelbag_for_slot(action, slot)
        return list(cb.fcurves) if cb is not None else []
    return list(action.fcurves)  # Blender < 4.4


def snapshot(fc: Any) -> FCurveData:
    """A :class:`FCurveData` copy of a Blender ``FCurve`` (float32 values widened to float64)."""
    kp = fc.keyframe_points
    n = len(kp)
    co = np.empty(2 * n, dtype=np.float32)
    hl = np.empty(2 * n, dtype=np.float32)
    hr = np.empty(2 * n, dtype=np.float32)
    kp.foreach_get("co", co)
    kp.foreach_get("handle_left", hl)
    kp.foreach_get("handle_right", hr)
    return FCurveData(
        data_path=fc.data_path, index=fc.array_index,
        co=co.reshape(n, 2), handle_left=hl.reshape(n, 2), handle_right=hr.reshape(n, 2),
        interpolation=[k.interpolation for k in kp],
        handle_left_type=[k.handle_left_type for k in kp],
        handle_right_type=[k.handle_right_type for k in kp],
        easing=[k.easing for k in kp],
        extrapolation=fc.extrapolation,
        modifiers=sum(1 for m in fc.modifiers if not m.mute),
    )


def write_fcurve(fc: Any, data: FCurveData) -> None:
    """Write key frames, handles and handle types of ``data`` into the Blender ``FCurve`` ``fc``.

    Values (``co[:, 1]``) are written as they are, interpolation and easing
    are not touched.  Handle types are first set ``FREE`` so that moving
    keys and handles triggers no handle recomputation, then set to their
    final types.
    """
    kp = fc.keyframe_points
    if len(kp) != data.n_keys:
        raise RigError(f"{data.label}: the F-curve has {len(kp)} keys, the retimed data {data.n_keys}")
    for k in kp:
        k.handle_left_type = "FREE"
        k.handle_right_type = "FREE"
    kp.foreach_set("co", data.co.astype(np.float32).ravel())
    kp.foreach_set("handle_left", data.handle_left.astype(np.float32).ravel())
    kp.foreach_set("handle_right", data.handle_right.astype(np.float32).ravel())
    for k, lt, rt in zip(kp, data.handle_left_type, data.handle_right_type):
        k.handle_left_type = lt
        k.handle_right_type = rt
    # handle types set through RNA may realign ALIGNED handles or recompute VECTOR ones; put the positions back
    kp.foreach_set("handle_left", data.handle_left.astype(np.float32).ravel())
    kp.foreach_set("handle_right", data.handle_right.astype(np.float32).ravel())


# ============================================================================ rigs
@dataclass
class BlenderRig:
    """A :class:`Rig` and where its F-curves live in Blender.

    Attributes
    ----------
    rig : Rig
    target : int
        Index of the target node.
    fcurves : dict
        ``id(FCurveData) -> bpy FCurve``.
    objects : list
        The Blender objects of the chain (root first).
    notes : list of str
    """

    rig: Rig
    target: int
    fcurves: dict[int, Any]
    objects: list[Any]
    notes: list[str] = field(default_factory=list)

    def sampler(self):
        """``(node, FCurveData, frames) -> values`` evaluated by Blender (``FCurve.evaluate``)."""
        fmap = self.fcurves

        def values(_i: int, fcd: FCurveData, frames: np.ndarray) -> np.ndarray:
            fc = fmap[id(fcd)]
            return np.array([fc.evaluate(float(f)) for f in frames])

        return values

    def fcurves_data(self) -> list[FCurveData]:
        """Every F-curve snapshot of the rig."""
        return [fc for nd in self.rig.nodes for fc in nd.fcurves]


def _object_node(ob: Any, parent: int | None, fc_out: dict[int, Any], notes: list[str]) -> RigNode:
    if ob.parent is not None and ob.parent_type != "OBJECT":
        raise RigError(f"{ob.name}: parented with type {ob.parent_type}; perftime handles object parents "
                       "(parent type Object) only")
    fcs = []
    for fc in action_fcurves(ob):
        if fc.data_path in ("location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale"):
            d = snapshot(fc)
            fcs.append(d)
            fc_out[id(d)] = fc
    pre = _np_matrix(ob.matrix_parent_inverse) if ob.parent is not None else np.eye(4)
    return RigNode(
        name=ob.name, parent=parent, pre=pre, location=tuple(ob.location), rotation_mode=ob.rotation_mode,
        rotation_euler=tuple(ob.rotation_euler), rotation_quaternion=tuple(ob.rotation_quaternion),
        rotation_axis_angle=tuple(ob.rotation_axis_angle), scale=tuple(ob.scale), prefix="", owner=ob.name,
        fcurves=fcs,
    )


def _bone_nodes(arm: Any, bone_name: str, arm_index: int, fc_out: dict[int, Any], notes: list[str]) -> list[RigNode]:
    pb = arm.pose.bones.get(bone_name)
    if pb is None:
        names = ", ".join(repr(b.name) for b in arm.pose.bones[:20])
        raise RigError(f"{arm.name}: no bone {bone_name!r}; its bones are {names}")
    chain = []
    b = pb
    while b is not None:
        chain.append(b)
        b = b.parent
    chain.reverse()
    arm_fcs = action_fcurves(arm)
    nodes = []
    for k, p in enumerate(chain):
        bone = p.bone
        if not bone.use_inherit_rotation or bone.inherit_scale != "FULL" or not bone.use_local_location \
                or bone.use_relative_parent:
            raise RigError(f"{arm.name}:{p.name}: bone inheritance other than the default (inherit rotation, "
                           "full scale, local location) is not handled")
        rest = _np_matrix(bone.matrix_local)
        pre = rest if p.parent is None else np.linalg.inv(_np_matrix(p.parent.bone.matrix_local)) @ rest
        prefix = f'pose.bones["{p.name}"].'
        fcs = []
        for fc in arm_fcs:
            if fc.data_path.startswith(prefix) and fc.data_path[len(prefix):] in (
                    "location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale"):
                d = snapshot(fc)
                fcs.append(d)
                fc_out[id(d)] = fc
        nodes.append(RigNode(
            name=f"{arm.name}:{p.name}", parent=arm_index + k if k else arm_index, pre=pre,
            location=tuple(p.location), rotation_mode=p.rotation_mode, rotation_euler=tuple(p.rotation_euler),
            rotation_quaternion=tuple(p.rotation_quaternion), rotation_axis_angle=tuple(p.rotation_axis_angle),
            scale=tuple(p.scale), prefix=prefix, owner=arm.name, fcurves=fcs,
            ignore_location=bool(bone.use_connect),
        ))
    return nodes


def scene_fps(scene: Any) -> float:
    """Frames per second of a Blender scene."""
    return float(scene.render.fps) / float(scene.render.fps_base)


def build_rig(scene: Any, ob: Any, bone: str | None = None) -> BlenderRig:
    """The transform chain of an object (or of one of an armature's bones) as a :class:`BlenderRig`."""
    chain = []
    o = ob
    while o is not None:
        chain.append(o)
        o = o.parent
    chain.reverse()
    fc_out: dict[int, Any] = {}
    notes: list[str] = []
    nodes = [_object_node(o, i - 1 if i else None, fc_out, notes) for i, o in enumerate(chain)]
    if bone:
        if ob.type != "ARMATURE":
            raise RigError(f"{ob.name}: a bone target needs an armature, not a {ob.type.lower()}")
        nodes.extend(_bone_nodes(ob, bone, len(nodes) - 1, fc_out, notes))
    rig = Rig(nodes, scene_fps(scene))
    return BlenderRig(rig, len(nodes) - 1, fc_out, chain, notes)


def blender_world_points(scene: Any, ob: Any, frames: np.ndarray, bone: str | None = None) -> np.ndarray:
    """World positions Blender itself computes (``frame_set`` with sub-frames), shape (m, 3).

    Restores the current frame afterwards.  Slow (a depsgraph evaluation per
    frame): for checks, not for sampling a path.
    """
    f0, s0 = scene.frame_current, scene.frame_subframe
    out = []
    try:
        for f in np.atleast_1d(frames):
            fi = int(np.floor(f))
            scene.frame_set(fi, subframe=float(f - fi))
            if bone:
                m = ob.matrix_world @ ob.pose.bones[bone].matrix
            else:
                m = ob.matrix_world
            out.append([m[0][3], m[1][3], m[2][3]])
    finally:
        scene.frame_set(f0, subframe=s0)
    return np.array(out, dtype=np.float64)


def check_rig(scene: Any, br: BlenderRig, ob: Any, bone: str | None = None, tol: float = 1e-4) -> float:
    """Compare the rig's world path with Blender's own at a few key frames; raise if they differ.

    Constraints, drivers, NLA strips and delta transforms move objects in
    ways the rig does not model; this says so instead of retiming the wrong
    path.

    Returns
    -------
    float
        The largest difference found, Blender units.
    """
    keys = br.rig.key_frames(br.target)
    if keys.size == 0:
        raise RigError(f"{ob.name}{':' + bone if bone else ''}: neither it nor its parents have transform keys")
    frames = np.unique(np.concatenate([keys[:: max(1, keys.size // 4)], [keys[-1]], [(keys[0] + keys[-1]) / 2 + 0.37]]))
    mine = br.rig.world_points(br.target, frames, br.sampler())
    theirs = blender_world_points(scene, ob, frames, bone)
    size = max(float(np.linalg.norm(np.ptp(theirs, axis=0))), 1.0)
    err = float(np.max(np.linalg.norm(mine - theirs, axis=1)))
    if err > tol * size:
        raise RigError(
            f"{ob.name}{':' + bone if bone else ''}: Blender places it up to {err:.3g} units away from where its "
            "keys alone put it (constraints, drivers, NLA strips, delta transforms or a bone parent?); perftime "
            "retimes keyed transforms only: bake the motion to keys first"
        )
    return err


def camera_data(scene: Any, cam_ob: Any = None, size: tuple[int, int] | None = None) -> CameraData:
    """The scene camera (or ``cam_ob``) at the render resolution × percentage (or ``size``) as a :class:`CameraData`."""
    cam_ob = cam_ob or scene.camera
    if cam_ob is None or cam_ob.type != "CAMERA":
        raise RigError("the scene has no camera; add one (or perform in the current viewport)")
    r = scene.render
    if r.pixel_aspect_x != r.pixel_aspect_y:
        raise RigError("non-square pixels (render pixel aspect) are not handled")
    w, h = size or render_size(r.resolution_x, r.resolution_y, r.resolution_percentage)
    c = cam_ob.data
    return CameraData(
        name=cam_ob.name, matrix_world=_np_matrix(cam_ob.matrix_world), type=c.type, lens=c.lens,
        sensor_width=c.sensor_width, sensor_height=c.sensor_height, sensor_fit=c.sensor_fit,
        shift_x=c.shift_x, shift_y=c.shift_y, ortho_scale=c.ortho_scale, clip_start=c.clip_start,
        width=int(w), height=int(h),
    )
