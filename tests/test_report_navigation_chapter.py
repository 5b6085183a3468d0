"""The ``navigation`` chapter of ``cinav reproduce`` (3.4's fusion, C.4.2's joint walk), quick."""

from __future__ import annotations

import json

import pytest


def test_navigation_chapter_quick():
    pytest.importorskip("gtsam", reason="the pose graph needs gtsam (cinav[navigation])")
    from cinav.report.navigation_chapter import run_navigation_chapter

    r = run_navigation_chapter(seed=0, quick=True)
    assert r.name == "navigation" and r.figures
    png = next(iter(r.figures.values()))
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    json.dumps(r.results)  # JSON-ready: the per-frame NEES are left out
    (w,) = r.results["walks"]
    a = w["ate_m"]
    assert set(a) == {"odometry", "egomotion", "ekf", "pf", "slam"}
    assert a["ekf"] < a["odometry"] and a["slam"] < a["odometry"]
    assert r.results["closures"]["accepted"] == r.results["closures"]["true"] > 0
    lo, hi = r.results["nees"]["ekf"]["band"]
    assert 0 < lo < 3 < hi
    assert "χ² band" in r.summary_md and "SLAM" in r.summary_md
