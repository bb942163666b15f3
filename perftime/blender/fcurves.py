"""Blender F-curves as :class:`retime.curves.Curve` and back, without Blender.

An :class:`FCurveData` is a plain snapshot of one Blender F-curve: its
keyframes' ``co``, ``handle_left`` and ``handle_right`` (frames, value),
per-key ``interpolation``, handle types and easing, and the curve's
extrapolation.  :func:`to_curve` turns it into a one-component
:class:`~retime.curves.Curve` in seconds; :func:`retimed_fcurve` moves its
keys to new times through :meth:`Curve.retimed` (handle time offsets scaled
per segment, Terra & Metoyer 2007 eq. 1) and gives back the new keyframe
data, key values untouched, with handle types changed only where Blender
would otherwise recompute the handles and move the path:

``AUTO``, ``AUTO_CLAMPED``
    become ``ALIGNED`` where the two handles are still collinear after
    retiming, else ``FREE``; their current positions are kept.
``ALIGNED``
    stays ``ALIGNED`` where still collinear, else ``FREE``.
``VECTOR``
    stays ``VECTOR``: a vector handle points a third of the way to the
    neighbouring key, and scaling its time offset with its segment keeps it
    exactly where Blender recomputes it.
``FREE``
    stays ``FREE``.

``CONSTANT`` and ``LINEAR`` segments, and Blender's easing interpolations
(``SINE`` ... ``ELASTIC``, functions of the normalised time of their
segment), keep their shape under any per-segment affine change of time, so
moving their keys is all they need.  ``BEZIER`` segments whose handles
overlap in time are first shortened the way Blender shortens them when it
evaluates (``BKE_fcurve_correct_bezpart``: both handles scaled by the same
factor), so the :class:`Curve` evaluates as Blender does.

Nothing here imports ``bpy``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from retime.curves import Curve, Interp, TangentMode

INTERPOLATIONS = (
    "CONSTANT", "LINEAR", "BEZIER",
    "SINE", "QUAD", "CUBIC", "QUART", "QUINT", "EXPO", "CIRC", "BACK", "BOUNCE", "ELASTIC",
)
"""Blender's keyframe interpolation names."""

EASING_INTERPOLATIONS = INTERPOLATIONS[3:]
"""The "dynamic effect" interpolations: a function of the segment's normalised time."""

HANDLE_TYPES = ("FREE", "ALIGNED", "VECTOR", "AUTO", "AUTO_CLAMPED")
"""Blender's keyframe handle types."""

AUTO_TYPES = ("AUTO", "AUTO_CLAMPED")

_COLLINEAR_RTOL = 1e-6  # relative tolerance of the collinearity test (Blender stores float32)


class FCurveError(ValueError):
    """An F-curve snapshot that cannot be converted; the message says what was wrong."""


