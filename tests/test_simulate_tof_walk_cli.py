"""``cinav simulate tof-walk`` end to end: the appendix-E.2 files it writes read back."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cinav.cli import main
from cinav.datasets.tof_walk import TOF_SHAPE, read_tof_walk
from cinav.simulate.tof_walk import ToFWalkConfig

E2_FILES = [
    "amplitudes.dat", "distancias.dat", "poses_true.txt", "posiciones.txt", "secuencia.mat",
    "walk.json", "x.dat", "y.dat", "z.dat",
]  # fmt: skip


@pytest.fixture(scope="module")
def walk_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("tof") / "w125"
    args = ["simulate", "tof-walk", "--room", "125", "--path", "ccw", "--max-frames", "3"]
    assert main([*args, "--seed", "4", "--out", str(out)]) == 0
    return out


def test_writes_the_appendix_e2_files(walk_dir, capsys):
    assert sorted(p.name for p in walk_dir.iterdir()) == E2_FILES
    for name in ("amplitudes.dat", "distancias.dat", "x.dat", "y.dat", "z.dat"):
        assert (walk_dir / name).stat().st_size == 3 * 144 * 176 * 2, name


def test_frames_read_back(walk_dir):
    walk = read_tof_walk(walk_dir)
    assert len(walk) == 3
    assert walk.distances.shape == (3, *TOF_SHAPE) and walk.distances.dtype == np.uint16
    assert walk.x.dtype == np.int16
    # a room seen from inside: most rays return, within the SR-3000's 7.5 m range
    d = np.asarray(walk.distances, dtype=np.float64)
    assert (d > 0).mean() > 0.5 and d.max() <= 7500
    assert np.asarray(walk.amplitudes).max() > 0
    # x, y, z and the distance agree: |(x, y, z)| = d within the mm rounding (3 × 0.5 mm)
    xyz = np.stack([np.asarray(a, np.float64) for a in (walk.x, walk.y, walk.z)], axis=-1)
    hit = d > 0
    np.testing.assert_allclose(np.linalg.norm(xyz, axis=-1)[hit], d[hit], atol=1.5)
    # odometry and true poses: start at the origin, finite, the robot moves
    assert walk.true_poses is not None
    for poses in (walk.odometry, walk.true_poses):
        assert poses.shape == (3, 3) and np.all(np.isfinite(poses))
        np.testing.assert_allclose(poses[0], 0.0, atol=1e-9)
    assert np.linalg.norm(walk.true_poses[-1, :2]) > 50.0  # mm
    assert not np.array_equal(walk.odometry, walk.true_poses)  # odometry is noisy


def test_secuencia_mat_matches_the_dat_files(walk_dir):
    walk = read_tof_walk(walk_dir)
    mat = walk.mat()
    # the .mat keeps full precision, posiciones.txt 3 decimals (x, y) and 4 (θ)
    np.testing.assert_allclose(mat["posiciones"], walk.odometry, rtol=0, atol=5.01e-4)
    assert mat["imagenesDist"].shape == (3, 1)
    for k in range(3):
        np.testing.assert_array_equal(mat["imagenesDist"][k, 0], walk.distances[k])
        np.testing.assert_array_equal(mat["imagenesX"][k, 0], walk.x[k])
        cloud = np.asarray(mat["secuenciaPuntosRobot"][k, 0])
        assert cloud.ndim == 2 and cloud.shape[1] == 3 and len(cloud) > 100
        assert cloud[:, 2].min() > 10.0  # the floor filter: above the 10 mm safe height


def test_walk_json(walk_dir):
    meta = json.loads((walk_dir / "walk.json").read_text())
    assert meta["room"] == "125" and meta["path"] == "ccw" and meta["seed"] == 4
    assert meta["frames"] == 3 and meta["max_frames"] == 3
    assert meta["profile"] == "dense"
    assert meta["length_m"] > 0.05 and np.isfinite(meta["final_odometry_error_mm"])
    # the saved config round-trips, so the walk can be simulated again from it
    assert ToFWalkConfig.from_dict(meta["config"]).to_dict() == meta["config"]
    walk = read_tof_walk(walk_dir)
    err = np.linalg.norm(walk.odometry[-1, :2] - walk.true_poses[-1, :2])
    assert meta["final_odometry_error_mm"] == pytest.approx(err, abs=2e-3)  # text rounding


def test_same_seed_same_bytes_other_seed_other_walk(walk_dir, tmp_path, capsys):
    args = ["simulate", "tof-walk", "--room", "125", "--path", "ccw", "--max-frames", "3"]
    assert main([*args, "--seed", "4", "--out", str(tmp_path / "again")]) == 0
    assert main([*args, "--seed", "5", "--out", str(tmp_path / "other")]) == 0
    assert "written to" in capsys.readouterr().out
    for name in ("distancias.dat", "posiciones.txt", "secuencia.mat"):
        assert (tmp_path / "again" / name).read_bytes() == (walk_dir / name).read_bytes(), name
    assert (tmp_path / "other" / "posiciones.txt").read_bytes() != (
        walk_dir / "posiciones.txt"
    ).read_bytes()
    # an existing walk is not replaced without --overwrite: one line, exit code 1
    assert main([*args, "--seed", "5", "--out", str(tmp_path / "other")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("cinav: error: ") and len(err.strip().splitlines()) == 1
