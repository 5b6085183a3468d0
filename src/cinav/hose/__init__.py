"""Vision-controlled linked multi-robot hose transport (thesis chapter 4, appendix C.4.3).

Three robots carry a 2 m hose; an overhead camera watches them, Algorithm 4.1 finds the robots
and the hose segments in its image, eq. 4.2 measures the segments' curvatures, Algorithm 4.2
sets the followers' speeds from them, and the commands travel over the radio of Algorithm C.1.

Modules:

- ``state``: the shared geometry and state records (:class:`HoseGeometry`, :class:`HoseState`);
- ``physics``: the robots and the hose (:class:`HoseSimulator`, :class:`PhysicsParams`);
- ``mujoco_backend``: the optional second physics and renderer (MuJoCo; not imported here);
- ``camera``: the overhead camera and its renderer (:class:`OverheadCamera`, :func:`render`);
- ``perception``: Algorithm 4.1 and eq. 4.2 (:func:`perceive`, :func:`true_curvature`);
- ``control``: Algorithm 4.2 and the robots' firmware (:class:`Controller`,
  :class:`RobotFirmware`);
- ``radio``: Algorithm C.1's packets, transmitter, receiver and channel;
- ``task``: random starts and the goal of 4.2.1 (:func:`random_start`);
- ``metrics``: episode measures on the true state (:func:`self_crossing_pairs`,
  :class:`EpisodeMetrics`);
- ``loop``: the closed loop, one camera frame per :meth:`HoseLoop.step`;
- ``episode``: the batch driver (:func:`run_episode`, :func:`run_episodes`).

Figures (figure 4.5's strip, an episode GIF) are in :mod:`cinav.viz.hose`.
"""

from cinav.hose.camera import OverheadCamera, RenderParams, render, render_overlay
from cinav.hose.control import (
    Controller,
    ControlParams,
    RobotFirmware,
    ScriptedHand,
    follower_speed,
)
from cinav.hose.episode import EpisodeResult, run_episode, run_episodes
from cinav.hose.loop import EpisodeConfig, HoseLoop, StepResult
from cinav.hose.metrics import (
    EpisodeMetrics,
    classify_crossings,
    floor_curvature,
    hose_self_crossings,
    self_crossing_pairs,
)
from cinav.hose.perception import Perception, PerceptionParams, perceive, true_curvature
from cinav.hose.physics import HoseSimulator, PhysicsParams
from cinav.hose.radio import Channel, Receiver, Transmitter
from cinav.hose.state import HoseGeometry, HoseState
from cinav.hose.task import StartLimits, TaskParams, goal_reached, random_start

__all__ = [
    "Channel",
    "ControlParams",
    "Controller",
    "EpisodeConfig",
    "EpisodeMetrics",
    "EpisodeResult",
    "HoseGeometry",
    "HoseLoop",
    "HoseSimulator",
    "HoseState",
    "OverheadCamera",
    "Perception",
    "PerceptionParams",
    "PhysicsParams",
    "Receiver",
    "RenderParams",
    "RobotFirmware",
    "ScriptedHand",
    "StartLimits",
    "StepResult",
    "TaskParams",
    "Transmitter",
    "classify_crossings",
    "floor_curvature",
    "follower_speed",
    "goal_reached",
    "hose_self_crossings",
    "perceive",
    "random_start",
    "render",
    "render_overlay",
    "run_episode",
    "run_episodes",
    "self_crossing_pairs",
    "true_curvature",
]
