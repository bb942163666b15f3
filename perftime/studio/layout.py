"""Where things go in the studio window: its areas and the viewport letterboxed into the canvas."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perftime.studio import theme

Rect = tuple[int, int, int, int]


@dataclass(frozen=True)
class Layout:
    """Window areas in window pixels, recomputed from the window size every frame.

    Attributes
    ----------
    w, h : int
        Window size, pixels.
    ui : float
        Scale of every size against :data:`perftime.studio.theme.REFERENCE_SIZE`.
    top, canvas, panel, timeline : (x, y, w, h)
        The top bar, the canvas (the viewport letterboxed in it), the side panel, the timeline.
    scale : float
        Window pixels per viewport pixel.
    ox, oy : float
        Window position of the viewport's origin, pixels.
    """

    w: int
    h: int
    ui: float
    top: Rect
    canvas: Rect
    panel: Rect
    timeline: Rect
    scale: float
    ox: float
    oy: float

    @classmethod
    def compute(cls, size: tuple[int, int], viewport: tuple[int, int]) -> "Layout":
        """The layout of a window of ``size`` showing a ``viewport`` (both (w, h), pixels)."""
        w, h = size
        rw, rh = theme.REFERENCE_SIZE
        ui = max(0.6, min(w / rw, h / rh))
        top_h = int(30 * ui)
        tl_h = max(int(110 * ui), 70)
        pw = int(min(max(0.24 * w, 230), 380))
        top = (0, 0, w, top_h)
        panel = (w - pw, top_h, pw, h - top_h)
        canvas = (0, top_h, w - pw, h - top_h - tl_h)
        timeline = (0, h - tl_h, w - pw, tl_h)
        W, H = viewport
        cw, ch = max(canvas[2], 1), max(canvas[3], 1)
        sc = min(cw / W, ch / H)
        ox = canvas[0] + (cw - sc * W) / 2
        oy = canvas[1] + (ch - sc * H) / 2
        return cls(w, h, ui, top, canvas, panel, timeline, sc, ox, oy)

    def to_window(self, xy: np.ndarray) -> np.ndarray:
        """Viewport pixels, shape (n, 2) or (2,) -> window pixels of the same shape."""
        xy = np.asarray(xy, dtype=np.float64)
        if xy.ndim == 2:
            return np.column_stack([self.ox + self.scale * xy[..., 0], self.oy + self.scale * xy[..., 1]])
        return np.array([self.ox + self.scale * xy[0], self.oy + self.scale * xy[1]])

    def to_view(self, x: float, y: float) -> tuple[float, float]:
        """Window pixels -> viewport pixels."""
        return ((x - self.ox) / self.scale, (y - self.oy) / self.scale)

    @staticmethod
    def inside(rect: Rect, pos) -> bool:
        """Whether window point ``pos`` lies in ``rect``."""
        x, y, w, h = rect
        return x <= pos[0] < x + w and y <= pos[1] < y + h
