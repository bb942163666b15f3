"""Shared pytest configuration.

Tests marked ``@pytest.mark.hardware`` need a real device attached and are
skipped unless the environment sets ``PERFTIME_HARDWARE=1``.
"""

from __future__ import annotations

import os

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if os.environ.get("PERFTIME_HARDWARE") == "1":
        return
    skip_hw = pytest.mark.skip(reason="needs a real device; set PERFTIME_HARDWARE=1 to run")
    for item in items:
        if "hardware" in item.keywords:
            item.add_marker(skip_hw)
