"""cinav.geometry: hand-worked poses, round trips, and scipy as the quaternion reference."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cinav.errors import InputError
from cinav.geometry import (
    compose_relative,
    m_to_mm,
    matrices_m_to_mm,
    matrices_mm_to_m,
    matrix_to_planar,
    mm_to_m,
    planar_mm_deg_to_matrices,
    planar_path,
    planar_to_matrix,
    planar_to_matrix4,
    project_planar,
    quaternion_to_rotation,
    quaternion_to_yaw,
    relative_to_first,
    rotation_angle,
    rotation_to_quaternion,
    se3_to_tq,
    to_start_frame,
    tq_to_se3,
    yaw,
    yaw_to_quaternion,
)


def test_planar_to_matrix_by_hand():
    # (1, 2, 90°): x axis → +y, y axis → −x, origin at (1, 2)
    m = planar_to_matrix([1.0, 2.0, 90.0], degrees=True)
    np.testing.assert_allclose(m, [[0, -1, 1], [1, 0, 2], [0, 0, 1]], atol=1e-15)
    # the point (1, 0) of the body frame is at (1, 3) in the world
    np.testing.assert_allclose(m @ [1, 0, 1], [1, 3, 1], atol=1e-15)
    m4 = planar_to_matrix4([1.0, 2.0, np.pi / 2])
    np.testing.assert_allclose(
        m4, [[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-15
    )


def test_planar_round_trip_and_wrap():
    p = np.array([[0.5, -2.0, 179.0], [3.0, 4.0, -90.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(
        matrix_to_planar(planar_to_matrix(p, degrees=True), degrees=True), p, atol=1e-12
    )
    np.testing.assert_allclose(
        matrix_to_planar(planar_to_matrix4(p, degrees=True), degrees=True), p, atol=1e-12
    )
    # 270° comes back as -90° (θ in (-180°, 180°])
    assert matrix_to_planar(planar_to_matrix([0, 0, 270.0], degrees=True), degrees=True)[
        2
    ] == pytest.approx(-90.0)


def test_planar_mm_deg_to_matrices_units():
    M = planar_mm_deg_to_matrices([[1000.0, -500.0, 90.0]])
    assert M.shape == (1, 4, 4)
    np.testing.assert_allclose(M[0, :3, 3], [1.0, -0.5, 0.0])
    np.testing.assert_allclose(M[0, :2, :2], [[0, -1], [1, 0]], atol=1e-15)


def test_units():
    assert mm_to_m(1500.0) == 1.5 and m_to_mm(1.5) == 1500.0
    M = planar_to_matrix4([[1000.0, 2000.0, 0.3]])
    Mm = matrices_mm_to_m(M)
    np.testing.assert_allclose(Mm[0, :3, 3], [1.0, 2.0, 0.0])
    np.testing.assert_array_equal(Mm[0, :3, :3], M[0, :3, :3])  # rotation untouched
    np.testing.assert_allclose(matrices_m_to_mm(Mm), M)
    assert M[0, 0, 3] == 1000.0  # a copy, the input is left alone


def test_project_planar_drops_roll_pitch_z():
    M = np.eye(4)
    M[:3, :3] = Rotation.from_euler("xyz", [0.2, -0.1, 0.5]).as_matrix()
    M[:3, 3] = [1.0, 2.0, 3.0]
    P = project_planar(M)
    assert P[2, 3] == 0.0 and P[2, 2] == 1.0
    assert P[0, 3] == 1.0 and P[1, 3] == 2.0
    assert yaw(P) == pytest.approx(np.arctan2(M[1, 0], M[0, 0]))


def test_planar_path_unwraps_yaw():
    mats = planar_to_matrix4([[0, 0, 170.0], [10, 0, -170.0], [20, 0, -150.0]], degrees=True)
    p = planar_path(mats, degrees=True)
    np.testing.assert_allclose(p[:, 2], [170.0, 190.0, 210.0])
    np.testing.assert_allclose(p[:, :2], [[0, 0], [10, 0], [20, 0]])


def test_rotation_angle():
    assert rotation_angle(np.eye(4)) == 0.0
    R = planar_to_matrix4([0, 0, 30.0], degrees=True)
    assert rotation_angle(R) == pytest.approx(np.pi / 6)
    stack = planar_to_matrix4([[0, 0, 30.0], [0, 0, -120.0]], degrees=True)
    np.testing.assert_allclose(rotation_angle(stack), np.radians([30.0, 120.0]))


def test_to_start_frame_by_hand():
    # start at (1, 1) facing +y; a metre further along +y, then turned to face -x
    world = [[1.0, 1.0, np.pi / 2], [1.0, 2.0, np.pi]]
    np.testing.assert_allclose(to_start_frame(world), [[0, 0, 0], [1000, 0, 90]], atol=1e-9)
    # a point to the start's left (−x in the world) is +y in the start frame
    np.testing.assert_allclose(
        to_start_frame([[1, 1, np.pi / 2], [0, 1, np.pi / 2]])[1, :2], [0, 1000], atol=1e-9
    )
    with pytest.raises(InputError, match="world"):
        to_start_frame(np.zeros((0, 3)))


def test_to_start_frame_agrees_with_matrices():
    rng = np.random.default_rng(4)
    world = rng.uniform(-5, 5, (20, 3))
    start = to_start_frame(world)
    rel = relative_to_first(planar_to_matrix(world))
    np.testing.assert_allclose(start[:, :2] / 1000, rel[:, :2, 2], atol=1e-12)
    np.testing.assert_allclose(start[:, 2], np.degrees(world[:, 2] - world[0, 2]), atol=1e-12)


def test_relative_to_first():
    P = planar_to_matrix4([[1.0, 1.0, 0.5], [2.0, 0.0, 0.7]])
    R = relative_to_first(P)
    np.testing.assert_allclose(R[0], np.eye(4), atol=1e-15)
    np.testing.assert_allclose(P[0] @ R[1], P[1], atol=1e-12)


def test_compose_relative_body_and_world():
    # body frame: forward 1, turn left 90°, forward 1 → (1, 1) facing +y
    steps = [[1.0, 0.0, 90.0], [1.0, 0.0, 0.0]]
    np.testing.assert_allclose(
        compose_relative(steps, degrees=True, body=True),
        [[0, 0, 0], [1, 0, 90], [1, 1, 90]],
        atol=1e-12,
    )


def test_quaternion_by_hand_and_tum_order():
    # 90° about +z: q = (0, 0, sin 45°, cos 45°) in x y z w order
    q = rotation_to_quaternion(planar_to_matrix4([0, 0, 90.0], degrees=True)[:3, :3])
    np.testing.assert_allclose(q, [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(yaw_to_quaternion(np.pi / 2), q, atol=1e-12)
    assert quaternion_to_yaw(q) == pytest.approx(np.pi / 2)


def test_quaternions_match_scipy():
    R = Rotation.random(50, random_state=1)
    q = rotation_to_quaternion(R.as_matrix())
    ref = R.as_quat()  # scipy: x y z w too
    ref *= np.where(ref[:, 3:] < 0, -1.0, 1.0)
    np.testing.assert_allclose(q, ref, atol=1e-12)
    assert (q[:, 3] >= 0).all()
    np.testing.assert_allclose(quaternion_to_rotation(ref), R.as_matrix(), atol=1e-12)
    # not normalised: normalised first
    np.testing.assert_allclose(quaternion_to_rotation(3 * ref), R.as_matrix(), atol=1e-12)


def test_se3_tq_round_trip_and_nan_rows():
    M = np.tile(np.eye(4), (3, 1, 1))
    M[:, :3, :3] = Rotation.random(3, random_state=2).as_matrix()
    M[:, :3, 3] = [[1, 2, 3], [-1, 0, 0.5], [0, 0, 0]]
    t, q = se3_to_tq(M)
    np.testing.assert_allclose(tq_to_se3(t, q), M, atol=1e-12)
    q[1] = np.nan
    back = tq_to_se3(t, q)
    assert np.isnan(back[1]).all() and np.isfinite(back[[0, 2]]).all()
    with pytest.raises(InputError, match="4, 4"):
        se3_to_tq(np.eye(3)[None])
