"""Fidelity on real hand-drawn strokes: do the keys land where a person's pen was?

Run::

    python benchmarks/bench_real_strokes.py                 # 202 strokes, every method + DTW
    python benchmarks/bench_real_strokes.py --method auto   # one method (plus the DTW baseline)
    python benchmarks/bench_real_strokes.py --quick         # 42 strokes (every 5th Omniglot one, both pen strokes)
    python benchmarks/bench_real_strokes.py --limit 10 --set omniglot-mouse
    python benchmarks/bench_real_strokes.py --json errors.json   # every key's signed error, for diffs

:mod:`bench_fidelity` measures against a simulated performer; this measures
against strokes people drew (:mod:`benchmarks.real_strokes`): 200 Omniglot
characters' strokes drawn with a mouse in a web browser (``omniglot-mouse``)
and the two hover strokes of a real Wacom PenPartner capture
(``penpartner-pen``).  Each stroke becomes a one-node scene whose keys are
points of the stroke (every 1/8 of its arc, its corners and its ends), timed
0.3 s apart; the take is the stroke itself, and a key's truth is when the
pen was at its point, read off the events (see the module docstring of
:mod:`benchmarks.real_strokes` for the exact rules; a mouse reports only
when it moves, so the truth is good to about one sample interval).

Every method of :data:`retime.correspondence.METHODS` retimes each scene to
its take through :func:`retime.retime.retime_animation`; the baseline
``dtw`` is :func:`bench_fidelity.dtw_key_times`.  Error of key ``i``, in
frames @24 fps::

    (new_i - result.offset) - truth_i        (truth_i: s from the take's first sample)

A method that raises is counted as failed and its keys scored as the take's
whole duration.  Printed per source set: median / p90 / worst |error| per
method and key kind (start, pass, corner, end; ``inner`` = pass + corner),
failures and seconds per stroke; the default method's worst strokes; and,
as information (no target), the default method against DTW on inner keys.
Progress goes to stderr.

Reading the figures: every key point is one of the take's own samples, so
the DTW baseline, which times a key by the samples matched to its point,
is at its best here (a take never passes exactly through a key in real use).
A key's truth is the middle of the pen's visit to its point (the samples
within one device quantum of it: a mouse that runs a pixel past a turn,
pauses and comes back is one visit); keys whose point the pen passes again
later are counted apart (``revisited``: which pass the performer meant is
not known).  A mouse sends nothing while it is still: after mousedown many
Omniglot writers hesitate (up to 2.6 s) before the first move event; the
truth puts the start one interval before that event, and a method that
reads the take's first sample misses it (the start column).  Two Omniglot
strokes report the end point again at mouseup, up to 0.3 s after arriving;
the truth is the arrival.  The second PenPartner stroke is a slow, jittery
hover: 54 of its 67 keys are "corners" of the sensor's noise.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

if __name__ == "__main__":  # runnable from anywhere in the checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_fidelity import BASELINE, Outcome, _cell, _stats, run_method  # noqa: E402
from benchmarks.fidelity_scenes import FPS  # noqa: E402
from benchmarks.real_strokes import SETS, RealCase, Stroke, all_strokes, make_case  # noqa: E402

COLUMNS = ("start", "pass", "corner", "end", "inner", "revisited", "all")
QUICK_EVERY = 5  #: --quick keeps every 5th Omniglot stroke (and both pen strokes)
WORST_SHOWN = 8


def _mask(case: RealCase, column: str) -> np.ndarray:
    if column == "all":
        return np.ones(case.kinds.shape[0], dtype=bool)
    if column == "revisited":
        return case.revisited.copy()
    once = ~case.revisited
    if column == "inner":
        return ((case.kinds == "pass") | (case.kinds == "corner")) & once
    return (case.kinds == column) & once


def _errors(outcomes: list[Outcome], column: str = "all") -> np.ndarray:
    v = [o.err[_mask(o.case, column)] for o in outcomes]
    return np.concatenate(v) if v else np.zeros(0)


def select_strokes(quick: bool = False, limit: int | None = None, sets: tuple[str, ...] = SETS) -> list[Stroke]:
    """The run's strokes: every qualifying one, or with ``quick`` every 5th Omniglot stroke and both pen strokes."""
    strokes = all_strokes(sets)
    if quick:
        om = [s for s in strokes if s.set == "omniglot-mouse"][::QUICK_EVERY]
        strokes = om + [s for s in strokes if s.set != "omniglot-mouse"]
    if limit is not None:
        strokes = strokes[:limit]
    return strokes


