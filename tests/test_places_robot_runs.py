"""The on-robot experiments of 2.3.2 and the recognition area of C.4.1 (issue 17)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cinav.errors import ConfigError
from cinav.places.recognition_area import AREA_METHODS, area_poses, fit_ellipse, recognition_area
from cinav.places.robot_runs import (
    RobotExperimentConfig,
    _score,
    ground_truth,
    map_indices,
    simulate_robot_run,
)


@pytest.mark.parametrize(("path", "length", "positions"), [("straight", 6.0, 10), ("x", 13.2, 22)])
def test_lab_paths_have_the_thesis_lengths_speed_and_map_sizes(path, length, positions):
    cfg = RobotExperimentConfig(path=path)
    run = simulate_robot_run(path, 0, seed=0, config=cfg)
    steps = np.hypot(*np.diff(run.odometry[:, :2], axis=0).T)
    assert steps.sum() == pytest.approx(length, abs=0.1)  # up to the last frame
    driving = steps[steps > 1e-6]
    assert np.median(driving) == pytest.approx(0.25 / 3.0, rel=1e-6)  # 250 mm/s at 3 fps
    assert len(map_indices(run, cfg.spacing_m)) == positions  # 2.3.2: 10 and 22 positions
    dev = np.hypot(*(run.true_poses[:, :2] - run.odometry[:, :2]).T)
    assert 0.001 < dev.max() < 0.4  # the true path departs from the odometry, a little
    again = simulate_robot_run(path, 0, seed=0, config=cfg)
    np.testing.assert_array_equal(again.true_poses, run.true_poses)
    other = simulate_robot_run(path, 1, seed=0, config=cfg)
    assert not np.array_equal(other.true_poses[:10], run.true_poses[:10])


def test_ground_truth_tells_the_two_directions_apart():
    map_poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.pi], [0.6, 0.0, 0.0]])
    q = np.array([[0.05, 0.0, 0.1], [0.05, 0.0, 3.0], [0.5, 0.0, 0.0], [0.1, 0, -3.1]])
    assert ground_truth(q, map_poses).tolist() == [0, 1, 2, 1]


def test_outcomes_are_counted_as_the_thesis_counts_them():
    codes = np.array([0, 0, 1, -2, -1, -1, 2, 2])  # place index, −2 multiple, −1 none
    truth = np.array([0, 0, 2, 1, 1, 1, 2, 2])
    fr, thesis, stair = _score(codes, truth)
    assert fr == {"correct": 4 / 8, "wrong": 1 / 8, "multiple": 1 / 8, "none": 2 / 8}
    assert thesis == {"correct": 4 / 6, "wrong": 1 / 6, "multiple": 1 / 6}
    assert sum(thesis.values()) == pytest.approx(1.0)
    assert stair.tolist() == [1, 1, 2, 0, -1, -1, 3, 3]


def test_robot_config_checks():
    with pytest.raises(ConfigError):
        RobotExperimentConfig(path="circle")
    with pytest.raises(ConfigError):
        RobotExperimentConfig(tolerance=1.0)
    cfg = RobotExperimentConfig(path="x", runs=2)
    assert RobotExperimentConfig.from_dict(cfg.to_dict()) == cfg


def _symmetric_corridor():
    """A corridor mirror-symmetric about y = 0, the camera on the axis facing +x."""
    from cinav.simulate.building import Building
    from cinav.simulate.render import Lighting, Scene

    rng = np.random.default_rng(0)
    b = Building("mirror", ceiling_height_m=2.5)
    b.add_texture("side", np.kron(rng.uniform(0.2, 0.9, (5, 12)), np.ones((8, 8))), 3.0, 2.5)
    end = np.kron(rng.uniform(0.2, 0.9, (5, 6)), np.ones((8, 8)))
    b.add_texture("end", np.hstack([end, end[:, ::-1]]), 2.0, 2.5)
    b.add_texture("plain", np.full((4, 4), 0.5), 1.0, 1.0)
    b.wall((-1.0, 1.0), (8.0, 1.0), "side")
    b.wall((-1.0, -1.0), (8.0, -1.0), "side")
    b.wall((8.0, -1.0), (8.0, 1.0), "end")
    b.wall((-1.0, 1.0), (-1.0, -1.0), "plain")
    b.floor_zone(-1, -1, 8, 1, "plain")
    b.ceiling_zone(-1, -1, 8, 1, "plain")
    return Scene(b, lighting=Lighting(noise_sigma=0.0))


def test_recognition_area_of_a_symmetric_scene_is_symmetric():
    scene = _symmetric_corridor()
    res = recognition_area(np.array([[2.0, 0.0, 0.0]]), step_m=0.1, half_m=0.3,
                           grid_poses=1, tolerance=0.4, scene=scene)  # fmt: skip
    (area,) = res.areas
    for m in AREA_METHODS:
        assert area.radii[m]["left"] == area.radii[m]["right"], m
        np.testing.assert_array_equal(area.grid[m], area.grid[m][:, ::-1])
    assert area.along("tolerant") > 0  # recognised somewhere: not two empty areas
    e = fit_ellipse(res.offsets_m, area.grid["tolerant"])
    assert e is not None and abs(e["centre_across_m"]) < 1e-9


def test_fit_ellipse_of_a_drawn_ellipse():
    offs = np.arange(-25, 26) * 0.02
    A, C = np.meshgrid(offs, offs, indexing="ij")
    mask = (A / 0.4) ** 2 + (C / 0.15) ** 2 <= 1.0
    e = fit_ellipse(offs, mask)
    assert e["semi_major_m"] == pytest.approx(0.4, rel=0.05)
    assert e["semi_minor_m"] == pytest.approx(0.15, rel=0.08)
    assert abs(math.sin(e["angle_rad"])) < 1e-6  # along the optical axis
    assert fit_ellipse(offs, np.zeros_like(mask)) is None


def test_area_poses_are_varied_and_in_the_building():
    P = area_poses()
    assert P.shape == (20, 3)
    assert len({round(float(t), 2) for t in P[:, 2]}) >= 3  # several headings
    assert P[:, 1].min() < -30 and P[:, 1].max() > 0  # lab to hall 2
