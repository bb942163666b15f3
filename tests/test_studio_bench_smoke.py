"""The studio's frame-time benchmark still runs (its figures are not checked: no timing in unit tests)."""

import os
import re
import sys
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def test_bench_studio_quick_prints_its_figures(capsys):
    from benchmarks import bench_studio

    assert bench_studio.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"take of \d+ samples over \d+ frames, \d+ correspondences", out)
    for label in ("recording frames", "idle frames (ref)", "ratio of medians", "pen-up frame"):
        assert label in out, label
