"""Simulated optical walks (thesis appendix D.3): geometry, odometry, light, determinism."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cinav.errors import ConfigError
from cinav.simulate.building import NOMINAL_PATHS, path_length, turn_angles
from cinav.simulate.optical_walk import (
    WALKS,
    OdometryModel,
    OpticalWalkConfig,
    WalkSpec,
    simulate_travel,
    simulate_walk,
)

# the right-angle turns of D.3 (negative = right turn, θ decreases)
TURNS = {1: [-90, -90], 2: [-90, -90, 90, 90], 3: [-90, -90, 90, 90], 4: [-90] * 4, 5: [90] * 4}


def _turns_from_poses(poses: np.ndarray, window_m: float = 1.5, min_deg: float = 60.0):
    """Signs of the turns in true poses: runs where θ changes by > min_deg within window_m."""
    xy = poses[:, :2] / 1000.0
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
    grid = np.arange(0.0, s[-1] - window_m, 0.05)
    th = np.interp(grid, s, poses[:, 2])
    delta = np.interp(grid + window_m, s, poses[:, 2]) - th
    turning = np.abs(delta) > min_deg
    starts = np.flatnonzero(turning & ~np.r_[False, turning[:-1]])
    ends = np.flatnonzero(turning & ~np.r_[turning[1:], False])
    return [int(np.sign(delta[a : b + 1].sum())) for a, b in zip(starts, ends, strict=True)]


@pytest.mark.parametrize("walk", sorted(WALKS))
def test_nominal_paths_have_the_turns_of_d3(walk):
    spec = WALKS[walk]
    angles = turn_angles(NOMINAL_PATHS[walk])
    right_angles = angles[np.abs(angles) > 60]
    assert len(right_angles) == spec.thesis_turns
    assert np.allclose(right_angles, TURNS[walk], atol=1.0)


@pytest.mark.parametrize("walk", sorted(WALKS))
def test_full_travels_match_d3_lengths_turns_and_frame_counts(walk):
    spec = WALKS[walk]
    lo, hi = spec.thesis_frames
    for travel in range(1, 7):
        t = simulate_travel(walk, travel, seed=0)  # poses only: nothing is rendered
        assert lo <= len(t) <= hi, f"travel {travel}: {len(t)} frames"
        # "approximately" in D.3; walk 01 is ~39 m so its 750-800 frames are 5 cm apart
        assert t.length_m == pytest.approx(spec.thesis_length_m, rel=0.15)
        steps = np.hypot(*np.diff(t.world_poses[:, :2], axis=0).T)
        assert 0.045 < steps.min() and steps.max() < 0.0625  # one frame every 5–6 cm
        assert [90 * s for s in _turns_from_poses(t.true_poses)] == TURNS[walk]
    assert path_length(NOMINAL_PATHS[walk]) == pytest.approx(t.length_m, rel=0.05)


def test_poses_are_in_the_start_frame_and_travels_differ():
    a = simulate_travel(2, 1, seed=0)
    b = simulate_travel(2, 2, seed=0)
    assert a.true_poses[0].tolist() == [0.0, 0.0, 0.0]
    assert a.odometry[0].tolist() == [0.0, 0.0, 0.0]
    # walk 02 first drives 3.5 m straight ahead (x forward), then turns right (θ falls)
    k = np.searchsorted(np.hypot(*a.true_poses[:, :2].T), 2500.0)
    assert a.true_poses[k, 0] == pytest.approx(2500.0, abs=150)
    assert abs(a.true_poses[k, 1]) < 200
    assert a.true_poses[-1, 2] == pytest.approx(0.0, abs=20)  # R, R, L, L: back to 0°
    # each travel oscillates and corrects differently
    n = min(len(a), len(b))
    assert np.abs(a.world_poses[:n, :2] - b.world_poses[:n, :2]).max() > 0.05


def test_odometry_drifts_mostly_at_turns():
    for walk in (1, 4):
        for travel in range(1, 4):
            t = simulate_travel(walk, travel, seed=3)
            assert t.final_odometry_error_mm > 0
            err = t.odometry[:, 2] - t.true_poses[:, 2]
            step_err = np.abs(np.diff(err))
            dth = np.abs(np.diff(t.true_poses[:, 2]))
            turning, straight = dth > 1.0, dth < 0.2
            assert step_err[turning].mean() > 5 * step_err[straight].mean()
    # a perfect odometry model reproduces the true poses
    exact = OpticalWalkConfig(
        odometry=OdometryModel(0.33, 0.0, 0.0, 0.0, 0.0, 0.0), lateral_sd_m=0.05
    )
    t = simulate_travel(4, 1, seed=3, config=exact)
    assert np.abs(t.odometry - t.true_poses).max() < 1.0  # mm / degrees: midpoint integration


def test_same_seed_same_bytes_different_seed_different(tmp_path):
    pytest.importorskip("cinav.datasets.optical_walk")
    a = simulate_travel(3, 2, seed=5, max_frames=6)
    b = simulate_travel(3, 2, seed=5, max_frames=6)
    c = simulate_travel(3, 2, seed=6, max_frames=6)
    assert a.true_poses.tobytes() == b.true_poses.tobytes()
    assert a.odometry.tobytes() == b.odometry.tobytes()
    assert all(np.array_equal(x, y) for x, y in zip(a.frames, b.frames, strict=True))
    assert not np.array_equal(a.world_poses, c.world_poses)
    assert not np.array_equal(a.frames[5], c.frames[5])
    # random access gives the frame iteration gives
    assert np.array_equal(a.frames[-2], list(a.frames)[4])
    # a shortened travel is the start of the full one
    full = simulate_travel(3, 2, seed=5)
    assert np.array_equal(full.odometry[:6], a.odometry)
    assert np.array_equal(full.true_poses[:6], a.true_poses)
    assert np.array_equal(full.frames[5], a.frames[5])

    kw = {"travels": 2, "seed": 5, "max_frames": 4}
    r1 = simulate_walk(4, tmp_path / "one", **kw)
    simulate_walk(4, tmp_path / "two", **kw)
    files = sorted(p.relative_to(r1.out_dir) for p in r1.out_dir.rglob("*") if p.is_file())
    assert len(files) == 2 * (4 + 2) + 1  # per travel 4 BMPs, posiciones.txt, poses_true.txt
    for rel in files:
        assert (tmp_path / "one" / rel).read_bytes() == (tmp_path / "two" / rel).read_bytes()
    simulate_walk(4, tmp_path / "three", travels=2, seed=6, max_frames=4)
    assert (tmp_path / "one/01/imagen_0004.bmp").read_bytes() != (
        tmp_path / "three/01/imagen_0004.bmp"
    ).read_bytes()


def test_simulate_walk_writes_a_readable_walk(tmp_path):
    od = pytest.importorskip("cinav.datasets.optical_walk")
    result = simulate_walk(1, tmp_path / "w1", travels=2, seed=1, max_frames=5)
    meta = json.loads(result.metadata_path.read_text())
    assert meta["walk"] == 1 and meta["seed"] == 1
    assert [t["frames"] for t in meta["travels"]] == [5, 5]
    assert meta["parameters"]["camera"]["hfov_deg"] == 48.8
    walk = od.read_walk(tmp_path / "w1")
    assert walk.names == ("01", "02")
    travel = walk["02"]
    sim = simulate_travel(1, 2, seed=1, max_frames=5)
    assert np.allclose(travel.odometry, sim.odometry, atol=1e-3)
    assert np.allclose(travel.true_poses, sim.true_poses, atol=1e-3)
    assert np.array_equal(travel[3], sim.frames[3])


def test_natural_light_changes_between_travels_more_than_constant_light():
    def spread(walk: int) -> float:
        means = [
            np.mean([f.mean() for f in simulate_travel(walk, t, seed=0, max_frames=2).frames])
            for t in range(1, 7)
        ]
        return float(np.std(means))

    constant, natural = spread(1), spread(4)
    assert natural > 3 * constant
    assert natural > 5.0  # grey levels
    lights = {simulate_travel(1, t, seed=0, max_frames=1).lighting for t in range(1, 7)}
    assert len(lights) == 1  # walks 01-03: the same light in every travel


def test_short_travels_and_bad_arguments():
    t = simulate_travel(5, 6, seed=2, length_m=1.0)
    assert 0.9 < t.length_m <= 1.0 and 16 <= len(t) <= 19
    assert len(simulate_travel(5, 6, seed=2, max_frames=7)) == 7
    for kwargs in ({"walk": 0}, {"walk": 6}, {"walk": 1, "travel": 7}, {"walk": 1, "seed": -1}):
        with pytest.raises(ConfigError):
            simulate_travel(**kwargs)
    with pytest.raises(ConfigError):
        simulate_walk(2, "unused", travels=0)
    with pytest.raises(ConfigError):
        OpticalWalkConfig(corner_radius_m=(0.5, 0.2))


def test_walk_positions_put_travels_in_the_plan_frame(tmp_path):
    from cinav.datasets.optical_walk import read_walk
    from cinav.simulate.optical_walk import simulate_travel, simulate_walk

    simulate_walk(1, tmp_path / "w", travels=2, seed=0, max_frames=30)
    walk = read_walk(tmp_path / "w")
    for i in range(2):
        plan = simulate_travel(1, i + 1, 0, max_frames=30).world_poses[:, :2] * 1000.0
        np.testing.assert_allclose(walk.positions(i), plan, atol=0.01)  # written to 1 µm
        assert np.abs(walk.positions(i, "odometry") - plan).max() > 0.1  # odometry drifts
    (tmp_path / "w" / "walk.json").unlink()
    np.testing.assert_allclose(walk.positions(0)[0], [0.0, 0.0])  # start frames taken as one


def test_simulator_configs_round_trip_and_are_checked():
    from cinav.simulate.render import Camera, Lighting

    cfg = OpticalWalkConfig(
        camera=Camera(width=320, height=120, forward_m=0.0),
        odometry=OdometryModel(wheelbase_error_sd=0.0),
        corner_radius_m=[0.4, 0.6],
        blur=False,
    )
    assert cfg.corner_radius_m == (0.4, 0.6)
    d = cfg.to_dict()
    assert d["camera"]["width"] == 320 and d["corner_radius_m"] == [0.4, 0.6]
    assert OpticalWalkConfig.from_dict(d) == cfg
    assert OpticalWalkConfig.from_dict(json.loads(json.dumps(d))) == cfg
    assert OpticalWalkConfig.from_dict(OpticalWalkConfig().to_dict()) == OpticalWalkConfig()
    sunny = Lighting(sun_intensity=2.0, sun_elevation_deg=20.0, blur=False)
    assert Lighting.from_dict(sunny.to_dict()) == sunny
    for spec in WALKS.values():
        assert WalkSpec.from_dict(spec.to_dict()) == spec
    for bad in (
        {"odometry": {"wheel_noise": -0.1}},
        {"camera": {"width": 1}},
        {"lateral_wavelength_m": [4.0]},
        {"building_seed": -1},
        {"blur": "yes"},
    ):
        with pytest.raises(ConfigError):
            OpticalWalkConfig.from_dict(bad)
    with pytest.raises(ConfigError):
        Lighting(facing_min=1.5)
    with pytest.raises(ConfigError):
        WalkSpec(1, "x", 3, 35.0, 2, (800, 750), (0.048, 0.053), False, "")
