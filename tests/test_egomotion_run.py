"""The front class, the configs' round trips and the run_dataset driver (cinav.egomotion)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cinav.config import load_config, save_config
from cinav.egomotion import (
    Egomotion,
    EgomotionConfig,
    RunConfig,
    default_config,
    run_dataset,
    run_egomotion,
)
from cinav.egomotion.point_to_plane import PointToPlaneConfig
from cinav.errors import ConfigError
from cinav.io.trajectory import read_tum_trajectory


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    from cinav.datasets.tof_walk import write_tof_walk
    from cinav.simulate.tof_walk import simulate_tof_travel

    t = simulate_tof_travel("125", "cw", 0, max_frames=6)
    root = tmp_path_factory.mktemp("egorun")
    write_tof_walk(
        root / "walk",
        amplitudes=t.amplitudes,
        distances=t.distances,
        x=t.x,
        y=t.y,
        z=t.z,
        odometry=t.odometry,
        true_poses=t.true_poses,
    )
    return root, t


@pytest.mark.parametrize(
    "config",
    [
        EgomotionConfig(),
        default_config(False, method="p2pl", prior="constant-velocity", seed=3),
        EgomotionConfig(method="besl", manhattan=True, manhattan_smooth=True, codebook=400),
    ],
)
def test_egomotion_config_round_trips(config, tmp_path):
    assert EgomotionConfig.from_dict(config.to_dict()) == config
    for name in ("c.yaml", "c.json"):
        save_config(tmp_path / name, config)
        assert load_config(tmp_path / name, EgomotionConfig) == config


def test_point_to_plane_and_run_config_round_trip():
    p = PointToPlaneConfig(max_distance=120.0, kernel="huber", schedule_iterations=3)
    assert PointToPlaneConfig.from_dict(p.to_dict()) == p
    r = RunConfig(egomotion=EgomotionConfig(method="p2pl"), stride=2, max_frames=5)
    d = r.to_dict()
    assert d["egomotion"]["method"] == "p2pl" and d["max_frames"] == 5
    assert RunConfig.from_dict(d) == r


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("ng_mode", "fast"),
        ("es_backend", "gpu"),
        ("seed", -1),
        ("manhattan", "yes"),
        ("min_inlier_fraction", 1.5),
        ("min_distance_mm", 500.0),
    ],
)
def test_egomotion_config_refuses(field, value):
    with pytest.raises(ConfigError, match=field):
        EgomotionConfig(**{field: value})
    with pytest.raises(ConfigError, match=field):
        EgomotionConfig.from_dict({field: value})


def test_run_config_refuses():
    with pytest.raises(ConfigError, match="frame"):
        RunConfig(frame="lens")
    with pytest.raises(ConfigError, match="max_frames"):
        RunConfig(max_frames=1)
    with pytest.raises(ConfigError, match="manhattan_smooth"):
        RunConfig(egomotion=EgomotionConfig(manhattan_smooth=True))


def test_register_frame_gives_run_egomotion_path(walk):
    _, t = walk
    clouds = list(t.clouds_robot)
    cfg = EgomotionConfig(method="p2pl", prior="constant-velocity")
    ego = Egomotion(cfg, planar=True)
    steps = [ego.register_frame(c) for c in clouds]
    res = run_egomotion(clouds, cfg)
    assert [s.index for s in steps] == list(range(len(clouds)))
    assert steps[0].new_keyframe and np.array_equal(steps[0].pose_mm, np.eye(4))
    poses = np.array([s.pose_mm for s in steps])
    poses[:, :3, 3] /= 1000.0
    np.testing.assert_array_equal(poses, res.matrices)
    assert [s.degenerate for s in steps] == res.degenerate.tolist()
    assert [s.n_points for s in steps] == res.n_points.tolist()


def test_register_frame_needs_odometry_for_the_odometry_prior(walk):
    _, t = walk
    with pytest.raises(ConfigError, match="odometry"):
        Egomotion(EgomotionConfig(method="p2pl", prior="odometry"))
    ego = Egomotion(EgomotionConfig(method="p2pl", prior="odometry"), has_odometry=True)
    ego.register_frame(t.clouds_robot[0])
    with pytest.raises(ConfigError, match="frame 1"):
        ego.register_frame(t.clouds_robot[1])


def test_run_dataset_writes_and_config_repeats_the_run(walk, tmp_path):
    root, _ = walk
    out = tmp_path / "est.tum"
    run = run_dataset(
        root / "walk",
        {"method": "p2pl", "max_frames": 4},
        out,
        reference_out=tmp_path / "ref.tum",
        summary_out=tmp_path / "run.json",
    )
    assert run.config_path == tmp_path / "est.config.yaml" and run.config_path.exists()
    assert len(read_tum_trajectory(out)) == 4 and len(read_tum_trajectory(run.reference)) == 4
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["config"] == run.config.egomotion.to_dict()
    assert summary["run"]["max_frames"] == 4
    assert run.errors["final_error_m"] < 0.05
    again = run_dataset(root / "walk", run.config_path, tmp_path / "again.tum")
    assert again.config == run.config
    assert (tmp_path / "again.tum").read_bytes() == out.read_bytes()
    # a later layer overrides an earlier one
    other = run_dataset(
        root / "walk", [run.config_path, {"max_frames": 3}], tmp_path / "o.tum", config_out=None
    )
    assert len(other.result.poses) == 3 and other.config_path is None


def test_run_dataset_checks_outputs_before_work(walk, tmp_path):
    root, _ = walk
    data = root / "walk"
    with pytest.raises(ConfigError, match="is a folder"):
        run_dataset(data, None, tmp_path)
    with pytest.raises(ConfigError, match="does not exist"):
        run_dataset(data, None, tmp_path / "no" / "est.tum")
    an_input = next(p for p in data.rglob("*") if p.is_file())
    with pytest.raises(ConfigError, match=r"out .*: is one of the inputs"):
        run_dataset(data, None, an_input)
    with pytest.raises(ConfigError, match="also given as"):
        run_dataset(data, None, tmp_path / "a.tum", reference_out=tmp_path / "a.tum")
    with pytest.raises(ConfigError, match="method"):
        run_dataset(data, {"method": "slam"}, tmp_path / "b.tum")
    assert not any(tmp_path.iterdir())


def test_cli_config_file_with_override(walk, tmp_path):
    from cinav.cli import main

    root, _ = walk
    cfg = tmp_path / "c.json"
    save_config(cfg, RunConfig(egomotion=EgomotionConfig(method="besl"), max_frames=3))
    out = tmp_path / "e.tum"
    rc = main(["egomotion", "run", str(root / "walk"), "--config", str(cfg), "--out", str(out)])
    assert rc == 0 and len(read_tum_trajectory(out)) == 3
    written = load_config(tmp_path / "e.config.yaml", RunConfig)
    assert written.egomotion.method == "besl"
    args = ["egomotion", "run", str(root / "walk"), "--config", str(cfg), "--max-frames", "4"]
    assert main([*args, "--out", str(out)]) == 0
    assert len(read_tum_trajectory(out)) == 4
    bad = tmp_path / "bad.yaml"
    bad.write_text("method: slam\n")
    assert (
        main(["egomotion", "run", str(root / "walk"), "--config", str(bad), "--out", str(out)]) == 1
    )


def test_reliability_threshold_word_is_a_config_error():
    from cinav.tof.reliability import filter_points

    a = np.ones((144, 176))
    with pytest.raises(ConfigError, match="threshold"):
        filter_points(a, a, a, a, a, threshold="thesis-ish")


def test_run_dataset_in_memory_writes_nothing(walk, tmp_path):
    root, _ = walk
    before = sorted(p.name for p in (root / "walk").iterdir())
    run = run_dataset(root / "walk", {"method": "besl", "max_frames": 4}, None)
    assert run.trajectory is None and run.config_path is None and run.summary_path is None
    assert run.result.matrices.shape == (4, 4, 4) and run.errors is not None
    assert sorted(p.name for p in (root / "walk").iterdir()) == before


def test_reference_out_without_a_reference_fails_before_any_file(walk, tmp_path):
    import shutil

    root, _ = walk
    bare = tmp_path / "bare"
    shutil.copytree(root / "walk", bare)
    (bare / "poses_true.txt").unlink()
    out = tmp_path / "o"
    out.mkdir()
    with pytest.raises(ConfigError, match=r"reference_out: .* has no"):
        run_dataset(bare, {"max_frames": 3}, out / "e.tum", reference_out=out / "gt.tum")
    assert list(out.iterdir()) == []
