"""The robots-and-hose physics and the random starts (thesis 4.2.1, 4.3.1; our model)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import ConfigError, InputError
from cinav.hose.metrics import floor_curvature, hose_self_crossings, max_hose_strain
from cinav.hose.physics import HoseSimulator, PhysicsParams
from cinav.hose.state import HoseGeometry, HoseState
from cinav.hose.task import StartLimits, TaskParams, goal_reached, random_start

GEOM = HoseGeometry()


def wavy_state(amplitude: float = 0.9) -> HoseState:
    """Robots along -x, the hose a sine of turning angles between them (slack, no crossing)."""
    s = np.arange(GEOM.n_nodes - 1) * GEOM.segment_length_m
    ang = np.pi + amplitude * np.sin(2 * np.pi * s / 1.0)
    steps = GEOM.segment_length_m * np.column_stack([np.cos(ang), np.sin(ang)])
    hose = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    robots = np.column_stack([hose[list(GEOM.attach_nodes)], np.zeros(3)])
    return HoseState(t=0.0, robots=robots, hose=hose)


def test_params_are_checked():
    with pytest.raises(ConfigError, match="dt"):
        PhysicsParams(dt=0.0)
    with pytest.raises(ConfigError, match="robot_mass_kg"):
        PhysicsParams(robot_mass_kg=-1.0)
    with pytest.raises(ConfigError, match="projection_max_iter"):
        PhysicsParams(projection_max_iter=0)
    sim = HoseSimulator(wavy_state())
    with pytest.raises(InputError, match="setpoints"):
        sim.step(np.zeros((2, 2)))
    with pytest.raises(InputError, match="robot index"):
        sim.compass(3)


def test_state_must_be_a_feasible_rig():
    st = wavy_state()
    far = st.copy()
    far.robots[0, 0] += 0.05  # robot off its bearing node
    with pytest.raises(InputError, match="bearings"):
        HoseSimulator(far)
    stretched = HoseState(
        t=0.0,
        robots=np.array([[0.0, 0, 0], [-1.5, 0, 0], [-3.0, 0, 0]]),
        hose=np.column_stack([np.linspace(0, -3.0, GEOM.n_nodes), np.zeros(GEOM.n_nodes)]),
    )
    with pytest.raises(InputError, match="too far apart"):
        HoseSimulator(stretched)


@pytest.mark.parametrize(("dt", "duration"), [(0.002, 10.0), (0.005, 20.0), (0.01, 20.0)])
def test_chain_keeps_its_length_over_a_long_run(dt, duration):
    """Turns, stops and a taut hose: segment lengths stay exact, nothing blows up."""
    sim = HoseSimulator(random_start(7), PhysicsParams(dt=dt), random_state=0)
    every = max(1, round(0.1 / dt))
    strains = []
    for k in range(round(duration / (every * dt))):
        t = k * every * dt
        turn = 0.4 * np.sin(0.5 * t)
        sp = np.array([[0.1, turn], [0.06 * (t % 4 < 2), 0.0], [0.03, -turn]])
        state = sim.step(sp, every)
        assert np.isfinite(state.hose).all() and np.isfinite(state.attachment_force).all()
        strains.append(max_hose_strain(state.hose, GEOM))
    assert max(strains) < 1e-4
    assert state.t == pytest.approx(duration, abs=dt * every)
    # the robots stay on their bearings
    np.testing.assert_allclose(state.robots[:, :2], state.hose[list(GEOM.attach_nodes)])


def test_step_size_hardly_changes_the_motion():
    """The same 15 s at 1, 2, 5 and 10 ms: the robots converge as the step shrinks and stay
    within 3 mm of the 2 ms run (0.25 % of the 1.2 m the leader drives); the slack hose within
    1 cm everywhere at the default 5 ms, and at 10 ms within 1 cm for most nodes, where one
    fold may settle the other way (within 20 cm).

    (A slack hose dragged over a floor with stick-slip friction is sensitive to the step, the
    robots' positions much less. Measured with the large-angle bending: robots 1.1 mm between
    1 and 2 ms, 2.0 mm between 2 and 5 ms (first-order convergence; 0.5 mm with the quadratic
    bending alone, whose folds are softer); hose 4.5 mm at 5 ms; at 10 ms median 4.6 mm and
    one node 15 cm, a fold near the rear robot turning the other way — with the quadratic
    bending 7 cm.)
    """
    ends = []
    for dt in (0.001, 0.002, 0.005, 0.01):
        sim = HoseSimulator(random_start(1), PhysicsParams(dt=dt), random_state=0)
        sp = np.array([[0.08, 0.0], [0.05, 0.0], [0.03, 0.0]])
        ends.append(sim.step(sp, round(15.0 / dt)))
    fine, ref = ends[0], ends[1]

    def robot_gap(a, b):
        return np.abs(a.robots[:, :2] - b.robots[:, :2]).max()

    assert robot_gap(fine, ref) < robot_gap(ref, ends[2])  # converging as dt shrinks
    for end, hose_max in zip(ends[2:], (0.01, 0.2), strict=True):
        gap = np.hypot(*(ref.hose - end.hose).T)
        assert robot_gap(ref, end) < 0.003
        assert np.median(gap) < 0.01
        assert gap.max() < hose_max
        assert ref.attachment_force[0] == pytest.approx(end.attachment_force[0], abs=0.1)


def test_leader_drags_the_slack_hose_then_stalls_on_the_taut_hose():
    sim = HoseSimulator(wavy_state(), random_state=0)
    go = np.array([[0.1, 0.0], [0.0, 0.0], [0.0, 0.0]])
    start = sim.state
    slack = sim.step(go, 200)  # 1 s: 0.1 m of the 0.8 m of slack taken in
    assert slack.robot_velocity[0, 0] == pytest.approx(0.1, abs=1e-6)
    moved = np.hypot(*(slack.hose - start.hose).T)
    assert moved[1] > 0.05 and moved[15] > 1e-3  # the hose near the leader follows it ...
    # ... behind the held robot 1 only the bending relaxes against friction, as it does with
    # every robot held (the 1e-2 N m^2 cable springs back from this tight wave by ~6 cm)
    alone = HoseSimulator(wavy_state(), random_state=0).step(np.zeros((3, 2)), 200)
    np.testing.assert_allclose(slack.hose[21:], alone.hose[21:], atol=1e-3)
    # dragging the slack hose costs about the floor friction of the nodes that slide
    friction_half = PhysicsParams().hose_friction * 9.81 * 0.15 * 1.0
    assert 0.05 < slack.attachment_force[0] < friction_half
    taut = sim.step(go, 1200)  # 6 s more: S_1 is straight, robot 1's wheels hold it
    d01 = np.hypot(*(taut.robots[0, :2] - taut.robots[1, :2]))
    assert d01 == pytest.approx(1.0, abs=0.01)
    assert floor_curvature(taut)[0] < 0.02
    # the force rises to the wheels' limit (2 wheels x 1.5 N) and the leader stalls
    limit = 2 * PhysicsParams().wheel_force_max_n
    assert taut.attachment_force[0] == pytest.approx(limit, rel=0.02)
    assert taut.attachment_force[0] > 5 * slack.attachment_force[0]
    # stalled: under 2 % of its 0.1 m/s setpoint (what is left is the stiff cable behind
    # robot 1 still relaxing its bends, 1.4 mm/s after 7 s)
    assert abs(taut.robot_velocity[0, 0]) < 2e-3


def test_a_taut_hose_drags_a_robot_whose_wheels_cannot_hold_it():
    """Two robots pulling (2 x 3 N) win against the rear robot's brakes (3 N)."""
    p = PhysicsParams(dt=0.01)
    sim = HoseSimulator(random_start(3), p, random_state=0)
    sp = np.array([[0.1, 0.0], [0.1, 0.0], [0.0, 0.0]])
    before = sim.state
    after = sim.step(sp, 3000)  # 30 s
    assert after.robots[2, 0] - before.robots[2, 0] > 0.5  # dragged forward though told to stop
    assert floor_curvature(after)[1] < 0.02  # by a taut hose
    # it resists with its brakes (3 N) and, dragged at an angle, with its tyres' side grip;
    # the attachment force is the segments' pull, the cable's bending shear at the node
    # (EI / l^3 (D2^T D2 x), 0.2 N here) comes on top of it
    brakes = 2 * p.wheel_force_max_n
    grip = p.lateral_friction * (p.robot_mass_kg + 0.3 / 41) * 9.81
    x = after.hose
    shear = (
        p.hose_bending_stiffness / GEOM.segment_length_m**3 * np.hypot(*(x[-1] - 2 * x[-2] + x[-3]))
    )
    assert brakes * 0.98 < after.attachment_force[2] < np.hypot(brakes, grip) * 1.02 + shear


