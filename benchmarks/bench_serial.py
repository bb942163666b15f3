"""Benchmark: serial packets parsed per second, and byte-to-sample latency over a pty.

Run with::

    python benchmarks/bench_serial.py            # full
    python benchmarks/bench_serial.py --quick    # smaller, for a smoke test

1. Parser throughput: each pure parser (ISDV4, Protocol IV, line protocol)
   fed a long stream of valid packets with 2% garbage bursts, in 4 KiB
   pieces; packets per second and microseconds per packet.
2. Latency: an emulator writes packets into a pty at a fixed rate; the
   driver is polled every 0.5 ms (a loop that never sleeps holds the GIL
   and delays the reader thread by the interpreter's switch interval).  For each sample, latency is the time
   it is returned by ``read()`` minus the time the emulator wrote its first
   byte (both on one :class:`~capture.clock.HostClock`).  Also the stamp
   error: the sample's ``t`` minus the write time (what "timestamp at the
   first byte" achieves over a pty; a real UART adds the wire time).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from capture.clock import HostClock  # noqa: E402
from capture.registry import open_device  # noqa: E402
from capture.serial import isdv4, lines, wacom4  # noqa: E402
from capture.serial.sim import ISDV4Emulator, LineEmulator, Wacom4Emulator  # noqa: E402


def stream(proto: str, n: int, rng: np.random.Generator) -> bytes:
    out = bytearray()
    cfg = lines.LineConfig(fields=("t", "x", "y", "p", "b"), units="mm", check=True)
    for i in range(n):
        if rng.random() < 0.02:
            out += bytes(rng.integers(0, 128, 3, dtype=np.uint8))
        x, y = int(rng.integers(0, 15000)), int(rng.integers(0, 15000))
        if proto == "isdv4":
            out += isdv4.encode_pen(x, y, 500, tip=True)
        elif proto == "wacom4":
            out += wacom4.encode_packet(x, y, 100)
        else:
            out += (lines.format_sample(cfg, {"t": i, "x": x / 100, "y": y / 100, "p": 0.5, "b": 1}) + "\n").encode()
    return bytes(out)


def throughput(n: int) -> None:
    rng = np.random.default_rng(0)
    print(f"parser throughput ({n} packets, 4 KiB pieces):")
    for proto, make in (
        ("isdv4", lambda: isdv4.ISDV4Parser()),
        ("wacom4", lambda: wacom4.Wacom4Parser()),
        ("lines", lambda: lines.LineParser(lines.LineConfig(fields=("t", "x", "y", "p", "b"), units="mm", check=True))),
    ):
        data = stream(proto, n, rng)
        p = make()
        t0 = time.perf_counter()
        got = 0
        for k in range(0, len(data), 4096):
            got += p.feed(data[k : k + 4096]).samples.shape[0]
        dt = time.perf_counter() - t0
        print(f"  {proto:7s} {got / dt:12,.0f} packets/s  {dt / got * 1e6:6.2f} us/packet  ({got} of {n} decoded)")


def latency(seconds: float, rate: float) -> None:
    print(f"latency over a pty ({rate:g} packets/s for {seconds:g} s, driver polled every 0.5 ms):")
    for proto, cls in (("isdv4", ISDV4Emulator), ("wacom4", Wacom4Emulator), ("lines", LineEmulator)):
        clock = HostClock()
        n = int(seconds * rate)
        emu = cls(rate=rate, clock=clock) if proto != "lines" else cls(rate=rate, clock=clock)
        with emu:
            with open_device(emu.url(timeout=3), clock=clock) as dev:
                avail, stamps = [], []
                deadline = time.monotonic() + seconds + 30
                while len(stamps) < min(n, emu.trajectory_length()) and time.monotonic() < deadline:
                    b = dev.read()
                    if b.shape[0]:
                        now = clock.now()
                        avail += [now] * b.shape[0]
                        stamps += b["t"].tolist()
                    if emu.finished.is_set() and not b.shape[0] and len(stamps) >= len(emu.sent):
                        break
                    time.sleep(0.0005)  # as a capture loop does; a busy loop would starve the reader of the GIL
        sent = np.array([p.t_write for p in emu.sent[: len(stamps)]])
        lat = (np.array(avail) - sent) * 1e3
        err = (np.array(stamps) - sent) * 1e3
        print(
            f"  {proto:7s} {len(stamps):5d} samples  latency median {np.median(lat):6.3f} ms  p99 {np.percentile(lat, 99):6.3f} ms"
            f"  stamp - write: median {np.median(err):+7.3f} ms  p1..p99 {np.percentile(err, 1):+7.3f} .. {np.percentile(err, 99):+7.3f} ms"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    throughput(20_000 if args.quick else 200_000)
    latency(1.0 if args.quick else 5.0, 200.0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
