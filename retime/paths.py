"""Motion paths (the target's projected trajectory) and timing paths (performances)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from retime.camera import View
from retime.contour import extent, row_norms, unique_sorted
from retime.errors import PerformanceError, RetimeError
from retime.scene import Animation, Scene, Target
from retime.smooth import gaussian_rows


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length of a polyline.

    Parameters
    ----------
    points : ndarray, shape (n, k)

    Returns
    -------
    ndarray, shape (n,)
        Starts at 0, same units as ``points``.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.shape[0] == 0:
        return np.zeros(0)
    out = np.empty(p.shape[0])
    out[0] = 0.0
    np.cumsum(row_norms(p[1:] - p[:-1]), out=out[1:])  # (np.diff and a concatenation, without their overhead)
    return out


@dataclass
class MotionPath:
    """The target's path over the animation, sampled densely.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Animation time of each sample, seconds, strictly increasing;
        every key time of the target's channels is a sample.
    world : ndarray, shape (n, 3)
        World positions, scene units.
    screen : ndarray, shape (n, 2)
        Projected positions, pixels.
    arc : ndarray, shape (n,)
        Screen arc length from the start, pixels.
    view : View
    """

    t: np.ndarray
    world: np.ndarray
    screen: np.ndarray
    arc: np.ndarray
    view: View

    @property
    def size(self) -> float:
        """Diagonal of the screen bounding box, pixels."""
        if not hasattr(self, "_size"):
            self._size = float(np.linalg.norm(extent(self.screen)))
        return self._size

    def distinct_arc(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The distinct values of :attr:`arc` (increasing) and the screen x and y at their first samples.

        Contiguous arrays, for ``np.interp`` along the path; made once per
        path (several steps of a retiming interpolate along it).  Do not
        modify them.
        """
        if not hasattr(self, "_distinct_arc"):
            au, first = unique_sorted(self.arc)
            every = first.shape[0] == self.arc.shape[0]
            cols = tuple(np.ascontiguousarray(self.screen[:, c] if every else self.screen[first, c]) for c in range(2))
            self._distinct_arc = (au, cols[0], cols[1])
        return self._distinct_arc

    def derived(self, key: tuple, make: Callable[[], Any]) -> Any:
        """``make()``, kept on this path under ``key``: what depends on the path alone, made once per path.

        An interactive front end matches every new take against one path
        (``retime_animation(..., motion=path)``); its features are then found
        once, not on every take.  A new path (``motion_path``, a sub-path)
        starts empty.  Callers must not modify what comes back.
        """
        memo = self.__dict__.setdefault("_derived", {})
        if key not in memo:
            memo[key] = make()
        return memo[key]

    @property
    def world_size(self) -> float:
        """Diagonal of the world bounding box, scene units."""
        return float(np.linalg.norm(extent(self.world)))

    def holds(self, rtol: float = 1e-9) -> list[tuple[int, int]]:
        """Spans of samples where the target stands still on screen.

        Returns
        -------
        list of (i0, i1)
            Sample index ranges with ``t[i1] > t[i0]`` over which the screen
            position moves less than ``rtol`` times the path size.
        """
        cache = self.__dict__.setdefault("_holds", {})  # (asked for three times in a retiming)
        if rtol not in cache:
            step = self.arc[1:] - self.arc[:-1]
            cache[rtol] = _runs(step <= rtol * max(self.size, 1e-300))
        return list(cache[rtol])

    def hold_mask(self) -> np.ndarray:
        """True at samples inside or at the edge of a hold (:meth:`holds`), shape (n,)."""
        if "_hold_mask" not in self.__dict__:
            mask = np.zeros(len(self.t), dtype=bool)
            for i0, i1 in self.holds():
                mask[i0 : i1 + 1] = True
            self._hold_mask = mask
        return self._hold_mask.copy()


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in a per-interval mask (n-1,) as sample ranges (i0, i1)."""
    if mask.size == 0:
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.nonzero(d == 1)[0]
    ends = np.nonzero(d == -1)[0]
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


def sample_times(scene: Scene, animation: Animation, target: Target, n: int = 4000) -> np.ndarray:
    """Dense sample times over the target's animation, key times included.

    Parameters
    ----------
    n : int
        Number of uniform samples (key times are added to them).

    Returns
    -------
    ndarray, shape (m,)
        Seconds, strictly increasing.
    """
    chans = scene.target_channels(target, animation)
    if not chans:
        raise RetimeError("the target has no animated channels")
    keys = np.unique(np.concatenate([c.curve.times for c in chans]))
    t0, t1 = float(keys[0]), float(keys[-1])
    if not t1 > t0:
        raise RetimeError("the target's keys all sit at one time; nothing to retime")
    grid = np.linspace(t0, t1, n)
    # a grid time within rounding of a key time is that key's (two samples a femtosecond apart, at one point,
    # would read as a hold of the target)
    j = np.clip(np.searchsorted(keys, grid), 1, keys.shape[0] - 1) if keys.shape[0] > 1 else np.zeros(n, dtype=np.int64)
    near = np.minimum(np.abs(grid - keys[j]), np.abs(grid - keys[np.maximum(j - 1, 0)]))
    grid = grid[near > 1e-9 * (t1 - t0)]
    return np.unique(np.concatenate([grid, keys]))


def motion_path(
    scene: Scene,
    animation: Animation,
    target: Target,
    view_factory,
    n: int = 4000,
) -> MotionPath:
    """Sample and project the target's motion path.

    Parameters
    ----------
    view_factory : callable
        ``world (m, 3) -> View``; called with the sampled world path so a
        preset can frame it.
    n : int
        Uniform samples over the animation (key times are added).
    """
    t = sample_times(scene, animation, target, n)
    world = scene.world_points(target, t, animation)
    if not np.all(np.isfinite(world)):
        raise RetimeError("the target's path holds NaN or infinite positions; check the scene's transforms")
    view = view_factory(world)
    screen = view.project(world)
    return MotionPath(t, world, screen, arc_length(screen), view)


@dataclass
class TimingPath:
    """A performance: where the performer's pointer was, when.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Seconds from the first sample, non-decreasing.
    screen : ndarray, shape (n, 2)
        Pointer positions, viewport pixels.
    smooth : ndarray, shape (n, 2)
        Positions lightly smoothed for arc length and features.
    arc : ndarray, shape (n,)
        Arc length of ``smooth``, pixels.
    t_offset : float
        The original time of the first sample (subtracted from ``t``).
    world : ndarray, shape (n, 3), or None
        For a 3-D take (:mod:`retime.take3d`): the performed positions in
        the capture device's frame, lightly smoothed like ``smooth``,
        device units (metres for the wand); ``screen`` is then the take's
        2-D sketch in viewport pixels.  None for a 2-D performance.
    """

    t: np.ndarray
    screen: np.ndarray
    smooth: np.ndarray
    arc: np.ndarray
    t_offset: float = 0.0
    world: np.ndarray | None = None

    @classmethod
    def from_arrays(cls, t: np.ndarray, xy: np.ndarray, smoothing: float = 1.5, name: str = "performance") -> "TimingPath":
        """Build a timing path, checking the input.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Sample times, seconds, any origin.
        xy : ndarray, shape (n, 2)
            Positions, viewport pixels.
        smoothing : float
            Gaussian smoothing width in samples for arc length (0 = none).
        name : str
            Used in error messages (usually the file name).
        """
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        xy = np.asarray(xy, dtype=np.float64)
        if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] != t.shape[0]:
            raise PerformanceError(f"{name}: expected n times and n x,y positions, got {t.shape} and {xy.shape}")
        if t.shape[0] < 2:
            raise PerformanceError(f"{name}: {t.shape[0]} sample(s); a performance needs at least two")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(xy))):
            raise PerformanceError(f"{name}: NaN or infinite values; every t, x, y must be a finite number")
        dt = np.diff(t)
        if np.any(dt < 0):
            k = int(np.argmax(dt < 0))
            raise PerformanceError(f"{name}: time goes backwards at sample {k + 1} ({t[k]} s then {t[k + 1]} s)")
        if np.any(dt == 0):
            # samples sharing a timestamp: keep the last one of each
            keep = np.concatenate([dt > 0, [True]])
            t, xy = t[keep], xy[keep]
            if t.shape[0] < 2:
                raise PerformanceError(f"{name}: fewer than two distinct sample times")
        if not t[-1] > t[0]:
            raise PerformanceError(f"{name}: all samples have the same time; a performance must last")
        sm = gaussian_rows(xy, smoothing) if smoothing > 0 else xy.copy()
        # keep the ends where the performer put them
        sm[0], sm[-1] = xy[0], xy[-1]
        arc = arc_length(sm)
        if not arc[-1] > 0:
            raise PerformanceError(f"{name}: the pointer never moves; trace the path")
        return cls(t - t[0], xy, sm, arc, float(t[0]))

    @property
    def duration(self) -> float:
        """Seconds from first to last sample."""
        return float(self.t[-1] - self.t[0])

    def dwells(self, radius: float, min_duration: float) -> list[tuple[int, int]]:
        """Spans where the performer held the pointer still.

        A dwell is a run of samples during which the pointer moves less
        than ``radius`` pixels over every ``min_duration`` seconds; it is
        trimmed to the samples within ``radius`` of its median position and
        kept if it still lasts ``min_duration``.

        Returns
        -------
        list of (i0, i1)
            Sample index ranges.
        """
        p = self.smooth
        t = self.t
        n = p.shape[0]
        r2 = radius * radius
        # necessary condition, vectorised: the sample min_duration later is still within the radius
        later = np.minimum(np.searchsorted(t, t + min_duration, side="left"), n - 1)
        ok = (np.sum((p[later] - p) ** 2, axis=1) <= r2) & (t[later] - t >= min_duration)
        # runs of such starts; a run from i_a to i_b is a dwell from i_a to later[i_b]
        if not np.any(ok):
            return []
        edges = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
        starts = np.nonzero(edges == 1)[0]
        ends = np.nonzero(edges == -1)[0] - 1
        out: list[tuple[int, int]] = []
        for a, b in zip(starts, ends):
            j = int(later[b])
            # trim while the run strays more than the radius from its middle
            seg = p[a : j + 1]
            centre = np.median(seg, axis=0)
            inside = np.nonzero(np.sum((seg - centre) ** 2, axis=1) <= r2)[0]
            if inside.size == 0:
                continue
            i0, i1 = int(a + inside[0]), int(a + inside[-1])
            if t[i1] - t[i0] >= min_duration and (not out or i0 > out[-1][1]):
                out.append((i0, i1))
        return out
