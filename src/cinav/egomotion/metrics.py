"""Trajectory error metrics for egomotion (thesis chapter 3, section 3.4, table 3.1).

Pure numpy: poses in, numbers out. Two families live here.

* The usual benchmark metrics, as evo and the TUM RGB-D benchmark define them: the absolute
  trajectory error (ATE, RMSE of position differences after an optional rigid
  Umeyama/Kabsch alignment) and the relative pose error (RPE over a frame step ``delta``).
* The thesis's table 3.1 errors, computed *without* any alignment: both trajectories start at the
  same (first) frame and the estimate is compared as it is.

Reading of the thesis (section 3.4, table 3.1): "The error is calculated against the nominal
trajectory of the robot. Mean error along the path, accumulated error and final position error are
shown in millimeters." The numbers fix the definitions: for every row, accumulated / mean = 269
(e.g. Zinsser 3419386 / 12711 = 269.0, Besl 2501695 / 9300 = 269.0), and table 3.2 says the
sample path has 269 frames. So, with ``e_i = ‖p̂_i − p_i‖`` the Euclidean distance between the
estimated and nominal positions at frame ``i``:

* mean error = ``mean_i e_i``;
* accumulated error = ``Σ_i e_i`` (the sum of the per-frame errors, not the drift of a sum);
* final error = ``e_{n-1}``, the distance at the last frame (small for Besl and Chow because the
  path is a closed loop and those estimates barely leave the start, as the thesis remarks).

Units are those of the input positions; the dictionary keys say ``_m`` because TUM trajectories
are in metres — pass millimetres and the numbers are millimetres.

The pose conversions (:func:`planar_to_matrix`, :func:`planar_to_matrix4`,
:func:`matrix_to_planar`, :func:`compose_relative`) live in :mod:`cinav.geometry`; they are
re-exported here for one release.

Pose conventions: planar poses are ``(x, y, θ)`` with θ in radians (``degrees=True`` where the
thesis's degrees are wanted), counter-clockwise about +z; homogeneous poses are (3, 3) for the
plane and (4, 4) in 3-D, mapping body coordinates to world coordinates.
"""

from __future__ import annotations

import numpy as np

from cinav._checks import as_real_array
from cinav.errors import InputError
from cinav.geometry import compose_relative as compose_relative
from cinav.geometry import matrix_to_planar as matrix_to_planar
from cinav.geometry import planar_to_matrix as planar_to_matrix
from cinav.geometry import planar_to_matrix4 as planar_to_matrix4
from cinav.geometry import rotation_angle

__all__ = [
    "absolute_trajectory_error",
    "align_rigid",
    "compose_relative",
    "matrix_to_planar",
    "planar_to_matrix",
    "planar_to_matrix4",
    "position_errors",
    "relative_pose_error",
    "trajectory_errors",
]


def _as_poses(name: str, value) -> np.ndarray:
    """Planar (n, 3), positions (n, 2)/(n, 3) or matrices (n, k, k) → (n, 4, 4) matrices.

    Position-only arrays get identity rotations (only the position metrics then mean anything).
    """
    a = as_real_array(name, value, (2, 3)).astype(np.float64)
    n = a.shape[0]
    if a.ndim == 3:
        if a.shape[1:] == (4, 4):
            return a
        if a.shape[1:] == (3, 3):
            m = np.tile(np.eye(4), (n, 1, 1))
            m[:, :2, :2] = a[:, :2, :2]
            m[:, :2, 3] = a[:, :2, 2]
            return m
        raise InputError(f"{name}: expected (n, 3, 3) or (n, 4, 4) matrices, got {a.shape}")
    raise InputError(f"{name}: expected homogeneous matrices, got shape {a.shape}")


def _positions(name: str, value) -> np.ndarray:
    a = as_real_array(name, value, (2, 3)).astype(np.float64)
    if a.ndim == 3:
        return _as_poses(name, a)[:, :3, 3]
    if a.shape[1] not in (2, 3):
        raise InputError(f"{name}: expected positions (n, 2) or (n, 3), got shape {a.shape}")
    return a


