"""The studio's modules: no import circle, none over 800 lines, no private names imported from another module."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDIO = ROOT / "perftime" / "studio"


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(module, names) of every import in ``path``, at any depth (lazy imports count)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.append((node.module, [a.name for a in node.names]))
        elif isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
    return out


def _graph() -> dict[str, set[str]]:
    mods = {f"perftime.studio.{p.stem}": p for p in STUDIO.glob("*.py") if p.stem != "__init__"}
    g: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        for mod, names in _imports(p):
            if mod in mods:
                g[m].add(mod)
            elif mod == "perftime.studio":
                g[m] |= {f"perftime.studio.{n}" for n in names if f"perftime.studio.{n}" in mods}
    return g


def test_no_import_circle_between_studio_modules():
    g = _graph()
    assert g["perftime.studio.draw"].isdisjoint({"perftime.studio.app"}), "draw imports app again"
    state: dict[str, int] = {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for n in sorted(g[m]):
            assert state.get(n) != 1, "import circle: " + " -> ".join(stack + [m, n])
            if n not in state:
                visit(n, stack + [m])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [])


def test_no_studio_file_over_800_lines():
    long = {p.name: n for p in STUDIO.glob("*.py") if (n := len(p.read_text(encoding="utf-8").splitlines())) > 800}
    assert not long, long


def test_no_private_names_imported_across_modules():
    bad = [(p.name, mod, n) for p in STUDIO.glob("*.py") for mod, names in _imports(p)
           for n in names if n.startswith("_") and not n.startswith("__")]
    assert not bad, bad


def test_renderer_is_not_given_the_studio():
    """draw.py draws a Picture: it imports none of the studio's rooms, its session or its window loop."""
    rooms = {"app", "session", "perform", "pointer", "tapmode", "inputs", "tour"}
    got = {mod.rsplit(".", 1)[-1] for mod, _ in _imports(STUDIO / "draw.py") if mod.startswith("perftime.studio")}
    assert not got & rooms, got & rooms
