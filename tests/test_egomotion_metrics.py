"""Trajectory metrics (cinav.egomotion.metrics) against hand-computed trajectories."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cinav.egomotion.metrics import (
    absolute_trajectory_error,
    align_rigid,
    compose_relative,
    matrix_to_planar,
    planar_to_matrix,
    planar_to_matrix4,
    position_errors,
    relative_pose_error,
    trajectory_errors,
)
from cinav.errors import InputError


def _line(n=5):
    return np.column_stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)])


def test_constant_offset_line_table_errors_and_ate():
    ref = _line(5)
    est = ref + np.array([0.3, 0.4, 0.0])  # 0.5 m off at every frame
    e = trajectory_errors(est, ref)
    assert e["mean_error_m"] == pytest.approx(0.5)
    assert e["accumulated_error_m"] == pytest.approx(2.5)
    assert e["final_error_m"] == pytest.approx(0.5)
    # a pure translation offset is removed by the rigid alignment ...
    assert e["ate_rmse_m"] == pytest.approx(0.0, abs=1e-12)
    # ... but not without it
    assert trajectory_errors(est, ref, align="none")["ate_rmse_m"] == pytest.approx(0.5)
    # relative motion is identical
    assert e["rpe_trans_m"] == pytest.approx(0.0, abs=1e-12)
    assert e["rpe_rot_deg"] == pytest.approx(0.0, abs=1e-6)
    assert e["n_frames"] == 5


def test_growing_error_accumulates():
    ref = _line(4)
    est = ref.copy()
    est[:, 1] = [0.0, 1.0, 2.0, 3.0]
    e = trajectory_errors(est, ref, align="none")
    assert e["accumulated_error_m"] == pytest.approx(6.0)
    assert e["mean_error_m"] == pytest.approx(1.5)
    assert e["final_error_m"] == pytest.approx(3.0)


def test_table_3_1_ratio_reading():
    # accumulated / mean = number of frames, as every row of table 3.1 gives 269
    rng = np.random.default_rng(0)
    ref = rng.normal(size=(269, 3))
    est = ref + rng.normal(scale=0.1, size=ref.shape)
    e = trajectory_errors(est, ref)
    assert e["accumulated_error_m"] / e["mean_error_m"] == pytest.approx(269)


def test_rotated_copy_alignment_removes_it():
    rng = np.random.default_rng(1)
    ref = np.column_stack([rng.normal(size=(20, 2)), np.zeros(20)])
    ang = np.deg2rad(30)
    R = planar_to_matrix([2.0, -1.0, ang])
    xy = ref[:, :2] @ R[:2, :2].T + R[:2, 2]
    est = np.column_stack([xy, np.zeros(20)])
    assert absolute_trajectory_error(est, ref) == pytest.approx(0.0, abs=1e-10)
    assert absolute_trajectory_error(est, ref, align="none") > 1.0
    Rf, _, s = align_rigid(est[:, :2], ref[:, :2])
    assert s == 1.0
    np.testing.assert_allclose(Rf, R[:2, :2].T, atol=1e-10)


def test_scale_alignment():
    rng = np.random.default_rng(2)
    ref = rng.normal(size=(15, 3))
    est = 2.0 * ref + 1.0
    assert absolute_trajectory_error(est, ref, align="rigid") > 0.1
    assert absolute_trajectory_error(est, ref, align="scale") == pytest.approx(0.0, abs=1e-10)
    _, _, s = align_rigid(est, ref, with_scale=True)
    assert s == pytest.approx(0.5)


def test_rpe_of_known_per_step_error():
    # reference moves 1 m per step; the estimate moves 1.1 m per step and turns 2° per step
    n = 6
    ref_steps = np.tile([1.0, 0.0, 0.0], (n - 1, 1))
    est_steps = np.tile([1.1, 0.0, np.deg2rad(2.0)], (n - 1, 1))
    ref = compose_relative(ref_steps, body=True)
    est = compose_relative(est_steps, body=True)
    e = trajectory_errors(est, ref, delta=1)
    assert e["rpe_trans_m"] == pytest.approx(0.1, abs=1e-9)
    assert e["rpe_rot_deg"] == pytest.approx(2.0, abs=1e-6)
    # delta = 2: error over two steps, E = (2 m)^-1 ∘ (two est steps)
    two = planar_to_matrix4(est_steps[0]) @ planar_to_matrix4(est_steps[0])
    expected = np.linalg.norm(two[:3, 3] - [2.0, 0, 0])
    t2, r2 = relative_pose_error(planar_to_matrix4(est), planar_to_matrix4(ref), delta=2)
    assert t2 == pytest.approx(expected, abs=1e-9)
    assert r2 == pytest.approx(4.0, abs=1e-6)
    assert np.isnan(relative_pose_error(planar_to_matrix4(est), planar_to_matrix4(ref), delta=n)[0])


def test_compose_relative_world_vs_body():
    steps = [[1.0, 0.0, 90.0], [1.0, 0.0, 0.0]]
    body = compose_relative(steps, degrees=True, body=True)
    np.testing.assert_allclose(body, [[0, 0, 0], [1, 0, 90], [1, 1, 90]], atol=1e-12)
    # world frame: P_2 = T_2 T_1 P_0 — the second step translates in world x
    world = compose_relative(steps, degrees=True)
    np.testing.assert_allclose(world, [[0, 0, 0], [1, 0, 90], [2, 0, 90]], atol=1e-12)
    # matrices in, matrices out
    m = compose_relative(planar_to_matrix(steps, degrees=True))
    np.testing.assert_allclose(matrix_to_planar(m, degrees=True), world, atol=1e-12)
    # θ accumulates past 180°
    turn = compose_relative([[0, 0, 100.0]] * 3, degrees=True)
    assert turn[-1, 2] == pytest.approx(300.0)


def test_compose_with_initial_pose():
    out = compose_relative([[1.0, 0.0, 0.0]], initial=[5.0, 5.0, np.pi / 2], body=True)
    np.testing.assert_allclose(out[-1], [5.0, 6.0, np.pi / 2], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-100, 100),
    y=st.floats(-100, 100),
    th=st.floats(-179.0, 179.0),
)
def test_planar_matrix_round_trip(x, y, th):
    p = np.array([x, y, th])
    back = matrix_to_planar(planar_to_matrix(p, degrees=True), degrees=True)
    np.testing.assert_allclose(back, p, atol=1e-9)
    back4 = matrix_to_planar(planar_to_matrix4(p, degrees=True), degrees=True)
    np.testing.assert_allclose(back4, p, atol=1e-9)


def test_position_errors_and_input_checks():
    np.testing.assert_allclose(position_errors([[0, 0], [3, 4]], [[0, 0], [0, 0]]), [0, 5])
    with pytest.raises(InputError, match="same number of poses"):
        trajectory_errors(_line(3), _line(4))
    with pytest.raises(InputError, match="shape"):
        planar_to_matrix([1.0, 2.0])
    with pytest.raises(InputError, match="delta"):
        relative_pose_error(planar_to_matrix4(_line(3)), planar_to_matrix4(_line(3)), delta=0)
    with pytest.raises(InputError, match="align"):
        absolute_trajectory_error(_line(3), _line(3), align="affine")
    with pytest.raises(InputError, match="finite"):
        trajectory_errors([[0, 0, np.nan]], [[0, 0, 0]])
