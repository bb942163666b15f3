"""Keyframe curves: keys with time, value, interpolation and 2D handles.

One :class:`Curve` holds ``n`` keys of a ``d``-component value that share
their key times (a glTF sampler, or one Blender/Maya F-curve when ``d`` is
1).  The interpolation of the segment *leaving* key ``i`` is ``interp[i]``:

``STEP``
    the value of key ``i`` until key ``i + 1``.
``LINEAR``
    straight-line interpolation (spherical, shortest arc, for quaternions).
``BEZIER``
    a cubic Bézier in (time, value) space with control points
    ``(t_i, v_i)``, ``(t_i + out_dt_i, v_i + out_dv_i)``,
    ``(t_{i+1} + in_dt_{i+1}, v_{i+1} + in_dv_{i+1})``, ``(t_{i+1}, v_{i+1})``.
    These are Blender/Maya style 2D handles: a time offset and a value
    offset on each side of a key.  A cubic Hermite segment with slopes
    ``m`` (glTF ``CUBICSPLINE``) is the special case
    ``out_dt_i = h/3, out_dv_i = h m_out_i / 3`` and
    ``in_dt_{i+1} = -h/3, in_dv_{i+1} = -h m_in_{i+1} / 3`` with
    ``h = t_{i+1} - t_i``.

Each key also has a tangent mode (``AUTO``: handles derived from the
neighbouring keys; ``FIXED``: handles as stored) and a ``joined`` flag
(in and out handles collinear, as Blender's "aligned"; ``False`` is
"broken" / "free").

Values outside the key range are held constant (glTF's rule).
Quaternions are stored ``(x, y, z, w)`` as in glTF; a curve with
``kind="quaternion"`` slerps on ``LINEAR`` segments and normalises the
result of ``BEZIER`` segments.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import IntEnum

import numpy as np

from retime.errors import CurveError


class Interp(IntEnum):
    """Interpolation of the segment leaving a key."""

    STEP = 0
    LINEAR = 1
    BEZIER = 2


class TangentMode(IntEnum):
    """How a key's handles are determined."""

    AUTO = 0
    FIXED = 1


