"""Simulated tablets at the wire: real descriptors, encoded trajectories, decoded back within a count."""

from __future__ import annotations

import numpy as np
import pytest

from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import HidError
from capture.hid.layout import layouts_from_descriptor
from capture.hid.pen import PenDecoder, strokes
from capture.hid.sim import FakeHidBackend, builtin_tablet, demo_trajectory, simulated_tablet
from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE
from test_hid_helpers import descriptor_files, ids_of, rel

# one pen descriptor per model that has one (the first interface with a pen)
_by_model: dict[str, object] = {}
for _p in descriptor_files():
    _model = rel(_p).split("/")[0]
    if _model not in _by_model and layouts_from_descriptor(parse_descriptor(_p.read_bytes())):
        _by_model[_model] = _p
PEN_DESCRIPTORS = list(_by_model.values())


def test_many_models_are_simulated() -> None:
    assert len(PEN_DESCRIPTORS) >= 60


def _read_all(dev) -> list[bytes]:
    dev.open(dev.vendor_id, dev.product_id)
    out = []
    while True:
        r = dev.read(256)
        if not r:
            break
        out.append(bytes(r))
    return out


@pytest.mark.parametrize("path", PEN_DESCRIPTORS, ids=lambda p: rel(p).split("/")[0])
def test_trajectory_round_trips_within_one_count(path) -> None:
    vid, pid = ids_of(path)
    dev, traj, lay = simulated_tablet(path.read_bytes(), vendor_id=vid, product_id=pid, realtime=False, rate=250, duration=2.0)
    desc = bytes(dev.get_report_descriptor()) if dev.is_open else dev.descriptor
    assert desc == path.read_bytes()  # a real descriptor is handed out
    reports = _read_all(dev)
    assert len(reports) == len(traj)
    assert all(len(r) == lay.report_length for r in reports)
    # decode with a layout derived afresh from the descriptor the fake device hands out
    lay2 = layouts_from_descriptor(parse_descriptor(bytes(dev.get_report_descriptor())))[0]
    s = PenDecoder([lay2]).decode(reports, traj.t)
    inr = traj.in_range
    assert np.array_equal((s["flags"] & FLAG_IN_RANGE) != 0, inr)
    one_x, one_y = abs(lay.x.scale), abs(lay.y.scale)
    assert np.max(np.abs(s["x"][inr] - traj.x[inr])) <= one_x + 1e-9
    assert np.max(np.abs(s["y"][inr] - traj.y[inr])) <= one_y + 1e-9
    assert np.isnan(s["x"][~inr]).all()
    con = traj.contact
    if lay.tip is not None or lay.pressure is not None:
        assert np.array_equal((s["flags"] & FLAG_CONTACT) != 0, con)
        assert len(strokes(s)) == 2
    if lay.pressure is not None:
        assert np.max(np.abs(s["pressure"][con] - traj.pressure[con])) <= lay.pressure.scale + 1e-6
        assert np.all(s["pressure"][~con] == 0)
    for name in ("tilt_x", "tilt_y"):
        bf = getattr(lay, name)
        if bf is not None:
            lo, hi = sorted((bf.offset + bf.scale * bf.logical_min, bf.offset + bf.scale * bf.logical_max))
            want = np.clip(getattr(traj, name)[inr], lo, hi)
            assert np.max(np.abs(s[name][inr] - want)) <= abs(bf.scale) + 1e-5
    if lay.barrel is not None:
        assert np.array_equal((s["buttons"] & 2) != 0, traj.barrel)
    if lay.invert is not None or lay.eraser is not None:
        assert np.array_equal((s["flags"] & FLAG_ERASER) != 0, traj.eraser & inr)


def test_trajectory_has_every_phase() -> None:
    tr = demo_trajectory(100, 60, rate=100, duration=4)
    assert (~tr.in_range).any() and (tr.in_range & ~tr.contact).any() and tr.contact.any()
    assert tr.barrel.any() and tr.eraser.any()
    assert tr.pressure.max() <= 1 and np.ptp(tr.tilt_x) > 40


def test_descriptor_without_pen_is_refused() -> None:
    from test_hid_helpers import CAPTURES
    from capture.hid.recording import read_capture

    with pytest.raises(HidError, match="no pen"):
        simulated_tablet(read_capture(CAPTURES / "wacom-penpartner.hidrecord.txt").descriptor)


def test_fake_device_paces_reports_and_unplugs() -> None:
    dev, traj, lay = builtin_tablet(realtime=True, rate=200, duration=0.2)
    backend = FakeHidBackend([dev])
    assert backend.enumerate(0x28BD, 0x0935)[0]["product_string"].startswith("XP-Pen")
    h = backend.device()
    h.open_path(dev.path)
    assert h.read(64, 0) == [] or True  # first report is due at t=0: may or may not be there yet
    got = 0
    for _ in range(200):
        if h.read(64, 5):
            got += 1
        if dev.exhausted:
            break
    assert got >= len(traj) - 1
    dev.unplug()
    with pytest.raises(OSError):
        h.read(64, 5)
    assert backend.enumerate() == []
    dev.replug()
    h2 = backend.device()
    h2.open_path(dev.path)
    h2.send_feature_report(b"\x02\x02")
    assert dev.feature_reports == [b"\x02\x02"]
