"""Pose maths, the one home for it: planar poses, SE(3), quaternions, yaw, start frames, units.

The thesis's walks (appendices D, E) give planar poses ``(x mm, y mm, θ deg)``, θ accumulated
counter-clockwise about +z, relative to the walk's first pose; its registrations (section 3.2.4)
compose homogeneous transforms, ``P_t = P_{t−1} · T_t⁻¹``. Trajectory files (TUM, evo) store
metres and unit quaternions in ``x y z w`` order. This module converts between them, as evo's
``core/transformations.py``, ``core/lie_algebra.py`` and ``core/units.py`` do for evo; every
other part of cinav imports these functions instead of writing its own.

Conventions
-----------
* Planar poses: ``(x, y, θ)``, θ in radians unless ``degrees=True``; homogeneous poses are
  (3, 3) in the plane and (4, 4) in 3-D and map body coordinates to world coordinates.
* Quaternions: ``(qx, qy, qz, qw)`` (TUM's and scipy's scalar-last order), unit norm,
  ``qw ≥ 0`` where this module makes them.
* Units: the clouds and the thesis's tables are in millimetres, trajectory files in metres;
  :func:`mm_to_m` divides by 1000 and :func:`m_to_mm` multiplies by 1000.

Bottom layer: imports only numpy, :mod:`cinav._checks` and :mod:`cinav.errors`.
"""

from __future__ import annotations

import numpy as np

from cinav._checks import as_real_array
from cinav.errors import InputError

__all__ = [
    "MM_PER_M",
    "compose_relative",
    "m_to_mm",
    "matrices_m_to_mm",
    "matrices_mm_to_m",
    "matrix_to_planar",
    "mm_to_m",
    "planar_mm_deg_to_matrices",
    "planar_path",
    "planar_to_matrix",
    "planar_to_matrix4",
    "project_planar",
    "quaternion_to_rotation",
    "quaternion_to_yaw",
    "relative_to_first",
    "rotation_angle",
    "rotation_to_quaternion",
    "se3_to_tq",
    "to_start_frame",
    "tq_to_se3",
    "yaw",
    "yaw_to_quaternion",
]

MM_PER_M = 1000.0
"""Millimetres per metre: the clouds' unit over the trajectory files' unit."""


# --- units (evo's core/units.py) -------------------------------------------------------------


def mm_to_m(value):
    """Millimetres → metres (``value / 1000``); arrays and scalars alike."""
    return value / MM_PER_M


def m_to_mm(value):
    """Metres → millimetres (``value * 1000``); arrays and scalars alike."""
    return value * MM_PER_M


def matrices_mm_to_m(matrices) -> np.ndarray:
    """A copy of homogeneous poses (..., 4, 4) with the translation turned from mm into m."""
    out = np.array(matrices, dtype=np.float64)
    out[..., :3, 3] /= MM_PER_M
    return out


def matrices_m_to_mm(matrices) -> np.ndarray:
    """A copy of homogeneous poses (..., 4, 4) with the translation turned from m into mm."""
    out = np.array(matrices, dtype=np.float64)
    out[..., :3, 3] *= MM_PER_M
    return out


# --- planar poses ↔ homogeneous matrices -----------------------------------------------------


