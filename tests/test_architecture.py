"""The architecture of docs/architecture.md, kept true.

The import rules are read from the source with :mod:`ast` (nothing is
imported): no import circle between modules, no private name imported from
another module, and the pure core (``retime/``) free of devices, windows
and files.  The registries are enumerated and each entry is looked for
where the docs say it shows.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("atomicio", "capture", "replay", "retime", "scenefiles", "perftime")
#: what the core never imports (docs/architecture.md, "The layers")
CORE_FORBIDDEN = ("capture", "replay", "scenefiles", "atomicio", "perftime", "pygame", "cv2", "hid", "hidapi", "serial",
                  "bpy")
MAX_LINES = 800


# --------------------------------------------------------------------------- reading the imports
def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            out[_module_name(p)] = p
    return out


def _type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(path: Path, name: str) -> list[tuple[str, list[str], int]]:
    """``(module, names imported from it, line)`` of every import in the file, at any depth
    (a function-level import is an import too), leaving out ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_pkg = path.name == "__init__.py"
    out: list[tuple[str, list[str], int]] = []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _type_checking(child):
                for c in child.orelse:
                    visit(c)
                continue
            if isinstance(child, ast.Import):
                for a in child.names:
                    out.append((a.name, [], child.lineno))
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[: len(base) - (child.level - 1)]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                out.append((mod, [a.name for a in child.names], child.lineno))
            visit(child)

    visit(tree)
    return out


def _graph() -> dict[str, set[str]]:
    """Module -> the project's modules it imports (``from pkg import submodule`` counts as the submodule)."""
    mods = _modules()
    g: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        for mod, names, _ in _imports(p, m):
            if mod == "__future__" or mod.split(".")[0] not in PACKAGES:
                continue
            targets = [f"{mod}.{n}" for n in names if f"{mod}.{n}" in mods] or ([mod] if mod in mods else [])
            if names and len(targets) < len(names) and mod in mods:
                targets.append(mod)  # some names are the module's own, not submodules
            g[m].update(t for t in targets if t != m)
    return g


