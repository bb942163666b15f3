"""Capture sub-commands: ``devices``, ``record``, ``replay``, ``convert``."""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np


def register(subparsers: Any) -> None:
    """Add the capture sub-commands to the ``perftime`` parser."""
    p = subparsers.add_parser(
        "devices",
        help="list device schemes, their options and what can be opened now",
        description="For every device URL scheme (mouse:, hid:, serial:, wand:, sim:, replay:), print what it is, "
        "what its location means, every option with its default, and the devices of that kind found now. "
        "Open one with 'perftime record URL FILE' or 'perftime studio SCENE --device URL'.",
    )
    p.set_defaults(func=cmd_devices)

    p = subparsers.add_parser(
        "record",
        help="record a device to a native recording",
        description="Record samples from a device URL (e.g. mouse:, sim://figure8?rate=200) to FILE, "
        "flushing as they arrive, until Ctrl-C, --duration, or the device's stream ends. "
        "FILE may be given after the URL or with -o: 'perftime record URL take.perf' is "
        "'perftime record URL -o take.perf'.",
    )
    p.add_argument("url", metavar="URL", help="device URL: SCHEME:[//LOCATION][/PATH][?OPTION=VALUE&...]; "
                   "'perftime devices' lists the schemes")
    p.add_argument("file", metavar="FILE", nargs="?", default=None, help="output recording (.perf)")
    p.add_argument("-o", "--output", metavar="FILE", default=None, help="output recording (.perf), as FILE")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.add_argument(
        "--playback-speed",
        type=float,
        metavar="F",
        help="speed the animation played at while performing (0.5 = half speed); stored in the header",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no live status line")
    p.set_defaults(func=cmd_record)

    p = subparsers.add_parser(
        "replay",
        help="show a recording's status, print its samples, or play it back",
        description="Without options, describe FILE (device, samples, rate, dropped, jitter, whether it was cut off).",
    )
    p.add_argument("file", metavar="FILE", help="native recording (.perf) or CSV performance")
    p.add_argument("--samples", action="store_true", help="print the samples as CSV to stdout")
    p.add_argument("--play", action="store_true", help="play back in real time with a status line (with --samples: print them as they come)")
    p.add_argument("--speed", type=float, default=1.0, metavar="F", help="playback speed for --play (default 1)")
    p.add_argument("--max-gap", type=float, default=0.0, metavar="S", help="with --play: shorten idle gaps longer than S seconds")
    p.set_defaults(func=cmd_replay)

    p = subparsers.add_parser(
        "convert",
        help="convert between native recordings (.perf) and CSV",
        description="Convert IN to the format OUT's name says (.csv: every field, lossless; .perf: native). "
        "Written atomically; an existing OUT is refused unless --force; IN is never overwritten.",
    )
    p.add_argument("input", metavar="IN", help="a native recording (.perf), a CSV performance (.csv) or a "
                   "hid-recorder capture")
    p.add_argument("output", metavar="OUT", help="the file to write: .csv (every sample field, the header as a "
                   "comment) or .perf (native recording)")
    p.add_argument("--force", action="store_true", help="replace OUT if it exists")
    p.set_defaults(func=cmd_convert)


# -- devices ---------------------------------------------------------------------------
#: what libraries print on stderr while probing that says nothing to the user
_PROBE_NOISE = ("XDG_RUNTIME_DIR",)


def _probe(cls: Any) -> list[str]:
    """``cls.enumerate()`` with what C libraries print on stderr meanwhile filtered (SDL's XDG_RUNTIME_DIR line)."""
    import tempfile

    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no real stderr (embedded): probe as is
        return cls.enumerate()
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            found = cls.enumerate()
        except Exception as exc:  # a probe must not stop the listing
            found = [f"(probe failed: {exc})"]
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode("utf-8", "replace")
    kept = [ln for ln in text.splitlines() if ln.strip() and not any(n in ln for n in _PROBE_NOISE)]
    if kept:
        print("\n".join(kept), file=sys.stderr)
    return found


def cmd_devices(args: argparse.Namespace) -> int:
    from capture.device import URL_GRAMMAR
    from capture.errors import CaptureError
    from capture.registry import known_schemes, scheme_class

    print(f"Device URLs read {URL_GRAMMAR}\n")
    for name, origin in known_schemes().items():
        try:
            cls = scheme_class(name)
        except CaptureError as exc:
            print(f"{name}:  unavailable: {exc}\n")
            continue
        src = "" if origin == "builtin" else f"  [{origin}]"
        print(f"{name}:  {cls.summary}{src}")
        print(f"  location: {cls.location_help}")
        print("  options:")
        print("\n".join("  " + line for line in cls.option_text().splitlines()))
        found = _probe(cls)
        print("  available now:" + ("" if found else " (nothing found)"))
        for item in found:
            print(f"    {item}")
        print()
    return 0


# -- record ----------------------------------------------------------------------------
class _Status:
    """A status line on stderr: rewritten in place on a terminal, every few seconds otherwise."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.last = 0.0
        self.every = 0.2 if self.tty else 5.0

    def show(self, text: str, force: bool = False) -> None:
        if self.quiet:
            return
        now = time.monotonic()
        if not force and now - self.last < self.every:
            return
        self.last = now
        if self.tty:
            sys.stderr.write("\r" + text + "\x1b[K")
        else:
            sys.stderr.write(text + "\n")
        sys.stderr.flush()

    def done(self) -> None:
        if not self.quiet and self.tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _replay_input(url: str) -> Path | None:
    from capture.device import split_url

    parsed = split_url(url)
    if parsed.scheme != "replay":
        return None
    return Path(parsed.location + parsed.path if parsed.location else parsed.path)


def _record_target(args: argparse.Namespace) -> Path:
    """The recording's file name, after checking the arguments and that nothing is overwritten unasked."""
    from perftime.cli import UserError

    if args.file is not None and args.output is not None and args.file != args.output:
        raise UserError(f"two output files given ({args.file} and -o {args.output}); give one")
    if args.file is None and args.output is None:
        raise UserError("no output file: give one after the URL (perftime record URL take.perf) or with -o FILE")
    out = Path(args.file if args.file is not None else args.output)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UserError(f"--duration: expected a positive number of seconds, got {args.duration}")
    if args.playback_speed is not None and not (math.isfinite(args.playback_speed) and args.playback_speed > 0):
        raise UserError(f"--playback-speed: expected a positive factor (0.5 = half speed), got {args.playback_speed}")
    src = _replay_input(args.url)
    if out.exists():
        if src is not None and src.exists() and os.path.samefile(src, out):
            raise UserError(f"{out}: is the recording being replayed; refusing to overwrite an input")
        if not args.force:
            raise UserError(f"{out}: exists; refusing to overwrite (choose another name or pass --force)")
        if out.is_dir():
            raise UserError(f"{out}: is a directory; expected a file name for the recording")
    if not out.parent.is_dir():
        raise UserError(f"{out}: the folder {out.parent} does not exist")
    return out


def _record_loop(dev: Any, rec: Any, duration: float | None, stop: list[int], status: _Status) -> tuple[str, str | None]:
    """Read the device into the recorder until it ends, ``duration`` seconds pass or a signal comes: ``(reason, failure)``."""
    from capture.errors import CaptureError

    start = dev.clock.now()
    first_t: float | None = None
    try:
        while True:
            batch = dev.read()
            if batch.shape[0]:
                if first_t is None:
                    first_t = float(batch["t"][0])
                if duration is not None and batch["t"][-1] - first_t > duration:
                    batch = batch[batch["t"] - first_t <= duration]
                    rec.write(batch)
                    return "duration", None
                rec.write(batch)
            elif not dev.ended:
                time.sleep(0.001)
            status.show(dev.stats.status_line())
            if dev.ended:
                return "device stream ended", None
            if duration is not None and dev.clock.now() - start >= duration:
                return "duration", None
            if stop:
                return "interrupted", None
    except CaptureError as exc:
        failure = str(exc)
        rec.note("device error", message=failure, t=dev.clock.now())
        return "device error", failure


def _finish_take(dev: Any, rec: Any, status: _Status, reason: str, failure: str | None) -> tuple[str, str | None]:
    """Print the device's take report and close the recording with the stream's statistics: ``(reason, failure)``."""
    st = dev.stats
    status.show(st.status_line(), force=True)
    status.done()
    device_report = dev.take_report()
    if device_report:
        print("device: " + ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in device_report.items()
                                     if v not in (0, None, "") and k != "error"), file=sys.stderr)
    if device_report.get("error") and failure is None:  # e.g. a tablet whose every report was ignored
        failure = str(device_report["error"])
        reason = "device error"
    rec.close(
        device_report=device_report or None,
        reason=reason,
        dropped=st.dropped,
        gaps=st.gaps,
        rate=st.rate if math.isfinite(st.rate) else None,
        jitter=st.jitter if math.isfinite(st.jitter) else None,
    )
    return reason, failure


