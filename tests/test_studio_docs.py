"""The studio's help stays in step with its documentation."""

from pathlib import Path

from perftime.studio.app import HELP

ROOT = Path(__file__).resolve().parents[1]


def test_every_help_row_is_documented():
    doc = (ROOT / "docs" / "studio.md").read_text(encoding="utf-8")
    missing = [keys for keys, what in HELP if f"| `{keys}` | {what} |" not in doc]
    assert not missing, f"docs/studio.md lacks (or words differently) the help rows {missing}"


def test_readme_names_the_studio_command():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "perftime studio" in readme and "docs/studio.md" in readme
