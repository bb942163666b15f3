"""Pictures of a retiming: both paths with numbered correspondences, and old against new key times."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np


def plot_result(result, path: Path, title: str = "") -> Path:
    """Draw a retiming result to a PNG file, atomically (see :func:`render_plot`)."""
    from replay.csvfile import atomic_write_bytes

    atomic_write_bytes(Path(path), render_plot(result, title))
    return Path(path)


def render_plot(result, title: str = "") -> bytes:
    """Draw a retiming result as PNG bytes.

    Left: the motion path (blue, keys as dots) and the timing path
    (orange) in viewport pixels, y down as on screen, with each
    correspondence numbered on both and joined by a grey line.  Right: every
    key's new time against its old time.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m, tp, corr = result.motion, result.timing, result.correspondence
    span = getattr(result, "span", None)
    i0 = span.i0 if span is not None else 0  # a partial retake's pairs index its sub-path
    fig, (ax, cx, bx) = plt.subplots(1, 3, figsize=(19, 6), gridspec_kw={"width_ratios": [1.6, 1, 1]})
    ax.plot(m.screen[:, 0], m.screen[:, 1], color="#1f5fbf", lw=2, label="motion path")
    ax.plot(tp.screen[:, 0], tp.screen[:, 1], color="#e07b00", lw=1, alpha=0.85, label="performance (timing path)")
    key_t = np.unique([k.old for k in result.keys])
    ki = np.searchsorted(m.t, key_t).clip(0, len(m.t) - 1)
    ax.scatter(m.screen[ki, 0], m.screen[ki, 1], s=40, marker="D", facecolor="white", edgecolor="black", zorder=4,
               label="keys")
    off = 0.012 * max(m.view.width, m.view.height)
    for i, p in enumerate(corr.pairs):
        a, b = m.screen[p.motion + i0], tp.screen[p.timing]
        ax.plot([a[0], b[0]], [a[1], b[1]], color="grey", lw=0.8, ls="--", zorder=3)
        col = plt.cm.RdYlGn(0.15 + 0.7 * float(p.confidence))
        for q, edge, d in ((a, "#1f5fbf", -1), (b, "#e07b00", 1)):
            ax.scatter([q[0]], [q[1]], s=18, color=edge, zorder=5)
            ax.annotate(str(i), q, xytext=(q[0] + d * off, q[1] + d * off), fontsize=8, ha="center", va="center",
                        zorder=6, bbox=dict(boxstyle="round,pad=0.2", fc=col, ec=edge, lw=1.2),
                        arrowprops=dict(arrowstyle="-", color=edge, lw=0.6))
    W, H = m.view.width, m.view.height
    ax.set_xlim(0, W)
    ax.set_ylim(H, 0)
    ax.set_aspect("equal")
    ax.set_title(f"{title}\nview {m.view.name!r} {W}x{H} px, {len(corr.pairs)} correspondences ({corr.method})")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_xlabel("x (px)")
    ax.set_ylabel("y (px, down)")

    # progress along the path over time: the old animation, the performance, the retimed animation
    cx.plot(m.t, m.arc / m.arc[-1], color="#1f5fbf", lw=1.5, label="original animation")
    tsel = slice(corr.pairs[0].timing, corr.pairs[-1].timing + 1)
    ta = tp.arc[tsel] - tp.arc[corr.pairs[0].timing]
    cx.plot(tp.t[tsel] + result.offset, ta / max(ta[-1], 1e-12), color="#e07b00", lw=2.5, alpha=0.6,
            label="performance")
    cx.plot(result.warp(m.t), m.arc / m.arc[-1], color="#1a9641", lw=1.2, ls="--", label="retimed animation")
    for i, p in enumerate(corr.pairs):
        cx.axhline(m.arc[p.motion + i0] / m.arc[-1], color="grey", lw=0.4, alpha=0.5)
    cx.set_xlabel("time (s)")
    cx.set_ylabel("fraction of the path travelled")
    cx.set_title("timing: how far along the path, when")
    cx.legend(loc="lower right", fontsize=8)
    cx.grid(alpha=0.3)

    old = np.array([k.old for k in result.keys])
    new = np.array([k.new for k in result.keys])
    lo, hi = min(old.min(), new.min()), max(old.max(), new.max())
    bx.plot([lo, hi], [lo, hi], color="grey", ls=":", lw=1, label="unchanged")
    wt = np.linspace(result.warp.old[0], result.warp.old[-1], 400)
    bx.plot(wt, result.warp(wt), color="#1f5fbf", lw=1, alpha=0.6, label="time warp")
    fol = np.array([k.follows for k in result.keys])
    bx.scatter(old[~fol], new[~fol], s=25, color="black", zorder=3, label="keys")
    if np.any(fol):
        bx.scatter(old[fol], new[fol], s=25, facecolor="white", edgecolor="black", zorder=3,
                   label="keys that follow (inside another channel's segment)")
    bx.set_xlabel("old key time (s)")
    bx.set_ylabel("new key time (s)")
    bx.set_title(f"{len(result.keys)} keys; path deviation {result.deviation['max_pixels']:.1e} px")
    bx.legend(loc="upper left", fontsize=8)
    bx.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
