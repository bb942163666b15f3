"""The studio's keys, help overlay, docs/studio.md and the README all come from one table (perftime/studio/keymap.py)."""

import itertools
import re
from pathlib import Path

from perftime.studio import keymap
from perftime.studio.app import HELP, Studio
from perftime.studio.modes import ALL

ROOT = Path(__file__).resolve().parents[1]
BEGIN = "<!-- keys: generated from perftime/studio/keymap.py by `python -m perftime.studio.keymap`; tests/test_studio_docs.py checks it -->"
END = "<!-- /keys -->"


def test_docs_key_table_is_the_keymap():
    doc = (ROOT / "docs" / "studio.md").read_text(encoding="utf-8")
    assert doc.count(BEGIN) == 1 and doc.count(END) == 1, "docs/studio.md lacks the generated key table's markers"
    block = doc.split(BEGIN)[1].split(END)[0]
    assert block.strip() == keymap.markdown_table().strip(), (
        "docs/studio.md's key table differs from perftime/studio/keymap.py: paste `python -m perftime.studio.keymap`")


def test_every_help_row_is_documented():
    doc = (ROOT / "docs" / "studio.md").read_text(encoding="utf-8")
    missing = [keys for keys, what in HELP if f"| `{keys}` | {what} |" not in doc]
    assert not missing, f"docs/studio.md lacks (or words differently) the help rows {missing}"
    assert HELP == [(b.label, b.help) for b in keymap.KEYMAP if b.label]  # the overlay shows the table


def test_every_binding_runs_a_studio_action():
    missing = sorted({b.action for b in keymap.KEYMAP if not callable(getattr(Studio, b.action, None))})
    assert not missing, f"key table actions without a Studio method: {missing}"


def test_no_key_is_bound_twice_alike():
    """For every key, modifiers and mode at most one binding wins (lookup is never decided by table order)."""
    keys = {k for b in keymap.KEYMAP for k in b.keys} | {"x"}
    for key, ctrl, shift, mode in itertools.product(keys, (False, True), (False, True), ALL):
        hits = [b for b in keymap.KEYMAP if b.matches(key, ctrl, shift, mode)]
        assert hits, f"{key!r} ctrl={ctrl} shift={shift} in {mode}: no binding (the catch-all should answer)"
        best = max(b.rank() for b in hits)
        top = [b for b in hits if b.rank() == best]
        assert len({(b.action, b.args) for b in top}) == 1, f"{key!r} ctrl={ctrl} shift={shift} in {mode}: {top}"


def _pygame_name(token: str) -> tuple[str, bool]:
    ctrl = token.startswith("Ctrl+")
    k = token[5:] if ctrl else token
    return {"Esc": "escape", "Space": "space", "Del": "delete", "Enter": "return"}.get(k, k.lower()), ctrl


def test_readme_studio_section_names_only_bound_keys():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "perftime studio" in readme and "docs/studio.md" in readme
    section = readme.split("## The studio", 1)[1].split("\n## ", 1)[0]
    section = re.sub(r"```.*?```", "", section, flags=re.S)  # the commands, not the prose
    tokens = re.findall(r"`([^`]+)`", section)
    keyish = [t for t in tokens if re.fullmatch(r"(Ctrl\+)?([A-Z]|Esc|Space|Del|Enter|Backspace|[\[\],.=-])", t)]
    assert len(keyish) >= 10, keyish
    unbound = []
    for t in keyish:
        name, ctrl = _pygame_name(t)
        if not any(name in b.keys and b.ctrl in (ctrl, None) for b in keymap.KEYMAP):
            unbound.append(t)
    assert not unbound, f"README's studio section names keys the studio does not bind: {unbound}"
    for b in keymap.KEYMAP:  # the keys of the newest modes are in the README too
        if b.action in ("start_taps", "toggle_ease"):
            assert f"`{b.label}`" in section, f"README's studio section does not mention {b.label} ({b.action})"
