"""The SR-3000's mount on the Pioneer (thesis appendix C.4.2, E.2, E.3, SYSTEM.md Part C).

"The 3D camera is mounted on the robot rotated 90° to the right (CW)" (E.3), "lying down on
its side" (E.2), and to the right of the robot's rotation axis, so a right turn moves the
camera back and to the left.

Frames:

* raw camera (:mod:`cinav.tof.camera`): x along the 176 columns, y along the 144 rows,
  z the optical axis;
* upright camera (the "rotated 90° CCW" data of secuencia.mat): x right, y down, z forward;
  ``upright = (−y_raw, x_raw, z_raw)``;
* robot (figure E.4c): x forward, y left, z up, origin on the floor under the rotation axis.

With the camera lying on its side the raw x axis points down and the raw y axis points left,
so ``robot = MOUNT_ROTATION @ raw + offset``, ``MOUNT_ROTATION`` mapping raw x → −z_robot,
raw y → +y_robot, raw z → +x_robot.

The thesis gives no offsets. Defaults (our assumption, configurable): the optical centre
0.10 m ahead of and 0.15 m to the right of the rotation axis, 0.35 m above the floor
(a Pioneer 3 DX deck is ≈ 0.25 m high, the camera housing adds ≈ 0.1 m on its side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cinav._checks import check_real
from cinav.config import Config

__all__ = ["MOUNT_ROTATION", "RAW_TO_UPRIGHT", "Mount"]

#: raw camera → robot rotation (columns: images of raw x, y, z)
MOUNT_ROTATION = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
#: raw camera → upright camera (a 90° rotation about the optical axis)
RAW_TO_UPRIGHT = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Mount(Config):
    """Where the camera sits on the robot (metres).

    Attributes
    ----------
    forward_m : float
        Optical centre ahead of the rotation axis.
    right_m : float
        Optical centre right of the rotation axis (figure 3.8's corner loops).
    height_m : float
        Optical centre above the floor.
    """

    forward_m: float = 0.10
    right_m: float = 0.15
    height_m: float = 0.35

    def __post_init__(self) -> None:
        for name in ("forward_m", "right_m", "height_m"):
            check_real(name, getattr(self, name), low=-5.0, high=5.0)

    @property
    def offset_m(self) -> np.ndarray:
        """Optical centre in the robot frame (x forward, y left, z up)."""
        return np.array([self.forward_m, -self.right_m, self.height_m])

    def camera_to_robot(self, points: np.ndarray, *, unit: float = 1.0) -> np.ndarray:
        """(…, 3) raw-camera points → robot frame; ``unit`` = metres per point unit
        (0.001 for mm)."""
        p = np.asarray(points, dtype=float)
        return p @ MOUNT_ROTATION.T + self.offset_m / unit

    def robot_to_camera(self, points: np.ndarray, *, unit: float = 1.0) -> np.ndarray:
        """(…, 3) robot-frame points → raw camera frame (inverse of :meth:`camera_to_robot`)."""
        p = np.asarray(points, dtype=float)
        return (p - self.offset_m / unit) @ MOUNT_ROTATION

    def camera_pose(self, robot_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World pose of the raw camera for a robot pose (x m, y m, θ rad) on the floor plan.

        Returns ``(R, t)``: world = R @ raw + t, R (3, 3), t (3,) metres.
        """
        x, y, th = (float(v) for v in robot_pose)
        c, s = math.cos(th), math.sin(th)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return rz @ MOUNT_ROTATION, rz @ self.offset_m + np.array([x, y, 0.0])
