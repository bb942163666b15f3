"""Drawing the studio window: canvas (paths, keys, take, match), panel, timeline, help.

Everything scales with the window: sizes are multiplied by the layout's
``ui`` factor and the viewport is letterboxed into the canvas.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from perftime.studio import app as A

if TYPE_CHECKING:  # pragma: no cover
    from perftime.studio.app import Studio


def _pts(st: "Studio", xy: np.ndarray, limit: int = 6000) -> list:
    """Window points of viewport points, decimated to at most ``limit``."""
    if xy.shape[0] > limit:
        idx = np.linspace(0, xy.shape[0] - 1, limit).astype(int)
        xy = xy[idx]
    return st.to_window(xy).tolist()


def _text(st: "Studio", s: str, pos, size: float = 16, colour=A.TEXT, anchor: str = "topleft", bg=None):
    f = st._font(size * st.layout.ui)
    img = f.render(s, True, colour, bg)
    r = img.get_rect(**{anchor: (int(pos[0]), int(pos[1]))})
    st.surface.blit(img, r)
    return r


def _lines(st: "Studio", colour, xy: np.ndarray, width: float = 2) -> None:
    if xy.shape[0] >= 2:
        st.pg.draw.lines(st.surface, colour, False, _pts(st, xy), max(1, int(round(width * st.layout.ui))))


def _cached(st: "Studio", name: str, key: tuple, rect, paint) -> None:
    """Blit layer ``name`` of the window, repainting it (with ``paint``) only when ``key`` changes.

    Layers are opaque surfaces of ``rect``'s size; ``paint`` draws on the
    window surface as usual, which is redirected onto the layer.
    """
    cache = st.__dict__.setdefault("_layers", {})
    hit = cache.get(name)
    if hit is None or hit[0] != key:
        x, y, w, h = rect
        layer = st.pg.Surface((max(w, 1), max(h, 1)))
        win = st.surface
        win.set_clip(st.pg.Rect(rect))
        paint()
        win.set_clip(None)
        layer.blit(win, (0, 0), st.pg.Rect(rect))
        cache[name] = (key, layer)
        return
    st.surface.blit(hit[1], (rect[0], rect[1]))


def frame(st: "Studio") -> None:
    """Draw the whole window: cached layers for what did not change, then what moves."""
    surf, L, s = st.surface, st.layout, st.s
    size = (L.w, L.h)
    base = (size, s.path_version, s.state.serial, st.mode, st.span, st.span_first, st.overlap)
    edit = (st.selected, st.hover, st.pending, st.drag) if st.mode == A.EDIT else None
    _cached(st, "canvas", base + (edit,), L.canvas,
            lambda: canvas_static(st))
    canvas_dynamic(st)
    _cached(st, "timeline", base + (st._timeline_range(),), L.timeline, lambda: timeline_static(st))
    timeline_dynamic(st)
    lines = panel_lines(st)
    _cached(st, "panel", (size, tuple(lines)), L.panel, lambda: panel(st, lines))
    topbar(st)
    if st.help:
        help_overlay(st)
    del surf


def topbar(st: "Studio") -> None:
    pg, L = st.pg, st.layout
    x, y, w, h = L.top
    pg.draw.rect(st.surface, A.PANEL, L.top)
    mode = A.MODE_TITLES[st.mode]
    col = {"recording": A.BAD, "armed": A.WARN, "matching": A.WARN}.get(st.mode, A.TEXT)
    r = _text(st, f"perftime studio  ·  {st.s.scene_path.name}  ·  {mode}", (8 * L.ui, h / 2), 18, col, "midleft")
    lvl = {"error": A.BAD, "warn": A.WARN}.get(st.message_level, A.DIM)
    msg = st.message
    f = st._font(15 * L.ui)
    room = w - r.right - 20 * L.ui
    while msg and f.size(msg)[0] > room:
        msg = msg[:-4] + "…"
    _text(st, msg, (r.right + 16 * L.ui, h / 2), 15, lvl, "midleft")


def _path_points(st: "Studio") -> list:
    """Window points of the motion path (cached per path and layout)."""
    key = (st.s.path_version, st.s.target_spec, st.layout.scale, st.layout.ox, st.layout.oy)
    c = st.__dict__.get("_path_pts")
    if c is None or c[0] != key:
        c = (key, _pts(st, st.s.motion.screen))
        st._path_pts = c
    return c[1]


def canvas_static(st: "Studio") -> None:
    """The canvas as it stands between frames: viewport, other nodes' paths, the path, keys, the finished take and its match."""
    pg, L, s = st.pg, st.layout, st.s
    surf = st.surface
    surf.fill(A.BG, L.canvas)
    W, H = s.viewport
    tl = st.to_window(np.array([0.0, 0.0]))
    pg.draw.rect(surf, (28, 31, 39), (tl[0], tl[1], W * L.scale, H * L.scale))
    pg.draw.rect(surf, A.GRID, (tl[0], tl[1], W * L.scale, H * L.scale), 1)
    # other movable nodes, dim, to click on
    if st._cand_cache is None or st._cand_cache[0] is not s.motion:
        st._cand_cache = (s.motion, {k: v for k, v in s.candidate_paths().items() if k != s.target_name})
    for name, pts in st._cand_cache[1].items():
        _lines(st, A.PATH_DIM, pts, 1.5)
    m = s.motion
    i0, i1 = st._take_target_path()[1]
    pg.draw.lines(surf, A.PATH, False, _path_points(st), max(1, int(round(3 * L.ui))))
    if st.span is not None:
        _lines(st, A.SPANC, m.screen[i0 : i1 + 1], 7)
        a, b = st.span
        j0, j1 = np.searchsorted(m.t, [a, b]).clip(0, len(m.t) - 1)
        _lines(st, (170, 140, 255), m.screen[j0 : j1 + 1], 4)
    # keys: white diamonds, numbered
    keys = m.screen[s.key_index]
    r = 6 * L.ui
    for k, p in enumerate(st.to_window(keys)):
        sel = st.mode == A.SPAN and st.span_first == k
        poly = [(p[0], p[1] - r), (p[0] + r, p[1]), (p[0], p[1] + r), (p[0] - r, p[1])]
        pg.draw.polygon(surf, A.SEL if not sel else A.SPANC, poly)
        pg.draw.polygon(surf, (0, 0, 0), poly, 1)
    taken: list[np.ndarray] = []
    if st.mode not in (A.RECORDING, A.MATCHING) and s.state.take is not None:
        ts = st._timing_screen()
        _lines(st, A.TAKE, ts, 2)
        _match(st, s.pairs(), ts, numbers=True)
        taken = [q for pair in st._match_labels(ts, s.pairs()) for q in pair]
    # key numbers last, so no line crosses them, each placed clear of the match's numbers and of each other
    off = 14.0 / L.scale
    kl = label_positions(keys, np.tile([[0.7071, -0.7071]], (len(keys), 1)), off, 20.0 / L.scale, taken)
    for k, q in enumerate(st.to_window(kl)):
        _text(st, f"k{k}", q, 13, A.TEXT, "center", bg=(28, 31, 39))
    if st.mode == A.EDIT and st.pending is not None:
        side, i = st.pending
        p = (m.screen[i] if side == "motion" else st._timing_screen()[i])
        q = st.to_window(p)
        pg.draw.circle(surf, A.SEL, (int(q[0]), int(q[1])), int(8 * L.ui), 2)


