"""The Algorithm 3.1 pipeline end to end on a short simulated ToF walk (first straight metre)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav import ConfigError
from cinav.egomotion.pipeline import EgomotionConfig, run_egomotion
from cinav.simulate.tof_walk import simulate_tof_travel


@pytest.fixture(scope="module")
def walk():
    t = simulate_tof_travel("125", "cw", 0, max_frames=8)
    frames = [(t.amplitudes[i], t.distances[i], t.x[i], t.y[i], t.z[i]) for i in range(8)]
    return t, frames


@pytest.mark.parametrize("method", ["besl", "es"])
def test_forward_motion_is_tracked(walk, method):
    truth, frames = walk
    r = run_egomotion(frames, EgomotionConfig(method=method, codebook=200))
    assert r.poses.shape == (8, 3) and np.isfinite(r.poses).all()
    assert not r.degenerate.any()
    np.testing.assert_array_equal(r.poses[0], [0.0, 0.0, 0.0])
    # the robot drives ~0.8 m straight ahead: the estimate must move forward by about that
    # (a wrong composition convention would move it backwards), with bounded lateral drift
    true_x = truth.true_poses[-1, 0]
    assert 0.75 * true_x < r.poses[-1, 0] < 1.25 * true_x, r.poses[-1]
    assert abs(r.poses[-1, 1] - truth.true_poses[-1, 1]) < 0.25 * true_x


def test_degenerate_frames_do_not_break_the_run(walk):
    _, frames = walk
    empty = tuple(np.zeros_like(a) for a in frames[0])
    r = run_egomotion([frames[0], empty, frames[1]], EgomotionConfig(method="besl"))
    assert r.degenerate.tolist() == [False, True, False]
    assert np.isfinite(r.poses).all()
    with pytest.raises(ConfigError, match="method"):
        EgomotionConfig(method="slam")
