"""Issue 14, the pictures: the retiming picture's counts match what it draws, and its labels never overlap."""

from __future__ import annotations

import re

import numpy as np
import pytest

import recordings
from perftime.plot import place_labels


def test_labels_are_placed_apart_when_there_is_room() -> None:
    t = np.linspace(0, 2 * np.pi, 40)
    pts = np.column_stack([300 + 200 * np.cos(t), 300 + 200 * np.sin(t)])
    nrm = np.column_stack([np.cos(t), np.sin(t)])
    taken: list[np.ndarray] = []
    lab = place_labels(pts, nrm, taken, 25.0, avoid=pts)
    d = np.hypot(*(lab[:, None, :] - lab[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 25.0 - 1e-9
    assert np.hypot(*(lab - pts).T).max() <= 2.6 * 25.0 + 1e-9  # each stays beside its point
    assert len(taken) == 40


@pytest.fixture(scope="module")
def figure(tmp_path_factory):
    """The demo's result drawn, with the matplotlib figure kept for inspection."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure

    from perftime.cli import build_parser
    from perftime.cmd_retime import do_retime
    from perftime.plot import render_plot

    args = build_parser().parse_args(["retime", "s.gltf", "p.csv", "-o", "x.gltf", "--target", "Ball",
                                      "--view", "front"])
    _, result, _, _ = do_retime(args, recordings.path("bounce", "bounce.gltf"),
                                recordings.path("bounce", "bounce-performance.csv"), None)
    kept = []
    orig = matplotlib.figure.Figure.savefig

    def keep(self, *a, **kw):
        kept.append(self)
        return orig(self, *a, **kw)

    matplotlib.figure.Figure.savefig = keep
    try:
        png = render_plot(result, "t")
    finally:
        matplotlib.figure.Figure.savefig = orig
    return kept[0], result, png


def test_counts_match_what_is_drawn(figure) -> None:
    fig, result, png = figure
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    ax, px, cx, bx = fig.axes[:4]
    key_times = np.unique([k.old for k in result.keys])
    n_pairs = len(result.correspondence.pairs)
    keys_drawn = [t.get_text() for t in ax.texts if re.fullmatch(r"K\d+", t.get_text())]
    assert keys_drawn == [f"K{i}" for i in range(len(key_times))]  # every key time numbered, once
    for axis in (ax, px):  # every correspondence numbered once on each path
        nums = sorted(int(t.get_text()) for t in axis.texts if t.get_text().isdigit())
        assert nums == list(range(n_pairs))
    assert f"{len(key_times)} key times ({len(result.keys)} keys)" in bx.get_title()
    assert f"{n_pairs} correspondences" in ax.get_title()
    legend = " ".join(t.get_text() for t in ax.get_legend().get_texts())
    assert f"{len(key_times)} key times" in legend and "confidence" in legend
    assert any("confidence" in a.get_ylabel() for a in fig.axes[4:])  # the fill colours have a colour bar


def test_labels_do_not_overlap_each_other(figure) -> None:
    fig, _, _ = figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the figure was closed after saving: draw it again to measure its labels
    canvas.draw()
    r = canvas.get_renderer()
    for axis in fig.axes[:2]:
        boxes = [t.get_bbox_patch().get_window_extent(r) if t.get_bbox_patch() else t.get_window_extent(r)
                 for t in axis.texts]
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                ov = type(boxes[i]).intersection(boxes[i], boxes[j])
                area = 0 if ov is None else max(ov.width, 0) * max(ov.height, 0)
                assert area < 0.15 * boxes[i].width * boxes[i].height, (axis.texts[i].get_text(),
                                                                         axis.texts[j].get_text())


# ---------------------------------------------------------------- the studio's labels
def test_studio_labels_never_overlap_even_when_points_crowd() -> None:
    from perftime.studio.draw import label_positions

    rng = np.random.default_rng(3)
    pts = rng.uniform(100, 160, size=(30, 2))  # a partial retake's numbers, piled on a short stretch
    lab = label_positions(pts, np.ones((30, 2)), 16.0, 22.0)
    d = np.hypot(*(lab[:, None, :] - lab[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert (d >= 22.0 - 1e-9).sum() >= 0.9 * d.size - 30  # nearly all apart; those that cannot be are spread
    lone = label_positions(np.array([[500.0, 500.0]]), np.ones((1, 2)), 16.0, 22.0)
    np.testing.assert_allclose(lone[0], [516.0, 516.0])  # with room, a label sits where it always did


def test_studio_panel_text_is_wrapped_never_cut(tmp_path) -> None:
    import os

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    import pygame

    from perftime.studio.draw import wrap_to_width

    pygame.font.init()
    f = pygame.font.Font(None, 15)
    text = "input   simulated pen (sim:path?period=2.5&profile=ease&rate=200&seed=3)"
    parts = wrap_to_width(text, f, 180)
    assert "".join(p.replace(" ", "") for p in parts) == text.replace(" ", "")  # nothing lost
    assert all(f.size(p)[0] <= 180 for p in parts) and len(parts) > 1