def _pair(estimated, reference, planar_poses: bool):
    """Both trajectories as (n, 4, 4), checking lengths; (n, 3) means planar (x, y, θ)."""
    if planar_poses:
        est = planar_to_matrix4(as_real_array("estimated", estimated, 2))
        ref = planar_to_matrix4(as_real_array("reference", reference, 2))
    else:
        est, ref = _as_poses("estimated", estimated), _as_poses("reference", reference)
    if len(est) != len(ref):
        raise InputError(
            f"estimated and reference must have the same number of poses, got {len(est)} "
            f"and {len(ref)}"
        )
    return est, ref


def align_rigid(source, target, *, with_scale: bool = False):
    """Least-squares similarity (Umeyama 1991) taking ``source`` points onto ``target``.

    Parameters
    ----------
    source, target : (n, d) corresponding points, d = 2 or 3.
    with_scale : also fit a scale ``s`` (default: rigid, ``s = 1``).

    Returns
    -------
    R : (d, d) rotation (det +1), t : (d,), s : float, such that ``target ≈ s R source + t``.

    Examples
    --------
    >>> R, t, s = align_rigid([[0, 0], [1, 0], [0, 1]], [[1, 1], [1, 2], [0, 1]])
    >>> (np.round(R, 6) + 0.0).tolist(), (np.round(t, 6) + 0.0).tolist(), s
    ([[0.0, -1.0], [1.0, 0.0]], [1.0, 1.0], 1.0)
    """
    x = _positions("source", source)
    y = _positions("target", target)
    if x.shape != y.shape:
        raise InputError(f"source and target must have the same shape, got {x.shape} and {y.shape}")
    mx, my = x.mean(0), y.mean(0)
    xc, yc = x - mx, y - my
    cov = yc.T @ xc / len(x)
    u, d, vt = np.linalg.svd(cov)
    s_fix = np.eye(x.shape[1])
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s_fix[-1, -1] = -1.0
    R = u @ s_fix @ vt
    scale = 1.0
    if with_scale:
        var = (xc**2).sum() / len(x)
        scale = float(np.trace(np.diag(d) @ s_fix) / var) if var > 0 else 1.0
    t = my - scale * R @ mx
    return R, t, scale


def position_errors(estimated, reference) -> np.ndarray:
    """Per-frame Euclidean distances ``‖p̂_i − p_i‖`` without any alignment, shape (n,).

    Accepts positions (n, 2) / (n, 3) or homogeneous poses (n, 3, 3) / (n, 4, 4).
    """
    a, b = _positions("estimated", estimated), _positions("reference", reference)
    if a.shape != b.shape:
        raise InputError(
            f"estimated and reference positions must have the same shape, got {a.shape} and "
            f"{b.shape}"
        )
    return np.linalg.norm(a - b, axis=1)


