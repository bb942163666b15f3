"""bench_fidelity's quick path still runs end to end on one tiny case (its figures are not checked)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def test_bench_fidelity_runs_on_one_scene_and_prints_its_tables(capsys):
    from benchmarks import bench_fidelity

    assert bench_fidelity.main(["--quick", "--scene", "turn-cubicspline", "--method", "minmax"]) == 0
    out = capsys.readouterr().out
    for label in ("[careful]", "[sloppy]", "[careful-jitterfree]", "must show", "minmax", "dtw",
                  "zero-tangent turns", "PASS" if "PASS" in out else "FAIL"):
        assert label in out, label


def test_bench_fidelity_steady_adds_the_hands_without_tremor(capsys):
    from benchmarks import bench_fidelity
    from benchmarks.fidelity_scenes import performer_params

    assert performer_params("sloppy-steady").tremor == 0.0 and performer_params("sloppy").tremor > 0.0
    assert performer_params("sloppy-steady").wobble == performer_params("sloppy").wobble
    assert bench_fidelity.main(["--quick", "--scene", "turn-cubicspline", "--method", "auto", "--no-baseline",
                                "--steady"]) == 0
    out = capsys.readouterr().out
    for label in ("[careful-steady]", "[sloppy-steady]", "careful-steady, sloppy-steady"):
        assert label in out, label


def test_bench_fidelity_studio_adds_the_mouse_on_the_studio_s_grid(capsys):
    from benchmarks import bench_fidelity
    from benchmarks.fidelity_scenes import all_scenes, make_take, performer_params
    from retime.follow_raw import grid_step

    p, m = performer_params("mouse-studio"), performer_params("mouse")
    assert p.quantum == pytest.approx(1 / 0.7) and m.quantum == 1.0 and p.event_driven and p.tremor == m.tremor
    c = make_take(next(s for s in all_scenes() if s.name == "turn-cubicspline"), "mouse-studio", 0)
    assert grid_step(c.take.xy[:, :2]) == pytest.approx(1 / 0.7)
    assert bench_fidelity.main(["--quick", "--scene", "turn-cubicspline", "--method", "auto", "--no-baseline",
                                "--studio"]) == 0
    assert "[mouse-studio]" in capsys.readouterr().out


def test_the_dtw_baseline_recovers_an_exact_trace():
    from benchmarks.bench_fidelity import dtw_key_times
    from benchmarks.fidelity_scenes import make_take, turnaround_scenes

    case = make_take(turnaround_scenes()[0], "careful-jitterfree", 0)
    err = dtw_key_times(case) - case.truth
    assert np.abs(err[1:-1]).max() < 0.05  # seconds: a baseline, not a straw man


def test_an_exact_correspondence_puts_every_key_at_the_performers_truth():
    """The benchmark's error formula and the performer's truth agree with the retimer's own time base."""
    from benchmarks.fidelity_scenes import FPS, letter_scenes, make_take, pendulum_scenes, turnaround_scenes
    from retime.correspondence import Correspondence, Pair
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance

    for fs in (turnaround_scenes()[1], pendulum_scenes()[0], letter_scenes()[1]):
        case = make_take(fs, "sloppy", 1)
        t = case.take.t - case.take.t[0]
        nearest = np.clip(np.round(np.interp(case.truth, t, np.arange(t.shape[0]))).astype(int), 0, t.shape[0] - 1)
        pairs = [Pair(int(m), int(j), 0) for m, j in zip(np.searchsorted(case.motion.t, case.knots), nearest)]
        res = retime_animation(fs.scene, fs.animation, fs.target, Performance(case.take.t, case.take.xy),
                               RetimeOptions(), view_factory=fs.view_factory(), correspondence=Correspondence(pairs, "exact"), motion=case.motion, measure=False)
        err = (res.warp(case.knots) - res.offset - case.truth) * FPS
        assert np.abs(err).max() <= 0.6 * FPS / case.take.rate + 1e-9, fs.name  # the nearest sample: half an interval


def test_the_coarse_to_fine_dtw_finds_the_full_dtw_path_on_a_take():
    from benchmarks.bench_fidelity import dtw_path
    from benchmarks.fidelity_scenes import make_take, turnaround_scenes

    case = make_take(turnaround_scenes()[1], "sloppy", 0)
    arc = case.motion.arc
    s = np.linspace(0, arc[-1], 1400)
    a = np.column_stack([np.interp(s, arc, case.motion.screen[:, j]) for j in range(2)])
    b = case.take.xy
    full = dtw_path(a, b, coarse=5000)  # one full table
    banded = dtw_path(a, b, coarse=300, radius=2)  # decimated first, then a band around it
    for ii, jj in (full, banded):
        assert ii[0] == 0 and jj[0] == 0 and ii[-1] == a.shape[0] - 1 and jj[-1] == b.shape[0] - 1
        assert np.all(np.diff(ii) >= 0) and np.all(np.diff(jj) >= 0) and np.all(np.diff(ii) + np.diff(jj) >= 1)

    def cost(ii, jj):
        return float(np.linalg.norm(a[ii] - b[jj], axis=1).sum())

    assert cost(*banded) == pytest.approx(cost(*full), rel=1e-9)


def test_the_scenes_say_truly_where_they_turn_and_hold():
    """Every key a scene lists as a zero-tangent turn is a turn for the performer; final holds are arrivals."""
    from benchmarks.fidelity_scenes import all_scenes, make_take

    for fs in all_scenes(("bundled", "turnaround", "hold", "pendulum", "letters")):
        if not fs.turn_times and fs.final_hold_time is None:
            continue
        case = make_take(fs, "careful-jitterfree", 0)
        q = np.nonzero(np.isin(np.round(case.knots, 9), np.round(fs.turn_times, 9)))[0]
        assert q.shape[0] == len(fs.turn_times), fs.name
        assert set(case.take.key_kind[q]) <= {"turn"}, fs.name
        if fs.final_hold_time is not None:
            assert case.take.key_kind[int(np.argmin(np.abs(case.knots - fs.final_hold_time)))] == "arrive"
