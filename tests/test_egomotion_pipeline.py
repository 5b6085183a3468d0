"""The Algorithm 3.1 pipeline end to end on a short simulated ToF walk (first straight metre)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav import ConfigError, InputError
from cinav.egomotion.pipeline import EgomotionConfig, run_egomotion
from cinav.simulate.tof_walk import simulate_tof_travel


@pytest.fixture(scope="module")
def walk():
    t = simulate_tof_travel("125", "cw", 0, max_frames=8)
    frames = [(t.amplitudes[i], t.distances[i], t.x[i], t.y[i], t.z[i]) for i in range(8)]
    return t, frames


@pytest.mark.parametrize("method", ["besl", "es"])
def test_forward_motion_is_tracked(walk, method):
    truth, frames = walk
    r = run_egomotion(frames, EgomotionConfig(method=method, codebook=200))
    assert r.poses.shape == (8, 3) and np.isfinite(r.poses).all()
    assert not r.degenerate.any()
    np.testing.assert_array_equal(r.poses[0], [0.0, 0.0, 0.0])
    # the robot drives ~0.8 m straight ahead: the estimate must move forward by about that
    # (a wrong composition convention would move it backwards), with bounded lateral drift
    true_x = truth.true_poses[-1, 0]
    assert 0.75 * true_x < r.poses[-1, 0] < 1.25 * true_x, r.poses[-1]
    assert abs(r.poses[-1, 1] - truth.true_poses[-1, 1]) < 0.25 * true_x


def test_degenerate_frames_do_not_break_the_run(walk):
    _, frames = walk
    empty = tuple(np.zeros_like(a) for a in frames[0])
    r = run_egomotion([frames[0], empty, frames[1]], EgomotionConfig(method="besl"))
    assert r.degenerate.tolist() == [False, True, False]
    assert np.isfinite(r.poses).all()
    with pytest.raises(ConfigError, match="method"):
        EgomotionConfig(method="slam")


def test_point_to_plane_with_odometry_beats_odometry(walk):
    from cinav.datasets.depth_sequence import planar_to_matrices

    truth, frames = walk
    odo = planar_to_matrices(truth.odometry)
    r = run_egomotion(frames, EgomotionConfig(method="p2pl", prior="odometry"), odometry=odo)
    assert r.prior == "odometry" and r.dof == "planar"
    err = np.linalg.norm(r.poses[:, :2] - truth.true_poses[:, :2], axis=1)
    odo_err = np.linalg.norm(truth.odometry[:, :2] - truth.true_poses[:, :2], axis=1)
    assert err.max() < 30.0  # mm, over ~0.8 m
    assert err.mean() <= odo_err.mean() + 5.0
    assert np.isfinite(r.observability[1:]).all()
    assert np.allclose(r.matrices[:, :2, 3] * 1000, r.poses[:, :2])


def test_odometry_prior_needs_odometry(walk):
    _, frames = walk
    with pytest.raises(ConfigError, match="odometry"):
        run_egomotion(frames[:2], EgomotionConfig(method="p2pl", prior="odometry"))
    with pytest.raises(ConfigError, match="prior"):
        EgomotionConfig(prior="kalman")


def test_a_wall_only_frame_is_flagged_and_the_prior_is_used():
    rng = np.random.default_rng(0)
    k = 3000
    wall = np.column_stack(
        [rng.uniform(500, 4000, k), np.full(k, 1200.0), rng.uniform(50, 2000, k)]
    )
    clouds = [wall, wall - [100.0, 0.0, 0.0], wall - [200.0, 0.0, 0.0]]
    r = run_egomotion(clouds, EgomotionConfig(method="p2pl", prior="constant-velocity"))
    assert r.degenerate[1:].all()  # forward motion along a bare wall is unobservable
    assert (r.observability[1:] < 1e-3).all()
    assert np.isfinite(r.poses).all()


def test_camera_path_swings_out_on_a_right_turn():
    # robot turning on the spot to the right (CW): the camera, right of the axis, moves back
    from cinav.tof.mount import Mount

    rng = np.random.default_rng(0)
    k = 2000
    u, h = rng.uniform(-500, 3000, (2, k)), rng.uniform(50, 2000, (3, k))
    room = np.concatenate([
        np.column_stack([np.full(k, 3000.0), rng.uniform(-2000, 2000, k), h[0]]),
        np.column_stack([u[0], np.full(k, 1500.0), h[1]]),
        np.column_stack([u[1], np.full(k, -1500.0), h[2]]),
    ])  # fmt: skip
    th = np.radians(-10.0)
    R = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
    clouds = [room, room @ R]  # seen from a robot turned by -10°: p' = R(-θ)·p
    odo = np.tile(np.eye(4), (2, 1, 1))
    odo[1, :2, :2] = [[np.cos(np.radians(-9.0)), -np.sin(np.radians(-9.0))],
                      [np.sin(np.radians(-9.0)), np.cos(np.radians(-9.0))]]  # fmt: skip
    r = run_egomotion(clouds, EgomotionConfig(method="p2pl", prior="odometry"), odometry=odo)
    assert r.poses[1, 2] == pytest.approx(-10.0, abs=0.3)  # the walls correct odometry's -9°
    assert np.hypot(*r.poses[1, :2]) < 5.0  # the robot turned on the spot
    cam = r.camera_matrices(Mount())
    moved = cam[1, :2, 3] - cam[0, :2, 3]
    assert np.linalg.norm(moved) > 0.015  # the camera swung on its 0.18 m lever
    assert moved[0] < 0  # ... backwards


def test_a_malformed_frame_names_its_index():
    from cinav.errors import InputError

    good = np.zeros((60, 3))
    with pytest.raises(InputError, match="frame 1: expected an \\(n, 3\\) cloud"):
        run_egomotion([good, np.zeros((60, 2))], EgomotionConfig(method="p2pl"))


# --- the walls' heading (cinav.egomotion.manhattan) --------------------------------------------


def _wall_normals(rng, heading_deg: float, n: int = 600, clutter: int = 0) -> np.ndarray:
    """Normals of two perpendicular walls seen from a robot at ``heading_deg``, plus noise."""
    world = np.radians(rng.choice([0.0, 90.0], size=n) + rng.normal(0.0, 3.0, n))
    phi = np.concatenate([world - np.radians(heading_deg), rng.uniform(-np.pi, np.pi, clutter)])
    out = np.column_stack([np.cos(phi), np.sin(phi), rng.normal(0.0, 0.05, len(phi))])
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def test_wall_orientation_reads_the_heading_modulo_90_degrees_through_clutter():
    from cinav.egomotion.manhattan import wall_orientation

    rng = np.random.default_rng(0)
    for heading in (0.0, 12.0, -33.0, 100.0):
        alpha, conc, k = wall_orientation(_wall_normals(rng, heading, clutter=300))
        expected = (-heading + 45.0) % 90.0 - 45.0
        assert abs(np.degrees(alpha) - expected) < 0.5
        assert 0.4 < conc < 0.9 and k > 300
    floor = np.tile([0.0, 0.0, 1.0], (50, 1))
    assert wall_orientation(floor) == (0.0, 0.0, 0)


def test_manhattan_heading_removes_a_drift_and_ignores_frames_without_walls():
    from cinav.egomotion.manhattan import ManhattanHeading

    rng = np.random.default_rng(1)
    filt = ManhattanHeading()
    true = np.radians(np.concatenate([np.zeros(20), np.linspace(0, 90, 10), np.full(70, 90.0)]))
    drift = np.radians(0.1) * np.arange(len(true))  # the registration's heading drifts 10°
    est, fused = true[0], []
    for i, th in enumerate(true):
        if i:
            est += (th - true[i - 1]) + np.radians(0.1)  # each step's error
        normals = _wall_normals(rng, np.degrees(th)) if i % 3 else np.zeros((0, 3))
        est = filt.update(est, normals)
        fused.append(est)
    err = np.degrees(np.asarray(fused) - true)
    assert np.degrees(drift[-1]) > 9.0
    assert abs(err[-1]) < 1.0 and np.abs(err).max() < 2.0
    assert filt.corrections > 40


def test_manhattan_run_on_a_simulated_walk_holds_the_heading():
    """First 100 frames of room 125 CW (two corners), p2pl + odometry: heading error max 3.1°,
    final 1.75° without the walls; with them max 1.2°, final 0.2° (measured)."""
    from cinav.datasets.depth_sequence import planar_to_matrices
    from cinav.egomotion.pipeline import default_config

    walk = simulate_tof_travel("125", "cw", 0, max_frames=100)
    odo = planar_to_matrices(walk.odometry)
    err = {}
    for walls in (False, True):
        cfg = default_config(True, method="p2pl", prior="odometry", manhattan=walls)
        res = run_egomotion(walk.clouds_robot, cfg, odometry=odo, planar=True)
        err[walls] = np.abs(res.poses[:, 2] - walk.true_poses[:, 2])
    assert err[True].max() < 2.0 < err[False].max()
    assert err[True][-1] < 0.5 < 1.0 < err[False][-1]


def test_manhattan_smoother_spreads_a_late_correction_over_the_blind_stretch():
    """Frames 10-39 see no wall while each step adds 0.2° of error (a turn taken blind, σ 1°
    per step assumed); the walls at frame 40 correct the filter at once, and the smoother
    spreads the correction back: the headings of the blind stretch are then better."""
    from cinav.egomotion.manhattan import ManhattanHeading

    rng = np.random.default_rng(2)
    filt = ManhattanHeading(init_frames=3)
    true = np.radians(np.full(60, 30.0))
    est, fused = true[0], []
    for i in range(60):
        blind = 10 <= i < 40
        est += np.radians(0.2) if blind else 0.0
        normals = np.zeros((0, 3)) if blind else _wall_normals(rng, 30.0)
        est = filt.update(est, normals, step_sigma_deg=1.0 if blind else 0.05)
        fused.append(est)
    err_f = np.degrees(np.asarray(fused) - true)
    err_s = np.degrees(filt.smoothed() - true)
    assert len(filt.history) == 60
    assert err_f[39] > 5.0 and abs(err_f[45]) < 1.0  # the filter: late, then corrected
    blind = slice(10, 40)
    assert np.abs(err_s[blind]).mean() < 0.5 * np.abs(err_f[blind]).mean()
    assert np.abs(err_s[45:]).max() < 1.0


def test_warm_started_400_codevectors_do_not_freeze_the_motion():
    """Warm-started Neural Gas with 400 codevectors: the ES must still see the 116 mm steps
    (with λ starting at 1 the codebook kept the previous frame's shape: steps read as ~35 mm)."""
    walk = simulate_tof_travel("125", "cw", 0, max_frames=12)
    cfg = EgomotionConfig(method="es", codebook=400, prior="none")
    res = run_egomotion(walk.clouds_robot, cfg, planar=True)
    est = np.diff(res.poses[:, 0])
    true = np.diff(walk.true_poses[:, 0])
    assert abs(np.mean(est - true)) < 30.0  # mm per step, along the walk


@pytest.mark.parametrize("method", ["es", "es-p2pl"])
def test_preparing_ahead_in_a_thread_gives_the_same_path_to_the_bit(walk, method):
    from cinav.datasets.depth_sequence import planar_to_matrices

    truth, frames = walk
    cfg = EgomotionConfig(method=method, codebook=100)
    odo = planar_to_matrices(truth.odometry) if method == "es-p2pl" else None
    seen: list[int] = []
    ahead = run_egomotion(frames, cfg, odometry=odo, prepare_ahead=True, progress=seen.append)
    inline = run_egomotion(frames, cfg, odometry=odo, prepare_ahead=False)
    assert seen == list(range(len(frames)))
    np.testing.assert_array_equal(ahead.matrices, inline.matrices)
    np.testing.assert_array_equal(ahead.degenerate, inline.degenerate)
    np.testing.assert_array_equal(ahead.n_points, inline.n_points)
    assert ahead.codebook_seconds > 0 and inline.codebook_seconds > 0


def test_preparing_ahead_is_refused_with_the_warm_start_and_checked(walk):
    from cinav.egomotion.odometry import Egomotion

    _, frames = walk
    warm = EgomotionConfig(method="es", codebook=50, ng_warm_start=True)
    with pytest.raises(ConfigError, match="warm start"):
        run_egomotion(frames[:3], warm, prepare_ahead=True)
    ego = Egomotion(warm)
    assert not ego.prepares_ahead
    with pytest.raises(ConfigError, match="frame 1 cannot be prepared before frame 0"):
        ego.prepare(frames[1], 1)
    ego.register_frame(frames[0])
    cold = Egomotion(EgomotionConfig(method="es", codebook=50))
    assert cold.prepares_ahead
    later = cold.prepare(frames[2], 2)
    with pytest.raises(ConfigError, match="frame 0 was given frame 2's preparation"):
        cold.register_frame(frames[2], prepared=later)
    # a run whose frames fail in the worker thread names the frame, as inline
    with pytest.raises(InputError, match="frame 1"):
        bad = [frames[0], np.zeros((4, 2))]
        run_egomotion(bad, EgomotionConfig(method="es"), prepare_ahead=True)
