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


# Property tests: random exploration on developers' machines; in CI (CI=true) the same fixed
# examples every run, so a submission's result does not depend on the draw.
try:
    from hypothesis import settings as _hyp_settings

    _hyp_settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        _hyp_settings.load_profile("ci")
except ImportError:  # hypothesis is a test extra; without it the property tests fail to import anyway
    pass
