"""The README's examples are the files that run: its skill test is tests/examples/test_tap_twice.py
verbatim, and the example files it names exist and validate."""
from pathlib import Path

from explore.app.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_readme_shows_the_example_skill_test_verbatim() -> None:
    readme = (ROOT / "README.md").read_text()
    test_file = (ROOT / "tests" / "examples" / "test_tap_twice.py").read_text()
    assert "```python\n" + test_file + "```" in readme


def test_the_example_skill_and_plan_validate() -> None:
    files = [ROOT / "examples" / "skills" / "tap_twice.yaml", ROOT / "examples" / "plans" / "tap_the_box.yaml"]
    assert main(["validate", *map(str, files)]) == 0
