"""TUM trajectory files (``t tx ty tz qx qy qz qw``) and planar pose conversions.

The TUM RGB-D benchmark's trajectory format, as read and written by evo: one pose per line,
timestamp in seconds, translation in metres, unit quaternion in ``x y z w`` order; lines starting
with ``#`` are comments. The thesis's walks (appendices D, E) store planar poses
``x mm, y mm, θ degrees``; :func:`planar_to_tum` and :func:`tum_to_planar` convert between the two
(θ as a rotation about +z, counter-clockwise positive).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cinav.errors import DatasetError, InputError
from cinav.io.atomic import atomic_write_text
from cinav.io.text import read_numeric_rows

__all__ = [
    "TumTrajectory",
    "planar_to_tum",
    "quaternion_to_rotation",
    "read_tum_trajectory",
    "rotation_to_quaternion",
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
    half = np.deg2rad(p[:, 2]) / 2
    q = np.zeros((n, 4))
    q[:, 2] = np.sin(half)
    q[:, 3] = np.cos(half)
    xyz = np.column_stack([p[:, 0] / 1000.0, p[:, 1] / 1000.0, np.zeros(n)])
    return TumTrajectory(t, xyz, q)


def tum_to_planar(trajectory: TumTrajectory) -> np.ndarray:
    """TUM → planar (n, 3) ``x mm, y mm, θ deg``: the yaw about +z, z and roll/pitch dropped.

    θ is unwrapped along the sequence (accumulated, like the thesis's odometry), starting in
    (-180°, 180°].
    """
    q = np.asarray(trajectory.quaternions, dtype=np.float64)
    qx, qy, qz, qw = q.T
    yaw = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    theta = np.rad2deg(np.unwrap(yaw)) if len(yaw) else yaw
    xy = np.asarray(trajectory.positions, dtype=np.float64)[:, :2] * 1000.0
    return np.column_stack([xy, theta])


def rotation_to_quaternion(R) -> np.ndarray:
    """Rotation matrices (..., 3, 3) → unit quaternions (..., 4) ``qx qy qz qw`` with qw ≥ 0."""
    R = np.asarray(R, dtype=np.float64)
    m = R.reshape(-1, 3, 3)
    # Shepperd's method through the symmetric 4×4 K matrix: the eigenvector of its largest
    # eigenvalue is the quaternion, robust for every rotation angle.
    k = np.empty((len(m), 4, 4))
    k[:, 0, 0] = m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2]
    k[:, 1, 1] = m[:, 1, 1] - m[:, 0, 0] - m[:, 2, 2]
    k[:, 2, 2] = m[:, 2, 2] - m[:, 0, 0] - m[:, 1, 1]
    k[:, 3, 3] = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    k[:, 0, 1] = k[:, 1, 0] = m[:, 0, 1] + m[:, 1, 0]
    k[:, 0, 2] = k[:, 2, 0] = m[:, 0, 2] + m[:, 2, 0]
    k[:, 1, 2] = k[:, 2, 1] = m[:, 1, 2] + m[:, 2, 1]
    k[:, 0, 3] = k[:, 3, 0] = m[:, 2, 1] - m[:, 1, 2]
    k[:, 1, 3] = k[:, 3, 1] = m[:, 0, 2] - m[:, 2, 0]
    k[:, 2, 3] = k[:, 3, 2] = m[:, 1, 0] - m[:, 0, 1]
    _, vecs = np.linalg.eigh(k / 3.0)
    q = vecs[:, :, -1]
    q *= np.where(q[:, 3:] < 0, -1.0, 1.0)
    return q.reshape(*R.shape[:-2], 4)


def quaternion_to_rotation(q) -> np.ndarray:
    """Quaternions (..., 4) ``qx qy qz qw`` → rotation matrices (..., 3, 3) (normalised first)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    R = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )  # fmt: skip
    return R.reshape(*q.shape[:-1], 3, 3)