def _live_points(st: "Studio", xs: np.ndarray) -> list:
    """Window points of the take in progress, converted once per sample (the take only grows)."""
    key = (st.take_started, st.layout.scale, st.layout.ox, st.layout.oy)
    c = st.__dict__.get("_live_pts")
    if c is None or c[0] != key or c[1] > xs.shape[0]:
        c = [key, 0, []]
        st._live_pts = c
    new = xs[c[1]:]
    c[1] = xs.shape[0]
    pts = _view_points(st, new[(new["flags"] & A.FLAG_VALID) != 0])
    if pts.shape[0]:
        c[2].extend(st.to_window(pts).tolist())
    return c[2]


def _view_points(st: "Studio", v: np.ndarray) -> np.ndarray:
    """Viewport pixels (n, 2) of take samples: as given, or a 3-D take's x, y mapped like its cursor."""
    if st.input.three_d:
        return np.column_stack([v["x"] * st.input.scale + st.input.offset[0],
                                v["y"] * st.input.scale + st.input.offset[1]]).astype(np.float64)
    return np.column_stack([v["x"], v["y"]]).astype(np.float64)


def canvas_dynamic(st: "Studio") -> None:
    """What moves every frame: the take being drawn and its live match, the ghost, the preview, cursors."""
    pg, L, s = st.pg, st.layout, st.s
    cx, cy, cw, ch = L.canvas
    surf = st.surface
    surf.set_clip(pg.Rect(L.canvas))
    m = s.motion
    if st.mode in (A.RECORDING, A.MATCHING):
        xs = st._samples_so_far()
        wp = _live_points(st, xs)
        if len(wp) >= 2:
            pg.draw.lines(surf, A.LIVE, False, wp, max(1, int(round(3 * L.ui))))
        if st.mode == A.RECORDING and st.live is not None and st.live.pairs:
            _match(st, [(mm, tt, c, False) for mm, tt, c in st.live.pairs], st.live.xy, numbers=True)
        if st.mode == A.RECORDING and st.live is not None:
            pp = st.to_window(m.screen[st.live.progress])
            pg.draw.circle(surf, A.LIVE, (int(pp[0]), int(pp[1])), int(9 * L.ui), 2)
    ts = st._timing_screen() if s.state.take is not None else np.zeros((0, 2))
    if st.mode == A.EDIT and st.drag is not None and st.drag_pos is not None:
        n, side = st.drag
        pts = m.screen if side == "motion" else ts
        rng = st._span_range() if side == "motion" else None
        j = st._nearest_sample(pts, st.drag_pos, rng)
        q = st.to_window(pts[j])
        pg.draw.circle(surf, A.SEL, (int(q[0]), int(q[1])), int(9 * L.ui), 2)
    # the target, where the preview (or the ghost while performing) has it
    if st.mode == A.RECORDING and st.ghost:
        p = st.to_window(s.position(st.ghost_time()))
        pg.draw.circle(surf, (120, 220, 255), (int(p[0]), int(p[1])), int(10 * L.ui))
        _text(st, f"animation at {st.speed:g}x", (p[0] + 12 * L.ui, p[1] + 12 * L.ui), 13, (120, 220, 255))
    elif st.mode not in (A.ARMED, A.RECORDING):
        if st.compare and s.result is not None:
            lo0, hi0 = s.time_range(False)
            t_orig = min(max(st.preview_t - s.time_range()[0] + lo0, lo0), hi0)
            q = st.to_window(s.position(t_orig, retimed=False))
            pg.draw.circle(surf, A.ORIG, (int(q[0]), int(q[1])), int(10 * L.ui), 2)
        p = st.to_window(s.position(st.preview_t))
        pg.draw.circle(surf, (255, 90, 160), (int(p[0]), int(p[1])), int(10 * L.ui))
        pg.draw.circle(surf, (0, 0, 0), (int(p[0]), int(p[1])), int(10 * L.ui), 1)
    # the input's cursor (a tablet's pen, the wand's 2-D position)
    if st.input.name != "mouse" and st.input.cursor is not None:
        c = st.to_window(np.array(st.input.cursor))
        pg.draw.circle(surf, A.SEL, (int(c[0]), int(c[1])), int(5 * L.ui), 1)
        pg.draw.line(surf, A.SEL, (c[0] - 9 * L.ui, c[1]), (c[0] + 9 * L.ui, c[1]))
        pg.draw.line(surf, A.SEL, (c[0], c[1] - 9 * L.ui), (c[0], c[1] + 9 * L.ui))
    if st.mode == A.ARMED:
        _text(st, "perform now: " + ("press and trace" if st.input.name == "mouse" else
                                      "pen down and trace" if st.input.has_contact else "Space starts"),
              (cx + cw / 2, cy + 14 * L.ui), 22, A.WARN, "midtop")
    surf.set_clip(None)


