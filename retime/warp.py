"""Time warps: monotone maps from old animation time to new time.

A :class:`TimeWarp` is a value.  It is built by retiming and applied to
curves in a separate step; warps can be composed, inverted and restricted.
A :class:`TimeRange` is a span of time (a partial retake's keys, a take's
performed part), passed between modules instead of a bare ``(start, end)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from retime.errors import RetimeError


@dataclass(frozen=True, eq=False)
class TimeWarp:
    """A strictly increasing piecewise-linear map of time.

    Between knots the map is linear; outside the knots it continues with
    slope 1 (times before the first knot keep their offset to it).

    A value: its knot arrays are read-only copies; two warps are equal (and
    hash alike) when their knots are equal, ``TimeWarp([0, 1], [0, 2]) ==
    TimeWarp([0, 1], [0, 2])``.  (The same map with an extra knot on a
    straight stretch is a different value.)

    Attributes
    ----------
    old : ndarray, shape (k,)
        Knot times before the warp, seconds, strictly increasing.
    new : ndarray, shape (k,)
        Their images, seconds, strictly increasing.
    """

    old: np.ndarray
    new: np.ndarray

    def __post_init__(self) -> None:
        old = np.asarray(self.old, dtype=np.float64).reshape(-1)
        new = np.asarray(self.new, dtype=np.float64).reshape(-1)
        if old.shape != new.shape or old.shape[0] < 1:
            raise RetimeError(f"TimeWarp: old {old.shape} and new {new.shape} knots must be equal, non-empty")
        if not (np.all(np.isfinite(old)) and np.all(np.isfinite(new))):
            raise RetimeError("TimeWarp: knots must be finite")
        if old.shape[0] > 1 and not (np.all(np.diff(old) > 0) and np.all(np.diff(new) > 0)):
            raise RetimeError("TimeWarp: knots must be strictly increasing in both old and new time")
        old, new = old.copy(), new.copy()  # the caller's arrays stay theirs; ours never change
        old.setflags(write=False)
        new.setflags(write=False)
        object.__setattr__(self, "old", old)
        object.__setattr__(self, "new", new)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TimeWarp):
            return NotImplemented
        return bool(np.array_equal(self.old, other.old) and np.array_equal(self.new, other.new))

    def __hash__(self) -> int:
        # + 0.0 makes -0.0 into 0.0, which compare equal
        return hash(((self.old + 0.0).tobytes(), (self.new + 0.0).tobytes()))

    def __repr__(self) -> str:
        k = self.old.shape[0]
        if k <= 6:
            pairs = ", ".join(f"{a:.6g}->{b:.6g}" for a, b in zip(self.old, self.new))
        else:
            head = ", ".join(f"{a:.6g}->{b:.6g}" for a, b in zip(self.old[:3], self.new[:3]))
            pairs = f"{head}, ..., {self.old[-1]:.6g}->{self.new[-1]:.6g}"
        return f"TimeWarp({k} knots: {pairs} s)"

    @classmethod
    def identity(cls, t0: float = 0.0, t1: float = 1.0) -> "TimeWarp":
        """The identity on [t0, t1]."""
        return cls(np.array([t0, t1]), np.array([t0, t1]))

    @classmethod
    def shift(cls, offset: float) -> "TimeWarp":
        """``t -> t + offset``."""
        return cls(np.array([0.0, 1.0]), np.array([offset, 1.0 + offset]))

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        """Apply the warp.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            Old times, seconds.

        Returns
        -------
        ndarray, shape (m,)
            New times, seconds.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = np.interp(tt, self.old, self.new)
        lo = tt < self.old[0]
        hi = tt > self.old[-1]
        out[lo] = self.new[0] + (tt[lo] - self.old[0])
        out[hi] = self.new[-1] + (tt[hi] - self.old[-1])
        return out

    def inverse(self) -> "TimeWarp":
        """The inverse map (new time to old time)."""
        return TimeWarp(self.new.copy(), self.old.copy())

    def then(self, other: "TimeWarp") -> "TimeWarp":
        """The composition ``other(self(t))``."""
        knots = np.union1d(self.old, self.inverse()(other.old))
        return TimeWarp(knots, other(self(knots)))

    def restrict(self, t0: float, t1: float) -> "TimeWarp":
        """The same map with knots only in [t0, t1] (its ends included)."""
        if not t1 > t0:
            raise RetimeError(f"TimeWarp.restrict: need t1 > t0, got [{t0}, {t1}]")
        inside = (self.old > t0) & (self.old < t1)
        knots = np.concatenate([[t0], self.old[inside], [t1]])
        return TimeWarp(knots, self(knots))

    def slopes(self) -> np.ndarray:
        """Local speed-up ``d new / d old`` of each knot interval, shape (k-1,)."""
        return np.diff(self.new) / np.diff(self.old)

    @property
    def domain(self) -> tuple[float, float]:
        """(first, last) old knot time, seconds."""
        return float(self.old[0]), float(self.old[-1])


class _Range(NamedTuple):
    start: float
    end: float


class TimeRange(_Range):
    """A span of time ``[start, end]``, seconds, ``start < end``, both finite.

    A value (equal, hashable, immutable) and still a pair: ``a, b = span``
    works, and it equals the tuple ``(a, b)``.  Used wherever a span goes
    from one module to another: a partial retake's keys
    (:func:`retime.partial.retime_span`, the recording header), the studio's
    takes.

    Parameters
    ----------
    start, end : float
        Seconds.

    Raises
    ------
    RetimeError
        Not two finite numbers with ``start < end``.
    """

    __slots__ = ()

    def __new__(cls, start: float, end: float) -> "TimeRange":
        try:
            a, b = float(start), float(end)
        except (TypeError, ValueError):
            raise RetimeError(f"time span ({start!r}, {end!r}): expected two times in seconds") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise RetimeError(f"time span ({a}, {b}): expected two finite times in seconds")
        if not b > a:
            raise RetimeError(f"time span ({a:.6g}, {b:.6g}) s: expected a < b, the start before the end")
        return super().__new__(cls, a, b)

    @classmethod
    def of(cls, span: "tuple[float, float] | TimeRange | None") -> "TimeRange | None":
        """``span`` as a TimeRange (None stays None)."""
        if span is None or isinstance(span, TimeRange):
            return span
        try:
            a, b = span
        except (TypeError, ValueError):
            raise RetimeError(f"time span {span!r}: expected (a, b), two times in seconds") from None
        return cls(a, b)

    @property
    def duration(self) -> float:
        """``end - start``, seconds."""
        return self.end - self.start

    def contains(self, t: float) -> bool:
        """``start <= t <= end``."""
        return self.start <= t <= self.end

    def widened(self, before: float, after: float | None = None) -> "TimeRange":
        """``[start - before, end + after]`` (``after`` defaults to ``before``), seconds."""
        return TimeRange(self.start - before, self.end + (before if after is None else after))

    def clipped(self, lo: float, hi: float) -> "TimeRange":
        """The range cut to ``[lo, hi]``, seconds (raises when nothing is left)."""
        return TimeRange(max(self.start, lo), min(self.end, hi))

    def __repr__(self) -> str:
        return f"TimeRange({self.start:.6g}, {self.end:.6g})"


__all__ = ["TimeWarp", "TimeRange"]
