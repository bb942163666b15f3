"""Editing a correspondence: pins are honoured, the rest is recomputed around them; ``--pin`` uses it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from benchmarks.bench_correspondence_accuracy import make_case
from retime.correspondence import METHODS, correspond
from retime.editing import CorrespondenceEditor
from retime.errors import CorrespondenceError
from retime.paths import TimingPath, motion_path
from retime.retime import RetimeOptions, retime_animation
from retime.performance import Performance

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wave():
    case = make_case("wave", "all", 0)
    mp = motion_path(case.scene, case.scene.animations[0], case.target, lambda w: case.view, 1500)
    return case, mp, TimingPath.from_arrays(case.t, case.xy)


def _key_times(case, mp, corr):
    res = retime_animation(case.scene, case.scene.animations[0], case.target, Performance(case.t, case.xy),
                           RetimeOptions(samples=1500), view_factory=lambda w: case.view, correspondence=corr, motion=mp, measure=False)
    return res, np.array([k.new for k in res.keys]) - res.offset


@pytest.mark.parametrize("method", METHODS)
def test_pins_are_honoured_by_every_method(wave, method):
    case, mp, tp = wave
    # pin two keys to deliberately wrong performance times
    k1, k2 = case.key_old[2], case.key_old[6]
    i1, i2 = int(np.argmin(abs(mp.t - k1))), int(np.argmin(abs(mp.t - k2)))
    j1, j2 = int(0.2 * len(tp.t)), int(0.8 * len(tp.t))
    corr = correspond(method, mp, tp, pins=[(i2, j2), (i1, j1)])
    pinned = [(p.motion, p.timing) for p in corr.pairs if p.pinned]
    assert pinned == [(i1, j1), (i2, j2)]
    corr.validate(len(mp.t), len(tp.t))
    res, new = _key_times(case, mp, corr)
    assert new[2] == pytest.approx(tp.t[j1], abs=1e-9)
    assert new[6] == pytest.approx(tp.t[j2], abs=1e-9)
    assert np.all(np.diff(new) > 0)


def test_editor_add_move_remove(wave):
    case, mp, tp = wave
    ed = CorrespondenceEditor(mp, tp)
    n0 = len(ed)
    base = [(p.motion, p.timing) for p in ed.correspondence.pairs]
    # add: numbered on both paths, in order
    num = ed.add_times(case.key_old[3], 0.4 * case.duration)
    p = ed.correspondence.pairs[num]
    assert p.pinned and mp.t[p.motion] == pytest.approx(case.key_old[3], abs=2e-3)
    assert tp.t[p.timing] == pytest.approx(0.4 * case.duration, abs=0.01)
    assert all(a.motion < b.motion and a.timing < b.timing
               for a, b in zip(ed.correspondence.pairs[:-1], ed.correspondence.pairs[1:]))
    assert ed.number_of(motion=p.motion) == num and ed.number_of(timing=p.timing) == num
    # move it along the take
    num2 = ed.move(num, timing=p.timing + 10)
    q = ed.correspondence.pairs[num2]
    assert q.pinned and q.motion == p.motion and q.timing == p.timing + 10
    assert ed.pins == [(p.motion, p.timing + 10)]
    # a pin that crosses another is refused, and nothing changes
    before = list(ed.correspondence.pairs)
    with pytest.raises(CorrespondenceError, match="same order"):
        ed.add(p.motion + 50, p.timing - 40)
    assert ed.correspondence.pairs == before
    # remove the pin: back to the automatic match
    ed.remove(num2)
    assert ed.pins == [] and [(a.motion, a.timing) for a in ed.correspondence.pairs] == base
    # remove an automatic pair: suppressed
    ed.remove(5)
    assert len(ed) == n0 - 1
    with pytest.raises(CorrespondenceError, match="end of the match"):
        ed.remove(0)
    with pytest.raises(CorrespondenceError, match="numbered 0"):
        ed.remove(10_000)
    with pytest.raises(CorrespondenceError, match="outside the take"):
        ed.add_times(case.key_old[3], case.duration + 5)


def test_moving_an_end_moves_the_match_on_the_take(wave):
    case, mp, tp = wave
    ed = CorrespondenceEditor(mp, tp)
    end = len(ed) - 1
    j = ed.correspondence.pairs[end].timing - 30
    num = ed.move(end, timing=j)
    assert num == len(ed) - 1
    last = ed.correspondence.pairs[-1]
    assert last.pinned and last.motion == len(mp.t) - 1 and last.timing == j
    res, new = _key_times(case, mp, ed.correspondence)
    assert new[-1] == pytest.approx(tp.t[j], abs=1e-9)


def test_moving_the_start_keeps_it_where_the_user_put_it(wave):
    # a pinned end of the match is the user's: the default method's reading of where the pen leaves the
    # start (or comes to rest at the end) must not move it
    case, mp, tp = wave
    ed = CorrespondenceEditor(mp, tp)
    j = ed.correspondence.pairs[0].timing + 25
    ed.move(0, timing=j)
    assert ed.correspondence.pairs[0].pinned
    res, new = _key_times(case, mp, ed.correspondence)
    assert new[0] == pytest.approx(tp.t[j], abs=1e-9)


def test_cli_pin_goes_through_the_editor(tmp_path):
    from perftime.cli import main

    src = ROOT / "recordings" / "bounce"
    scene = tmp_path / "bounce.gltf"
    for f in ("bounce.gltf", "bounce.bin"):
        shutil.copy(src / f, tmp_path / f)
    perf = src / "bounce-performance.csv"
    rep = tmp_path / "r.json"
    rc = main(["retime", str(scene), str(perf), "-o", str(tmp_path / "out.gltf"), "-q",
               "--pin", "1.0:1.5", "--pin", "3.0:3.2", "--report", str(rep)])
    assert rc == 0
    r = json.loads(rep.read_text())
    pins = [(c["motion"]["time"], c["timing"]["time"]) for c in r["correspondences"] if c["pinned"]]
    assert len(pins) == 2
    np.testing.assert_allclose(pins, [(1.0, 1.5), (3.0, 3.2)], atol=0.02)
    keys = [k["new"] for k in r["keys"] if k["channel"] == r["keys"][0]["channel"]]
    assert np.all(np.diff(keys) > 0)
    # crossing pins are a user error, not a crash
    rc = main(["retime", str(scene), str(perf), "-o", str(tmp_path / "o2.gltf"), "-q",
               "--pin", "1.0:3.0", "--pin", "3.0:1.0"])
    assert rc != 0


def test_snapshot_and_restore_bring_an_edit_back(wave):
    case, mp, tp = wave
    ed = CorrespondenceEditor(mp, tp)
    before = ed.snapshot()
    pairs0 = [(p.motion, p.timing, p.pinned) for p in ed.correspondence.pairs]
    ed.add_times(case.key_old[3], 0.4 * case.duration)
    ed.remove(next(i for i, p in enumerate(ed.correspondence.pairs[1:-1], 1) if not p.pinned))
    ed.correspondence  # matched again now, so the snapshot holds it
    after = ed.snapshot()
    assert after[0] and after != before
    ed.restore(*before)
    assert ed.pins == [] and [(p.motion, p.timing, p.pinned) for p in ed.correspondence.pairs] == pairs0
    ed.restore(after[0], after[1])  # without a correspondence: matched again from the pins and removals
    assert ed.snapshot()[:2] == after[:2]
    assert [(p.motion, p.timing) for p in ed.correspondence.pairs] == [(p.motion, p.timing) for p in after[2].pairs]
