"""A description of a sample stream's source.

:class:`DeviceInfo` travels with every stream and is written into every
recording's header, so a recording says what produced it and in what units.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from capture.errors import CaptureError

#: units a stream's ``x``, ``y``, ``z`` may be in
UNITS = ("pixels", "mm", "metres", "counts")


@dataclass(frozen=True)
class Capabilities:
    """What a device's samples can say, for a front end to ask instead of switching on scheme names.

    Parameters
    ----------
    contact : bool
        ``FLAG_CONTACT`` marks the pen on the surface (or the button held) and the
        performer controls it: a take can be the span of one contact.
    hover : bool
        Positions also arrive while not in contact (``FLAG_IN_RANGE`` without
        ``FLAG_CONTACT``): a cursor can follow the pen before it touches.
    pressure : bool
        ``pressure`` carries a measurement (0..1).
    tilt : bool
        ``tilt_x``, ``tilt_y`` carry a measurement (degrees).
    buttons : bool
        ``buttons`` carries barrel, mouse or device buttons.
    three_d : bool
        ``z`` carries a depth (the stream's :attr:`DeviceInfo.dims` is 3).
    scene_pixels : bool
        ``x``, ``y`` are already in the pixels of the path being performed (a
        simulated pen on a given path, a replayed take): a front end uses them as
        given instead of fitting the device's range onto its view.
    """

    contact: bool = False
    hover: bool = False
    pressure: bool = False
    tilt: bool = False
    buttons: bool = False
    three_d: bool = False
    scene_pixels: bool = False

    def names(self) -> list[str]:
        """The capabilities present, in field order (e.g. ``["contact", "hover", "pressure"]``)."""
        return [k for k, v in asdict(self).items() if v]


@dataclass(frozen=True)
class DeviceInfo:
    """What produced a sample stream.

    Parameters
    ----------
    scheme : str
        URL scheme of the driver (``"mouse"``, ``"sim"``, ``"replay"``...).
    name : str
        Human-readable device name.
    url : str
        The URL the device was opened with (enough to open it again).
    units : str
        Unit of ``x``, ``y`` and ``z``: one of :data:`UNITS`.
    dims : int
        2 for planar devices (``z`` is NaN), 3 for spatial ones.
    ranges : dict of str to (float, float)
        Inclusive value range per sample field that has one, e.g.
        ``{"x": (0, 799), "y": (0, 599), "pressure": (0, 1)}``; in
        :attr:`units` for positions.
    nominal_rate : float or None
        Samples per second the device is meant to deliver; None when it
        reports only on change (a mouse) and has no fixed rate.
    timestamp_resolution : float or None
        Resolution of the sample times in seconds, None when unknown.
    timestamp_source : str
        Where ``t`` comes from: ``"device"`` (device clock mapped onto the
        host clock), ``"host"`` (host clock at the transport), ``"poll"``
        (host clock when the queue was polled: late by up to one poll
        interval), ``"schedule"`` (simulated or replayed schedule).
    vendor_id, product_id : int or None
        USB-style ids where the device has any.
    has_pressure, has_tilt, has_device_clock : bool
        Which optional fields carry measurements.
    extra : dict
        Driver-specific facts (JSON-serialisable).
    """

    scheme: str
    name: str
    url: str = ""
    units: str = "pixels"
    dims: int = 2
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    nominal_rate: float | None = None
    timestamp_resolution: float | None = None
    timestamp_source: str = "host"
    vendor_id: int | None = None
    product_id: int | None = None
    has_pressure: bool = False
    has_tilt: bool = False
    has_device_clock: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.units not in UNITS:
            raise CaptureError(f"DeviceInfo.units: {self.units!r} is not one of {', '.join(UNITS)}")
        if self.dims not in (2, 3):
            raise CaptureError(f"DeviceInfo.dims: expected 2 or 3, got {self.dims!r}")
        if self.nominal_rate is not None and not (math.isfinite(self.nominal_rate) and self.nominal_rate > 0):
            raise CaptureError(f"DeviceInfo.nominal_rate: expected a positive rate in Hz or None, got {self.nominal_rate!r}")
        for key, rng in self.ranges.items():
            if len(rng) != 2 or not rng[0] <= rng[1]:
                raise CaptureError(f"DeviceInfo.ranges[{key!r}]: expected (low, high) with low <= high, got {rng!r}")

    @property
    def nominal_interval(self) -> float | None:
        """Seconds between samples at the nominal rate, None without one."""
        return None if self.nominal_rate is None else 1.0 / self.nominal_rate

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (ranges as 2-lists)."""
        d = asdict(self)
        d["ranges"] = {k: [float(v[0]), float(v[1])] for k, v in self.ranges.items()}
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "DeviceInfo":
        """Rebuild from :meth:`to_dict` output; unknown keys go to ``extra``.

        Raises
        ------
        CaptureError
            ``d`` lacks ``scheme`` or ``name`` or holds invalid values.
        """
        if not isinstance(d, dict) or "scheme" not in d or "name" not in d:
            raise CaptureError(f"device info: expected a mapping with 'scheme' and 'name', got {d!r:.200}")
        known = set(cls.__dataclass_fields__)
        kw = {k: v for k, v in d.items() if k in known}
        extra = dict(kw.get("extra") or {})
        extra.update({k: v for k, v in d.items() if k not in known})
        kw["extra"] = extra
        kw["ranges"] = {k: (float(v[0]), float(v[1])) for k, v in (kw.get("ranges") or {}).items()}
        try:
            return cls(**kw)
        except TypeError as exc:
            raise CaptureError(f"device info: {exc}") from None
