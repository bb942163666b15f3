"""Device profiles as data: well formed, no collisions, figures cross-checked with OpenTabletDriver."""

from __future__ import annotations

import copy
import csv
import json
from collections import defaultdict

import pytest

from capture.hid.descriptor import parse_descriptor
from capture.hid.errors import ProfileError
from capture.hid.layout import layouts_from_descriptor
from capture.hid.profiles import PROFILES_PATH, find_profile, load_profiles, validate_profiles
from test_hid_helpers import DESCRIPTORS, FIXTURES, OTD, descriptor_files, ids_of


@pytest.fixture(scope="module")
def doc() -> dict:
    return json.loads(PROFILES_PATH.read_text())


def test_every_entry_well_formed_and_no_two_collide(doc) -> None:
    assert validate_profiles(doc) == []
    profiles = load_profiles()
    assert len(profiles) == len(doc["profiles"]) >= 40
    keys = [(p.vendor_id, p.product_id, json.dumps(p.match, sort_keys=True)) for p in profiles]
    assert len(keys) == len(set(keys))


def test_every_figure_says_where_it_came_from(doc) -> None:
    for e in doc["profiles"]:
        for k in ("width_mm", "height_mm", "max_x", "max_y", "max_pressure", "nominal_rate"):
            if k in e:
                assert e[k]["source"].strip(), (e["id"], k)
        if "init_report" in e:
            assert e["init_report"]["source"].strip()
    for name, lay in doc["layouts"].items():
        assert lay["source"].strip(), name


def test_validator_catches_collisions_and_bad_figures(doc) -> None:
    bad = copy.deepcopy(doc)
    twin = copy.deepcopy(bad["profiles"][0])
    twin["id"] = "twin"
    bad["profiles"].append(twin)
    bad["profiles"][1]["max_x"] = {"value": -3, "source": ""}
    bad["profiles"][2]["layout"] = "nope"
    bad["layouts"]["wacom-graphire"]["fields"]["x"]["bit"] = 800
    problems = validate_profiles(bad)
    text = "\n".join(problems)
    assert "collides with profile" in text
    assert "max_x" in text and "layout" in text and "past the report length" in text
    assert validate_profiles({"format": "x"}) != []


def test_load_rejects_a_broken_file(tmp_path) -> None:
    p = tmp_path / "profiles.json"
    p.write_text("{not json")
    with pytest.raises(ProfileError):
        load_profiles(p)
    p.write_text(json.dumps({"format": "perftime-tablet-profiles", "version": 1, "profiles": [{"id": "a"}]}))
    with pytest.raises(ProfileError, match="problem"):
        load_profiles(p)


def _found() -> dict[tuple[int, int], list[tuple[int, int, int]]]:
    out: dict[tuple[int, int], list[tuple[int, int, int]]] = defaultdict(list)
    for path in descriptor_files():
        for lay in layouts_from_descriptor(parse_descriptor(path.read_bytes())):
            out[ids_of(path)].append((lay.x.logical_max, lay.y.logical_max, lay.max_pressure_count))
    return out


def test_otd_maxima_agree_or_the_difference_is_explained() -> None:
    """For every model OpenTabletDriver knows (crosscheck rows), the X/Y/pressure maxima our
    parser finds in some interface's descriptor equal OTD's, or the profile of that id says why not."""
    found = _found()
    rows = list(csv.DictReader((FIXTURES / "crosscheck_descriptor_vs_opentabletdriver.csv").open()))
    assert len(rows) == 140
    by_id = {(p.vendor_id, p.product_id): p for p in load_profiles()}
    agree = explained = 0
    for r in rows:
        key = (int(r["vid"], 16), int(r["pid"], 16))
        otd = json.loads((OTD / r["otd_config"]).read_text())
        mx, my = otd["Specifications"]["Digitizer"]["MaxX"], otd["Specifications"]["Digitizer"]["MaxY"]
        mp = otd["Specifications"]["Pen"]["MaxPressure"]
        ok = (mx, my, mp) in found[key]
        prof = by_id.get(key)
        assert prof is not None, f"no profile for {key[0]:04x}:{key[1]:04x} ({r['otd_config']})"
        comp = next(c for c in prof.raw["otd"] if c["config"] == r["otd_config"])
        assert comp["agrees_with_descriptor"] == ok, (prof.id, r["otd_config"])
        assert (comp["max_x"], comp["max_y"], comp["max_pressure"]) == (mx, my, mp)
        if ok:
            agree += 1
        else:
            assert comp["explanation"].strip(), (prof.id, r["otd_config"])
            explained += 1
    assert agree >= 60 and explained >= 20


def test_shared_huion_id_is_one_profile_listing_models() -> None:
    p = find_profile(0x256C, 0x006D)
    assert p is not None and p.layout_name == "descriptor"
    assert len(p.raw["shared"]["models"]) >= 10


def test_penpartner_profile_figures() -> None:
    p = find_profile(0x056A, 0x0061)
    assert p is not None
    lay = p.pen_layout()
    assert lay is not None and lay.report_id == 2 and lay.report_length == 8
    assert p.figures["width_mm"] == pytest.approx(p.figures["max_x"] / 50.0)
    assert "wacom_wac.c" in p.sources["max_x"]


def test_init_reports_are_bytes() -> None:
    with_init = [p for p in load_profiles() if p.init_report]
    assert with_init
    for p in with_init:
        kind, data = p.init_report
        assert kind in ("feature", "output") and isinstance(data, bytes) and data


def test_unknown_device_has_no_profile() -> None:
    assert find_profile(0x1234, 0x5678) is None


def test_fixture_descriptors_exist() -> None:
    assert DESCRIPTORS.is_dir() and (FIXTURES / "PROVENANCE.txt").is_file()
