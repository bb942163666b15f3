"""The performer's parameters, its two presets and the simulated take (see :mod:`capture.performer`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from capture.errors import CaptureError

#: movement onset / offset convention of the motor-control literature: speed at 5 % of the peak
ONSET_FRACTION = 0.05


class PerformerError(CaptureError, ValueError):
    """Arguments :func:`perform` cannot trace (shapes, order, values)."""


@dataclass(frozen=True)
class PerformerParams:
    """How a performer traces a path.

    Distances are in the units of the path (pixels for a path on screen),
    times in seconds, frequencies in hertz.  "Spread" parameters are the
    standard deviation of the natural log of a per-event factor (0 = every
    event the same; 0.3 = about ±30 %).

    Attributes
    ----------
    lag : float
        Reaction lag, s: how long the pen sits at the start before moving.
    lag_spread : float
        Log-spread of ``lag`` between takes.
    end_rest : float
        How long the pen rests on the last point after arriving, s (not
        when the animation ends with a hold: the hold is the rest).
    tempo_drift : float
        Standard deviation of the log time scale, dimensionless: 0.05 means
        the performer runs about 5 % fast or slow at times.
    tempo_period : float
        Time scale of the tempo's wander, s of intended time: the log time
        scale is white noise through a Gaussian low-pass of standard
        deviation ``1 / tempo_period`` Hz.
    dwell : float
        Mean dwell at a cusp or reversal, s.
    dwell_spread : float
        Log-spread of each dwell.
    cusp_angle : float
        Least turn of the path's direction, degrees, that makes a cusp (a
        stop with a dwell).  180 is a reversal.
    cusp_window : float
        Arc length over which the turn is measured on each side, as a
        fraction of the path's bounding-box diagonal.
    overshoot : float
        How far the pen runs past a turning point along its incoming
        direction, path units.
    hook : float
        Sideways size of the curl back at a turning point, path units.
    hook_time : float
        How long before and after a dwell the hook builds up and fades, s.
    hesitation_rate : float
        Hesitations per second of moving segment (Poisson).
    hesitation : float
        Median time a hesitation adds, s (the pen slows almost to a stop).
    hesitation_spread : float
        Log-spread of each hesitation's added time.
    hesitation_width : float
        Intended-time width of a hesitation, s (shorter = closer to a full stop).
    tremor : float
        RMS of the tremor per axis, path units.
    tremor_band : tuple of float
        Range of the tremor's centre frequency, Hz (drawn per take).
    tremor_bandwidth : float
        Standard deviation of the tremor's spectral peak, Hz.
    wobble : float
        RMS of the slow lateral wobble, path units.
    wobble_frequency : float
        Bandwidth of the wobble (Gaussian low-pass standard deviation), Hz.
    wobble_taper : float
        Arc length over which the wobble fades out towards a stop, as a
        fraction of the path's bounding-box diagonal.
    time_jitter : float
        Standard deviation of each sample interval, as a fraction of the
        nominal interval ``1 / rate``.
    straight_radius : float
        Radius of curvature, as a multiple of the path's bounding-box
        diagonal, at which the power law's floor ``alpha`` equals the
        curvature (``alpha = 1 / (straight_radius * size)``).
    landing : float
        How far from the first point the pen lands, path units: it glides
        onto the start (minimum jerk) over the first half of the lag and sits
        still for the second half.
    end_overshoot : float
        How far the pen runs on past the last point, path units, along its
        final direction, settling back within the end rest (not after a
        final hold).
    quantum : float
        Position resolution of the device, path units (0 = exact; 1 = the
        whole pixels a mouse reports).
    event_driven : bool
        The device reports only when its (rounded) position changes, as a
        mouse does: a still pen leaves no samples until it moves again
        (the first and the last sample, the press and the release, are
        kept).  False: a sample every interval, as a tablet streams.
    """

    lag: float = 0.15
    lag_spread: float = 0.2
    end_rest: float = 0.25
    tempo_drift: float = 0.03
    tempo_period: float = 3.0
    dwell: float = 0.05
    dwell_spread: float = 0.25
    cusp_angle: float = 100.0
    cusp_window: float = 0.01
    overshoot: float = 0.8
    hook: float = 0.4
    hook_time: float = 0.05
    hesitation_rate: float = 0.05
    hesitation: float = 0.06
    hesitation_spread: float = 0.3
    hesitation_width: float = 0.06
    tremor: float = 0.12
    tremor_band: tuple[float, float] = (8.0, 12.0)
    tremor_bandwidth: float = 0.8
    wobble: float = 0.6
    wobble_frequency: float = 0.8
    wobble_taper: float = 0.02
    time_jitter: float = 0.02
    straight_radius: float = 2.0
    landing: float = 0.5
    end_overshoot: float = 0.5
    quantum: float = 0.0
    event_driven: bool = False

    def __post_init__(self) -> None:
        for name in ("lag", "end_rest", "tempo_drift", "dwell", "overshoot", "hook", "hook_time",
                     "hesitation_rate", "hesitation", "tremor", "wobble", "time_jitter", "quantum", "landing", "end_overshoot",
                     "lag_spread", "dwell_spread", "hesitation_spread", "tremor_bandwidth", "wobble_taper"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise PerformerError(f"PerformerParams.{name}={v!r}: expected a finite number >= 0")
        for name in ("tempo_period", "hesitation_width", "wobble_frequency", "straight_radius", "cusp_window"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise PerformerError(f"PerformerParams.{name}={v!r}: expected a finite number > 0")
        if not 0 < self.cusp_angle <= 180:
            raise PerformerError(f"PerformerParams.cusp_angle={self.cusp_angle!r}: expected degrees in (0, 180]")
        lo, hi = self.tremor_band
        if not 0 < lo <= hi:
            raise PerformerError(f"PerformerParams.tremor_band={self.tremor_band!r}: expected (low, high) Hz, 0 < low <= high")
        if not isinstance(self.event_driven, (bool, np.bool_)):
            raise PerformerError(f"PerformerParams.event_driven={self.event_driven!r}: expected True or False")
        if self.time_jitter >= 0.5:
            raise PerformerError(f"PerformerParams.time_jitter={self.time_jitter!r}: expected < 0.5 (a fraction of the interval)")


#: a performer taking care: small everything (a steady hand on a tablet)
CAREFUL = PerformerParams()

#: a quick, loose performer, still genuinely tracing the path in the right view
SLOPPY = PerformerParams(
    lag=0.35,
    lag_spread=0.3,
    end_rest=0.4,
    tempo_drift=0.10,
    tempo_period=2.0,
    dwell=0.12,
    dwell_spread=0.4,
    overshoot=3.0,
    hook=1.5,
    hook_time=0.08,
    hesitation_rate=0.25,
    hesitation=0.15,
    hesitation_width=0.08,
    tremor=0.5,
    tremor_bandwidth=1.2,
    wobble=2.5,
    wobble_frequency=1.2,
    time_jitter=0.12,
    landing=3.0,
    end_overshoot=3.0,
)

#: a careful hand on a mouse: whole pixels, reported only when they change, at a USB mouse's 125 Hz (the sim
#: device and the benchmarks pass the rate); no tremor and no landing glide (a mouse on a desk stays where it
#: is put until the hand moves it)
MOUSE = PerformerParams(tremor=0.0, landing=0.0, quantum=1.0, event_driven=True)

PRESETS: dict[str, PerformerParams] = {"careful": CAREFUL, "sloppy": SLOPPY, "mouse": MOUSE}


def preset(name: str) -> PerformerParams:
    """The preset called ``name`` (``"careful"``, ``"sloppy"`` or ``"mouse"``).

    Raises
    ------
    PerformerError
        Unknown name; the message lists the presets.
    """
    try:
        return PRESETS[str(name).lower()]
    except KeyError:
        raise PerformerError(f"unknown performer preset {name!r}; expected one of {', '.join(PRESETS)}") from None


def noiseless(params: PerformerParams) -> PerformerParams:
    """``params`` without tremor, wobble, hooks, overshoot, landing offset, quantisation (and its event-driven
    reports) or sample-time jitter.

    Timing (lag, drift, dwells, hesitations, power law, minimum jerk) is
    kept: a jitter-free take of the same performer.
    """
    return replace(params, tremor=0.0, wobble=0.0, overshoot=0.0, hook=0.0, time_jitter=0.0, quantum=0.0,
                   event_driven=False, landing=0.0, end_overshoot=0.0)


@dataclass
class PerformedTake:
    """A simulated take and what the performer really did.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times, s, strictly increasing, on the take's own clock
        (``t[0]`` is the ``origin`` given to :func:`perform`).
    xy : ndarray, shape (n, d)
        Pen positions, path units (``d`` = 2 or 3, as the path).
    truth : ndarray, shape (k,)
        When the performer passed each key's point, s, same clock as ``t``
        (defined in the module docstring).
    clean : ndarray, shape (n, d)
        The position on the path at each sample (no tremor, wobble, hook).
    progress : ndarray, shape (n,)
        Arc length along the path at each sample, path units.
    key_arc : ndarray, shape (k,)
        Arc length of each key's point along the path, path units.
    dwells : ndarray, shape (c, 2)
        Clock-time spans, s, of the dwells at cusps and reversals.
    dwell_keys : ndarray of int, shape (c,)
        For each dwell, the key it is at, or -1 (a cusp inside a segment).
    holds : ndarray, shape (h, 2)
        Clock-time spans, s, of the holds (arrival, departure), the
        start's and end's rests included.
    hesitations : ndarray, shape (q, 2)
        Clock-time spans, s, over which each hesitation slows the pen.
    hesitation_time : ndarray, shape (q,)
        Time each hesitation adds to the take, s.
    hooked : ndarray of bool, shape (c,)
        Whether each dwell has a hook or overshoot.
    onset_truth : ndarray, shape (k,)
        For keys where the pen starts or stops moving (``start``, ``end``,
        ``arrive``, ``leave``): when its speed along the path crosses
        :data:`ONSET_FRACTION` of the peak speed of the submovement that
        leaves or reaches the key (the usual movement onset / offset of
        motor-control studies), s, same clock as ``t``; NaN for other
        keys.  A minimum-jerk stop creeps over its last fraction of a
        pixel, so this observable moment comes a little before ``truth``
        on arrival and after it on departure.
    key_kind : ndarray of str, shape (k,)
        What the pen does at each key: ``"start"`` (leaves the start),
        ``"end"`` (reaches the end), ``"arrive"`` / ``"leave"`` (a hold's
        first / last key), ``"rest-start"`` / ``"rest-end"`` (the first key
        of an animation that starts with a hold, the last of one that ends
        with a hold: the take's first / last sample), ``"turn"`` (a cusp or
        reversal: dwell and hook),
        ``"pass"`` (moves through it), ``"hold"`` (a key inside a hold of
        three or more keys at one point: its intended time, as performed).
    tremor_frequency : float
        Centre of the tremor band drawn for this take, Hz.
    lag : float
        The reaction lag of this take, s.
    params : PerformerParams
    seed : int
    rate : float
        Nominal sample rate, Hz.
    """

    t: np.ndarray
    xy: np.ndarray
    truth: np.ndarray
    clean: np.ndarray
    progress: np.ndarray
    key_arc: np.ndarray
    dwells: np.ndarray
    dwell_keys: np.ndarray
    holds: np.ndarray
    hesitations: np.ndarray
    hesitation_time: np.ndarray
    hooked: np.ndarray
    onset_truth: np.ndarray
    key_kind: np.ndarray
    tremor_frequency: float
    lag: float
    params: PerformerParams
    seed: int
    rate: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Seconds from the first sample to the last."""
        return float(self.t[-1] - self.t[0])