def test_differential_drive_tracks_its_setpoint_within_servo_limits():
    p = PhysicsParams()
    sim = HoseSimulator(wavy_state(), p, random_state=0)
    # first step: first-order response, dt / tau of the way
    st = sim.step(np.array([[0.1, 0.5], [0.0, 0.0], [0.0, 0.0]]))
    alpha = p.dt / p.servo_time_constant_s
    assert st.robot_velocity[0, 0] == pytest.approx(alpha * 0.1, rel=1e-6)
    assert st.robot_velocity[0, 1] == pytest.approx(alpha * 0.5, rel=1e-6)
    # after 8 time constants the setpoint is held, the hose does not turn the robot
    st = sim.step(np.array([[0.1, 0.5], [0.0, 0.0], [0.0, 0.0]]), 79)
    assert st.robot_velocity[0] == pytest.approx([0.1, 0.5], rel=1e-3)
    heading = 0.5 * (0.4 - p.servo_time_constant_s * (1 - np.exp(-8.0)))
    assert st.robots[0, 2] == pytest.approx(heading, abs=0.01)
    # wheel speeds are clipped one by one: v = 0.15, w = 3 -> wheels 0.2 and -0.03
    sim = HoseSimulator(wavy_state(), p, random_state=0)
    st = sim.step(np.array([[0.15, 3.0], [0.5, 0.0], [0.0, 0.0]]), 100)
    half = p.wheel_track_m / 2
    assert st.robot_velocity[0, 1] == pytest.approx((0.2 - (0.15 - 3.0 * half)) / (2 * half), 1e-3)
    assert st.robot_velocity[0, 0] == pytest.approx((0.2 + 0.15 - 3.0 * half) / 2, rel=1e-3)
    assert st.robot_velocity[1, 0] == pytest.approx(p.wheel_speed_max, rel=1e-3)


