"""``cinav egomotion run`` and ``evaluate`` end to end on a short simulated ToF walk."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cinav.cli import main
from cinav.io.trajectory import planar_to_tum, read_tum_trajectory, write_tum_trajectory


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    from cinav.datasets.tof_walk import write_tof_walk
    from cinav.simulate.tof_walk import simulate_tof_travel

    t = simulate_tof_travel("125", "cw", 0, max_frames=8)
    root = tmp_path_factory.mktemp("ego")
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
    gt = planar_to_tum(t.true_poses, np.arange(len(t)) / 25.0)
    write_tum_trajectory(root / "gt.tum", gt.timestamps, gt.positions, gt.quaternions)
    return root, t


def test_run_then_evaluate(walk, capsys):
    root, _ = walk
    out = root / "est.tum"
    rc = main(
        [
            "egomotion",
            "run",
            str(root / "walk"),
            "--method",
            "p2pl",
            "--out",
            str(out),
            "--json",
            str(root / "run.json"),
            "--reference-out",
            str(root / "ref.tum"),
        ]
    )
    assert rc == 0
    est = read_tum_trajectory(out)
    assert len(est) == 8
    summary = json.loads((root / "run.json").read_text())
    assert summary["prior"] == "odometry" and summary["dof"] == "planar"
    assert summary["errors"]["final_error_m"] < 0.05
    ref = read_tum_trajectory(root / "ref.tum")
    np.testing.assert_allclose(
        ref.positions, read_tum_trajectory(root / "gt.tum").positions, atol=2e-4
    )
    rc = main(
        [
            "egomotion",
            "evaluate",
            "--reference",
            str(root / "gt.tum"),
            "--estimate",
            str(out),
            "--planar",
            "--json",
            str(root / "eval.json"),
        ]
    )
    assert rc == 0
    m = json.loads((root / "eval.json").read_text())
    for key in (
        "ate_rmse_m",
        "rpe_trans_m",
        "rpe_rot_deg",
        "mean_error_m",
        "accumulated_error_m",
        "final_error_m",
    ):
        assert np.isfinite(m[key])
    assert m["associated_frames"] == 8
    # the same trajectory evaluated by the run and by evaluate
    assert m["final_error_m"] == pytest.approx(summary["errors"]["final_error_m"], abs=2e-4)
    assert "ATE" in capsys.readouterr().out


def test_bad_input_is_one_line(walk, capsys, tmp_path):
    root, _ = walk
    rc = main(
        [
            "egomotion",
            "run",
            str(root / "walk"),
            "--method",
            "slam",
            "--out",
            str(tmp_path / "x.tum"),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("cinav: error:") and "method" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.tum").exists()
    rc = main(
        [
            "egomotion",
            "evaluate",
            "--reference",
            str(tmp_path / "none.tum"),
            "--estimate",
            str(tmp_path / "none.tum"),
        ]
    )
    assert rc == 1 and "none.tum" in capsys.readouterr().err


def test_camera_frame_output_differs_by_the_mount(walk, tmp_path):
    root, _ = walk
    args = ["egomotion", "run", str(root / "walk"), "--method", "p2pl", "--max-frames", "3"]
    assert main([*args, "--out", str(tmp_path / "robot.tum")]) == 0
    assert main([*args, "--out", str(tmp_path / "cam.tum"), "--frame", "camera"]) == 0
    robot = read_tum_trajectory(tmp_path / "robot.tum")
    cam = read_tum_trajectory(tmp_path / "cam.tum")
    # the camera's optical centre: 0.10 m ahead, 0.15 m right, 0.35 m up (the default mount)
    np.testing.assert_allclose(cam.positions[0] - robot.positions[0], [0.10, -0.15, 0.35],
                               atol=1e-9)  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "x.tum"), "--frame", "lens"]) == 1


def test_walls_option_runs_and_is_recorded(walk, tmp_path):
    root, _ = walk
    out, js = tmp_path / "w.tum", tmp_path / "w.json"
    args = ["egomotion", "run", str(root / "walk"), "--method", "p2pl", "--walls"]
    for extra in ([], ["--smooth"]):
        assert main([*args, *extra, "--out", str(out), "--json", str(js)]) == 0
        summary = json.loads(js.read_text())
        assert summary["walls"] is True and summary["smooth"] is bool(extra)
        assert len(read_tum_trajectory(out)) == 8
        assert summary["errors"]["final_error_m"] < 0.05
    rc = main([*args[:-1], "--smooth", "--out", str(out)])
    assert rc == 1


def test_run_with_a_som_codebook(walk):
    root, _ = walk
    out = root / "som.tum"
    args = ["egomotion", "run", str(root / "walk"), "--method", "es", "--codebook-kind", "som"]
    rc = main([*args, "--max-frames", "3", "--out", str(out), "--json", str(root / "som.json")])
    assert rc == 0 and len(read_tum_trajectory(out)) == 3
    summary = json.loads((root / "som.json").read_text())
    assert summary["config"]["codebook_kind"] == "som"
    assert main([*args[:-1], "kmeans", "--out", str(out)]) == 1
