"""MuJoCo (>= 4.0) as the second physics and the second renderer of the hose rig (chapter 4)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # read when mujoco is first imported
mujoco = pytest.importorskip("mujoco", reason="MuJoCo >= 4.0 is an optional extra")
if int(mujoco.__version__.split(".")[0]) < 4:
    pytest.skip(f"MuJoCo >= 4.0 needed, found {mujoco.__version__}", allow_module_level=True)

from cinav.errors import ConfigError, InputError  # noqa: E402
from cinav.hose.camera import OverheadCamera  # noqa: E402
from cinav.hose.metrics import floor_curvature, max_hose_strain  # noqa: E402
from cinav.hose.mujoco_backend import (  # noqa: E402
    MujocoHoseSimulator,
    MujocoLighting,
    compare_physics,
    mujoco_available,
    render_mujoco,
)
from cinav.hose.perception import perceive, true_curvature  # noqa: E402
from cinav.hose.physics import PhysicsParams  # noqa: E402
from cinav.hose.state import HoseGeometry, HoseState  # noqa: E402
from cinav.hose.task import random_start  # noqa: E402

GEOM = HoseGeometry()
_GL_OK, _GL_WHY = mujoco_available(rendering=True)
needs_gl = pytest.mark.skipif(not _GL_OK, reason=_GL_WHY)


def straight_state() -> HoseState:
    hose = np.column_stack([np.linspace(1.0, -1.0, GEOM.n_nodes), np.zeros(GEOM.n_nodes)])
    robots = np.column_stack([hose[list(GEOM.attach_nodes)], np.zeros(3)])
    return HoseState(t=0.0, robots=robots, hose=hose)


def test_start_is_the_given_state_and_bad_input_is_refused():
    start = random_start(5)
    sim = MujocoHoseSimulator(start, random_state=0)
    st = sim.state
    assert np.abs(st.hose - start.hose).max() < 1e-9
    assert np.abs(st.robots - start.robots).max() < 1e-9
    with pytest.raises(InputError, match="setpoints"):
        sim.step(np.zeros((2, 2)))
    with pytest.raises(InputError, match="n_steps"):
        sim.step(np.zeros((3, 2)), -1)
    with pytest.raises(InputError, match="i:"):
        sim.compass(3)
    moved = start.copy()
    moved.robots[1, 0] += 0.1  # robot 1 off its hose node
    with pytest.raises(InputError, match="bearings"):
        MujocoHoseSimulator(moved)


def test_robots_track_their_setpoints_and_hose_keeps_its_length():
    p = PhysicsParams()
    sim = MujocoHoseSimulator(random_start(2), p, random_state=0)
    sp = np.array([[0.08, 0.3], [0.05, 0.0], [0.03, -0.2]])
    st = sim.step(sp, 200)  # 1 s = 20 servo time constants; the hose is slack
    assert st.robot_velocity == pytest.approx(sp, abs=3e-3)
    # the first-order servo: the heading lags the yaw-rate step by one time constant
    turned = st.robots[:, 2] - random_start(2).robots[:, 2]
    assert turned[0] == pytest.approx(0.3 * (1.0 - p.servo_time_constant_s), abs=0.01)
    # the edge equalities hold the segments within a few per cent, slack or taut
    st = sim.step(np.array([[0.1, 0.0], [0.0, 0.0], [0.0, 0.0]]), 600)
    seg = np.linalg.norm(np.diff(st.hose, axis=0), axis=1)
    assert np.abs(seg / GEOM.segment_length_m - 1.0).max() < 0.03
    assert seg.sum() == pytest.approx(GEOM.hose_length_m, rel=0.01)
    assert np.abs(sim.node_heights - GEOM.hose_diameter_m / 2).max() < 2e-3  # on the floor


def test_a_taut_hose_drags_a_robot_whose_wheels_cannot_hold_it():
    """As for the default physics: two robots pulling (2 x 3 N) beat the rear one's brakes."""
    p = PhysicsParams(dt=0.01)
    sim = MujocoHoseSimulator(random_start(3), p, random_state=0)
    before = sim.state
    after = sim.step(np.array([[0.1, 0.0], [0.1, 0.0], [0.0, 0.0]]), 2000)  # 20 s
    assert after.robots[2, 0] - before.robots[2, 0] > 0.3  # dragged though told to stop
    assert floor_curvature(after)[1] < 0.03  # by a taut hose
    assert max_hose_strain(after.hose) < 0.03  # that the edge equalities keep near its length
    brakes = 2 * p.wheel_force_max_n
    grip = p.lateral_friction * (p.robot_mass_kg + 0.3 / 41) * 9.81
    assert brakes * 0.9 < after.attachment_force[2] < np.hypot(brakes, grip) * 1.1


def test_compare_physics_agrees_with_the_default_model():
    r = compare_physics(seed=1, seconds=5.0)
    assert r["robot_distance_max"] < 0.05
    assert r["hose_distance_mean"] < 0.05
    assert r["strain_mujoco_max"] < 0.03
    for key in ("force_default", "force_mujoco"):
        assert np.all(np.array(r[key]["peak"]) >= np.array(r[key]["mean"]))


def test_same_seed_same_compass_field_as_default_physics():
    from cinav.hose.physics import HoseSimulator

    start = random_start(4)
    a = MujocoHoseSimulator(start, random_state=7)
    b = HoseSimulator(start, random_state=7)
    # the same field (first draws), then the same noise draws
    assert a.compass(1) == pytest.approx(b.compass(1), abs=1e-12)


@needs_gl
def test_render_shape_determinism_and_blue_robots():
    st = random_start(6)
    img = render_mujoco(st, rng=3)
    assert img.shape == (480, 640, 3) and img.dtype == np.uint8
    assert np.array_equal(img, render_mujoco(st, rng=3))
    assert not np.array_equal(img, render_mujoco(st, rng=4))  # the noise differs
    cam = OverheadCamera()
    uv = cam.project(np.column_stack([st.robots[:, :2], np.full(3, GEOM.robot_height_m)]))
    for u, v in np.round(uv).astype(int):
        # most of the roof around the robot's centre is blue (the caster and hose cover a part)
        win = img[v - 6 : v + 7, u - 6 : u + 7].reshape(-1, 3).astype(int)
        blue = (win[:, 2] > win[:, 0] + 60) & (win[:, 2] > win[:, 1] + 40)
        assert blue.mean() > 0.5
    floor = img[20:60, 300:340].reshape(-1, 3).mean(axis=0)
    assert floor.min() > 120 and floor[2] < floor[0]  # bright, yellowish floor


@needs_gl
def test_perception_finds_three_robots_and_two_straight_segments():
    st = straight_state()
    p = perceive(render_mujoco(st, rng=0))
    assert p.found.all()
    assert all(seg is not None for seg in p.segments)
    # a straight hose reads far below Algorithm 4.2's "fast" threshold (0.15); the skeleton's
    # fork into the shadow of the hose climbing onto the casters over-reads it by ~0.02 (true
    # 0.0225 in the image, 0 on the floor)
    c_img, _ = true_curvature(st)
    assert np.all(p.curvature < 0.06) and np.all(p.curvature_floor < 0.03)
    assert np.abs(p.curvature - c_img).max() < 0.035


def test_lighting_is_checked():
    with pytest.raises(ConfigError, match="ambient"):
        MujocoLighting(ambient=1.5)
    with pytest.raises(InputError, match="lighting"):
        render_mujoco(straight_state(), lighting=(0.5, 0.1, 0.5))