def test_a_hose_left_alone_comes_to_rest():
    sim = HoseSimulator(wavy_state(), random_state=0)
    sim.step(np.array([[0.1, 0.3], [0.05, 0.0], [0.0, 0.0]]), 400)
    assert np.abs(sim.hose_velocity).max() > 0.01
    stop = np.zeros((3, 2))
    rest = sim.step(stop, 200)  # 1 s
    hose_nodes = np.setdiff1d(np.arange(GEOM.n_nodes), GEOM.attach_nodes)
    assert np.abs(sim.hose_velocity[hose_nodes]).max() == 0.0  # Coulomb: stuck, not creeping
    assert np.abs(sim.hose_velocity).max() < 1e-8  # the robots' servos decay to rest
    later = sim.step(stop, 400)
    assert np.abs(later.hose - rest.hose).max() < 1e-9
    assert hose_self_crossings(later.hose) == 0


def test_same_seed_same_trajectory_and_compass():
    runs = []
    for seed in (5, 5, 6):
        sim = HoseSimulator(random_start(seed), random_state=seed)
        sim.step(np.array([[0.1, 0.2], [0.06, 0.0], [0.03, 0.0]]), 500)
        runs.append((sim.state, [sim.compass(i) for i in range(3)]))
    np.testing.assert_array_equal(runs[0][0].hose, runs[1][0].hose)
    assert runs[0][1] == runs[1][1]
    assert np.abs(runs[0][0].hose - runs[2][0].hose).max() > 0.01


def test_compass_disturbance_is_smooth_bounded_and_noisy():
    p = PhysicsParams()
    sim = HoseSimulator(wavy_state(), p, random_state=3)
    xs, ys = np.meshgrid(np.linspace(-1.2, 2.1, 67), np.linspace(-0.6, 0.6, 25))
    bias = sim.compass_bias(np.stack([xs, ys], -1))
    assert np.abs(bias).max() <= np.deg2rad(p.compass_bias_max_deg) + 1e-12
    assert np.abs(bias).max() > np.deg2rad(2.0)  # a real disturbance
    assert np.abs(np.diff(bias, axis=1)).max() < np.deg2rad(1.5)  # smooth: < 1.5 deg per 5 cm
    reads = np.array([sim.compass(1) for _ in range(400)])
    true = sim.state.robots[1, 2] + sim.compass_bias(sim.state.robots[1, :2])
    assert reads.mean() == pytest.approx(true, abs=np.deg2rad(0.15))
    assert reads.std() == pytest.approx(np.deg2rad(p.compass_noise_deg), rel=0.15)


