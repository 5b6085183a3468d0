"""Tests of TUM trajectory I/O and planar conversions (cinav.io.trajectory)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cinav.errors import DatasetError
from cinav.io.trajectory import (
    planar_to_tum,
    quaternion_to_rotation,
    read_tum_trajectory,
    rotation_to_quaternion,
    tum_to_planar,
    write_tum_trajectory,
)


def test_round_trip_file(tmp_path):
    tr = planar_to_tum([[0, 0, 0], [1000, 500, 90], [2000, -250, 179]], timestamps=[0.5, 1, 2])
    p = write_tum_trajectory(
        tmp_path / "t.txt", tr.timestamps, tr.positions, tr.quaternions, header="test trajectory"
    )
    text = p.read_text()
    assert text.startswith("# test trajectory\n")
    assert text.splitlines()[2] == (
        "1.000000 1.000000000 0.500000000 0.000000000"
        " 0.000000000 0.000000000 0.707106781 0.707106781"
    )
    back = read_tum_trajectory(p)
    np.testing.assert_allclose(back.timestamps, [0.5, 1, 2])
    np.testing.assert_allclose(back.positions, tr.positions, atol=1e-9)
    np.testing.assert_allclose(back.quaternions, tr.quaternions, atol=1e-9)
    np.testing.assert_allclose(
        tum_to_planar(back), [[0, 0, 0], [1000, 500, 90], [2000, -250, 179]], atol=1e-5
    )


def test_unwrapped_theta():
    poses = np.column_stack([np.zeros(5), np.zeros(5), [0, 100, 200, 300, 400]])
    np.testing.assert_allclose(tum_to_planar(planar_to_tum(poses)), poses, atol=1e-9)


def test_errors_name_file_and_line(tmp_path):
    p = tmp_path / "t.txt"
    p.write_text("# c\n0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n")
    with pytest.raises(
        DatasetError, match=r"t\.txt, line 3: TUM trajectory files must have 8 entries per row"
    ):
        read_tum_trajectory(p)
    p.write_text("0 0 0 0 0 0 0 x\n")
    with pytest.raises(DatasetError, match="line 1: not numbers"):
        read_tum_trajectory(p)
    p.write_text("0 0 0 0 0 0 0 0\n")
    with pytest.raises(DatasetError, match="zero quaternion"):
        read_tum_trajectory(p)
    with pytest.raises(DatasetError, match="no such file"):
        read_tum_trajectory(tmp_path / "missing.txt")


def test_quaternion_normalised_on_read(tmp_path):
    p = tmp_path / "t.txt"
    p.write_text("0 1 2 3 0 0 0 2\n")
    np.testing.assert_allclose(read_tum_trajectory(p).quaternions, [[0, 0, 0, 1]])


@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1))
def test_rotation_quaternion_round_trip(v):
    q = np.asarray(v) / np.linalg.norm(v)
    q = q if q[3] >= 0 else -q
    R = quaternion_to_rotation(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)
    q2 = rotation_to_quaternion(R)
    # q and -q are the same rotation; when qw≈0 the sign choice is arbitrary
    assert min(np.abs(q2 - q).max(), np.abs(q2 + q).max()) < 1e-7


def test_rotation_about_z_matches_planar():
    R = quaternion_to_rotation(planar_to_tum([[0, 0, 30]]).quaternions[0])
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    np.testing.assert_allclose(R, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
