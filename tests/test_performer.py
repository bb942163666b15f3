"""The human performer model: its takes show the statistics its parameters say, and its truth is exact."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from capture.performer.path import hermite5
from capture.performer import (
    CAREFUL,
    SLOPPY,
    PerformerError,
    PerformerParams,
    find_stops,
    natural_times,
    noiseless,
    perform,
    preset,
)

#: a performer that only follows the path: no lag, drift, dwell, hesitation or noise
STILL = replace(noiseless(CAREFUL), lag=0.0, end_rest=0.0, tempo_drift=0.0, dwell=0.0, hesitation_rate=0.0)


def zigzag(turns: int = 10, n_per: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """A path going back and forth over (nearly) one line: a reversal at every key but the ends."""
    pts = []
    for i in range(turns + 1):
        x = 100.0 if i % 2 == 0 else 700.0
        pts.append([x, 300.0 + 8.0 * i])
    pts = np.asarray(pts)
    dense = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        u = np.linspace(0, 1, n_per)[1:, None]
        dense.extend(a + (b - a) * u)
    dense = np.asarray(dense)
    idx = np.arange(turns + 1) * (n_per - 1)
    return dense, idx


def wave(n: int = 3000) -> np.ndarray:
    x = np.linspace(100, 1100, n)
    return np.column_stack([x, 360 + 150 * np.sin((x - 100) / 1000 * 3 * np.pi)])


def ellipse(n: int = 6000, a: float = 400.0, b: float = 120.0, turns: float = 1.5) -> np.ndarray:
    w = np.linspace(0, 2 * np.pi * turns, n)
    return np.column_stack([640 + a * np.cos(w), 360 + b * np.sin(w)])


# --------------------------------------------------------------------------- basics
def test_presets_by_name_and_a_clear_error_otherwise():
    assert preset("careful") is CAREFUL and preset("Sloppy") is SLOPPY
    with pytest.raises(PerformerError, match="careful, sloppy"):
        preset("drunk")
    with pytest.raises(PerformerError, match="dwell"):
        PerformerParams(dwell=-1.0)


def test_seeded_and_deterministic():
    pts = wave()
    idx = np.array([0, 1000, 2000, 2999])
    K = np.array([0.0, 0.7, 1.5, 2.0])
    a = perform(pts, idx, K, SLOPPY, seed=5)
    b = perform(pts, idx, K, SLOPPY, seed=5)
    c = perform(pts, idx, K, SLOPPY, seed=6)
    assert a.t.tobytes() == b.t.tobytes() and a.xy.tobytes() == b.xy.tobytes()
    assert np.array_equal(a.truth, b.truth)
    assert a.t.shape != c.t.shape or not np.allclose(a.xy, c.xy)


def test_input_errors_name_the_argument():
    pts = wave()
    with pytest.raises(PerformerError, match="points"):
        perform(pts[:, :1], [0, 10], [0, 1])
    with pytest.raises(PerformerError, match="key_index"):
        perform(pts, np.array([10, 5]), [0, 1])
    with pytest.raises(PerformerError, match="key_index"):
        perform(pts, np.array([0, 99999]), [0, 1])
    with pytest.raises(PerformerError, match="key_times"):
        perform(pts, np.array([0, 10]), [1.0, 1.0])
    with pytest.raises(PerformerError, match="rate"):
        perform(pts, np.array([0, 10]), [0.0, 1.0], rate=0)


def test_sample_times_follow_the_rate_with_the_given_jitter():
    pts = wave()
    p = replace(CAREFUL, time_jitter=0.1)
    tk = perform(pts, np.array([0, 2999]), np.array([0.0, 20.0]), p, seed=2, rate=250.0, origin=12.5)
    dt = np.diff(tk.t)
    assert tk.t[0] == 12.5 and np.all(dt > 0)
    assert np.median(dt) == pytest.approx(1 / 250, rel=0.01)
    assert np.std(dt[:-1]) * 250 == pytest.approx(0.1, rel=0.1)
    assert tk.truth[0] == pytest.approx(12.5 + tk.lag)


def test_the_quintic_pieces_are_monotone_for_every_allowed_slope():
    tau = np.linspace(0, 1, 401)
    for m0 in np.linspace(0, 2, 9):
        for m1 in np.linspace(0, 2, 9):
            q = hermite5(tau, m0, m1)
            assert np.all(np.diff(q) >= -1e-12), (m0, m1)
            assert q[0] == pytest.approx(0) and q[-1] == pytest.approx(1)


# --------------------------------------------------------------------------- truth
@pytest.mark.parametrize("params", [CAREFUL, SLOPPY], ids=["careful", "sloppy"])
def test_truth_is_when_the_pen_is_at_each_key(params):
    pts, idx = zigzag(6)
    pts = np.vstack([pts, pts[-1:]])  # a final hold: two keys at the last point
    idx = np.append(idx, pts.shape[0] - 1)
    rng = np.random.default_rng(0)
    K = np.concatenate([[0.0], np.cumsum(rng.uniform(0.4, 0.9, idx.shape[0] - 1))])
    tk = perform(pts, idx, K, params, seed=3)
    kinds = list(tk.key_kind)
    assert kinds == ["start"] + ["turn"] * 5 + ["arrive", "rest-end"]
    # on the path, the performer's progress at the truth is each key's arc length
    prog = np.interp(tk.truth, tk.t, tk.progress)
    assert np.allclose(prog, tk.key_arc, atol=1e-6 * tk.key_arc[-1])
    clean = np.column_stack([np.interp(tk.truth, tk.t, tk.clean[:, j]) for j in range(2)])
    assert np.allclose(clean, pts[idx], atol=1e-3)
    # the pen itself is near the key point: within hook, overshoot and a few tremor/wobble widths
    pen = np.column_stack([np.interp(tk.truth, tk.t, tk.xy[:, j]) for j in range(2)])
    bound = params.overshoot + params.hook + params.end_overshoot + 5 * params.tremor + 4 * params.wobble + 1e-9
    assert np.all(np.linalg.norm(pen - pts[idx], axis=1) <= bound)
    # at each reversal the truth is the middle of the dwell
    turn = np.nonzero(tk.key_kind == "turn")[0]
    assert np.array_equal(tk.dwell_keys, turn)
    assert np.allclose(tk.truth[turn], tk.dwells.mean(axis=1))


def test_reversal_truth_is_the_tip_of_the_hook():
    pts, idx = zigzag(4)
    p = replace(STILL, dwell=0.08, overshoot=3.0, hook=0.0)
    tk = perform(pts, idx, np.arange(5) * 0.8, p, seed=1)
    for i in (1, 2, 3):
        d_in = pts[idx[i]] - pts[idx[i - 1]]
        d_in /= np.linalg.norm(d_in)
        along = (tk.xy - pts[idx[i]]) @ d_in
        near = np.abs(tk.t - tk.truth[i]) < 0.3
        j = np.nonzero(near)[0][np.argmax(along[near])]
        assert along[j] == pytest.approx(3.0, abs=0.05)  # it ran past by the overshoot
        assert abs(tk.t[j] - tk.truth[i]) <= 1.5 / tk.rate  # and turned at the truth


def test_holds_the_start_and_the_end():
    pts = wave()
    pts = np.vstack([pts[:1], pts, pts[1500:1501]])  # padding so we can place holds at shared points
    # keys: start hold (0, 1 at one point), a middle hold (two keys at index 1501), the end
    idx = np.array([0, 1, 750, 1501, 1501, 3000])
    K = np.array([0.0, 0.5, 1.0, 1.6, 2.4, 3.2])
    p = replace(CAREFUL, lag=0.2)
    tk = perform(pts, idx, K, p, seed=4)
    assert list(tk.key_kind) == ["rest-start", "leave", "pass", "arrive", "leave", "end"]
    assert tk.truth[0] == tk.t[0]  # the animation starts with a hold: nothing shows when it began
    # the pen stands still (on the path) from arrival to departure, and moves just outside
    for a, b in ((0, 1), (3, 4)):
        m = (tk.t >= tk.truth[a]) & (tk.t <= tk.truth[b])
        assert np.ptp(tk.progress[m]) <= 1e-9
        after = (tk.t > tk.truth[b] + 0.03) & (tk.t < tk.truth[b] + 0.1)
        assert np.ptp(tk.progress[after]) > 0.5
    # the hold lasts about as long as intended (tempo drift aside), the end rest follows the arrival
    assert tk.truth[4] - tk.truth[3] == pytest.approx(0.8, rel=0.25)
    assert tk.t[-1] - tk.truth[-1] == pytest.approx(p.end_rest, abs=1.5 / tk.rate)
    assert np.ptp(tk.progress[tk.t >= tk.truth[-1]]) <= 1e-9


def test_reaction_lag_the_pen_sits_at_the_start():
    pts = wave()
    lags = []
    for seed in range(12):
        tk = perform(pts, np.array([0, 2999]), np.array([0.0, 2.0]), SLOPPY, seed=seed)
        assert tk.truth[0] - tk.t[0] == pytest.approx(tk.lag)
        assert np.ptp(tk.progress[tk.t - tk.t[0] <= tk.lag]) == 0.0
        lags.append(tk.lag)
    assert np.exp(np.mean(np.log(lags))) == pytest.approx(SLOPPY.lag, rel=0.25)


def test_without_drift_dwells_or_hesitations_the_keys_come_at_the_intended_times():
    pts = wave()
    idx = np.array([0, 600, 1100, 2000, 2999])
    K = np.array([3.0, 3.4, 4.1, 4.5, 5.5])
    tk = perform(pts, idx, K, replace(STILL, lag=0.25), seed=0)
    assert np.allclose(tk.truth - tk.t[0] - tk.lag, K - K[0], atol=1e-9)


def test_tempo_drift_moves_the_keys_but_keeps_the_length():
    pts = wave()
    idx = np.linspace(0, 2999, 21).astype(int)
    K = np.linspace(0, 10, 21)
    dev = []
    for seed in range(6):
        tk = perform(pts, idx, K, replace(STILL, tempo_drift=0.1, tempo_period=2.0), seed=seed)
        T = tk.truth - tk.truth[0]
        assert T[-1] == pytest.approx(10.0, rel=0.02)
        dev.append(np.std(np.log(np.diff(T) / np.diff(K))))
    assert 0.03 < np.mean(dev) < 0.2


# --------------------------------------------------------------------------- statistics
def test_dwells_at_reversals_last_as_long_as_the_parameters_say():
    pts, idx = zigzag(40, 200)
    p = replace(STILL, dwell=0.1, dwell_spread=0.25)
    tk = perform(pts, idx, np.arange(41) * 0.5, p, seed=11)
    assert tk.dwells.shape == (39, 2)
    # measured in the take: runs where the pen stands still, around each reversal
    still = np.diff(tk.progress) == 0
    edges = np.diff(np.concatenate([[0], still.astype(int), [0]]))
    a, b = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    runs = [(tk.t[i], tk.t[j]) for i, j in zip(a, b) if 0 < i and j < tk.t.shape[0] - 1]
    assert len(runs) == 39
    measured = np.array([e - s for s, e in runs])
    recorded = np.diff(tk.dwells, axis=1)[:, 0]
    assert np.allclose(measured, recorded, atol=2.0 / tk.rate)
    mean = p.dwell * np.exp(p.dwell_spread ** 2 / 2)  # lognormal mean
    assert np.mean(recorded) == pytest.approx(mean, rel=0.12)
    assert np.std(np.log(recorded)) == pytest.approx(p.dwell_spread, rel=0.3)


def test_tremor_peaks_between_8_and_12_hz_at_its_amplitude():
    pts = wave()
    p = replace(STILL, tremor=0.3, tremor_band=(8.0, 12.0))
    for seed in (0, 1, 2):
        tk = perform(pts, np.array([0, 2999]), np.array([0.0, 12.0]), p, seed=seed, rate=200.0)
        res = tk.xy - tk.clean
        assert np.sqrt(np.mean(res ** 2)) == pytest.approx(0.3, rel=0.2)
        spec = np.abs(np.fft.rfft(res[:, 0] - res[:, 0].mean())) ** 2 + np.abs(np.fft.rfft(res[:, 1])) ** 2
        f = np.fft.rfftfreq(res.shape[0], 1 / 200.0)
        smooth = np.convolve(spec, np.ones(25) / 25, mode="same")
        peak = f[np.argmax(smooth)]
        assert 8.0 <= tk.tremor_frequency <= 12.0
        assert abs(peak - tk.tremor_frequency) < 1.0
        assert smooth[f < 4].max() < 0.05 * smooth.max()  # nothing slow: tremor only


def test_speed_follows_the_two_thirds_power_law_on_a_curve():
    pts = ellipse()
    idx = np.linspace(0, pts.shape[0] - 1, 31).astype(int)
    p = replace(STILL, straight_radius=1e4)  # the law's floor out of the way
    K = natural_times(pts, idx, 9.0, p)
    tk = perform(pts, idx, K, p, seed=0, rate=400.0)
    t, c = tk.t, tk.clean
    v = np.linalg.norm(np.gradient(c, t, axis=0), axis=1)
    acc = np.gradient(np.gradient(c, t, axis=0), t, axis=0)
    vel = np.gradient(c, t, axis=0)
    kappa = np.abs(vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / np.maximum(v, 1e-9) ** 3
    mid = (t > t[0] + 0.2 * tk.duration) & (t < t[0] + 0.8 * tk.duration)
    slope = np.polyfit(np.log(kappa[mid]), np.log(v[mid]), 1)[0]
    assert slope == pytest.approx(-1 / 3, abs=0.03)


def test_hesitations_slow_the_pen_nearly_to_a_stop_and_add_time():
    pts = wave()
    p = replace(STILL, hesitation_rate=0.4, hesitation=0.2, hesitation_width=0.06)
    count = 0
    added: list[float] = []
    for seed in range(5):
        tk = perform(pts, np.array([0, 2999]), np.array([0.0, 10.0]), p, seed=seed)
        h = tk.hesitations
        count += h.shape[0]
        assert tk.duration - 10.0 == pytest.approx(tk.hesitation_time.sum(), abs=1e-6)
        added.extend(tk.hesitation_time)
        v = np.abs(np.gradient(tk.progress, tk.t))
        for i, (a, b) in enumerate(h):
            if (i > 0 and h[i - 1, 1] > a - 0.1) or (i + 1 < h.shape[0] and h[i + 1, 0] < b + 0.1):
                continue  # overlapping hesitations: only the sum is checked
            m = (tk.t >= a) & (tk.t <= b)
            before = v[np.searchsorted(tk.t, a - 0.03)]
            assert v[m].min() < 0.3 * before  # slows nearly to a stop
            assert v[m].min() > 0  # without stopping (that would be a dwell)
    assert 8 <= count <= 34  # Poisson, 0.4 per second of the 10 s segment, over 5 takes
    assert np.exp(np.mean(np.log(added))) == pytest.approx(p.hesitation, rel=0.3)


def test_wobble_is_lateral_slow_and_fades_at_stops():
    pts = wave()
    p = replace(STILL, wobble=3.0, wobble_frequency=0.8)
    tk = perform(pts, np.array([0, 2999]), np.array([0.0, 10.0]), p, seed=8)
    res = tk.xy - tk.clean
    mid = (tk.t > 1.0) & (tk.t < 9.0)
    assert np.sqrt(np.mean(res[mid] ** 2) * 2) == pytest.approx(3.0, rel=0.5)
    # perpendicular to the path: the along-path component is small
    tang = np.gradient(tk.clean, axis=0)
    tang /= np.maximum(np.linalg.norm(tang, axis=1, keepdims=True), 1e-12)
    along = np.abs(np.sum(res * tang, axis=1))
    assert np.median(along[mid]) < 0.05 * np.median(np.linalg.norm(res[mid], axis=1))
    # and none at the ends (stops)
    assert np.linalg.norm(res[0]) < 1e-9 and np.linalg.norm(res[-1]) < 1e-9


def test_sloppy_is_sloppier_than_careful():
    pts, idx = zigzag(8)
    K = np.arange(9) * 0.6
    off = {}
    lag = {}
    err = {}
    for name, p in (("careful", CAREFUL), ("sloppy", SLOPPY)):
        o, l_, e = [], [], []
        for seed in range(5):
            tk = perform(pts, idx, K, p, seed=seed)
            o.append(np.sqrt(np.mean(np.sum((tk.xy - tk.clean) ** 2, axis=1))))
            l_.append(tk.lag)
            T = tk.truth - tk.truth[0]
            e.append(np.abs(T - (K - K[0])).max())
        off[name], lag[name], err[name] = np.mean(o), np.mean(l_), np.mean(e)
    assert off["sloppy"] > 2 * off["careful"]
    assert lag["sloppy"] > lag["careful"]
    assert err["sloppy"] > err["careful"]  # further from the intended timing


def test_cusps_are_found_at_reversals_and_sharp_corners_only():
    pts, idx = zigzag(4)
    s = find_stops(pts)
    arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    assert np.allclose(s, arc[idx[1:-1]], atol=0.02 * arc[-1] / 4)
    assert find_stops(wave()).shape == (0,)
    assert find_stops(ellipse()).shape == (0,)


def test_a_cusp_is_located_on_the_path_not_on_its_resampling_grid():
    # a reversal whose vertex falls half-way between two points of the model's grid (1/2000 of the path's
    # size): the stop is at the vertex, to a small fraction of a grid step (was: the nearer grid point,
    # h/2 off, enough to give the dwell to the wrong one of two baked keys 0.25 px apart)
    from capture.performer.path import PathGeometry
    from capture.performer.params import CAREFUL

    out = 100.0
    pts0 = np.array([[0.0, 0.0], [out, 0.0], [0.0, 30.0]])
    g = PathGeometry(pts0, CAREFUL)
    out += 0.5 * g.h - (out % g.h)  # (the grid's step hardly changes with so small a shift)
    pts = np.array([[0.0, 0.0], [out, 0.0], [0.0, 30.0]])
    h = PathGeometry(pts, CAREFUL).h
    s = find_stops(pts)
    assert s.shape == (1,)
    assert abs(s[0] - out) <= 0.1 * h, (s[0] - out) / h


def test_a_3d_path_is_traced_in_3d():
    w = np.linspace(0, 4 * np.pi, 3000)
    pts = np.column_stack([np.cos(w), np.sin(w), w / 10]) * 0.3
    tk = perform(pts, np.array([0, 1500, 2999]), np.array([0.0, 1.0, 2.0]),
                 replace(CAREFUL, tremor=0.001, wobble=0.002, overshoot=0.0, hook=0.0), seed=1)
    assert tk.xy.shape[1] == 3
    clean = np.column_stack([np.interp(tk.truth, tk.t, tk.clean[:, j]) for j in range(3)])
    assert np.allclose(clean, pts[[0, 1500, 2999]], atol=1e-4)


def test_the_docs_list_every_parameter_with_both_presets_values():
    from dataclasses import fields
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "performer-model.md").read_text(encoding="utf-8")
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 5 and cells[0].startswith("`") and cells[0].endswith("`"):
            rows[cells[0].strip("`")] = cells

    def fmt(v):
        return f"{v[0]:g}–{v[1]:g}" if isinstance(v, tuple) else f"{v:g}"

    for f in fields(PerformerParams):
        assert f.name in rows, f"docs/performer-model.md does not list {f.name}"
        assert rows[f.name][1] == fmt(getattr(CAREFUL, f.name)), f.name
        assert rows[f.name][2] == fmt(getattr(SLOPPY, f.name)), f.name
        assert rows[f.name][3], f"{f.name} has no unit in the docs"


def test_onset_truth_is_where_the_speed_crosses_5_percent_of_the_peak():
    pts = wave()
    pts = np.vstack([pts[:1500], pts[1499:1500], pts[1500:]])  # a hold at index 1499/1500
    idx = np.array([0, 700, 1499, 1500, 3000])
    tk = perform(pts, idx, np.array([0.0, 0.6, 1.2, 2.0, 2.8]), replace(STILL, lag=0.2), seed=0, rate=1000.0)
    assert list(tk.key_kind) == ["start", "pass", "arrive", "leave", "end"]
    assert np.isnan(tk.onset_truth[1])
    assert tk.onset_truth[0] > tk.truth[0] and tk.onset_truth[3] > tk.truth[3]  # departures: after
    assert tk.onset_truth[2] < tk.truth[2] and tk.onset_truth[4] < tk.truth[4]  # arrivals: before
    v = np.abs(np.gradient(tk.progress, tk.t))
    for i, (a, b) in ((0, (0, 1)), (2, (1, 2)), (3, (3, 4)), (4, (3, 4))):
        seg = (tk.t >= tk.truth[a]) & (tk.t <= tk.truth[b])
        at = np.interp(tk.onset_truth[i], tk.t, v)
        assert at == pytest.approx(0.05 * v[seg].max(), rel=0.05)


def test_the_pen_lands_beside_the_start_and_runs_on_past_the_end():
    pts = wave()
    p = replace(STILL, lag=0.3, landing=4.0, end_overshoot=3.0, end_rest=0.4, hook_time=0.08)
    tk = perform(pts, np.array([0, 2999]), np.array([0.0, 2.0]), p, seed=5)
    t = tk.t - tk.t[0]
    d0 = np.linalg.norm(tk.xy - pts[0], axis=1)
    assert d0[0] == pytest.approx(4.0)
    assert np.all(np.diff(d0[t < tk.lag / 2]) <= 1e-12)  # glides onto the start
    assert np.all(d0[(t >= tk.lag / 2) & (t <= tk.lag)] < 1e-9)  # then sits still until it leaves
    d_end = pts[-1] - pts[-40]
    d_end /= np.linalg.norm(d_end)
    past = (tk.xy - pts[-1]) @ d_end
    after = t >= tk.truth[-1] - tk.t[0]
    assert past[after].max() == pytest.approx(3.0, abs=0.05)
    assert np.linalg.norm(tk.xy[-1] - pts[-1]) < 1e-9  # settled back by the end of the rest
