"""Devices describe their capabilities; every registered scheme opens simulated; the studio asks, not the scheme name."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from _devices import read_until  # noqa: E402

from capture.device import Device  # noqa: E402
from capture.info import Capabilities, DeviceInfo  # noqa: E402
from capture.registry import known_schemes, open_device, register_scheme, scheme_class, unregister_scheme  # noqa: E402
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples  # noqa: E402

#: what each scheme's simulation is, as its driver documents it
EXPECTED = {
    "hid": {"contact", "hover", "pressure", "tilt", "buttons"},  # the XP-Pen Deco L descriptor
    "mouse": {"contact", "hover", "buttons"},
    "replay": {"hover", "scene_pixels"},  # the bundled bounce performance: t, x, y only
    "serial": {"contact", "hover", "pressure", "buttons"},  # the emulated ISDV4, no tilt
    "sim": {"contact", "pressure", "scene_pixels"},
    "wand": set(),
}


@pytest.mark.parametrize("scheme", sorted(known_schemes()))
def test_every_registered_scheme_opens_simulated_and_describes_itself(scheme):
    cls = scheme_class(scheme)
    with cls.simulated() as url:
        assert url is not None, f"{scheme}: no simulated URL"
        with open_device(url) as dev:
            caps = dev.capabilities
            info = dev.info
            assert isinstance(caps, Capabilities)
            assert (caps.pressure, caps.tilt, caps.three_d) == (info.has_pressure, info.has_tilt, info.dims == 3)
            s = read_until(dev, 200, timeout=3.0)
    if scheme in EXPECTED:
        assert set(caps.names()) == EXPECTED[scheme]
    # what the samples hold never goes beyond what the device said
    valid = (s["flags"] & FLAG_VALID) != 0
    contact = (s["flags"] & FLAG_CONTACT) != 0
    if np.any(contact):
        assert caps.contact
    if np.any(valid & ((s["flags"] & FLAG_IN_RANGE) != 0) & ~contact):
        assert caps.hover or not caps.contact  # a device without contact has nothing to hover above
    if np.any((s["buttons"][valid] & np.uint32(0xFFFFFFFE)) != 0):  # bit 0 is the tip on pens
        assert caps.buttons
    if not caps.pressure:
        assert not np.any(np.nan_to_num(s["pressure"][valid]) > 0)
    if not caps.three_d:
        assert not np.any(np.isfinite(s["z"][valid]))


def test_default_capabilities_trust_the_info():
    class Bare(Device):
        scheme = "bare"

        def _open(self):
            return DeviceInfo(scheme="bare", name="bare", dims=3, has_pressure=True)

        def _read(self):
            return empty_samples(0)

    with Bare() as dev:
        assert dev.capabilities == Capabilities(pressure=True, three_d=True)
    with Bare.simulated() as url:
        assert url is None


class _ContactPen(Device):
    """A pen whose name the studio has never heard of: contact without pressure, in its own pixels."""

    scheme = "oddpen"

    def _open(self):
        return DeviceInfo(scheme="oddpen", name="odd pen", units="pixels", ranges={"x": (0.0, 99.0), "y": (0.0, 49.0)})

    def _read(self):
        return empty_samples(0)

    def _capabilities(self, info):
        return Capabilities(contact=True, hover=True)


class _PathPen(_ContactPen):
    scheme = "pathpen"

    def _capabilities(self, info):
        return Capabilities(contact=False, scene_pixels=True)


def test_studio_input_asks_the_device_not_its_scheme():
    from capture.clock import HostClock
    from perftime.studio.inputs import DeviceInput

    register_scheme("oddpen", _ContactPen)
    register_scheme("pathpen", _PathPen)
    try:
        odd = DeviceInput("oddpen:", (800, 600), HostClock())
        assert odd.has_contact and not odd.three_d
        assert odd.capabilities == Capabilities(contact=True, hover=True)
        assert odd.scale == pytest.approx(min(0.8 * 800 / 99.0, 0.8 * 600 / 49.0))  # its range fitted onto the view
        odd.close()
        path = DeviceInput("pathpen:", (800, 600), HostClock())
        assert not path.has_contact  # Space starts and stops its takes
        assert path.scale == 1.0 and path.mapping["how"] == "as given (viewport pixels)"
        path.close()
    finally:
        unregister_scheme("oddpen")
        unregister_scheme("pathpen")
