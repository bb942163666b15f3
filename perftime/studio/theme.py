"""The studio's look: palette, type sizes and fonts.

Colours are RGB tuples (0-255).  Sizes are in window pixels at the
reference window size (1400 x 880); the layout's ``ui`` factor scales them.
"""

from __future__ import annotations

from typing import Any

Colour = tuple[int, int, int]

BG: Colour = (22, 24, 30)
PANEL: Colour = (32, 35, 44)
GRID: Colour = (44, 48, 60)
VIEWPORT: Colour = (28, 31, 39)
TIMELINE: Colour = (27, 29, 36)
PATH: Colour = (80, 150, 255)
PATH_DIM: Colour = (70, 78, 98)
TAKE: Colour = (255, 150, 40)
LIVE: Colour = (255, 205, 120)
KEY: Colour = (240, 240, 240)
TEXT: Colour = (225, 228, 235)
DIM: Colour = (140, 146, 160)
SEL: Colour = (255, 255, 255)
SPANC: Colour = (120, 90, 200)
SPAN_KEYS: Colour = (170, 140, 255)
SPAN_SHADE: Colour = (60, 50, 100)
ORIG: Colour = (170, 170, 180)
GHOST: Colour = (120, 220, 255)
PLAYHEAD: Colour = (255, 90, 160)
LINK: Colour = (110, 110, 120)
KEY_LINK: Colour = (90, 95, 110)
TAP: Colour = (255, 230, 90)
GOOD: Colour = (90, 200, 110)
WARN: Colour = (240, 200, 60)
BAD: Colour = (235, 80, 70)
HELP_SHADE = (10, 10, 14, 225)

#: colour of the top bar's title per mode (default TEXT)
MODE_COLOUR: dict[str, Colour] = {"recording": BAD, "armed": WARN, "matching": WARN, "tap": WARN}
#: colour of the top bar's message per level (default DIM)
LEVEL_COLOUR: dict[str, Colour] = {"error": BAD, "warn": WARN}

#: reference window size, pixels; sizes below are for it
REFERENCE_SIZE = (1400, 880)
#: type sizes, pixels at the reference size
TITLE, MESSAGE, BODY, SMALL, TINY, HELP_TITLE = 18, 15, 15, 13, 12, 24


def confidence_colour(c: float) -> Colour:
    """Red (0) through yellow (0.5) to green (1)."""
    c = float(min(max(c, 0.0), 1.0))
    if c < 0.5:
        a, b, f = BAD, WARN, c / 0.5
    else:
        a, b, f = WARN, GOOD, (c - 0.5) / 0.5
    return tuple(int(a[i] + (b[i] - a[i]) * f) for i in range(3))  # type: ignore[return-value]


class Fonts:
    """pygame's default font at any pixel size, each size loaded once.

    Parameters
    ----------
    pg : module
        pygame, with ``pygame.font`` initialised.
    """

    def __init__(self, pg: Any) -> None:
        self.pg = pg
        self._cache: dict[int, Any] = {}

    def get(self, size: float) -> Any:
        """The font of ``size`` pixels (at least 9)."""
        n = max(9, int(size))
        if n not in self._cache:
            self._cache[n] = self.pg.font.Font(None, n)
        return self._cache[n]
