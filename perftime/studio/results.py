"""What a studio state can hold besides a matched take: a timing made from taps."""

from __future__ import annotations

from dataclasses import dataclass

from retime.scene import Animation, Channel, Scene
from retime.taps import TapTiming
from retime.warp import TimeWarp


@dataclass
class TappedResult:
    """The target's keys moved onto taps (:func:`retime.taps.tap_timing`, :func:`retime.retime.apply_warp`).

    Attributes
    ----------
    scene, animation, channels
        The retimed scene, its animation, the target's retimed channels (as a retiming's).
    warp : TimeWarp
        Original time to new time, seconds.
    keys : list of KeyChange
        Every key's old and new time.
    deviation : dict
        Measured spatial deviation (``max_pixels`` ...), as a retiming reports it.
    notes : list of str
    tap : TapTiming
        The taps (seconds, shifted so the first lands on the first key) and what they time.
    """

    scene: Scene
    animation: Animation
    channels: list[Channel]
    warp: TimeWarp
    keys: list
    deviation: dict
    notes: list[str]
    tap: TapTiming
