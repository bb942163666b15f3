"""Device URLs: the registry, third-party schemes and clear errors from every scheme."""

from __future__ import annotations

import sys
import textwrap

import numpy as np
import pytest

import capture
from capture import open_device
from capture.device import URL_GRAMMAR, Device, Option, split_url
from capture.errors import CaptureError, DeviceNotFoundError, DeviceURLError
from capture.info import DeviceInfo
from capture.registry import known_schemes, register_scheme, scheme_class, unregister_scheme
from capture.samples import empty_samples


def test_split_url_parts():
    p = split_url("sim://figure8?rate=200&seed=1")
    assert (p.scheme, p.location, p.path, p.query) == ("sim", "figure8", "", [("rate", "200"), ("seed", "1")])
    p = split_url("replay:///tmp/a%20b.perf?speed=0.5")
    assert (p.location, p.path) == ("", "/tmp/a b.perf")
    assert split_url("MOUSE:").scheme == "mouse"


@pytest.mark.parametrize("url", ["", "figure8", "://x"])
def test_not_a_url_quotes_the_grammar(url):
    with pytest.raises(DeviceURLError) as ei:
        open_device(url)
    assert URL_GRAMMAR in str(ei.value)


def test_unknown_scheme_names_known_schemes_in_one_line():
    with pytest.raises(DeviceURLError) as ei:
        open_device("tablet9000://x?y=1")
    msg = str(ei.value)
    assert "'tablet9000'" in msg and URL_GRAMMAR in msg
    for scheme in ("mouse:", "sim:", "replay:"):
        assert scheme in msg
    # every scheme's options are 'perftime devices'' job (issue 14: 75 lines were too many)
    assert "\n" not in msg and "perftime devices" in msg


@pytest.mark.parametrize(
    "url, expect",
    [
        ("sim://figure8?rat=3", "unknown option 'rat'"),
        ("sim://figure8?rate=abc", "option rate='abc': expected a number"),
        ("sim://figure8?rate=0", "expected a float in 0.1"),
        ("sim://figure8?seed=1.5", "expected an integer"),
        ("sim://figure8?profile=wobbly", "expected one of constant, ease, random"),
        ("sim://figure8?realtime=maybe", "expected 0 or 1"),
        ("sim://figure8?rate=1&rate=2", "given twice"),
        ("sim://figure8?noise=nan", "finite"),
        ("sim://figure9", "unknown sim shape 'figure9'"),
        ("sim://circle/extra", "takes no path"),
        ("sim://figure8?rate", "OPTION=VALUE"),
        ("mouse://somewhere", "takes no location or path"),
        ("mouse:?size=big", "WIDTHxHEIGHT"),
        ("mouse:?size=0x10", "positive"),
        ("mouse:?colour=red", "unknown option 'colour'"),
        ("replay:", "replay needs a file"),
        ("replay://take.perf?speed=-1", "option speed='-1'"),
        ("replay://take.perf?loop=1", "unknown option 'loop'"),
    ],
)
def test_bad_urls_say_what_was_wrong(url, expect):
    with pytest.raises(DeviceURLError) as ei:
        open_device(url, do_open=False)
    assert expect in str(ei.value)
    assert url in str(ei.value) or url.split("?")[0] in str(ei.value)


def test_bad_option_error_shows_the_option_and_scheme_grammar():
    with pytest.raises(DeviceURLError) as ei:
        open_device("sim://figure8?jitter=-1", do_open=False)
    msg = str(ei.value)
    assert "jitter=FLOAT" in msg and "sim:[//LOCATION]" in msg


def test_missing_files_are_named(tmp_path):
    missing = tmp_path / "nope.perf"
    with pytest.raises(DeviceNotFoundError, match="nope.perf"):
        open_device(f"replay://{missing}")
    with pytest.raises(DeviceNotFoundError, match="nope.csv"):
        open_device(f"sim://{tmp_path / 'nope.csv'}", do_open=False)  # tmp_path is absolute: sim:///...


def test_bad_path_csv_for_sim(tmp_path):
    bad = tmp_path / "path.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(DeviceURLError, match="lacks x and y"):
        open_device(f"sim://{bad}", do_open=False)
    bad.write_text("x,y\n1,2\n3,oops\n")
    with pytest.raises(DeviceURLError, match="data line 3"):
        open_device(f"sim://{bad}", do_open=False)
    bad.write_text("x,y\n1,2\n")
    with pytest.raises(DeviceURLError, match="at least 2 points"):
        open_device(f"sim://{bad}", do_open=False)


class _Fake(Device):
    scheme = "fakepen"
    summary = "a fake pen for the registry test"
    OPTIONS = (Option("n", "int", 3, "samples per read", minimum=0),)

    def _open(self):
        return DeviceInfo(scheme="fakepen", name="fake", url=self.url, nominal_rate=100.0)

    def _read(self):
        out = empty_samples(self.options["n"])
        out["t"] = self.clock.now()
        out["x"] = out["y"] = 1.0
        return out


