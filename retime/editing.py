"""Editing a correspondence by hand: add, remove and move matched points; the rest is recomputed.

Correspondences are numbered ``0 .. k-1`` in order; the same number names
the point on the motion path and on the performance (the studio and the
``--plot`` picture draw those numbers on both).  Every edit pins: an added
or moved pair is kept as it is, and the pairs between pins are matched
again, piece by piece (:func:`retime.correspondence.correspond_pinned`).
Removing a pinned pair unpins it; removing an automatic pair suppresses
it, so the recomputed match leaves a gap there.

Example
-------
>>> ed = CorrespondenceEditor.of_performance(motion, performance)  # doctest: +SKIP
>>> n = ed.add_times(1.25, 2.10)  # animation 1.25 s happens at 2.10 s of the take
>>> ed.move(n, timing=ed.correspondence.pairs[n].timing + 5)
>>> ed.remove(3)
>>> retime_animation(scene, animation, target, performance, correspondence=ed.correspondence, motion=motion)
"""

from __future__ import annotations

import numpy as np

from retime.correspondence import DEFAULT_METHOD, Correspondence, Pair, correspond, feature_gap
from retime.errors import CorrespondenceError
from retime.paths import MotionPath, TimingPath
from retime.performance import SMOOTHING, Performance, timing_path


