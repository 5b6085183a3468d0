"""The optical-walks chapter of ``cinav reproduce`` (thesis appendix D): the quick run.

``quick=True`` simulates walks 1 and 4 with 3 travels, every 4th frame, and runs the realism
baselines on them (about 40 s on a loaded two-core machine).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cinav.io.atomic import to_jsonable
from cinav.places.baselines import BASELINES
from cinav.report.optical_walks_chapter import THESIS_TABLE_2_7, run_optical_walks_chapter

NAMES = [name for name, _, _ in BASELINES]


@pytest.fixture(scope="module")
def chapter():
    return run_optical_walks_chapter(seed=0, quick=True, data_dir=None)


def test_chapter_record(chapter):
    assert chapter.name == "optical-walks"
    assert set(chapter.results) == {"walk_01", "walk_04", "gardens_point"}
    assert "skipped" in chapter.results["gardens_point"]  # no data root given
    assert chapter.config == {"seed": 0, "quick": True, "walks": [1, 4], "travels": 3,
                              "step": 4, "landmark_spacing_m": 2.0}  # fmt: skip
    json.dumps(to_jsonable({"results": chapter.results, "config": chapter.config}))


@pytest.mark.parametrize("walk", ["walk_01", "walk_04"])
def test_recognition_rates(chapter, walk):
    r = chapter.results[walk]
    assert set(r["rates"]) == set(NAMES)
    places = r["places"]
    assert places >= 5
    assert len(r["frames_per_travel"]) == 3 and min(r["frames_per_travel"]) > 10
    for name in NAMES:
        rates = r["rates"][name]
        assert set(rates) == {"02", "03"}  # travel 1 is the map, 2 and 3 the queries
        assert all(0.0 <= v <= 1.0 for v in rates.values())
        assert r["mean_rates"][name] == pytest.approx(np.mean(list(rates.values())))
    # the simulated walks are recognisable: the best baseline is far above chance (1/places)
    assert max(r["mean_rates"].values()) > 5.0 / places
    assert all(math.isfinite(v) and v >= 0 for v in r["brightness_change_vs_map"].values())


def test_changing_lighting_changes_brightness_more(chapter):
    """Walk 4 is one of D.3's walks under changing light, walk 1 under constant light."""
    w1 = max(chapter.results["walk_01"]["brightness_change_vs_map"].values())
    w4 = max(chapter.results["walk_04"]["brightness_change_vs_map"].values())
    assert w4 > w1


def test_summary_table_has_the_thesis_column(chapter):
    lines = chapter.summary_md.splitlines()
    header = next(ln for ln in lines if ln.startswith("| data |"))
    cells = [c.strip() for c in header.strip("|").split("|")]
    assert cells[:3] == ["data", "lighting", "places"]
    assert cells[-2:] == ["max Δ brightness", "thesis table 2.7"]
    assert all(f"{name} (mean)" in cells for name in NAMES)
    t = THESIS_TABLE_2_7[1]
    row = next(ln for ln in lines if ln.startswith("| walk 01 |"))
    assert row.rstrip(" |").endswith(f"{np.mean(t):.2f} ({min(t):.2f}–{max(t):.2f})")
    assert "0.69 (0.60–0.76)" in row
    assert "| walk 04 | changing |" in chapter.summary_md
    # one row per query travel in the per-query table
    per_query = [ln for ln in lines if ln.startswith("| 01 |") or ln.startswith("| 04 |")]
    assert len(per_query) == 4
