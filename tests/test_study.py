"""The paper's study reproduced: its metric, its Table 3 statistic, its scenes, the simulated subjects, the command."""

from __future__ import annotations

import csv
import fnmatch
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from capture.performer import CAREFUL, SLOPPY, perform
from perftime.study import (DEVICES, STUDY_SCENES, VARYING, StudyError, draw_subjects, load_study_scene,
                            load_study_scenes, perform_scene, retime_take, subject_params)
from retime.errors import RetimeError
from retime.study_metrics import compare, key_errors, paper_error, signed_rank_sum, signed_rank_z

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------- the metric
def test_paper_error_hand_computed():
    # first keys aligned (10 s vs 0 s); key 2 right, key 3 a quarter second (6 frames) early: mean 3 frames
    assert paper_error([10.0, 10.5, 11.0], [0.0, 0.5, 1.25]) == pytest.approx(3.0)
    # errors -1, +2, 0 frames over keys 2..4: mean |.| = 1 frame
    desired = np.array([0.0, 1.0, 2.0, 3.0])
    got = np.array([5.0, 6.0 - 1 / 24, 7.0 + 2 / 24, 8.0])
    assert np.allclose(key_errors(got, desired), [-1.0, 2.0, 0.0])
    assert paper_error(got, desired) == pytest.approx(1.0)
    assert paper_error(got, desired, fps=48.0) == pytest.approx(2.0)


def test_paper_error_ignores_the_first_keys_offset_and_only_that():
    d = np.array([0.0, 0.4, 1.1, 1.5])
    assert paper_error(d + 123.4, d) == pytest.approx(0.0, abs=1e-9)
    # a timing scaled by 10 % is not forgiven: errors grow with the time from the first key
    assert paper_error(1.1 * d, d) == pytest.approx(np.mean(0.1 * d[1:]) * 24)


@pytest.mark.parametrize("times, desired", [([0.0], [0.0]), ([0.0, 1.0], [0.0, 1.0, 2.0]), ([0.0, np.nan], [0.0, 1.0])])
def test_paper_error_refuses_what_it_cannot_score(times, desired):
    with pytest.raises(RetimeError):
        paper_error(times, desired)


def test_signed_rank_sum_hand_computed():
    # d = 1, -2, 3: ranks 1, 2, 3 -> W = 1 - 2 + 3
    assert signed_rank_sum([1.0, -2.0, 3.0], [0.0, 0.0, 0.0]) == (2.0, 3)
    # a zero is dropped, tied |d| share their rank: d = 1, -1, 2 -> 1.5 - 1.5 + 3
    assert signed_rank_sum([0.0, 1.0, -1.0, 2.0], np.zeros(4)) == (3.0, 3)


def test_table3_reproduced_from_its_published_numbers():
    """Terra & Metoyer 2007, Table 3: W = 215, n = 21 -> z = 3.74, two-tailed p = 0.0002."""
    z, p = signed_rank_z(215, 21)
    assert z == pytest.approx(3.74, abs=0.005)
    assert p == pytest.approx(0.0002, abs=0.00005)
    # W = W+ - W- with W+ + W- = 21 * 22 / 2 = 231: W+ = 223, W- = 8.  Any sample with those ranks gives
    # the same statistic through scipy's own test (normal approximation, no continuity correction).
    d = np.arange(1.0, 22.0)
    d[7] = -d[7]  # the one negative difference has rank 8
    w, n = signed_rank_sum(d, np.zeros(21))
    assert (w, n) == (215.0, 21)
    ref = stats.wilcoxon(d, method="approx", correction=False)
    assert ref.statistic == 8.0
    assert ref.pvalue == pytest.approx(p, rel=1e-9)
    c = compare(d, np.zeros(21))
    assert c.w == 215.0 and c.z == pytest.approx(z) and c.p == pytest.approx(p)
    assert c.b_better == pytest.approx(20 / 21)


def test_compare_with_no_difference_is_not_significant():
    a = np.array([1.0, 2.0, 3.0])
    c = compare(a, a)
    assert c.n == 0 and c.p == 1.0 and c.a_better == 0.0 and c.b_better == 0.0


# --------------------------------------------------------------------------- the scenes
def test_the_four_scenes_load_with_their_desired_timings():
    scs = load_study_scenes()
    assert [s.name for s in scs] == list(STUDY_SCENES)
    keys = {s.name: s.initial.shape[0] for s in scs}
    assert keys == {"bounce": 11, "osu": 17, "pencil": 7, "jingle": 22}
    for s in scs:
        assert s.desired.shape == s.initial.shape
        assert np.all(np.diff(s.desired) > 0)
        # an arbitrary, even initial timing, as the study gave its subjects
        assert np.allclose(np.diff(s.initial), np.diff(s.initial)[0], atol=1e-6)
        assert paper_error(s.initial, s.desired) > 1.0  # there is something to retime
        assert s.motion().screen.shape[1] == 2