def _match(st: "Studio", pairs, take_xy: np.ndarray, numbers: bool = True) -> None:
    """Correspondences: a line between the two points, numbered markers on both, coloured by confidence."""
    pg, L, m = st.pg, st.layout, st.s.motion
    if not pairs or take_xy.shape[0] == 0:
        return
    labels = st._match_labels(take_xy, pairs)
    r = int(max(7, 10 * L.ui))
    f = st._font(13 * L.ui)
    for n, (mi, ti, conf, pinned) in enumerate(pairs):
        if ti >= take_xy.shape[0]:
            continue
        a = m.screen[mi]
        b = take_xy[ti]
        col = A.confidence_colour(conf)
        wa, wb = st.to_window(a), st.to_window(b)
        pg.draw.line(st.surface, (110, 110, 120), wa, wb, 1)
        sel = st.selected == n and st.mode == A.EDIT
        hov = st.hover is not None and st.hover[0] == n and st.mode == A.EDIT
        for p, lv, edge in ((a, labels[n][0], A.PATH), (b, labels[n][1], A.TAKE)):
            w = st.to_window(p)
            lab = st.to_window(lv)
            pg.draw.line(st.surface, edge, w, lab, 1)
            pg.draw.circle(st.surface, edge, (int(w[0]), int(w[1])), max(2, int(3 * L.ui)))
            if not numbers:
                continue
            c = (int(lab[0]), int(lab[1]))
            if pinned:
                pg.draw.rect(st.surface, col, (c[0] - r, c[1] - r, 2 * r, 2 * r))
            else:
                pg.draw.circle(st.surface, col, c, r)
            pg.draw.circle(st.surface, A.SEL if (sel or hov) else edge, c, r + (2 if sel else 0), 2 if (sel or hov) else 1) \
                if not pinned else pg.draw.rect(st.surface, A.SEL if (sel or hov) else edge,
                                                (c[0] - r, c[1] - r, 2 * r, 2 * r), 2 if (sel or hov) else 1)
            img = f.render(str(n), True, (0, 0, 0))
            st.surface.blit(img, img.get_rect(center=c))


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