def test_random_start_respects_the_task_statement_over_200_seeds():
    lim = StartLimits()
    radius = 0.5 * np.hypot(GEOM.robot_length_m, GEOM.robot_width_m)
    for seed in range(200):
        st = random_start(seed)
        r, h = st.robots, st.hose
        assert 0.0 <= r[0, 0] <= 0.3 and -0.3 <= r[0, 1] <= 0.3
        assert r[0, 0] > r[1, 0] > r[2, 0] >= -1.0  # leader ahead of robot 1, ahead of robot 2
        assert h[:, 0].min() >= -1.2 and h[:, 0].max() <= 2.1 and np.abs(h[:, 1]).max() <= 0.6
        assert max_hose_strain(h, GEOM) < 1e-9
        np.testing.assert_allclose(r[:, :2], h[list(GEOM.attach_nodes)], atol=1e-9)
        assert hose_self_crossings(h) == 0
        assert np.all(floor_curvature(st) <= lim.max_curvature)
        assert np.all(np.abs(r[:, 2]) <= lim.heading_spread)
        # no hose under another robot (the robot's own bearing stretch excepted)
        for i, node in enumerate(GEOM.attach_nodes):
            far = np.abs(np.arange(GEOM.n_nodes) - node) * GEOM.segment_length_m > 0.25
            assert np.hypot(*(h[far] - r[i, :2]).T).min() > 0.5 * GEOM.robot_width_m
        d = np.hypot(*(r[:, None, :2] - r[None, :, :2]).transpose(2, 0, 1))
        assert d[np.triu_indices(3, 1)].min() > 2 * radius
    np.testing.assert_array_equal(random_start(11).hose, random_start(11).hose)


def test_random_start_limits_and_goal():
    st = random_start(0, max_curvature=0.4)
    assert np.all(floor_curvature(st) <= 0.4)
    with pytest.raises(ConfigError, match="unknown"):
        random_start(0, leader_z=(0, 1))
    with pytest.raises(ConfigError, match="no starting configuration"):
        random_start(0, max_curvature=0.0, max_tries=20)
    assert TaskParams().goal_x == 1.8
    with pytest.raises(ConfigError, match="time_limit_s"):
        TaskParams(time_limit_s=0.0)
    assert not goal_reached(st)
    st.robots[0, 0] = 1.8
    assert goal_reached(st) and not goal_reached(st, goal_x=1.9)


def _deepest_in_a_footprint(state: HoseState, clear_arc: float = 0.12) -> float:
    """How deep (m) the floor hose (beyond ``clear_arc`` of every bearing) enters a robot."""
    arc = np.arange(GEOM.n_nodes) * GEOM.segment_length_m
    att = np.array(GEOM.attach_nodes)
    floor = ~(np.abs(arc[:, None] - arc[att][None, :]) <= clear_arc + 1e-9).any(axis=1)
    deepest = -np.inf
    for x, y, th in state.robots:
        rel = state.hose[floor] - [x, y]
        fwd = rel[:, 0] * np.cos(th) + rel[:, 1] * np.sin(th)
        lat = rel[:, 1] * np.cos(th) - rel[:, 0] * np.sin(th)
        depth = np.minimum(GEOM.robot_length_m / 2 - abs(fwd), GEOM.robot_width_m / 2 - abs(lat))
        deepest = max(deepest, depth.max())
    return deepest