def test_the_scenes_are_what_the_paper_describes():
    bounce = load_study_scene("bounce")
    t = np.linspace(bounce.initial[0], bounce.initial[-1], 500)
    w = bounce.scene.world_points(bounce.target, t, bounce.animation)
    assert np.ptp(w[:, 2]) > 2.0  # it bounces in depth too: 3-D
    # five contacts: the ball touches the floor (its radius above 0) five times
    y = bounce.scene.world_points(bounce.target, bounce.initial, bounce.animation)[:, 1]
    assert np.sum(np.isclose(y, 0.25, atol=1e-6)) == 5
    pencil = load_study_scene("pencil")
    head = pencil.scene.nodes[pencil.target.node]
    assert head.name == "Head" and pencil.scene.nodes[head.parent].name == "Body"
    assert pencil.target.offset is not None and np.linalg.norm(pencil.target.offset) > 0
    osu = load_study_scene("osu")
    lifts = osu.meta["pen_lifts"]
    assert len(lifts) == 2
    for a, b in lifts:  # between letters the pen is off the paper (z > 0), on it at the keys
        tt = np.linspace(osu.initial[a], osu.initial[b], 9)[1:-1]
        assert np.all(osu.scene.world_points(osu.target, tt, osu.animation)[:, 2] > 0.01)
    jingle = load_study_scene("jingle")
    beat = 60.0 / jingle.meta["bpm"]
    contacts = jingle.desired[1::2]  # apex, contact, apex, ...: contacts on the syllables' onsets
    assert np.allclose(contacts - contacts[0], np.array(jingle.meta["onsets_beats"]) * beat, atol=1e-6)


def test_the_package_data_globs_cover_the_study_files():
    globs = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["recordings"]
    for f in (ROOT / "recordings" / "study").iterdir():
        if f.suffix in (".gltf", ".bin", ".json", ".txt"):
            rel = f"study/{f.name}"
            assert any(fnmatch.fnmatch(rel, g) for g in globs), rel


