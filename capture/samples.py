"""The one sample record shared by every device.

Fields of :data:`SAMPLE_DTYPE` (one record per sample):

``t`` : float64
    Host time in seconds, monotonic clock, one origin per recording.
``device_t`` : float64
    The device's own timestamp in seconds, NaN where it has none.
``x``, ``y``, ``z`` : float64
    Position in the units the stream's info states (pixels, millimetres,
    metres, device counts).  ``z`` is NaN for 2D devices.
``pressure`` : float32
    Normalised 0..1, NaN where the device has no pressure sensor.
``tilt_x``, ``tilt_y`` : float32
    Pen tilt in degrees, NaN where unknown.
``buttons`` : uint32
    Button bitmask (bit 0 = primary / tip or left button).
``flags`` : uint16
    Bitwise OR of ``FLAG_*`` (bits 0-3 and 8-9 are assigned; the others are
    reserved).
"""

from __future__ import annotations

import numpy as np

SAMPLE_DTYPE = np.dtype(
    [
        ("t", "<f8"),
        ("device_t", "<f8"),
        ("x", "<f8"),
        ("y", "<f8"),
        ("z", "<f8"),
        ("pressure", "<f4"),
        ("tilt_x", "<f4"),
        ("tilt_y", "<f4"),
        ("buttons", "<u4"),
        ("flags", "<u2"),
    ]
)

FLAG_IN_RANGE = 1 << 0  #: the pen / marker is detected
FLAG_CONTACT = 1 << 1  #: pen tip touching, mouse button down
FLAG_ERASER = 1 << 2  #: eraser end of the pen
FLAG_VALID = 1 << 3  #: the position fields hold a real measurement
FLAG_FOUND = 1 << 8  #: a tracked marker was found (again, or for the first time) in this sample
FLAG_LOST = 1 << 9  #: a tracked marker was lost in this sample (the first one without it)


def empty_samples(n: int = 0) -> np.ndarray:
    """Return ``n`` samples with every optional field set to "unknown".

    Parameters
    ----------
    n : int
        Number of records.

    Returns
    -------
    numpy.ndarray
        Structured array of shape ``(n,)`` and dtype :data:`SAMPLE_DTYPE`;
        floats NaN, ``buttons`` 0 and ``flags`` 0.
    """
    out = np.zeros(n, dtype=SAMPLE_DTYPE)
    for name in ("t", "device_t", "x", "y", "z", "pressure", "tilt_x", "tilt_y"):
        out[name] = np.nan
    return out


def make_samples(
    t: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray | None = None,
    pressure: np.ndarray | None = None,
    *,
    buttons: np.ndarray | int = 0,
    flags: np.ndarray | int = FLAG_VALID | FLAG_IN_RANGE,
) -> np.ndarray:
    """Build a sample array from columns.

    Parameters
    ----------
    t, x, y : array_like, shape (n,)
        Time in seconds and position.
    z, pressure : array_like, shape (n,), optional
        Depth and normalised pressure; NaN when omitted.
    buttons, flags : int or array_like of shape (n,)
        Button bitmask and ``FLAG_*`` bits.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, dtype :data:`SAMPLE_DTYPE`.
    """
    t = np.asarray(t, dtype=np.float64)
    out = empty_samples(t.shape[0])
    out["t"] = t
    out["x"] = x
    out["y"] = y
    if z is not None:
        out["z"] = z
    if pressure is not None:
        out["pressure"] = pressure
    out["buttons"] = buttons
    out["flags"] = flags
    return out


def performance_span(samples: np.ndarray) -> np.ndarray:
    """The samples a performance is made of.

    Parameters
    ----------
    samples : numpy.ndarray
        Shape ``(n,)``, dtype :data:`SAMPLE_DTYPE`.

    Returns
    -------
    numpy.ndarray
        The valid samples (``FLAG_VALID``); when the device reports pressure
        and contact, only those from the first to the last sample in contact.
    """
    s = samples[(samples["flags"] & FLAG_VALID) != 0]
    c = np.nonzero((s["flags"] & FLAG_CONTACT) != 0)[0]
    if c.size >= 2 and "pressure" in s.dtype.names and np.any(np.isfinite(s["pressure"])):
        s = s[c[0] : c[-1] + 1]
    return s
