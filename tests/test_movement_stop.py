"""retime.stops.movement_stop and power_law_coordinate on movements whose stop is known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from retime.stops import STRAIGHT_RADIUS, movement_stop, power_law_coordinate


def _quintic(tau: np.ndarray) -> np.ndarray:
    tau = np.clip(tau, 0.0, 1.0)
    return 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5


def _line(length: float = 400.0, n: int = 2001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = np.linspace(0.0, length, n)
    return s, 100.0 + s, 300.0 + 0.0 * s


@pytest.mark.parametrize("noise", [0.1, 0.4])
def test_an_arrival_is_found_where_the_minimum_jerk_movement_ends(noise):
    # from a key passed at 200 px (t = 0.5 s) to a stop at 400 px (t1 = 1.3 s), then a rest: on a straight
    # line, the tail fit recovers t1 to a few ms even under shake
    au, px, py = _line()
    t = np.arange(0.0, 1.8, 0.005)
    t0, t1 = 0.5, 1.3
    s = np.where(t < t0, 200.0 * t / t0, 200.0 + 200.0 * _quintic((t - t0) / (t1 - t0)))
    # (a key passed at speed: the quintic's start is steeper than the rest of it, which the fit does not need)
    X = np.column_stack([100.0 + s, 300.0 + 0.0 * s]) + np.random.default_rng(0).normal(0, noise, (t.size, 2))
    e = movement_stop(t, X, au, px, py, 400.0, 200.0, 400.0, 0.5)
    assert e is not None
    assert abs(e - t1) <= (0.004 if noise < 0.2 else 0.012), e - t1


def test_a_rest_seen_without_noise_is_left_to_the_direct_reading():
    # (rest_edge reads where a still pen first moves exactly; the fit would only add its own error)
    au, px, py = _line()
    t = np.arange(0.0, 1.8, 0.005)
    s = np.where(t < 0.5, 400.0 * t, 200.0 + 200.0 * _quintic((t - 0.5) / 0.8))
    X = np.column_stack([100.0 + s, 300.0 + 0.0 * s])
    assert movement_stop(t, X, au, px, py, 400.0, 200.0, 400.0, 0.5, noise=0.5) is None


def test_a_departure_is_found_where_the_movement_starts():
    au, px, py = _line()
    t = np.arange(0.0, 1.5, 0.005)
    t0, t1 = 0.3, 1.0  # rest at 0 px until t0, then to a key at 250 px at t1
    s = 250.0 * _quintic((t - t0) / (t1 - t0))
    X = np.column_stack([100.0 + s, 300.0 + 0.0 * s]) + np.random.default_rng(1).normal(0, 0.3, (t.size, 2))
    e = movement_stop(t, X, au, px, py, 0.0, 250.0, 400.0, 1.0)
    assert e is not None and abs(e - t0) <= 0.012, e


def test_a_mouse_leaving_a_hold_it_sat_on_a_pixel_away_is_timed_where_it_sets_off():
    # whole pixels, reported only when they change (a mouse), the gaps filled as a still pen: the pen arrives at
    # a hold at 200 px, rests on it, then a pixel further on, and leaves at t0 for 400 px: with the device's
    # quantum the closest approach is where the pen first comes within a pixel of it, in the kernel as in numpy
    # (the mid-hold mouse regression in test_fidelity_regressions shows what it fixes)
    import contextlib

    from retime.jit import without_numba
    from retime.performance import fill_still_gaps

    au, px, py = _line()
    t = np.arange(0.0, 1.9, 0.008)
    t0 = 1.1
    s = np.where(t < 0.5, 200.0 * _quintic((t - 0.1) / 0.4), np.where(t < 0.8, 200.0, 201.0))
    s = np.where(t >= t0, 201.0 + 199.0 * _quintic((t - t0) / 0.7), s)
    X = np.round(np.column_stack([100.0 + s, 300.0 + 0.0 * s]))
    keep = np.concatenate([[True], np.any(X[1:] != X[:-1], axis=1)])
    keep[-1] = True
    tf, Xf, _ = fill_still_gaps(t[keep], X[keep])
    got = []
    for kernels in (True, False):
        with (contextlib.nullcontext() if kernels else without_numba()):
            e = movement_stop(tf, Xf, au, px, py, 200.0, 400.0, 400.0, 1.8, noise=0.3, quantum=1.0)
            assert e is not None and abs(e - t0) <= 0.03, e
            got.append(e)
    assert got[0] == pytest.approx(got[1], abs=1e-9)


def test_no_stop_without_a_rest_or_with_too_short_a_way():
    au, px, py = _line()
    t = np.arange(0.0, 1.3, 0.005)
    s = 400.0 * _quintic(t / 1.3)  # the take ends as the pen arrives: no rest shows the end
    X = np.column_stack([100.0 + s, 300.0 + 0.0 * s])
    assert movement_stop(t, X, au, px, py, 400.0, 0.0, 400.0, 0.0) is None
    # a neighbouring key 1 % of the path's size away: too short a way to fit
    assert movement_stop(t, X, au, px, py, 400.0, 396.0, 400.0, 0.0) is None


def test_the_power_law_coordinate_is_arc_on_a_line_and_slower_on_a_circle():
    s = np.arange(0.0, 200.0, 0.5)
    line = np.column_stack([s, 0.0 * s])
    assert np.allclose(power_law_coordinate(line, 0.5, 400.0), s, atol=1e-9)
    r = 40.0
    circle = np.column_stack([r * np.cos(s / r), r * np.sin(s / r)])
    u = power_law_coordinate(circle, 0.5, 400.0)
    rate = np.diff(u)[50:-50] / 0.5
    alpha = 1.0 / (STRAIGHT_RADIUS * 400.0)  # (the law's floor: curvature at a radius of two path sizes)
    assert np.allclose(rate, ((1.0 / r + alpha) / alpha) ** (1.0 / 3.0), rtol=0.01)
    u1 = power_law_coordinate(circle, 0.5, 400.0, straight_radius=1.0)
    assert np.allclose(np.diff(u1)[50:-50] / 0.5, ((1.0 / r + 1.0 / 400.0) / (1.0 / 400.0)) ** (1.0 / 3.0), rtol=0.01)


def test_the_compiled_kernels_give_the_numpy_paths_results():
    # retime.stops_kernels against the numpy code beside them: the projection exactly, the fits to rounding,
    # and so the same stop
    from retime import stops as ST
    from retime.jit import numba_available, without_numba

    if not numba_available():
        pytest.skip("numba is not installed: only the numpy path runs")
    rng = np.random.default_rng(5)
    sg = np.linspace(0.0, 300.0, 601)
    pg = np.column_stack([sg, 20.0 * np.sin(sg / 40.0)])
    P = pg[rng.integers(0, 601, 200)] + rng.normal(0, 3.0, (200, 2))
    fast = ST.arc_of_points(P, pg, sg)
    with without_numba():
        slow = ST.arc_of_points(P, pg, sg)
    assert np.array_equal(fast, slow)
    t = np.sort(rng.uniform(0, 1.0, 150))
    D = 50.0 * np.maximum(0.7 - t, 0) ** 3 + rng.normal(0, 0.1, 150)
    wins = [(0, 150), (20, 140), (40, 150)]
    grids = [np.arange(t[k0] + 0.01, t[k1 - 1] - 0.01, 0.01) for k0, k1 in wins]
    a, ca = ST._tail_fits(t, D, grids, wins)
    with without_numba():
        b, cb = ST._tail_fits(t, D, grids, wins)
    assert np.allclose(a, b, rtol=1e-7, atol=1e-9 * float(D @ D)) and np.allclose(ca, cb, rtol=1e-6, atol=1e-6)
    au, px, py = _line()
    tt = np.arange(0.0, 1.8, 0.005)
    s = np.where(tt < 0.5, 400.0 * tt, 200.0 + 200.0 * _quintic((tt - 0.5) / 0.8))
    X = np.column_stack([100.0 + s, 300.0 + 0.0 * s]) + rng.normal(0, 0.4, (tt.size, 2))
    e1 = movement_stop(tt, X, au, px, py, 400.0, 200.0, 400.0, 0.5)
    with without_numba():
        e2 = movement_stop(tt, X, au, px, py, 400.0, 200.0, 400.0, 0.5)
    assert e1 is not None and e1 == pytest.approx(e2, abs=1e-9)
    # the windows and fits in one kernel against _window and _fit_windows: arrivals, departures, a pen seen
    # still, one that runs on past the point
    cases = []
    for noise in (0.2, 0.6, 1.5):
        Xn = np.column_stack([100.0 + s, 300.0 + 0.0 * s]) + rng.normal(0, noise, (tt.size, 2))
        cases.append((tt, Xn, 400.0, 200.0, 0.5, noise))
        s2 = 250.0 * _quintic((tt - 0.3) / 0.7)
        Xd = np.column_stack([100.0 + s2, 300.0 + 0.0 * s2]) + rng.normal(0, noise, (tt.size, 2))
        cases.append((tt, Xd, 0.0, 250.0, 1.0, noise))
    Xs = np.column_stack([100.0 + s, 300.0 + 0.0 * s])
    cases.append((tt, Xs, 400.0, 200.0, 0.5, 0.5))
    s3 = 300.0 * tt
    cases.append((tt, np.column_stack([100.0 + s3, 300.0 + 0.0 * s3]), 400.0, 200.0, 0.67, 0.3))
    got = []
    for t_, X_, a_, b_, to_, nz in cases:
        e_k = movement_stop(t_, X_, au, px, py, a_, b_, 400.0, to_, noise=nz)
        with without_numba():
            e_p = movement_stop(t_, X_, au, px, py, a_, b_, 400.0, to_, noise=nz)
        assert (e_k is None) == (e_p is None) and (e_k is None or e_k == pytest.approx(e_p, abs=1e-9)), (e_k, e_p)
        got.append(e_k is not None)
    assert sum(got) >= 4 and not all(got)  # (both outcomes are exercised)
    # the power law's coordinate: to rounding (numpy's vectorised power may round the last bit otherwise)
    for n in (3, 5, 417):
        s = np.cumsum(rng.uniform(0.1, 1.0, n))
        pts = np.column_stack([s, 20.0 * np.sin(s / 30.0) + rng.normal(0, 0.3, n)])
        u1 = power_law_coordinate(pts, 0.5, 800.0)
        with without_numba():
            u2 = power_law_coordinate(pts, 0.5, 800.0)
        assert np.allclose(u1, u2, rtol=1e-13, atol=0)


def test_a_take_drawn_on_past_the_ends_is_not_fitted_as_stopping_there():
    # bench_correspondence_accuracy's overshoot: the take runs on 5-8 % of the path's length past both ends
    # at speed; its samples project onto the ends, which looks like a rest, but the pen never stops there
    # (fitting a stop put the first and last keys up to 3.4 % of the take off, the suite's p90 0.23 -> 0.34)
    from benchmarks.bench_correspondence_accuracy import key_errors, make_case

    for shape, cond in (("zigzag", "all"), ("wave", "overshoot"), ("bounce", "overshoot")):
        e = key_errors(make_case(shape, cond, 0), "auto")
        assert max(e[0], e[-1]) <= 0.5, (shape, cond, e[0], e[-1])


def test_an_overshoot_that_settles_back_is_told_from_a_take_drawn_on_past_the_point():
    # settles_back, in the kernel as in numpy: 3 px past the point and back within 0.2 s, then still (a hand
    # overshooting its stop); 3 px past and staying there, or 30 px past (bound 10 px) and back, is not
    from retime.stops_kernels import settles_back as settles_back_kernel
    from retime.stops import settles_back

    t = np.arange(0.0, 1.0, 0.005)
    p = np.array([400.0, 300.0])
    bump = np.clip(np.sin(np.pi * t / 0.3), 0.0, None) * (t < 0.3)

    def along(x):
        return np.column_stack([400.0 + x, 300.0 + 0.0 * x])

    cases = {"back": (along(3.0 * bump), True), "stays": (along(3.0 * np.minimum(t / 0.15, 1.0)), False),
             "far": (along(30.0 * bump), False), "late": (along(3.0 * np.clip(np.sin(np.pi * t / 1.2), 0, None)), False),
             "never leaves": (along(1.0 * bump), True)}
    for name, (P, want) in cases.items():
        got = settles_back(t, P, p, 0, 1.5, 10.0)
        assert got is want, name
        assert bool(settles_back_kernel(t, np.ascontiguousarray(P), p, 0, 1.5, 10.0, 0.5, 0.1)) is got, name


def test_a_rest_shivers_or_stands_still_and_a_slow_glide_does_neither():
    from retime.stops import shivers, still_from

    def stands_still(t, X):
        return still_from(t, X) is not None

    rng = np.random.default_rng(3)
    t = np.arange(0.0, 0.2, 0.005)
    glide = np.column_stack([20.0 * t + 3.0 * t ** 2, 5.0 * t])  # a path traced exactly, 5-21 px/s
    assert not shivers(glide) and not stands_still(t, glide)
    shaky = 100.0 + rng.normal(0.0, 0.3, (t.shape[0], 2))  # a resting hand's tremor
    assert shivers(shaky)
    held = np.vstack([glide[:10], np.repeat(glide[9:10], 30, axis=0)])  # a glide onto the point, then still
    assert not shivers(held) and stands_still(t, held)
    # an event-driven device's silence filled in as a held position: four reports over a quarter second
    tf = np.array([0.0, 0.119, 0.182, 0.245, 0.308, 0.334, 0.351])
    xf = np.array([[475.45, 318.66]] * 4 + [[475.45, 310.22], [475.45, 301.79], [475.45, 293.35]])
    assert stands_still(tf, xf) and not stands_still(tf[3:], xf[3:])


def test_a_pen_on_the_path_exactly_turns_where_the_path_does_and_does_not_shiver():
    from retime.stops import on_path, shivers, shows_rest

    # a path that hooks out of its start (0.1 px out and back) and then bends: its velocity turns three times
    t = np.arange(0.0, 0.3, 0.001)
    u = 0.1 * np.sin(np.pi * t / 0.03) * (t < 0.03) + 400.0 * np.clip(t - 0.03, 0.0, None) ** 2
    X = np.column_stack([u, 0.5 * u ** 1.5 - 0.04 * u ** 2])
    fine = np.linspace(0.0, 1.0, 4001) ** 2 * float(u.max()) * 1.05  # the path, finely sampled (not at the take's times)
    pts = np.column_stack([fine, 0.5 * fine ** 1.5 - 0.04 * fine ** 2])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    assert shivers(X)
    assert on_path(X, (pts, arc))
    assert shows_rest(t, X) and not shows_rest(t, X, exact=True)
    # a few samples where a sharp bend bows the curve from a chord do not matter; a hand's shake across it does
    bowed = X.copy()
    bowed[100:120] += [0.0, 0.4]
    assert on_path(bowed, (pts, arc))
    rng = np.random.default_rng(5)
    assert not on_path(X + rng.normal(0.0, 0.05, X.shape), (pts, arc))
    shaky = pts[0] + rng.normal(0.0, 0.05, (t.shape[0], 2))  # a hand at rest on the path's start
    assert not on_path(shaky, (pts, arc)) and shows_rest(t, shaky)


def test_a_rest_edge_asks_the_path_itself_for_repeated_positions_not_a_shiver():
    # rest_edge's own rest test is shows_rest's: a pen that turns back and forth by 0.05 px while it creeps at
    # 0.3 px/s, then rises as a cube, rests and leaves at 0.15 s if it is a hand (its turns are a shiver); if the
    # take is the path itself (exact) they are the path's, nothing repeats, and there is no rest to leave
    from retime.stops import rest_edge, shivers

    t = np.arange(0.0, 0.4, 0.002)
    X = np.column_stack([2000.0 * np.clip(t - 0.15, 0.0, None) ** 3 + 0.3 * t,
                         0.05 * np.sin(2 * np.pi * t / 0.02) * (t < 0.15)])
    assert shivers(X[:60])
    e = rest_edge(t, X, np.array([1.0, 0.0]), 0, t.size - 1, 30.0, 0.0)
    assert e is not None and abs(e - 0.15) <= 0.01, e
    assert rest_edge(t, X, np.array([1.0, 0.0]), 0, t.size - 1, 30.0, 0.0, exact=True) is None
    held = X.copy()
    held[:76] = X[0]  # (the path itself standing still until it rises: a rest, exact or not)
    e = rest_edge(t, held, np.array([1.0, 0.0]), 0, t.size - 1, 30.0, 0.0, exact=True)
    assert e is not None and abs(e - 0.15) <= 0.01, e


def test_reports_are_the_changes_at_their_middles_and_the_rests():
    from retime.pen_rest import reports

    t = np.arange(14) * 0.02
    X = np.array([[0, 0], [0, 0], [1, 0], [1, 0], [2, 0], [3, 0], [3, 0]] + [[4, 0]] * 7, dtype=float)
    tr, Xr = reports(t, X)
    # the first sample, each change at the middle of the two positions, and the last report's 0.12 s rest whole
    # (the change into it at its middle); reports standing for less than 0.1 s say nothing more
    np.testing.assert_allclose(tr, t[[0, 2, 4, 5, 7, 8, 9, 10, 11, 12, 13]])
    np.testing.assert_allclose(Xr[:, 0], [0, 0.5, 1.5, 2.5, 3.5, 4, 4, 4, 4, 4, 4])
    t5, same = t[:5], np.zeros((5, 2))  # (no change: the take as it is)
    assert reports(t5, same)[0] is t5


@pytest.mark.parametrize("way", [60.0, 300.0, 2000.0])
def test_latest_stop_bounds_a_minimum_jerk_stop_from_above_and_closely(way):
    # D = way * s((t1 - t) / T): the way left in arrival order; from four levels to one it bounds t1 from above
    # (the quintic's next terms are negative) by less than the time from one level to the stop
    from retime.stops import latest_stop

    T, t1, level = 0.6, 1.0, 1.5
    t = np.arange(0.0, 1.3, 0.005)
    D = way * _quintic((t1 - t) / T)
    late = latest_stop(t, D, level)
    assert late is not None
    t_in = float(t[np.nonzero(D <= level)[0][0]])
    assert t1 - 1e-9 <= late <= t1 + 0.5 * (t1 - t_in), (late, t1, t_in)
    # a way that never ran from four levels (a pen that starts beside the point) bounds nothing
    assert latest_stop(t, np.minimum(D, 3.0 * level), level) is None


def test_a_start_fitted_before_the_pen_left_its_rest_is_no_movement_of_the_pens(monkeypatch):
    # the pen rests at the start until 0.3 s, leaves as a minimum-jerk movement and hesitates on the way (its clock
    # slows by half about 0.6 s): one quintic over the whole way bends to the hesitation by starting 83 ms early,
    # while the pen still rests, which its way from four rest radii to one does not allow: the fit is refused
    # (the speed's reading times such a start instead)
    import retime.stops as stops

    au, px, py = _line()
    t = np.arange(0.0, 1.6, 0.005)
    t0, T = 0.3, 0.9
    rate = 1.0 - 0.5 * np.exp(-0.5 * ((t - 0.6) / 0.03) ** 2)
    clock = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    clock = np.where(t < t0, t, t0 + (clock - np.interp(t0, t, clock)))
    s = 300.0 * _quintic((clock - t0) / T)
    X = np.column_stack([100.0 + s, 300.0 + 0.0 * s]) + np.random.default_rng(1).normal(0, 0.3, (t.size, 2))
    e = movement_stop(t, X, au, px, py, 0.0, 300.0, 400.0, float(t[-1]), noise=0.3)
    assert e is None or abs(e - t0) <= 0.02, e
    # (the trap is real: without the bound the fit starts the movement while the pen rests)
    monkeypatch.setattr(stops, "LATE_FIT", np.inf)
    e = movement_stop(t, X, au, px, py, 0.0, 300.0, 400.0, float(t[-1]), noise=0.3)
    assert e is not None and e < t0 - 0.05, e
