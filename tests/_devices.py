"""Helpers shared by the device tests (imported as a plain module: tests/ is on sys.path under pytest)."""

from __future__ import annotations

import time

import numpy as np


def read_until(dev, n: int, timeout: float = 5.0) -> np.ndarray:
    """Read ``dev`` until ``n`` samples arrived or ``timeout`` seconds passed (a hardware-like device never ends by itself)."""
    parts, got = [], 0
    t0 = time.monotonic()
    while got < n and time.monotonic() - t0 < timeout:
        b = dev.read()
        parts.append(b)
        got += b.shape[0]
        if not b.shape[0]:
            time.sleep(0.002)
    return np.concatenate(parts)
