"""Helpers shared by the device tests (imported as a plain module: tests/ is on sys.path under pytest)."""

from __future__ import annotations

import time

import numpy as np

from capture.samples import SAMPLE_DTYPE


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


def drain(dev, limit: int = 10**7) -> np.ndarray:
    """Read a device that ends by itself (simulated, replayed) to its end; fail past ``limit`` samples."""
    parts, n = [], 0
    while not dev.ended:
        parts.append(dev.read())
        n += parts[-1].shape[0]
        assert n < limit
    return np.concatenate(parts) if parts else np.empty(0, SAMPLE_DTYPE)
