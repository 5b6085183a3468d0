"""cinav.simulate.rooms and tof_walk: caster twins, paths, odometry, determinism, files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cinav.simulate import rooms
from cinav.simulate.tof_walk import ToFWalkConfig, _world_poses, simulate_tof_travel
from cinav.tof import Mount, pixel_rays


@pytest.mark.skipif(not rooms.HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("name", ["125", "126", "empty"])
def test_numba_caster_equals_numpy(name):
    rm = rooms.room(name)
    rng = np.random.default_rng(0)
    for _ in range(3):
        pose = [rng.uniform(1, rm.width_m - 1), rng.uniform(1, 6), rng.uniform(-3, 3)]
        R, t = Mount().camera_pose(pose)
        d = pixel_rays() @ R.T
        a = rooms.cast(t, d, rm.table(), backend="numba")
        b = rooms.cast(t, d, rm.table(), backend="numpy")
        assert (a.index == b.index).mean() > 0.999
        same = a.index == b.index
        np.testing.assert_allclose(a.range[same], b.range[same], rtol=1e-12)
        assert (a.index >= 0).all()  # a closed room: every ray hits something


def test_room_areas_follow_appendix_e1():
    assert rooms.room("125").area_m2 == pytest.approx(88.0)
    assert rooms.room("126").area_m2 == pytest.approx(119.0)
    assert any(r.specular for r in rooms.room("125").rects)
    assert not any(r.specular for r in rooms.room("empty").rects)


@pytest.mark.parametrize("path", ["cw", "ccw"])
def test_wall_following_loop_closes(path):
    w = _world_poses("125", path, np.random.default_rng(0), ToFWalkConfig())
    assert abs(len(w) - 269) <= 4
    assert np.linalg.norm(w[-1, :2] - w[0, :2]) < 0.15
    turned = np.degrees(w[-1, 2] - w[0, 2])
    assert turned == pytest.approx(-360 if path == "cw" else 360, abs=5)


def test_paths_stay_inside_the_room_and_clear_of_obstacles():
    for name in ("125", "126", "empty"):
        rm = rooms.room(name)
        for path in ("cw", "ccw", "zz"):
            w = _world_poses(name, path, np.random.default_rng(1), ToFWalkConfig())
            assert (w[:, 0] > 0.4).all() and (w[:, 0] < rm.width_m - 0.4).all()
            assert (w[:, 1] > 0.4).all() and (w[:, 1] < rm.length_m - 0.4).all()
            for x0, x1, y0, y1 in rm.obstacles:
                inside = (w[:, 0] > x0 - 0.3) & (w[:, 0] < x1 + 0.3)
                inside &= (w[:, 1] > y0 - 0.3) & (w[:, 1] < y1 + 0.3)
                assert not inside.any(), (name, path)


def test_short_travel_arrays_odometry_and_determinism():
    a = simulate_tof_travel("125", "cw", seed=3, max_frames=6)
    assert a.amplitudes.shape == (6, 144, 176) and a.amplitudes.dtype == np.uint16
    assert a.distances.dtype == np.uint16 and a.x.dtype == np.int16
    np.testing.assert_array_equal(a.true_poses[0], [0, 0, 0])
    np.testing.assert_array_equal(a.odometry[0], [0, 0, 0])
    assert 5000 < len(a.clouds_robot[0]) < 25344
    assert (a.clouds_robot[0][:, 2] > 10).all()
    b = simulate_tof_travel("125", "cw", seed=3, max_frames=6)
    for k in ("amplitudes", "distances", "x", "y", "z", "odometry", "true_poses"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    c = simulate_tof_travel("125", "cw", seed=4, max_frames=6)
    assert not np.array_equal(a.distances, c.distances)


def test_odometry_drifts_over_the_loop():
    cfg = ToFWalkConfig()
    from cinav.simulate.tof_walk import _odometry, _to_start_frame

    w = _world_poses("125", "cw", np.random.default_rng(0), cfg)
    errs = []
    for s in range(5):
        o = _to_start_frame(_odometry(w, np.random.default_rng(s), cfg.odometry))
        t = _to_start_frame(w)
        errs.append(np.linalg.norm(o[-1, :2] - t[-1, :2]))
        assert np.linalg.norm(o[1, :2] - t[1, :2]) < 10  # small after one step
    assert np.median(errs) > 100  # mm: drift accumulates


def test_writes_a_walk_folder(tmp_path):
    pytest.importorskip("cinav.datasets.tof_walk")
    from cinav.simulate.tof_walk import simulate_tof_walk

    folder = simulate_tof_walk("empty", "zz", tmp_path / "w", seed=1, max_frames=3)
    meta = json.loads((folder / "walk.json").read_text())
    assert meta["frames"] == 3 and meta["room"] == "empty"
    assert (folder / "distancias.dat").stat().st_size == 3 * 144 * 176 * 2


def test_cli_errors_are_one_line(tmp_path, capsys):
    from cinav.cli import main

    rc = main(
        ["simulate", "tof-walk", "--room", "127", "--path", "cw", "--out", str(tmp_path / "w")]
    )
    _, err = capsys.readouterr()
    assert rc == 1 and len(err.splitlines()) == 1 and "room" in err


def test_written_tof_walk_reads_back(tmp_path):
    from cinav.datasets import open as open_dataset
    from cinav.datasets.tof_walk import read_tof_walk
    from cinav.simulate.tof_walk import simulate_tof_travel, simulate_tof_walk

    simulate_tof_walk("125", "cw", tmp_path / "w", seed=3, max_frames=6)
    walk = read_tof_walk(tmp_path / "w")
    sim = simulate_tof_travel("125", "cw", 3, max_frames=6)
    assert len(walk) == 6
    for name in ("amplitudes", "distances", "x", "y", "z"):
        np.testing.assert_array_equal(getattr(walk, name), getattr(sim, name))
    np.testing.assert_allclose(walk.odometry, sim.odometry, atol=1e-3)
    np.testing.assert_allclose(walk.true_poses, sim.true_poses, atol=1e-3)
    mat = walk.mat()
    assert "secuenciaPuntos" in mat and "posiciones" in mat
    assert type(open_dataset(tmp_path / "w")).__name__ == type(walk).__name__


def test_same_seed_same_bytes_including_the_mat_file(tmp_path):
    import hashlib
    import time

    from cinav.simulate.tof_walk import simulate_tof_walk

    def digest(folder):
        return {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in folder.iterdir()}

    simulate_tof_walk("126", "zz", tmp_path / "a", seed=2, max_frames=4)
    time.sleep(1.1)  # the MAT header's creation time would differ now
    simulate_tof_walk("126", "zz", tmp_path / "b", seed=2, max_frames=4)
    assert digest(tmp_path / "a") == digest(tmp_path / "b")
    import scipy.io

    assert "secuenciaPuntos" in scipy.io.loadmat(tmp_path / "a" / "secuencia.mat")


def test_tof_walk_config_round_trips_and_is_checked(tmp_path):
    from cinav.config import load_config, save_config
    from cinav.errors import ConfigError
    from cinav.simulate.tof_walk import ToFOdometryModel, ToFWalkConfig
    from cinav.tof.camera import SR3000
    from cinav.tof.mount import Mount

    cfg = ToFWalkConfig(
        frame_spacing_m=0.2,
        odometry=ToFOdometryModel(turn_sd=0.1),
        mount=Mount(right_m=0.0),
        camera=SR3000(fov_deg=(40.0, 30.0), outlier_fraction=0.0),
    )
    assert ToFWalkConfig.from_dict(cfg.to_dict()) == cfg
    assert load_config(save_config(tmp_path / "c.yaml", cfg), ToFWalkConfig) == cfg
    for bad, match in [
        ({"frame_spacing_m": 0}, "frame_spacing_m"),
        ({"odometry": {"slip_sd": -1}}, "slip_sd"),
        ({"mount": {"height_m": float("nan")}}, "height_m"),
        ({"camera": {"mixed_probability": 1.5}}, "mixed_probability"),
        ({"camera": {"width": 100_000, "height": 100_000}}, "at most 4096"),
        ({"camera": {"fov_deg": [0, 30]}}, r"fov_deg\[0\]"),
        ({"backend": "gpu"}, "backend"),
    ]:
        with pytest.raises(ConfigError, match=match):
            ToFWalkConfig.from_dict(bad)


# --- issue 14: walks recorded as the thesis recorded them (capture model, odometry, profiles) --


def _profile_walk(room, path, seed, profile):
    """True and odometry poses (start frame) as simulate_tof_travel makes them, no frames."""
    from cinav.simulate.tof_walk import TOF_WALK_PROFILES, _odometry, _to_start_frame

    cfg = TOF_WALK_PROFILES[profile]
    ss_path, ss_odo, _ = np.random.SeedSequence(seed).spawn(3)
    w = _world_poses(room, path, np.random.default_rng(ss_path), cfg)
    o = _odometry(w, np.random.default_rng(ss_odo), cfg.odometry)
    return w, _to_start_frame(w), _to_start_frame(o)


@pytest.mark.parametrize("room", ["125", "126", "empty"])
@pytest.mark.parametrize("path", ["cw", "ccw", "zz"])
def test_capture_never_exceeds_its_travel_or_turn_increment(room, path):
    from cinav.simulate.tof_walk import TOF_WALK_PROFILES

    cap = TOF_WALK_PROFILES["thesis"].capture
    w, _, _ = _profile_walk(room, path, 0, "thesis")
    step = np.linalg.norm(np.diff(w[:, :2], axis=0), axis=1)
    turn = np.degrees(np.abs(np.diff(w[:, 2])))
    assert step.max() <= cap.max_travel_m + 1e-9
    assert turn.max() <= cap.max_turn_deg + 1e-9
    # and every frame is taken because one of the two was reached (bar the straight-line
    # chord being a little shorter than the arc travelled)
    reached = (step > cap.max_travel_m - 2e-3) | (turn > cap.max_turn_deg - 1e-6)
    assert reached.all()


def test_capture_by_hand_on_a_quarter_circle():
    from cinav.simulate.tof_walk import CaptureModel, _capture_positions

    # 1 m of straight path, then a left arc of 100° at 300°/m (30° per 0.1 m), then 0.067 m
    # straight: travel 0.25 m or turn 30° → travel frames at 0, 0.25, …, 1.0, then turn
    # frames every 0.1 m of arc (30°, 60°, 90°); the rest reaches neither.
    s = np.linspace(0, 1.4, 1401)
    th = np.clip((s - 1.0) * np.pi / 0.6, 0, np.radians(100))
    got = _capture_positions(s, th, CaptureModel(max_travel_m=0.25, max_turn_deg=30.0))
    np.testing.assert_allclose(got, [0, 0.25, 0.5, 0.75, 1.0, 1.1, 1.2, 1.3], atol=1e-9)


def test_thesis_capture_gives_table_3_1s_269_frames_and_caps_the_corners():
    n = [len(_profile_walk("125", "cw", s, "thesis")[0]) for s in range(3)]
    assert n == [269, 269, 269]
    w, _, _ = _profile_walk("125", "cw", 0, "dense")
    assert np.degrees(np.abs(np.diff(w[:, 2]))).max() > 25  # today's walks turn past it


def test_thesis_odometry_statistics_fall_in_the_calibrated_band():
    # Calibrated on seeds 0–99 (room 125 CW): mean error 2587 mm (table 3.1: 2585, fitted),
    # final 4760 mm (table 3.1: 5255, not fitted); seed-to-seed sd 1893 and 3795 mm. Here,
    # on 40 seeds the calibration never saw, the 40-walk means must lie within 3 standard
    # errors (3 sd / √40: ±898 and ±1800 mm) of table 3.1's mean and final errors.
    mean_e, final_e = [], []
    for seed in range(100, 140):
        _, t, o = _profile_walk("125", "cw", seed, "thesis")
        e = np.linalg.norm(o[:, :2] - t[:, :2], axis=1)
        mean_e.append(e.mean())
        final_e.append(e[-1])
    assert abs(np.mean(mean_e) - 2585) < 3 * 1893 / np.sqrt(40)
    assert abs(np.mean(final_e) - 5255) < 3 * 3795 / np.sqrt(40)
    # and the dense profile's odometry is far better than the thesis's (the 5×)
    dense = [
        np.linalg.norm(o[:, :2] - t[:, :2], axis=1).mean()
        for _, t, o in (_profile_walk("125", "cw", s, "dense") for s in range(100, 140))
    ]
    assert np.mean(dense) < np.mean(mean_e) / 3


def test_thesis_odometry_errs_most_at_the_turns():
    # D.2.2: "The greater errors ... are introduced at the turning points": the heading
    # error a frame adds is larger where the robot turns than on the straights
    turning, straight = [], []
    for seed in range(10):
        _, t, o = _profile_walk("125", "cw", seed, "thesis")
        dth = np.diff(t[:, 2])
        err = np.abs(np.diff(o[:, 2]) - dth)
        turning.append(err[np.abs(dth) > 5].mean())
        straight.append(err[np.abs(dth) < 1].mean())
    assert np.mean(turning) > 10 * np.mean(straight)


def test_dense_profile_is_the_walk_of_before_the_profiles():
    from cinav.simulate.tof_walk import TOF_WALK_PROFILES, _odometry

    assert TOF_WALK_PROFILES["dense"] == ToFWalkConfig()
    # frames and column sums of the world poses and the odometry, from the code before the
    # capture model existed (331ebeb^; bit hashes of them differed between numpy builds)
    for (room, path, seed), (n, w_sum, o_sum) in {
        ("125", "cw", 0): (
            268,
            [1156.309760252, 1342.107305412, 8.557067488],
            [1183.410954762, 1457.381031624, 21.645076492],
        ),
        ("126", "zz", 2): (
            370,
            [1406.410130349, 2574.889036051, 579.920445161],
            [1658.720856137, 2985.791949793, 544.39186264],
        ),
        ("empty", "ccw", 1): (
            276,
            [1104.563454981, 1511.921930627, 866.066891696],
            [1107.303710446, 1503.013871215, 876.862238066],
        ),
    }.items():
        ss_path, ss_odo, _ = np.random.SeedSequence(seed).spawn(3)
        cfg = TOF_WALK_PROFILES["dense"]
        w = _world_poses(room, path, np.random.default_rng(ss_path), cfg)
        o = _odometry(w, np.random.default_rng(ss_odo), cfg.odometry)
        assert len(w) == len(o) == n
        np.testing.assert_allclose(w.sum(axis=0), w_sum, rtol=0, atol=1e-6)
        np.testing.assert_allclose(o.sum(axis=0), o_sum, rtol=0, atol=1e-6)


def test_profile_is_chosen_and_recorded_in_walk_json(tmp_path):
    from cinav.errors import ConfigError
    from cinav.simulate.tof_walk import (
        TOF_WALK_PROFILES,
        profile_name,
        simulate_tof_travel,
        simulate_tof_walk,
    )

    a = simulate_tof_travel("125", "cw", 1, max_frames=2, profile="thesis")
    b = simulate_tof_travel("125", "cw", 1, 2, TOF_WALK_PROFILES["thesis"])
    assert a.profile == b.profile == "thesis"
    np.testing.assert_array_equal(a.distances, b.distances)
    np.testing.assert_array_equal(a.odometry, b.odometry)
    assert simulate_tof_travel("125", "cw", 1, max_frames=1).profile == "dense"
    assert profile_name(ToFWalkConfig(backend="numpy")) == "dense"
    assert profile_name(ToFWalkConfig(wobble_m=0.0)) == "custom"
    with pytest.raises(ConfigError, match="profile must be one of thesis, dense"):
        simulate_tof_travel("125", "cw", profile="2009")
    with pytest.raises(ConfigError, match="not both"):
        simulate_tof_travel("125", "cw", config=ToFWalkConfig(), profile="thesis")
    for profile in ("thesis", "dense"):
        folder = simulate_tof_walk(
            "125", "cw", tmp_path / profile, seed=1, max_frames=2, profile=profile
        )
        meta = json.loads((folder / "walk.json").read_text())
        assert meta["profile"] == profile
        assert ToFWalkConfig.from_dict(meta["config"]) == TOF_WALK_PROFILES[profile]
    with pytest.raises(ConfigError, match="profile"):
        simulate_tof_walk("125", "cw", tmp_path / "bad", profile="nope")
    assert not (tmp_path / "bad").exists()


def test_capture_config_round_trips_and_is_checked(tmp_path):
    from cinav.config import load_config, save_config
    from cinav.errors import ConfigError
    from cinav.simulate.tof_walk import TOF_WALK_PROFILES, CaptureModel

    for cfg in TOF_WALK_PROFILES.values():
        assert ToFWalkConfig.from_dict(cfg.to_dict()) == cfg
        assert load_config(save_config(tmp_path / "c.yaml", cfg), ToFWalkConfig) == cfg
    cfg = ToFWalkConfig(capture=CaptureModel(max_travel_m=0.3, max_turn_deg=10.0))
    assert ToFWalkConfig.from_dict(cfg.to_dict()) == cfg
    assert cfg.to_dict()["capture"] == {"max_travel_m": 0.3, "max_turn_deg": 10.0}
    assert ToFWalkConfig().to_dict()["capture"] is None
    for bad, match in [
        ({"capture": {"max_travel_m": 0}}, "max_travel_m"),
        ({"capture": {"max_turn_deg": -1}}, "max_turn_deg"),
        ({"capture": {"max_turn_deg": 270}}, "max_turn_deg"),
        ({"capture": {"every": 3}}, "every"),
    ]:
        with pytest.raises(ConfigError, match=match):
            ToFWalkConfig.from_dict(bad)
    with pytest.raises(ConfigError, match="capture"):
        ToFWalkConfig(capture=0.1)  # type: ignore[arg-type]
