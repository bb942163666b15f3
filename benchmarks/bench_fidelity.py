"""Fidelity: do the keys land where a (simulated) human performer put them?

Run::

    python benchmarks/bench_fidelity.py                # every scene, 3 seeds per preset (a few minutes)
    python benchmarks/bench_fidelity.py --quick        # a subset, one seed (under a minute)
    python benchmarks/bench_fidelity.py --method auto  # one method (plus the DTW baseline)
    python benchmarks/bench_fidelity.py --scene bounce400 --by-scene   # one class (or a name part), per scene
    python benchmarks/bench_fidelity.py --json errors.json             # every key's error, for diffs
    python benchmarks/bench_fidelity.py --method auto --steady         # also the hands without tremor
    python benchmarks/bench_fidelity.py --method auto --studio         # also the mouse as the studio records it

For every scene of :mod:`benchmarks.fidelity_scenes` (the bundled scenes and
generated ones: zero-tangent turnarounds, eases into holds, a 400-key bounce,
a 1,000-key baked curve, retracing pendulums, loops, letters) the human
performer model (:mod:`capture.performer`, presets ``careful`` and
``sloppy``) traces the motion path (view ``front``, 1280x720) to a random
smooth new timing, and each method of :data:`retime.correspondence.METHODS`
retimes the scene to the take through :func:`retime.retime.retime_animation`.
Turnaround scenes are also performed without tremor, wobble, hooks or
sample jitter (``careful-jitterfree``).  The ``mouse`` preset is a careful
hand on a mouse: whole pixels, reported (at 125 Hz) only when they change,
so a still pen leaves no samples at all.  ``--steady`` adds the careful and
sloppy hands without tremor (``careful-steady``, ``sloppy-steady``), as a
tablet driver's smoothing gives them: their shake can read a tenth of a
pixel (two-keys' ends; their wobble still reads 0.8 px over baked corners),
and the readings of rests and turns scale with it.  ``--studio`` adds the mouse
as the studio records it (``mouse-studio``): the studio shows the viewport at a
scale under 1 and maps the mouse's window pixels into it, so the take lies on
a grid of 1 / 0.7 = 1.43 viewport pixels instead of whole pixels.

Error of key ``i`` (a free knot of the warp), in frames @24 fps::

    (new_i - result.offset) - (truth_i - take.t[0])

``new_i - offset`` is the key's time in the performance (seconds from its
first sample); ``truth_i`` is when the performer passed the key's point
(see :mod:`capture.performer` for the exact definition at cusps and holds).

Baseline ``dtw``: classic dynamic time warping, written here, between the
motion path resampled by arc length (keys inserted) and the take, both ends
anchored, Euclidean cost, steps (1,0), (0,1), (1,1); computed coarse to fine
(a full DTW on both sequences decimated, then a full-resolution DTW inside a
band around it).  A key's time is the middle of the take samples matched to
its point (the first key: the last sample matched to the start; the last
key: the first sample matched to the end; a hold's two keys: the first and
the last sample matched to it).

Printed, for each preset:

* median / p90 / worst |error| per method and scene class, with failures
  (a method's exception is counted and printed, its keys scored as the
  take's whole duration) and seconds per take;
* the same by what the pen does at the key (``PerformedTake.key_kind``:
  start, pass, turn, arrive, leave, end);
* the stops once more against the movement onset / offset (speed at 5 % of
  the submovement's peak: ``PerformedTake.onset_truth``), since a
  minimum-jerk stop creeps over its last fraction of a pixel;

then the must-show figures of issue 12, each with its target and
PASS/FAIL (rows in parentheses are information).  Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

if __name__ == "__main__":  # runnable from anywhere in the checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.fidelity_scenes import CLASSES, FPS, STEADY_PRESETS, STUDIO_PRESETS, Case, all_scenes, make_take  # noqa: E402
from capture.performer import ONSET_FRACTION  # noqa: E402

BASELINE = "dtw"
PRESETS = ("careful", "sloppy", "mouse")
DTW_SPACING = 0.5  #: px between the baseline's motion-path points (at most DTW_MAX_ROWS of them)
DTW_MAX_ROWS = 12000
QUICK_SCENES = ("bounce.gltf", "pendulum.gltf", "turn-cubicspline", "turn-shuttle", "ease-final-hold",
                "mid-hold", "bounce-400keys", "pendulum-retrace", "letter-brace")


# --------------------------------------------------------------------------- DTW baseline
try:
    from numba import njit as _njit
except ImportError:  # pragma: no cover - numba is a dependency; plain Python is the fallback
    def _njit(*args, **kwargs):
        return (lambda f: f) if not args or not callable(args[0]) else args[0]


@_njit(cache=True)
def _dtw_band(a, b, lo, hi):  # pragma: no cover - compiled
    """Banded DTW table: row i covers columns lo[i]..hi[i]; returns (table, row offsets)."""
    n = a.shape[0]
    off = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        off[i + 1] = off[i] + hi[i] - lo[i] + 1
    D = np.empty(off[n])
    inf = np.inf
    for i in range(n):
        for j in range(lo[i], hi[i] + 1):
            dx = a[i, 0] - b[j, 0]
            dy = a[i, 1] - b[j, 1]
            c = np.sqrt(dx * dx + dy * dy)
            best = inf
            if i == 0 and j == 0:
                best = 0.0
            if j > lo[i]:
                v = D[off[i] + j - 1 - lo[i]]
                if v < best:
                    best = v
            if i > 0:
                if lo[i - 1] <= j <= hi[i - 1]:
                    v = D[off[i - 1] + j - lo[i - 1]]
                    if v < best:
                        best = v
                if lo[i - 1] <= j - 1 <= hi[i - 1]:
                    v = D[off[i - 1] + j - 1 - lo[i - 1]]
                    if v < best:
                        best = v
            D[off[i] + j - lo[i]] = c + best
    return D, off


@_njit(cache=True)
def _dtw_back(D, off, lo, hi, n, m):  # pragma: no cover - compiled
    """Backtrack a banded table from (n - 1, m - 1) to (0, 0): path rows and columns."""
    ii = np.empty(n + m, dtype=np.int64)
    jj = np.empty(n + m, dtype=np.int64)
    i, j, k = n - 1, m - 1, 0
    inf = np.inf
    while True:
        ii[k] = i
        jj[k] = j
        k += 1
        if i == 0 and j == 0:
            break
        d = inf
        u = inf
        l = inf
        if i > 0 and lo[i - 1] <= j - 1 <= hi[i - 1] and j > 0:
            d = D[off[i - 1] + j - 1 - lo[i - 1]]
        if i > 0 and lo[i - 1] <= j <= hi[i - 1]:
            u = D[off[i - 1] + j - lo[i - 1]]
        if j > lo[i]:
            l = D[off[i] + j - 1 - lo[i]]
        if d <= u and d <= l:
            i -= 1
            j -= 1
        elif u <= l:
            i -= 1
        else:
            j -= 1
    return ii[:k][::-1].copy(), jj[:k][::-1].copy()


def _dtw(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    D, off = _dtw_band(a, b, lo.astype(np.int64), hi.astype(np.int64))
    return _dtw_back(D, off, lo.astype(np.int64), hi.astype(np.int64), a.shape[0], b.shape[0])


def dtw_path(a: np.ndarray, b: np.ndarray, coarse: int = 1500, radius: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """DTW alignment of ``a`` (n, 2) and ``b`` (m, 2), ends anchored, coarse to fine.

    Classic DTW (Euclidean cost, steps (1, 0), (0, 1), (1, 1), path from
    (0, 0) to (n - 1, m - 1)).  Above ``coarse`` points a side is first
    aligned decimated to about ``coarse`` points; the full-resolution DTW
    then runs inside that path widened by ``radius`` coarse cells.

    Returns
    -------
    ii, jj : ndarray of int
        The warping path: ``a[ii[k]]`` is matched to ``b[jj[k]]``; both
        non-decreasing.
    """
    n, m = a.shape[0], b.shape[0]
    if n <= coarse and m <= coarse:
        return _dtw(a, b, np.zeros(n, np.int64), np.full(n, m - 1, np.int64))
    fa = max(1, int(np.ceil(n / coarse)))
    fb = max(1, int(np.ceil(m / coarse)))
    ca, cb = a[::fa], b[::fb]
    ci, cj = dtw_path(ca, cb, coarse, radius)
    nc = ca.shape[0]
    lo_c = np.full(nc, np.iinfo(np.int64).max)
    hi_c = np.full(nc, -1)
    np.minimum.at(lo_c, ci, cj)
    np.maximum.at(hi_c, ci, cj)
    pad_lo = np.minimum.accumulate(np.concatenate([lo_c, np.full(radius, lo_c[-1])])[::-1])[::-1]
    lo_w = np.array([pad_lo[max(0, r - radius)] for r in range(nc)]) - radius
    hi_w = np.array([hi_c[min(nc - 1, r + radius)] for r in range(nc)]) + radius
    rows = np.minimum(np.arange(n) // fa, nc - 1)
    lo = np.clip(lo_w[rows] * fb, 0, m - 1)
    hi = np.clip((hi_w[rows] + 1) * fb - 1, 0, m - 1)
    lo[0] = 0
    hi[-1] = m - 1
    lo = np.minimum.accumulate(lo[::-1])[::-1]  # monotone band edges
    hi = np.maximum.accumulate(hi)
    return _dtw(a, b, lo, hi)


def dtw_key_times(case: Case) -> np.ndarray:
    """Key times (s from the take's first sample) by the plain endpoint-anchored DTW baseline."""
    motion, take = case.motion, case.take
    arc = motion.arc
    key_arc = np.interp(case.knots, motion.t, arc)
    n_res = int(np.clip(arc[-1] / DTW_SPACING, 300, DTW_MAX_ROWS))
    s = np.unique(np.concatenate([np.linspace(0.0, arc[-1], n_res), key_arc]))
    path_pts = np.column_stack([np.interp(s, arc, motion.screen[:, j]) for j in range(2)])
    ii, jj = dtw_path(path_pts, take.xy[:, :2])
    rows = np.searchsorted(s, key_arc)
    t = take.t - take.t[0]
    k = key_arc.shape[0]
    out = np.empty(k)
    for q in range(k):
        cols = jj[ii == rows[q]]
        first, last = t[cols.min()], t[cols.max()]
        in_hold_prev = q > 0 and rows[q - 1] == rows[q]
        in_hold_next = q < k - 1 and rows[q + 1] == rows[q]
        if in_hold_next and not in_hold_prev:
            out[q] = first  # a hold begins: the pen arrives
        elif in_hold_prev and not in_hold_next:
            out[q] = last  # a hold ends: the pen leaves
        elif q == 0:
            out[q] = last  # the pen leaves the start
        elif q == k - 1:
            out[q] = first  # the pen reaches the end
        else:
            out[q] = 0.5 * (first + last)
    return np.maximum.accumulate(out)


# --------------------------------------------------------------------------- one run
@dataclass
class Outcome:
    """Errors of one method on one case (frames @24 fps, signed), or its failure.

    ``case`` is a :class:`~benchmarks.fidelity_scenes.Case` (or a
    :class:`~benchmarks.real_strokes.RealCase`: anything with ``truth``,
    ``knots``, ``motion``, ``take`` and :meth:`retimed`).
    """

    case: Any
    method: str
    err: np.ndarray
    seconds: float
    failure: str | None = None


def run_method(case: Any, method: str) -> Outcome:
    """Retime ``case`` with ``method`` (``case.retimed(method)``) or the DTW baseline; never raises."""
    t0 = time.perf_counter()
    truth = case.truth
    try:
        perf = dtw_key_times(case) if method == BASELINE else case.retimed(method)
        err = (perf - truth) * FPS
        if err.shape != truth.shape or not np.all(np.isfinite(err)):
            raise FloatingPointError("non-finite key times")
        return Outcome(case, method, err, time.perf_counter() - t0)
    except Exception as exc:  # a method that fails is counted, never fatal
        msg = f"{type(exc).__name__}: {exc}"
        full = np.full(truth.shape, case.take.duration * FPS)
        return Outcome(case, method, full, time.perf_counter() - t0, msg + "\n" + traceback.format_exc(limit=3))


def _onset_err(o: Outcome) -> np.ndarray:
    """Errors (frames) against the 5 %-of-peak-speed onset / offset at stops; NaN at other keys."""
    tk = o.case.take
    return o.err - (tk.onset_truth - tk.truth) * FPS


def _stats(v: np.ndarray) -> tuple[float, float, float]:
    a = np.abs(v)
    if a.size == 0:
        return (np.nan, np.nan, np.nan)
    return float(np.median(a)), float(np.percentile(a, 90)), float(a.max())


def _cell(st: tuple[float, float, float]) -> str:
    if np.isnan(st[0]):
        return "-"
    return "{:.2f}/{:.2f}/{:.2f}".format(*st)


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


# --------------------------------------------------------------------------- main
def build_cases(quick: bool, seeds: int, scene_filter: str | None = None, extra: tuple[str, ...] = ()) -> list[Case]:
    """The takes: every scene by :data:`PRESETS` and ``extra`` presets, ``seeds`` each, and turning scenes once
    ``careful-jitterfree``."""
    scenes = all_scenes()
    if quick:
        scenes = [s for s in scenes if s.name in QUICK_SCENES]
    if scene_filter:
        scenes = [s for s in scenes if scene_filter in s.name or scene_filter == s.cls]
    cases = []
    for fs in scenes:
        for p in PRESETS + extra:
            for seed in range(seeds):
                cases.append(make_take(fs, p, seed))
        if fs.cls == "turnaround" or fs.turn_times or fs.final_hold_time is not None:
            cases.append(make_take(fs, "careful-jitterfree", 0))
    return cases


def main(argv: list[str] | None = None) -> int:
    from retime.correspondence import DEFAULT_METHOD, METHODS

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="a subset of the scenes, one seed (under a minute)")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per scene and preset (default 3, 1 with --quick)")
    ap.add_argument("--method", default=None, help=f"only this method (one of {', '.join(METHODS)}), plus the DTW baseline")
    ap.add_argument("--scene", default=None, help="only scenes whose name contains this, or a class name")
    ap.add_argument("--no-baseline", action="store_true", help="skip the DTW baseline")
    ap.add_argument("--verbose", action="store_true", help="print a line per case and method")
    ap.add_argument("--by-scene", action="store_true", help="also print median/p90/worst per scene and method")
    ap.add_argument("--steady", action="store_true",
                    help="also the careful and sloppy hands without tremor (careful-steady, sloppy-steady: a tablet "
                         "driver's smoothing takes it out), on every scene and seed; not in the must-show rows")
    ap.add_argument("--studio", action="store_true",
                    help="also the mouse as the studio records it (mouse-studio: its window pixels scaled into the "
                         "viewport, a grid of 1.43 px), on every scene and seed; not in the must-show rows")
    ap.add_argument("--json", metavar="FILE", default=None,
                    help="also write every key's error (frames) per case and method, and the must-show rows, as JSON")
    args = ap.parse_args(argv)
    seeds = args.seeds or (1 if args.quick else 3)
    if args.method is not None and args.method not in METHODS:
        ap.error(f"--method {args.method!r}: expected one of {', '.join(METHODS)}")
    methods = [args.method] if args.method else list(METHODS)
    if not args.no_baseline:
        methods.append(BASELINE)
    default = DEFAULT_METHOD if DEFAULT_METHOD in methods else methods[0]

    t_start = time.perf_counter()
    extra = (STEADY_PRESETS if args.steady else ()) + (STUDIO_PRESETS if args.studio else ())
    shown = PRESETS + extra + ("careful-jitterfree",)
    cases = build_cases(args.quick, seeds, args.scene, extra)
    if not cases:
        print("no scene matches", file=sys.stderr)
        return 2
    outcomes: list[Outcome] = []
    for ci, case in enumerate(cases):
        for m in methods:
            print(f"\r[{ci + 1}/{len(cases)}] {case.fs.name} {case.preset} seed {case.seed}: {m:<10}",
                  end="", file=sys.stderr, flush=True)
            o = run_method(case, m)
            outcomes.append(o)
            if o.failure:
                print(f"\n  {m} failed on {case.fs.name}/{case.preset}/{case.seed}: {o.failure.splitlines()[0]}",
                      file=sys.stderr)
            if args.verbose:
                st = _stats(o.err)
                print(f"\n  {case.fs.name:<26}{case.preset:<20}{case.seed:>2} {m:<10}{_cell(st):>20}"
                      f"{o.seconds:>8.2f}s", file=sys.stderr)
    print(file=sys.stderr)
    elapsed = time.perf_counter() - t_start

    def sel(method, preset=None, cls=None, scene=None):
        return [o for o in outcomes if o.method == method and (preset is None or o.case.preset == preset)
                and (cls is None or o.case.fs.cls == cls) and (scene is None or o.case.fs.name == scene)]

    def cat(os_):
        return np.concatenate([o.err for o in os_]) if os_ else np.zeros(0)

    classes = [c for c in CLASSES if any(o.case.fs.cls == c for o in outcomes)]
    n_keys = sum(o.err.shape[0] for o in outcomes if o.method == methods[0])
    print(f"bench_fidelity: {len(cases)} takes ({len({c.fs.name for c in cases})} scenes; presets "
          f"{', '.join(PRESETS + extra)} x {seeds} seed(s), + careful-jitterfree on turning scenes), {n_keys} keys per method, "
          f"{elapsed:.0f} s")
    print("key time error |new - truth|, frames @24 fps: median/p90/worst\n")
    for preset in shown:
        if not any(o.case.preset == preset for o in outcomes):
            continue
        cols = ["all"] + [c for c in classes if sel(methods[0], preset, c)]
        w = 19
        print(f"[{preset}]")
        print(f"{'method':<10}" + "".join(f"{c:>{w}}" for c in cols) + f"{'failed':>8}{'s/take':>8}")
        for m in methods:
            row = [_stats(cat(sel(m, preset)))] + [_stats(cat(sel(m, preset, c))) for c in cols[1:]]
            os_ = sel(m, preset)
            fails = sum(1 for o in os_ if o.failure)
            secs = np.mean([o.seconds for o in os_]) if os_ else 0.0
            print(f"{m:<10}" + "".join(f" {_cell(st):>{w - 1}}" for st in row) + f"{fails:>8}{secs:>8.2f}")
        print()

    if args.by_scene:
        w = 19
        for preset in shown:
            scenes = list(dict.fromkeys(o.case.fs.name for o in outcomes if o.case.preset == preset))
            if not scenes:
                continue
            print(f"[{preset}] per scene")
            print(f"{'scene':<26}" + "".join(f"{m:>{w}}" for m in methods))
            for sc in scenes:
                print(f"{sc:<26}" + "".join(f" {_cell(_stats(cat(sel(m, preset, scene=sc)))):>{w - 1}}" for m in methods))
            print()

    kinds = ("start", "pass", "turn", "arrive", "leave", "end")
    print("the same by what the pen does at the key (start: leaves the start after the lag; turn: dwell and "
          "hook at a cusp or reversal; arrive/leave: a hold; end: reaches the end, then rests; not shown: "
          "rest-start/rest-end, an animation that starts/ends with a hold, timed by the take's first/last sample)\n")
    for preset in shown:
        if not any(o.case.preset == preset for o in outcomes):
            continue
        w = 19
        print(f"[{preset}]")
        print(f"{'method':<10}" + "".join(f"{k:>{w}}" for k in kinds))
        for m in methods:
            os_ = sel(m, preset)
            cells = []
            for kd in kinds:
                v = [o.err[o.case.take.key_kind == kd] for o in os_]
                cells.append(_cell(_stats(np.concatenate(v) if v else np.zeros(0))))
            print(f"{m:<10}" + "".join(f" {c:>{w - 1}}" for c in cells))
        print()

    onset_kinds = ("start", "arrive", "leave", "end")
    print(f"stops measured instead against the movement onset / offset (speed at "
          f"{ONSET_FRACTION:.0%} of the submovement's peak, the motor-control convention; "
          "the exact truth is when the pen's minimum-jerk stop ends)\n")
    for preset in shown:
        if not any(o.case.preset == preset for o in outcomes):
            continue
        w = 19
        print(f"[{preset}]")
        print(f"{'method':<10}" + "".join(f"{k:>{w}}" for k in onset_kinds))
        for m in methods:
            os_ = sel(m, preset)
            cells = []
            for kd in onset_kinds:
                v = [_onset_err(o)[o.case.take.key_kind == kd] for o in os_]
                v = np.concatenate(v) if v else np.zeros(0)
                cells.append(_cell(_stats(v[np.isfinite(v)])))
            print(f"{m:<10}" + "".join(f" {c:>{w - 1}}" for c in cells))
        print()

    # ---------------------------------------------------------------- must show
    print(f"must show (default method: {default}):")
    rows = []
    careful = _stats(cat(sel(default, "careful")))
    sloppy = _stats(cat(sel(default, "sloppy")))
    rows.append(("careful median (frames)", careful[0], "<= 0.1", careful[0] <= 0.1))
    rows.append(("careful worst (frames)", careful[2], "<= 0.5", careful[2] <= 0.5))
    rows.append(("sloppy median (frames)", sloppy[0], "<= 0.5", sloppy[0] <= 0.5))
    rows.append(("sloppy worst (frames)", sloppy[2], "<= 2", sloppy[2] <= 2.0))
    mouse = _stats(cat(sel(default, "mouse")))
    if sel(default, "mouse"):
        rows.append(("  (mouse, event-driven: median, frames)", mouse[0], "info", True))
        rows.append(("  (mouse, event-driven: worst, frames)", mouse[2], "info", True))
    b = np.abs(cat(sel(default, "careful", "bounce400")))
    if b.size:
        rows.append(("400-key bounce mean (frames, careful)", float(b.mean()), "<= 0.25", b.mean() <= 0.25))
        rows.append(("400-key bounce max (frames, careful)", float(b.max()), "<= 1", b.max() <= 1.0))
    turn_ms = []
    for o in sel(default, "careful-jitterfree"):
        tt = np.asarray(o.case.fs.turn_times)
        if tt.size:
            q = np.nonzero(np.isin(np.round(o.case.knots, 9), np.round(tt, 9)))[0]
            turn_ms.append(np.abs(o.err[q]) / FPS * 1000.0)
    if turn_ms:
        v = np.concatenate(turn_ms)
        rows.append(("zero-tangent turns, jitter-free: worst (ms)", float(v.max()), "<= 5", v.max() <= 5.0))
    for preset, verdict in (("careful-jitterfree", True), ("careful", False)):
        hold_ms = []
        for o in sel(default, preset):
            ft = o.case.fs.final_hold_time
            if ft is not None:
                q = int(np.argmin(np.abs(o.case.knots - ft)))
                hold_ms.append(abs(o.err[q]) / FPS * 1000.0)
        if hold_ms:
            worst = float(max(hold_ms))
            if verdict:
                rows.append((f"final hold arrival, {preset}: worst (ms)", worst, "<= 10", worst <= 10.0))
            else:
                rows.append((f"  (final hold arrival, {preset}: worst, ms)", worst, "info", True))
            ons = [abs(_onset_err(o)[int(np.argmin(np.abs(o.case.knots - o.case.fs.final_hold_time)))]) / FPS * 1000
                   for o in sel(default, preset) if o.case.fs.final_hold_time is not None]
            ons = [v for v in ons if np.isfinite(v)]
            if ons:
                rows.append((f"  (final hold, {preset}, vs {ONSET_FRACTION:.0%}-speed offset, ms)", float(max(ons)),
                             "info", True))
    if BASELINE in methods and default != BASELINE:
        d = _stats(cat(sel(BASELINE, "careful")))
        rows.append((f"faithful (careful): {default} median - dtw median", careful[0] - d[0], "<= 0",
                     careful[0] <= d[0] + 1e-3))
        rows.append((f"faithful (careful): {default} worst - dtw worst", careful[2] - d[2], "<= 0",
                     careful[2] <= d[2] + 1e-3))
        rows.append(("  (dtw careful median / worst, frames)", d[0], f"{d[2]:.3f}", True))
    fails = sum(1 for o in outcomes if o.failure and o.method == default)
    rows.append((f"{default} failures", float(fails), "0", fails == 0))
    for label, val, target, ok in rows:
        verdict = "" if label.startswith("  (") else _verdict(bool(ok))
        print(f"  {label:<60}{val:>9.3f}   target {target:<8}{verdict}")
    if args.json:
        import json

        doc = {
            "methods": methods,
            "default": default,
            "seconds": elapsed,
            "must_show": [{"label": lb.strip(), "value": float(v), "target": tg,
                           "pass": None if lb.startswith("  (") else bool(ok)} for lb, v, tg, ok in rows],
            "cases": [{"scene": o.case.fs.name, "class": o.case.fs.cls, "preset": o.case.preset, "seed": o.case.seed,
                       "method": o.method, "failure": o.failure, "key_kind": list(o.case.take.key_kind),
                       "error_frames": [float(e) for e in o.err]} for o in outcomes],
        }
        Path(args.json).write_text(json.dumps(doc, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
