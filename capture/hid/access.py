"""Access to hidapi: the right ``hid`` module, and what to do when a tablet cannot be opened.

Nothing here opens a device; :mod:`capture.hid.device` calls :func:`load_hidapi`
and quotes :func:`access_advice` in its errors.
"""

from __future__ import annotations

import glob
import os
import sys
from typing import Any

from capture.hid.errors import HidAccessError

UDEV_RULE = (
    "# /etc/udev/rules.d/70-perftime-tablets.rules\n"
    '# let the logged-in user read pen tablets through hidraw (add a line per vendor id)\n'
    'KERNEL=="hidraw*", ATTRS{idVendor}=="056a", TAG+="uaccess"   # Wacom\n'
    'KERNEL=="hidraw*", ATTRS{idVendor}=="256c", TAG+="uaccess"   # Huion, Gaomon\n'
    'KERNEL=="hidraw*", ATTRS{idVendor}=="28bd", TAG+="uaccess"   # XP-Pen\n'
    'KERNEL=="hidraw*", ATTRS{idVendor}=="2feb", TAG+="uaccess"   # Veikk\n'
    "then: sudo udevadm control --reload-rules && sudo udevadm trigger, and unplug/replug the tablet"
)

WRONG_HID_PACKAGE = (
    "the Python module 'hid' at {path} is the PyPI package 'hid' (a ctypes wrapper), not 'hidapi', "
    "which perftime needs; both install a module named 'hid'. Fix: pip uninstall hid && pip install 'hidapi>=0.14'"
)


def load_hidapi() -> Any:
    """Import the ``hidapi`` package's ``hid`` module, or explain what is wrong.

    Raises
    ------
    HidAccessError
        hidapi is not installed, or the other PyPI package named ``hid`` is.
    """
    try:
        import hid  # type: ignore[import-not-found]
    except ImportError as exc:
        if "Unable to load" in str(exc):  # the ctypes 'hid' package fails this way without libhidapi
            raise HidAccessError(WRONG_HID_PACKAGE.format(path="(site-packages)") + f" ({exc})") from None
        raise HidAccessError(f"hidapi is not importable ({exc}); install it: pip install 'hidapi>=0.14'") from None
    if not hasattr(hid, "device") or not hasattr(hid, "enumerate"):
        raise HidAccessError(WRONG_HID_PACKAGE.format(path=getattr(hid, "__file__", "?")))
    return hid


def unreadable_hidraw() -> list[str]:
    """``/dev/hidraw*`` nodes this process may not open read-write (Linux)."""
    return [p for p in sorted(glob.glob("/dev/hidraw*")) if not os.access(p, os.R_OK | os.W_OK)]


def access_advice() -> str:
    """What to do when a tablet cannot be opened."""
    if sys.platform.startswith("linux"):
        bad = unreadable_hidraw()
        what = f"{', '.join(bad)} {'is' if len(bad) == 1 else 'are'} not readable by this user" if bad else "check /dev/hidraw* permissions"
        return f"{what}. Install a udev rule:\n{UDEV_RULE}"
    if sys.platform == "darwin":
        return "allow Input Monitoring for your terminal in System Settings > Privacy & Security"
    return "close the vendor's tablet driver or any program that holds the tablet exclusively"
