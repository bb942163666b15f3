"""Time warps: monotone maps from old animation time to new time.

A :class:`TimeWarp` is a value.  It is built by retiming and applied to
curves in a separate step; warps can be composed, inverted and restricted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retime.errors import RetimeError


@dataclass(frozen=True)
class TimeWarp:
    """A strictly increasing piecewise-linear map of time.

    Between knots the map is linear; outside the knots it continues with
    slope 1 (times before the first knot keep their offset to it).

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
        object.__setattr__(self, "old", old)
        object.__setattr__(self, "new", new)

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
