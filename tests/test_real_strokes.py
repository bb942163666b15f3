"""The real-stroke fidelity cases (benchmarks/real_strokes.py): fixture, truth, case builder, bench smoke run.

No accuracy target is put on the retimer here; the DTW baseline is only checked to give finite times.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import real_strokes as rs  # noqa: E402
from benchmarks.fidelity_scenes import _xyz  # noqa: E402

PROVENANCE = rs.FIXTURES / "PROVENANCE.txt"


def _stroke(t, xy, set_="omniglot-mouse", canvas=rs.OMNIGLOT_CANVAS) -> rs.Stroke:
    return rs.Stroke(set_, "hand-made", 0, np.asarray(t, float), np.asarray(xy, float), canvas)


# --------------------------------------------------------------------------- the fixture
def test_the_fixture_loads_and_matches_its_provenance() -> None:
    doc = json.loads(rs.OMNIGLOT_FILE.read_text(encoding="utf-8"))
    prov = PROVENANCE.read_text(encoding="utf-8")
    assert doc["meta"]["commit"] in prov and "github.com/brendenlake/omniglot" in prov
    assert (rs.FIXTURES / "LICENSE.omniglot.MIT").read_text(encoding="utf-8").startswith("The MIT License")
    recs = doc["strokes"]
    assert len(recs) == 200 and "200 single pen strokes" in prov
    zips = [r["zip"] for r in recs]
    assert zips.count("strokes_background_small1.zip") == 100 and zips.count("strokes_background_small2.zip") == 100
    assert len({(r["source"], r["stroke"]) for r in recs}) == 200
    for r in recs:
        alphabet, character, name = r["source"].split("/")
        assert character.startswith("character") and name.endswith(".txt"), r["source"]
    strokes = rs.load_omniglot()
    assert len(strokes) == 200 and {s.set for s in strokes} == {"omniglot-mouse"}
    pen = rs.penpartner_strokes()
    assert [s.t.shape[0] for s in pen] == [142, 604] and "142 and 604 samples" in prov
    for s in strokes + pen:
        assert rs.disqualification(rs.clean(s)) is None, s.name
    assert len(rs.all_strokes()) == 202


def test_the_fixture_keeps_the_source_numbers() -> None:
    """The first stroke's first lines as they are in Balinese/character01/0108_03.txt (small1 zip)."""
    first = json.loads(rs.OMNIGLOT_FILE.read_text(encoding="utf-8"))["strokes"][0]
    assert first["source"] == "Balinese/character01/0108_03.txt" and first["stroke"] == 0
    assert first["xyt"][:3] == [[40.947256, -23.89797, 0], [40.161801, -23.89797, 55], [39.376346, -24.683425, 65]]


def test_parse_omniglot_reads_start_lines_and_breaks() -> None:
    text = "START\n1.5,-2.25,0\n2,-3,10\nBREAK\n4,5,20\n4,6,31\n7.125,8,40\nBREAK\n"
    assert rs.parse_omniglot(text) == [[[1.5, -2.25, 0], [2.0, -3.0, 10]], [[4.0, 5.0, 20], [4.0, 6.0, 31],
                                                                             [7.125, 8.0, 40]]]


# --------------------------------------------------------------------------- cleaning and qualifying
def test_cleaning_keeps_the_last_of_a_timestamp_and_drops_a_stale_mousedown() -> None:
    x = np.arange(40.0) * 2.0
    xy = np.column_stack([x, np.zeros(40)])
    xy = np.vstack([[[-50.0, 30.0]], xy])  # a stale mousedown position far from the stroke
    t = np.concatenate([[0.0], 0.1 + 0.01 * np.arange(40)])
    t[5] = t[4]  # samples 4 and 5 share a timestamp: sample 5 is kept
    c = rs.clean(_stroke(t, xy))
    assert c.t.shape[0] == 39 and c.t[0] == pytest.approx(0.1)
    assert np.all(np.diff(c.t) > 0) and not np.any(np.all(c.xy == xy[4], axis=1))
    assert np.any(np.all(c.xy == xy[5], axis=1))


def test_disqualification_names_the_reason() -> None:
    t = np.linspace(0, 1, 40)
    line = np.column_stack([np.linspace(0, 80, 40), np.zeros(40)])
    assert rs.disqualification(_stroke(t, line)) is None
    assert "samples" in rs.disqualification(_stroke(t[:20], line[:20]))
    assert "in time" in rs.disqualification(_stroke(t * 0.4, line))
    assert "arc" in rs.disqualification(_stroke(t, line * 0.5))
    assert rs.disqualification(_stroke(t, line * 0.5, canvas=65.0)) is None  # 40 mm on a 65 mm tablet
    assert "distinct" in rs.disqualification(_stroke(t, np.repeat(line[::4], 4, axis=0)[:40]))
    back = t.copy()
    back[10] = back[8]
    assert "backwards" in rs.disqualification(_stroke(back, line))


