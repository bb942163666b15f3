"""Benchmark: per-sample overhead of device -> stream -> recorder, and no sample lost.

Run with::

    python benchmarks/bench_capture.py            # full (a 5-minute simulated take at 8 kHz)
    python benchmarks/bench_capture.py --quick    # smaller, for a smoke test

What it measures (all in one run, on this machine, so ratios are meaningful
even on a noisy shared host):

1. reference: a bare numpy loop copying ready-made SAMPLE_DTYPE batches of
   the same size into a growing preallocated array (about the least any
   Python capture loop must do per batch);
2. device: ``sim:`` (as fast as possible) read in batches the size a 1 ms
   poll gets at that rate (1 at 1 kHz, 8 at 8 kHz), through
   :class:`~capture.device.Device.read` (generation + stream statistics);
3. device + recorder: the same, each batch handed to a
   :class:`~replay.recorder.Recorder` writing a native recording
   (buffered, flushed every 50 ms, fsync every second);
4. a long simulated take at 8 kHz recorded and read back: every sample
   present, in order, bit-identical to the simulation;
5. a real-time 8 kHz take through the same loop ``perftime record`` runs
   (1 ms sleeps): samples recorded vs expected, and how late they were
   handed over.

Figures are per-sample costs in microseconds and the share of one CPU core
the pipeline needs at that rate (cost x rate).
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

from capture import open_device  # noqa: E402
from capture.samples import SAMPLE_DTYPE  # noqa: E402
from timing import best_of  # noqa: E402  (benchmarks/timing.py)
from replay import Recorder, read_recording  # noqa: E402


def reference(n: int, batch: int) -> None:
    """A bare numpy append loop: copy each ready-made batch into a growing preallocated array."""
    src = np.zeros(batch, dtype=SAMPLE_DTYPE)
    out = np.empty(1024, dtype=SAMPLE_DTYPE)
    used = 0
    for _ in range(n // batch):
        if used + batch > out.shape[0]:
            grown = np.empty(out.shape[0] * 2, dtype=SAMPLE_DTYPE)
            grown[:used] = out[:used]
            out = grown
        out[used : used + batch] = src
        used += batch


def device_only(rate: int, n: int, batch: int) -> int:
    dur = n / rate
    got = 0
    with open_device(f"sim://figure8?rate={rate}&duration={dur!r}&realtime=0&batch={batch}") as dev:
        while not dev.ended:
            got += dev.read().shape[0]
    return got


def device_and_recorder(rate: int, n: int, batch: int, folder: str) -> int:
    dur = n / rate
    path = Path(folder) / f"bench-{rate}-{time.perf_counter_ns()}.perf"
    with open_device(f"sim://figure8?rate={rate}&duration={dur!r}&realtime=0&batch={batch}") as dev:
        with Recorder(path, dev.info, clock=dev.clock) as rec:
            while not dev.ended:
                rec.write(dev.read())
    got = rec.samples
    path.unlink()
    return got


def long_take(rate: int, seconds: float, folder: str) -> dict:
    path = Path(folder) / "long.perf"
    url = f"sim://wave?rate={rate}&duration={seconds!r}&jitter=0.0&realtime=0&batch={rate // 1000}"
    t0 = time.perf_counter()
    with open_device(url) as dev, Recorder(path, dev.info, clock=dev.clock) as rec:
        while not dev.ended:
            rec.write(dev.read())
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    back = read_recording(path)
    read_wall = time.perf_counter() - t1
    s = back.samples
    expected = int(round(seconds * rate)) + 1
    idx = np.rint(s["t"] * rate).astype(np.int64)
    in_order = bool(np.array_equal(idx, np.arange(s.shape[0])))
    # the same stream again, generated in big batches, must be bit-identical
    with open_device(url.replace(f"batch={rate // 1000}", "batch=65536")) as dev:
        ref = np.concatenate([dev.read() for _ in iter(lambda: dev.ended, True)] + [dev.read()])
    size = path.stat().st_size
    path.unlink()
    return {
        "samples": s.shape[0],
        "expected": expected,
        "in_order": in_order,
        "identical": ref.shape == s.shape and ref.tobytes() == s.tobytes(),
        "complete": back.complete,
        "wall": wall,
        "read_wall": read_wall,
        "bytes": size,
    }


def realtime_take(rate: int, seconds: float, folder: str) -> dict:
    path = Path(folder) / "rt.perf"
    lags = []
    with open_device(f"sim://circle?rate={rate}&duration={seconds!r}") as dev, Recorder(path, dev.info, clock=dev.clock) as rec:
        while not dev.ended:
            b = dev.read()
            if b.shape[0]:
                lags.append(dev.clock.now() - b["t"])
                rec.write(b)
            else:
                time.sleep(0.001)
            time.sleep(0.001)
        stats = dev.stats
    n = read_recording(path).samples.shape[0]
    path.unlink()
    lag = np.concatenate(lags)
    return {
        "samples": n,
        "expected": int(round(seconds * rate)) + 1,
        "dropped": stats.dropped,
        "lag_median_ms": float(np.median(lag) * 1e3),
        "lag_p99_ms": float(np.percentile(lag, 99) * 1e3),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller runs (smoke test)")
    ap.add_argument("--long-seconds", type=float, default=None, help="simulated seconds of the long 8 kHz take (default 300, quick 20)")
    args = ap.parse_args(argv)
    n = 40_000 if args.quick else 200_000
    repeats = 2 if args.quick else 3
    long_s = args.long_seconds if args.long_seconds is not None else (20.0 if args.quick else 300.0)
    print(f"perftime capture benchmark  (python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs)")
    print(f"per-sample cost, best of {repeats}, {n} samples per run, batches as a 1 ms poll gets them\n")
    print(f"{'rate':>6} {'batch':>5}  {'reference':>10}  {'device':>10} {'ratio':>6}  {'dev+rec':>10} {'ratio':>6}  {'core @rate':>10}")
    with tempfile.TemporaryDirectory(prefix="perftime-bench-") as folder:
        for rate in (1000, 8000):
            batch = max(rate // 1000, 1)
            ref = best_of(lambda: reference(n, batch), repeats) / n
            dev = best_of(lambda: device_only(rate, n, batch), repeats) / n
            rec = best_of(lambda: device_and_recorder(rate, n, batch, folder), repeats) / n
            print(
                f"{rate:>5}Hz {batch:>5}  {ref * 1e6:8.3f}us  {dev * 1e6:8.3f}us {dev / ref:5.1f}x  "
                f"{rec * 1e6:8.3f}us {rec / ref:5.1f}x  {rec * rate * 100:9.2f}%"
            )
        print(f"\nlong take: {long_s:g} s simulated at 8000 Hz, batches of 8, recorded then read back")
        lt = long_take(8000, long_s, folder)
        lost = lt["expected"] - lt["samples"]
        print(
            f"  samples {lt['samples']} of {lt['expected']} expected (lost {lost}); in order: {lt['in_order']}; "
            f"bit-identical to the simulation: {lt['identical']}; closed cleanly: {lt['complete']}"
        )
        print(
            f"  recorded in {lt['wall']:.2f} s ({lt['wall'] / lt['samples'] * 1e6:.3f} us/sample, "
            f"{long_s / lt['wall']:.1f}x faster than real time); file {lt['bytes'] / 1e6:.1f} MB, read back in {lt['read_wall']:.2f} s"
        )
        rt_s = 2.0 if args.quick else 5.0
        print(f"\nreal-time take: {rt_s:g} s at 8000 Hz through a poll loop with 1 ms sleeps")
        rt = realtime_take(8000, rt_s, folder)
        print(
            f"  samples {rt['samples']} of {rt['expected']} expected; dropped (gaps) {rt['dropped']}; "
            f"hand-over lag median {rt['lag_median_ms']:.2f} ms, p99 {rt['lag_p99_ms']:.2f} ms"
        )
    ok = lost == 0 and lt["in_order"] and lt["identical"] and rt["samples"] == rt["expected"]
    print("\nresult:", "no sample lost" if ok else "SAMPLES LOST OR CHANGED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