def _as_2d(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 1:
        v = v[:, None]
    return v


@dataclass(eq=False)
class Curve:
    """A keyframed curve of ``n`` keys with ``d``-component values.

    Attributes
    ----------
    times : ndarray, shape (n,)
        Key times in seconds, strictly increasing.
    values : ndarray, shape (n, d)
        Key values (units of the animated property).
    interp : ndarray of uint8, shape (n,)
        :class:`Interp` of the segment leaving each key (the last is unused).
    in_dt, out_dt : ndarray, shape (n,)
        Handle time offsets in seconds; ``in_dt <= 0 <= out_dt``.
    in_dv, out_dv : ndarray, shape (n, d)
        Handle value offsets.
    mode : ndarray of uint8, shape (n,)
        :class:`TangentMode` per key.
    joined : ndarray of bool, shape (n,)
        ``True`` where the in and out handles are collinear.
    kind : {"vector", "quaternion"}
        Interpolation rule for ``LINEAR`` / ``BEZIER`` segments.
    """

    times: np.ndarray
    values: np.ndarray
    interp: np.ndarray
    in_dt: np.ndarray
    in_dv: np.ndarray
    out_dt: np.ndarray
    out_dv: np.ndarray
    mode: np.ndarray
    joined: np.ndarray
    kind: str = "vector"
    meta: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ build
    def __post_init__(self) -> None:
        self.times = np.asarray(self.times, dtype=np.float64).reshape(-1)
        self.values = _as_2d(self.values)
        n, d = self.values.shape
        self.interp = np.broadcast_to(np.asarray(self.interp, dtype=np.uint8), (n,)).copy()
        self.mode = np.broadcast_to(np.asarray(self.mode, dtype=np.uint8), (n,)).copy()
        self.joined = np.broadcast_to(np.asarray(self.joined, dtype=bool), (n,)).copy()
        self.in_dt = np.broadcast_to(np.asarray(self.in_dt, dtype=np.float64), (n,)).copy()
        self.out_dt = np.broadcast_to(np.asarray(self.out_dt, dtype=np.float64), (n,)).copy()
        self.in_dv = np.broadcast_to(_as_2d(self.in_dv) if np.ndim(self.in_dv) else self.in_dv, (n, d)).astype(np.float64)
        self.out_dv = np.broadcast_to(_as_2d(self.out_dv) if np.ndim(self.out_dv) else self.out_dv, (n, d)).astype(np.float64)
        self.validate()

    def validate(self) -> None:
        """Check shapes, finiteness, key order and handle bounds.

        Raises
        ------
        CurveError
            With a message naming the first problem found.
        """
        n, d = self.values.shape
        if self.times.shape != (n,):
            raise CurveError(f"curve: times has shape {self.times.shape}, values {self.values.shape}; expected ({n},)")
        if n < 1:
            raise CurveError("curve: no keys")
        if self.kind not in ("vector", "quaternion"):
            raise CurveError(f"curve: kind {self.kind!r}; expected 'vector' or 'quaternion'")
        if self.kind == "quaternion" and d != 4:
            raise CurveError(f"curve: a quaternion curve needs 4 components, got {d}")
        for name in ("times", "values", "in_dt", "out_dt", "in_dv", "out_dv"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise CurveError(f"curve: {name} holds NaN or infinite values")
        if n > 1 and not np.all(np.diff(self.times) > 0):
            k = int(np.argmax(~(np.diff(self.times) > 0)))
            raise CurveError(
                f"curve: key times must be strictly increasing; key {k} at {float(self.times[k])!r} s "
                f"is followed by {float(self.times[k + 1])!r} s"
            )
        if np.any(self.interp > Interp.BEZIER):
            raise CurveError(f"curve: unknown interpolation code(s) {sorted(set(self.interp[self.interp > 2].tolist()))}")
        if np.any(self.out_dt < 0) or np.any(self.in_dt > 0):
            raise CurveError("curve: handle time offsets must satisfy in_dt <= 0 <= out_dt")
        if n > 1:
            h = np.diff(self.times)
            seg_bez = self.interp[:-1] == Interp.BEZIER
            span = self.out_dt[:-1] - self.in_dt[1:]
            bad = seg_bez & (span > h * (1 + 1e-9))
            if np.any(bad):
                k = int(np.argmax(bad))
                raise CurveError(
                    f"curve: the handles of segment {k} ({self.times[k]} s to {self.times[k + 1]} s) "
                    "overlap in time, so the curve would go back in time; shorten them"
                )

    @classmethod
    def from_keys(
        cls,
        times: np.ndarray,
        values: np.ndarray,
        interp: Interp | int | np.ndarray = Interp.LINEAR,
        *,
        kind: str = "vector",
        mode: TangentMode | int | np.ndarray = TangentMode.AUTO,
    ) -> "Curve":
        """Curve through the given keys; ``AUTO`` handles are computed.

        Parameters
        ----------
        times : array_like, shape (n,)
            Key times, seconds, strictly increasing.
        values : array_like, shape (n,) or (n, d)
            Key values.
        interp : Interp or array of shape (n,)
            Interpolation of each segment.
        kind : {"vector", "quaternion"}
        mode : TangentMode or array of shape (n,)
            ``AUTO`` keys get Catmull-Rom style handles, one third of the
            segment long; ``FIXED`` keys get flat handles.
        """
        v = _as_2d(values)
        n, d = v.shape
        c = cls(
            times=times,
            values=v,
            interp=interp,
            in_dt=0.0,
            in_dv=np.zeros((n, d)),
            out_dt=0.0,
            out_dv=np.zeros((n, d)),
            mode=mode,
            joined=True,
            kind=kind,
        )
        c.set_flat_handles(~(c.mode == TangentMode.AUTO))
        c.update_auto_handles()
        return c

    @classmethod
    def from_hermite(
        cls,
        times: np.ndarray,
        values: np.ndarray,
        in_slopes: np.ndarray,
        out_slopes: np.ndarray,
        *,
        kind: str = "vector",
    ) -> "Curve":
        """Curve of cubic Hermite segments (glTF ``CUBICSPLINE``).

        Parameters
        ----------
        times : array_like, shape (n,)
            Key times, seconds.
        values : array_like, shape (n, d)
        in_slopes, out_slopes : array_like, shape (n, d)
            Derivatives dv/dt (value units per second) arriving at and
            leaving each key (glTF in-tangent ``a_k`` and out-tangent ``b_k``).
        """
        t = np.asarray(times, dtype=np.float64)
        v = _as_2d(values)
        a = _as_2d(in_slopes)
        b = _as_2d(out_slopes)
        n, d = v.shape
        h = np.diff(t)
        out_dt = np.zeros(n)
        in_dt = np.zeros(n)
        out_dt[:-1] = h / 3.0
        in_dt[1:] = -h / 3.0
        out_dv = b * out_dt[:, None]
        in_dv = a * in_dt[:, None]
        return cls(
            times=t, values=v, interp=Interp.BEZIER, in_dt=in_dt, in_dv=in_dv,
            out_dt=out_dt, out_dv=out_dv, mode=TangentMode.FIXED, joined=False, kind=kind,
            meta={"hermite": True},
        )

    def copy(self) -> "Curve":
        """A deep copy."""
        return replace(
            self,
            times=self.times.copy(), values=self.values.copy(), interp=self.interp.copy(),
            in_dt=self.in_dt.copy(), in_dv=self.in_dv.copy(), out_dt=self.out_dt.copy(),
            out_dv=self.out_dv.copy(), mode=self.mode.copy(), joined=self.joined.copy(),
            meta=dict(self.meta),
        )

    def _clone(self) -> "Curve":
        """:meth:`copy` without converting and checking the arrays again (they were when this curve was made)."""
        c = object.__new__(type(self))
        c.__dict__.update(self.__dict__)
        for name in ("times", "values", "interp", "in_dt", "in_dv", "out_dt", "out_dv", "mode", "joined"):
            setattr(c, name, getattr(self, name).copy())
        c.meta = dict(self.meta)
        return c

    # ------------------------------------------------------------ properties
    @property
    def n_keys(self) -> int:
        """Number of keys."""
        return int(self.times.shape[0])

    @property
    def dim(self) -> int:
        """Number of value components ``d``."""
        return int(self.values.shape[1])

    @property
    def start(self) -> float:
        """Time of the first key, seconds."""
        return float(self.times[0])

    @property
    def end(self) -> float:
        """Time of the last key, seconds."""
        return float(self.times[-1])

    def in_slopes(self) -> np.ndarray:
        """Arriving slopes dv/dt, shape (n, d); 0 where the handle is empty."""
        with np.errstate(divide="ignore", invalid="ignore"):
            s = self.in_dv / self.in_dt[:, None]
        return np.where(self.in_dt[:, None] != 0, s, 0.0)

    def out_slopes(self) -> np.ndarray:
        """Leaving slopes dv/dt, shape (n, d); 0 where the handle is empty."""
        with np.errstate(divide="ignore", invalid="ignore"):
            s = self.out_dv / self.out_dt[:, None]
        return np.where(self.out_dt[:, None] != 0, s, 0.0)

    def is_hermite(self, rtol: float = 1e-9) -> bool:
        """Whether every Bézier segment has handles exactly a third of its length.

        Such a curve is exactly representable as glTF ``CUBICSPLINE``.
        """
        if self.n_keys < 2:
            return True
        h = np.diff(self.times)
        return bool(
            np.allclose(self.out_dt[:-1], h / 3, rtol=rtol, atol=0)
            and np.allclose(-self.in_dt[1:], h / 3, rtol=rtol, atol=0)
        )

    def active_segments(self) -> np.ndarray:
        """Which segments change value in their interior, shape (n-1,) bool.

        A ``STEP`` segment, or one whose start, end and handle values are
        all equal, is constant inside; retiming it needs no care.
        """
        if self.n_keys < 2:
            return np.zeros(0, dtype=bool)
        v0, v1 = self.values[:-1], self.values[1:]
        moving = np.any(v0 != v1, axis=1)
        bez = self.interp[:-1] == Interp.BEZIER
        handles = np.any(self.out_dv[:-1] != 0, axis=1) | np.any(self.in_dv[1:] != 0, axis=1)
        return (self.interp[:-1] != Interp.STEP) & (moving | (bez & handles))

    # --------------------------------------------------------------- handles
    def set_flat_handles(self, which: np.ndarray) -> None:
        """Give the keys selected by ``which`` (bool, shape (n,)) flat third-length handles."""
        n = self.n_keys
        h = np.diff(self.times) if n > 1 else np.zeros(0)
        hl = np.concatenate([[0.0], h])  # length of segment arriving at key i
        hr = np.concatenate([h, [0.0]])  # length of segment leaving key i
        self.in_dt[which] = -hl[which] / 3
        self.out_dt[which] = hr[which] / 3
        self.in_dv[which] = 0.0
        self.out_dv[which] = 0.0

    def update_auto_handles(self) -> None:
        """Recompute handles of ``AUTO`` keys from their neighbours.

        The slope at an inner key is ``(v[i+1] - v[i-1]) / (t[i+1] - t[i-1])``
        (Catmull-Rom); end keys get flat handles.  Each handle is a third of
        its segment long in time, so an all-``AUTO`` curve is Hermite.
        """
        n = self.n_keys
        auto = self.mode == TangentMode.AUTO
        if not np.any(auto):
            return
        t, v = self.times, self.values
        slope = np.zeros_like(v)
        if n > 2:
            slope[1:-1] = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]
        h = np.diff(t) if n > 1 else np.zeros(0)
        hl = np.concatenate([[0.0], h])
        hr = np.concatenate([h, [0.0]])
        self.in_dt[auto] = -hl[auto] / 3
        self.out_dt[auto] = hr[auto] / 3
        self.in_dv[auto] = slope[auto] * self.in_dt[auto][:, None]
        self.out_dv[auto] = slope[auto] * self.out_dt[auto][:, None]
        self.joined[auto] = True

    # ------------------------------------------------------------ evaluation
    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        """Evaluate the curve.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Times in seconds.  Outside the key range the end values hold.

        Returns
        -------
        ndarray, shape (m, d)
            Values (for a scalar ``t``, shape (1, d)).
        """
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        n, d = self.values.shape
        if n == 1:
            out = np.empty((tt.shape[0], d))
            out[:] = self.values[0]
            return out
        from retime.jit import compiled

        kernels = compiled(_build_eval_kernels)
        if kernels is None:
            return self._evaluate_numpy(tt)
        locate, horner = kernels
        times = self.times
        need_solve = self._segment_needs_solve()
        # where each time falls (-1 before the keys, 1 after, 0 inside), its segment and its normalised time
        where, k, u = locate(times, tt)
        if np.any(need_solve):
            ns = (where == 0) & need_solve[k]
            if np.any(ns):
                kb = k[ns]
                hb = times[kb + 1] - times[kb]
                a = self.out_dt[kb] / hb
                b = 1.0 + self.in_dt[kb + 1] / hb
                u[ns] = solve_bezier_time(a, b, u[ns])
        out = horner(np.ascontiguousarray(self._segment_coefficients()), self.values, where, k, u)
        if self.kind == "quaternion":
            idx = np.nonzero(where == 0)[0]
            if idx.size:
                out[idx] = self._quaternion_rows(out[idx], k[idx], u[idx])
        return out

    def _quaternion_rows(self, res: np.ndarray, k: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Inner rows of a quaternion curve: Bezier ones normalised, linear ones slerped (shape (m, 4))."""
        kind_seg = self.interp[:-1][k]
        m_bez = kind_seg == Interp.BEZIER
        if np.any(m_bez):
            res[m_bez] /= np.linalg.norm(res[m_bez], axis=1, keepdims=True)
        m_lin = kind_seg == Interp.LINEAR
        if np.any(m_lin):
            res[m_lin] = slerp(self.values[k[m_lin]], self.values[k[m_lin] + 1], u[m_lin])
        return res

    def _evaluate_numpy(self, tt: np.ndarray) -> np.ndarray:
        """:meth:`evaluate` without numba (times ``tt``, shape (m,), at least two keys): the same values."""
        n, d = self.values.shape
        out = np.empty((tt.shape[0], d))
        times = self.times
        seg = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, n - 2)
        before = tt <= times[0]
        after = tt >= times[-1]
        inner = ~(before | after)
        out[before] = self.values[0]
        out[after] = self.values[-1]
        if not np.any(inner):
            return out
        idx = np.nonzero(inner)[0]
        k = seg[idx]
        t0 = times[k]
        h = times[k + 1] - t0
        u = (tt[idx] - t0) / h
        need_solve = self._segment_needs_solve()
        if np.any(need_solve):
            ns = need_solve[k]
            if np.any(ns):
                kb = k[ns]
                hb = h[ns]
                a = self.out_dt[kb] / hb
                b = 1.0 + self.in_dt[kb + 1] / hb
                u = u.copy()
                u[ns] = solve_bezier_time(a, b, u[ns])
        # per segment (n-1 of them): polynomial coefficients in the Bezier parameter, then one gather of
        # each power's coefficients (contiguous, shape (m, d)) and Horner's rule
        coef = self._segment_coefficients()
        ss = u[:, None]
        res = coef[:, 3][k]
        res *= ss
        res += coef[:, 2][k]
        res *= ss
        res += coef[:, 1][k]
        res *= ss
        res += coef[:, 0][k]
        if self.kind == "quaternion":
            res = self._quaternion_rows(res, k, u)
        out[idx] = res
        return out

    def _segment_coefficients(self) -> np.ndarray:
        """Cubic coefficients of each segment in its own parameter, shape (n-1, 4, d).

        ``v(s) = c0 + c1 s + c2 s^2 + c3 s^3`` with ``s`` the Bezier parameter
        (equal to the normalised time on STEP/LINEAR/Hermite segments).
        """
        v0 = self.values[:-1]
        v1 = self.values[1:]
        p1 = v0 + self.out_dv[:-1]
        p2 = v1 + self.in_dv[1:]
        c = np.empty((v0.shape[0], 4, v0.shape[1]))
        c[:, 0] = v0
        c[:, 1] = 3 * (p1 - v0)
        c[:, 2] = 3 * (v0 - 2 * p1 + p2)
        c[:, 3] = v1 - v0 + 3 * (p1 - p2)
        kind = self.interp[:-1]
        lin = kind == Interp.LINEAR
        if lin.any():  # (no such segment, the usual case: nothing to set)
            c[lin, 0] = v0[lin]
            c[lin, 1] = v1[lin] - v0[lin]
            c[lin, 2:] = 0.0
        st = kind == Interp.STEP
        if st.any():
            c[st, 0] = v0[st]
            c[st, 1:] = 0.0
        return c

    def _segment_needs_solve(self) -> np.ndarray:
        """Bezier segments whose time handles are not a third of the segment, shape (n-1,) bool."""
        h = np.diff(self.times)
        a = self.out_dt[:-1] / h
        b = 1.0 + self.in_dt[1:] / h
        hermite = (np.abs(a - 1 / 3) <= 1e-15) & (np.abs(b - 2 / 3) <= 1e-15)
        return (self.interp[:-1] == Interp.BEZIER) & ~hermite

    # ---------------------------------------------------------------- retime
    def retimed(self, new_times: np.ndarray) -> tuple["Curve", dict]:
        """Move the keys to ``new_times`` keeping the value path unchanged.

        Every handle keeps its value offset and has its time offset scaled
        by the ratio of its segment's new to old length, so for each
        segment the new curve is the old one composed with an affine map
        of time: ``c_new(T0 + r (t - t0)) == c_old(t)``.  On a slope this is
        the paper's ``tan θnew = lold tan θold / lnew`` (Terra & Metoyer
        2007, eq. 1).  ``AUTO`` keys become ``FIXED`` (recomputing them
        from the new times would move the path).  Joined handles are
        broken for the adjustment and rejoined where they are still
        collinear in (time, value); elsewhere they stay broken (the path
        stays smooth in space: the value offsets keep their directions).

        Parameters
        ----------
        new_times : array_like, shape (n,)
            New key times, seconds, strictly increasing.

        Returns
        -------
        curve : Curve
            The retimed copy.
        notes : dict
            ``{"frozen_auto": [key indices], "broken": [key indices]}``.
        """
        nt = np.asarray(new_times, dtype=np.float64).reshape(-1)
        if nt.shape != self.times.shape:
            raise CurveError(f"retimed: new_times has shape {nt.shape}, expected {self.times.shape}")
        if self.n_keys > 1 and not np.all(np.diff(nt) > 0):
            raise CurveError("retimed: new key times must be strictly increasing")
        c = self._clone()
        c.times = nt
        bez = self.interp == Interp.BEZIER
        uses_out = bez.copy()
        uses_out[-1] = False
        uses_in = np.concatenate([[False], bez[:-1]])
        frozen = np.nonzero((self.mode == TangentMode.AUTO) & (uses_in | uses_out))[0].tolist()
        c.mode[:] = TangentMode.FIXED
        broken: list[int] = []
        if self.n_keys > 1:
            r = np.diff(nt) / np.diff(self.times)
            c.out_dt[:-1] = self.out_dt[:-1] * r
            c.in_dt[1:] = self.in_dt[1:] * r
            # numerical guard: keep the handles inside their segments
            h = np.diff(nt)
            span = c.out_dt[:-1] - c.in_dt[1:]
            over = span > h
            if np.any(over):
                f = np.where(over, h / span, 1.0)
                c.out_dt[:-1] *= f
                c.in_dt[1:] *= f
            inner = np.arange(1, self.n_keys - 1)
            was = self.joined[inner] & uses_in[inner] & uses_out[inner]
            if np.any(was):
                si = c.in_slopes()[inner]
                so = c.out_slopes()[inner]
                still = np.all(np.isclose(si, so, rtol=1e-9, atol=1e-12), axis=1)
                lost = inner[was & ~still]
                c.joined[lost] = False
                broken = lost.tolist()
        if "hermite" in c.meta:
            c.meta["hermite"] = c.is_hermite()
        return c, {"frozen_auto": frozen, "broken": broken}


def solve_bezier_time(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Solve ``X(s) = u`` for the Bézier parameter of a time curve.

    ``X`` has control points ``0, a, b, 1`` with ``0 <= a``, ``b <= 1`` and
    ``a <= 1``, ``b >= 0``, so it is non-decreasing on [0, 1].

    Parameters
    ----------
    a, b : ndarray, shape (m,)
        Normalised handle positions.
    u : ndarray, shape (m,)
        Normalised times in [0, 1].

    Returns
    -------
    ndarray, shape (m,)
        Parameters ``s`` in [0, 1] with ``|X(s) - u| <= 1e-13``.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    s = u.copy()
    lin = (np.abs(a - 1 / 3) <= 1e-15) & (np.abs(b - 2 / 3) <= 1e-15)
    todo = ~lin
    if not np.any(todo):
        return s
    aa, bb, uu = a[todo], b[todo], u[todo]
    from retime.jit import compiled

    kernel = compiled(_build_solve_kernel)
    if kernel is not None:  # the same iteration, compiled: bit for bit the numpy loop's result
        s[todo] = kernel(np.ascontiguousarray(aa), np.ascontiguousarray(bb), np.ascontiguousarray(uu))
        return s
    lo = np.zeros_like(uu)
    hi = np.ones_like(uu)
    x = uu.copy()
    # X(s) = 3a s (1-s)^2 + 3b s^2 (1-s) + s^3 ; X'(s) = 3a(1-s)^2 + 6(b-a) s(1-s) + 3(1-b) s^2
    for _ in range(60):
        w = 1 - x
        X = 3 * aa * x * w * w + 3 * bb * x * x * w + x * x * x
        f = X - uu
        lo = np.where(f < 0, x, lo)
        hi = np.where(f > 0, x, hi)
        if np.all(np.abs(f) <= 1e-14):
            break
        dX = 3 * aa * w * w + 6 * (bb - aa) * x * w + 3 * (1 - bb) * x * x
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = x - f / dX
        bad = ~np.isfinite(xn) | (xn <= lo) | (xn >= hi)
        x = np.where(bad, 0.5 * (lo + hi), xn)
    s[todo] = x
    return s


def _build_solve_kernel():
    """:func:`solve_bezier_time`'s loop compiled with numba (:func:`retime.jit.compiled`).

    Every point takes the numpy loop's steps with the same arithmetic in the
    same order (a Newton step, or bisection where it would leave the
    bracket), and all stop together when every point meets the tolerance or
    after 60 steps, as there; only the per-step overhead of numpy goes.
    """
    import math

    from retime.jit import njit_cached

    def kernel(aa, bb, uu):
        m = uu.shape[0]
        x = uu.copy()
        lo = np.zeros(m)
        hi = np.ones(m)
        f = np.empty(m)
        for _ in range(60):
            done = True
            for i in range(m):
                xi = x[i]
                w = 1 - xi
                X = 3 * aa[i] * xi * w * w + 3 * bb[i] * xi * xi * w + xi * xi * xi
                fi = X - uu[i]
                f[i] = fi
                if fi < 0:
                    lo[i] = xi
                if fi > 0:
                    hi[i] = xi
                if not abs(fi) <= 1e-14:
                    done = False
            if done:
                break
            for i in range(m):
                xi = x[i]
                w = 1 - xi
                dX = 3 * aa[i] * w * w + 6 * (bb[i] - aa[i]) * xi * w + 3 * (1 - bb[i]) * xi * xi
                bad = dX == 0.0  # numpy's x - f / 0 is inf or nan: not finite, so bisected
                xn = 0.0
                if not bad:
                    xn = xi - f[i] / dX
                    bad = not math.isfinite(xn) or xn <= lo[i] or xn >= hi[i]
                x[i] = 0.5 * (lo[i] + hi[i]) if bad else xn
        return x

    return njit_cached(kernel)


def _build_eval_kernels():
    """:meth:`Curve.evaluate` compiled with numba (:func:`retime.jit.compiled`): two kernels.

    ``locate(times, tt)`` finds each time's segment ``k`` as
    ``np.searchsorted(times, t, side="right") - 1`` does (trying the
    previous time's segment and the next one first: times usually come in
    order) and its normalised time ``u = (t - t_k) / (t_{k+1} - t_k)``;
    ``horner(coef, values, where, k, s)`` evaluates each segment's cubic
    ``((c3 s + c2) s + c1) s + c0`` and holds the end values outside the
    keys.  The same arithmetic in the same order as the numpy path, so
    the same values bit for bit; only the temporaries go.
    """
    from retime.jit import njit_cached

    # (the segment search is written out here: a kernel that calls another compiled function held in a
    # closure is not found in numba's on-disk cache by the next process)

    def locate(times, tt):
        m = tt.shape[0]
        n = times.shape[0]
        where = np.zeros(m, dtype=np.int8)
        k = np.zeros(m, dtype=np.int64)
        u = np.zeros(m)
        t_first = times[0]
        t_last = times[n - 1]
        j = 0
        for i in range(m):
            x = tt[i]
            if x <= t_first:
                where[i] = -1
            elif x >= t_last:
                where[i] = 1
            elif x != x:  # NaN: numpy's search puts it after every key
                k[i] = n - 2
                u[i] = x
            else:
                # the largest j with times[j] <= x: the previous time's segment, the next one, or a bisection
                if not (times[j] <= x and x < times[j + 1]):
                    if j + 2 < n and times[j + 1] <= x and x < times[j + 2]:
                        j += 1
                    else:
                        lo, hi = 0, n
                        while lo < hi:
                            mid = (lo + hi) >> 1
                            if times[mid] > x:
                                hi = mid
                            else:
                                lo = mid + 1
                        j = min(max(lo - 1, 0), n - 2)
                k[i] = j
                t0 = times[j]
                u[i] = (x - t0) / (times[j + 1] - t0)
        return where, k, u

    def horner(coef, values, where, k, s):
        m = where.shape[0]
        d = values.shape[1]
        last = values.shape[0] - 1
        out = np.empty((m, d))
        for i in range(m):
            w = where[i]
            if w < 0:
                for c in range(d):
                    out[i, c] = values[0, c]
            elif w > 0:
                for c in range(d):
                    out[i, c] = values[last, c]
            else:
                j = k[i]
                si = s[i]
                for c in range(d):
                    out[i, c] = ((coef[j, 3, c] * si + coef[j, 2, c]) * si + coef[j, 1, c]) * si + coef[j, 0, c]
        return out

    return njit_cached(locate), njit_cached(horner)


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation along the shorter arc (glTF's rule).

    Parameters
    ----------
    q0, q1 : ndarray, shape (m, 4)
        Unit quaternions (x, y, z, w).
    u : ndarray, shape (m,)
        Interpolation parameters in [0, 1].

    Returns
    -------
    ndarray, shape (m, 4)
        Unit quaternions.
    """
    q0 = np.asarray(q0, dtype=np.float64)
    q1 = np.asarray(q1, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)[:, None]
    dot = np.sum(q0 * q1, axis=1, keepdims=True)
    sign = np.where(dot < 0, -1.0, 1.0)
    q1 = q1 * sign
    dot = np.abs(dot)
    close = dot > 1 - 1e-10
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_t = np.sin(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        w0 = np.where(close, 1 - u, np.sin((1 - u) * theta) / sin_t)
        w1 = np.where(close, u, np.sin(u * theta) / sin_t)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=1, keepdims=True)