def absolute_trajectory_error(estimated, reference, *, align: str = "rigid") -> float:
    """ATE: RMSE of the position differences after alignment.

    ``align`` is ``"rigid"`` (Umeyama without scale, the default), ``"scale"`` (with scale) or
    ``"none"``. Positions or homogeneous poses, as :func:`position_errors`.
    """
    a, b = _positions("estimated", estimated), _positions("reference", reference)
    if a.shape != b.shape:
        raise InputError(f"estimated and reference must match, got {a.shape} and {b.shape}")
    if align not in ("rigid", "scale", "none"):
        raise InputError(f"align: expected 'rigid', 'scale' or 'none', got {align!r}")
    if align != "none" and len(a) >= 2:
        R, t, s = align_rigid(a, b, with_scale=align == "scale")
        a = s * a @ R.T + t
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def relative_pose_error(estimated, reference, *, delta: int = 1) -> tuple[float, float]:
    """RPE over a step of ``delta`` frames: (translation RMSE, rotation RMSE in degrees).

    With ``E_i = (Q_i⁻¹ Q_{i+Δ})⁻¹ (P_i⁻¹ P_{i+Δ})`` (Sturm et al. 2012), the translation error
    is ``‖trans(E_i)‖`` and the rotation error its angle; both are summarised by their RMSE over
    all ``i`` (evo's default statistic). Poses are homogeneous (n, 3, 3) / (n, 4, 4); use
    :func:`trajectory_errors` for planar ``(x, y, θ)``. Returns ``(nan, nan)`` when
    ``delta >= n``.
    """
    est, ref = _as_poses("estimated", estimated), _as_poses("reference", reference)
    if len(est) != len(ref):
        raise InputError(f"estimated and reference lengths differ: {len(est)} and {len(ref)}")
    if isinstance(delta, bool) or not isinstance(delta, (int, np.integer)) or delta < 1:
        raise InputError(f"delta: expected an integer >= 1, got {delta!r}")
    n = len(est)
    if delta >= n:
        return float("nan"), float("nan")
    inv = np.linalg.inv
    d_est = inv(est[:-delta]) @ est[delta:]
    d_ref = inv(ref[:-delta]) @ ref[delta:]
    err = inv(d_ref) @ d_est
    trans = np.linalg.norm(err[:, :3, 3], axis=1)
    rot = np.rad2deg(rotation_angle(err))
    return float(np.sqrt(np.mean(trans**2))), float(np.sqrt(np.mean(rot**2)))


def trajectory_errors(
    estimated,
    reference,
    *,
    align: str = "rigid",
    delta: int = 1,
    degrees: bool = False,
) -> dict[str, float]:
    """All metrics of one estimated trajectory against its reference.

    Parameters
    ----------
    estimated, reference : (n, 3) planar poses ``(x, y, θ)`` or (n, 3, 3) / (n, 4, 4) matrices.
    align : alignment for the ATE only ("rigid", "scale", "none"); the table-3.1 errors are
        never aligned.
    delta : RPE frame step.
    degrees : planar θ given in degrees.

    Returns
    -------
    dict with ``ate_rmse_m``, ``rpe_trans_m``, ``rpe_rot_deg``, ``mean_error_m``,
    ``accumulated_error_m``, ``final_error_m`` and ``n_frames``.

    Notes
    -----
    Table 3.1 of the thesis; see the module docstring for the reading of its definitions.

    Examples
    --------
    >>> ref = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    >>> est = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [2.0, 1.0, 0.0]]
    >>> e = trajectory_errors(est, ref)
    >>> e["mean_error_m"], e["accumulated_error_m"], e["final_error_m"], round(e["ate_rmse_m"], 9)
    (1.0, 3.0, 1.0, 0.0)
    """
    est_a = np.asarray(estimated, dtype=float) if not hasattr(estimated, "shape") else estimated
    planar = np.ndim(est_a) == 2
    if planar and degrees:
        e_arr = as_real_array("estimated", estimated, 2).astype(np.float64).copy()
        r_arr = as_real_array("reference", reference, 2).astype(np.float64).copy()
        e_arr[:, 2] = np.deg2rad(e_arr[:, 2])
        r_arr[:, 2] = np.deg2rad(r_arr[:, 2])
        estimated, reference = e_arr, r_arr
    if planar:
        for name, v in (("estimated", estimated), ("reference", reference)):
            if np.shape(v)[-1] != 3:
                raise InputError(f"{name}: expected planar poses (n, 3), got {np.shape(v)}")
    est, ref = _pair(estimated, reference, planar)
    pe, pr = est[:, :3, 3], ref[:, :3, 3]
    e = np.linalg.norm(pe - pr, axis=1)
    rpe_t, rpe_r = relative_pose_error(est, ref, delta=delta)
    return {
        "ate_rmse_m": absolute_trajectory_error(pe, pr, align=align),
        "rpe_trans_m": rpe_t,
        "rpe_rot_deg": rpe_r,
        "mean_error_m": float(e.mean()),
        "accumulated_error_m": float(e.sum()),
        "final_error_m": float(e[-1]),
        "n_frames": len(e),
    }
