"""Closed-loop episodes of the hose transport (cinav.hose.episode), seeded end to end."""

from __future__ import annotations

import io
import math
import sys

import numpy as np
import pytest

from cinav.errors import ConfigError
from cinav.hose.control import ControlParams
from cinav.hose.episode import EpisodeConfig, run_episode, run_episodes
from cinav.hose.metrics import classify_crossings, hose_self_crossings
from cinav.hose.physics import HoseSimulator, PhysicsParams
from cinav.hose.state import HoseState
from cinav.hose.task import random_start
from cinav.viz.hose import episode_gif, figure_4_5

SHORT = EpisodeConfig(time_limit_s=6.0, record_frames=True, record_every_s=1.0)


@pytest.fixture(scope="module")
def short():
    return run_episode(SHORT, 3)


def test_short_episode_closes_the_loop(short):
    r = short
    assert r.end_reason == "time_limit" and not r.goal_reached and r.time_to_goal_s is None
    assert r.frames == 60 and math.isclose(r.sim_time_s, 6.0, abs_tol=1e-6)
    start, end = np.array(r.start["robots"]), np.array(r.end["robots"])
    # the leader cruises at 0.05 m/s along +x: ~0.3 m in 6 s (servo lag, heading turns)
    assert 0.2 < end[0, 0] - start[0, 0] < 0.32
    assert np.all(np.diff(r.trace["leader_x"]) > -1e-4)
    # the followers were commanded and moved unless held by Algorithm 4.2 (stop at c >= 0.30)
    moved = np.hypot(*(end[1:, :2] - start[1:, :2]).T)
    levels = np.array(r.trace["levels"])[:, 1:]
    for i in range(2):
        if np.any(levels[:, i] != "stop"):
            assert moved[i] > 0.02
    assert r.commands_sent > 0 and r.packets_lost == 0
    # perception sees both segments; its image curvature matches the true one
    assert r.detection_rate >= 0.95
    c, ct = np.array(r.trace["curvature"]), np.array(r.trace["curvature_true"])
    err = np.abs(c - ct)
    assert np.nanmax(err) == pytest.approx(r.curvature_error_max)
    assert np.nanmean(err) == pytest.approx(r.curvature_error_mean)
    # S_2 is seen exactly; S_1 of this start folds at the middle robot's bearing at 3.6 s
    # on, next to its box, where the perceived skeleton misses the fold (a known weakness)
    assert np.nanmax(err[:, 1]) < 0.01 and np.nanmax(err[:30, 0]) < 0.01
    # the controller's levels follow Algorithm 4.2 on the perceived curvatures (one frame later
    # for the firmware, same frame for the controller), fast only with the chord of a
    # stretched segment (ControlParams.fast_min_chord)
    chords = np.array(r.trace["chords"])
    assert np.all((chords > 0.3) & (chords < 1.0))  # floor distances of robots on a 1 m hose
    for ck, dk, lev in zip(c, chords, r.trace["levels"], strict=True):
        for i in range(2):
            if np.isfinite(ck[i]):
                want = "fast" if ck[i] <= 0.15 else "stop" if ck[i] >= 0.30 else "cruise"
                if want == "fast" and dk[i] < SHORT.control.fast_min_chord:
                    want = "cruise"
                assert lev[i + 1] == want
    m = r.metrics
    assert m["n_states"] == 61
    assert all(np.isfinite(v) for v in m["peak_attachment_force_n"] + m["mean_attachment_force_n"])
    assert 0.0 <= m["max_hose_strain"] < 1e-3
    assert 0.2 < m["min_robot_distance_m"] < 1.5
    assert set(r.timings_ms) == {"render", "perceive", "control_radio", "physics", "evaluation"}
    assert r.realtime_factor > 0 and r.wall_time_s > 0
    assert all(0.0 <= f <= 1.0 for f in r.fraction_in_band)


def test_same_seed_same_episode(short):
    again = run_episode(SHORT, 3)
    timing = {"wall_time_s", "realtime_factor", "timings_ms"}
    a = {k: v for k, v in short.as_dict(trace=True).items() if k not in timing}
    b = {k: v for k, v in again.as_dict(trace=True).items() if k not in timing}
    assert a == b
    other = run_episode(EpisodeConfig(time_limit_s=1.0), 4)
    assert other.start != short.start


def test_goal_stops_the_episode():
    r = run_episode(EpisodeConfig(goal_x=0.45, time_limit_s=20.0), 5)
    x0 = r.start["robots"][0][0]
    assert r.goal_reached and r.end_reason == "goal"
    assert r.end["robots"][0][0] >= 0.45
    # cruise 0.05 m/s, stepped at 10 Hz: the goal at the first frame past it
    assert (0.45 - x0) / 0.05 <= r.time_to_goal_s <= (0.45 - x0) / 0.05 + 1.5
    assert r.frames == round(r.time_to_goal_s * 10)


