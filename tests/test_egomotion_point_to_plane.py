"""Point-to-plane refinement: known transforms recovered, degeneracy measured, priors used."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cinav.egomotion.point_to_plane import (
    PointToPlaneConfig,
    estimate_normals,
    grid_normals,
    point_to_plane_icp,
    voxel_downsample,
)
from cinav.errors import ConfigError, InputError


def _room(rng, n=4000, noise=2.0, floor=False):
    """Points (mm) on three walls and a pillar (robot frame, z up), and a floor if asked."""
    k = n // 4
    wall_x = np.column_stack(
        [np.full(k, 3000.0), rng.uniform(-2000, 2000, k), rng.uniform(0, 2000, k)]
    )
    wall_y = np.column_stack([rng.uniform(0, 3000, k), np.full(k, 1500.0), rng.uniform(0, 2000, k)])
    wall_y2 = np.column_stack(
        [rng.uniform(0, 3000, k), np.full(k, -1800.0), rng.uniform(0, 2000, k)]
    )
    a = rng.uniform(0, 2 * np.pi, k)
    pillar = np.column_stack(
        [1500 + 150 * np.cos(a), 200 + 150 * np.sin(a), rng.uniform(0, 2000, k)]
    )
    parts = [wall_x, wall_y, wall_y2, pillar]
    if floor:  # walls alone leave the height unobservable
        parts.append(
            np.column_stack([rng.uniform(0, 3000, k), rng.uniform(-1800, 1500, k), np.zeros(k)])
        )
    p = np.concatenate(parts)
    return p + rng.normal(0, noise, p.shape)


def _planar(dx, dy, dth):
    M = np.eye(4)
    c, s = np.cos(dth), np.sin(dth)
    M[:2, :2] = [[c, -s], [s, c]]
    M[:2, 3] = dx, dy
    return M


def _prep(points):
    v = voxel_downsample(points, 40.0)
    n, _ = estimate_normals(v, 15)
    return v, n


def test_voxel_downsample_averages_each_voxel():
    p = np.array([[1.0, 1.0, 1.0], [3.0, 3.0, 3.0], [11.0, 1.0, 1.0]])
    out = voxel_downsample(p, 10.0)
    assert sorted(map(tuple, out.tolist())) == [(2.0, 2.0, 2.0), (11.0, 1.0, 1.0)]
    with pytest.raises(ConfigError, match="voxel"):
        voxel_downsample(p, 0.0)


def test_normals_of_a_plane_point_along_its_axis():
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(0, 1, 500), rng.uniform(0, 1, 500), np.zeros(500)])
    n, planarity = estimate_normals(p, 10)
    assert np.allclose(np.abs(n[:, 2]), 1.0, atol=1e-6)
    assert planarity.min() > 0.99


def test_grid_normals_of_a_tilted_plane():
    v, u = np.mgrid[0:20, 0:30].astype(float)
    pts = np.stack([u, v, 0.5 * u + 10.0], axis=-1)  # z = 0.5 x + 10
    n = grid_normals(pts, np.ones((20, 30), bool), max_jump=10.0)
    expect = np.array([-0.5, 0.0, 1.0]) / np.linalg.norm([-0.5, 0.0, 1.0])
    inner = n[1:-1, 1:-1].reshape(-1, 3)
    assert np.allclose(np.abs(inner @ expect), 1.0, atol=1e-9)
    assert np.isnan(n[0]).all()  # no central difference on the border


@pytest.mark.parametrize("planar", [True, False])
def test_recovers_a_known_motion(planar):
    rng = np.random.default_rng(1)
    target = _room(rng, floor=not planar)
    if planar:
        T = _planar(60.0, -35.0, np.radians(2.0))
    else:
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", [1.0, -1.5, 2.0], degrees=True).as_matrix()
        T[:3, 3] = [40.0, -25.0, 15.0]
    # source = target seen from the moved frame: source = T⁻¹ · target
    Ti = np.linalg.inv(T)
    source = _room(rng, floor=not planar) @ Ti[:3, :3].T + Ti[:3, 3]
    v, n = _prep(target)
    src = voxel_downsample(source, 40.0)
    r = point_to_plane_icp(src, v, n, planar=planar)
    err = np.linalg.inv(T) @ r.transform
    assert np.linalg.norm(err[:3, 3]) < 3.0, r.transform
    assert np.degrees(np.arccos(np.clip((np.trace(err[:3, :3]) - 1) / 2, -1, 1))) < 0.1
    # voxel centroids of two independent samples lie up to ~28 mm apart, beyond the final
    # 25 mm gate, so a fraction of the pairs is always left out
    assert r.inlier_fraction > 0.25 and r.observability > 0.05


def test_single_wall_is_unobservable_and_the_prior_fills_the_gap():
    rng = np.random.default_rng(2)
    k = 3000
    wall = np.column_stack([rng.uniform(0, 4000, k), np.full(k, 1200.0), rng.uniform(0, 2000, k)])
    T = _planar(100.0, 30.0, 0.0)  # forward along the wall (unobservable) and towards it
    Ti = np.linalg.inv(T)
    v, n = _prep(wall)
    src = voxel_downsample(wall @ Ti[:3, :3].T + Ti[:3, 3], 40.0)
    free = point_to_plane_icp(src, v, n, planar=True)
    assert free.observability < 1e-3
    assert abs(free.transform[1, 3] - 30.0) < 3.0  # the distance to the wall is measured
    prior = _planar(95.0, 0.0, 0.0)  # odometry: forward 95 mm, no lateral motion
    info = np.diag([1 / 5.0**2, 1 / 5.0**2, 1 / np.radians(0.5) ** 2])
    fused = point_to_plane_icp(src, v, n, planar=True, prior=prior, prior_information=info)
    assert abs(fused.transform[0, 3] - 95.0) < 5.0  # along the wall: the prior
    assert abs(fused.transform[1, 3] - 30.0) < 3.0  # across: the measurement wins


def test_bad_inputs_raise():
    with pytest.raises(InputError, match="target_normals"):
        point_to_plane_icp(np.zeros((10, 3)), np.zeros((10, 3)), np.zeros((9, 3)))
    with pytest.raises(ConfigError, match="kernel"):
        PointToPlaneConfig(kernel="cauchy")
    r = point_to_plane_icp(np.zeros((3, 3)), np.ones((3, 3)), np.ones((3, 3)))
    assert not r.converged and np.array_equal(r.transform, np.eye(4))
