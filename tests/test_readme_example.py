"""README.md's "From Python" example, run as it is written: what it prints must match the
comments beside its print() lines (``...`` stands for anything)."""
from __future__ import annotations

import contextlib
import io
import re
import tokenize
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def python_example(text: str) -> tuple[int, str]:
    """The first ```python block of the "## From Python" section: (its first line, its code)."""
    section = text.index("\n## From Python\n")
    start = text.index("```python\n", section) + len("```python\n")
    end = text.index("\n```", start)
    return text[:start].count("\n") + 1, text[start:end + 1]


def expected_output(code: str) -> list[str]:
    """The comment of every line that is a ``print(...)`` call, in order: what it prints."""
    lines = code.splitlines()
    out = []
    for tok in tokenize.generate_tokens(io.StringIO(code).readline):
        if tok.type == tokenize.COMMENT and lines[tok.start[0] - 1].lstrip().startswith("print("):
            out.append(tok.string.lstrip("#").strip())
    return out


def matches(pattern: str, line: str) -> bool:
    return re.fullmatch(re.escape(pattern).replace(re.escape("..."), ".*"), line) is not None


def test_the_expectations_are_read_from_the_comments() -> None:
    code = 'x = 1  # not a print\nprint("a b")   # a ...\nprint(2)\nprint(3)  # 3\n'
    assert expected_output(code) == ["a ...", "3"]
    assert matches("a ...", "a b") and matches("[0.58..., ...]", "[0.5856, 0.1]")
    assert not matches("a ...", "b a") and not matches("3", "33")


def test_the_readme_python_example_prints_what_its_comments_say(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    line, code = python_example(README.read_text())
    assert "explore.run_plan(" in code
    want = expected_output(code)
    assert len(want) >= 4, "the example's print() lines say what they print in a comment"
    monkeypatch.chdir(tmp_path)  # the example keeps nothing on disk (out=None)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(code, f"{README}:{line}", "exec"), {"__name__": "__readme__"})
    got = buf.getvalue().splitlines()
    assert len(got) == len(want), got
    for pattern, printed in zip(want, got, strict=False):
        assert matches(pattern, printed), f"README says {pattern!r}, the example printed {printed!r}"
    assert list(tmp_path.iterdir()) == []
