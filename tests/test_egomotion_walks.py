"""Table 3.1's run driver: shared codebooks, 3-D peers, corners and the thesis's claims."""

from __future__ import annotations

import numpy as np
import pytest

from cinav._parallel import run_tasks
from cinav.egomotion.evaluate import evaluate_planar_walk
from cinav.egomotion.odometry import CodebookCache
from cinav.egomotion.overlap import corner_heading_errors, corner_spans
from cinav.egomotion.walks import WalkRun, evaluate_walk, merge_runs, thesis_claims
from cinav.errors import ConfigError


@pytest.fixture(scope="module")
def short_walk():
    from cinav.simulate.tof_walk import simulate_tof_travel

    return simulate_tof_travel("125", "cw", 0, max_frames=8, profile="thesis")


def test_shared_codebooks_give_the_same_paths_and_honest_times(short_walk):
    w = short_walk
    rows = ("es", "besl")
    shared = evaluate_planar_walk(w.clouds_robot, w.true_poses, w.odometry, rows, seed=3)
    alone = {
        r: evaluate_planar_walk(w.clouds_robot, w.true_poses, w.odometry, (r,), seed=3)[r]
        for r in rows
    }
    for r in rows:
        np.testing.assert_array_equal(shared[r]["poses"], alone[r]["poses"])
        # the second row reused the first one's codebooks, and still counts their fit time
        assert shared[r]["codebook_seconds"] > 0
        assert shared[r]["seconds"] >= shared[r]["codebook_seconds"]


def test_codebook_cache_refuses_another_sequence():
    cache = CodebookCache()
    a = np.arange(30.0).reshape(10, 3)
    code, _, reused = cache.get((0, "ng"), a, lambda: a[:2])
    assert not reused and len(cache) == 1
    code2, _, reused = cache.get((0, "ng"), a, lambda: a[:3])
    assert reused and code2 is code and cache.hits == 1
    with pytest.raises(ConfigError, match="one sequence"):
        cache.get((0, "ng"), a + 1.0, lambda: a[:2])


def test_three_d_peer_runs_end_to_end_on_a_short_walk():
    res = evaluate_walk(WalkRun("125", "cw", 0, ("besl", "besl-3d"), max_frames=8))
    planar, full = res["rows"]["besl"], res["rows"]["besl-3d"]
    assert full["poses"].shape == (8, 3) and np.all(np.isfinite(full["poses"]))
    assert 0 <= full["mean_error_m"] < 1.0  # metres over 8 frames (< 1 m of travel)
    # a 6-DoF registration of 3-D codebooks, not the planar one
    assert not np.array_equal(full["poses"], planar["poses"])
    assert res["frames"] == 8 and res["true"].shape == (8, 3)


def test_walk_run_checks_its_rows():
    with pytest.raises(ConfigError, match="rows"):
        WalkRun("125", "cw", 0, ("nonsense",))
    with pytest.raises(ConfigError, match="seed"):
        WalkRun("125", "cw", -1)


def _corner_path(heading_offset: float = 0.0) -> np.ndarray:
    """10 straight steps east, a 90° right turn in 6 steps, 10 steps south."""
    th = [0.0] * 11 + [-15.0 * k for k in range(1, 7)] + [-90.0] * 10
    th = np.array(th)
    x = np.cumsum(100 * np.cos(np.radians(th)))
    y = np.cumsum(100 * np.sin(np.radians(th)))
    est_th = th + np.where(np.arange(len(th)) > 11, heading_offset, 0.0)
    return np.column_stack([x, y, th]), np.column_stack([x, y, est_th])


def test_corner_heading_errors_by_hand():
    true, est = _corner_path(heading_offset=-12.0)
    assert corner_spans(true) == [(10, 15)]
    (c,) = corner_heading_errors(est, true)
    assert (c["first"], c["last"], c["frame"]) == (10, 15, 18)
    assert c["true_turn"] == pytest.approx(-90.0)
    assert c["turn_error"] == pytest.approx(-12.0)
    assert c["heading_error"] == pytest.approx(-12.0)
    (exact,) = corner_heading_errors(true, true)
    assert exact["heading_error"] == 0.0


def _row(mean: float, final: float, corners: list[float] = (), turns: list[float] = ()) -> dict:
    turns = list(turns) or list(corners)
    return {
        "mean_error_m": mean,
        "final_error_m": final,
        "corners": [
            {"heading_error": c, "turn_error": t} for c, t in zip(corners, turns, strict=True)
        ],
    }


def test_thesis_claims_by_hand():
    rows = {"odometry": _row(2.0, 4.0), "es": _row(2.8, 3.0, [4.0, -9.0], [4.0, -13.0])}
    rows |= {f"{p}-3d": _row(3.0 + k, 5.0) for k, p in enumerate(("besl", "zinsser", "jost"))}
    rows["chow-3d"] = _row(2.5, 5.0)
    c = thesis_claims({"rows": rows})
    assert c["mean_ratio"] == pytest.approx(1.4) and c["mean_ok"]
    assert c["final_ratio"] == pytest.approx(0.75) and c["final_ok"]
    assert c["best_peer"] == "chow-3d" and c["below_peers"] is False
    assert c["worst_corner_deg"] == 9.0 and c["corners_ok"]
    assert c["worst_turn_deg"] == 13.0 and c["turns_ok"] is False
    late = _row(2.8, 3.0, [2.0, 30.0, 31.0], [2.0, 28.0, 1.0])  # one misread corner
    c = thesis_claims({"rows": rows | {"es": late}})
    assert c["corners_ok"] is False and c["worst_turn_deg"] == 28.0
    with pytest.raises(ConfigError):
        thesis_claims({"rows": {"odometry": _row(1, 1)}})


def test_merge_runs_joins_rows_of_one_walk():
    a = {"walk": "125cw", "seed": 0, "frames": 3, "rows": {"odometry": 1, "es": 2}}
    b = {"walk": "125cw", "seed": 0, "frames": 3, "rows": {"odometry": 1, "besl-3d": 3}}
    c = {"walk": "126zz", "seed": 0, "frames": 4, "rows": {"odometry": 5}}
    m = merge_runs([a, b, c])
    assert list(m) == ["125cw/0", "126zz/0"]
    assert set(m["125cw/0"]["rows"]) == {"odometry", "es", "besl-3d"}
    assert a["rows"] == {"odometry": 1, "es": 2}  # the inputs are not changed


def test_run_tasks_keeps_the_order_in_processes_or_not():
    tasks = [(pow, (2, k)) for k in range(5)]
    assert run_tasks(tasks, workers=1) == [1, 2, 4, 8, 16]
    assert run_tasks(tasks, workers=2, order=[4, 3, 2, 1, 0]) == [1, 2, 4, 8, 16]
    with pytest.raises(ConfigError, match="order"):
        run_tasks(tasks, workers=2, order=[0, 0, 1, 2, 3])
