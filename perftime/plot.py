"""Pictures of a retiming: both paths with numbered correspondences, and old against new key times."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np


def plot_result(result, path: Path, title: str = "") -> Path:
    """Draw a retiming result to a PNG file, atomically (see :func:`render_plot`)."""
    from atomicio import write_atomic

    write_atomic(Path(path), render_plot(result, title))
    return Path(path)


def _normals(xy: np.ndarray) -> np.ndarray:
    """Unit normals of a polyline at each point (shape (n, 2)), pointing to its left on screen."""
    d = np.gradient(xy, axis=0) if xy.shape[0] > 1 else np.zeros_like(xy)
    n = np.column_stack([d[:, 1], -d[:, 0]])
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.where(ln > 1e-12, n / np.maximum(ln, 1e-12), np.array([[0.0, -1.0]]))


def place_labels(points: np.ndarray, normals: np.ndarray, taken: list[np.ndarray], gap: float,
                 avoid: np.ndarray | None = None) -> np.ndarray:
    """Positions for one label per point, beside it and clear of each other.

    Each label tries, in order, both sides of its point along ``normals`` at
    1, 1.8 and 2.6 times ``gap``; the first spot at least ``gap`` from every
    label placed so far (``taken``, extended in place) and from the ``avoid``
    points (the path itself) is kept, else the farthest-from-the-others one.

    Parameters
    ----------
    points, normals : ndarray, shape (n, 2)
        Anchor points and the directions to push labels along (pixels).
    taken : list of ndarray
        Label positions already placed; the new ones are appended.
    gap : float
        Least distance between two labels, pixels.
    avoid : ndarray, shape (m, 2), optional
        Points labels keep ``0.6 * gap`` away from.

    Returns
    -------
    ndarray, shape (n, 2)
    """
    out = np.zeros_like(points, dtype=np.float64)
    for i, (p, nrm) in enumerate(zip(points, normals)):
        best, best_d = None, -1.0
        for k in (1.0, 1.8, 2.6):
            for side in (1.0, -1.0):
                c = p + side * k * gap * nrm
                d = min((float(np.hypot(*(c - q))) for q in taken), default=np.inf)
                clear = d >= gap
                if avoid is not None and avoid.shape[0]:
                    clear = clear and float(np.min(np.hypot(*(avoid - c).T))) >= 0.6 * gap
                if clear:
                    best, best_d = c, np.inf
                    break
                if d > best_d:
                    best, best_d = c, d
            if best_d == np.inf:
                break
        out[i] = best
        taken.append(best)
    return out


def render_plot(result, title: str = "") -> bytes:
    """Draw a retiming result as PNG bytes.

    Four panels.  Top left: the motion path (blue) in the view, each key
    time a numbered diamond (K0, K1, ...), each correspondence a numbered
    box.  Top right: the performance (orange) in the same pixels with the
    same numbers, so the pair numbered 7 is where the take was when the
    animation was at the motion path's 7.  A number's fill is that
    correspondence's confidence (colour bar).  Bottom left: how far along
    the path, when (original, performance, retimed).  Bottom right: every
    key time's new time against its old one, numbered as on the path.
    Labels are placed beside their points and never on top of each other.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import ListedColormap, Normalize

    m, tp, corr = result.motion, result.timing, result.correspondence
    span = getattr(result, "span", None)
    i0 = span.i0 if span is not None else 0  # a partial retake's pairs index its sub-path
    W, H = m.view.width, m.view.height
    blue, orange = "#1f5fbf", "#d9480f"
    cmap = plt.cm.RdYlGn
    fig, axes = plt.subplots(2, 2, figsize=(16, 10.5), gridspec_kw={"height_ratios": [1.15, 1]})
    (ax, px), (cx, bx) = axes
    gap = 0.03 * max(W, H)

    # key times: the keys of every driving channel, one diamond per distinct time
    key_t = np.unique([k.old for k in result.keys])
    channels = sorted({k.channel for k in result.keys})
    ki = np.searchsorted(m.t, key_t).clip(0, len(m.t) - 1)
    mp, tpp = m.screen[[p.motion + i0 for p in corr.pairs]], tp.screen[[p.timing for p in corr.pairs]]
    conf = np.array([float(p.confidence) for p in corr.pairs])
    m_norm, t_norm = _normals(m.screen), _normals(tp.screen)

    def boxes(axis, pts, lab_xy, edge):
        for i, (q, lq) in enumerate(zip(pts, lab_xy)):
            axis.plot([q[0], lq[0]], [q[1], lq[1]], color=edge, lw=0.7, zorder=4)
            axis.scatter([q[0]], [q[1]], s=14, color=edge, zorder=5)
            axis.text(lq[0], lq[1], str(i), fontsize=8, ha="center", va="center", zorder=7,
                      bbox=dict(boxstyle="round,pad=0.25", fc=cmap(0.1 + 0.8 * conf[i]), ec=edge, lw=1.0))

    # top left: the motion path, its keys and the correspondences' points on it
    ax.plot(m.screen[:, 0], m.screen[:, 1], color=blue, lw=2, zorder=2, label="motion path")
    taken: list[np.ndarray] = []
    klab = place_labels(m.screen[ki], -m_norm[ki], taken, gap, avoid=m.screen[:: max(1, len(m.t) // 400)])
    ax.scatter(m.screen[ki, 0], m.screen[ki, 1], s=46, marker="D", facecolor="white", edgecolor="black", zorder=6,
               label=f"{len(key_t)} key times K0-K{len(key_t) - 1} ({len(result.keys)} keys in "
                     f"{len(channels)} channel{'s' if len(channels) != 1 else ''})")
    for j, (q, lq) in enumerate(zip(m.screen[ki], klab)):
        ax.text(lq[0], lq[1], f"K{j}", fontsize=8, ha="center", va="center", color="black", fontweight="bold",
                zorder=7, bbox=dict(boxstyle="square,pad=0.15", fc="white", ec="none", alpha=0.8))
    boxes(ax, mp, place_labels(mp, m_norm[[p.motion + i0 for p in corr.pairs]], taken, gap,
                               avoid=m.screen[:: max(1, len(m.t) // 400)]), blue)
    ax.plot([], [], ls="none", marker="s", mfc=cmap(0.9), mec=blue, label="correspondence N (fill: confidence)")
    # top right: the performance, with the same numbers
    px.plot(tp.screen[:, 0], tp.screen[:, 1], color=orange, lw=1.5, zorder=2, label="performance (timing path)")
    px.plot(m.screen[:, 0], m.screen[:, 1], color=blue, lw=1, alpha=0.25, zorder=1, label="motion path (for reference)")
    boxes(px, tpp, place_labels(tpp, t_norm[[p.timing for p in corr.pairs]], [], gap,
                                avoid=tp.screen[:: max(1, len(tp.t) // 400)]), orange)
    for axis, name in ((ax, "motion path"), (px, "performance")):
        axis.set_xlim(0, W)
        axis.set_ylim(H, 0)
        axis.set_aspect("equal")
        axis.set_xlabel("x (px)")
        axis.set_ylabel("y (px, down)")
        axis.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8, frameon=False)
    ax.set_title(f"{title}\nmotion path in view {m.view.name!r} ({W}x{H} px): keys and "
                 f"{len(corr.pairs)} correspondences ({corr.method})", fontsize=10)
    px.set_title(f"performance: the same {len(corr.pairs)} correspondences, numbered alike", fontsize=10)
    shown = ListedColormap(cmap(np.linspace(0.1, 0.9, 256)))  # the fills' range of the colour map
    cb = fig.colorbar(ScalarMappable(Normalize(0, 1), cmap=shown), ax=px, fraction=0.03, pad=0.02)
    cb.set_label("confidence of a correspondence (its number's fill)", fontsize=8)

    # bottom left: progress along the path over time
    cx.plot(m.t, m.arc / m.arc[-1], color=blue, lw=1.5, label="original animation")
    tsel = slice(corr.pairs[0].timing, corr.pairs[-1].timing + 1)
    ta = tp.arc[tsel] - tp.arc[corr.pairs[0].timing]
    cx.plot(tp.t[tsel] + result.offset, ta / max(ta[-1], 1e-12), color=orange, lw=2.5, alpha=0.6,
            label="performance")
    cx.plot(result.warp(m.t), m.arc / m.arc[-1], color="#1a9641", lw=1.2, ls="--", label="retimed animation")
    cx.set_xlabel("time (s)")
    cx.set_ylabel("fraction of the path travelled")
    cx.set_title("timing: how far along the path, when", fontsize=10)
    cx.legend(loc="lower right", fontsize=8)
    cx.grid(alpha=0.3)

    # bottom right: new against old time, one point per key time, numbered as on the path
    new_of = {}
    fol = {}
    for k in result.keys:
        new_of.setdefault(k.old, k.new)
        fol[k.old] = fol.get(k.old, True) and k.follows
    old = key_t
    new = np.array([new_of[t] for t in key_t])
    follows = np.array([fol[t] for t in key_t])
    lo, hi = min(old.min(), new.min()), max(old.max(), new.max())
    bx.plot([lo, hi], [lo, hi], color="grey", ls=":", lw=1, label="unchanged")
    wt = np.linspace(result.warp.old[0], result.warp.old[-1], 400)
    bx.plot(wt, result.warp(wt), color=blue, lw=1, alpha=0.6, label="time warp")
    bx.scatter(old[~follows], new[~follows], s=28, color="black", zorder=3, label="key time")
    if np.any(follows):
        bx.scatter(old[follows], new[follows], s=28, facecolor="white", edgecolor="black", zorder=3,
                   label="key time that follows (inside another channel's segment)")
    for j, (a, b) in enumerate(zip(old, new)):
        bx.annotate(f"K{j}", (a, b), xytext=(4, -10), textcoords="offset points", fontsize=7)
    bx.set_xlabel("old key time (s)")
    bx.set_ylabel("new key time (s)")
    bx.set_title(f"{len(key_t)} key times ({len(result.keys)} keys); path deviation "
                 f"{result.deviation['max_pixels']:.1e} px", fontsize=10)
    bx.legend(loc="upper left", fontsize=8)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
