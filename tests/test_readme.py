"""The README's usage examples run as written, each in an empty working folder."""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (REPO / "README.md").read_text("utf-8"), flags=re.S)


def _run(block: str, where: Path, monkeypatch) -> dict:
    monkeypatch.chdir(where)
    namespace: dict = {}
    exec(compile(block, "README.md", "exec"), namespace)
    return namespace


def test_readme_has_an_example_per_part():
    text = "\n".join(BLOCKS)
    for part in ("cinav.lattice", "cinav.places", "cinav.egomotion", "cinav.hose"):
        assert f"from {part} import" in text, f"README has no ```python example for {part}"


def test_readme_lattice_example(tmp_path, monkeypatch):
    ns = _run(next(b for b in BLOCKS if "cinav.lattice" in b), tmp_path, monkeypatch)
    assert ns["E"].shape[1] == 50
    assert ns["a"].shape == (3, ns["E"].shape[0])
    assert abs(ns["a"].sum(axis=1) - 1).max() < 1e-6  # fcls: sums to one


def test_readme_places_example(tmp_path, monkeypatch):
    ns = _run(next(b for b in BLOCKS if "cinav.places" in b), tmp_path, monkeypatch)
    assert ns["run_evaluation"](ns["reference"], ns["query"], ns["cfg"]).recall_at_1 >= 0.9


def test_readme_egomotion_example(tmp_path, monkeypatch):
    import numpy as np

    ns = _run(next(b for b in BLOCKS if "cinav.egomotion" in b), tmp_path, monkeypatch)
    error_mm = np.hypot(*(ns["step"].pose_mm[:2, 3] - ns["walk"].true_poses[-1, :2]))
    assert error_mm < 200  # p2pl over 20 frames (~2.2 m)


def test_readme_hose_example(tmp_path, monkeypatch):
    ns = _run(next(b for b in BLOCKS if "cinav.hose" in b), tmp_path, monkeypatch)
    assert ns["loop"].frame == 10 and ns["res"].end_reason in ("goal", "time_limit", "out_of_view")
