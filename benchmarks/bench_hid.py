"""Benchmark: HID pen reports decoded per second.

Run with::

    python benchmarks/bench_hid.py            # full
    python benchmarks/bench_hid.py --quick    # smaller, for a smoke test

What it measures, all in one run on this machine (so the ratios mean
something on a noisy shared host):

1. reference: ``np.frombuffer`` of the same joined report bytes into an
   ``(n, length)`` array plus one copy into a SAMPLE_DTYPE array of the same
   length: about the least any decoder must touch per report;
2. ``PenDecoder.decode_array``: reports already stacked in a uint8 array
   (what the transport could hand over in bulk);
3. ``PenDecoder.decode``: a list of ``bytes`` as the read thread collects
   them, mixed with reports of another id (ignored), i.e. what
   :meth:`capture.hid.device.HidTabletDevice.read` does per batch;
4. the same with a batch of 8 reports per call (one 1 ms poll of a
   high-rate tablet), the per-call overhead included;
5. a per-report pure-Python loop (``Field.extract`` for X, Y, pressure),
   as a naive decoder would do it, for scale.

Reports come from the simulated XP-Pen Deco L (a real descriptor: 10-byte
reports with X, Y, pressure, tilt and buttons) and from the Wacom
PenPartner capture's byte layout (a profile layout).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from capture.hid.descriptor import DIG_TIP_PRESSURE, GD_X, GD_Y, parse_descriptor  # noqa: E402
from capture.hid.pen import PenDecoder  # noqa: E402
from capture.hid.sim import BUILTIN_DESCRIPTORS, builtin_tablet, demo_trajectory, encode_trajectory  # noqa: E402
from capture.samples import SAMPLE_DTYPE  # noqa: E402
from timing import best_of  # noqa: E402  (benchmarks/timing.py)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer reports and repeats")
    args = ap.parse_args(argv)
    n = 20_000 if args.quick else 200_000
    repeats = 2 if args.quick else 5

    _, _, lay = builtin_tablet(realtime=False)
    traj = demo_trajectory(lay.width, lay.height, rate=200.0, duration=n / 200.0)
    reports = encode_trajectory(lay, traj)[:n]
    length = lay.report_length
    mixed = []
    other = bytes([0xF7]) + bytes(9)  # a pad-button report: another id, ignored
    for k, r in enumerate(reports):
        mixed.append(r)
        if k % 50 == 0:
            mixed.append(other)
    times = np.arange(len(mixed), dtype=np.float64) / 200.0
    arr = np.frombuffer(b"".join(reports), dtype=np.uint8).reshape(-1, length)
    dec = PenDecoder([lay])

    def ref() -> None:
        a = np.frombuffer(b"".join(reports), dtype=np.uint8).reshape(-1, length)
        out = np.zeros(a.shape[0], dtype=SAMPLE_DTYPE)
        out["x"] = a[:, 2]

    def bulk() -> None:
        dec.decode_array(arr, times[: arr.shape[0]])

    def listed() -> None:
        dec.decode(mixed, times, strict=False)

    batches = [mixed[i : i + 8] for i in range(0, min(len(mixed), n // 10), 8)]
    btimes = [times[i : i + 8] for i in range(0, min(len(mixed), n // 10), 8)]
    n_batched = sum(len(b) for b in batches)

    def batched() -> None:
        for b, t in zip(batches, btimes):
            dec.decode(b, t, strict=False)

    rep = parse_descriptor(bytes.fromhex(BUILTIN_DESCRIPTORS["xppen-deco-l"][3])).input_report(2)
    (fx, ix), (fy, iy), (fp, ip) = rep.find(GD_X)[0], rep.find(GD_Y)[0], rep.find(DIG_TIP_PRESSURE)[0]
    n_naive = min(n, 20_000)

    def naive() -> None:
        for r in reports[:n_naive]:
            fx.extract(r, ix), fy.extract(r, iy), fp.extract(r, ip)

    rows = [
        ("reference (frombuffer + one field copy)", n, best_of(ref, repeats)),
        ("PenDecoder.decode_array (stacked uint8)", n, best_of(bulk, repeats)),
        ("PenDecoder.decode (list of bytes, mixed ids)", len(mixed), best_of(listed, repeats)),
        ("PenDecoder.decode, 8 reports per call", n_batched, best_of(batched, repeats)),
        ("pure-Python Field.extract x3 per report", n_naive, best_of(naive, max(1, repeats // 2))),
    ]
    print(f"HID pen report decoding, {length}-byte reports (XP-Pen Deco L descriptor), best of {repeats}")
    print(f"{'path':48s} {'reports':>9s} {'seconds':>9s} {'reports/s':>12s} {'us/report':>10s}")
    ref_rate = rows[0][1] / rows[0][2]
    for name, count, secs in rows:
        rate = count / secs
        print(f"{name:48s} {count:9d} {secs:9.4f} {rate:12,.0f} {1e6 / rate:10.3f}   ({rate / ref_rate:.2f} x reference)")
    rate_list = rows[2][1] / rows[2][2]
    print(f"\ndecoded per second through decode(): {rate_list:,.0f}  (target: hundreds of thousands)")
    return 0 if rate_list > 1e5 else 1


if __name__ == "__main__":
    raise SystemExit(main())
