"""A human performer tracing a path: a simulated take with its exact truth.

:func:`perform` traces a densely sampled path (a scene's motion path on
screen, or any polyline) the way a hand does when it acts out the timing of
an animation, and returns the take (sample times and positions, as a device
would deliver them) together with the *truth*: when the performer actually
passed each key's point.  The model (see ``docs/performer-model.md`` for the
literature) is, in order of construction:

1. **Intended timing.**  The performer means to pass key ``i`` at
   ``key_times[i]`` (seconds).  Between keys, the pen moves along the path
   following the *two-thirds power law* (Lacquaniti, Terzuolo & Viviani
   1983): tangential speed ``v = k (kappa + alpha)^(-1/3)``, ``kappa`` the
   path's curvature and ``alpha`` a small floor that keeps straight parts
   finite (Viviani & Stucchi 1992).  So progress is uniform in the
   *power-law coordinate* ``u(s) = integral (kappa + alpha)^(1/3) ds``.
2. **Submovements.**  Progress ``u`` as a function of intended time is a
   piecewise quintic through the keys: a *minimum-jerk* profile (Flash &
   Hogan 1985) between stops (the start, the end, cusps and reversals,
   holds), passing through the keys in between with continuous velocity
   (monotone slopes, zero acceleration at via points).  A run of equally
   spaced keys gives constant ``du/dt``: the power law holds exactly.
3. **Stops.**  Where the path's direction turns by at least
   ``cusp_angle`` degrees (a cusp or a reversal, at a key or inside a
   segment) the pen stops and *dwells* for a while; a *hold* (two
   successive keys at one point) is a stop that lasts from the first key to
   the second.
4. **Time as performed.**  Intended time becomes clock time through a
   *reaction lag* at the start (the pen sits at the first point), a slow
   multiplicative *tempo drift* (the log of the time scale wanders
   smoothly), the dwells (they add time), and *hesitations* (short,
   smooth slow-downs to near standstill in the middle of segments).
5. **The hand's imperfections**, added to the position on the path:
   *landing* a little beside the start (the pen glides onto it during the
   lag), *hooks and overshoot* at stops that turn (the pen runs a little
   past the turning point and curls back) and past the end, *physiological tremor* (narrow-band noise
   at 8-12 Hz), a slow *lateral wobble* (perpendicular to the path, fading
   out at stops), and the device's *sample-time jitter* around ``rate`` Hz.

Truth
-----
``PerformedTake.truth[i]`` is the time (same clock as ``PerformedTake.t``)
at which the performer's progress along the path reached key ``i``'s point,
tremor, wobble and hooks aside:

* an ordinary key: the moment the pen passes the key's point;
* a key at a cusp or reversal (a dwell, with its hook): the middle of the
  dwell, which is also the pen's turning point (the tip of the hook);
* a hold (keys ``i`` and ``i + 1`` at one point): ``truth[i]`` is when the
  pen arrives there (its progress comes to rest), ``truth[i + 1]`` when it
  leaves;
* the first key: when the pen leaves the start (after the reaction lag);
  if the animation starts with a hold, the take's first sample (the pen is
  already at rest there; nothing shows when the performer "began");
* the last key: when the pen arrives at the end (a rest of ``end_rest``
  seconds follows); if the animation ends with a hold, that hold's first
  key is the arrival and the last key is the take's last sample.

A retimer that maps every key to these times is perfect.

Everything is seeded: the same arguments give the same take, bit for bit.
Pure numpy/scipy: no device, window or camera code.

The model is in three modules: :mod:`capture.performer.params` (the
performer's parameters, the presets, the take), :mod:`capture.performer.path`
(the path's geometry, its stops and the intended timing through the keys) and
:mod:`capture.performer.trace` (:func:`perform`: steps 3 to 5 and the take).
"""

from capture.performer.params import (
    CAREFUL,
    MOUSE,
    ONSET_FRACTION,
    PRESETS,
    SLOPPY,
    PerformedTake,
    PerformerError,
    PerformerParams,
    noiseless,
    preset,
)
from capture.performer.path import find_stops, natural_times
from capture.performer.trace import perform

__all__ = [
    "PerformerParams",
    "PerformedTake",
    "PerformerError",
    "CAREFUL",
    "MOUSE",
    "SLOPPY",
    "PRESETS",
    "preset",
    "perform",
    "noiseless",
    "natural_times",
    "find_stops",
    "ONSET_FRACTION",
]
