"""The README's usage example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_readme_python_example_runs():
    text = (REPO / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no ```python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    assert namespace["E"].shape[1] == 50
    assert namespace["a"].shape == (3, namespace["E"].shape[0])
    assert abs(namespace["a"].sum(axis=1) - 1).max() < 1e-6  # fcls: sums to one