def cmd_record(args: argparse.Namespace) -> int:
    from capture.registry import open_device
    from replay.recorder import Recorder

    out = _record_target(args)
    dev = open_device(args.url)
    status = _Status(args.quiet)
    # Ctrl-C and SIGTERM set a flag the loop checks, so a signal never lands inside a write
    stop: list[int] = []
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _stop(signum: int, frame: Any) -> None:
        stop.append(signum)

    for sig in previous:
        signal.signal(sig, _stop)
    rec = None
    try:
        speed = args.playback_speed
        if speed is None:
            speed = float(dev.info.extra.get("playback_speed", 1.0)) if dev.info.scheme == "replay" else 1.0
        rec = Recorder(out, dev.info, clock=dev.clock, playback_speed=speed, overwrite=args.force)
        reason, failure = _record_loop(dev, rec, args.duration, stop, status)
        reason, failure = _finish_take(dev, rec, status, reason, failure)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if rec is not None and not rec.closed:
            rec.close(reason="aborted")
        dev.close()
    st = dev.stats
    rate = f"{st.rate:.1f} Hz" if math.isfinite(st.rate) else "- Hz"
    jitter = f"{st.jitter * 1e3:.3f} ms" if math.isfinite(st.jitter) else "-"
    print(
        f"recorded {rec.samples} samples ({st.duration:.3f} s, {rate}, dropped {st.dropped}, jitter {jitter}) "
        f"to {out} [{reason}]",
        file=sys.stderr,
    )
    if failure is not None:
        print(f"perftime record: error: {failure}; the {rec.samples} samples before it are saved in {out}", file=sys.stderr)
        return 1
    return 0


