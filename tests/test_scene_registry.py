"""The scene-format registry (scenefiles.registry): every format round-trips, and it is the only dispatch.

A new format is one :class:`SceneFormat` in the registry plus one sample file here (``SAMPLES``);
the round trip, the CLI's and the studio's accepted suffixes and their messages follow from it.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from retime.errors import SceneError
from scenefiles import load_scene, render_scene, save_scene
from scenefiles.registry import FORMATS, SceneFormat, accepted_suffixes, find_format, register, suffix_list

ROOT = Path(__file__).resolve().parents[1]

#: one small scene file per registered format, read by that format
SAMPLES = {
    "gltf": [ROOT / "recordings" / "bounce" / "bounce.gltf", ROOT / "recordings" / "foreign" / "pendulum.gltf"],
    "native": [ROOT / "recordings" / "examples" / "two-keys.perftime.json"],
}


def test_every_registered_format_has_a_sample_scene() -> None:
    assert set(SAMPLES) == set(FORMATS)
    for name, files in SAMPLES.items():
        for f in files:
            assert f.exists(), f
            assert find_format(f) is FORMATS[name]


def _copy_sample(src: Path, folder: Path) -> Path:
    """The sample and the files it reads (a .gltf's buffers) copied into ``folder``."""
    sf = load_scene(src)
    for f in sf.input_files():
        shutil.copy(f, folder / f.name)
    return folder / src.name


def _retime(sf) -> list:
    """Every channel's keys moved to 1.5 t + 0.25 (the path unchanged): what a retiming writes."""
    chans = [c for a in sf.scene.animations for c in a.channels]
    for c in chans:
        c.curve = c.curve.retimed(c.curve.times * 1.5 + 0.25)[0]
    return chans


def _cases() -> list[tuple[str, Path, str]]:
    out = []
    for src_name, files in SAMPLES.items():
        for f in files:
            for fmt in FORMATS.values():
                if fmt.writes_from is None or src_name in fmt.writes_from:
                    out += [(src_name, f, suf) for suf in fmt.suffixes]
    return out


@pytest.mark.parametrize("src_name,sample,suffix", _cases(), ids=lambda v: v.name if isinstance(v, Path) else str(v))
def test_every_format_round_trips_a_retimed_scene(tmp_path: Path, src_name: str, sample: Path, suffix: str) -> None:
    src = _copy_sample(sample, tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    sf = load_scene(src)
    assert sf.kind == src_name
    chans = _retime(sf)
    out = tmp_path / f"out{suffix}"
    files = render_scene(sf, sf.scene, out, chans)
    assert files[-1][0] == out
    assert save_scene(sf, sf.scene, out, chans) == out
    for p, data in files:  # save writes exactly what render promised
        assert p.read_bytes() == data
    back = load_scene(out)
    assert back.kind == find_format(out).name
    got = [c for a in back.scene.animations for c in a.channels]
    assert [(c.node, c.path) for c in got] == [(c.node, c.path) for c in chans]
    # a glTF file holds float32: times and values come back to float32 precision, native JSON bit for bit
    tol = 0.0 if back.kind == "native" else 1e-6
    for a, b in zip(got, chans):
        np.testing.assert_allclose(a.curve.times, b.curve.times, rtol=tol, atol=tol)
        np.testing.assert_allclose(a.curve.values, b.curve.values, rtol=tol, atol=tol)
        pa, pb = a.curve.evaluate(np.linspace(0.25, b.curve.times[-1], 50)), b.curve.evaluate(
            np.linspace(0.25, b.curve.times[-1], 50))
        np.testing.assert_allclose(pa, pb, rtol=1e-5, atol=1e-5)
    # inputs untouched, no temporary files left
    after = sorted(p.name for p in tmp_path.iterdir())
    assert not [n for n in after if n.endswith(".tmp")]
    assert set(before) <= set(after)


def test_a_format_pair_the_registry_cannot_write_says_which_it_can(tmp_path: Path) -> None:
    src = _copy_sample(SAMPLES["native"][0], tmp_path)
    sf = load_scene(src)
    with pytest.raises(SceneError, match=r"can only be written as \.json \(glTF output needs a glTF input\)"):
        render_scene(sf, sf.scene, tmp_path / "x.glb", [])


def test_unknown_suffixes_are_refused_with_the_registry_s_list(tmp_path: Path) -> None:
    (tmp_path / "scene.usd").write_text("#usda 1.0\n")
    with pytest.raises(SceneError) as e:
        load_scene(tmp_path / "scene.usd")
    for f in FORMATS.values():
        assert f.title in str(e.value)
        for s in f.suffixes:
            assert s in str(e.value)
    sf = load_scene(SAMPLES["native"][0])
    with pytest.raises(SceneError, match=re.escape(f"unknown output format '.fbx'; expected {suffix_list()}")):
        render_scene(sf, sf.scene, tmp_path / "x.fbx", [])
    assert suffix_list() == ".gltf, .glb or .json"


def test_register_refuses_a_taken_name_or_suffix() -> None:
    g = FORMATS["gltf"]
    with pytest.raises(ValueError, match="already registered"):
        register(g)
    clash = SceneFormat(name="other", title="x", noun="x", suffixes=(".glb",), keeps="", load=g.load, render=g.render)
    with pytest.raises(ValueError, match="already 'gltf'"):
        register(clash)
    with pytest.raises(ValueError, match="lower case"):
        register(SceneFormat(name="usd", title="x", noun="x", suffixes=(".USD",), keeps="", load=g.load,
                             render=g.render))
    assert "other" not in FORMATS and "usd" not in FORMATS


def test_a_registered_format_is_accepted_by_the_cli_and_the_studio(monkeypatch: pytest.MonkeyPatch,
                                                                    tmp_path: Path) -> None:
    """The CLI's and the studio's suffix checks ask the registry: a new entry is accepted everywhere."""
    from perftime.cli import UserError
    from perftime.outputs import Outputs, scene_format

    n = FORMATS["native"]
    fake = SceneFormat(name="usd", title="USD", noun="USD", suffixes=(".usda",), keeps="test only",
                       load=n.load, render=n.render, negative_times=False,
                       sidecars=lambda out: [out.with_suffix(".usdc")])
    monkeypatch.setitem(FORMATS, "usd", fake)
    assert ".usda" in accepted_suffixes() and suffix_list().endswith(".json or .usda")
    assert scene_format("-o", tmp_path / "x.usda") is fake
    outputs = Outputs([], force=False)
    assert outputs.claim_scene("-o", tmp_path / "x.usda") is fake
    assert [c.path.name for c in outputs.claims] == ["x.usda", "x.usdc"]
    with pytest.raises(UserError, match=r"expected \.gltf, \.glb, \.json or \.usda"):
        scene_format("-o", tmp_path / "x.fbx")


def test_the_registry_is_the_only_scene_format_dispatch() -> None:
    """No suffix test of a scene format outside scenefiles/registry.py (and the formats' own writers)."""
    pattern = re.compile(r"""suffix[^\n]*(==|!=|\bin\b)[^\n]*["']\.(gltf|glb|json)["']""")
    own = {ROOT / "scenefiles" / "registry.py", ROOT / "scenefiles" / "gltf" / "write.py",
           ROOT / "scenefiles" / "gltf" / "document.py",
           ROOT / "perftime" / "blender" / "build.py"}  # packs the add-on's .py/.json/.toml files, not scenes
    hits = []
    for pkg in ("perftime", "replay", "retime", "scenefiles", "capture"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            if f in own:
                continue
            for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
                if pattern.search(line):
                    hits.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, "dispatch on a scene suffix outside the registry:\n" + "\n".join(hits)


def test_scene_file_input_files_come_from_the_format() -> None:
    sf = load_scene(SAMPLES["gltf"][0])
    names = [p.name for p in sf.input_files()]
    assert names[0] == "bounce.gltf" and any(n.endswith(".bin") for n in names[1:])
    assert [p.name for p in load_scene(SAMPLES["native"][0]).input_files()] == ["two-keys.perftime.json"]
