"""The serial driver over pty emulators: real protocol bytes through a real /dev/pts/N.

No timing assertions: deadlines are generous and only bound how long a
test may wait on a loaded machine.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from capture.clock import HostClock
from capture.errors import CaptureError
from capture.registry import open_device
from capture.samples import FLAG_CONTACT
from capture.serial import isdv4
from capture.serial.sim import ISDV4Emulator, LineEmulator, PtyEmulator, Wacom4Emulator, figure8

DEADLINE = 60.0
EMULATORS = {"isdv4": ISDV4Emulator, "wacom4": Wacom4Emulator, "lines": LineEmulator}


def collect(dev, emu: PtyEmulator, want: int | None = None, *, settle: float = 0.5) -> np.ndarray:
    """Read until the emulator is done (or gone) and the driver has delivered everything (or ended)."""
    out = []
    n = 0
    start = time.monotonic()
    quiet_since = None
    while time.monotonic() - start < DEADLINE:
        b = dev.read()
        if b.shape[0]:
            out.append(b)
            n += b.shape[0]
            quiet_since = None
        if dev.ended or (want is not None and n >= want):
            break
        done = emu.finished.is_set() or emu.gone.is_set()
        if done and not b.shape[0]:
            quiet_since = quiet_since or time.monotonic()
            if time.monotonic() - quiet_since > settle and want is None:
                break
        time.sleep(0.005)
    return np.concatenate(out) if out else np.empty(0)


def short_figure8(proto: str, n: int = 500) -> dict[str, np.ndarray]:
    if proto == "isdv4":
        return figure8(n, x_max=26202, y_max=16325, p_max=1023, seed=3)
    return figure8(n, x_max=15240, y_max=15240, p_max=255, seed=3)


def make(proto: str, **kw) -> PtyEmulator:
    cls = EMULATORS[proto]
    if proto == "lines":
        n = kw.pop("n", 500)
        s = np.linspace(0, 2 * np.pi, n, endpoint=False)
        traj = {
            "t": 1000 + 5 * np.arange(n),
            "x": np.round(100 + 80 * np.sin(s), 2),
            "y": np.round(75 + 50 * np.sin(2 * s), 2),
            "p": np.round(512 + 400 * np.sin(s)).astype(int),
            "b": (np.sin(s) > -0.5).astype(int),
        }
        return cls(traj, **kw)
    return cls(short_figure8(proto, kw.pop("n", 500)), **kw)


def check_exact(proto: str, got: np.ndarray, emu: PtyEmulator) -> None:
    intact = [p for p in emu.sent if p.intact]
    assert got.shape[0] == len(intact), f"{got.shape[0]} samples for {len(intact)} intact packets of {len(emu.sent)}"
    v = {k: np.array([p.values[k] for p in intact]) for k in intact[0].values}
    if proto == "lines":
        np.testing.assert_allclose(got["x"], v["x"], atol=1e-9)
        np.testing.assert_allclose(got["y"], v["y"], atol=1e-9)
        np.testing.assert_allclose(got["device_t"], v["t"] * 1e-3, atol=1e-12)
        assert np.all(np.abs(got["pressure"] * 1023 - v["p"]) <= 1)
        assert np.array_equal(got["buttons"], v["b"])
    else:
        pmax = 1023 if proto == "isdv4" else emu.model.pressure_max
        assert np.all(np.abs(got["x"] - v["x"]) <= 1) and np.all(np.abs(got["y"] - v["y"]) <= 1)
        assert np.all(np.abs(got["pressure"] * pmax - v["pressure"]) <= 1)
        tip = v["tip"] if proto == "isdv4" else (v["buttons"] & 1) > 0
        assert np.array_equal((got["flags"] & FLAG_CONTACT) > 0, tip)
    assert np.all(np.diff(got["t"]) >= 0) and np.all(np.isfinite(got["t"]))


@pytest.mark.parametrize("proto", ["isdv4", "wacom4", "lines"])
def test_trajectory_comes_back_exactly_through_garbage_and_drops(proto: str) -> None:
    clock = HostClock()
    with make(proto, rate=800, garbage=0.08, drop=0.08, seed=11, clock=clock) as emu:
        with open_device(emu.url(timeout=3), clock=clock) as dev:
            got = collect(dev, emu)
            counts = dev.counts
            info = dev.info
    assert emu.faults.garbage_bursts > 0 and emu.faults.dropped_bytes > 0
    check_exact(proto, got, emu)
    assert counts["packets"] >= got.shape[0]
    assert counts["garbage_bytes"] + counts["truncated"] + counts["bad_packets"] > 0
    assert info.scheme == "serial" and info.extra["protocol"] == proto
    if proto == "lines":
        assert info.timestamp_source == "device" and info.units == "mm" and info.ranges["x"] == (0.0, 200.0)


@pytest.mark.parametrize("proto", ["isdv4", "wacom4", "lines"])
def test_hangup_mid_take_ends_cleanly_with_what_was_read(proto: str) -> None:
    with make(proto, rate=800, hangup_after=150, seed=2) as emu:
        with open_device(emu.url(timeout=3, reconnect=0.3)) as dev:
            got = collect(dev, emu)
            assert dev.ended
            assert dev.counts["disconnects"] == 1 and dev.counts["reconnects"] == 0
            assert "disconnected" in (dev.end_reason or "")
            assert dev.read().shape[0] == 0
    assert emu.faults.hangups == 1
    check_exact(proto, got, emu)
    assert got.shape[0] == 150


def test_replug_reconnects_and_the_take_keeps_going() -> None:
    with make("isdv4", n=400, rate=800, hangup_after=120, replug_after=0.4, seed=5) as emu:
        with open_device(emu.url(timeout=3, reconnect=20)) as dev:
            got = collect(dev, emu, want=400)
            assert dev.counts["disconnects"] == 1 and dev.counts["reconnects"] == 1
            assert not dev.ended
    assert emu.faults.replugs == 1
    # packets written while nobody listened after the hang-up are not expected back
    check_exact("isdv4", got, emu)
    assert got.shape[0] == 400


@pytest.mark.parametrize("device_baud, hears_any", [(38400, False), (38400, True), (19200, True)])
def test_isdv4_wrong_baud_detected_and_corrected(device_baud: int, hears_any: bool) -> None:
    with make("isdv4", n=200, rate=800, baud=device_baud, hears_any_baud=hears_any) as emu:
        with open_device(emu.url(timeout=1.5)) as dev:
            got = collect(dev, emu)
            info = dev.info
    assert info.extra["baud"] == device_baud
    assert info.extra["baud_tried"][-1] == f"{device_baud} baud: ok"
    if device_baud == 38400:
        assert info.extra["baud_tried"][0].startswith("19200 baud: ")
    if hears_any and device_baud == 38400:
        assert emu.faults.garbled_writes >= 1  # the 19200 attempt got a mangled reply
    assert info.ranges["x"] == (0.0, 26202.0)
    check_exact("isdv4", got, emu)


def test_isdv4_fixed_wrong_baud_is_an_error_that_says_what_to_try() -> None:
    with make("isdv4", n=50, baud=38400, hears_any_baud=True) as emu:
        with pytest.raises(CaptureError, match="baud=19200 or baud=38400"):
            open_device(emu.url(timeout=0.5, baud=19200))


def test_isdv4_touch_reported_when_asked() -> None:
    traj = short_figure8("isdv4", 120)
    with ISDV4Emulator(traj, rate=800, touch_every=4, touch_sensor_id=1) as emu:
        with open_device(emu.url(timeout=3, touch=1)) as dev:
            got = collect(dev, emu)
            assert dev.info.extra["touch_query"]["packet_length"] == 7
    touch = (got["buttons"] & isdv4.TOUCH_SAMPLE_BUTTON) > 0
    assert touch.sum() == 30 and (~touch).sum() == 120
    with ISDV4Emulator(traj, rate=800, touch_every=4) as emu:
        with open_device(emu.url(timeout=3)) as dev:
            got = collect(dev, emu)
            assert dev.counts["ignored"] == 30
    assert got.shape[0] == 120


def test_wacom4_model_sets_pressure_bits() -> None:
    traj = figure8(100, x_max=15240, y_max=15240, p_max=127, seed=1)
    with Wacom4Emulator(traj, model="~#UD-1212-R00 V1.2-1", rate=800) as emu:
        with open_device(emu.url(timeout=3)) as dev:
            got = collect(dev, emu)
            assert dev.info.extra["pressure_bits"] == 7 and dev.info.extra["max_xy"] == [15240, 15240]
            assert dev.info.name.startswith("Wacom Digitizer II")
    check_exact("wacom4", got, emu)


def test_lines_without_header_fall_back_to_defaults() -> None:
    from capture.serial import lines

    cfg = lines.LineConfig(fields=("t", "x", "y", "p", "b"))
    n = 100
    with LineEmulator({"t": np.arange(n), "x": np.arange(n), "y": np.arange(n), "p": np.zeros(n, int), "b": np.ones(n, int)}, config=cfg, rate=100) as emu:
        emu.header = lambda: b""  # a sketch that never prints its header
        with open_device(emu.url(timeout=0.3)) as dev:
            got = collect(dev, emu)
            assert dev.counts.get("no_header") == 1 and dev.info.units == "counts"
    assert got.shape[0] >= 40  # lines sent during the header wait are not samples of the take
    np.testing.assert_allclose(got["x"], got["device_t"] * 1000, atol=1e-9)


def test_record_stores_the_take_report_in_the_recording(tmp_path, capsys) -> None:
    """`perftime record` over an emulated tablet that hangs up: the counts land in the end record."""
    from perftime.cli import main
    from replay.native import read_recording

    out = tmp_path / "take.perf"
    with make("isdv4", rate=800, hangup_after=120, garbage=0.05, seed=5) as emu:
        code = main(["record", emu.url(timeout=3, reconnect=0.3), "-o", str(out), "--duration", "20"])
    err = capsys.readouterr().err
    assert code in (0, 1), err
    rec = read_recording(out)
    report = rec.end["device_report"]
    assert report["packets"] >= 120 and report["disconnects"] == 1
    assert "disconnected" in report["end_reason"]
    assert "device: " in err and "packets" in err.split("device: ")[1]
