"""The records every part of the hose-transport system shares (thesis 4.2.1, C.1.2).

World frame: metres, floor plane z = 0, x forward (the transport direction, the goal lies at
larger x), y to the left, z up; headings θ in radians, counter-clockwise from +x. Robot 0 is the
leader at the front end of the hose (node 0), robot 1 holds the middle node, robot 2 the rear
end (the last node): "The leader and last robot will be in both ends of the hose, while the
second robot will be fixed in the middle of it" (4.2.1). Segment ``S_i`` (i = 1, 2) joins robots
``i−1`` and ``i`` (zero-based), so robot ``i`` (a follower) looks at segment ``S_i`` ahead of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cinav._checks import check_int, check_real
from cinav.config import Config
from cinav.errors import ConfigError

__all__ = ["HoseGeometry", "HoseState"]


@dataclass(frozen=True)
class HoseGeometry(Config):
    """Sizes of the rig: the 2 m hose of 1 cm diameter (4.3.1) and the SR1 robot (table C.4).

    ``attach_nodes`` are the hose nodes fixed to robots 0, 1, 2 (front end, middle, rear end).

    Attributes
    ----------
    hose_length_m : float
        Length of the hose (4.2.1: 2 m).
    n_nodes : int
        Nodes of the discretised hose (odd, so that the middle robot holds a node).
    hose_diameter_m : float
        The cable's diameter (4.3.1: 1 cm).
    robot_length_m : float
        Length of an SR1's body (table C.4).
    robot_width_m : float
        Width of an SR1's body.
    robot_height_m : float
        Height of an SR1's box (the bearing on top).
    wheel_diameter_m : float
        Diameter of the drive wheels.
    n_robots : int
        Robots on the hose (the thesis's three).
    """

    hose_length_m: float = 2.0
    n_nodes: int = 41
    hose_diameter_m: float = 0.01
    robot_length_m: float = 0.15
    robot_width_m: float = 0.14
    robot_height_m: float = 0.10
    wheel_diameter_m: float = 0.072
    n_robots: int = 3

    def __post_init__(self) -> None:
        for name in ("hose_length_m", "hose_diameter_m", "robot_length_m", "robot_width_m",
                     "robot_height_m", "wheel_diameter_m"):  # fmt: skip
            check_real(name, getattr(self, name), low=1e-6)
        if check_int("n_nodes", self.n_nodes, low=3) % 2 == 0:
            raise ConfigError(f"n_nodes: expected an odd number of nodes, got {self.n_nodes}")
        check_int("n_robots", self.n_robots, low=2)

    @property
    def attach_nodes(self) -> tuple[int, int, int]:
        last = self.n_nodes - 1
        return (0, last // 2, last)

    @property
    def segment_length_m(self) -> float:
        """Rest length between two consecutive hose nodes."""
        return self.hose_length_m / (self.n_nodes - 1)


@dataclass
class HoseState:
    """The true state at time ``t`` (seconds): what the renderer draws and the metrics read.

    Attributes
    ----------
    robots : ndarray, shape (3, 3)
        ``x, y, θ`` of robots 0 (leader), 1, 2.
    hose : ndarray, shape (n_nodes, 2)
        Floor positions of the hose nodes, node 0 at the leader.
    robot_velocity : ndarray, shape (3, 2)
        Forward speed (m/s) and yaw rate (rad/s) of each robot.
    attachment_force : ndarray, shape (3,)
        Magnitude (N) of the force the hose exerts on each robot's bearing.
    """

    t: float
    robots: np.ndarray
    hose: np.ndarray
    robot_velocity: np.ndarray = field(default_factory=lambda: np.zeros((3, 2)))
    attachment_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    geometry: HoseGeometry = field(default_factory=HoseGeometry)

    def copy(self) -> HoseState:
        return HoseState(
            t=self.t,
            robots=self.robots.copy(),
            hose=self.hose.copy(),
            robot_velocity=self.robot_velocity.copy(),
            attachment_force=self.attachment_force.copy(),
            geometry=self.geometry,
        )