def _parser() -> argparse.ArgumentParser:
    from retime.correspondence import METHODS

    ap = argparse.ArgumentParser(
        prog="bench_real_strokes.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Strokes: 200 Omniglot mouse strokes (tests/fixtures/strokes, MIT) and 2 PenPartner hover strokes "
               "(tests/fixtures/tablets/captures, ODbL). How a stroke becomes a case: benchmarks/real_strokes.py. "
               "Errors are frames @24 fps, median/p90/worst of |new - truth|.")
    ap.add_argument("--method", default=None,
                    help=f"only this method (one of {', '.join(METHODS)}), plus the DTW baseline")
    ap.add_argument("--no-baseline", action="store_true", help="skip the DTW baseline")
    ap.add_argument("--quick", action="store_true",
                    help=f"every {QUICK_EVERY}th Omniglot stroke and both pen strokes (42 strokes)")
    ap.add_argument("--limit", type=int, default=None, metavar="N", help="only the first N strokes (after --quick)")
    ap.add_argument("--set", dest="sets", action="append", default=None, metavar="SET",
                    help=f"only this source set ({', '.join(SETS)}); may be repeated")
    ap.add_argument("--verbose", action="store_true", help="print a line per stroke and method (stderr)")
    ap.add_argument("--json", metavar="FILE", default=None,
                    help="also write every key's signed error (frames) per stroke and method as JSON")
    return ap