def _perfect_take(sc, rate: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    """The path itself, sampled at ``rate`` Hz while the scene plays at its desired timing."""
    T = np.unique(np.concatenate([np.arange(0.0, sc.desired[-1], 1.0 / rate), sc.desired]))
    t_old = np.interp(T, sc.desired, sc.initial)
    xy = sc.motion().view.project(sc.scene.world_points(sc.target, t_old, sc.animation))
    return T, xy


@pytest.mark.parametrize("name", STUDY_SCENES)
def test_a_perfect_performers_timing_is_recovered(name):
    """A take that is the path sampled at the desired timing gives the desired keys back.

    The paper's methods (without the take's smoothing, which a perfect take does not need) put every key
    within a sample or so of its desired time (1 ms at 1 kHz = 0.024 frames).  ``auto`` is held to less:
    it moves a few keys by up to a frame on these perfect takes (the O's and S's ends at the pen lifts,
    the pencil's look-up) -- a residual it has on clean input, reported, not hidden.
    """
    from retime.correspondence import METHODS
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance

    sc = load_study_scene(name)
    T, xy = _perfect_take(sc)
    for method in METHODS:
        res = retime_animation(sc.scene, sc.animation, sc.target, Performance(T, xy),
                               RetimeOptions(method=method, smoothing=0.0), view_factory=sc.view_factory(), measure=False, motion=sc.motion())
        keys = np.asarray(res.warp(sc.initial)) - res.offset
        err = np.abs(key_errors(keys, sc.desired))
        bound = 1.0 if method == "auto" else 2.5 * 24 / 1000.0
        assert err.max() < bound, (method, err.round(3))
    # through the study's own path (default options), every method lands within a frame on average
    for method in ("auto", "curvature"):
        assert paper_error(retime_take(sc, T, xy, method), sc.desired) < 1.0


# --------------------------------------------------------------------------- subjects
def test_subjects_are_seeded_and_span_careful_to_sloppy():
    a = draw_subjects(8, seed=5)
    assert a == draw_subjects(8, seed=5)
    assert a != draw_subjects(8, seed=6)
    pop = draw_subjects(400, seed=2)
    s = np.array([p.sloppiness for p in pop])
    assert 0 <= s.min() < 0.1 and 0.9 < s.max() <= 1  # Beta(2, 2) reaches both ends
    assert s.mean() == pytest.approx(0.5, abs=0.03) and s.var() == pytest.approx(0.05, abs=0.01)
    # the parameters follow sloppiness: geometric interpolation between the presets, individual factors around it
    for name in ("lag", "tremor", "wobble", "dwell", "hesitation_rate"):
        v = np.array([getattr(p.params, name) for p in pop])
        mid = np.array([getattr(subject_params(p.sloppiness), name) for p in pop])
        slope = np.log(getattr(SLOPPY, name) / getattr(CAREFUL, name))
        expected = slope * s.std() / np.hypot(slope * s.std(), 0.15)  # log v = log careful + slope * s + 0.15 N
        assert np.corrcoef(s, np.log(v))[0, 1] == pytest.approx(expected, abs=0.05)
        assert np.std(np.log(v / mid)) == pytest.approx(0.15, abs=0.02)
    assert subject_params(0.0) == CAREFUL
    end = subject_params(1.0)
    for name in VARYING:
        if name != "time_jitter":
            assert getattr(end, name) == pytest.approx(getattr(SLOPPY, name))
    # the remembered tempo: log-normal, its spread growing from 3 % (careful) to 8 % (sloppy)
    z = np.log([p.tempo_scale for p in pop]) / (0.03 + 0.05 * s)
    assert np.mean(z) == pytest.approx(0.0, abs=0.12) and np.std(z) == pytest.approx(1.0, abs=0.1)
    with pytest.raises(StudyError):
        draw_subjects(0)


def test_a_subjects_takes_show_their_parameters():
    """Lag (log-normal median and spread), dwell (mean and spread) and end rest as performed by one subject."""
    sub = draw_subjects(1, seed=3)[0]
    p = sub.params
    line = np.column_stack([np.linspace(0, 400, 2000), np.zeros(2000)])
    path = np.vstack([line, line[::-1][1:]])  # out and back: one reversal, a dwell at each take's middle key
    lags, dwells, rests = [], [], []
    for seed in range(80):
        tk = perform(path, np.array([0, 1999, 3998]), np.array([0.0, 1.0, 2.0]), p, seed=seed)
        lags.append(tk.lag)
        dwells.extend(np.diff(tk.dwells, axis=1).ravel())
        rests.append(tk.t[-1] - tk.truth[-1])
    lags, dwells = np.array(lags), np.array(dwells)
    assert np.exp(np.mean(np.log(lags))) == pytest.approx(p.lag, rel=0.1)
    assert np.std(np.log(lags)) == pytest.approx(p.lag_spread, rel=0.25)
    assert np.mean(dwells) == pytest.approx(p.dwell, rel=0.1)
    assert np.std(np.log(dwells)) == pytest.approx(p.dwell_spread, rel=0.25)
    assert np.allclose(rests, p.end_rest)


def test_a_subject_means_the_desired_timing_at_their_tempo():
    sc = load_study_scene("jingle")
    sub = draw_subjects(3, seed=1)[2]
    tk = perform_scene(sub, sc, "sim")
    d = sc.desired
    assert np.allclose(tk.intended - tk.intended[0], sub.tempo_scale * (d - d[0]))
    assert tk.performed.params == sub.params
    # the same subject performs the same take; another scene gets another take
    again = perform_scene(sub, sc, "sim")
    assert np.array_equal(tk.t, again.t) and np.array_equal(tk.xy, again.xy)


@pytest.mark.parametrize("device", [d for d in DEVICES if d != "wand-sim"] + [pytest.param("wand-sim", marks=pytest.mark.slow)])
def test_a_take_through_each_device_is_the_performers_take(device):
    sc = load_study_scene("pencil")
    sub = draw_subjects(2, seed=1)[0]
    tk = perform_scene(sub, sc, device)
    pt = tk.performed
    assert tk.device == device and np.all(np.diff(tk.t) > 0)
    if device == "sim":
        # every sample streamed, stamped by a drifting device clock mapped back onto the host's, 0.3 px noise
        assert tk.t.shape == pt.t.shape
        lag = tk.t - pt.t
        assert np.all(np.abs(lag - np.median(lag)) < 0.003)
        assert np.std(tk.xy - pt.xy) == pytest.approx(0.3, rel=0.15)
    else:
        x = np.interp(tk.t, pt.t, pt.xy[:, 0])
        y = np.interp(tk.t, pt.t, pt.xy[:, 1])
        rms = float(np.sqrt(np.mean((tk.xy[:, 0] - x) ** 2 + (tk.xy[:, 1] - y) ** 2)))
        # mouse: whole pixels, ms ticks mapped onto the host clock; hid: positions in tablet counts, report times as
        # captured; wand: a ball tracked in a 320x240 image
        assert rms < {"mouse-sim": 1.5, "hid-sim": 0.05, "wand-sim": 2.0}[device]
        assert abs((tk.t[-1] - tk.t[0]) - pt.duration) < {"mouse-sim": 0.003, "hid-sim": 1e-6, "wand-sim": 0.04}[device]
    if device == "mouse-sim":
        assert np.array_equal(tk.xy, np.rint(tk.xy)) and tk.t.shape == pt.t.shape
    keys = retime_take(sc, tk.t - tk.t[0], tk.xy, "auto")
    # wand-sim: at 30 frames/s with the tracker's jitter, auto does not find the rest before the stroke and puts
    # the first key on the first frame (the reaction lag, about 7 frames, comes back as error): a finding
    assert paper_error(keys, tk.truth - pt.t[0] - (tk.t[0] - pt.t[0])) < {"wand-sim": 10.0}.get(device, 3.0)


# --------------------------------------------------------------------------- the command
def test_evaluate_writes_its_tables_and_files(tmp_path, capsys):
    from perftime.cli import main

    out = tmp_path / "out"
    assert main(["evaluate", "--subjects", "3", "--seed", "2", "--scenes", "pencil", "jingle",
                 "--methods", "auto,minmax", "-o", str(out)]) == 0
    cap = capsys.readouterr()
    assert "Table 2" in cap.out and "Table 3" in cap.out and "3/6 takes" not in cap.out
    assert "6/6 takes" in cap.err
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["scene", "subject", "method", "error_frames"]
    assert len(rows) == 2 * 3 * 2
    assert {r["method"] for r in rows} == {"auto", "minmax"}
    assert all(float(r["error_frames"]) >= 0 for r in rows)
    with open(out / "summary.csv", newline="") as fh:
        summ = list(csv.DictReader(fh))
    assert {(r["scene"], r["method"]) for r in summ} >= {("pencil", "auto"), ("jingle", "minmax"), ("pencil", "initial")}
    assert (out / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the same errors again: seeded
    before = (out / "results.csv").read_text()
    assert main(["evaluate", "--subjects", "3", "--seed", "2", "--scenes", "pencil", "jingle",
                 "--methods", "auto", "minmax", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--force" in err[0]
    assert main(["evaluate", "--subjects", "3", "--seed", "2", "--scenes", "pencil", "jingle",
                 "--methods", "auto", "minmax", "-o", str(out), "--force"]) == 0
    assert (out / "results.csv").read_text() == before


@pytest.mark.parametrize("argv, says", [
    (["--methods", "nope"], "unknown method"),
    (["--subjects", "0"], "--subjects"),
    (["--scenes", "teapot"], "unknown study scene"),
])
def test_evaluate_errors_are_one_line_and_write_nothing(tmp_path, capsys, argv, says):
    from perftime.cli import main

    out = tmp_path / "o"
    assert main(["evaluate", *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0]
    assert not (out / "results.csv").exists()


def test_a_take_written_by_evaluate_retimes_to_the_same_error_through_perftime_retime(tmp_path, capsys):
    """device -> samples -> recording -> ``perftime retime``: the same keys as evaluate's own retiming."""
    import json

    from perftime.cli import main
    from replay.native import read_recording

    out = tmp_path / "o"
    assert main(["evaluate", "--subjects", "1", "--seed", "4", "--scenes", "osu", "--methods", "auto",
                 "--takes", "-o", str(out)]) == 0
    with open(out / "results.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    take = out / "takes" / "osu-S01.perf"
    rec = read_recording(take)
    study = rec.header["extra"]["study"]
    assert rec.header["target"] == "Pen" and rec.header["view"] == "front" and study["subject"] == "S01"
    sc = load_study_scene("osu")
    assert np.allclose(study["desired"], sc.desired)
    report = tmp_path / "r.json"
    assert main(["retime", str(sc.path), str(take), "--target", "Pen", "--view", "front", "-o",
                 str(tmp_path / "r.gltf"), "--report", str(report)]) == 0
    keys = json.loads(report.read_text())["keys"]
    new = np.array([k["new"] for k in sorted(keys, key=lambda k: k["index"])])
    assert paper_error(new, sc.desired) == pytest.approx(float(row["error_frames"]), abs=1e-5)
    # a second run over the same folder needs --force, takes included
    capsys.readouterr()
    assert main(["evaluate", "--subjects", "1", "--scenes", "osu", "--methods", "auto", "--takes", "-o", str(out)]) == 2