@pytest.mark.parametrize("contact", [True, False])
def test_a_robot_pushes_the_hose_ahead_instead_of_driving_over_it(contact):
    """Start 0's rear robot drives 4 s into its own slack while the others wait."""
    state = random_start(0)
    assert _deepest_in_a_footprint(state) < 0  # the task's starts keep the hose clear
    sim = HoseSimulator(state, PhysicsParams(robot_hose_contact=contact), random_state=0)
    deepest = -np.inf
    for _ in range(40):
        state = sim.step(np.array([[0.0, 0.0], [0.0, 0.0], [0.08, 0.0]]), 20)
        deepest = max(deepest, _deepest_in_a_footprint(state))
    assert state.robots[2, 0] > random_start(0).robots[2, 0] + 0.2  # it did drive
    if contact:
        assert deepest < 1e-3  # the body pushed the cable (length projection: < 1 mm back)
        assert max_hose_strain(state.hose, GEOM) < 1e-4
    else:
        assert deepest > 0.03  # the model without contact lets the cable pass under the robot


def test_default_bending_stiffness_is_the_docstrings_estimate():
    """EI of a 1 cm PVC mains cable (PhysicsParams docstring): PVC sheath + slipping strands."""
    r = GEOM.hose_diameter_m / 2
    i_pvc = np.pi * r**4 / 4 - 2e-11  # less the three 2.5 mm^2 cores
    ei_cu = 150 * 117e9 * np.pi * 0.25e-3**4 / 64  # 150 wires of 0.25 mm bending alone
    estimate = 15e6 * i_pvc + ei_cu  # plasticised PVC, E = 15 MPa
    assert PhysicsParams().hose_bending_stiffness == pytest.approx(estimate, rel=0.05)
    with pytest.raises(ConfigError, match="robot_hose_contact"):
        PhysicsParams(robot_hose_contact=1)


def _turns_deg(hose: np.ndarray) -> np.ndarray:
    d = np.diff(hose, axis=0)
    a = np.arctan2(d[:, 1], d[:, 0])
    return np.degrees(np.abs(np.angle(np.exp(1j * np.diff(a)))))


def test_large_angle_bending_opens_a_fold_that_the_quadratic_energy_barely_resists():
    """A 150° fold: the moment (2 EI / l) tan(75°) = 7.5 EI / l against (EI / l) sin 150° =
    0.5 EI / l of the quadratic energy; in 0.2 s it opens to below 100° (quadratic: > 105°)."""
    seg = GEOM.segment_length_m
    k = np.arange(GEOM.n_nodes - 1)
    head = np.where((k >= 10) & (k < 20), np.pi - np.radians(150.0), np.pi)
    steps = seg * np.column_stack([np.cos(head), np.sin(head)])
    hose = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
    robots = np.column_stack([hose[list(GEOM.attach_nodes)], np.zeros(3)])
    opened = {}
    for large in (False, True):
        params = PhysicsParams(large_angle_bending=large)
        sim = HoseSimulator(HoseState(0.0, robots, hose), params, random_state=0)
        assert _turns_deg(sim.state.hose)[9] == pytest.approx(150.0, abs=0.5)
        opened[large] = _turns_deg(sim.step(np.zeros((3, 2)), 40).hose)[9]
    assert opened[True] < 100.0 < 105.0 < opened[False]


def test_large_angle_bending_stops_the_hairpin_of_episode_zero():
    """Episode (0, 0): the middle robot cruising into the slack ahead of it folded the cable
    into ±160° turns from one 5 cm segment to the next, crossing itself at 5.9 s, with the
    quadratic bending alone (the sharpest node four or more segments from a bearing beyond
    170°); with the large-angle bending it does not cross, and no such node turns beyond 150°
    (measured 138°: the robot's body still pushes the cable into a zig-zag, see the weak points
    in ``PhysicsParams.large_angle_bending``)."""
    from cinav.hose.episode import EpisodeConfig, run_episode
    from cinav.hose.metrics import EpisodeMetrics

    sharpest = {}
    for large in (False, True):
        seen = []
        update = EpisodeMetrics.update

        def spy(self, state, _seen=seen, _update=update):
            turns = _turns_deg(state.hose)  # turns[j] at node j + 1
            _seen.append(np.r_[turns[3:16], turns[23:36]].max())  # 4+ nodes from a bearing
            _update(self, state)

        params = PhysicsParams(large_angle_bending=large)
        cfg = EpisodeConfig(time_limit_s=7.0, physics_params=params)
        try:
            EpisodeMetrics.update = spy
            result = run_episode(cfg, (0, 0))
        finally:
            EpisodeMetrics.update = update
        sharpest[large] = max(seen)
        assert result.loops is not large
    assert sharpest[False] > 170.0 > 150.0 > sharpest[True]