def main(argv: list[str] | None = None) -> int:
    from retime.correspondence import DEFAULT_METHOD, METHODS

    ap = _parser()
    args = ap.parse_args(argv)
    if args.method is not None and args.method not in METHODS:
        ap.error(f"--method {args.method!r}: expected one of {', '.join(METHODS)}")
    if args.limit is not None and args.limit < 1:
        ap.error(f"--limit {args.limit}: expected a positive number of strokes")
    sets = tuple(dict.fromkeys(args.sets)) if args.sets else SETS
    for s in sets:
        if s not in SETS:
            ap.error(f"--set {s!r}: expected one of {', '.join(SETS)}")
    if args.json is not None:
        parent = Path(args.json).resolve().parent
        if not parent.is_dir():
            ap.error(f"--json {args.json}: no such directory {parent}")
    methods = [args.method] if args.method else list(METHODS)
    if not args.no_baseline:
        methods.append(BASELINE)
    default = DEFAULT_METHOD if DEFAULT_METHOD in methods else methods[0]

    t_start = time.perf_counter()
    strokes = select_strokes(args.quick, args.limit, sets)
    if not strokes:
        print("no stroke selected", file=sys.stderr)
        return 2
    outcomes: list[Outcome] = []
    cases: list[RealCase] = []
    for si, stroke in enumerate(strokes):
        case = make_case(stroke)
        cases.append(case)
        for m in methods:
            print(f"\r[{si + 1}/{len(strokes)}] {stroke.name[:48]:<48} {m:<10}", end="", file=sys.stderr, flush=True)
            o = run_method(case, m)
            outcomes.append(o)
            if o.failure:
                print(f"\n  {m} failed on {stroke.name}: {o.failure.splitlines()[0]}", file=sys.stderr)
            if args.verbose:
                print(f"\n  {stroke.name:<48}{m:<10}{_cell(_stats(o.err)):>20}{o.seconds:>8.2f}s", file=sys.stderr)
    print(file=sys.stderr)
    elapsed = time.perf_counter() - t_start

    def sel(method: str, set_: str | None = None) -> list[Outcome]:
        return [o for o in outcomes if o.method == method and (set_ is None or o.case.set == set_)]

    present = [s for s in SETS if any(c.set == s for c in cases)]
    n_keys = sum(c.knots.shape[0] for c in cases)
    counts = ", ".join(f"{sum(c.set == s for c in cases)} {s}" for s in present)
    print(f"bench_real_strokes: {len(cases)} strokes ({counts}), {n_keys} keys per method, {elapsed:.0f} s")
    print("key time error |new - truth| against real strokes, frames @24 fps: median/p90/worst "
          "(inner = pass + corner; truth read off the events, good to about one sample interval)\n")
    w = 19
    for set_ in present + (["all"] if len(present) > 1 else []):
        cs = [c for c in cases if set_ == "all" or c.set == set_]
        nk = {col: int(sum(_mask(c, col).sum() for c in cs)) for col in COLUMNS}
        print(f"[{set_}] {len(cs)} strokes; keys: " + ", ".join(f"{nk[c]} {c}" for c in COLUMNS[:4] + ("revisited",)))
        print(f"{'method':<10}" + "".join(f"{c:>{w}}" for c in COLUMNS) + f"{'failed':>8}{'s/stroke':>9}")
        for m in methods:
            os_ = sel(m, None if set_ == "all" else set_)
            row = [_cell(_stats(_errors(os_, col))) for col in COLUMNS]
            fails = sum(1 for o in os_ if o.failure)
            secs = np.mean([o.seconds for o in os_]) if os_ else 0.0
            print(f"{m:<10}" + "".join(f" {c:>{w - 1}}" for c in row) + f"{fails:>8}{secs:>9.3f}")
        print()

    # ---------------------------------------------------------------- the default method's worst strokes
    dflt = sel(default)
    by_dtw = {o.case.name: o for o in sel(BASELINE)} if BASELINE in methods else {}
    print(f"worst strokes for {default} (by worst |error| over all keys; frames):")
    print(f"  {'stroke':<48}{'set':<16}{'keys':>5}{'worst':>8}  {'at':<7}{'median':>8}"
          + (f"{'dtw worst':>11}" if by_dtw else "") + "  failure")
    ranked = sorted(dflt, key=lambda o: -float(np.max(np.abs(o.err))) if o.err.size else 0.0)
    for o in ranked[:WORST_SHOWN]:
        a = np.abs(o.err)
        q = int(np.argmax(a))
        extra = f"{np.max(np.abs(by_dtw[o.case.name].err)):>11.2f}" if o.case.name in by_dtw else ""
        fail = o.failure.splitlines()[0] if o.failure else ""
        print(f"  {o.case.name[:47]:<48}{o.case.set:<16}{a.shape[0]:>5}{a[q]:>8.2f}  "
              f"{o.case.kinds[q] + ' ' + str(q):<7}{np.median(a):>8.2f}{extra}  {fail}")
    print()

    # ---------------------------------------------------------------- must show (information)
    rows: list[tuple[str, float]] = []
    if BASELINE in methods and default != BASELINE:
        for set_ in present + (["all"] if len(present) > 1 else []):
            d = _stats(_errors(sel(default, None if set_ == "all" else set_), "inner"))
            b = _stats(_errors(sel(BASELINE, None if set_ == "all" else set_), "inner"))
            rows.append((f"{set_}, inner keys: {default} median - dtw median (frames)", d[0] - b[0]))
            rows.append((f"{set_}, inner keys: {default} p90 - dtw p90 (frames)", d[1] - b[1]))
    fails = sum(1 for o in dflt if o.failure)
    rows.append((f"{default} failures", float(fails)))
    print(f"must show (default method: {default}; information, no targets yet):")
    for label, val in rows:
        print(f"  {label:<64}{val:>9.3f}   info")

    if args.json:
        import json

        doc = {
            "methods": methods,
            "default": default,
            "seconds": elapsed,
            "must_show": [{"label": lb, "value": float(v)} for lb, v in rows],
            "strokes": [{"set": o.case.set, "stroke": o.case.name, "method": o.method, "failure": o.failure,
                         "key_kind": [str(k) for k in o.case.kinds], "truth_s": [float(v) for v in o.case.truth],
                         "error_frames": [float(e) for e in o.err]} for o in outcomes],
        }
        Path(args.json).write_text(json.dumps(doc, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
