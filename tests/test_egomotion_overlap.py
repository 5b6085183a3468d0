"""cinav.egomotion.overlap: steps, step errors and the overlap of consecutive frames."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.egomotion.overlap import frame_overlap, step_errors, true_steps
from cinav.errors import InputError


def test_true_steps_by_hand():
    # forward 100 mm, then turn 90° left on the spot, then forward 100 mm (now along +y)
    poses = [[0, 0, 0], [100, 0, 0], [100, 0, 90], [100, 100, 90]]
    np.testing.assert_allclose(true_steps(poses), [[100, 0, 0], [0, 0, 90], [100, 0, 0]], atol=1e-9)


def test_step_errors_by_hand():
    ref = [[0, 0, 0], [100, 0, 0], [200, 0, 0]]
    est = [[0, 0, 0], [100, 30, 10], [100, 30, 10]]  # second step: no motion at all
    trans, heading = step_errors(est, ref)
    np.testing.assert_allclose(trans, [30, 100], atol=1e-9)
    np.testing.assert_allclose(heading, [10, -0.0], atol=1e-9)
    with pytest.raises(InputError):
        step_errors(est[:2], ref)


def test_overlap_of_a_wall_seen_from_two_poses():
    rng = np.random.default_rng(0)
    # a wall 2 m ahead, 2 m wide (robot frame: x forward, y left, z up), densely sampled
    wall = np.column_stack(
        [np.full(4000, 2000.0), rng.uniform(-1000, 1000, 4000), rng.uniform(100, 1500, 4000)]
    )
    assert frame_overlap(wall, wall, (0, 0, 0)) == 1.0
    # the robot moved 1 m to the left: its own view spans the same local extent, which is
    # y ∈ [0, 2000] of the source frame, half of it outside the source's view
    target = np.column_stack(
        [np.full(4000, 2000.0), rng.uniform(-1000, 1000, 4000), rng.uniform(100, 1500, 4000)]
    )
    assert frame_overlap(wall, target, (0, 1000, 0)) == pytest.approx(0.5, abs=0.03)
    # turned 90° left on the spot: the wall is now beside the source's view, never seen
    assert frame_overlap(wall, target, (0, 0, 90)) == 0.0
    assert frame_overlap(wall[:0], target, (0, 0, 0)) == 0.0
