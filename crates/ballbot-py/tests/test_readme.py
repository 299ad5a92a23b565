"""The README's Python example runs as written (its Rust one is the core's
doctest ``Readme``)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[3] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"^```python\n(.*?)^```$", README.read_text(encoding="utf-8"), flags=re.M | re.S)


def test_the_readme_python_example_runs() -> None:
    blocks = python_blocks()
    assert blocks, f"no ```python block in {README}"
    for block in blocks:
        scope: dict[str, object] = {}
        exec(compile(block, str(README), "exec"), scope)
        outcome = scope.get("outcome")
        if outcome is not None:
            assert outcome.completed, outcome  # type: ignore[attr-defined]