def test_register_scheme_at_run_time():
    register_scheme("fakepen", _Fake)
    try:
        assert known_schemes()["fakepen"] == "runtime"
        with open_device("fakepen:?n=5") as dev:
            assert dev.read().shape == (5,)
            assert dev.info.name == "fake"
        assert not dev.is_open
    finally:
        unregister_scheme("fakepen")
    with pytest.raises(DeviceURLError):
        register_scheme("9bad", _Fake)


def test_third_party_scheme_through_entry_points(tmp_path, monkeypatch):
    pkg = tmp_path / "perftime_fakeplugin.py"
    pkg.write_text(
        textwrap.dedent(
            """
            from capture.device import Device
            from capture.info import DeviceInfo
            from capture.samples import empty_samples

            class Plug(Device):
                scheme = "plug"
                summary = "plugin device"

                def _open(self):
                    return DeviceInfo(scheme="plug", name="plugged", url=self.url)

                def _read(self):
                    return empty_samples(0)

            class NotADevice:
                pass
            """
        )
    )
    dist = tmp_path / "perftime_fakeplugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: perftime-fakeplugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[perftime.schemes]\nplug = perftime_fakeplugin:Plug\nbroken = perftime_fakeplugin:NotADevice\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    schemes = known_schemes()
    assert schemes["plug"].startswith("entry point")
    with open_device("plug:") as dev:
        assert dev.info.name == "plugged"
    with pytest.raises(CaptureError, match="not a capture.device.Device subclass"):
        scheme_class("broken")
    # a broken plugin is reported in the listing, not fatal
    with pytest.raises(DeviceURLError) as ei:
        open_device("nosuch:")
    assert "broken:" in str(ei.value)  # named; why it is unavailable is what 'perftime devices' shows
    sys.modules.pop("perftime_fakeplugin", None)


def test_replay_comes_through_the_entry_point_group():
    from capture import registry
    from replay.device import ReplayDevice

    assert "replay" not in registry.BUILTIN_SCHEMES
    assert known_schemes()["replay"] == "entry point replay.device:ReplayDevice"
    assert scheme_class("replay") is ReplayDevice


def test_capture_names_nothing_above_itself():
    import ast
    import pathlib

    from capture import registry

    higher = {"replay", "perftime", "retime"}
    root = pathlib.Path(capture.__file__).parent
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not {n.split(".")[0] for n in names} & higher, (path, names)
    assert all(target.startswith("capture.") for target in registry.BUILTIN_SCHEMES.values())


def test_missing_entry_point_group_is_a_clear_error(monkeypatch):
    from importlib import metadata

    from capture import registry

    def no_dist(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(registry, "_entry_points", lambda: {})
    monkeypatch.setattr(registry.metadata, "distribution", no_dist)
    with pytest.raises(DeviceURLError) as ei:
        open_device("replay://take.perf")
    msg = str(ei.value)
    assert "unknown device scheme 'replay'" in msg and "'perftime.schemes'" in msg
    assert "pip install -e ." in msg and "\n" not in msg
    with pytest.raises(DeviceURLError, match="pip install -e"):
        scheme_class("replay")
    monkeypatch.undo()
    with pytest.raises(DeviceURLError) as ei:  # installed: an unknown scheme is just unknown
        open_device("nosuch:")
    assert "pip install" not in str(ei.value)


def test_device_state_errors():
    dev = open_device("sim://line?realtime=0", do_open=False)
    with pytest.raises(CaptureError, match="open"):
        dev.read()
    with pytest.raises(CaptureError, match="open"):
        dev.info
    dev.open()
    with pytest.raises(CaptureError, match="already open"):
        dev.open()
    dev.close()
    dev.close()  # idempotent


def test_keyword_options_are_checked_too():
    from capture.sim.device import SimDevice

    with pytest.raises(DeviceURLError, match="unknown option"):
        SimDevice(colour="red")
    with pytest.raises(DeviceURLError, match="rate"):
        SimDevice(rate=-5.0)
    with pytest.raises(DeviceURLError, match="shape"):
        SimDevice.from_path(np.zeros((1, 2)))


def test_info_validation_and_round_trip():
    info = DeviceInfo(scheme="x", name="y", units="mm", dims=3, ranges={"x": (0, 10)}, nominal_rate=133.0, vendor_id=0x56A)
    again = DeviceInfo.from_dict(info.to_dict())
    assert again == info
    with pytest.raises(CaptureError, match="units"):
        DeviceInfo(scheme="x", name="y", units="furlongs")
    with pytest.raises(CaptureError, match="dims"):
        DeviceInfo(scheme="x", name="y", dims=4)
    with pytest.raises(CaptureError, match="nominal_rate"):
        DeviceInfo(scheme="x", name="y", nominal_rate=0)
    with pytest.raises(CaptureError, match="scheme"):
        DeviceInfo.from_dict({"name": "y"})
    assert capture.DeviceInfo.from_dict({"scheme": "a", "name": "b", "future_field": 1}).extra["future_field"] == 1
