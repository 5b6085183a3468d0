"""cinav.io.atomic: whole files or nothing, and strict JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cinav.io.atomic import atomic_write_json


def test_json_is_strict_non_finite_values_become_null(tmp_path):
    obj = {
        "mean_time": float("nan"),
        "arr": np.array([1.0, np.inf, -np.inf]),
        "f32": np.float32("nan"),
        "nested": [{"x": (1, 2.5, float("nan"))}],
        "ok": np.float64(0.25),
    }
    p = atomic_write_json(tmp_path / "s.json", obj)
    text = p.read_text()
    assert "NaN" not in text and "Infinity" not in text

    def strict(token):
        raise AssertionError(f"non-standard JSON token {token}")

    back = json.loads(text, parse_constant=strict)
    assert back == {
        "arr": [1.0, None, None],
        "f32": None,
        "mean_time": None,
        "nested": [{"x": [1, 2.5, None]}],
        "ok": 0.25,
    }


def test_unserialisable_writes_nothing(tmp_path):
    with pytest.raises(TypeError):
        atomic_write_json(tmp_path / "s.json", {"z": 1j})
    assert list(tmp_path.iterdir()) == []
