"""Navigation (thesis 3.4's future work): EKF, particle filter, NEES, registration, pose graph."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import CinavError, ConfigError
from cinav.navigation import (
    NavigationConfig,
    PlanarEKF,
    PlanarParticleFilter,
    chi2_band,
    consistency,
    nees,
    prepare_cloud,
    register_pair,
    verify_loop,
)
from cinav.navigation.ekf import compose, relative


def _wall(x0, x1, y0, y1, step=20.0):
    """Points (mm) of a vertical wall from (x0, y0) to (x1, y1), 0.1–2 m high."""
    n = int(np.hypot(x1 - x0, y1 - y0) / step) + 1
    s = np.linspace(0, 1, n)
    z = np.arange(100.0, 2000.0, step)
    S, Z = np.meshgrid(s, z)
    return np.column_stack([x0 + (x1 - x0) * S.ravel(), y0 + (y1 - y0) * S.ravel(), Z.ravel()])


def _corridor():
    return np.vstack([_wall(-3000, 3000, 1200, 1200), _wall(-3000, 3000, -1200, -1200)])


def _room():
    return np.vstack([_wall(-2000, 3000, 1500, 1500), _wall(3000, 3000, -2500, 1500),
                      _wall(-2000, 3000, -2500, -2500), _wall(1000, 1000, 500, 1500)])  # fmt: skip


def _moved(points, step):
    """The points seen from a robot that moved by ``step`` (x mm, y mm, θ rad)."""
    c, s = np.cos(step[2]), np.sin(step[2])
    d = points[:, :2] - step[:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], points[:, 2]])


def test_ekf_straight_line_gives_the_analytic_covariance():
    # no heading noise: each step fuses to S = (Q⁻¹ + R⁻¹)⁻¹, and n steps add up to n·S
    Q = np.diag([0.04, 0.01, 0.0])
    R = np.diag([0.01, 0.04, 0.0])
    ekf = PlanarEKF()
    for _ in range(5):
        est = ekf.step(
            [0.5, 0.0, 0.0], Q + 1e-12 * np.eye(3), [0.5, 0.0, 0.0], R + 1e-12 * np.eye(3)
        )
    np.testing.assert_allclose(est.covariance[:2, :2], 5 * np.diag([0.008, 0.008]), atol=1e-9)
    np.testing.assert_allclose(est.pose, [2.5, 0.0, 0.0], atol=1e-12)


def test_particle_filter_agrees_with_the_ekf():
    Q, R = np.diag([0.01, 0.004, 0.002]), np.diag([0.004, 0.01, 0.001])
    ekf, pf = PlanarEKF(), PlanarParticleFilter(4000, random_state=1)
    for k in range(4):
        u = np.array([0.4, 0.0, 0.1])
        z = u + np.array([0.02, -0.01, 0.01]) * (-1) ** k
        e, p = ekf.step(u, Q, z, R), pf.step(u, Q, z, R)
    np.testing.assert_allclose(p.pose, e.pose, atol=0.02)
    np.testing.assert_allclose(p.covariance, e.covariance, atol=0.15 * np.abs(e.covariance).max())


def test_degenerate_step_inflates_only_the_unobservable_direction():
    cfg = NavigationConfig()
    a = prepare_cloud(_corridor(), cfg)
    step = np.array([300.0, 40.0, 0.02])
    b = prepare_cloud(_moved(_corridor(), step), cfg)
    r = register_pair(b, a, np.array([0.25, 0.0, 0.0]), cfg)
    sd = np.sqrt(np.diag(r.covariance))
    assert r.ok and r.observability < 1e-3
    assert sd[0] > 1.0  # along the corridor: the cap's metres, not millimetres
    assert sd[1] < 0.005 and sd[2] < np.radians(0.5)
    assert abs(r.step[1] - 0.04) < 0.005 and abs(r.step[2] - 0.02) < 0.003
    # a room constrains every direction and finds the whole step
    room = prepare_cloud(_room(), cfg)
    r2 = register_pair(prepare_cloud(_moved(_room(), step), cfg), room, np.array([0.25, 0, 0]), cfg)
    assert np.all(np.abs(r2.step - [0.3, 0.04, 0.02]) < [0.005, 0.005, 0.003])
    assert np.sqrt(r2.covariance[0, 0]) < 0.01


def test_wrong_loop_closure_with_a_bad_fit_is_rejected():
    cfg = NavigationConfig()
    room = prepare_cloud(_room(), cfg)
    other = prepare_cloud(_moved(_room(), np.array([0.0, 0.0, np.pi / 2])) * [1.3, 0.8, 1.0], cfg)
    v = verify_loop(other, room, [np.zeros(3)], cfg)
    assert not v.accepted
    good = verify_loop(prepare_cloud(_moved(_room(), np.array([100.0, 50.0, 0.05])), cfg), room,
                       [np.zeros(3)], cfg)  # fmt: skip
    assert good.accepted
    assert np.all(np.abs(good.registration.step - [0.1, 0.05, 0.05]) < 0.005)


def test_nees_by_hand_and_the_chi2_band():
    e = nees([[1.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]], [np.diag([0.25, 1.0, 1.0])])
    assert e[0] == pytest.approx(4.0)
    lo, hi = chi2_band(3, 1)
    assert lo == pytest.approx(0.2158, abs=1e-3) and hi == pytest.approx(9.3484, abs=1e-3)
    rng = np.random.default_rng(0)
    runs = [np.sum(rng.standard_normal((200, 3)) ** 2, axis=1) for _ in range(20)]
    rep = consistency(runs)
    assert 2.7 < rep.mean_nees < 3.3 and rep.inside_fraction > 0.85


def test_square_with_one_loop_closure_is_corrected():
    pytest.importorskip("gtsam", reason="the pose graph needs gtsam (cinav[navigation])")
    from cinav.navigation.slam import PoseGraph

    S = np.diag([0.01**2, 0.01**2, np.radians(0.5) ** 2])
    truth = [np.zeros(3)]
    steps = [np.array([1.0, 0.0, 0.0])] * 3 + [np.array([1.0, 0.0, np.pi / 2])]
    steps = steps * 4
    for s in steps:
        truth.append(compose(truth[-1], s))
    g = PoseGraph()
    g.add_node(np.zeros(3))
    est = [np.zeros(3)]
    for k, s in enumerate(steps):
        biased = s + np.array([0.0, 0.0, 0.03])  # a heading drift the odometry cannot see
        est.append(compose(est[-1], biased))
        g.add_node(est[-1])
        g.add_step(k, k + 1, biased, S)
        g.update()
    before = np.linalg.norm(g.pose(len(steps))[:2] - truth[-1][:2])
    g.add_loop(0, len(steps), relative(truth[0], truth[-1]), S)
    g.update()
    poses, covs = g.optimize()
    after = np.linalg.norm(poses[-1, :2] - truth[-1][:2])
    assert before > 1.0 and after < 0.1  # the Huber kernel gives in a little to the bias
    assert covs.shape == (len(steps) + 1, 3, 3)


def test_bad_config_is_a_cinav_error():
    with pytest.raises(ConfigError, match="filter"):
        NavigationConfig(filter="ukf")
    with pytest.raises(CinavError):
        NavigationConfig(min_distance_mm=500.0)
    with pytest.raises(CinavError, match="u"):
        PlanarEKF().step([1.0, 0.0], np.eye(3))
    assert NavigationConfig.from_dict(NavigationConfig(filter="pf").to_dict()).filter == "pf"


def test_bias_states_make_a_biased_odometry_consistent():
    # Monte Carlo over walks whose odometry has per-walk scale/turn/drift errors drawn from
    # the model's own prior, with a registration that sees the heading only coarsely:
    # the bias EKF's run-averaged NEES lies in the χ² band, the white-noise EKF's does not
    from cinav.navigation.bias import BiasEKF
    from cinav.navigation.odometry import OdometryModel

    model = OdometryModel(0.01, 0.199, 0.004, 0.003, 0.149, 0.002)
    R = np.diag([0.05**2, 0.05**2, np.radians(2.0) ** 2])
    rng = np.random.default_rng(3)
    runs = {"bias": [], "white": []}
    for _ in range(15):
        b = np.array([1.0, 1.0, 0.0]) + rng.standard_normal(3) * [0.01, 0.199, 0.004]
        bias, white, x = BiasEKF(model), PlanarEKF(), np.zeros(3)
        e = {"bias": [], "white": []}
        for k in range(50):
            m = np.array([0.12, 0.3 if k % 10 < 3 else 0.0])  # straights and turns
            u, _, Q = model.step(m, b)
            s = u + rng.multivariate_normal(np.zeros(3), Q)  # the true step
            x = compose(x, s)
            z = s + rng.multivariate_normal(np.zeros(3), R)
            for name, f in (("bias", bias), ("white", white)):
                if name == "bias":
                    est = f.step(m, z, R)
                else:
                    uw, Qw = model.white(m)
                    est = f.step(uw, Qw, z, R)
                e[name].append(nees(x[None], est.pose[None], est.covariance[None])[0])
        for name in runs:
            runs[name].append(np.array(e[name]))
    lo, hi = chi2_band(3, 15)
    assert lo < consistency(runs["bias"]).mean_nees < hi
    assert consistency(runs["white"]).mean_nees > hi


def _columns(x0: float, x1: float) -> np.ndarray:
    """A corridor seen from x0…x1 (robot frame, mm) with a 0.3 m column every metre on each
    side: periodic, so a view 1 m further on is the same view."""
    pts = [_wall(x0, x1, 1200, 1200, 40.0), _wall(x0, x1, -1200, -1200, 40.0)]
    for c in np.arange(np.floor(x0 / 1000) * 1000, x1 + 1, 1000.0):
        for y0, y1, yi in ((600, 1200, 600), (-1200, -600, -600)):
            pts += [_wall(c, c, y0, y1, 40.0), _wall(c, c + 300, yi, yi, 40.0),
                    _wall(c + 300, c + 300, y0, y1, 40.0)]  # fmt: skip
    p = np.vstack(pts)
    return p[(p[:, 0] >= x0) & (p[:, 0] <= x1)]


def test_ambiguous_loop_in_a_self_similar_corridor_is_rejected():
    """Two guesses converge to two good fits 1 m apart: the scene cannot tell which is the
    loop, so it is refused; with one guess, or two that reach the same fit, it is accepted."""
    cfg = NavigationConfig(target_points=100_000)  # every voxel of the synthetic scene
    place = prepare_cloud(_columns(-4000.0, 4000.0), cfg)
    here = prepare_cloud(_columns(-3000.0, 3000.0), cfg)  # at the place, or 1 m on
    assert verify_loop(here, place, [np.zeros(3)], cfg).accepted
    two = verify_loop(here, place, [np.zeros(3), np.array([1.0, 0.0, 0.0])], cfg)
    assert not two.accepted and two.reason.startswith("ambiguous"), two.reason
    same = verify_loop(here, place, [np.zeros(3), np.array([0.05, 0.02, 0.01])], cfg)
    assert same.accepted, same.reason


def test_floor_returns_are_left_out_of_the_registration():
    """A frame of nothing but floor returns (z 11–19 mm, as where the walls are out of range)
    is unusable: it would match at any pose."""
    cfg = NavigationConfig()
    rng = np.random.default_rng(0)
    floor = np.column_stack([rng.uniform(880, 1070, 300), rng.uniform(-400, 400, 300),
                             rng.uniform(11, 19, 300)])  # fmt: skip
    assert not prepare_cloud(floor, cfg).usable
    room = prepare_cloud(np.vstack([_room(), floor]), cfg)
    assert room.usable and room.points[:, 2].min() >= cfg.floor_mm
    with pytest.raises(ConfigError, match="floor_mm"):
        NavigationConfig(floor_mm=-1.0)
