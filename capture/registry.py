"""Open any device by URL, in the manner of pyserial's ``serial_for_url``.

Built-in schemes live one per package, each device in ``capture/<scheme>/device.py``
(:mod:`capture.hid.device`, :mod:`capture.serial.device`...), and are
imported only when used (so ``sim:`` never imports pygame).  Third-party
packages add schemes through the entry-point group ``perftime.schemes``::

    [project.entry-points."perftime.schemes"]
    mytablet = "mypackage.driver:MyTabletDevice"

The entry-point name is the scheme; the object is a :class:`~capture.device.Device`
subclass.  :func:`register_scheme` registers one at run time.

perftime's own ``replay:`` scheme comes through that group too (its
``pyproject.toml`` registers ``replay = "replay.device:ReplayDevice"``): the
``replay`` package sits above ``capture`` and ``capture`` names nothing above
itself.  So an uninstalled source tree has no ``replay:``; the unknown-scheme
error then says that perftime's entry points are missing and how to install
them.
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any

from capture.clock import HostClock
from capture.device import URL_GRAMMAR, Device, split_url
from capture.errors import CaptureError, DeviceURLError

ENTRY_POINT_GROUP = "perftime.schemes"

#: the distribution whose own schemes (``replay:``) come through :data:`ENTRY_POINT_GROUP`
DISTRIBUTION = "perftime"

#: built-in schemes: name -> "module:Class"
BUILTIN_SCHEMES: dict[str, str] = {
    "mouse": "capture.mouse.device:MouseDevice",
    "sim": "capture.sim.device:SimDevice",
    "hid": "capture.hid.device:HidTabletDevice",
    "wand": "capture.wand.device:WandDevice",
    "serial": "capture.serial.device:SerialDevice",
}

_runtime: dict[str, str | type[Device]] = {}


def register_scheme(name: str, target: str | type[Device]) -> None:
    """Register a scheme at run time.

    Parameters
    ----------
    name : str
        Scheme name (letters, digits, ``+-.``; case-insensitive).
    target : str or Device subclass
        The class, or ``"module:Class"`` to import on first use.
    """
    key = name.lower()
    if not key or not (key[0].isalpha() and all(c.isalnum() or c in "+-." for c in key)):
        raise DeviceURLError(f"register_scheme: {name!r} is not a URL scheme name (letter, then letters/digits/+-.)")
    _runtime[key] = target


def unregister_scheme(name: str) -> None:
    """Remove a scheme registered with :func:`register_scheme` (no error if absent)."""
    _runtime.pop(name.lower(), None)


def _entry_points() -> dict[str, metadata.EntryPoint]:
    try:
        eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception:  # a broken installed distribution must not break capture
        return {}
    return {ep.name.lower(): ep for ep in eps}


def _missing_group_hint() -> str:
    """``""``, or why perftime's own schemes (``replay:``) are unknown: its entry points are not installed."""
    try:
        dist = metadata.distribution(DISTRIBUTION)
        if any(ep.group == ENTRY_POINT_GROUP for ep in dist.entry_points):
            return ""
    except metadata.PackageNotFoundError:
        pass
    return (
        f"; the entry-point group {ENTRY_POINT_GROUP!r} lacks perftime's own schemes (replay: among them): "
        "perftime is not installed, run 'python -m pip install -e .' in its source tree"
    )


def known_schemes() -> dict[str, str]:
    """Every known scheme and where it comes from (``builtin``, ``runtime`` or the entry point's value)."""
    out = {k: "builtin" for k in BUILTIN_SCHEMES}
    for k, ep in _entry_points().items():
        out.setdefault(k, f"entry point {ep.value}")
    for k in _runtime:
        out[k] = "runtime"
    return dict(sorted(out.items()))


def _load(name: str, target: Any, origin: str) -> type[Device]:
    if isinstance(target, str):
        mod, _, attr = target.partition(":")
        try:
            obj: Any = importlib.import_module(mod)
            for part in attr.split(".") if attr else ():
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as exc:
            raise CaptureError(f"scheme {name}: cannot load {target!r} ({origin}): {exc}") from None
    elif isinstance(target, metadata.EntryPoint):
        try:
            obj = target.load()
        except Exception as exc:
            raise CaptureError(f"scheme {name}: entry point {target.value!r} fails to load: {exc}") from None
    else:
        obj = target
    if not (isinstance(obj, type) and issubclass(obj, Device)):
        raise CaptureError(f"scheme {name}: {target!r} ({origin}) is not a capture.device.Device subclass")
    return obj


def scheme_class(name: str) -> type[Device]:
    """The Device class serving scheme ``name``.

    Raises
    ------
    DeviceURLError
        Unknown scheme; the message lists the known ones.
    CaptureError
        The scheme is known but its module fails to import.
    """
    key = name.lower()
    if key in _runtime:
        return _load(key, _runtime[key], "registered at run time")
    if key in BUILTIN_SCHEMES:
        return _load(key, BUILTIN_SCHEMES[key], "built in")
    eps = _entry_points()
    if key in eps:
        return _load(key, eps[key], f"entry point group {ENTRY_POINT_GROUP}")
    raise DeviceURLError(f"unknown device scheme {name!r}{_missing_group_hint()}")


def describe_schemes() -> str:
    """Every known scheme with its location and options, as indented text."""
    lines = []
    for key, origin in known_schemes().items():
        try:
            cls = scheme_class(key)
        except CaptureError as exc:
            lines.append(f"  {key}:  (unavailable: {exc})")
            continue
        src = "" if origin == "builtin" else f"  [{origin}]"
        lines.append(f"  {key}:  {cls.summary}{src}")
        lines.append(f"    location: {cls.location_help}")
        lines.append(cls.option_text())
    return "\n".join(lines)


def open_device(url: str, *, clock: HostClock | None = None, do_open: bool = True) -> Device:
    """Open the device a URL names.

    Parameters
    ----------
    url : str
        ``SCHEME:[//LOCATION][/PATH][?OPTION=VALUE[&OPTION=VALUE...]]``,
        e.g. ``"mouse:"``, ``"sim://figure8?rate=200&seed=1"``,
        ``"replay://take.perf?speed=0.5"``.
    clock : HostClock, optional
        The recording's shared clock; a new one when omitted.
    do_open : bool
        Open the device before returning it (default); False returns it
        configured but closed.

    Returns
    -------
    Device

    Raises
    ------
    DeviceURLError
        Malformed URL, unknown scheme, unknown or bad option; the message
        quotes the grammar and names the known schemes (in one line) or
        lists the scheme's options.
    CaptureError
        The device cannot be opened.
    """
    parsed = split_url(url)
    try:
        cls = scheme_class(parsed.scheme)
    except DeviceURLError:
        raise DeviceURLError(
            f"{url!r}: unknown device scheme {parsed.scheme!r}; known schemes: "
            f"{', '.join(s + ':' for s in known_schemes())} (a device URL reads {URL_GRAMMAR}; "
            f"see 'perftime devices' for every scheme's options){_missing_group_hint()}"
        ) from None
    dev = cls.from_url(parsed, clock=clock)
    if do_open:
        dev.open()
    return dev