def test_lossy_corrupting_channel_still_drives():
    cfg = EpisodeConfig(time_limit_s=4.0, loss=0.3, corruption=0.1)
    r = run_episode(cfg, 3)
    assert r.packets_lost > 0
    assert r.end["robots"][0][0] - r.start["robots"][0][0] > 0.1


def test_gif_and_figure(short):
    from PIL import Image

    gif = episode_gif(short)
    img = Image.open(io.BytesIO(gif))
    assert gif[:6] == b"GIF89a" and img.size == (320, 240)
    assert img.n_frames == len(short.frames_recorded) == 6
    png = figure_4_5(short)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ConfigError, match="record_frames"):
        episode_gif(run_episode(EpisodeConfig(time_limit_s=0.2), 0))


def test_run_episodes_summary():
    s = run_episodes(EpisodeConfig(time_limit_s=1.0), 2, 7, record=(1,))
    for key in ("episodes", "goal_reached_rate", "loops", "curvature_error_mean",
                "realtime_factor", "records", "timings_ms"):  # fmt: skip
        assert key in s
    assert s["episodes"] == 2 and len(s["records"]) == 2 and s["goal_reached_rate"] == 0.0
    assert s["records"][1]["seed"] == [7, 1]
    assert s["recorded"][1].frames_recorded
    # episode k of run_episodes is run_episode with seed (seed, k)
    alone = run_episode(EpisodeConfig(time_limit_s=1.0), (7, 0))
    assert alone.as_dict()["start"] == s["records"][0]["start"]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"renderer": "opengl"}, "renderer"),
        ({"physics": "bullet"}, "physics"),
        ({"dt": 0.007}, "whole number"),
        ({"camera_hz": 7.0}, "whole number"),
        ({"loss": 1.5}, "loss"),
        ({"time_limit_s": 0.0}, "time_limit_s"),
        ({"control": "fast"}, "control"),
        ({"hand_waypoints": ((1.0, 0.0), (0.5, 0.1))}, "waypoints"),
    ],
)
def test_bad_config(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        EpisodeConfig(**kwargs)


def test_bad_seed_and_n():
    with pytest.raises(ConfigError, match="seed"):
        run_episode(EpisodeConfig(), -1)
    with pytest.raises(ConfigError, match="episodes"):
        run_episodes(EpisodeConfig(), 0)
    with pytest.raises(ConfigError, match="config"):
        run_episode(ControlParams(), 0)


def test_missing_mujoco_backend_is_a_config_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "cinav.hose.mujoco_backend", None)
    with pytest.raises(ConfigError, match="cinav\\[mujoco\\]"):
        run_episode(EpisodeConfig(renderer="mujoco", time_limit_s=0.1), 0)


def _line_with(**nodes) -> HoseState:
    """A hose along -x, gently convex (robots at nodes 0, 20, 40), some nodes moved to
    ``(x, dy)``: ``dy`` from the curve ``y = 0.02 x^2``."""
    x = -0.05 * np.arange(41)
    hose = np.column_stack([x, 0.02 * x**2])
    for key, (nx, dy) in nodes.items():
        hose[int(key[1:])] = (nx, 0.02 * nx**2 + dy)
    robots = np.column_stack([hose[[0, 20, 40]], np.zeros(3)])
    return HoseState(t=0.0, robots=robots, hose=hose)


def test_loop_kinds_fold_at_a_bearing_under_a_robot_on_the_floor():
    assert classify_crossings(_line_with()) == (False, False)
    # segments 18 and 21 cross beside robot 1's bearing (node 20): a fold the bearing allows
    assert classify_crossings(_line_with(n21=(-0.93, 0.03), n22=(-0.93, -0.03))) == (True, False)
    # segment 10 comes back under robot 1 (x = -1.0) and crosses segment 19 there
    under = _line_with(n10=(-0.97, 0.04), n11=(-0.97, -0.04))
    assert classify_crossings(under) == (False, False)
    # the same 0.25 m further forward, between the robots: a loop on the open floor
    floor = _line_with(n10=(-0.72, 0.04), n11=(-0.72, -0.04))
    assert classify_crossings(floor) == (False, True)
    assert hose_self_crossings(floor.hose) == 1


def test_settled_start_is_at_rest_and_within_the_restrictions():
    p = PhysicsParams()
    start = random_start(4, settle_s=2.0, physics=p)
    assert np.array_equal(start.hose, random_start(4, settle_s=2.0, physics=p).hose)
    assert start.t == 0.0 and hose_self_crossings(start.hose) == 0
    sim = HoseSimulator(start, p, random_state=0)
    sim.step(np.zeros((3, 2)), 20)  # braked robots, 0.1 s: the cable stays where it lies
    assert np.abs(sim.state.hose - start.hose).max() < 1e-3
    with pytest.raises(ConfigError, match="settle_s"):
        random_start(4, settle_s=-1.0)