def _cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for root in sorted(g):
        if root in index:
            continue
        work = [(root, iter(sorted(g[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in g:
                    continue
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(g[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_circle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle_between_modules() -> None:
    cycles = _cycles(_graph())
    assert not cycles, "import circles (each a set of modules that import one another): " + "; ".join(
        " <-> ".join(c) for c in cycles)


def test_no_private_name_imported_across_modules() -> None:
    bad = []
    for m, p in _modules().items():
        for mod, names, line in _imports(p, m):
            if mod.split(".")[0] not in PACKAGES:
                continue
            parts = mod.split(".")
            if any(x.startswith("_") and not x.startswith("__") for x in parts):
                bad.append(f"{p.relative_to(ROOT)}:{line}: import of private module {mod}")
            for n in names:
                if n.startswith("_") and not n.startswith("__"):
                    bad.append(f"{p.relative_to(ROOT)}:{line}: from {mod} import {n}")
    assert not bad, "private names imported across modules:\n" + "\n".join(bad)


def test_the_core_imports_no_devices_windows_or_files() -> None:
    bad = []
    for m, p in _modules().items():
        if m.split(".")[0] != "retime":
            continue
        for mod, _names, line in _imports(p, m):
            if mod.split(".")[0] in CORE_FORBIDDEN:
                bad.append(f"{p.relative_to(ROOT)}:{line}: imports {mod}")
    assert not bad, "retime/ must stay pure (docs/architecture.md):\n" + "\n".join(bad)


def test_numba_is_asked_for_in_one_place() -> None:
    """The core's numba fallback is retime/jit.py; every other module asks it (retime.jit.compiled)."""
    bad = []
    for m, p in _modules().items():
        if m.split(".")[0] != "retime" or m == "retime.jit":
            continue
        for mod, _names, line in _imports(p, m):
            if mod.split(".")[0] == "numba":
                bad.append(f"{p.relative_to(ROOT)}:{line}")
    assert not bad, "numba imported outside retime/jit.py: " + ", ".join(bad)


def test_pygltflib_is_not_a_runtime_dependency() -> None:
    """Only the scripts that write the bundled scenes and the tests use pygltflib; the program reads glTF itself."""
    import tomllib

    users = [f"{p.relative_to(ROOT)}:{line}" for m, p in _modules().items()
             for mod, _n, line in _imports(p, m) if mod.split(".")[0] == "pygltflib"]
    assert not users, "pygltflib imported by the program: " + ", ".join(users)
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert not any(d.startswith("pygltflib") for d in project["dependencies"])
    assert any(d.startswith("pygltflib") for d in project["optional-dependencies"]["test"])


def test_no_source_file_outside_tests_over_800_lines() -> None:
    long = []
    for p in sorted(ROOT.rglob("*.py")):
        rel = p.relative_to(ROOT)
        if rel.parts[0] in ("tests", ".cache", ".git", "build", "dist") or rel.parts[0].startswith("."):
            continue
        if any(part.endswith(".egg-info") or part == "__pycache__" for part in rel.parts):
            continue
        n = len(p.read_text(encoding="utf-8", errors="replace").splitlines())
        if n > MAX_LINES:
            long.append(f"{rel} ({n} lines)")
    assert not long, f"source files over {MAX_LINES} lines: " + ", ".join(long)


# --------------------------------------------------------------------------- values
def test_timewarp_is_a_value() -> None:
    from retime.warp import TimeWarp

    a, b = TimeWarp([0, 1], [0, 2]), TimeWarp([0, 1], [0, 2])
    assert a == b and hash(a) == hash(b)
    assert len({a, b}) == 1
    assert a != TimeWarp([0, 1], [0, 3]) and a != TimeWarp([0, 2], [0, 2])
    assert TimeWarp([-0.0, 1], [0, 2]) == a and hash(TimeWarp([-0.0, 1], [0, 2])) == hash(a)
    assert (a == "not a warp") is False
    assert repr(a) == "TimeWarp(2 knots: 0->0, 1->2 s)"
    # its knots cannot be changed under it, nor through the arrays it was made from
    knots = np.array([0.0, 1.0])
    w = TimeWarp(knots, knots * 2)
    knots[1] = 5.0
    assert w == a
    with pytest.raises(ValueError):
        w.old[0] = 3.0


def test_time_range_is_a_value() -> None:
    from retime.errors import RetimeError
    from retime.warp import TimeRange

    r = TimeRange(1, 2.5)
    assert r == TimeRange(1.0, 2.5) == (1.0, 2.5) and hash(r) == hash(TimeRange(1.0, 2.5))
    a, b = r
    assert (a, b, r.duration) == (1.0, 2.5, 1.5) and r.contains(2.0) and not r.contains(3.0)
    assert r.widened(0.5) == (0.5, 3.0) and r.clipped(0.0, 2.0) == (1.0, 2.0)
    assert repr(r) == "TimeRange(1, 2.5)"
    for bad in [(2, 1), (1, 1), (0, np.inf), ("a", 1)]:
        with pytest.raises(RetimeError):
            TimeRange(*bad)
    assert TimeRange.of(None) is None and TimeRange.of((0, 1)) == (0.0, 1.0)


def test_performed_against_round_trips_through_a_header() -> None:
    from retime.errors import PerformanceError
    from retime.performance import PerformedAgainst
    from retime.warp import TimeRange

    pa = PerformedAgainst(scene="s.gltf", target="Ball", view="top", viewport=(800, 600), animation="bounce",
                          span=(1.0, 2.0), overlap=0.25, method="auto", speed=0.5)
    assert isinstance(pa.span, TimeRange)
    assert PerformedAgainst.from_header(pa.to_header()) == pa
    assert PerformedAgainst.from_header({"studio_export": {"view": "side", "viewport": [640, 480]}}).view == "side"
    with pytest.raises(PerformanceError, match="viewport"):
        PerformedAgainst.from_header({"viewport": [0, 5]}, "take.csv")


# --------------------------------------------------------------------------- registries
def _help(*argv: str) -> str:
    from perftime.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return sub.choices[argv[0]].format_help()


def _choices(command: str, option: str) -> list[str]:
    from perftime.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    act = next(a for a in sub.choices[command]._actions if option in a.option_strings)
    return list(act.choices)


def test_methods_from_one_table() -> None:
    """A correspondence method is one METHOD_TABLE entry; the CLI, the studio and the docs follow from it."""
    from perftime.studio.keymap import HELP
    from retime.correspondence import METHOD_TABLE, METHODS, correspond

    assert tuple(METHOD_TABLE) == METHODS
    assert _choices("retime", "--method") == list(METHODS)
    assert _choices("studio", "--method") == list(METHODS)
    retime_help = "".join(_help("retime").split())  # argparse wraps lines, at spaces and after hyphens
    m_help = dict(HELP)["M"]
    studio_md = (ROOT / "docs" / "studio.md").read_text(encoding="utf-8")
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name, m in METHOD_TABLE.items():
        assert m.name == name and callable(m.match) and m.help
        assert "".join(f"{name} ({m.help})".split()) in retime_help, name
        assert name in m_help and name in studio_md and f"`{name}`" in readme, name
    # the studio's method cycle walks the table (no method named in the window's code)
    app = (ROOT / "perftime" / "studio" / "commands.py").read_text(encoding="utf-8")  # the M key's action
    assert "METHODS" in app and not any(f'"{n}"' in app for n in METHODS if n != "auto")
    # an unknown method is refused with the table's names
    from retime.errors import CorrespondenceError

    with pytest.raises(CorrespondenceError, match="expected one of " + ", ".join(METHODS)):
        correspond("nope", None, None)  # type: ignore[arg-type]


def test_schemes_from_their_registry() -> None:
    """A capture scheme is one BUILTIN_SCHEMES entry (or an entry point); the README's device table lists it."""
    from capture.registry import BUILTIN_SCHEMES

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    arch = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert "BUILTIN_SCHEMES" in arch
    for scheme, where in BUILTIN_SCHEMES.items():
        assert f"`{scheme}:" in readme, f"scheme {scheme!r} is not in the README's device table"
        mod = where.split(":")[0]
        assert (ROOT / Path(*mod.split("."))).with_suffix(".py").exists(), where


def test_scene_formats_from_their_registry() -> None:
    """A scene format is one SceneFormat in scenefiles.FORMATS; perftime retime's help lists its suffixes."""
    from scenefiles.registry import FORMATS

    retime_help = "".join(_help("retime").split())
    arch = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert "SceneFormat" in arch and FORMATS
    for name, fmt in FORMATS.items():
        assert fmt.name == name and fmt.suffixes
        for suffix in fmt.suffixes:
            assert suffix in retime_help, f"{name}: {suffix} is not in perftime retime --help"


def test_key_bindings_from_the_keymap() -> None:
    """A studio key is one KEYMAP entry; the help overlay and docs/studio.md come from it."""
    from perftime.studio.keymap import HELP, KEYMAP, markdown_table

    studio_md = (ROOT / "docs" / "studio.md").read_text(encoding="utf-8")
    assert markdown_table().strip() in studio_md
    assert [(b.label, b.help) for b in KEYMAP if b.label] == HELP


def test_a_take_reaches_the_core_as_one_value() -> None:
    """A Performance carries its view and viewport into the retiming; timing_path decides 2-D or 3-D once."""
    from retime.paths import motion_path
    from retime.performance import Performance, PerformedAgainst, timing_path
    from retime.retime import retime_animation
    from tests.scenes import bouncing_ball

    scene, target = bouncing_ball(2)
    anim = scene.animations[0]
    t = np.linspace(anim.start, anim.end, 200)
    against = PerformedAgainst(view="top", viewport=(640, 480))
    probe = Performance(t, np.zeros((2, 2)), against=against)
    motion = motion_path(scene, anim, target, probe.view_factory(scene, anim), 800)
    assert (motion.view.width, motion.view.height) == (640, 480)
    xy = motion.view.project(scene.world_points(target, t, anim))
    perf = Performance(t, xy, against=against, name="take")
    res = retime_animation(scene, anim, target, perf)  # no view factory: the take's own view and viewport
    assert (res.motion.view.width, res.motion.view.height) == (640, 480)
    np.testing.assert_allclose([k.new for k in res.keys], [k.old for k in res.keys], atol=0.02)
    assert timing_path(perf, motion).mode == "ignore"
    flat = Performance(t, xy, z=np.full(t.shape, np.nan))
    assert timing_path(flat, motion).mode == "ignore" and not timing_path(flat, motion).three_d
    xyz = np.column_stack([xy / 1000.0, 1.0 + 0.01 * np.sin(t)])
    deep = Performance(t, xyz[:, :2], z=xyz[:, 2])
    assert timing_path(deep, motion).mode == "match3d" and timing_path(deep, motion, "project").mode == "project"


def test_the_core_runs_without_numba() -> None:
    """Every kernel's numpy path (retime.jit.without_numba) retimes a take to the same keys."""
    from retime.camera import make_view
    from retime.jit import without_numba
    from retime.performance import Performance
    from retime.retime import RetimeOptions, retime_animation
    from tests.scenes import bouncing_ball

    scene, target = bouncing_ball(3)
    anim = scene.animations[0]
    t = np.linspace(anim.start, anim.end, 400)

    def vf(world: np.ndarray):
        return make_view(scene, "front", world, 1280, 720)

    from retime.paths import motion_path

    rng = np.random.default_rng(7)

    motion = motion_path(scene, anim, target, vf, 800)
    tau = t ** 1.2  # performed slower towards the end
    xy = motion.view.project(scene.world_points(target, t, anim)) + rng.normal(0, 0.5, (t.size, 2))
    perf = Performance(tau, xy)
    for method in ("auto", "contour"):
        opts = RetimeOptions(method=method, samples=800)
        a = retime_animation(scene, anim, target, perf, opts, view_factory=vf, measure=False)
        with without_numba():
            b = retime_animation(scene, anim, target, perf, opts, view_factory=vf, measure=False)
        np.testing.assert_allclose([k.new for k in b.keys], [k.new for k in a.keys], atol=1e-9, err_msg=method)
