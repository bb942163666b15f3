"""The mouse: device, headless (SDL_VIDEODRIVER=dummy) with posted pygame events."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
pygame = pytest.importorskip("pygame")

from capture import open_device  # noqa: E402
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID  # noqa: E402


@pytest.fixture
def headless(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    pygame.display.quit()
    yield
    pygame.display.quit()


def post(kind, **attrs):
    pygame.event.post(pygame.event.Event(kind, **attrs))


def test_posted_events_become_samples_in_order(headless):
    with open_device("mouse:?size=320x200") as dev:
        assert dev.info.ranges == {"x": (0.0, 319.0), "y": (0.0, 199.0)}
        assert dev.info.units == "pixels" and dev.info.nominal_rate is None
        dev.read()  # drain window events
        post(pygame.MOUSEMOTION, pos=(10, 20), rel=(1, 1), buttons=(0, 0, 0))
        post(pygame.MOUSEBUTTONDOWN, pos=(11, 21), button=1)
        post(pygame.KEYDOWN, key=pygame.K_SPACE)
        post(pygame.MOUSEMOTION, pos=(12, 22), rel=(1, 1), buttons=(1, 0, 1))
        post(pygame.MOUSEBUTTONUP, pos=(13, 23), button=1)
        post(pygame.MOUSEBUTTONDOWN, pos=(13, 23), button=4)  # wheel step: not a button
        before = dev.clock.now()
        s = dev.read()
        after = dev.clock.now()
        assert s["x"].tolist() == [10, 11, 12, 13] and s["y"].tolist() == [20, 21, 22, 23]
        assert s["buttons"].tolist() == [0b000, 0b001, 0b101, 0b100]
        contact = (s["flags"] & FLAG_CONTACT) != 0
        assert contact.tolist() == [False, True, True, False]
        assert ((s["flags"] & (FLAG_VALID | FLAG_IN_RANGE)) == (FLAG_VALID | FLAG_IN_RANGE)).all()
        assert np.isnan(s["pressure"]).all() and np.isnan(s["z"]).all()
        # honest timestamps: one poll time for all, inside the poll
        assert (s["t"] == s["t"][0]).all() and before <= s["t"][0] <= after
        assert dev.info.timestamp_source == "poll" and dev.info.timestamp_resolution is None
        others = dev.take_other_events()
        assert [e.type for e in others if e.type == pygame.KEYDOWN] == [pygame.KEYDOWN]
        assert dev.take_other_events() == []
        assert dev.read().shape == (0,)


def test_leaving_the_window_clears_in_range(headless):
    if not hasattr(pygame, "WINDOWLEAVE"):
        pytest.skip("pygame without window events")
    with open_device("mouse:") as dev:
        post(pygame.MOUSEMOTION, pos=(5, 5), rel=(0, 0), buttons=(0, 0, 0))
        post(pygame.WINDOWLEAVE)
        post(pygame.WINDOWENTER)
        s = dev.read()
        s = s[-3:]
        in_range = (s["flags"] & FLAG_IN_RANGE) != 0
        assert in_range.tolist() == [True, False, True]
        assert s["x"].tolist() == [5, 5, 5]


def test_closing_its_own_window_ends_the_stream(headless):
    with open_device("mouse:") as dev:
        post(pygame.MOUSEMOTION, pos=(1, 2), rel=(0, 0), buttons=(0, 0, 0))
        post(pygame.QUIT)
        s = dev.read()
        assert s.shape[0] >= 1 and dev.ended
        assert dev.read().shape == (0,)


def test_studio_window_is_shared_not_closed(headless):
    pygame.display.init()
    pygame.display.set_mode((640, 480))
    dev = open_device("mouse:?size=100x100")
    assert dev.info.ranges["x"] == (0.0, 639.0) and not dev.info.extra["own_window"]
    post(pygame.QUIT)
    dev.read()
    assert not dev.ended  # a QUIT is the studio's business
    assert any(e.type == pygame.QUIT for e in dev.take_other_events())
    dev.close()
    assert pygame.display.get_surface() is not None


def test_event_timestamps_are_used_as_a_device_clock_when_present(headless):
    with open_device("mouse:") as dev:
        dev.read()
        for i in range(5):
            post(pygame.MOUSEMOTION, pos=(i, i), rel=(1, 1), buttons=(0, 0, 0), timestamp=1000 + 8 * i)
        s = dev.read()
        assert dev.info.timestamp_source == "device" and dev.info.timestamp_resolution == 1e-3
        assert s["device_t"].tolist() == pytest.approx([1.0, 1.008, 1.016, 1.024, 1.032])
        assert np.diff(s["t"]) == pytest.approx([0.008] * 4)  # spacing from the device clock, not the poll


def test_read_after_the_display_went_away_is_a_clear_error(headless):
    from capture.errors import DeviceDisconnectedError

    dev = open_device("mouse:")
    pygame.display.quit()
    with pytest.raises(DeviceDisconnectedError, match="display was closed"):
        dev.read()
    dev.close()