# --------------------------------------------------------------------------- the truth
def test_a_pen_still_at_the_start_leaves_one_interval_before_its_second_report() -> None:
    """A mouse reports at the start, stands still 0.5 s (no events), then moves at 10 ms a report."""
    n = 50
    t = np.concatenate([[0.0], 0.5 + 0.01 * np.arange(n - 1)])
    xy = np.column_stack([3.0 * np.arange(n), np.zeros(n)])
    case = rs.make_case(rs.clean(_stroke(t, xy)))
    assert case.kinds[0] == "start" and case.truth[0] == pytest.approx(0.49, abs=1e-12)
    assert case.kinds[-1] == "end" and case.truth[-1] == pytest.approx(t[-1], abs=1e-12)
    # a pass key on the moving part: the time of its sample
    inner = case.truth[1:-1]
    j = case.key_points[1:-1]
    assert np.allclose(inner, t[j], atol=1e-12)


def test_a_dwell_in_the_middle_is_timed_at_its_middle() -> None:
    # a mouse: one report at P_2 at 0.02 s, then silence until 0.52 s -> it stood there until 0.51 s
    t = np.array([0.0, 0.01, 0.02, 0.52, 0.53, 0.54])
    xy = np.column_stack([np.arange(6.0), np.zeros(6)])
    P, tf, tl = rs.merge_points(t, xy)
    leave = rs.leave_times(tf, tl, rs.sample_interval(t))
    assert rs.sample_interval(t) == pytest.approx(0.01)
    assert rs.key_truth(tf, leave, np.array([0, 2, 5]))[1] == pytest.approx(0.5 * (0.02 + 0.51))
    # a streaming tablet: reports at P_2 from 0.02 s to 0.42 s, every 10 ms
    t2 = np.round(np.arange(47) * 0.01, 10)
    x2 = np.concatenate([[0.0, 1.0], np.full(41, 2.0), [3.0, 4.0, 5.0, 6.0]])
    P, tf, tl = rs.merge_points(t2, np.column_stack([x2, np.zeros(47)]))
    assert P.shape[0] == 7 and tf[2] == pytest.approx(0.02) and tl[2] == pytest.approx(0.42)
    leave = rs.leave_times(tf, tl, rs.sample_interval(t2))
    assert leave[2] == pytest.approx(0.42)
    truth = rs.key_truth(tf, leave, np.array([0, 2, 6]))
    assert truth[1] == pytest.approx(0.22)
    assert truth[0] == pytest.approx(0.0) and truth[2] == pytest.approx(0.46)


def test_a_pen_that_runs_one_pixel_past_a_turn_and_back_is_one_visit_timed_at_its_middle() -> None:
    # a mouse reaches x = 5 at 0.04 s, steps on to x = 6, stands still (no reports) until it comes back at 0.40 s
    t = np.array([0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.40, 0.41, 0.42, 0.43, 0.44])
    x = np.array([1.0, 2, 3, 4, 5, 6, 5, 4, 3, 2, 1])
    xy = np.column_stack([x, np.zeros_like(x)])
    truth, again = rs.visit_truth(t, xy, np.array([0, 4, 10]), 0.01, 1.01 * rs.quantum(xy))
    # the visit runs from the neighbour a pixel before (0.03 s) to the one a pixel after on the way back (0.41 s):
    # its middle is the middle of the turn, not the first report at the point (0.04 s)
    assert truth[1] == pytest.approx(0.5 * (0.03 + 0.41))
    assert not again[1]  # (the ends are: the pen comes back to x = 1)
    assert again[0] and again[2]
    # the same point passed again after going far away: ambiguous
    t2 = np.arange(30) * 0.01
    x2 = np.concatenate([np.arange(10.0), np.arange(10.0, 0.0, -1.0), np.arange(0.0, 10.0)])
    xy2 = np.column_stack([x2, np.zeros(30)])
    _, again2 = rs.visit_truth(t2, xy2, np.array([0, 5, 29]), 0.01, 1.01 * rs.quantum(xy2))
    assert again2[1]  # x = 5 is passed three times


def test_a_continuous_stream_is_timed_at_its_samples() -> None:
    n = 120
    t = 3.0 + 0.008 * np.arange(n)
    a = np.linspace(0, 1.5 * np.pi, n)
    xy = np.column_stack([40 * np.cos(a), 40 * np.sin(a)])
    case = rs.make_case(rs.clean(_stroke(t, xy, "penpartner-pen", 65.0)))
    assert np.allclose(case.truth, t[case.key_points] - t[0], atol=1e-9)
    assert case.truth[0] == 0.0 and case.kinds[0] == "start"


