"""The chapter-2 reproduce chapter runs end to end (quick mode) and reports sane numbers."""

from __future__ import annotations

import pytest

from cinav.report.places_chapter import run_places_chapter
from conftest import shared_data_dir


@pytest.fixture(scope="module")
def places_quick():
    """The quick places chapter, run once, on the real data root where there is one."""
    return run_places_chapter(seed=0, quick=True, data_dir=shared_data_dir())


def test_places_chapter_quick(places_quick):
    res = places_quick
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
    by_feature = walk["online"]["by_feature"]
    n_travels = len(walk["online"]["raw_rates"])
    for feat in ("hog", "patchnorm"):
        assert len(by_feature[feat]["raw_rates"]) == n_travels
        assert all(0.0 <= r <= 1.0 for r in by_feature[feat]["filtered_rates"])
    assert len(by_feature["dct_error_structure"]) == n_travels
    assert "Illumination-robust recognition on the same landmarks" in res.summary_md
    # figures 2.11–2.13: one landmark per position, EIHA's views as many as table 2.1's run 1
    lm = walk["landmarks"]
    assert len(lm["landmark_frames"]) == len(lm["landmark_positions_m"]) >= 2
    assert len(lm["eiha_frames"]) == walk["convex"]["tables"]["2.1"]["rows"][0]["n_features"]
    for name in (
        "2_11_landmarks",
        "2_12_landmark_views",
        "2_13_eiha_views",
        "2_14_online_landmarks",
        "2_14_online_views",
        "D_travels",
    ):
        png = res.figures[f"figure_{name}_walk01.png"]
        assert png.startswith(b"\x89PNG")


def test_places_chapter_gardens_point(places_quick, gardens_point):
    gp = places_quick.results["gardens_point"]
    assert "skipped" not in gp, gp.get("skipped")  # the data are there: the rows must run
    assert gp["root"] == str(gardens_point)
    assert gp["best"]["day_right→night_right"] > 0.6


def test_egomotion_chapter_quick():
    from cinav.report.egomotion_chapter import THESIS_TABLE_3_1, run_egomotion_chapter

    res = run_egomotion_chapter(seed=0, quick=True, data_dir=shared_data_dir())
    rows = {r["method"]: r for r in res.results["table_3_1"]}
    odo = rows["odometry"]
    assert odo["t_final"] == THESIS_TABLE_3_1["odometry"][2]  # the thesis's number beside ours
    # every row is a finite, non-negative error; the fused method tracks better than odometry
    for r in rows.values():
        assert 0 <= r["mean"] <= r["acc"] and r["final"] >= 0
    # the peers as the thesis ran them (full 3-D) carry its numbers; the planar ones do not
    besl3d, besl = (
        rows["Besl–McKay ICP, full 3-D (the thesis's)"],
        rows["Besl–McKay ICP, planar (cinav's)"],
    )
    assert besl3d["t_mean"] == THESIS_TABLE_3_1["besl"][0] and "t_mean" not in besl
    assert besl3d["mean"] != besl["mean"]
    # the thesis's claims, checked on the walk (quick: the main walk only)
    (claim,) = res.results["claims"]
    assert claim["walk"] == "125cw" and claim["frames"] == 50
    assert set(claim["claims"]) >= {"mean_ok", "final_ok", "below_peers", "corners_ok"}
    # the turn-increment experiment: larger increments leave less overlap at the corner
    turns = res.results["turn_increment"]
    assert [r["increment"] for r in turns] == [10.0, 17.0, 35.0]
    assert turns[0]["min_overlap"] > turns[-1]["min_overlap"]
    assert all(r["max_turn"] <= r["increment"] + 1e-6 for r in turns)
    fused = rows["cinav: point-to-plane + odometry (MAP)"]
    assert fused["mean"] < odo["mean"] and fused["final"] < odo["final"]
    times = {r["method"]: r for r in res.results["table_3_2"]}
    assert times["es (no kd-tree)"]["t100"] == 9564
    # speeds are measured by benchmarks/, not asserted here: only that each row was timed
    assert all(times[k]["ms100"] > 0 for k in ("es (no kd-tree)", "es (cinav's numba grid search)"))
    assert set(res.figures) >= {
        "figure_3_2_intensity_distance.png",
        "figure_3_3_3_4_cloud_filtering.png",
        "figure_3_5_3_6_som_neural_gas.png",
        "figure_3_8_es_median_mean.png",
        "figure_3_11_error_along_path.png",
        "es_error_vs_overlap.png",
        "es_error_vs_turn_increment.png",
    }
    # the failure mode of 3.3: one row per stride, larger strides take longer steps
    overlap = res.results["overlap"]
    assert [r["stride"] for r in overlap] == [1, 2, 3, 4, 5, 6]
    steps = [r["step_mm"] for r in overlap]
    assert steps == sorted(steps) and steps[0] > 50
    assert all(0 <= r["overlap"] <= 100 and 0 <= r["below_50"] <= 100 for r in overlap)
    assert all(png.startswith(b"\x89PNG") for png in res.figures.values())
    assert "Table 3.1" in res.summary_md and "Table 3.2" in res.summary_md
