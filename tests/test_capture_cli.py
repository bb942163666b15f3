"""The capture sub-commands: devices, record, replay, convert."""

from __future__ import annotations

import io

import numpy as np
import pytest

from capture.device import Device
from capture.errors import DeviceDisconnectedError
from capture.info import DeviceInfo
from capture.registry import register_scheme, unregister_scheme
from capture.samples import empty_samples
from perftime.cli import main
from replay import read_performance_csv, read_recording

SIM = "sim://circle?rate=500&duration=1&realtime=0&seed=2"


def test_devices_lists_every_scheme(capsys):
    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    for s in ("mouse:", "sim:", "replay:"):
        assert s in out
    assert "rate=FLOAT" in out and "sim://figure8" in out


def test_record_replay_convert(tmp_path, capsys):
    out = tmp_path / "t.perf"
    assert main(["record", SIM, "-o", str(out), "--quiet", "--playback-speed", "0.5"]) == 0
    err = capsys.readouterr().err
    assert "recorded 501 samples" in err
    rec = read_recording(out)
    assert rec.complete and rec.samples.shape[0] == 501 and rec.playback_speed == 0.5
    before = out.read_bytes()
    # existing output refused, untouched
    assert main(["record", SIM, "-o", str(out), "--quiet"]) == 2
    assert "exists; refusing" in capsys.readouterr().err
    assert out.read_bytes() == before
    # status
    assert main(["replay", str(out)]) == 0
    status = capsys.readouterr().out
    assert "samples:        501" in status and "playback speed: 0.5" in status and "dropped 0" in status
    # samples to stdout
    assert main(["replay", str(out), "--samples"]) == 0
    csv_text = capsys.readouterr().out
    f = tmp_path / "stdout.csv"
    f.write_text(csv_text)
    assert read_performance_csv(f).tobytes() == rec.samples.tobytes()
    # convert and back
    c = tmp_path / "t.csv"
    assert main(["convert", str(out), str(c)]) == 0
    assert main(["convert", str(out), str(c)]) == 2
    assert "exists" in capsys.readouterr().err
    back = tmp_path / "back.perf"
    assert main(["convert", str(c), str(back)]) == 0
    assert read_recording(back).samples.tobytes() == rec.samples.tobytes()
    # recording a replay of the output file onto itself is refused even with --force
    assert main(["record", f"replay://{out}", "-o", str(out), "--force", "--quiet"]) == 2
    assert "refusing to overwrite an input" in capsys.readouterr().err
    # replay -> record keeps the slow-motion factor
    again = tmp_path / "again.perf"
    assert main(["record", f"replay://{out}?realtime=0", "-o", str(again), "--quiet"]) == 0
    assert read_recording(again).playback_speed == 0.5


def test_record_stops_at_duration(tmp_path, capsys):
    out = tmp_path / "d.perf"
    assert main(["record", "sim://line?rate=1000&duration=0", "-o", str(out), "--duration", "0.4", "--quiet"]) == 0
    rec = read_recording(out)
    span = rec.samples["t"][-1] - rec.samples["t"][0]
    assert 0.3 < span <= 0.4 and rec.end["reason"] == "duration"


def test_record_duration_with_a_fast_device_uses_sample_time(tmp_path):
    out = tmp_path / "f.perf"
    assert main(["record", "sim://line?rate=8000&duration=0&realtime=0", "-o", str(out), "--duration", "2", "--quiet"]) == 0
    s = read_recording(out).samples
    assert s.shape[0] == 16001 and s["t"][-1] == pytest.approx(2.0)


def test_bad_url_is_one_clear_error(tmp_path, capsys):
    assert main(["record", "sim://figure8?rate=fast", "-o", str(tmp_path / "x.perf")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("perftime record: error: 'sim://figure8?rate=fast': option rate='fast': expected a number")
    assert not (tmp_path / "x.perf").exists()
    assert main(["record", "sim://line", "-o", str(tmp_path / "x.perf"), "--duration", "-1"]) == 2


def test_replay_and_convert_report_cut_off_files(tmp_path, capsys):
    out = tmp_path / "t.perf"
    from capture import open_device
    from replay import Recorder

    with open_device(SIM + "&batch=50") as dev, Recorder(out, dev.info, flush_interval=0.0) as rec:
        while not dev.ended:
            rec.write(dev.read())  # one chunk per batch of 50
    data = out.read_bytes()
    cut = tmp_path / "cut.perf"
    cut.write_bytes(data[: len(data) // 2])
    capsys.readouterr()
    assert main(["replay", str(cut)]) == 1
    cap = capsys.readouterr()
    assert "samples:" in cap.out and "warning" in cap.err and "cut off" in cap.err
    assert main(["convert", str(cut), str(tmp_path / "salvaged.perf")]) == 1
    salvaged = read_recording(tmp_path / "salvaged.perf")
    assert salvaged.complete and 0 < salvaged.samples.shape[0] < 501
    bad = tmp_path / "bad.perf"
    bad.write_bytes(b"")
    assert main(["replay", str(bad)]) == 2
    assert "empty file" in capsys.readouterr().err


class _Vanishing(Device):
    scheme = "vanishing"
    summary = "delivers 3 batches then disappears"

    def _open(self):
        self.n = 0
        return DeviceInfo(scheme="vanishing", name="vanishing pen", url=self.url, nominal_rate=100.0)

    def _read(self):
        self.n += 1
        if self.n > 3:
            raise DeviceDisconnectedError(f"{self.url}: device unplugged")
        out = empty_samples(10)
        out["t"] = (self.n - 1) * 0.1 + np.arange(10) * 0.01
        out["x"] = out["y"] = 1.0
        return out


def test_device_that_disappears_ends_the_recording_cleanly(tmp_path, capsys):
    register_scheme("vanishing", _Vanishing)
    try:
        out = tmp_path / "v.perf"
        assert main(["record", "vanishing:", "-o", str(out), "--quiet"]) == 1
    finally:
        unregister_scheme("vanishing")
    err = capsys.readouterr().err
    assert "device unplugged" in err and "30 samples before it are saved" in err
    rec = read_recording(out)
    assert rec.complete and rec.samples.shape[0] == 30 and rec.end["reason"] == "device error"
    assert rec.notes and rec.notes[0]["event"] == "device error"
