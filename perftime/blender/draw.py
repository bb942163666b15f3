"""Drawing the perform overlay: with Blender's ``gpu`` module in the viewport, or to a PNG.

Both draw the dictionary :meth:`perftime.blender.perform.PerformSession.overlay`
returns (region pixels, origin bottom-left): the motion path in grey with
numbered keys, the stroke in blue, and the correspondences as numbered
links coloured by confidence (red to green).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from perftime.blender.perform import confidence_colour

PATH_COLOUR = (0.75, 0.75, 0.75, 1.0)
KEY_COLOUR = (1.0, 0.6, 0.1, 1.0)
STROKE_COLOUR = (0.25, 0.55, 1.0, 1.0)


def draw_overlay_gpu(ov: dict) -> None:
    """Draw an overlay in the current 3D viewport region (a ``SpaceView3D`` ``POST_PIXEL`` handler).

    Needs a GPU context: it does nothing useful in ``blender --background``.
    """
    import blf
    import gpu
    from gpu_extras.batch import batch_for_shader

    shader = gpu.shader.from_builtin("UNIFORM_COLOR")
    gpu.state.blend_set("ALPHA")
    gpu.state.line_width_set(2.0)

    def strip(points: np.ndarray, colour) -> None:
        if len(points) < 2:
            return
        batch = batch_for_shader(shader, "LINE_STRIP", {"pos": [tuple(p) for p in points]})
        shader.uniform_float("color", colour)
        batch.draw(shader)

    strip(ov["path"], PATH_COLOUR)
    strip(ov["stroke"], STROKE_COLOUR)
    for a, b, c, _k in ov["links"]:
        batch = batch_for_shader(shader, "LINES", {"pos": [a, b]})
        shader.uniform_float("color", confidence_colour(c))
        batch.draw(shader)
    gpu.state.point_size_set(7.0)
    if ov["keys"]:
        batch = batch_for_shader(shader, "POINTS", {"pos": [p for _n, p in ov["keys"]]})
        shader.uniform_float("color", KEY_COLOUR)
        batch.draw(shader)
    font = 0
    blf.size(font, 13)
    for n, (x, y) in ov["keys"]:
        blf.color(font, *KEY_COLOUR)
        blf.position(font, x + 6, y + 6, 0)
        blf.draw(font, str(n))
    for a, b, c, k in ov["links"]:
        blf.color(font, *confidence_colour(c))
        blf.position(font, b[0] + 5, b[1] - 14, 0)
        blf.draw(font, str(k))
    blf.color(font, 1, 1, 1, 1)
    blf.position(font, 20, 30, 0)
    blf.draw(font, ov["status"])
    gpu.state.blend_set("NONE")
    gpu.state.line_width_set(1.0)
    gpu.state.point_size_set(1.0)


def render_overlay_png(ov: dict, width: int, height: int, path: str | Path, title: str = "",
                       background: str | Path | None = None) -> Path:
    """Draw an overlay to a PNG with matplotlib (the same geometry the viewport draws).

    Parameters
    ----------
    ov : dict
        From :meth:`PerformSession.overlay`.
    width, height : int
        Region size, pixels.
    background : path, optional
        An image of the view (e.g. a render through the camera) drawn under the overlay.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.set_facecolor((0.22, 0.22, 0.22))
    if background is not None:
        img = plt.imread(str(background))
        ax.imshow(img, extent=(0, width, 0, height), origin="upper", zorder=0)
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_xticks([])
    ax.set_yticks([])
    p = ov["path"]
    ax.plot(p[:, 0], p[:, 1], color=PATH_COLOUR[:3], lw=2)
    s = ov["stroke"]
    if len(s):
        ax.plot(s[:, 0], s[:, 1], color=STROKE_COLOUR[:3], lw=2)
    for a, b, c, k in ov["links"]:
        col = confidence_colour(c)[:3]
        ax.plot([a[0], b[0]], [a[1], b[1]], color=col, lw=1.5)
        ax.text(b[0] + 5, b[1] - 14, str(k), color=col, fontsize=9)
    for n, (x, y) in ov["keys"]:
        ax.plot([x], [y], "o", color=KEY_COLOUR[:3], ms=6)
        ax.text(x + 6, y + 6, str(n), color=KEY_COLOUR[:3], fontsize=10, weight="bold")
    ax.text(12, 14, ov["status"], color="white", fontsize=7)
    if title:
        ax.text(20, height - 30, title, color="white", fontsize=11)
    import io

    from atomicio import write_atomic

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=dpi, facecolor=fig.get_facecolor())
    plt.close(fig)
    write_atomic(out, png.getvalue())
    return out
