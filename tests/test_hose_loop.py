"""HoseLoop: the per-frame closed loop that the episodes and a control station share."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import ConfigError
from cinav.hose.episode import EpisodeConfig, run_episode
from cinav.hose.loop import STAGES, HoseLoop
from cinav.hose.radio import HEADING_COMMAND, heading_param

FAST = EpisodeConfig(settle_s=0.0, time_limit_s=2.0)


def test_steps_are_the_episode():
    """run_episode is HoseLoop stepped: the same curvatures, levels and end state."""
    res = run_episode(FAST, 3)
    loop = HoseLoop(FAST, 3)
    steps = [loop.step() for _ in range(res.frames)]
    assert [s.t for s in steps] == res.trace["t"]
    assert [s.curvature.tolist() for s in steps] == res.trace["curvature"]
    assert [list(s.levels) for s in steps] == res.trace["levels"]
    assert loop.state.hose.tolist() == res.end["hose"]
    assert loop.stops == res.stops
    assert steps[-1].radio["commands_sent"] == res.commands_sent


def test_step_result_holds_what_a_gui_shows():
    loop = HoseLoop(FAST, 1)
    r = loop.step()
    assert r.frame == 0 and r.t == 0.0 and loop.frame == 1
    assert r.image.shape == (480, 640, 3) and r.image.dtype == np.uint8
    assert r.overlay().shape == r.image.shape and not np.array_equal(r.overlay(), r.image)
    assert r.curvature.shape == (2,) and r.chords.shape == (2,)
    assert len(r.levels) == len(r.robot_states) == len(r.firmware_levels) == 3
    assert r.commands and all(rid in (1, 2, 3) for rid, _, _ in r.commands)
    assert set(r.radio) >= {"packets", "lost", "commands_sent", "pending_packets"}
    assert r.radio["commands_sent"] > 0 and set(r.timings_ms) == set(STAGES)
    assert r.end_reason is None and not r.halted
    assert loop.step().t == pytest.approx(0.1)


def test_control_changes_take_effect_at_the_next_step():
    loop = HoseLoop(FAST, 2)
    c = loop.step().curvature
    assert np.isfinite(c).all()
    # thresholds above both curvatures: both followers fast; below: both stop
    loop.set_control(stretched_max=float(c.max()) + 0.5, shrunk_min=float(c.max()) + 0.6)
    assert loop.step().levels[1:] == ("fast", "fast")
    assert loop.firmware[1].params.stretched_max == loop.config.control.stretched_max
    loop.set_control(stretched_max=0.001, shrunk_min=0.002)
    assert loop.step().levels[1:] == ("stop", "stop")
    with pytest.raises(ConfigError, match="shrunk_min"):
        loop.set_control(shrunk_min=0.0)
    with pytest.raises(ConfigError, match="set_control"):
        loop.set_control(shrunk=0.3)


def test_leader_heading_and_radio_copies():
    loop = HoseLoop(FAST, 2)
    loop.step()
    loop.set_leader_heading(0.5)
    assert loop.config.hand_waypoints == ((0.1, 0.5),)
    r = loop.step()
    assert (1, HEADING_COMMAND, heading_param(0.5)) in r.commands
    packets = r.radio["packets"]
    loop.set_radio_copies(1)
    assert loop.config.radio_copies == 1 and loop.transmitter.repeats == 1
    for _ in range(20):
        r = loop.step()
    assert r.radio["packets"] > packets


def test_emergency_stop_holds_the_robots():
    loop = HoseLoop(FAST, 2)
    for _ in range(5):
        loop.step()
    loop.emergency_stop()
    before = loop.state.robots.copy()
    for _ in range(2):
        r = loop.step()
        assert r.halted and r.commands == ()
    # cruise 0.05 m/s decaying with the servos' 0.05 s time constant: 2.5 mm of coasting in
    # all, under 0.05 mm left after the first 0.2 s
    assert np.abs(loop.state.robots[:, :2] - before[:, :2]).max() < 3e-3
    braked = loop.state.robots.copy()
    for _ in range(3):
        r = loop.step()
        assert r.halted and r.commands == ()
    assert np.abs(loop.state.robots[:, :2] - braked[:, :2]).max() < 1e-4
    loop.release()
    for _ in range(10):
        loop.step()
    assert loop.state.robots[0, 0] - before[0, 0] > 0.02


def test_reset_to_a_new_start_and_back():
    loop = HoseLoop(FAST, 4)
    first = loop.start.hose.copy()
    a = [loop.step().curvature.tolist() for _ in range(3)]
    loop.reset()
    assert loop.frame == 0 and loop.t == 0.0 and not np.array_equal(loop.start.hose, first)
    loop.reset(4)
    assert np.array_equal(loop.start.hose, first)
    assert [loop.step().curvature.tolist() for _ in range(3)] == a
    with pytest.raises(ConfigError, match="config"):
        HoseLoop(FAST.control)
