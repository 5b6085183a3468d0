"""End to end on a seeded simulated nav walk: fusion beats odometry, a loop closure beats both."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from cinav import ConfigError
from cinav.egomotion.metrics import absolute_trajectory_error as ate
from cinav.navigation import NavigationConfig, relative, run_navigation
from cinav.simulate.nav_walk import NavWalkConfig, simulate_nav_travel


@pytest.fixture(scope="module")
def lap():
    # one lap of the lab at 0.5 m per frame: it ends where it started, so the loop can close
    return simulate_nav_travel(3, "loop", 0, config=NavWalkConfig(frame_spacing_m=0.5, laps=1))


def _truth(t):
    p = t.true_poses
    return np.column_stack([p[:, 0] / 1e3, p[:, 1] / 1e3, np.radians(p[:, 2])])


def test_fusion_and_slam_on_a_lap(lap, tmp_path):
    pytest.importorskip("gtsam", reason="the pose graph needs gtsam (cinav[navigation])")
    from cinav.navigation.mapping import navigation_map
    from cinav.places.map_file import PlaceMap

    truth = _truth(lap)
    # 0.5 m frames overlap less than the default 0.12 m: a looser inlier gate
    cfg = NavigationConfig(loop_min_gap=15, loop_every=1, loop_min_inliers=0.55)
    r = run_navigation(lap, cfg)
    a = {k: ate(getattr(r, k)[:, :2], truth[:, :2]) for k in ("odometry", "fused", "slam")}
    assert a["fused"] < 0.6 * a["odometry"]
    accepted = [lc for lc in r.loops if lc.accepted]
    assert accepted
    for lc in accepted:  # no false closure: the true relative pose is the verified one
        true_rel = relative(truth[lc.place_frame], truth[lc.frame])
        assert np.linalg.norm(lc.relative[:2] - true_rel[:2]) < 0.1
    assert a["slam"] < 0.7 * a["fused"]
    m = navigation_map(r)
    m.save(tmp_path / "map.npz")
    back = PlaceMap.load(tmp_path / "map.npz")
    np.testing.assert_array_equal(back.frame_index, r.place_frames)
    np.testing.assert_allclose(back.pose, r.slam[r.place_frames])
    np.testing.assert_allclose(back.pose_covariance, m.pose_covariance)
    assert back.edges.shape[0] >= len(r.place_frames) - 1


def test_registration_scale_multiplies_the_step_covariance(lap):
    """``registration_scale`` (fitted on held-out walks, benchmarks/nav_calibrate.py) scales
    each registration's covariance, Hessian and model error alike, and nothing else (without
    bias states the registrations' first guesses do not depend on the filter)."""
    cfg = NavigationConfig(slam=False, odo_bias=False)
    one = run_navigation(lap, replace(cfg, registration_scale=1.0))
    four = run_navigation(lap, replace(cfg, registration_scale=4.0))
    for a, b in zip(one.registrations[1:], four.registrations[1:], strict=True):
        np.testing.assert_allclose(b.covariance, 4.0 * a.covariance, rtol=1e-9, atol=1e-15)
        np.testing.assert_array_equal(a.step, b.step)
    assert NavigationConfig().registration_scale == 4.0
    with pytest.raises(ConfigError, match="registration_scale"):
        NavigationConfig(registration_scale=0.0)