def _timeline_x(st: "Studio"):
    x, y, w, h = st.layout.timeline
    lo, hi = st._timeline_range()
    mgn = 60 * st.layout.ui
    k = (w - 2 * mgn) / max(hi - lo, 1e-9)
    return lambda t: x + mgn + (t - lo) * k


def timeline_static(st: "Studio") -> None:
    """The timeline's lanes: original key times above, current ones below, linked; the span; seconds."""
    pg, L, s = st.pg, st.layout, st.s
    x, y, w, h = L.timeline
    surf = st.surface
    pg.draw.rect(surf, (27, 29, 36), L.timeline)
    pg.draw.line(surf, A.GRID, (x, y), (x + w, y))
    lo, hi = st._timeline_range()
    X = _timeline_x(st)
    y_old, y_new = y + 0.32 * h, y + 0.72 * h
    _text(st, "original", (x + 6 * L.ui, y_old), 13, A.DIM, "midleft")
    _text(st, "retimed" if s.result is not None else "current", (x + 6 * L.ui, y_new), 13, A.DIM, "midleft")
    pg.draw.line(surf, A.GRID, (X(lo), y_old), (X(hi), y_old))
    pg.draw.line(surf, A.GRID, (X(lo), y_new), (X(hi), y_new))
    old, new = s.key_times.tolist(), s.current_key_times().tolist()
    if st.span is not None:
        a, b = st.span
        wa, wb = s.warp(np.array([a, b])).tolist()
        pg.draw.rect(surf, (60, 50, 100), (X(a), y_old - 8 * L.ui, max(X(b) - X(a), 2), 16 * L.ui))
        pg.draw.rect(surf, (60, 50, 100), (X(wa), y_new - 8 * L.ui, max(X(wb) - X(wa), 2), 16 * L.ui))
    tick = 7 * L.ui
    for k, (o, n) in enumerate(zip(old, new)):
        xo, xn = X(o), X(n)
        pg.draw.line(surf, (90, 95, 110), (xo, y_old), (xn, y_new), 1)
        pg.draw.line(surf, A.ORIG, (xo, y_old - tick), (xo, y_old + tick), 2)
        col = A.SPANC if st.mode == A.SPAN and st.span_first == k else A.KEY
        pg.draw.line(surf, col, (xn, y_new - tick), (xn, y_new + tick), 2)
    step = _nice_step(hi - lo)
    for j in range(int(np.ceil(lo / step - 1e-9)), int(np.floor(hi / step + 1e-9)) + 1):
        t = round(j * step, 9) + 0.0  # integer steps: no "-0s", no 0.30000000000000004
        _text(st, f"{t:g}s", (X(t), y + h - 3 * L.ui), 12, A.DIM, "midbottom")


def timeline_dynamic(st: "Studio") -> None:
    """The playhead and the preview's state."""
    pg, L = st.pg, st.layout
    x, y, w, h = L.timeline
    p = _timeline_x(st)(st.ghost_time() if st.mode == A.RECORDING and st.ghost else st.preview_t)
    pg.draw.line(st.surface, (255, 90, 160), (p, y + 4), (p, y + h - 16 * L.ui), 2)
    st_txt = f"{st.preview_t:.2f} s  {'playing' if st.playing else 'paused'} {st.preview_speed:g}x" + \
        ("  loop" if st.loop else "") + ("  compare" if st.compare else "")
    _text(st, st_txt, (x + w - 6 * L.ui, y + 4 * L.ui), 13, A.DIM, "topright")


def _nice_step(span: float) -> float:
    raw = max(span, 1e-6) / 8
    mag = 10 ** np.floor(np.log10(raw))
    for f in (1, 2, 5, 10):
        if raw <= f * mag:
            return float(f * mag)
    return float(10 * mag)


