"""Benchmark: the studio's frame time while a take is drawn and re-matched live.

    python benchmarks/bench_studio.py [--rate HZ ...] [--seconds S] [--size WxH] [--quick]

Headless (SDL dummy driver).  A ball keyed 50 times (25 bounces) whose
motion path has 5,000 samples, performed by the studio's simulated pen
(``sim:path``) with an ease-in/out timing at each ``--rate``; every frame
reads the new samples, matches the take so far against the path up to the
pen (the live method, min-max), and draws the window.  At pen-up the whole
take is matched with the session's method, once in the frame and once on
the studio's worker thread while frames go on at 60 Hz, as the window does.  Frames are stepped
on a manual clock at 60 Hz, so every run draws the same take; the wall
time of each ``Studio.step`` is measured.

Prints, per rate, the median / 90th percentile / worst frame time while
recording, the same for idle frames (the window drawn with no take: the
reference measured in the same run) and their ratio, and the pen-up stall
(the full match and retiming of the finished take with the session's
method).  Aim: under 16 ms per frame while recording.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

from benchmarks.bench_retime import make_case  # noqa: E402


def _stats(ms: list[float]) -> str:
    a = np.asarray(ms)
    return f"median {np.median(a):6.2f} ms   p90 {np.percentile(a, 90):6.2f} ms   worst {a.max():6.2f} ms"


def run(rate: float, seconds: float, size: tuple[int, int], method: str, folder: Path,
        background: bool = False) -> dict:
    from perftime.studio.app import Studio
    from perftime.studio.session import Session
    from perftime.studio.tour import Driver, ManualClock
    from scenefiles.native import save_native

    scene = make_case()[0]
    path = folder / "ball50.json"
    if not path.exists():
        save_native(scene, path)
    session = Session(path, target="Ball", samples=5000, method=method)
    st = Studio(session, device=f"sim:path?period={seconds}&profile=ease&rate={rate}&seed=2", size=size,
                clock=ManualClock(), record=False, background_match=background)
    d = Driver(st)
    try:
        d.frames(5)  # first frames: fonts, caches
        idle = []
        for _ in range(120):
            t0 = time.perf_counter()
            d.frames(1)
            idle.append((time.perf_counter() - t0) * 1e3)
        d.key("p")
        rec: list[float] = []
        matching: list[float] = []
        n_take = 0
        stall = None
        t_up = None
        while True:
            t0 = time.perf_counter()
            d.frames(1)
            dt = (time.perf_counter() - t0) * 1e3
            if st.mode == "recording":
                rec.append(dt)
                n_take = len(st.samples_so_far())
            elif st.mode == "matching":
                matching.append(dt)
                t_up = t_up or t0
                time.sleep(max(0.0, 1 / 60 - dt / 1e3))  # the window's loop waits for the next 60 Hz frame
            elif st.mode == "look" and rec:
                # in the frame: the frame whose pen-up ran the full match and retiming;
                # in the background: pen-up to the match shown
                stall = dt if t_up is None else (time.perf_counter() - t_up) * 1e3
                break
            if len(rec) > 60 * seconds * 3:
                raise RuntimeError("the take did not end")
    finally:
        st.close()
    return {"rate": rate, "path": len(session.motion.t), "idle": idle, "rec": rec, "stall": stall, "take": n_take,
            "matching": matching,
            "pairs": len(session.pairs())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, nargs="+", default=[200.0, 1000.0], help="pen rates, Hz (default 200 1000)")
    ap.add_argument("--seconds", type=float, default=5.0, help="length of the take, s (default 5)")
    ap.add_argument("--size", default="1400x880", help="window size (default 1400x880)")
    ap.add_argument("--method", default="auto", help="method run at pen-up (default auto)")
    ap.add_argument("--quick", action="store_true", help="a 1 s take at 200 Hz only (a smoke run)")
    args = ap.parse_args(argv)
    if args.quick:
        args.rate, args.seconds = [200.0], 1.0
    w, h = (int(v) for v in args.size.lower().split("x"))
    print(f"studio frame time, 5,000-sample path, {args.seconds:g} s take, window {w}x{h}, SDL "
          f"{os.environ.get('SDL_VIDEODRIVER')}; live method minmax, pen-up method {args.method}")
    with tempfile.TemporaryDirectory() as tmp:
        # warm numba and the font cache once so the first rate is not charged for compiling
        if not args.quick:
            run(60.0, 1.0, (w, h), args.method, Path(tmp))
        for rate in args.rate:
            r = run(rate, args.seconds, (w, h), args.method, Path(tmp))
            idle, rec = r["idle"], r["rec"]
            print(f"\npen at {rate:g} Hz, path of {r['path']} samples: take of {r['take']} samples over {len(rec)} frames, {r['pairs']} correspondences")
            print(f"  recording frames  {_stats(rec)}")
            print(f"  idle frames (ref) {_stats(idle)}")
            print(f"  ratio of medians  {np.median(rec) / np.median(idle):.2f}x; frames over 16 ms: "
                  f"{int(np.sum(np.asarray(rec) > 16.0))} of {len(rec)}")
            print(f"  pen-up frame (full {args.method} match + retime + draw, in the frame): {r['stall']:.1f} ms")
            b = run(rate, args.seconds, (w, h), args.method, Path(tmp), background=True)
            if b["matching"]:
                print(f"  matched in the background: shown {b['stall']:.1f} ms after pen-up; "
                      f"{len(b['matching'])} frames meanwhile, {_stats(b['matching'])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