class CorrespondenceEditor:
    """A correspondence under editing.

    Parameters
    ----------
    motion : MotionPath
    timing : TimingPath
    method : str
        Method used for every recomputation (:data:`retime.correspondence.METHODS`).
    u : float, optional
        Minimum feature separation, pixels.

    Attributes
    ----------
    pins : list of (int, int)
        Pinned (motion sample, timing sample) pairs, sorted.
    """

    def __init__(self, motion: MotionPath, timing: TimingPath, method: str = DEFAULT_METHOD, u: float | None = None):
        self.motion = motion
        self.timing = timing
        self.method = method
        self.u = u if u is not None else feature_gap(motion)
        self.pins: list[tuple[int, int]] = []
        self._suppressed: list[float] = []  # motion arc positions of removed automatic pairs
        self._corr: Correspondence | None = None

    @classmethod
    def of_performance(cls, motion: MotionPath, performance: Performance, method: str = DEFAULT_METHOD,
                       u: float | None = None, *, take3d: str = "auto",
                       smoothing: float = SMOOTHING) -> "CorrespondenceEditor":
        """An editor of a take's match, its timing path made as retiming makes it (:func:`retime.performance.timing_path`).

        Parameters
        ----------
        motion : MotionPath
            The path (or sub-path) the take performs.
        performance : Performance
        method, u
            As for the constructor.
        take3d, smoothing
            :class:`retime.options.RetimeOptions` ``take3d`` and ``smoothing``.
        """
        return cls(motion, timing_path(performance, motion, take3d, smoothing).timing, method, u)

    # ------------------------------------------------------------------ reading
    @property
    def correspondence(self) -> Correspondence:
        """The current correspondence (recomputed after an edit)."""
        if self._corr is None:
            self._corr = self._compute(self.pins)
        return self._corr

    def __len__(self) -> int:
        return len(self.correspondence.pairs)

    def numbered(self) -> list[tuple[int, Pair]]:
        """``(number, pair)`` for every correspondence, in order along both paths."""
        return list(enumerate(self.correspondence.pairs))

    def number_of(self, motion: int | None = None, timing: int | None = None) -> int:
        """The number of the correspondence nearest a motion sample or a timing sample (in arc length)."""
        pairs = self.correspondence.pairs
        if motion is not None:
            d = [abs(self.motion.arc[p.motion] - self.motion.arc[self._motion_index(motion)]) for p in pairs]
        elif timing is not None:
            d = [abs(self.timing.arc[p.timing] - self.timing.arc[self._timing_index(timing)]) for p in pairs]
        else:
            raise CorrespondenceError("number_of: give a motion or a timing sample")
        return int(np.argmin(d))

    def motion_sample_at(self, old_time: float) -> int:
        """The motion-path sample nearest animation time ``old_time`` (s)."""
        t = self.motion.t
        if not (t[0] - 1e-9 <= old_time <= t[-1] + 1e-9):
            raise CorrespondenceError(
                f"animation time {old_time} s is outside the motion path ({t[0]:.4g} .. {t[-1]:.4g} s)"
            )
        return int(np.argmin(np.abs(t - old_time)))

    def timing_sample_at(self, perf_time: float) -> int:
        """The performance sample nearest ``perf_time`` (s from its first sample)."""
        t = self.timing.t
        if not (-1e-9 <= perf_time <= t[-1] + 1e-9):
            raise CorrespondenceError(
                f"performance time {perf_time} s is outside the take (0 .. {t[-1]:.4g} s from its first sample)"
            )
        return int(np.argmin(np.abs(t - perf_time)))

    # ------------------------------------------------------------------ editing
    def add(self, motion: int, timing: int) -> int:
        """Pin motion sample ``motion`` to timing sample ``timing``; returns its number.

        Raises
        ------
        CorrespondenceError
            Out of range, or crossing another pin (pins must keep the order on both paths).
        """
        m, t = self._motion_index(motion), self._timing_index(timing)
        pins = [p for p in self.pins if p[0] != m]
        pins.append((m, t))
        self._apply(pins)
        return self._number_of_pin(m)

    def add_times(self, old_time: float, perf_time: float) -> int:
        """Pin animation time ``old_time`` (s) to performance time ``perf_time`` (s from the take's start)."""
        return self.add(self.motion_sample_at(old_time), self.timing_sample_at(perf_time))

    def remove(self, number: int) -> None:
        """Remove correspondence ``number``: unpin it, or suppress it if it was automatic.

        The two ends of the match cannot be removed (pin them elsewhere with :meth:`move`).
        """
        pairs = self.correspondence.pairs
        self._check_number(number)
        if number == 0 or number == len(pairs) - 1:
            raise CorrespondenceError(
                f"correspondence {number} is an end of the match and cannot be removed; move it instead"
            )
        p = pairs[number]
        if p.pinned:
            self._apply([q for q in self.pins if q[0] != p.motion])
        else:
            self._suppressed.append(float(self.motion.arc[p.motion]))
            self._corr = None

    def move(self, number: int, motion: int | None = None, timing: int | None = None) -> int:
        """Move correspondence ``number`` to new samples (either or both); it becomes pinned.

        Returns
        -------
        int
            Its number after the recomputation.
        """
        self._check_number(number)
        p = self.correspondence.pairs[number]
        m = p.motion if motion is None else self._motion_index(motion)
        t = p.timing if timing is None else self._timing_index(timing)
        pins = [q for q in self.pins if q[0] != p.motion and q[0] != m]
        pins.append((m, t))
        self._apply(pins)
        return self._number_of_pin(m)

    def clear(self) -> None:
        """Drop every pin and suppression."""
        self.pins, self._suppressed, self._corr = [], [], None

    def snapshot(self) -> tuple[tuple[tuple[int, int], ...], tuple[float, ...], Correspondence | None]:
        """The editor's state: (pins, removed automatic pairs as motion arc positions in pixels, the
        correspondence computed from them or None); :meth:`restore` brings it back (undo)."""
        return tuple(self.pins), tuple(self._suppressed), self._corr

    def restore(self, pins, suppressed=(), corr: Correspondence | None = None) -> None:
        """Set the state :meth:`snapshot` gave; ``corr`` None recomputes the correspondence when next read."""
        self.pins = sorted(tuple(p) for p in pins)
        self._suppressed = [float(q) for q in suppressed]
        self._corr = corr

    def recompute(self) -> None:
        """Forget the correspondence so the next read matches again (e.g. after changing :attr:`method`)."""
        self._corr = None

    # ------------------------------------------------------------------ internals
    def _apply(self, pins: list[tuple[int, int]]) -> None:
        corr = self._compute(pins)  # raises before anything changes if the pins conflict
        self.pins = sorted(pins)
        self._corr = corr

    def _compute(self, pins: list[tuple[int, int]]) -> Correspondence:
        corr = correspond(self.method, self.motion, self.timing, self.u, pins=sorted(pins) or None)
        if self._suppressed:
            L = float(self.motion.arc[-1])
            spacing = L / max(len(corr.pairs) - 1, 1)
            inner = corr.pairs[1:-1]
            arcs = np.array([float(self.motion.arc[p.motion]) for p in inner])
            drop: set[int] = set()
            for q in self._suppressed:  # the one automatic pair nearest each removed one
                d = np.where([p.pinned for p in inner], np.inf, np.abs(arcs - q)) if inner else np.zeros(0)
                if d.size and np.min(d) <= 0.5 * spacing:
                    drop.add(int(np.argmin(d)))
            corr.pairs = [corr.pairs[0]] + [p for i, p in enumerate(inner) if i not in drop] + [corr.pairs[-1]]
        return corr

    def _number_of_pin(self, m: int) -> int:
        for i, p in enumerate(self.correspondence.pairs):
            if p.motion == m and p.pinned:
                return i
        raise CorrespondenceError("the pin was lost in recomputation")  # pragma: no cover - a bug

    def _check_number(self, number: int) -> None:
        k = len(self.correspondence.pairs)
        if not (0 <= number < k):
            raise CorrespondenceError(f"no correspondence {number}: they are numbered 0 .. {k - 1}")

    def _motion_index(self, i: int) -> int:
        n = len(self.motion.t)
        if not (0 <= int(i) < n):
            raise CorrespondenceError(f"motion sample {i} is outside the motion path (0 .. {n - 1})")
        return int(i)

    def _timing_index(self, j: int) -> int:
        n = len(self.timing.t)
        if not (0 <= int(j) < n):
            raise CorrespondenceError(f"performance sample {j} is outside the take (0 .. {n - 1})")
        return int(j)
