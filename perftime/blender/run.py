"""Retime a Blender object from a take: what ``bpy.ops.perftime.retime`` and ``perform`` run.

Kept apart from the operator classes so tests call it with a scene and an
object and no window.  Needs ``bpy`` data passed in; imports ``bpy`` only
through :mod:`perftime.blender.bridge`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from perftime.blender.bridge import BlenderRig, action_fcurves, build_rig, camera_data, check_rig, write_fcurve
from perftime.blender.fcurves import FCurveData
from perftime.blender.model import RigError, RigRetime, camera_view, retime_rig

_UNDO: list[dict] = []  # perftime's own undo stack (Blender's undo also holds each retime as one step)


@dataclass
class Take:
    """A performance ready for retiming.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Seconds of animation time (already scaled back from a slowed playback).
    xy : ndarray, shape (n, 2)
        Pixels of the view it was drawn in, origin top-left, y down.
    viewport : (int, int) or None
        The view's size in pixels, when the file says it.
    view : str or None
        The view's name (a camera), when the file says it.
    header : dict
    path : str
    """

    t: np.ndarray
    xy: np.ndarray
    viewport: tuple[int, int] | None = None
    view: str | None = None
    header: dict = field(default_factory=dict)
    path: str = "take"


def load_take(path: str | Path) -> Take:
    """Read a take the way ``perftime retime`` does (CSV or ``.perf``; pen-down span; playback speed undone)."""
    from capture.samples import performance_span
    from replay.load import load_performance

    samples, meta = load_performance(path)
    samples = performance_span(samples)
    from retime.performance import PerformedAgainst

    header = meta.get("header") or {}
    against = PerformedAgainst.from_header(header, str(path))  # the one reader of what a take was drawn in
    viewport, view = against.viewport, against.view
    xy = np.column_stack([samples["x"], samples["y"]]).astype(np.float64)
    return Take(np.asarray(samples["t"], dtype=np.float64), xy, viewport, view, header, str(path))


@dataclass
class BlenderRetime:
    """The outcome of :func:`retime_object`.

    Attributes
    ----------
    rr : RigRetime
        Keys, correspondences, notes (times in seconds).
    rig : BlenderRig
        The chain as it was before retiming.
    deviation : float
        Largest distance between the old path at ``t`` and the path Blender
        now evaluates at ``warp(t)``, Blender units (float32 storage of keys
        and handles puts it around 1e-6 of the path's size).
    view : retime.camera.View
    """

    rr: RigRetime
    rig: BlenderRig
    deviation: float
    view: Any

    @property
    def confidence(self) -> float:
        """Mean correspondence confidence, 0..1."""
        return self.rr.confidence

    def lines(self) -> list[str]:
        """A human report: summary, the correspondences, conversions and notes."""
        res = self.rr.result
        fps = self.rig.rig.fps
        n_keys = sum(fc.n_keys for _i, fc, _n in self.rr.fcurves)
        tname = self.rig.rig.nodes[self.rig.target].name
        out = [f"perftime: {n_keys} keys of {len(self.rr.fcurves)} F-curves placing {tname} retimed "
               f"({res.correspondence.method}), {len(res.correspondence.pairs)} correspondences, "
               f"confidence {self.confidence:.2f}, path deviation {self.deviation:.2e} units"]
        m, tp = res.motion, res.timing
        for k, p in enumerate(res.correspondence.pairs):
            out.append(f"  #{k}: frame {m.t[p.motion] * fps:.2f} -> take {tp.t[p.timing]:.3f} s "
                       f"(confidence {p.confidence:.2f}{', pinned' if p.pinned else ''})")
        if self.rr.converted:
            out.append(f"  {len(self.rr.converted)} handle type(s) changed so the path stays put (AUTO -> ALIGNED/FREE)")
        out.extend(f"  note: {n}" for n in self.rr.notes + res.correspondence.notes)
        return out


def view_for(scene: Any, take_viewport: tuple[int, int] | None, cam_ob: Any = None):
    """The scene camera's :class:`View` at the take's viewport (else the render size × percentage)."""
    cam = camera_data(scene, cam_ob)
    if take_viewport is not None and tuple(take_viewport) != (cam.width, cam.height):
        w, h = take_viewport
        if abs(w / h - cam.width / cam.height) > 1e-3:
            raise RigError(f"the take was drawn in a {w}x{h} view; the render is {cam.width}x{cam.height}: "
                           "a different shape, so it was not drawn through this camera")
        cam = camera_data(scene, cam_ob, (w, h))
    return camera_view(cam)


def view_from_take(scene: Any, take: Take):
    """The view a take was drawn in.

    A take performed in a free viewport (``view == "viewport"``) carries
    that viewport's projection in its header (``extra.blender.view``, as
    :meth:`retime.camera.View.describe` writes it); a take whose header
    names a camera of the scene was drawn through that camera; any other
    take through the scene camera (:func:`view_for`).
    """
    from retime.camera import View

    extra = take.header.get("extra") if isinstance(take.header.get("extra"), dict) else {}
    desc = (extra.get("blender") or {}).get("view") if isinstance(extra.get("blender"), dict) else None
    if take.view == "viewport" and isinstance(desc, dict):
        try:
            return View(desc["name"], desc["kind"], np.array(desc["world_to_camera"], dtype=np.float64),
                        int(desc["viewport"][0]), int(desc["viewport"][1]), float(desc["fx"]), float(desc["fy"]),
                        float(desc["cx"]), float(desc["cy"]))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise RigError(f"{take.path}: its viewport description is damaged ({exc})") from None
    cam_ob = None
    if take.view:
        ob = scene.objects.get(take.view)
        if ob is not None and ob.type == "CAMERA":
            cam_ob = ob  # the camera the take names, when the scene has it (else the scene camera)
    return view_for(scene, take.viewport, cam_ob)


def retime_object(
    scene: Any,
    ob: Any,
    take: Take,
    *,
    method: str = "auto",
    bone: str | None = None,
    view: Any = None,
    snap: bool = False,
    check: bool = True,
    write: bool = True,
    others: bool = True,
    accept_low_confidence: bool = False,
) -> BlenderRetime:
    """Retime the keys that place ``ob`` (or its ``bone``) in the world to ``take``.

    Parameters
    ----------
    scene : bpy.types.Scene
    ob : bpy.types.Object
    take : Take
    method : str
        Correspondence method (``retime.correspondence.METHODS``).
    bone : str, optional
        A bone of armature ``ob`` as the target.
    view : retime.camera.View, optional
        Default: the view the take says it was drawn in (:func:`view_from_take`).
    snap : bool
        Put keys on whole frames.
    check : bool
        Compare the rig's path with Blender's own first (:func:`check_rig`).
    write : bool
        Write the new keys into the F-curves (and push perftime's undo).
    others : bool
        Also move the keys of the object's other F-curves (custom
        properties, visibility, ...; not for a bone target) to their warped
        times, so what they animate stays in step with the retimed motion.
        Their values are kept and their handle offsets scaled per segment;
        inside a segment their timing follows the new keys' (the warp is
        piecewise linear), which is exact where the warp is linear there.
    accept_low_confidence : bool
        Write a result that fits its take badly (:func:`retime.retime.fit_warnings`:
        low confidence, a large rotation or scale); by default such a
        result is refused, as ``perftime retime`` refuses it.

    Raises
    ------
    RigError
        The rig cannot be modelled, or the take fits badly (nothing is written).

    Returns
    -------
    BlenderRetime
    """
    from retime.correspondence import METHODS
    from retime.retime import RetimeOptions

    if method not in METHODS:
        raise RigError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    br = build_rig(scene, ob, bone)
    if check:
        check_rig(scene, br, ob, bone)
    view = view if view is not None else view_from_take(scene, take)
    fps = br.rig.fps
    opts = RetimeOptions(method=method, fps=fps if snap else None, snap=snap)
    sampler = br.sampler()
    rr = retime_rig(br.rig, br.target, view, take.t, take.xy, opts, values=sampler, performance_name=take.path)
    from retime.retime import fit_warnings

    doubts = fit_warnings(rr.result)
    if doubts and write and not accept_low_confidence:
        raise RigError("; ".join(doubts) + " — nothing changed (retime with accept_low_confidence=True, or "
                       "'Accept low confidence', to write it anyway)")
    rr.notes.extend(f"fit: {d}" for d in doubts)
    deviation = float("nan")
    if write:
        undo = {"scene": scene.name, "fcurves": []}
        for i, old, new in rr.fcurves:
            fc = br.fcurves[id(old)]
            undo["fcurves"].append((br.rig.nodes[i].owner, old.data_path, old.index, old))
            write_fcurve(fc, new)
        if others and not bone:
            from perftime.blender.bridge import snapshot
            from perftime.blender.fcurves import retimed_fcurve

            placed = list(br.fcurves.values())
            moved = 0
            for fc in action_fcurves(ob):
                if any(fc == f for f in placed) or len(fc.keyframe_points) < 1:  # bpy structs compare by pointer
                    continue
                try:
                    old = snapshot(fc)
                except ValueError as exc:
                    rr.notes.append(f"{fc.data_path}[{fc.array_index}] not moved: {exc}")
                    continue
                new = retimed_fcurve(old, rr.result.warp(old.co[:, 0] / fps) * fps, fps)[0]
                undo["fcurves"].append((ob.name, old.data_path, old.index, old))
                write_fcurve(fc, new)
                moved += 1
            if moved:
                rr.notes.append(f"{moved} other F-curve(s) of {ob.name} moved with the same warp")
        _UNDO.append(undo)
        motion = rr.result.motion
        new_world = br.rig.world_points(br.target, rr.result.warp(motion.t) * fps, sampler)  # Blender's own curves, now retimed
        deviation = float(np.max(np.linalg.norm(new_world - motion.world, axis=1)))
        rr.result.deviation.update(measured=True, max_world=deviation,
                                   relative=deviation / max(motion.world_size, 1e-300),
                                   meaning="Blender's retimed F-curves at warp(t) against the original path at t")
    return BlenderRetime(rr, br, deviation, view)


def undo_last(scene: Any) -> int:
    """Put back the keys the last retiming of ``scene`` changed; returns how many F-curves were restored.

    Raises
    ------
    RigError
        Nothing to undo, or the F-curves are gone.
    """
    import bpy

    for k in range(len(_UNDO) - 1, -1, -1):
        if _UNDO[k]["scene"] == scene.name:
            entry = _UNDO.pop(k)
            break
    else:
        raise RigError("no perftime retiming of this scene to undo")
    n = 0
    for owner, path, index, data in entry["fcurves"]:
        ob = bpy.data.objects.get(owner)
        fc = next((f for f in action_fcurves(ob) if f.data_path == path and f.array_index == index), None) \
            if ob is not None else None
        if fc is None:
            raise RigError(f"{owner}: F-curve {path}[{index}] is gone; cannot undo")
        write_fcurve(fc, data)
        n += 1
    return n


def undo_depth(scene: Any) -> int:
    """How many perftime retimings of ``scene`` can be undone."""
    return sum(1 for e in _UNDO if e["scene"] == scene.name)


def snapshot_action(ob: Any) -> list[FCurveData]:
    """Snapshots of every F-curve of ``ob``'s action (for tests and comparisons)."""
    from perftime.blender.bridge import snapshot

    return [snapshot(fc) for fc in action_fcurves(ob)]