# -- replay ----------------------------------------------------------------------------
def _stats_of(samples: np.ndarray, rate: float | None) -> Any:
    from capture.clock import StreamMonitor

    mon = StreamMonitor(rate)
    mon.update(samples["t"])
    return mon.stats()


def _print_csv(samples: np.ndarray, header: bool, out: Any) -> None:
    from replay.csvfile import ALL_COLUMNS, INTEGER

    if header:
        out.write(",".join(ALL_COLUMNS) + "\n")
    cols = []
    for n in ALL_COLUMNS:
        if n in INTEGER:
            cols.append([str(int(v)) for v in samples[n]])
        else:
            cols.append(["" if v != v else repr(v) for v in samples[n].astype(np.float64).tolist()])
    out.write("".join(",".join(row) + "\n" for row in zip(*cols)))


def cmd_replay(args: argparse.Namespace) -> int:
    from capture.info import DeviceInfo
    from capture.errors import CaptureError
    from perftime.cli import UserError
    from replay.convert import read_any

    if not (math.isfinite(args.speed) and args.speed > 0):
        raise UserError(f"--speed: expected a positive factor, got {args.speed}")
    rec = read_any(args.file)
    if args.play:
        return _play(args, rec)
    if args.samples:
        _print_csv(rec.samples, True, sys.stdout)
        sys.stdout.flush()
    else:
        dev = rec.header.get("device", {})
        try:
            info = DeviceInfo.from_dict(dev)
            rate = info.nominal_rate
        except CaptureError:
            info, rate = None, None
        s = rec.samples
        st = _stats_of(s, rate)
        print(f"file:           {rec.path}")
        if rec.header.get("source_format") == "csv":
            carried = " with a perftime-recording header line" if "format" in rec.header and \
                rec.header.get("device", {}).get("scheme") != "csv" else ""
            print(f"format:         CSV performance{carried}")
        else:
            print(f"format:         {rec.header.get('format', '?')} version {rec.header.get('version', '?')}")
        if rec.header.get("created"):
            print(f"created:        {rec.header['created']}")
        print(f"device:         {dev.get('name', '?')} ({dev.get('url') or dev.get('scheme', '?')})")
        if info is not None:
            rng = ", ".join(f"{k} {v[0]:g}..{v[1]:g}" for k, v in info.ranges.items())
            print(f"units:          {info.units}, {info.dims}D{', ' + rng if rng else ''}")
            nominal = f"{info.nominal_rate:g} Hz" if info.nominal_rate else "none (reports on change)"
            print(f"nominal rate:   {nominal}; timestamps from {info.timestamp_source}")
        print(f"playback speed: {rec.playback_speed:g}")
        for key in ("scene", "target", "view", "viewport"):
            if key in rec.header:
                print(f"{key + ':':15} {rec.header[key]}")
        print(f"samples:        {s.shape[0]}")
        if s.shape[0]:
            print(f"time:           {s['t'][0]:.6f} .. {s['t'][-1]:.6f} s ({st.duration:.3f} s)")
            rate_txt = f"{st.rate:.2f} Hz" if math.isfinite(st.rate) else "-"
            jit = f"{st.jitter * 1e3:.3f} ms (p99 |dev| {st.jitter_p99 * 1e3:.3f} ms)" if math.isfinite(st.jitter) else "-"
            print(f"rate:           {rate_txt}; dropped {st.dropped} in {st.gaps} gap(s); longest interval {st.longest_gap * 1e3:.1f} ms")
            print(f"jitter:         {jit}")
        for note in rec.notes:
            print(f"note:           {note}")
        if rec.end is not None:
            why = rec.end.get("reason") or rec.end.get("end")  # studio takes before 2026-12 wrote "end"
            print(f"ended:          {why or 'with an end record (no reason given)'}")
    # exit status (docs/cli.md): 1 when the file was read but holds less than it should (cut off, or no samples)
    if rec.truncated:
        print(f"perftime replay: warning: {rec.path}: {rec.problem}", file=sys.stderr)
        return 1
    if rec.samples.shape[0] == 0:
        print(f"perftime replay: warning: {rec.path}: no samples", file=sys.stderr)
        return 1
    return 0