def planar_to_matrix(poses, *, degrees: bool = False) -> np.ndarray:
    """Planar poses ``(x, y, θ)`` (3,) or (n, 3) → homogeneous matrices (3, 3) or (n, 3, 3).

    Examples
    --------
    >>> np.round(planar_to_matrix([1.0, 2.0, 90.0], degrees=True), 6).tolist()
    [[0.0, -1.0, 1.0], [1.0, 0.0, 2.0], [0.0, 0.0, 1.0]]
    """
    p = as_real_array("poses", poses, (1, 2)).astype(np.float64)
    if p.shape[-1] != 3:
        raise InputError(f"poses: expected shape (3,) or (n, 3) of (x, y, θ), got {p.shape}")
    th = np.deg2rad(p[..., 2]) if degrees else p[..., 2]
    c, s = np.cos(th), np.sin(th)
    m = np.zeros((*p.shape[:-1], 3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = c, -s, p[..., 0]
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2] = s, c, p[..., 1]
    m[..., 2, 2] = 1.0
    return m


def planar_to_matrix4(poses, *, degrees: bool = False) -> np.ndarray:
    """Planar poses (3,) or (n, 3) → 4×4 homogeneous matrices: rotation about +z, z = 0.

    Examples
    --------
    >>> planar_to_matrix4([1.0, 2.0, 0.0])[:, 3].tolist()
    [1.0, 2.0, 0.0, 1.0]
    """
    m3 = planar_to_matrix(poses, degrees=degrees)
    m4 = np.zeros((*m3.shape[:-2], 4, 4))
    m4[..., :2, :2] = m3[..., :2, :2]
    m4[..., :2, 3] = m3[..., :2, 2]
    m4[..., 2, 2] = m4[..., 3, 3] = 1.0
    return m4


def matrix_to_planar(matrices, *, degrees: bool = False) -> np.ndarray:
    """Homogeneous (3, 3) / (4, 4) matrices, single or stacked → planar poses ``(x, y, θ)``.

    For 4×4 matrices the yaw about +z is kept; z, roll and pitch are dropped. θ lies in (-π, π].

    Examples
    --------
    >>> matrix_to_planar(planar_to_matrix([1.0, 2.0, 30.0], degrees=True), degrees=True).round(6)
    array([ 1.,  2., 30.])
    """
    m = as_real_array("matrices", matrices, (2, 3)).astype(np.float64)
    if m.shape[-2:] not in ((3, 3), (4, 4)):
        raise InputError(f"matrices: expected (..., 3, 3) or (..., 4, 4), got {m.shape}")
    k = m.shape[-1] - 1
    th = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    if degrees:
        th = np.rad2deg(th)
    return np.stack([m[..., 0, k], m[..., 1, k], th], axis=-1)


def planar_mm_deg_to_matrices(poses_mm_deg) -> np.ndarray:
    """The thesis's planar poses (n, 3) x mm, y mm, θ deg → (n, 4, 4), translation in metres.

    Examples
    --------
    >>> planar_mm_deg_to_matrices([[1000.0, 500.0, 90.0]])[0, :2, 3].tolist()
    [1.0, 0.5]
    """
    M = planar_to_matrix4(np.asarray(poses_mm_deg, dtype=np.float64).reshape(-1, 3), degrees=True)
    M[:, :2, 3] /= MM_PER_M
    return M


def project_planar(matrix) -> np.ndarray:
    """Project a 4×4 motion onto the floor plane: keep x, y and the yaw; drop z, roll, pitch."""
    return planar_to_matrix4(matrix_to_planar(matrix))


def yaw(matrices) -> np.ndarray:
    """Yaw about +z, ``atan2(R₁₀, R₀₀)`` in (-π, π], of (…, 3, 3) or (…, 4, 4) matrices."""
    m = np.asarray(matrices, dtype=np.float64)
    return np.arctan2(m[..., 1, 0], m[..., 0, 0])


def planar_path(matrices, *, degrees: bool = False) -> np.ndarray:
    """A trajectory (n, 4, 4) → planar poses (n, 3) ``(x, y, θ)`` with θ *unwrapped*.

    θ accumulates along the sequence instead of wrapping at ±180°, as the thesis's odometry
    does (appendix E's ``posiciones.txt``); x and y are in the matrices' unit.

    Examples
    --------
    >>> p = planar_path(planar_to_matrix4([[0, 0, 170.0], [1, 0, -170.0]], degrees=True),
    ...                 degrees=True)
    >>> p[:, 2].round(6).tolist()
    [170.0, 190.0]
    """
    m = np.asarray(matrices, dtype=np.float64)
    theta = np.unwrap(yaw(m))
    if degrees:
        theta = np.degrees(theta)
    return np.column_stack([m[:, 0, 3], m[:, 1, 3], theta])


def rotation_angle(matrices):
    """Angle (rad, in [0, π]) of the rotation block of (…, 3, 3) / (…, 4, 4) matrices.

    ``arccos((trace R − 1) / 2)``; a float for a single matrix.
    """
    m = np.asarray(matrices, dtype=np.float64)
    cos = (np.trace(m[..., :3, :3], axis1=-2, axis2=-1) - 1) / 2
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    return float(angle) if m.ndim == 2 else angle


# --- start frames and relative motion --------------------------------------------------------


def to_start_frame(world) -> np.ndarray:
    """World planar poses (n, 3) m, m, rad → the first pose's frame: x mm, y mm, θ deg.

    The thesis's walks give poses relative to the walk's start (x forward, y left, θ
    counter-clockwise, accumulated): ``p_i ← R(θ₀)ᵀ (p_i − p₀)``, ``θ_i ← θ_i − θ₀``.

    Examples
    --------
    >>> to_start_frame([[1.0, 1.0, np.pi / 2], [1.0, 2.0, np.pi]]).round(6).tolist()
    [[0.0, 0.0, 0.0], [1000.0, 0.0, 90.0]]
    """
    w = np.asarray(world, dtype=np.float64)
    if w.ndim != 2 or w.shape[1] != 3 or len(w) == 0:
        raise InputError(f"world: expected planar poses (n, 3) with n ≥ 1, got {w.shape}")
    d = w[:, :2] - w[0, :2]
    c, s = np.cos(w[0, 2]), np.sin(w[0, 2])
    x = c * d[:, 0] + s * d[:, 1]
    y = -s * d[:, 0] + c * d[:, 1]
    return np.column_stack([m_to_mm(x), m_to_mm(y), np.degrees(w[:, 2] - w[0, 2])])


def relative_to_first(matrices) -> np.ndarray:
    """Re-base a trajectory (n, k, k) on its first pose: ``P₀⁻¹ P_i`` (row 0 is the identity)."""
    m = np.asarray(matrices, dtype=np.float64)
    return np.linalg.inv(m[0]) @ m


def compose_relative(relative, initial=None, *, degrees: bool = False, body: bool = False):
    """Chain relative transforms into a trajectory: ``P_t = T_t ⋯ T_1 · P_0``.

    Parameters
    ----------
    relative : (n, 3) planar ``(Δx, Δy, Δθ)`` or (n, 3, 3) / (n, 4, 4) homogeneous matrices
        ``T_1 … T_n``.
    initial : pose ``P_0`` in the same form (a single (3,) or matrix); identity by default.
    degrees : Δθ (and ``initial``'s θ) in degrees.
    body : compose on the right instead, ``P_t = P_0 · T_1 ⋯ T_t`` — increments expressed in the
        moving frame, as a registration of frame ``t`` onto frame ``t − 1`` gives them
        (section 3.2.4).

    Returns
    -------
    (n + 1, 3) planar poses when ``relative`` is planar, else (n + 1, k, k) matrices; row 0 is
    ``P_0``.

    Examples
    --------
    >>> compose_relative([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]).tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    """
    r = as_real_array("relative", relative, (2, 3), allow_empty=True).astype(np.float64)
    planar = r.ndim == 2
    if planar:
        if r.shape[1] != 3:
            raise InputError(f"relative: expected (n, 3) planar steps, got shape {r.shape}")
        mats = planar_to_matrix(r, degrees=degrees) if len(r) else np.zeros((0, 3, 3))
    else:
        if r.shape[1:] not in ((3, 3), (4, 4)):
            raise InputError(f"relative: expected (n, 3, 3) or (n, 4, 4), got {r.shape}")
        mats = r
    k = mats.shape[-1]
    if initial is None:
        p0 = np.eye(k)
    elif planar:
        p0 = planar_to_matrix(initial, degrees=degrees)
    else:
        p0 = as_real_array("initial", initial, 2).astype(np.float64)
        if p0.shape != (k, k):
            raise InputError(f"initial: expected shape ({k}, {k}), got {p0.shape}")
    out = np.empty((len(mats) + 1, k, k))
    out[0] = p0
    for i, t in enumerate(mats):
        out[i + 1] = out[i] @ t if body else t @ out[i]
    if planar:
        res = matrix_to_planar(out, degrees=degrees)
        # keep θ accumulated like the thesis's odometry instead of wrapping at ±180°
        unit = 360.0 if degrees else 2 * np.pi
        res[:, 2] = np.unwrap(res[:, 2], period=unit)
        return res
    return out


# --- rotations ↔ quaternions (x y z w) -------------------------------------------------------


def rotation_to_quaternion(R) -> np.ndarray:
    """Rotation matrices (..., 3, 3) → unit quaternions (..., 4) ``qx qy qz qw`` with qw ≥ 0.

    Examples
    --------
    >>> rotation_to_quaternion(np.eye(3)).round(6).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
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
    """Quaternions (..., 4) ``qx qy qz qw`` → rotation matrices (..., 3, 3) (normalised first).

    Examples
    --------
    >>> quaternion_to_rotation([0.0, 0.0, 1.0, 1.0]).round(6).tolist()  # 90° about +z
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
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


def yaw_to_quaternion(theta) -> np.ndarray:
    """Yaw angles (n,) rad about +z → unit quaternions (n, 4) ``0 0 sin(θ/2) cos(θ/2)``."""
    half = np.asarray(theta, dtype=np.float64) / 2
    q = np.zeros((*half.shape, 4))
    q[..., 2] = np.sin(half)
    q[..., 3] = np.cos(half)
    return q


def quaternion_to_yaw(q) -> np.ndarray:
    """Unit quaternions (..., 4) ``qx qy qz qw`` → yaw about +z (rad, in (-π, π])."""
    qx, qy, qz, qw = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


def se3_to_tq(matrices) -> tuple[np.ndarray, np.ndarray]:
    """Homogeneous poses (n, 4, 4) → positions (n, 3) and quaternions (n, 4) ``qx qy qz qw``."""
    m = np.asarray(matrices, dtype=np.float64)
    if m.ndim != 3 or m.shape[1:] != (4, 4):
        raise InputError(f"matrices: expected (n, 4, 4) homogeneous poses, got {m.shape}")
    return m[:, :3, 3].copy(), rotation_to_quaternion(m[:, :3, :3]).reshape(-1, 4)


def tq_to_se3(positions, quaternions) -> np.ndarray:
    """Positions (n, 3) and quaternions (n, 4) ``qx qy qz qw`` → poses (n, 4, 4).

    A row with a non-finite entry (a frame without ground truth) gives a pose of NaNs.
    """
    t = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    if len(t) != len(q):
        raise InputError(f"positions and quaternions: {len(t)} and {len(q)} rows")
    M = np.tile(np.eye(4), (len(t), 1, 1))
    ok = np.isfinite(t).all(axis=1) & np.isfinite(q).all(axis=1)
    if ok.any():
        M[ok, :3, :3] = quaternion_to_rotation(q[ok])
        M[ok, :3, 3] = t[ok]
    M[~ok] = np.nan
    return M