@dataclass
class FCurveData:
    """A snapshot of one Blender F-curve.

    Attributes
    ----------
    data_path : str
        RNA path of the animated property, e.g. ``"location"`` or
        ``'pose.bones["Arm"].rotation_quaternion'``.
    index : int
        Component of the property (``array_index``).
    co : ndarray, shape (n, 2)
        Keyframe positions: frame, value.
    handle_left, handle_right : ndarray, shape (n, 2)
        Handle positions: frame, value (absolute, as Blender stores them).
    interpolation : list of str, length n
        Interpolation of the segment leaving each key (:data:`INTERPOLATIONS`).
    handle_left_type, handle_right_type : list of str, length n
        :data:`HANDLE_TYPES`.
    easing : list of str, length n
        ``AUTO``, ``EASE_IN``, ``EASE_OUT`` or ``EASE_IN_OUT`` (kept, never changed).
    extrapolation : {"CONSTANT", "LINEAR"}
    modifiers : int
        Number of active F-curve modifiers (their effect is not retimed).
    """

    data_path: str
    index: int
    co: np.ndarray
    handle_left: np.ndarray
    handle_right: np.ndarray
    interpolation: list[str]
    handle_left_type: list[str]
    handle_right_type: list[str]
    easing: list[str] = field(default_factory=list)
    extrapolation: str = "CONSTANT"
    modifiers: int = 0

    def __post_init__(self) -> None:
        self.co = np.asarray(self.co, dtype=np.float64).reshape(-1, 2)
        n = self.co.shape[0]
        self.handle_left = np.asarray(self.handle_left, dtype=np.float64).reshape(-1, 2)
        self.handle_right = np.asarray(self.handle_right, dtype=np.float64).reshape(-1, 2)
        self.interpolation = list(self.interpolation)
        self.handle_left_type = list(self.handle_left_type)
        self.handle_right_type = list(self.handle_right_type)
        self.easing = list(self.easing) if self.easing else ["AUTO"] * n
        where = f"F-curve {self.label}"
        if n < 1:
            raise FCurveError(f"{where}: no keyframes")
        for name in ("handle_left", "handle_right"):
            if getattr(self, name).shape != (n, 2):
                raise FCurveError(f"{where}: {name} has shape {getattr(self, name).shape}; expected ({n}, 2)")
        for name, allowed in (("interpolation", INTERPOLATIONS), ("handle_left_type", HANDLE_TYPES),
                              ("handle_right_type", HANDLE_TYPES)):
            vals = getattr(self, name)
            if len(vals) != n:
                raise FCurveError(f"{where}: {name} has {len(vals)} entries for {n} keyframes")
            bad = sorted(set(vals) - set(allowed))
            if bad:
                raise FCurveError(f"{where}: unknown {name} {bad}; expected one of {', '.join(allowed)}")
        if len(self.easing) != n:
            raise FCurveError(f"{where}: easing has {len(self.easing)} entries for {n} keyframes")
        if self.extrapolation not in ("CONSTANT", "LINEAR"):
            raise FCurveError(f"{where}: extrapolation {self.extrapolation!r}; expected CONSTANT or LINEAR")
        for name in ("co", "handle_left", "handle_right"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise FCurveError(f"{where}: {name} holds NaN or infinite numbers")
        if n > 1 and not np.all(np.diff(self.co[:, 0]) > 0):
            k = int(np.argmax(~(np.diff(self.co[:, 0]) > 0)))
            raise FCurveError(
                f"{where}: keyframes {k} and {k + 1} are at frames {self.co[k, 0]:g} and {self.co[k + 1, 0]:g}; "
                "key frames must increase (two keys on one frame cannot be retimed apart)"
            )

    @property
    def label(self) -> str:
        """``data_path[index]``."""
        return f"{self.data_path}[{self.index}]"

    @property
    def n_keys(self) -> int:
        """Number of keyframes."""
        return int(self.co.shape[0])

    def copy(self) -> "FCurveData":
        """A deep copy."""
        return replace(self, co=self.co.copy(), handle_left=self.handle_left.copy(),
                       handle_right=self.handle_right.copy(), interpolation=list(self.interpolation),
                       handle_left_type=list(self.handle_left_type),
                       handle_right_type=list(self.handle_right_type), easing=list(self.easing))


def _interp_code(name: str) -> int:
    if name == "CONSTANT":
        return Interp.STEP
    if name == "BEZIER":
        return Interp.BEZIER
    return Interp.LINEAR  # LINEAR, and easing: shaped in normalised time, retimed by moving keys


def to_curve(fc: FCurveData, fps: float) -> tuple[Curve, list[str]]:
    """The F-curve as a one-component :class:`Curve` in seconds.

    Parameters
    ----------
    fc : FCurveData
    fps : float
        Frames per second (Blender's ``render.fps / render.fps_base``).

    Returns
    -------
    curve : Curve
        ``n`` keys at ``co[:, 0] / fps`` seconds, values ``co[:, 1]``,
        handle offsets in seconds and value units.  Easing segments are
        ``LINEAR`` here (their keys are what retiming moves) and listed in
        ``curve.meta["easing_segments"]``; evaluate such curves with
        :func:`perftime.blender.model.evaluate_fcurve`.
    notes : list of str
        Corrections made to match Blender's evaluation (handles on the
        wrong side of their key, overlapping handles).
    """
    if not (np.isfinite(fps) and fps > 0):
        raise FCurveError(f"fps {fps!r}: expected a positive frame rate")
    notes: list[str] = []
    n = fc.n_keys
    t = fc.co[:, 0] / fps
    v = fc.co[:, 1]
    in_dt = (fc.handle_left[:, 0] - fc.co[:, 0]) / fps
    out_dt = (fc.handle_right[:, 0] - fc.co[:, 0]) / fps
    in_dv = fc.handle_left[:, 1] - v
    out_dv = fc.handle_right[:, 1] - v
    wrong = (in_dt > 0) | (out_dt < 0)
    if np.any(wrong):
        # Blender clamps such handles onto the key's frame when it recalculates them
        notes.append(f"{fc.label}: handle(s) of key(s) {np.nonzero(wrong)[0].tolist()} on the wrong side of "
                     "their key, clamped to the key's frame as Blender does")
        in_dt = np.minimum(in_dt, 0.0)
        out_dt = np.maximum(out_dt, 0.0)
    interp = np.array([_interp_code(s) for s in fc.interpolation], dtype=np.uint8)
    if n > 1:
        h = np.diff(t)
        len1 = out_dt[:-1]
        len2 = -in_dt[1:]
        over = (interp[:-1] == Interp.BEZIER) & (len1 + len2 > h)
        if np.any(over):
            k = np.nonzero(over)[0]
            fac = h[k] / (len1[k] + len2[k])
            out_dt[k] *= fac
            out_dv[k] *= fac
            in_dt[k + 1] *= fac
            in_dv[k + 1] *= fac
            notes.append(f"{fc.label}: handles of segment(s) {k.tolist()} overlap in time; shortened as Blender "
                         "does when it evaluates them")
    auto = np.array([a in AUTO_TYPES or b in AUTO_TYPES for a, b in zip(fc.handle_left_type, fc.handle_right_type)])
    joined = np.array([a in ("ALIGNED",) + AUTO_TYPES and b in ("ALIGNED",) + AUTO_TYPES
                       for a, b in zip(fc.handle_left_type, fc.handle_right_type)])
    curve = Curve(
        times=t, values=v, interp=interp, in_dt=in_dt, in_dv=in_dv, out_dt=out_dt, out_dv=out_dv,
        mode=np.where(auto, TangentMode.AUTO, TangentMode.FIXED), joined=joined,
        meta={"blender": {"data_path": fc.data_path, "index": fc.index},
              "easing_segments": [i for i, s in enumerate(fc.interpolation[:-1]) if s in EASING_INTERPOLATIONS]},
    )
    return curve, notes


def _handle_usage(interp: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Which handles shape a segment: (left used, right used), each shape (n,) bool."""
    n = len(interp)
    bez = np.array([s == "BEZIER" for s in interp])
    right = bez.copy()
    right[-1] = False
    left = np.zeros(n, dtype=bool)
    left[1:] = bez[:-1]
    return left, right


def _collinear(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether 2-D vectors ``a`` (to the left handle) and ``b`` (to the right) point opposite ways, shape (n,)."""
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    na = np.linalg.norm(a, axis=1)
    nb = np.linalg.norm(b, axis=1)
    degenerate = (na == 0) | (nb == 0)
    return degenerate | ((np.abs(cross) <= _COLLINEAR_RTOL * na * nb) & (dot <= 0))


def retimed_fcurve(fc: FCurveData, new_frames: np.ndarray, fps: float) -> tuple[FCurveData, dict]:
    """Move the F-curve's keys to ``new_frames`` keeping its path (values against normalised segment time).

    Each Bézier handle keeps its value offset; its time offset is scaled by
    its segment's new-to-old length ratio (:meth:`Curve.retimed`).  A
    handle that shapes no segment (the first key's left handle, the last
    key's right handle, a handle next to a non-Bézier segment) is scaled
    with the key's other handle, so a key whose handles were collinear
    stays collinear unless its two segments change speed differently.

    Parameters
    ----------
    fc : FCurveData
    new_frames : array_like, shape (n,)
        New keyframe frames (may be fractional), strictly increasing.
    fps : float
        Frames per second.

    Returns
    -------
    new : FCurveData
        The retimed snapshot: same values, interpolations and easing;
        handle types changed only as the module docstring says.
    info : dict
        ``{"converted": [(key, side, old type, new type), ...], "notes": [...]}``.
    """
    nf = np.asarray(new_frames, dtype=np.float64).reshape(-1)
    if nf.shape != (fc.n_keys,):
        raise FCurveError(f"{fc.label}: {nf.shape[0]} new frames for {fc.n_keys} keyframes")
    curve, notes = to_curve(fc, fps)
    new_curve, _cn = curve.retimed(nf / fps)
    n = fc.n_keys
    out = fc.copy()
    out.co[:, 0] = nf
    # values never change: co[:, 1] is copied, not recomputed
    left_used, right_used = _handle_usage(fc.interpolation)
    in_dt = new_curve.in_dt.copy()
    out_dt = new_curve.out_dt.copy()
    if n > 1:
        r = np.diff(nf) / np.diff(fc.co[:, 0])
        r_left = np.concatenate([[np.nan], r])
        r_right = np.concatenate([r, [np.nan]])
        for i in range(n):
            if not left_used[i]:
                ratio = r_right[i] if np.isfinite(r_right[i]) else r_left[i]
                in_dt[i] = curve.in_dt[i] * ratio
            if not right_used[i]:
                ratio = r_left[i] if np.isfinite(r_left[i]) else r_right[i]
                out_dt[i] = curve.out_dt[i] * ratio
    out.handle_left[:, 0] = nf + in_dt * fps
    out.handle_right[:, 0] = nf + out_dt * fps
    out.handle_left[:, 1] = fc.co[:, 1] + new_curve.in_dv[:, 0]
    out.handle_right[:, 1] = fc.co[:, 1] + new_curve.out_dv[:, 0]
    still = _collinear(out.handle_left - out.co, out.handle_right - out.co)
    converted = []
    for i in range(n):
        lt, rt = fc.handle_left_type[i], fc.handle_right_type[i]
        for side, old in (("left", lt), ("right", rt)):
            if old in AUTO_TYPES or old == "ALIGNED":
                other = rt if side == "left" else lt
                # Blender aligns a handle to its partner only when both are aligned-ish
                new = "ALIGNED" if (still[i] and (other in AUTO_TYPES or other == "ALIGNED")) else "FREE"
                if old in AUTO_TYPES and new == "ALIGNED" and other not in AUTO_TYPES + ("ALIGNED",):
                    new = "FREE"
            else:
                new = old
            if new != old:
                converted.append((i, side, old, new))
            if side == "left":
                out.handle_left_type[i] = new
            else:
                out.handle_right_type[i] = new
    return out, {"converted": converted, "notes": notes}
