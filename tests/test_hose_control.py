"""The control heuristic (Algorithm 4.2) and the robots' firmware."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cinav.errors import ConfigError, InputError
from cinav.hose.control import (
    Controller,
    ControlParams,
    RobotFirmware,
    ScriptedHand,
    follower_speed,
    wrap_angle,
)
from cinav.hose.radio import Channel, Transmitter, encode

NO_REFRESH = ControlParams(refresh_frames=0)


# --- Algorithm 4.2 step 3(a) -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("c", "level"),
    [
        (0.0, "fast"),
        (0.11, "fast"),  # figure 4.5c
        (0.15, "fast"),  # c <= 0.15: stretched too much
        (math.nextafter(0.15, 1.0), "cruise"),  # 0.15 < c < 0.30
        (0.24, "cruise"),  # figure 4.5d
        (math.nextafter(0.30, 0.0), "cruise"),
        (0.30, "stop"),  # c >= 0.30: shrunk too much
        (0.32, "stop"),  # figure 4.5e
        (0.67, "stop"),  # figure 4.5b
        (math.inf, "stop"),
    ],
)
def test_follower_speed_thresholds(c, level):
    assert follower_speed(c) == level


def test_follower_speed_with_tuned_thresholds():
    p = ControlParams(stretched_max=0.10, shrunk_min=0.40)
    assert [follower_speed(c, p) for c in (0.10, 0.15, 0.35, 0.40)] == [
        "fast",
        "cruise",
        "cruise",
        "stop",
    ]


@pytest.mark.parametrize("c", [float("nan"), -0.01, "0.2", None])
def test_follower_speed_refuses(c):
    with pytest.raises(InputError, match="c:"):
        follower_speed(c)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"stretched_max": 0.3, "shrunk_min": 0.3}, "stretched_max"),
        ({"speed_fast": 0.04}, "speed_stop, speed_cruise, speed_fast"),
        ({"speed_cruise": -0.1}, "speed_cruise"),
        ({"leader_speed": "slow"}, "leader_speed"),
        ({"unseen": "panic"}, "unseen"),
        ({"refresh_frames": -1}, "refresh_frames"),
        ({"frame_period_s": 0.0}, "frame_period_s"),
    ],
)
def test_control_params_refuse(kwargs, word):
    with pytest.raises(ConfigError, match=word):
        ControlParams(**kwargs)


# --- the controller ----------------------------------------------------------------------------


def test_controller_commands_speeds_from_curvatures():
    ctl = Controller(NO_REFRESH)
    heading = math.radians(20)
    cmds = ctl.step(np.array([0.11, 0.67]), heading)
    assert cmds == [
        (1, "MORAE", ""),  # the leader cruises
        (2, "MORFA", ""),  # c1 = 0.11: the 2nd robot shrinks the stretched segment
        (3, "MORST", ""),  # c2 = 0.67: the 3rd robot waits
        (1, "MORHD", "000"),  # the hand: straight ahead
        (2, "MORHD", "020"),  # followers: the leader's compass heading
        (3, "MORHD", "020"),
    ]
    assert ctl.states == ["advancing", "shrinking", "stretching"]
    assert ctl.levels == ["cruise", "fast", "stop"]
    # the same frame again: nothing changed, nothing sent
    assert ctl.step([0.12, 0.6], heading) == []
    # figure 4.5d: c1 = 0.24, c2 = 0.28: both followers cruise
    assert ctl.step([0.24, 0.28], heading) == [(2, "MORAE", ""), (3, "MORAE", "")]
    assert ctl.states == ["advancing", "advancing", "advancing"]
    # figure 4.5e: c2 rises to 0.32: the 3rd robot stops
    assert ctl.step([0.2, 0.32], heading) == [(3, "MORST", "")]


def test_controller_heading_deadband_and_hand_turns():
    hand = ScriptedHand([(1.0, math.radians(30))])
    ctl = Controller(NO_REFRESH, hand=hand)
    ctl.step([0.2, 0.2], 0.0, t=0.0)
    assert ctl.step([0.2, 0.2], math.radians(2.5), t=0.5) == []  # within the 3° deadband
    assert ctl.step([0.2, 0.2], math.radians(4.0), t=0.6) == [
        (2, "MORHD", "004"),
        (3, "MORHD", "004"),
    ]
    assert ctl.step([0.2, 0.2], math.radians(4.0), t=1.0) == [(1, "MORHD", "030")]
    assert ctl.step([0.2, 0.2], float("nan"), t=1.1) == []  # no compass reading: no update


def test_controller_refresh_resends_each_robot_once_per_period():
    ctl = Controller(ControlParams(refresh_frames=6))
    ctl.step([0.2, 0.2], 0.0)
    counts = {1: 0, 2: 0, 3: 0}
    for _ in range(12):
        for robot, command, _ in ctl.step([0.2, 0.2], 0.0):
            counts[robot] += command == "MORAE"
    assert counts == {1: 2, 2: 2, 3: 2}


def test_controller_when_a_segment_is_not_seen():
    ctl = Controller(ControlParams(refresh_frames=0, unseen_hold_frames=3))
    ctl.step([np.nan, 0.2], 0.0)
    assert ctl.levels[1] == "stop" and ctl.states[1] == "unseen"  # never seen: wait
    ctl.step([0.1, 0.2], 0.0)
    assert ctl.levels[1] == "fast"
    for _ in range(3):
        assert ctl.step([np.nan, 0.2], 0.0) == []  # holds its level
        assert ctl.levels[1] == "fast" and ctl.states[1] == "unseen"
    assert ctl.step([np.nan, 0.2], 0.0) == [(2, "MORST", "")]
    stopper = Controller(ControlParams(unseen="stop"))
    stopper.step([0.1, 0.1], 0.0)
    stopper.step([np.nan, 0.1], 0.0)
    assert stopper.levels == ["cruise", "stop", "fast"]


def test_fast_needs_a_chord_of_a_stretched_segment():
    """cinav's fast_min_chord: eq. 4.2 says stretched, the robots' floor distance says slack."""
    ctl = Controller(ControlParams(refresh_frames=0, fast_min_chord=0.85))  # of the 1 m
    # c1 = 0.04 but the robots only 0.6 m apart (a hairpin along their line): cruise
    ctl.step([0.04, 0.04], 0.0, chords=[0.6, 0.96])
    assert ctl.levels == ["cruise", "cruise", "fast"]
    assert ctl.states[1] == "advancing"
    ctl.step([0.04, 0.04], 0.0, chords=[0.85, np.nan])  # at the bound; unknown: no check
    assert ctl.levels == ["cruise", "fast", "fast"]
    ctl.step([0.2, 0.4], 0.0, chords=[0.5, 0.5])  # the other levels are the thesis's
    assert ctl.levels == ["cruise", "cruise", "stop"]
    thesis = Controller()  # default: the thesis's rule alone
    thesis.step([0.04, 0.04], 0.0, chords=[0.6, 0.6])
    assert thesis.levels == ["cruise", "fast", "fast"]
    with pytest.raises(InputError, match="chords"):
        ctl.step([0.2, 0.2], 0.0, chords=[0.5])
    with pytest.raises(InputError, match="chords"):
        ctl.step([0.2, 0.2], 0.0, chords=[-0.5, 0.5])
    with pytest.raises(ConfigError, match="fast_min_chord"):
        ControlParams(fast_min_chord=1.5)


def test_controller_refuses_bad_inputs():
    ctl = Controller()
    with pytest.raises(InputError, match="curvatures"):
        ctl.step([0.1], 0.0)
    with pytest.raises(InputError, match="curvatures"):
        ctl.step([0.1, -0.2], 0.0)
    with pytest.raises(InputError, match="leader_heading"):
        ctl.step([0.1, 0.2], math.inf)
    with pytest.raises(ConfigError, match="n_robots"):
        Controller(n_robots=10)


def test_scripted_hand():
    assert ScriptedHand().heading(100.0) == 0.0
    hand = ScriptedHand([(2.0, 0.5), (4.0, -0.5)], initial_heading=0.1)
    assert [hand.heading(t) for t in (0.0, 1.99, 2.0, 3.0, 5.0)] == [0.1, 0.1, 0.5, 0.5, -0.5]
    smooth = ScriptedHand([(2.0, 0.5), (4.0, -0.5)], interpolate=True)
    assert smooth.heading(1.0) == pytest.approx(0.25)
    assert smooth.heading(3.0) == pytest.approx(0.0)
    # interpolation takes the shorter arc: from 170° to -170° through 180°
    wrap = ScriptedHand([(0.0, math.radians(170)), (2.0, math.radians(-170))], interpolate=True)
    assert wrap_angle(wrap.heading(1.0)) == pytest.approx(-math.pi)
    with pytest.raises(InputError, match="waypoints"):
        ScriptedHand([(2.0, 0.0), (1.0, 0.0)])


# --- the robots' firmware ----------------------------------------------------------------------


def test_firmware_executes_speed_levels_and_stops():
    fw = RobotFirmware(2)
    assert fw.setpoints(0.0) == (0.0, 0.0)  # power-up: stopped
    fw.feed(encode(2, "X", "MORFA") * 3 + encode(1, "Y", "MORST"))
    assert fw.setpoints(0.0) == (0.08, 0.0)
    fw.feed(encode(2, "Y", "MORHD", "090"))
    v, w = fw.setpoints(0.0)
    assert v == 0.08 and w == pytest.approx(0.8)  # bounded by max_yaw_rate
    fw.feed(encode(2, "X", "MORST"))
    assert fw.setpoints(0.0) == (0.0, 0.0)  # stop brakes both wheels
    turner = RobotFirmware(2, ControlParams(turn_when_stopped=True))
    turner.feed(encode(2, "X", "MORHD", "090"))
    assert turner.setpoints(0.0)[1] > 0
    fw.feed(encode(2, "Y", "MOWHL", "+050+110"))
    v, w = fw.setpoints(0.0)
    assert v == pytest.approx(0.08) and w == pytest.approx(0.06 / 0.12)
    assert [c for c, _ in fw.executed] == ["MORFA", "MORHD", "MORST", "MOWHL"]


def test_firmware_turns_towards_the_commanded_heading():
    fw = RobotFirmware(3, ControlParams(heading_gain=1.5, max_yaw_rate=0.8))
    fw.feed(encode(3, "X", "MORAE") + encode(3, "Y", "MORHD", "350"))
    # from 10° to 350° the short way is clockwise: -20° of error
    assert fw.setpoints(math.radians(10))[1] == pytest.approx(1.5 * math.radians(-20))
    theta, dt = 1.0, 0.01  # integrate the compass: a first-order approach to 350°
    for _ in range(800):
        theta += dt * fw.setpoints(theta)[1]
    assert abs(math.degrees(wrap_angle(theta - math.radians(350)))) < 0.5
    assert fw.setpoints(float("nan")) == (0.05, 0.0)


def test_closed_loop_over_a_lossy_radio_follows_the_controller():
    """Controller -> transmitter -> shared channel with 30 % loss -> three firmwares: with the
    refresh, every robot ends up with the controller's level and the leader's heading."""
    rng = np.random.default_rng(11)
    hand = ScriptedHand([(3.0, math.radians(40)), (12.0, math.radians(-20))])
    ctl = Controller(hand=hand)
    tx = Transmitter([1, 2, 3])
    ch = Channel(loss=0.3, latency_s=0.01, random_state=12)
    robots = [RobotFirmware(r) for r in (1, 2, 3)]
    theta = np.array([0.3, -0.4, 0.6])
    agree = 0
    frames = 250
    for k in range(frames):
        t = 0.1 * k
        curv = rng.uniform(0.05, 0.4, 2)
        for robot, command, params in ctl.step(curv, theta[0], t=t):
            tx.send(robot, command, params)
        for packet in tx.next_packets():
            ch.transmit(packet, t)
        for sub in range(10):  # 10 ms firmware ticks
            data = ch.receive(t + 0.01 * (sub + 1))
            for i, fw in enumerate(robots):
                fw.feed(data)
                theta[i] += 0.01 * fw.setpoints(theta[i])[1]
        agree += [fw.level for fw in robots] == ctl.levels
    assert agree > 0.8 * frames  # curvatures jump every frame: a frame of latency, some losses
    assert tx.pending_packets < 30  # the channel keeps up at 19 200 bit/s
    for _ in range(30):  # hold the curvatures: the refresh repairs what was lost
        for robot, command, params in ctl.step([0.2, 0.2], theta[0], t=25.0):
            tx.send(robot, command, params)
        for packet in tx.next_packets():
            ch.transmit(packet, 25.0)
    data = ch.receive(math.inf)
    for fw in robots:
        fw.feed(data)
    assert [fw.level for fw in robots] == ["cruise"] * 3
    assert robots[1].target_heading == pytest.approx(robots[2].target_heading)
    assert abs(wrap_angle(robots[0].target_heading - math.radians(-20))) < 1e-9
