"""TUM trajectory files (``t tx ty tz qx qy qz qw``) and planar pose conversions.

The TUM RGB-D benchmark's trajectory format, as read and written by evo: one pose per line,
timestamp in seconds, translation in metres, unit quaternion in ``x y z w`` order; lines starting
with ``#`` are comments. The thesis's walks (appendices D, E) store planar poses
``x mm, y mm, θ degrees``; :func:`planar_to_tum` and :func:`tum_to_planar` convert between the two
(θ as a rotation about +z, counter-clockwise positive), and :func:`matrices_to_tum` and
:func:`tum_to_matrices` between TUM and (n, 4, 4) poses. The maths is :mod:`cinav.geometry`'s;
``rotation_to_quaternion`` and ``quaternion_to_rotation`` are re-exported from it for one release.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cinav.errors import DatasetError, InputError
from cinav.geometry import (
    m_to_mm,
    mm_to_m,
    quaternion_to_yaw,
    se3_to_tq,
    tq_to_se3,
    yaw_to_quaternion,
)
from cinav.geometry import quaternion_to_rotation as quaternion_to_rotation
from cinav.geometry import rotation_to_quaternion as rotation_to_quaternion
from cinav.io.atomic import atomic_write_text
from cinav.io.text import read_numeric_rows

__all__ = [
    "TumTrajectory",
    "matrices_to_tum",
    "planar_to_tum",
    "quaternion_to_rotation",
    "read_tum_trajectory",
    "rotation_to_quaternion",
    "tum_to_matrices",
    "tum_to_planar",
    "write_tum_trajectory",
]


@dataclass(frozen=True)
class TumTrajectory:
    """A trajectory: timestamps (n,) s, positions (n, 3) m, quaternions (n, 4) ``qx qy qz qw``."""

    timestamps: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray

    def __len__(self) -> int:
        return len(self.timestamps)


#: Bounds of a TUM file's values: Unix seconds up to 1e10 (the year 2286), positions within
#: 1000 km, quaternion entries within 1e6 (they are normalised; 1e300 would overflow the norm).
_TUM_BOUNDS = (
    (slice(0, 1), 1e10, "timestamp"),
    (slice(1, 4), 1e6, "position (m)"),
    (slice(4, 8), 1e6, "quaternion entry"),
)


def read_tum_trajectory(path: str | os.PathLike[str]) -> TumTrajectory:
    """Read a TUM trajectory file.

    Raises
    ------
    DatasetError
        If the file is missing, a row does not have 8 entries or is not numeric (the message
        names the file and line), or a quaternion has zero norm. Quaternions are normalised.
    """
    p = Path(path)
    data, lines = read_numeric_rows(
        p, 8, "TUM trajectory files must have 8 entries per row ('t tx ty tz qx qy qz qw')"
    )
    for cols, bound, what in _TUM_BOUNDS:
        beyond = np.abs(data[:, cols]) > bound
        if beyond.any():
            k = int(np.flatnonzero(beyond.any(axis=1))[0])
            raise DatasetError(
                f"{p}, line {lines[k]}: {what} beyond ±{bound:g} "
                f"({data[k, cols].tolist()}); expected a trajectory's values"
            )
    norms = np.linalg.norm(data[:, 4:8], axis=1)
    if (norms < 1e-9).any():
        raise DatasetError(f"{p}, line {lines[int(np.argmax(norms < 1e-9))]}: zero quaternion")
    data[:, 4:8] /= norms[:, None]
    return TumTrajectory(data[:, 0].copy(), data[:, 1:4].copy(), data[:, 4:8].copy())


def write_tum_trajectory(
    path: str | os.PathLike[str],
    timestamps,
    positions,
    quaternions,
    *,
    header: str | None = None,
) -> Path:
    """Write a TUM trajectory file atomically (timestamps 6 decimals, the rest 9).

    Parameters
    ----------
    timestamps : array_like, shape (n,)
    positions : array_like, shape (n, 3), metres
    quaternions : array_like, shape (n, 4), ``qx qy qz qw``
    header : str, optional
        Written as ``#`` comment lines first.
    """
    t = np.asarray(timestamps, dtype=np.float64).reshape(-1)
    xyz = np.asarray(positions, dtype=np.float64)
    q = np.asarray(quaternions, dtype=np.float64)
    n = len(t)
    if xyz.shape != (n, 3) or q.shape != (n, 4):
        raise InputError(
            f"write_tum_trajectory: expected positions ({n}, 3) and quaternions ({n}, 4), "
            f"got {xyz.shape} and {q.shape}"
        )
    lines = []
    if header:
        lines += [f"# {h}\n" for h in header.splitlines()]
    for k in range(n):
        vals = " ".join(f"{v:.9f}" for v in (*xyz[k], *q[k]))
        lines.append(f"{t[k]:.6f} {vals}\n")
    p = Path(path)
    atomic_write_text(p, "".join(lines))
    return p


def planar_to_tum(poses, timestamps=None) -> TumTrajectory:
    """Planar poses (n, 3) ``x mm, y mm, θ deg`` → TUM (metres, quaternion about +z).

    Timestamps default to ``0, 1, …, n-1``.

    Examples
    --------
    >>> tr = planar_to_tum([[1000.0, 0.0, 90.0]])
    >>> tr.positions.tolist(), np.round(tr.quaternions[0], 6).tolist()
    ([[1.0, 0.0, 0.0]], [0.0, 0.0, 0.707107, 0.707107])
    """
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"planar_to_tum: poses must have shape (n, 3), got {p.shape}")
    n = len(p)
    t = np.arange(n, dtype=np.float64) if timestamps is None else np.asarray(timestamps, float)
    if t.shape != (n,):
        raise InputError(f"planar_to_tum: timestamps must have shape ({n},), got {t.shape}")
    q = yaw_to_quaternion(np.deg2rad(p[:, 2]))
    xyz = np.column_stack([mm_to_m(p[:, 0]), mm_to_m(p[:, 1]), np.zeros(n)])
    return TumTrajectory(t, xyz, q)


def tum_to_planar(trajectory: TumTrajectory) -> np.ndarray:
    """TUM → planar (n, 3) ``x mm, y mm, θ deg``: the yaw about +z, z and roll/pitch dropped.

    θ is unwrapped along the sequence (accumulated, like the thesis's odometry), starting in
    (-180°, 180°].
    """
    yaw = quaternion_to_yaw(trajectory.quaternions)
    theta = np.rad2deg(np.unwrap(yaw)) if len(yaw) else yaw
    xy = m_to_mm(np.asarray(trajectory.positions, dtype=np.float64)[:, :2])
    return np.column_stack([xy, theta])


def matrices_to_tum(matrices, timestamps) -> TumTrajectory:
    """Poses (n, 4, 4), translation in metres, and timestamps (n,) s → a :class:`TumTrajectory`."""
    t = np.asarray(timestamps, dtype=np.float64)
    positions, quaternions = se3_to_tq(matrices)
    return TumTrajectory(t, positions, quaternions)


def tum_to_matrices(trajectory: TumTrajectory) -> np.ndarray:
    """A :class:`TumTrajectory` → poses (n, 4, 4), translation in metres."""
    return tq_to_se3(trajectory.positions, trajectory.quaternions)