def _play(args: argparse.Namespace, rec: Any) -> int:
    from capture.registry import open_device

    from urllib.parse import quote

    url = f"replay://{quote(str(Path(args.file).resolve()))}?speed={args.speed!r}&max_gap={args.max_gap!r}"
    dev = open_device(url)
    status = _Status(quiet=args.samples)
    first = True
    try:
        while not dev.ended:
            batch = dev.read()
            if batch.shape[0] and args.samples:
                _print_csv(batch, first, sys.stdout)
                sys.stdout.flush()
                first = False
            elif not batch.shape[0]:
                time.sleep(0.001)
            status.show(dev.stats.status_line())
    except KeyboardInterrupt:
        pass
    finally:
        dev.close()
    status.show(dev.stats.status_line(), force=True)
    status.done()
    return 1 if rec.truncated else 0


# -- convert ---------------------------------------------------------------------------
def cmd_convert(args: argparse.Namespace) -> int:
    from replay.convert import convert

    res = convert(args.input, args.output, overwrite=args.force)
    print(f"wrote {res['samples']} samples to {args.output}", file=sys.stderr)
    if res["truncated"]:
        print(f"perftime convert: warning: {args.input}: {res['problem']}; converted what was there", file=sys.stderr)
        return 1
    if res["samples"] == 0:
        print(f"perftime convert: warning: {args.input}: no samples; {args.output} holds none", file=sys.stderr)
        return 1
    return 0
