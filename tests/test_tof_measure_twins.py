"""The compiled noisy SR-3000 model gives the numpy twin's bytes (cinav.tof.camera.measure)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import ConfigError
from cinav.simulate.rooms import cast, room
from cinav.tof import camera
from cinav.tof.camera import SR3000, measure, pixel_rays
from cinav.tof.mount import Mount

numba_only = pytest.mark.skipif(not camera.HAVE_NUMBA, reason="numba (cinav[fast]) not installed")


def _scene(pose):
    rays = pixel_rays()
    R, t = Mount().camera_pose(np.asarray(pose, dtype=float))
    return cast(t, rays @ R.T, room("126").table()), rays


@numba_only
@pytest.mark.parametrize(
    ("pose", "seed", "with_specular"),
    [((1.0, 0.7, 0.0), 0, True), ((6.3, 9.0, 2.0), 1, True), ((4.0, 3.0, 1.5), 2, False)],
)
def test_compiled_measure_gives_the_twins_bytes(pose, seed, with_specular):
    hit, rays = _scene(pose)
    # a camera that mixes and drops out more often exercises every branch on one frame
    cam = SR3000(mixed_probability=0.9, outlier_fraction=0.05, specular_probability=0.9)
    spec = hit.specular if with_specular else None
    rng = np.random.default_rng
    ref = measure(hit.range, hit.cos, hit.reflectivity, rng(seed), specular=spec, camera=cam,
                  rays=rays, backend="numpy")  # fmt: skip
    got = measure(hit.range, hit.cos, hit.reflectivity, rng(seed), specular=spec, camera=cam,
                  rays=rays, backend="numba")  # fmt: skip
    for key in ("amplitude", "distance", "x", "y", "z"):
        a, b = getattr(ref, key), getattr(got, key)
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(b, a, err_msg=key)
    # the frame has depth edges, so the mixed-pixel branch was taken
    big = np.where(np.isfinite(hit.range), hit.range, 1e3)
    edges = [(np.abs(np.diff(big, axis=k)) > cam.mixed_threshold_m).any() for k in (0, 1)]
    assert any(edges)


def test_measure_backend_is_checked():
    hit, _ = _scene((1.0, 0.7, 0.0))
    with pytest.raises(ConfigError, match="backend"):
        measure(hit.range, hit.cos, hit.reflectivity, np.random.default_rng(0), backend="gpu")
