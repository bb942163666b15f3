"""The serial: scheme: URLs, pyserial URLs as ports (loop://, socket://), errors, listing."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from capture.device import split_url
from capture.serial.device import SerialDevice
from capture.errors import CaptureError, DeviceNotFoundError, DeviceURLError
from capture.registry import known_schemes, open_device
from capture.serial import lines
from capture.serial.sim import Wacom4Emulator


def build(url: str) -> SerialDevice:
    dev = SerialDevice.from_url(split_url(url))
    assert isinstance(dev, SerialDevice)
    return dev


def test_registered_and_listed() -> None:
    assert "serial" in known_schemes()
    found = SerialDevice.enumerate()
    assert isinstance(found, list) and any("capture.serial.sim" in f for f in found)


@pytest.mark.parametrize(
    "url, port",
    [
        ("serial:///dev/ttyUSB0?protocol=isdv4", "/dev/ttyUSB0"),
        ("serial://COM3?protocol=lines&baud=115200", "COM3"),
        ("serial:socket://localhost:7777?protocol=lines", "socket://localhost:7777"),
        ("serial:rfc2217://host:2217?protocol=isdv4", "rfc2217://host:2217"),
        ("serial:loop://", "loop://"),
    ],
)
def test_port_forms(url: str, port: str) -> None:
    assert build(url).port_name == port


def test_bad_urls_say_what_to_write() -> None:
    with pytest.raises(DeviceURLError, match="needs a port"):
        build("serial:?protocol=isdv4")
    with pytest.raises(DeviceURLError, match="isdv4, wacom4, lines"):
        build("serial:///dev/ttyS0?protocol=midi")
    with pytest.raises(DeviceURLError, match="unknown option"):
        build("serial:///dev/ttyS0?parity=E")


def test_missing_port_is_not_found() -> None:
    with pytest.raises(DeviceNotFoundError, match="cannot open port"):
        open_device("serial:///dev/does-not-exist-perftime?protocol=lines&timeout=0.05")


def test_loop_url_as_port() -> None:
    with open_device("serial:loop://?protocol=lines&timeout=0.1") as dev:
        assert dev.counts["no_header"] == 1
        cfg = lines.LineConfig(fields=("t", "x", "y"), units="mm", name="loop")
        dev._port.write((cfg.header_line() + "\n1000,1.5,2.5\n1010,2,3\n").encode())
        got = []
        deadline = time.monotonic() + 30
        while sum(g.shape[0] for g in got) < 2 and time.monotonic() < deadline:
            got.append(dev.read())
            time.sleep(0.005)
    s = np.concatenate(got)
    assert s["x"].tolist() == [1.5, 2.0] and s["device_t"].tolist() == pytest.approx([1.0, 1.01])


def test_socket_url_as_port() -> None:
    cfg = lines.LineConfig(fields=("t", "x", "y", "z"), units="metres", ranges={"z": (0.0, 2.0)}, rate=50, name="tcp wand")
    srv = socket.create_server(("127.0.0.1", 0))
    port = srv.getsockname()[1]

    def serve() -> None:
        conn, _ = srv.accept()
        with conn:
            conn.settimeout(30)
            if conn.recv(1) == lines.QUERY:
                conn.sendall((cfg.header_line() + "\n").encode())
                for i in range(20):
                    conn.sendall(f"{i * 20},{i},{2 * i},{i / 20}\n".encode())
                    time.sleep(0.002)
            time.sleep(0.3)

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    try:
        with open_device(f"serial:socket://127.0.0.1:{port}?protocol=lines&timeout=5") as dev:
            assert dev.info.dims == 3 and dev.info.units == "metres" and dev.info.nominal_rate == 50
            got = []
            deadline = time.monotonic() + 30
            while sum(g.shape[0] for g in got) < 20 and time.monotonic() < deadline:
                got.append(dev.read())
                time.sleep(0.005)
    finally:
        th.join(5)
        srv.close()
    s = np.concatenate(got)
    assert s["x"].tolist() == list(range(20)) and s["z"].tolist() == pytest.approx([i / 20 for i in range(20)])
    assert np.all(np.diff(s["t"]) >= 0)


def test_wacom4_silent_tablet_error_says_what_to_try() -> None:
    emu = Wacom4Emulator(baud=19200)  # talks 19200; the driver uses 9600
    with emu:
        with pytest.raises(CaptureError, match="baud=19200"):
            open_device(emu.url(timeout=0.3))


def test_counts_report_line() -> None:
    emu = Wacom4Emulator(rate=500, repeat=False)
    with emu:
        dev = open_device(emu.url(timeout=3))
        dev.read()
        dev.close()
    text = dev.report()
    assert "packets" in text and "garbage bytes" in text and "disconnects" in text


@pytest.mark.hardware
def test_real_isdv4_digitiser() -> None:
    """With PERFTIME_HARDWARE=1 and an ISDV4 digitiser on /dev/ttyS0 (TabletPC): the query answers plausibly."""
    with open_device("serial:///dev/ttyS0?protocol=isdv4") as dev:
        assert dev.info.ranges["x"][1] >= 1000
