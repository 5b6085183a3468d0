"""The chapter-2 reproduce chapter runs end to end (quick mode) and reports sane numbers."""

from __future__ import annotations

from cinav.report.places_chapter import run_places_chapter


def test_places_chapter_quick():
    res = run_places_chapter(seed=0, quick=True)
    walk = res.results["walk_01"]
    for row in walk["lham"]["strict"] + walk["lham"]["tolerance_0.5"]:
        total = row["correct"] + row["wrong"] + row["multiple"] + row["none"]
        assert abs(total - 1.0) < 1e-9
    # tolerant recall answers at least as often as strict recall
    strict_none = [r["none"] for r in walk["lham"]["strict"]]
    tolerant_none = [r["none"] for r in walk["lham"]["tolerance_0.5"]]
    assert all(t <= s for s, t in zip(strict_none, tolerant_none, strict=True))
    assert all(0.0 <= r <= 1.0 for r in walk["online"]["raw_rates"])
    assert "Table 2.1" in res.summary_md and "2.5 unsupervised landmarks" in res.summary_md
    gp = res.results["gardens_point"]
    if "skipped" not in gp:
        assert gp["best"]["day_right→night_right"] > 0.6
