"""Tests of the 7-Scenes loader and the SR-3000 resampling (cinav.datasets.sevenscenes)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from cinav.datasets.sevenscenes import (
    nearest_rotation,
    read_sevenscenes,
    resample_to_sr3000,
    sr3000_rays,
)
from cinav.errors import DatasetError


def _rot_z(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _write_layout(root, n=2, depth_mm=2000):
    (root / "depth").mkdir(parents=True)
    (root / "pose").mkdir()
    for k in range(n):
        d = np.full((480, 640), depth_mm, np.uint16)
        d[0, 0] = 0
        d[0, 1] = 65535
        Image.fromarray(d).save(root / "depth" / f"frame-{k:06d}.depth.png")
        T = np.eye(4)
        T[:3, :3] = _rot_z(10 * k) * (1 + 1e-4)  # slightly non-orthonormal, like the real data
        T[:3, 3] = [k * 0.1, 0, 0]
        np.savetxt(root / "pose" / f"frame-{k:06d}.pose.txt", T)
    return root


def test_synthetic_layout(tmp_path):
    seq = read_sevenscenes(_write_layout(tmp_path / "s"))
    assert len(seq) == 2
    assert seq.intrinsics == (585.0, 585.0, 320.0, 240.0)
    np.testing.assert_allclose(seq.timestamps, [0, 1 / 30])
    R = seq.poses[1, :3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R, _rot_z(10), atol=1e-12)
    f = seq[1]
    assert f.depth.shape == (480, 640) and f.depth.dtype == np.float32
    assert np.isnan(f.depth[0, 0]) and np.isnan(f.depth[0, 1])
    assert f.depth[100, 100] == pytest.approx(2.0)
    assert f.frame_id == 1
    g = seq.sr3000(0)
    # flat wall at z = 2 m: radial range 2 / d_z, z coordinate 2000 mm everywhere
    rays = sr3000_rays()
    np.testing.assert_allclose(g.distance, np.rint(2000 / rays[..., 2]), atol=0)
    assert np.all(np.abs(g.z.astype(int) - 2000) <= 1)
    assert g.distance.dtype == np.uint16 and g.x.dtype == np.int16


def test_missing_pose_and_bad_pose(tmp_path):
    root = _write_layout(tmp_path / "s")
    (root / "pose" / "frame-000001.pose.txt").unlink()
    with pytest.raises(DatasetError, match=r"frame-000001\.pose\.txt: no such file"):
        read_sevenscenes(root)
    (root / "pose" / "frame-000001.pose.txt").write_text("1 0 0\n0 1 0\n")
    with pytest.raises(DatasetError, match=r"frame-000001\.pose\.txt: expected a finite 4×4"):
        read_sevenscenes(root)
    T = np.eye(4)
    T[0, 0] = 2
    np.savetxt(root / "pose" / "frame-000001.pose.txt", T)
    with pytest.raises(DatasetError, match="not close to a rotation"):
        read_sevenscenes(root)


def test_empty_and_corrupt(tmp_path):
    (tmp_path / "e" / "depth").mkdir(parents=True)
    with pytest.raises(DatasetError, match=r"no frame-XXXXXX\.depth\.png"):
        read_sevenscenes(tmp_path / "e")
    root = _write_layout(tmp_path / "s", n=1)
    (root / "depth" / "frame-000000.depth.png").write_bytes(b"not a png")
    with pytest.raises(DatasetError, match=r"frame-000000\.depth\.png: cannot read"):
        read_sevenscenes(root)[0]


def test_resample_ranges_and_geometry():
    rays = sr3000_rays()
    assert rays.shape == (144, 176, 3)
    # edge-to-edge field of view 47.5° × 39.6°: outermost pixel centres just inside
    half_h = math.degrees(math.atan2(rays[72, -1, 0], rays[72, -1, 2]))
    assert 23.5 < half_h < 23.75
    depth = np.full((480, 640), 8.0)
    assert resample_to_sr3000(depth).distance.max() == 0  # all beyond 7.5 m
    depth[:] = 3.0
    g = resample_to_sr3000(depth)
    pts = np.stack([g.x, g.y, g.z], -1).astype(float)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=-1), g.distance, atol=2)
    assert g.x[0, 0] < 0 and g.y[0, 0] < 0 and g.x[-1, -1] > 0


def test_nearest_rotation():
    R = _rot_z(30) + 1e-3 * np.arange(9).reshape(3, 3)
    Q = nearest_rotation(R)
    np.testing.assert_allclose(Q @ Q.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(Q) == pytest.approx(1)
    assert np.abs(Q - _rot_z(30)).max() < 1e-2


def test_real_sequence(sevenscenes_seq):
    seq = read_sevenscenes(sevenscenes_seq)
    assert len(seq) == 700
    assert seq.intrinsics == (585.0, 585.0, 320.0, 240.0)
    R = seq.poses[:, :3, :3]
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-10
    )
    steps = np.linalg.norm(np.diff(seq.poses[:, :3, 3], axis=0), axis=1)
    assert steps.sum() == pytest.approx(5.59, abs=0.05)  # README: path 5.59 m
    f = seq[0]
    assert 0.5 < np.nanmedian(f.depth) < 3.5
    g = seq.sr3000(0)
    valid = g.distance > 0
    assert valid.mean() > 0.7
    assert 500 < np.median(g.distance[valid]) < 3500


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0 0 320\n0 585 240\n0 0 1\n", "focal lengths fx = 0"),
        ("-585 0 320\n0 585 240\n0 0 1\n", "focal lengths fx = -585"),
        ("1e-300 0 320\n0 585 240\n0 0 1\n", "focal lengths fx = 1e-300"),
        ("585 0 1e200\n0 585 240\n0 0 1\n", "principal point"),
        ("585 0 320\n0 585 240\n0 0 2\n", "expected K ="),
        ("585 0 320\n0 585 240\n", "3×3 matrix"),
    ],
)
def test_intrinsics_are_range_checked(tmp_path, text, match):
    root = _write_layout(tmp_path / "s", n=1)
    (root / "camera-intrinsics.txt").write_text(text)
    with pytest.raises(DatasetError, match=match):
        read_sevenscenes(root)


@pytest.mark.parametrize("kind", ["dangling", "folder", "fifo"])
def test_intrinsics_that_are_not_a_file_are_not_silently_defaulted(tmp_path, kind):
    import os

    root = _write_layout(tmp_path / "s", n=1)
    p = root / "camera-intrinsics.txt"
    if kind == "dangling":
        os.symlink("/nonexistent", p)
    elif kind == "folder":
        p.mkdir()
    else:
        os.mkfifo(p)
    with pytest.raises(DatasetError, match=r"camera-intrinsics\.txt: (a dangling|a folder|a FIFO)"):
        read_sevenscenes(root)
