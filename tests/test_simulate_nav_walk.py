"""Joint nav walks (C.4.2): routes that revisit places, one geometry for both cameras, I/O."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.datasets.nav_walk import looks_like_nav_walk, read_nav_walk
from cinav.errors import CinavError, ConfigError, DatasetError
from cinav.simulate.nav_walk import (
    ROUTES,
    NavWalkConfig,
    building_rects,
    route_poses,
    simulate_nav_travel,
    simulate_nav_walk,
)


@pytest.mark.parametrize("route", ROUTES)
def test_routes_revisit_places(route):
    p = route_poses(route, NavWalkConfig(frame_spacing_m=0.3))
    half = len(p) // 2
    # some frame of the second half is within 0.3 m of a frame of the first half
    d = np.linalg.norm(p[half:, None, :2] - p[None, : half // 2 + 1, :2], axis=2)
    assert d.min() < 0.3
    steps = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    assert steps.max() <= 0.3 + 0.011  # the dense route is sampled every 1 cm
    assert np.abs(np.diff(p[:, 2])).max() <= np.radians(17.0 + 0.5)  # arcs sampled per 1 cm


def test_building_rects_keep_glass_specular():
    from cinav.simulate.building import floor3

    b = floor3()
    rects = building_rects(b)
    assert len(rects) == len(b.segments) + 2  # every segment, a floor and a ceiling
    glass = [r for r, s in zip(rects, b.segments, strict=False) if s.kind == "glass"]
    assert glass and all(r.specular and r.reflectivity == 0.05 for r in glass)


def test_tof_range_matches_the_plan():
    # loop starts at (4, 2) facing east; the lab's east wall is at x = 8: 4 m ahead
    t = simulate_nav_travel(3, "loop", 0, max_frames=1)
    c = t.cloud(0)
    ahead = (np.abs(c[:, 1]) < 100) & (c[:, 2] > 1000) & (c[:, 2] < 1500)
    assert abs(np.median(c[ahead, 0]) - 4000.0) < 30.0
    assert t.images.shape == (1, 242, 628) and t.images.std() > 5


def test_write_read_round_trip(tmp_path):
    out = simulate_nav_walk(tmp_path / "w", 3, "out-and-back", 1, max_frames=3)
    assert looks_like_nav_walk(out)
    walk = read_nav_walk(out)
    assert len(walk) == 3 and walk[1].image.shape == (242, 628)
    t = simulate_nav_travel(3, "out-and-back", 1, max_frames=3)
    np.testing.assert_allclose(walk.odometry, t.odometry, atol=1e-3)
    np.testing.assert_allclose(walk.true_poses, t.true_poses, atol=1e-3)
    np.testing.assert_array_equal(walk.image(2), t.images[2])
    np.testing.assert_allclose(walk.cloud(2), t.cloud(2), atol=1e-9)
    np.testing.assert_allclose(walk.start_pose_in_plan, t.world_poses[0])


def test_bad_arguments_and_targets_fail_before_work(tmp_path):
    with pytest.raises(ConfigError):
        NavWalkConfig(frame_spacing_m=0.0)
    with pytest.raises(CinavError, match="route"):
        simulate_nav_travel(3, "spiral")
    with pytest.raises(CinavError, match="floor"):
        simulate_nav_travel(2, "loop")
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    with pytest.raises(DatasetError, match="not a nav walk"):
        simulate_nav_walk(other, overwrite=True)
    with pytest.raises(DatasetError, match="already exists"):
        simulate_nav_walk(other)
