"""The compiled ray caster, with its frustum culling, gives the numpy twin's hits."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.simulate import rooms
from cinav.simulate.rooms import cast, room
from cinav.tof.camera import pixel_rays
from cinav.tof.mount import Mount

numba_only = pytest.mark.skipif(not rooms.HAVE_NUMBA, reason="numba (cinav[fast]) not installed")
FIELDS = ("range", "cos", "reflectivity", "specular", "index")


def _same(origin, dirs, table):
    a = cast(origin, dirs, table, backend="numpy")
    b = cast(origin, dirs, table, backend="numba")
    for key in FIELDS:
        np.testing.assert_array_equal(getattr(b, key), getattr(a, key), err_msg=key)
    return a


@numba_only
@pytest.mark.parametrize("name", ["125", "126"])
def test_culled_caster_equals_twin_from_many_poses(name):
    rm = room(name)
    table = rm.table()
    rays = pixel_rays(44, 36)  # a coarse camera: the same frustum, fewer rays
    rng = np.random.default_rng(7)
    mount = Mount()
    hits = 0
    for _ in range(25):
        pose = np.array([rng.uniform(0.5, rm.width_m - 0.5), rng.uniform(0.5, rm.length_m - 0.5),
                         rng.uniform(-np.pi, np.pi)])  # fmt: skip
        R, t = mount.camera_pose(pose)
        hits += int((_same(t, rays @ R.T, table).index >= 0).sum())
    assert hits > 0


@numba_only
def test_rays_all_round_are_not_culled():
    # rays over the whole sphere have no bounding planes: every rectangle stays
    rng = np.random.default_rng(3)
    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert rooms._tile_planes(d, 1, len(d), 0, 1, 0, len(d)).shape == (0, 3)
    _same(np.array([3.0, 4.0, 1.0]), d, room("125").table())
    _same(np.array([3.0, 4.0, 1.0]), d.reshape(20, 25, 3), room("125").table())


@numba_only
def test_tile_planes_hold_every_ray_of_the_tile():
    rays = pixel_rays().reshape(-1, 3)
    planes = rooms._tile_planes(rays, 144, 176, 16, 32, 160, 176)
    assert planes.shape == (5, 3)
    tile = pixel_rays()[16:32, 160:176].reshape(-1, 3)
    assert (tile @ planes.T > 0).all()
    # and they cut: some rays outside the tile lie beyond a plane
    assert (rays @ planes.T < 0).any()
