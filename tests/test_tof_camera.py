"""cinav.tof: SR-3000 model, mount and reliability filter against hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cinav.simulate.rooms import Rect, Room, cast
from cinav.tof import (
    AMBIGUITY_RANGE_M,
    MOUNT_ROTATION,
    SR3000,
    Mount,
    distance_sigma_mm,
    measure,
    pixel_rays,
    reliability_mask,
)

SHAPE = (144, 176)


def _wall_scene(dist_m: float, refl: float = 0.8):
    """A large wall z = dist_m in front of a camera at the origin (raw camera frame)."""
    wall = Rect((-50, -50, dist_m), (100, 0, 0), (0, 100, 0), refl)
    room = Room("wall", 100, 100, 100, [wall], [])
    rays = pixel_rays()
    return cast(np.zeros(3), rays, room.table(), backend="numpy"), rays


def test_rays_span_the_field_of_view():
    rays = pixel_rays()
    assert rays.shape == (*SHAPE, 3)
    # edge pixel centres lie half a pixel inside the FOV
    half = math.degrees(math.atan(rays[72, -1, 0] / rays[72, -1, 2]))
    assert 23.5 < half < 23.75
    half_v = math.degrees(math.atan(rays[-1, 88, 1] / rays[-1, 88, 2]))
    assert 19.6 < half_v < 19.8


def test_single_wall_range_amplitude_and_wrap():
    hit, rays = _wall_scene(2.0)
    cosz = rays[..., 2]
    np.testing.assert_allclose(hit.range, 2.0 / cosz, rtol=1e-12)
    np.testing.assert_allclose(hit.cos, cosz, rtol=1e-12)
    cam = SR3000()
    f = measure(hit.range, hit.cos, hit.reflectivity, None, camera=cam, noise=False)
    np.testing.assert_array_equal(f.distance, np.rint(2000 / cosz).astype(np.uint16))
    expect_amp = cam.amplitude_at_1m * 0.8 * cosz / (2.0 / cosz) ** 2
    np.testing.assert_allclose(f.amplitude, expect_amp, atol=0.51)
    np.testing.assert_allclose(f.z, 2000, atol=1.0)  # a plane at z = 2 m
    # amplitude ∝ 1/r²: the centre at 1 m is 4× the centre at 2 m
    hit1, _ = _wall_scene(1.0)
    f1 = measure(hit1.range, hit1.cos, hit1.reflectivity, None, camera=cam, noise=False)
    assert f1.amplitude[72, 88] / f.amplitude[72, 88] == pytest.approx(4.0, rel=1e-3)
    # beyond the ambiguity range: a wall at 9 m reads 9 − 7.49 ≈ 1.5 m
    hit9, _ = _wall_scene(9.0)
    f9 = measure(hit9.range, hit9.cos, hit9.reflectivity, None, camera=cam, noise=False)
    assert AMBIGUITY_RANGE_M == pytest.approx(7.4948, abs=1e-4)
    c = hit9.range[72, 88]
    assert f9.distance[72, 88] == round((c - AMBIGUITY_RANGE_M) * 1000)
    assert 1490 < f9.distance[72, 88] < 1520


def test_exposure_scales_amplitude():
    hit, _ = _wall_scene(3.0)
    a = measure(hit.range, hit.cos, hit.reflectivity, None, noise=False).amplitude
    b = measure(
        hit.range, hit.cos, hit.reflectivity, None, noise=False,
        camera=SR3000(exposure_s=1 / 400),
    ).amplitude  # fmt: skip
    assert b[72, 88] == pytest.approx(a[72, 88] / 2, abs=1)


@pytest.mark.parametrize(("r", "sigma"), [(1.0, 6.0), (2.0, 13.0), (3.0, 22.0)])
def test_noise_matches_table_c1(r, sigma):
    rng = np.random.default_rng(1)
    cam = SR3000(mixed_probability=0.0, outlier_fraction=0.0)
    ranges = np.full(SHAPE, r)
    f = measure(ranges, np.ones(SHAPE), np.ones(SHAPE), rng, camera=cam)
    d = f.distance.astype(float)
    assert d.mean() == pytest.approx(r * 1000, abs=0.5)
    assert d.std() == pytest.approx(sigma, rel=0.05)  # 25 344 samples: ±1 % typical
    # a darker target is noisier
    g = measure(ranges, np.ones(SHAPE), np.full(SHAPE, 0.25), rng, camera=cam)
    assert g.distance.astype(float).std() == pytest.approx(2 * sigma, rel=0.05)


def test_sigma_extrapolates_beyond_the_table():
    assert distance_sigma_mm(4.0) == pytest.approx(31.0)
    assert distance_sigma_mm(0.3) == pytest.approx(2.5)


def test_mixed_pixels_appear_only_at_depth_edges():
    r = np.full(SHAPE, 2.0)
    r[:, 88:] = 4.0
    cam = SR3000(mixed_probability=1.0, outlier_fraction=0.0)
    f = measure(r, np.ones(SHAPE), np.ones(SHAPE), np.random.default_rng(0), camera=cam)
    d = f.distance.astype(float)
    between = (d > 2200) & (d < 3700)
    assert between[:, 87:89].mean() > 0.6  # uniform blend weight: 0.75 expected
    assert not between[:, :86].any() and not between[:, 90:].any()


def test_mount_transform_hand_computed():
    m = Mount(forward_m=0.1, right_m=0.15, height_m=0.35)
    # a point 2 m along the optical axis is 2 m ahead of the camera
    np.testing.assert_allclose(m.camera_to_robot([0, 0, 2.0]), [2.1, -0.15, 0.35])
    # raw x points down, raw y points left (camera lying on its side, 90° CW)
    np.testing.assert_allclose(m.camera_to_robot([1.0, 0, 0]), [0.1, -0.15, -0.65])
    np.testing.assert_allclose(m.camera_to_robot([0, 1.0, 0]), [0.1, 0.85, 0.35])
    p = np.array([[0.3, -0.2, 1.7], [1, 2, 3]])
    np.testing.assert_allclose(m.robot_to_camera(m.camera_to_robot(p)), p, atol=1e-12)
    np.testing.assert_allclose(m.camera_to_robot([0, 0, 2000.0], unit=1e-3), [2100, -150, 350])
    assert np.linalg.det(MOUNT_ROTATION) == pytest.approx(1.0)
    # robot at (1, 2) facing north (θ = 90°): the camera sits 0.1 north, 0.15 east
    R, t = m.camera_pose([1.0, 2.0, math.pi / 2])
    np.testing.assert_allclose(t, [1.15, 2.1, 0.35], atol=1e-12)
    np.testing.assert_allclose(R @ [0, 0, 1.0], [0, 1, 0], atol=1e-12)  # looks north
    np.testing.assert_allclose(R @ [1.0, 0, 0], [0, 0, -1], atol=1e-12)


def test_reliability_removes_wrapped_and_dim_points():
    hit, _ = _wall_scene(2.5, refl=0.6)
    rng = np.random.default_rng(3)
    f = measure(hit.range, hit.cos, hit.reflectivity, rng)
    keep = reliability_mask(f.amplitude, f.distance)
    assert keep.mean() > 0.95
    # planted: a wrapped wall at 9 m and dim low-amplitude specular readings
    h9, _ = _wall_scene(9.0, refl=1.0)
    f9 = measure(h9.range, h9.cos, h9.reflectivity, rng)
    assert reliability_mask(f9.amplitude, f9.distance).mean() == 0.0
    spec = measure(hit.range, hit.cos, np.full(SHAPE, 0.05), rng, specular=np.ones(SHAPE, bool))
    assert reliability_mask(spec.amplitude, spec.distance).mean() < 0.01
    # hand-computed threshold
    assert reliability_mask(np.array([6000, 5999]), np.array([1000, 1000])).tolist() == [
        True,
        False,
    ]
