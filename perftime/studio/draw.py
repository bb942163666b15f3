"""Drawing the studio window: canvas (paths, keys, take, match), panel, timeline, top bar, help.

A :class:`Renderer` draws one :class:`Picture` per frame: the Studio says
*what* to show (points in viewport pixels, key times in seconds, texts),
the renderer decides *how* (colours from :mod:`perftime.studio.theme`,
sizes scaled by the layout's ``ui`` factor) and keeps its own caches (the
static layers, the path's window points, the take in progress converted
once per sample).  It knows nothing of the session or the Studio.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from perftime.studio import theme as T
from perftime.studio.layout import Layout
from perftime.studio.modes import EDIT, MODE_TITLES, SPAN

Pair = tuple[int, int, float, bool]  # (motion sample, take sample, confidence, pinned)


@dataclass
class Picture:
    """What one frame of the studio shows.  Points are viewport pixels, times seconds.

    Attributes
    ----------
    layout : Layout
    mode, title, message, message_level : str
        The top bar: mode, scene file name, last message and its level (info, warn, error).
    help_rows : list of (str, str) or None
        The help overlay's rows when it is shown.
    viewport : (int, int)
    path : ndarray, shape (n, 2)
        The target's motion path; ``path_t`` its animation times, shape (n,).
    path_key : tuple
        Changes whenever ``path`` does (caches).
    others : dict of str to ndarray, shape (m, 2)
        Other nodes' paths (drawn dim).
    keys : ndarray, shape (k, 2)
        The target's keys on the path.
    performed : (int, int)
        Path samples a take performs; ``span`` (original seconds) a selected partial-retake span or None,
        ``span_first`` a key clicked as its first end.
    take : ndarray, shape (n, 2) or None
        The finished take as drawn, with its correspondences ``pairs`` and their label positions ``labels``.
    pending : ndarray, shape (2,) or None
        The half of a correspondence being added.
    selected, hover : int or None
        Correspondence numbers picked and under the mouse (fix mode).
    drag_point : ndarray, shape (2,) or None
        Where a dragged correspondence would land.
    canvas_key, timeline_key : tuple
        Change whenever the static canvas or timeline does.
    live : (samples, to_view, key) or None
        The take being recorded: samples (SAMPLE_DTYPE), the function giving their viewport points
        ((n,) samples -> (n, 2)), and a key that changes when a new take starts.
    live_pairs : list of (int, int, float), live_xy : ndarray (n, 2), live_progress : ndarray (2,) or None
        The live match so far.
    ghost : (ndarray (2,), float) or None
        Where the animation beside the stroke is, and its speed.
    preview, original : ndarray, shape (2,) or None
        The preview's target, and the original's (compare).
    cursor : ndarray, shape (2,) or None
        A device's cursor (not the mouse's).
    armed_hint : str or None
        What to do now, shown while ready to perform.
    tl_range : (float, float)
        The timeline's time range; ``old_keys``, ``new_keys`` key times (k,); ``span_new`` the span in current time.
    retimed : bool
        Whether there is a result (the lower lane's name).
    playhead : float
        Time of the playhead; ``status`` the timeline's status text.
    taps : list of float
        Taps so far (tap mode), current-time seconds, drawn on the lower lane.
    panel_rows : list of (text, colour, size, indent, action)
        The panel (:func:`panel_row`).
    """

    layout: Layout
    mode: str
    title: str
    message: str
    message_level: str
    help_rows: list[tuple[str, str]] | None
    viewport: tuple[int, int]
    path: np.ndarray
    path_t: np.ndarray
    path_key: tuple
    others: dict[str, np.ndarray]
    keys: np.ndarray
    performed: tuple[int, int]
    span: tuple[float, float] | None
    span_first: int | None
    canvas_key: tuple
    timeline_key: tuple
    take: np.ndarray | None = None
    pairs: list[Pair] = field(default_factory=list)
    labels: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    pending: np.ndarray | None = None
    selected: int | None = None
    hover: int | None = None
    drag_point: np.ndarray | None = None
    live: tuple[np.ndarray, Callable[[np.ndarray], np.ndarray], Any] | None = None
    live_pairs: list[tuple[int, int, float]] = field(default_factory=list)
    live_xy: np.ndarray | None = None
    live_progress: np.ndarray | None = None
    ghost: tuple[np.ndarray, float] | None = None
    preview: np.ndarray | None = None
    original: np.ndarray | None = None
    cursor: np.ndarray | None = None
    armed_hint: str | None = None
    tl_range: tuple[float, float] = (0.0, 1.0)
    old_keys: list[float] = field(default_factory=list)
    new_keys: list[float] = field(default_factory=list)
    span_new: tuple[float, float] | None = None
    retimed: bool = False
    playhead: float = 0.0
    status: str = ""
    taps: list[float] = field(default_factory=list)
    panel_rows: list[tuple] = field(default_factory=list)


def panel_row(text: str, colour=T.TEXT, size: float = 15, indent: float = 0.0, action: tuple | None = None) -> tuple:
    """One panel row: text, colour, size (px at the reference size), indent (px), and what a click on it does."""
    return (text, tuple(colour), size, indent, action)


class Renderer:
    """Draws :class:`Picture` s on a pygame surface.

    Parameters
    ----------
    pg : module
        pygame (display and font initialised).

    Attributes
    ----------
    panel_hits : list of ((x, y, w, h), action)
        Window rectangles of the panel rows drawn last that do something when clicked.
    """

    def __init__(self, pg: Any) -> None:
        self.pg = pg
        self.fonts = T.Fonts(pg)
        self.panel_hits: list[tuple[tuple[float, float, float, float], tuple]] = []
        self._layers: dict[str, tuple[tuple, Any]] = {}
        self._path_pts: tuple[tuple, list] | None = None
        self._live_pts: list | None = None
        self._live_labels: tuple[tuple, list] | None = None
        self.surface: Any = None
        self.L: Layout | None = None

    # ------------------------------------------------------------------ helpers
    def _pts(self, xy: np.ndarray, limit: int = 6000) -> list:
        """Window points of viewport points, decimated to at most ``limit``."""
        if xy.shape[0] > limit:
            idx = np.linspace(0, xy.shape[0] - 1, limit).astype(int)
            xy = xy[idx]
        return self.L.to_window(xy).tolist()

    def _ipt(self, xy) -> tuple[int, int]:
        p = self.L.to_window(np.asarray(xy, dtype=np.float64))
        return int(p[0]), int(p[1])

    def text(self, s: str, pos, size: float = 16, colour=T.TEXT, anchor: str = "topleft", bg=None):
        """Draw ``s`` at window ``pos`` (anchored there); returns its rectangle."""
        img = self.fonts.get(size * self.L.ui).render(s, True, colour, bg)
        r = img.get_rect(**{anchor: (int(pos[0]), int(pos[1]))})
        self.surface.blit(img, r)
        return r

    def _lines(self, colour, xy: np.ndarray, width: float = 2) -> None:
        if xy.shape[0] >= 2:
            self.pg.draw.lines(self.surface, colour, False, self._pts(xy), max(1, int(round(width * self.L.ui))))

    def _cached(self, name: str, key: tuple, rect, paint: Callable[[], None]) -> None:
        """Blit layer ``name``, repainting it (with ``paint``, on the window, clipped to ``rect``) when ``key`` changes."""
        hit = self._layers.get(name)
        if hit is None or hit[0] != key:
            x, y, w, h = rect
            layer = self.pg.Surface((max(w, 1), max(h, 1)))
            win = self.surface
            win.set_clip(self.pg.Rect(rect))
            paint()
            win.set_clip(None)
            layer.blit(win, (0, 0), self.pg.Rect(rect))
            self._layers[name] = (key, layer)
            return
        self.surface.blit(hit[1], (rect[0], rect[1]))

    # ------------------------------------------------------------------ the frame
    def frame(self, surface: Any, p: Picture) -> None:
        """Draw the whole window: cached layers for what did not change, then what moves."""
        self.surface, self.L = surface, p.layout
        size = (p.layout.w, p.layout.h)
        self._cached("canvas", (size,) + p.canvas_key, p.layout.canvas, lambda: self.canvas_static(p))
        self.canvas_dynamic(p)
        self._cached("timeline", (size,) + p.timeline_key, p.layout.timeline, lambda: self.timeline_static(p))
        self.timeline_dynamic(p)
        rows = p.panel_rows
        self._cached("panel", (size, tuple(rows)), p.layout.panel, lambda: self.panel(rows))
        self.topbar(p)
        if p.help_rows is not None:
            self.help_overlay(p.help_rows)

    def topbar(self, p: Picture) -> None:
        L = self.L
        x, y, w, h = L.top
        self.pg.draw.rect(self.surface, T.PANEL, L.top)
        col = T.MODE_COLOUR.get(p.mode, T.TEXT)
        r = self.text(f"perftime studio  ·  {p.title}  ·  {MODE_TITLES[p.mode]}", (8 * L.ui, h / 2), T.TITLE, col,
                      "midleft")
        lvl = T.LEVEL_COLOUR.get(p.message_level, T.DIM)
        msg = p.message
        f = self.fonts.get(T.MESSAGE * L.ui)
        room = w - r.right - 20 * L.ui
        while msg and f.size(msg)[0] > room:
            msg = msg[:-4] + "…"
        self.text(msg, (r.right + 16 * L.ui, h / 2), T.MESSAGE, lvl, "midleft")

    def _path_points(self, p: Picture) -> list:
        """Window points of the motion path (cached per path and layout)."""
        key = (p.path_key, self.L.scale, self.L.ox, self.L.oy)
        if self._path_pts is None or self._path_pts[0] != key:
            self._path_pts = (key, self._pts(p.path))
        return self._path_pts[1]

    def canvas_static(self, p: Picture) -> None:
        """The canvas between frames: viewport, other nodes' paths, the path, keys, the finished take and its match."""
        pg, L, surf = self.pg, self.L, self.surface
        surf.fill(T.BG, L.canvas)
        W, H = p.viewport
        tl = L.to_window(np.array([0.0, 0.0]))
        pg.draw.rect(surf, T.VIEWPORT, (tl[0], tl[1], W * L.scale, H * L.scale))
        pg.draw.rect(surf, T.GRID, (tl[0], tl[1], W * L.scale, H * L.scale), 1)
        for pts in p.others.values():  # other movable nodes, dim, to click on
            self._lines(T.PATH_DIM, pts, 1.5)
        i0, i1 = p.performed
        pg.draw.lines(surf, T.PATH, False, self._path_points(p), max(1, int(round(3 * L.ui))))
        if p.span is not None:
            self._lines(T.SPANC, p.path[i0 : i1 + 1], 7)
            j0, j1 = np.searchsorted(p.path_t, list(p.span)).clip(0, len(p.path_t) - 1)
            self._lines(T.SPAN_KEYS, p.path[j0 : j1 + 1], 4)
        # keys: white diamonds, numbered
        r = 6 * L.ui
        for k, q in enumerate(L.to_window(p.keys)):
            sel = p.mode == SPAN and p.span_first == k
            poly = [(q[0], q[1] - r), (q[0] + r, q[1]), (q[0], q[1] + r), (q[0] - r, q[1])]
            pg.draw.polygon(surf, T.SEL if not sel else T.SPANC, poly)
            pg.draw.polygon(surf, (0, 0, 0), poly, 1)
        taken: list[np.ndarray] = []
        if p.take is not None:
            self._lines(T.TAKE, p.take, 2)
            self._match(p, p.pairs, p.take, p.labels)
            taken = [q for pair in p.labels for q in pair]
        # key numbers last, so no line crosses them, each placed clear of the match's numbers and of each other
        off = 14.0 / L.scale
        kl = label_positions(p.keys, np.tile([[0.7071, -0.7071]], (len(p.keys), 1)), off, 20.0 / L.scale, taken)
        for k, q in enumerate(L.to_window(kl)):
            self.text(f"k{k}", q, T.SMALL, T.TEXT, "center", bg=T.VIEWPORT)
        if p.mode == EDIT and p.pending is not None:
            pg.draw.circle(surf, T.SEL, self._ipt(p.pending), int(8 * L.ui), 2)

    def _live_points(self, samples: np.ndarray, to_view: Callable[[np.ndarray], np.ndarray], key: Any) -> list:
        """Window points of the take in progress, converted once per sample (the take only grows)."""
        from capture.samples import FLAG_VALID

        full = (key, self.L.scale, self.L.ox, self.L.oy)
        c = self._live_pts
        if c is None or c[0] != full or c[1] > samples.shape[0]:
            c = self._live_pts = [full, 0, []]
        new = samples[c[1]:]
        c[1] = samples.shape[0]
        pts = to_view(new[(new["flags"] & FLAG_VALID) != 0])
        if pts.shape[0]:
            c[2].extend(self.L.to_window(pts).tolist())
        return c[2]

    def canvas_dynamic(self, p: Picture) -> None:
        """What moves every frame: the take being drawn and its live match, the ghost, the preview, cursors."""
        pg, L, surf = self.pg, self.L, self.surface
        cx, cy, cw, ch = L.canvas
        surf.set_clip(pg.Rect(L.canvas))
        if p.live is not None:
            wp = self._live_points(*p.live)
            if len(wp) >= 2:
                pg.draw.lines(surf, T.LIVE, False, wp, max(1, int(round(3 * L.ui))))
            if p.live_pairs and p.live_xy is not None:
                self._match(p, [(m, t, c, False) for m, t, c in p.live_pairs], p.live_xy, None)
            if p.live_progress is not None:
                pg.draw.circle(surf, T.LIVE, self._ipt(p.live_progress), int(9 * L.ui), 2)
        if p.drag_point is not None:
            pg.draw.circle(surf, T.SEL, self._ipt(p.drag_point), int(9 * L.ui), 2)
        if p.ghost is not None:  # the animation beside the stroke while performing
            g, speed = p.ghost
            q = L.to_window(g)
            pg.draw.circle(surf, T.GHOST, (int(q[0]), int(q[1])), int(10 * L.ui))
            self.text(f"animation at {speed:g}x", (q[0] + 12 * L.ui, q[1] + 12 * L.ui), T.SMALL, T.GHOST)
        if p.original is not None:
            pg.draw.circle(surf, T.ORIG, self._ipt(p.original), int(10 * L.ui), 2)
        if p.preview is not None:
            pg.draw.circle(surf, T.PLAYHEAD, self._ipt(p.preview), int(10 * L.ui))
            pg.draw.circle(surf, (0, 0, 0), self._ipt(p.preview), int(10 * L.ui), 1)
        if p.cursor is not None:  # a tablet's pen, the wand's 2-D position
            c = L.to_window(p.cursor)
            pg.draw.circle(surf, T.SEL, (int(c[0]), int(c[1])), int(5 * L.ui), 1)
            pg.draw.line(surf, T.SEL, (c[0] - 9 * L.ui, c[1]), (c[0] + 9 * L.ui, c[1]))
            pg.draw.line(surf, T.SEL, (c[0], c[1] - 9 * L.ui), (c[0], c[1] + 9 * L.ui))
        if p.armed_hint is not None:
            self.text(p.armed_hint, (cx + cw / 2, cy + 14 * L.ui), 22, T.WARN, "midtop")
        surf.set_clip(None)

    def _match(self, p: Picture, pairs, take_xy: np.ndarray, labels) -> None:
        """Correspondences: a line between the two points, numbered markers on both, coloured by confidence.

        ``labels`` are the number positions of ``pairs`` (viewport pixels); None (the live match)
        places them here by :func:`match_label_positions`, the rule the finished match's come from.
        """
        pg, L, surf = self.pg, self.L, self.surface
        if not pairs or take_xy.shape[0] == 0:
            return
        if labels is None:
            key = (tuple((m, t) for m, t, _c, _p in pairs), L.scale, take_xy.shape[0])
            if self._live_labels is None or self._live_labels[0] != key:
                self._live_labels = (key, match_label_positions(p.path, take_xy, pairs, L.scale))
            labels = self._live_labels[1]
        r = int(max(7, 10 * L.ui))
        f = self.fonts.get(T.SMALL * L.ui)
        for n, (mi, ti, conf, pinned) in enumerate(pairs):
            if ti >= take_xy.shape[0]:
                continue
            a, b = p.path[mi], take_xy[ti]
            col = T.confidence_colour(conf)
            pg.draw.line(surf, T.LINK, L.to_window(a), L.to_window(b), 1)
            sel = p.selected == n and p.mode == EDIT
            hov = p.hover == n and p.mode == EDIT
            ring = T.SEL if (sel or hov) else None
            for q, lv, edge in ((a, labels[n][0], T.PATH), (b, labels[n][1], T.TAKE)):
                w, lab = L.to_window(q), L.to_window(lv)
                pg.draw.line(surf, edge, w, lab, 1)
                pg.draw.circle(surf, edge, (int(w[0]), int(w[1])), max(2, int(3 * L.ui)))
                c = (int(lab[0]), int(lab[1]))
                if pinned:
                    pg.draw.rect(surf, col, (c[0] - r, c[1] - r, 2 * r, 2 * r))
                    pg.draw.rect(surf, ring or edge, (c[0] - r, c[1] - r, 2 * r, 2 * r), 2 if ring else 1)
                else:
                    pg.draw.circle(surf, col, c, r)
                    pg.draw.circle(surf, ring or edge, c, r + (2 if sel else 0), 2 if ring else 1)
                img = f.render(str(n), True, (0, 0, 0))
                surf.blit(img, img.get_rect(center=c))

    # ------------------------------------------------------------------ timeline
    def _timeline_x(self, p: Picture) -> Callable[[float], float]:
        x, y, w, h = self.L.timeline
        lo, hi = p.tl_range
        mgn = 60 * self.L.ui
        k = (w - 2 * mgn) / max(hi - lo, 1e-9)
        return lambda t: x + mgn + (t - lo) * k

    def timeline_static(self, p: Picture) -> None:
        """The timeline's lanes: original key times above, current ones below, linked; the span; seconds."""
        pg, L, surf = self.pg, self.L, self.surface
        x, y, w, h = L.timeline
        pg.draw.rect(surf, T.TIMELINE, L.timeline)
        pg.draw.line(surf, T.GRID, (x, y), (x + w, y))
        lo, hi = p.tl_range
        X = self._timeline_x(p)
        y_old, y_new = y + 0.32 * h, y + 0.72 * h
        self.text("original", (x + 6 * L.ui, y_old), T.SMALL, T.DIM, "midleft")
        self.text("retimed" if p.retimed else "current", (x + 6 * L.ui, y_new), T.SMALL, T.DIM, "midleft")
        pg.draw.line(surf, T.GRID, (X(lo), y_old), (X(hi), y_old))
        pg.draw.line(surf, T.GRID, (X(lo), y_new), (X(hi), y_new))
        if p.span is not None and p.span_new is not None:
            (a, b), (wa, wb) = p.span, p.span_new
            pg.draw.rect(surf, T.SPAN_SHADE, (X(a), y_old - 8 * L.ui, max(X(b) - X(a), 2), 16 * L.ui))
            pg.draw.rect(surf, T.SPAN_SHADE, (X(wa), y_new - 8 * L.ui, max(X(wb) - X(wa), 2), 16 * L.ui))
        tick = 7 * L.ui
        for k, (o, n) in enumerate(zip(p.old_keys, p.new_keys)):
            xo, xn = X(o), X(n)
            pg.draw.line(surf, T.KEY_LINK, (xo, y_old), (xn, y_new), 1)
            pg.draw.line(surf, T.ORIG, (xo, y_old - tick), (xo, y_old + tick), 2)
            col = T.SPANC if p.mode == SPAN and p.span_first == k else T.KEY
            pg.draw.line(surf, col, (xn, y_new - tick), (xn, y_new + tick), 2)
        for t in p.taps:
            pg.draw.line(surf, T.TAP, (X(t), y_new - 1.6 * tick), (X(t), y_new + 1.6 * tick), 3)
        step = nice_step(hi - lo)
        for j in range(int(np.ceil(lo / step - 1e-9)), int(np.floor(hi / step + 1e-9)) + 1):
            t = round(j * step, 9) + 0.0  # integer steps: no "-0s", no 0.30000000000000004
            self.text(f"{t:g}s", (X(t), y + h - 3 * L.ui), T.TINY, T.DIM, "midbottom")

    def timeline_dynamic(self, p: Picture) -> None:
        """The playhead and the preview's state."""
        L = self.L
        x, y, w, h = L.timeline
        px = self._timeline_x(p)(p.playhead)
        self.pg.draw.line(self.surface, T.PLAYHEAD, (px, y + 4), (px, y + h - 16 * L.ui), 2)
        self.text(p.status, (x + w - 6 * L.ui, y + 4 * L.ui), T.SMALL, T.DIM, "topright")

    # ------------------------------------------------------------------ panel and help
    def panel(self, rows: list[tuple]) -> None:
        """The side panel's rows (:func:`panel_row`); records :attr:`panel_hits`."""
        L = self.L
        x, y, w, h = L.panel
        self.pg.draw.rect(self.surface, T.PANEL, L.panel)
        pad = 10 * L.ui
        cy = y + pad
        lh = 19 * L.ui
        hits = []
        for i, (text, colour, size, indent, action) in enumerate(rows):
            if cy > y + h - 3 * lh and i < len(rows) - 1:
                self.text(f"… {len(rows) - i} more rows (enlarge the window)", (x + pad, cy), T.SMALL, T.DIM)
                break
            parts = wrap_to_width(text, self.fonts.get(size * L.ui), w - 2 * pad - indent) if text else [""]
            top = cy
            for j, part in enumerate(parts):
                if part:
                    self.text(part, (x + pad + indent + (12 * L.ui if j else 0), cy), size, colour)
                cy += lh * size / 15
            if action is not None:
                hits.append(((x, top, w, cy - top), action))
        self.panel_hits = hits
        self.text("H: help   Esc: leave mode   Q: quit", (x + pad, y + h - pad), T.SMALL, T.DIM, "bottomleft")

    def help_overlay(self, rows: list[tuple[str, str]]) -> None:
        """The help: every key and what it does, over the whole window."""
        pg, L = self.pg, self.L
        ov = pg.Surface((L.w, L.h), pg.SRCALPHA)
        ov.fill(T.HELP_SHADE)
        self.surface.blit(ov, (0, 0))
        x0, y0 = 40 * L.ui, 40 * L.ui
        self.text("perftime studio — keys and mouse", (x0, y0), T.HELP_TITLE, T.TEXT)
        y = y0 + 36 * L.ui
        kw = 190 * L.ui
        f = self.fonts.get(T.BODY * L.ui)
        room = L.w - x0 - kw - 40 * L.ui
        for keys, what in rows:
            self.text(keys, (x0, y), T.BODY, T.WARN)
            row = ""
            for wd in what.split():
                if f.size(row + " " + wd)[0] > room and row:
                    self.text(row, (x0 + kw, y), T.BODY, T.TEXT)
                    y += 19 * L.ui
                    row = wd
                else:
                    row = (row + " " + wd).strip()
            self.text(row, (x0 + kw, y), T.BODY, T.TEXT)
            y += 24 * L.ui
        self.text("Any key or click closes this help.", (x0, y + 8 * L.ui), 14, T.DIM)


# ---------------------------------------------------------------------- pure helpers
def match_label_positions(path: np.ndarray, take_xy: np.ndarray, pairs, scale: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Where each correspondence's two number labels go (viewport pixels), never on each other.

    The path's label sits off its point against the take's side, the take's
    the other way (16 window pixels away), moved round its point when that
    spot is taken (:func:`label_positions`).

    Parameters
    ----------
    path : ndarray, shape (n, 2)
        The motion path, viewport pixels.
    take_xy : ndarray, shape (m, 2)
        The take, viewport pixels.
    pairs : list of (motion sample, take sample, ...)
    scale : float
        Window pixels per viewport pixel.
    """
    off = 16.0 / scale
    ok = [p[1] < take_xy.shape[0] for p in pairs]
    pts = np.array([path[p[0]] for p in pairs]).reshape(-1, 2)
    tks = np.array([take_xy[p[1]] if good else path[p[0]] for p, good in zip(pairs, ok)]).reshape(-1, 2)
    unit = np.ones((len(pairs), 2))  # first choice: the diagonal spot labels always had
    both = label_positions(np.vstack([pts, tks]), np.vstack([-unit, unit]), off, 22.0 / scale, [])
    return [(both[i], both[len(pairs) + i]) for i in range(len(pairs))]


def label_positions(points: np.ndarray, dirs: np.ndarray, off: float, min_dist: float,
                    taken: list[np.ndarray] | None = None) -> np.ndarray:
    """Where to put one number label per point so that no two labels overlap.

    Each label first tries ``points + dirs * off`` (the usual spot, pushed
    off the path), then that offset turned by 45, 90, 135 and 180 degrees
    either way, at 1, 1.8 and 2.6 times the distance; it takes the first
    spot at least ``min_dist`` from every label placed before it.

    Parameters
    ----------
    points, dirs : ndarray, shape (n, 2)
        Label anchors and the unit direction each label is pushed along (viewport pixels).
    off : float
        Distance from a point to its label, viewport pixels.
    min_dist : float
        Least distance between two labels' centres, viewport pixels.
    taken : list of ndarray, optional
        Labels already placed (extended in place).

    Returns
    -------
    ndarray, shape (n, 2)
    """
    taken = [] if taken is None else taken
    out = np.zeros((points.shape[0], 2))
    turns = [0.0, 45.0, -45.0, 90.0, -90.0, 135.0, -135.0, 180.0]
    for i, (p, d) in enumerate(zip(np.asarray(points, float), np.asarray(dirs, float))):
        best, best_d = p + d * off, -1.0
        for k in (1.0, 1.8, 2.6):
            found = False
            for a in np.radians(turns):
                c, s_ = np.cos(a), np.sin(a)
                q = p + k * off * np.array([c * d[0] - s_ * d[1], s_ * d[0] + c * d[1]])
                dist = min((float(np.hypot(*(q - t))) for t in taken), default=np.inf)
                if dist >= min_dist:
                    best, found = q, True
                    break
                if dist > best_d:
                    best, best_d = q, dist
            if found:
                break
        out[i] = best
        taken.append(best)
    return out


def nice_step(span: float) -> float:
    """A round tick spacing (1, 2 or 5 times a power of ten) giving about eight ticks over ``span`` seconds."""
    raw = max(span, 1e-6) / 8
    mag = 10 ** np.floor(np.log10(raw))
    for f in (1, 2, 5, 10):
        if raw <= f * mag:
            return float(f * mag)
    return float(10 * mag)


def wrap_to_width(text: str, font, width: float) -> list[str]:
    """``text`` split into pieces that each render no wider than ``width`` pixels (at spaces, else anywhere)."""
    out: list[str] = []
    rest = text
    while rest and font.size(rest)[0] > width:
        cut = len(rest)
        while cut > 1 and font.size(rest[:cut])[0] > width:
            cut -= 1
        space = rest.rfind(" ", 0, cut)
        if space > 0 and rest[:space].strip():
            cut = space
        out.append(rest[:cut].rstrip())
        rest = rest[cut:].lstrip()
    out.append(rest)
    return out


__all__ = ["Picture", "Renderer", "panel_row", "label_positions", "match_label_positions", "nice_step",
           "wrap_to_width"]