def panel_lines(st: "Studio") -> list[tuple]:
    """The panel's rows as (text, colour, size, indent, action); repainted only when they change.

    ``action`` (or None) is what a click on the row does: ``("target", name)``, ``("view",)``, ``("method",)``.
    """
    s = st.s
    out: list[tuple] = []

    def line(text, colour=A.TEXT, size=15, indent=0.0, action=None):
        out.append((text, tuple(colour), size, indent, action))

    line("target (click one, or T)", A.DIM, 13)
    for name in s.candidates[:8]:
        cur = name == s.target_name
        line(("> " if cur else "   ") + name, A.TEXT if cur else A.DIM, 15, 4, ("target", name))
    if len(s.candidates) > 8:
        line(f"   … {len(s.candidates) - 8} more (T)", A.DIM, 13)
    line("", A.DIM, 6)
    line(f"view    {s.view_spec}  (V, O)", action=("view",))
    line(f"method  {s.method}  (M)", action=("method",))
    line(f"input   {st.input.name}")
    line(f"perform at {st.speed:g}x  ghost {'on' if st.ghost else 'off'}  ([ ] G)", A.TEXT, 14)
    line(f"retake  {st._span_text()}", A.TEXT if st.span else A.DIM, 14)
    line("", A.DIM, 6)
    r = s.result
    if r is not None:
        pairs = s.pairs()
        conf = [p[2] for p in pairs]
        line(f"{len(pairs)} correspondences, {sum(p[3] for p in pairs)} pinned")
        if conf:
            line(f"confidence  min {min(conf):.2f}  mean {np.mean(conf):.2f}", A.confidence_colour(min(conf)), 14)
        dev = r.deviation.get("max_pixels")
        if dev is not None:
            line(f"path deviation {dev:.1e} px", A.GOOD if dev < 1e-3 else A.WARN, 14)
        line(("unsaved" if s.unsaved else f"saved {s.last_saved.name}" if s.last_saved else ""),
             A.WARN if s.unsaved else A.GOOD, 14)
    line(f"undo {len(s._undo)}  redo {len(s._redo)}  (Ctrl+Z, Ctrl+Y)", A.DIM, 13)
    line("", A.DIM, 8)
    line("key   old s    new s", A.DIM, 13)
    old, new = s.key_times.tolist(), s.current_key_times().tolist()
    for k, (o, n) in enumerate(zip(old, new)):
        col = A.TEXT if abs(n - o) > 1e-6 else A.DIM
        line(f"k{k:<3d} {o:7.3f}  {n:7.3f}", col, 14)
    return out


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


def panel(st: "Studio", rows: list[tuple]) -> None:
    pg, L = st.pg, st.layout
    x, y, w, h = L.panel
    pg.draw.rect(st.surface, A.PANEL, L.panel)
    pad = 10 * L.ui
    cy = y + pad
    lh = 19 * L.ui
    hits = []
    for i, (text, colour, size, indent, action) in enumerate(rows):
        if cy > y + h - 3 * lh and i < len(rows) - 1:
            _text(st, f"… {len(rows) - i} more rows (enlarge the window)", (x + pad, cy), 13, A.DIM)
            break
        parts = wrap_to_width(text, st._font(size * L.ui), w - 2 * pad - indent) if text else [""]
        top = cy
        for j, part in enumerate(parts):
            if part:
                _text(st, part, (x + pad + indent + (12 * L.ui if j else 0), cy), size, colour)
            cy += lh * size / 15
        if action is not None:
            hits.append(((x, top, w, cy - top), action))
    st.panel_hits = hits
    _text(st, "H: help   Esc: leave mode   Q: quit", (x + pad, y + h - pad), 13, A.DIM, "bottomleft")


def help_overlay(st: "Studio") -> None:
    pg, L = st.pg, st.layout
    ov = pg.Surface((L.w, L.h), pg.SRCALPHA)
    ov.fill((10, 10, 14, 225))
    st.surface.blit(ov, (0, 0))
    x0, y0 = 40 * L.ui, 40 * L.ui
    _text(st, "perftime studio — keys and mouse", (x0, y0), 24, A.TEXT)
    y = y0 + 36 * L.ui
    kw = 190 * L.ui
    f = st._font(15 * L.ui)
    room = L.w - x0 - kw - 40 * L.ui
    for keys, what in A.HELP:
        _text(st, keys, (x0, y), 15, A.WARN)
        words, row = what.split(), ""
        for wd in words:
            if f.size(row + " " + wd)[0] > room and row:
                _text(st, row, (x0 + kw, y), 15, A.TEXT)
                y += 19 * L.ui
                row = wd
            else:
                row = (row + " " + wd).strip()
        _text(st, row, (x0 + kw, y), 15, A.TEXT)
        y += 24 * L.ui
    _text(st, "Any key or click closes this help.", (x0, y + 8 * L.ui), 14, A.DIM)
