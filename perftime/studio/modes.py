"""The studio's modes and what the top bar calls them."""

from __future__ import annotations

LOOK, ARMED, RECORDING, MATCHING, EDIT, SPAN, ORBIT, TAP = (
    "look", "armed", "recording", "matching", "edit", "span", "orbit", "tap")

MODE_TITLES = {
    LOOK: "look",
    ARMED: "perform: ready",
    RECORDING: "perform: recording",
    MATCHING: "matching the take",
    EDIT: "fix the match",
    SPAN: "select keys for a partial retake",
    ORBIT: "orbit the view",
    TAP: "tap the keys",
}

#: every mode
ALL = frozenset(MODE_TITLES)
#: modes in which the general keys act (nothing is being recorded, matched or tapped)
IDLE = frozenset({LOOK, EDIT, SPAN, ORBIT})
