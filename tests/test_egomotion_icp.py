"""ICP peers (Besl–McKay, Zinsser, Jost) and Chow's dynamic GA on small simulated scenes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cinav.egomotion.genetic import chow_dynamic_ga
from cinav.egomotion.icp import (
    RegistrationResult,
    besl_mckay_icp,
    jost_icp,
    rigid_fit,
    zinsser_icp,
)
from cinav.egomotion.metrics import matrix_to_planar, planar_to_matrix
from cinav.errors import ConfigError, InputError

ICPS = [besl_mckay_icp, zinsser_icp, jost_icp]
TRUE_PLANAR = np.array([100.0, -30.0, 4.0])  # mm, mm, degrees


def _walls(rng, step=10.0, noise=5.0):
    """An L-shaped pair of walls (3 m and 2 m, mm) sampled every ``step`` mm with noise."""
    a = np.arange(0, 3000, step)
    b = np.arange(0, 2000, step)
    p = np.vstack([np.column_stack([a, np.zeros_like(a)]), np.column_stack([np.zeros_like(b), b])])
    return p + rng.normal(scale=noise, size=p.shape)


def _planar_pair(seed=0, outlier_share=0.0):
    rng = np.random.default_rng(seed)
    target = _walls(rng)
    T = planar_to_matrix(TRUE_PLANAR, degrees=True)
    Ti = np.linalg.inv(T)
    source = _walls(rng) @ Ti[:2, :2].T + Ti[:2, 2]
    if outlier_share:
        n_out = round(outlier_share * len(source) / (1 - outlier_share))
        out = np.column_stack([rng.uniform(-500, 3500, n_out), rng.uniform(-500, 2500, n_out)])
        source = np.vstack([source, out])
    return source, target


def _surface_pair(seed=1):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-1, 1, size=(1500, 2))
    z = 0.3 * np.sin(2 * xy[:, 0]) * np.cos(3 * xy[:, 1]) + 0.2 * xy[:, 0] ** 2
    target = np.column_stack([xy, z])
    R = Rotation.from_euler("xyz", [2.0, -3.0, 5.0], degrees=True).as_matrix()
    t = np.array([0.05, -0.03, 0.02])
    # source = T⁻¹ · target plus noise, so T takes source onto target
    source = (target - t) @ R + rng.normal(scale=0.002, size=target.shape)
    return source, target, R, t


@pytest.mark.parametrize("method", ICPS)
def test_planar_recovery_on_l_walls(method):
    source, target = _planar_pair()
    res = method(source, target, planar=True)
    assert isinstance(res, RegistrationResult)
    assert res.transform.shape == (3, 3)
    assert res.converged
    est = matrix_to_planar(res.transform, degrees=True)
    np.testing.assert_allclose(est[:2], TRUE_PLANAR[:2], atol=10.0)  # mm
    assert est[2] == pytest.approx(TRUE_PLANAR[2], abs=0.3)  # degrees
    assert res.mean_error < 15.0


@pytest.mark.parametrize("method", ICPS)
def test_3d_recovery_on_random_surface(method):
    source, target, R, t = _surface_pair()
    res = method(source, target)
    assert res.transform.shape == (4, 4)
    assert res.converged
    ang = np.rad2deg(Rotation.from_matrix(res.transform[:3, :3] @ R.T).magnitude())
    assert ang < 0.5
    np.testing.assert_allclose(res.transform[:3, 3], t, atol=0.01)


@pytest.mark.parametrize("method", ICPS)
def test_planar_option_on_3d_points_keeps_z_and_tilt(method):
    # vertical walls: the L sampled at three heights, the same in both clouds
    source2, target2 = _planar_pair(seed=3)
    levels = [0.0, 500.0, 1000.0]
    target = np.vstack([np.column_stack([target2, np.full(len(target2), z)]) for z in levels])
    source = np.vstack([np.column_stack([source2, np.full(len(source2), z)]) for z in levels])
    res = method(source, target, planar=True)
    assert res.transform.shape == (4, 4)
    np.testing.assert_allclose(res.transform[2], [0, 0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(res.transform[:3, 2], [0, 0, 1], atol=1e-12)
    est = matrix_to_planar(res.transform, degrees=True)
    np.testing.assert_allclose(est[:2], TRUE_PLANAR[:2], atol=10.0)
    assert est[2] == pytest.approx(TRUE_PLANAR[2], abs=0.3)


def test_zinsser_robust_to_outliers_where_besl_degrades():
    source, target = _planar_pair(seed=0, outlier_share=0.2)
    plain = matrix_to_planar(besl_mckay_icp(source, target, planar=True).transform, degrees=True)
    robust_res = zinsser_icp(source, target, planar=True)
    robust = matrix_to_planar(robust_res.transform, degrees=True)
    err_plain = np.linalg.norm(plain[:2] - TRUE_PLANAR[:2])
    err_robust = np.linalg.norm(robust[:2] - TRUE_PLANAR[:2])
    assert err_robust < 10.0
    assert abs(robust[2] - TRUE_PLANAR[2]) < 0.3
    assert err_plain > 5 * err_robust
    assert err_plain > 50.0
    # the rejection rule dropped at least the outliers
    assert robust_res.inlier_fraction < 0.85


def test_rigid_fit_exact_and_reflection_safe():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(10, 3))
    R = Rotation.from_euler("z", 170, degrees=True).as_matrix()
    Rf, tf = rigid_fit(x, x @ R.T + [1, 2, 3])
    np.testing.assert_allclose(Rf, R, atol=1e-10)
    np.testing.assert_allclose(tf, [1, 2, 3], atol=1e-10)
    # a mirrored copy still gives a proper rotation
    Rm, _ = rigid_fit(x, x * [1, 1, -1])
    assert np.linalg.det(Rm) == pytest.approx(1.0)


def test_initial_transform_and_apply():
    source, target = _planar_pair()
    init = planar_to_matrix(TRUE_PLANAR, degrees=True)
    res = besl_mckay_icp(source, target, planar=True, initial=init)
    assert res.iterations <= 10
    moved = res.apply(source)
    assert moved.shape == source.shape


def test_jost_counts_all_levels():
    source, target = _planar_pair()
    one = jost_icp(source, target, planar=True, levels=1)
    three = jost_icp(source, target, planar=True, levels=3)
    assert three.iterations >= one.iterations - 5
    assert three.converged


def test_bad_input_raises():
    with pytest.raises(InputError, match="point clouds"):
        besl_mckay_icp(np.zeros((5, 2)), np.zeros((5, 3)))
    with pytest.raises(InputError, match="at least 3"):
        zinsser_icp(np.zeros((2, 2)), np.zeros((5, 2)))
    with pytest.raises(ConfigError, match="max_iterations"):
        jost_icp(np.zeros((5, 2)), np.zeros((5, 2)), max_iterations=0)
    with pytest.raises(ConfigError):
        zinsser_icp(np.zeros((5, 2)), np.zeros((5, 2)), final_factor=5.0)
    with pytest.raises(InputError, match="initial"):
        besl_mckay_icp(np.zeros((5, 2)), np.zeros((5, 2)), initial=np.eye(4))


# --- Chow's dynamic genetic algorithm -------------------------------------------------------


def test_chow_recovers_planar_transform():
    source, target = _planar_pair()
    res = chow_dynamic_ga(source, target, planar=True, bounds=(300.0, 300.0, 10.0), random_state=0)
    est = matrix_to_planar(res.transform, degrees=True)
    np.testing.assert_allclose(est[:2], TRUE_PLANAR[:2], atol=15.0)
    assert est[2] == pytest.approx(TRUE_PLANAR[2], abs=0.5)


def test_chow_same_seed_same_result_and_seed_matters():
    source, target = _planar_pair()
    kw = dict(planar=True, bounds=(300.0, 300.0, 10.0), generations=15)
    a = chow_dynamic_ga(source, target, random_state=7, **kw)
    b = chow_dynamic_ga(source, target, random_state=np.random.default_rng(7), **kw)
    c = chow_dynamic_ga(source, target, random_state=8, **kw)
    np.testing.assert_array_equal(a.transform, b.transform)
    assert a.mean_error == b.mean_error
    assert not np.array_equal(a.transform, c.transform)


def test_chow_robust_to_outliers():
    source, target = _planar_pair(seed=0, outlier_share=0.2)
    res = chow_dynamic_ga(source, target, planar=True, bounds=(300.0, 300.0, 10.0), random_state=1)
    est = matrix_to_planar(res.transform, degrees=True)
    np.testing.assert_allclose(est[:2], TRUE_PLANAR[:2], atol=20.0)
    assert est[2] == pytest.approx(TRUE_PLANAR[2], abs=0.6)