def test_keys_take_the_eighths_the_corner_and_the_ends() -> None:
    # an L: 40 points right, then 40 up; the bend at point 40
    P = np.vstack([np.column_stack([np.arange(41.0), np.zeros(41)]),
                   np.column_stack([np.full(40, 40.0), np.arange(1.0, 41.0)])])
    keys, kinds = rs.choose_keys(P)
    assert keys[0] == 0 and keys[-1] == P.shape[0] - 1
    assert kinds[0] == "start" and kinds[-1] == "end"
    assert kinds.count("corner") == 1 and keys[kinds.index("corner")] == 40
    assert np.all(np.diff(keys) >= rs.MIN_KEY_GAP)
    # the 1/8 points: 10, 20, 30, (40 = the corner), 50, 60, 70
    assert [int(k) for k, kd in zip(keys, kinds) if kd == "pass"] == [10, 20, 30, 50, 60, 70]


def test_a_key_too_near_the_last_gives_way_to_the_last() -> None:
    # 21 points 1 apart, then a last step of 20/7: the 7/8 point of the arc is point 20, next to the end (21)
    P = np.vstack([np.column_stack([np.arange(21.0), np.zeros(21)]), [[20.0 + 20.0 / 7.0, 0.0]]])
    keys, kinds = rs.choose_keys(P)
    assert keys[-1] == 21 and kinds[-1] == "end"
    assert 20 not in keys and 17 in keys  # 6/8 of the arc: point 17 stays
    assert np.all(np.diff(keys) >= rs.MIN_KEY_GAP)


# --------------------------------------------------------------------------- the cases
@pytest.fixture(scope="module")
def three_cases() -> list[rs.RealCase]:
    strokes = rs.all_strokes()
    return [rs.make_case(s) for s in (strokes[0], strokes[117], strokes[-1])]


def test_the_key_points_lie_on_the_motion_path_at_the_key_times(three_cases) -> None:
    for case in three_cases:
        P, _, _ = rs.merge_points(case.stroke.t, case.stroke.xy)
        idx = np.searchsorted(case.motion.t, case.knots)
        assert np.allclose(case.motion.t[idx], case.knots, atol=1e-9)
        want = case.motion.view.project(_xyz(P[case.key_points]))
        assert np.max(np.linalg.norm(case.motion.screen[idx] - want, axis=1)) < 1e-6, case.name
        assert np.allclose(case.knots, rs.OLD_SPACING * np.arange(case.knots.shape[0]))
        assert case.kinds[0] == "start" and case.kinds[-1] == "end"
        assert set(case.kinds) <= set(rs.KINDS)
        assert np.all(np.diff(case.truth) >= 0) and case.truth[0] >= 0
        assert case.truth[-1] == pytest.approx(case.take.duration)


def test_the_take_has_every_cleaned_sample(three_cases) -> None:
    for case in three_cases:
        s = case.stroke
        assert case.take.t.shape[0] == s.t.shape[0] and np.array_equal(case.take.t, s.t)
        assert case.take.xy.shape == (s.t.shape[0], 2)
        assert np.allclose(case.take.xy, case.motion.view.project(_xyz(s.xy)), atol=1e-9)
        # repeated positions (a tablet at rest, a mouse's repeated events) are kept as delivered
        same = np.all(np.diff(s.xy, axis=0) == 0, axis=1).sum()
        assert np.all(np.diff(case.take.xy, axis=0) == 0, axis=1).sum() == same
    assert three_cases[-1].set == "penpartner-pen"


def test_the_dtw_baseline_gives_finite_times_on_five_strokes() -> None:
    from benchmarks.bench_fidelity import dtw_key_times

    for s in rs.all_strokes()[:200:40]:
        case = rs.make_case(s)
        t = dtw_key_times(case)
        assert t.shape == case.truth.shape and np.all(np.isfinite(t))
        assert np.all(np.diff(t) >= 0) and 0 <= t[0] and t[-1] <= case.take.duration


# --------------------------------------------------------------------------- the bench
def test_the_bench_runs_on_three_strokes_and_prints_its_table(capsys, tmp_path) -> None:
    from benchmarks import bench_real_strokes

    out_json = tmp_path / "e.json"
    assert bench_real_strokes.main(["--limit", "3", "--method", "auto", "--json", str(out_json)]) == 0
    out = capsys.readouterr().out
    for label in ("bench_real_strokes: 3 strokes", "[omniglot-mouse]", "start", "pass", "corner", "inner",
                  "auto ", "dtw ", "worst strokes for auto", "must show", "inner keys: auto median - dtw median"):
        assert label in out, label
    doc = json.loads(out_json.read_text(encoding="utf-8"))
    assert {r["method"] for r in doc["strokes"]} == {"auto", "dtw"} and len(doc["strokes"]) == 6
    for r in doc["strokes"]:
        assert len(r["error_frames"]) == len(r["key_kind"]) == len(r["truth_s"])


@pytest.mark.parametrize("argv", [["--method", "nope"], ["--limit", "0"], ["--set", "webcam"],
                                  ["--json", "/no/such/dir/e.json"]])
def test_the_bench_refuses_bad_arguments(argv, capsys) -> None:
    from benchmarks import bench_real_strokes

    with pytest.raises(SystemExit) as exc:
        bench_real_strokes.main(argv)
    assert exc.value.code != 0
    assert argv[0] in capsys.readouterr().err
