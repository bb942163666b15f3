"""The settings of one retiming (:class:`RetimeOptions`), a value every front end builds once.

Kept apart from :mod:`retime.retime` so the steps of a retiming
(:mod:`retime.anchors`, :mod:`retime.partial`) can take it without importing
the whole pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from retime.correspondence import DEFAULT_METHOD
from retime.performance import SMOOTHING

@dataclass
class RetimeOptions:
    """Settings of one retiming.

    Attributes
    ----------
    method : str
        Correspondence method, one of :data:`retime.correspondence.METHODS` (default ``"auto"``).
    start : float or None
        New time of the first key, seconds (default: it keeps its time).
    fps : float or None
        Frame rate for ``snap``.
    snap : bool
        Put keys on frames of ``fps`` (order kept; a key that would land on
        its predecessor's frame goes to the next frame).
    feature_gap : float or None
        Minimum feature separation ``u``, pixels (default 3% of the path's
        size on screen).
    dwell_radius : float or None
        How still the pointer must be for a dwell, pixels (default 1.5% of
        the path's size, at least 3 px).
    dwell_min : float
        Shortest dwell, seconds of performance.
    min_key_gap : float
        Least time between successive keys, seconds (a frame when snapping).
    smoothing : float
        Gaussian width, samples, applied to the performance for arc length.
    samples : int
        Uniform motion-path samples (key times are added).
    pins : list of (float, float)
        User correspondences: (old animation time, performance time from its
        first sample), seconds.
    take3d : {"auto", "project", "match3d", "ignore"}
        How a take with depth (``Performance.z``) is used (:mod:`retime.take3d`):
        flattened onto its plane into a sketch (``project``), matched
        against the world path in 3-D (``match3d``), or x, y only as a 2-D
        sketch in pixels (``ignore``); ``auto`` is ``match3d`` when (nearly)
        every sample has a finite z, else 2-D as without depth.
    """

    method: str = DEFAULT_METHOD
    start: float | None = None
    fps: float | None = None
    snap: bool = False
    feature_gap: float | None = None
    dwell_radius: float | None = None
    dwell_min: float = 0.15
    min_key_gap: float = 1e-3
    smoothing: float = SMOOTHING
    samples: int = 4000
    pins: list[tuple[float, float]] = field(default_factory=list)
    take3d: str = "auto"


__all__ = ["RetimeOptions"]
