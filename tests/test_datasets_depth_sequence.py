"""Depth datasets as egomotion input: ToF walks (simulated) and 7-Scenes (real, optional)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.datasets.depth_sequence import as_depth_sequence, planar_to_matrices
from cinav.errors import ConfigError, DatasetError


@pytest.fixture(scope="module")
def tof_walk_dir(tmp_path_factory):
    from cinav.datasets.tof_walk import write_tof_walk
    from cinav.simulate.tof_walk import simulate_tof_travel

    t = simulate_tof_travel("125", "cw", 0, max_frames=6)
    folder = tmp_path_factory.mktemp("tof") / "walk"
    write_tof_walk(
        folder,
        amplitudes=t.amplitudes,
        distances=t.distances,
        x=t.x,
        y=t.y,
        z=t.z,
        odometry=t.odometry,
        true_poses=t.true_poses,
    )
    return folder, t


def test_tof_walk_gives_the_filtered_robot_clouds(tof_walk_dir):
    folder, t = tof_walk_dir
    seq = as_depth_sequence(folder, stride=2)
    assert len(seq) == 3 and seq.planar
    assert seq.frame_indices.tolist() == [0, 2, 4]
    np.testing.assert_allclose(seq.clouds[1], t.clouds_robot[2])
    # poses_true.txt keeps 0.1 mm and 0.01°
    np.testing.assert_allclose(
        seq.reference, planar_to_matrices(t.true_poses[[0, 2, 4]]), atol=2e-4
    )
    adaptive = as_depth_sequence(folder, reliability="adaptive")
    assert len(adaptive.clouds[0]) > 0


def test_planar_to_matrices():
    M = planar_to_matrices([[1000.0, -500.0, 90.0]])
    np.testing.assert_allclose(
        M[0], [[0, -1, 0, 1.0], [1, 0, 0, -0.5], [0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-12
    )


def test_bad_arguments(tof_walk_dir, tmp_path):
    folder, _ = tof_walk_dir
    with pytest.raises(ConfigError, match="grid"):
        as_depth_sequence(folder, grid="kinect")
    with pytest.raises(ConfigError, match="stride"):
        as_depth_sequence(folder, stride=0)
    with pytest.raises(DatasetError):
        as_depth_sequence(tmp_path)
    with pytest.raises(DatasetError, match="not a depth dataset"):
        as_depth_sequence(object())


def test_sevenscenes_on_the_sr3000_grid(sevenscenes_seq):
    seq = as_depth_sequence(sevenscenes_seq, grid="sr3000", stride=100)
    assert len(seq) == 7 and not seq.planar
    c = seq.clouds[0]
    assert 5000 < len(c) <= 176 * 144 and (c[:, 2] > 0).all()  # mm, in front of the camera
    native = as_depth_sequence(sevenscenes_seq, stride=350)
    assert len(native.clouds[0]) > 5 * len(c)
    assert seq.reference.shape == (7, 4, 4)
