"""Speed of the contour dynamic program (with its traceback) beside dtaidistance's C DTW (with its warping path).

Run::

    pip install -e '.[bench]'          # dtaidistance, benchmark-only
    python benchmarks/bench_contour_speed.py
    python benchmarks/bench_contour_speed.py --sizes 2000,5000 --repeat 5 --numpy

Both sides compute a full n × m alignment table and trace the optimal path
back, in the same process, on the same machine.  perftime's program works
on 2-D points with the paper's cost ``‖(m_{i+1} − t_k) − (m_i − t_j)‖²``
and keeps one byte per cell; dtaidistance's ``warping_path_fast`` (its C
library) works on 1-D series with ``(a_i − b_j)²``.  Times are the median
of ``--repeat`` runs after one warm-up (numba compiles, or loads its cache,
during the warm-up; that time is printed separately).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from retime.contour import _numba_kernels, contour_dp  # noqa: E402


def _median_time(fn, repeat: int) -> float:
    fn()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="2000,5000", help="comma-separated n (tables are n x n)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numpy", action="store_true", help="also time the numpy fallback (no numba)")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]

    try:
        from dtaidistance import dtw as dtai_dtw
        import dtaidistance

        dtai_version = dtaidistance.__version__
        if not hasattr(dtai_dtw, "warping_path_fast"):
            raise ImportError("dtaidistance has no warping_path_fast (its C extension is missing)")
    except ImportError as exc:
        dtai_dtw = None
        print("*" * 78)
        print(f"dtaidistance is NOT installed ({exc}); its column is left empty.")
        print("It is a benchmark-only dependency: pip install -e '.[bench]'  (or pip install dtaidistance)")
        print("*" * 78)
        dtai_version = "missing"

    t0 = time.perf_counter()
    have_numba = _numba_kernels() is not None
    rng = np.random.default_rng(0)
    M = np.cumsum(rng.normal(size=(64, 2)), axis=0)
    if have_numba:
        contour_dp(M, M[::-1].copy(), engine="numba")
    warm = time.perf_counter() - t0

    print(f"contour dynamic program with traceback vs dtaidistance {dtai_version} warping_path_fast (C); "
          f"median of {args.repeat}")
    print(f"numba: {'yes' if have_numba else 'NO (numpy fallback)'}; first call (compile or cache load) {warm:.2f} s\n")
    head = f"{'n x m':>13}  {'perftime (s)':>13}  {'MB table':>9}  {'dtaidistance (s)':>17}  {'speed-up':>9}"
    if args.numpy:
        head += f"  {'numpy (s)':>10}"
    print(head)
    for n in sizes:
        A = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        B = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        ours = _median_time(lambda: contour_dp(A, B), args.repeat)
        path, _ = contour_dp(A, B)
        assert path[0].tolist() == [0, 0] and path[-1].tolist() == [n - 1, n - 1]
        mb = n * n / 1e6  # one byte per cell
        line = f"{n:>6} x {n:<5}  {ours:>13.3f}  {mb:>9.1f}"
        if dtai_dtw is not None:
            a1 = np.ascontiguousarray(A[:, 0])
            b1 = np.ascontiguousarray(B[:, 0])
            theirs = _median_time(lambda: dtai_dtw.warping_path_fast(a1, b1), args.repeat)
            line += f"  {theirs:>17.3f}  {theirs / ours:>8.2f}x"
        else:
            line += f"  {'-':>17}  {'-':>9}"
        if args.numpy:
            tn = _median_time(lambda: contour_dp(A, B, engine="numpy"), max(1, args.repeat // 2))
            line += f"  {tn:>10.3f}"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
