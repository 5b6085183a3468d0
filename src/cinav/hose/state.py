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

__all__ = ["HoseGeometry", "HoseState"]


@dataclass(frozen=True)
class HoseGeometry:
    """Sizes of the rig: the 2 m hose of 1 cm diameter (4.3.1) and the SR1 robot (table C.4).

    ``attach_nodes`` are the hose nodes fixed to robots 0, 1, 2 (front end, middle, rear end).
    """

    hose_length_m: float = 2.0
    n_nodes: int = 41
    hose_diameter_m: float = 0.01
    robot_length_m: float = 0.15
    robot_width_m: float = 0.14
    robot_height_m: float = 0.10
    wheel_diameter_m: float = 0.072
    n_robots: int = 3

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
