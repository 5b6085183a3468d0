"""ICP registration peers of the thesis's Evolution Strategy (ch. 3, section 3.4, tables 3.1, 3.2).

The thesis compared its ES egomotion with four registration methods from a Matlab survey: Besl–McKay
ICP, Zinsser's refined ICP, Jost's multi-resolution ICP (here) and Chow's dynamic genetic algorithm
(:mod:`cinav.egomotion.genetic`). Everything is pure numpy plus :class:`scipy.spatial.cKDTree`:
point clouds (n, 2) or (n, 3) in, a :class:`RegistrationResult` out.

Every function finds the rigid transform ``T`` that takes ``source`` onto ``target``
(``target ≈ R · source + t``). With ``planar=True`` the motion is restricted to the thesis's
robot motion, ``(Δx, Δy, Δθ)`` in the x–y plane (rotation about +z, no Δz, no roll or pitch);
the thesis blames the peers' poor results on their full 3-D freedom (section 3.4), so the option
lets that explanation be tested. For (n, 3) input the transform is 4×4, for (n, 2) input 3×3.

Readings of the papers (implemented from the ideas, not from their code):

* Besl & McKay 1992: nearest-neighbour correspondences, closed-form least-squares rigid step
  (here the SVD form of Arun/Umeyama rather than the quaternion form: same minimiser), iterate until
  the mean error changes by less than ``tolerance`` or ``max_iterations`` is reached.
* Zinsser, Schnabel & Niemann 2003 ("A refined ICP algorithm for robust 3-D correspondence
  estimation"): (1) outlier rejection with a threshold derived from the distance statistics
  — here ``factor_k · median(d)``, the factor shrinking geometrically from ``initial_factor`` to
  ``final_factor`` over the iterations so early, badly aligned steps keep enough pairs and late
  ones keep only the close ones; (2) "picky" correspondences: when several source points pick the
  same target point only the closest pair is kept; (3) extrapolation of the registration
  parameters in the spirit of Besl–McKay's accelerated ICP: when two successive parameter updates
  point the same way (angle below ``extrapolation_angle_deg``) the geometric series of shrinking
  steps is summed and the extrapolated transform is kept only if it lowers the error.
* Jost & Hügli 2003 ("A multi-resolution ICP with heuristic closest point search for fast and
  robust 3-D registration of range images"): coarse-to-fine: both clouds are subsampled by
  ``factor**level``, ICP runs at the coarsest level first and each finer level starts from the
  previous level's transform. Their heuristic neighbour search is replaced by an exact kd-tree
  (faster in numpy than the heuristic would be in Python), so the results are the exact-search ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from cinav._checks import as_real_array
from cinav.errors import ConfigError, InputError

__all__ = [
    "RegistrationResult",
    "besl_mckay_icp",
    "jost_icp",
    "rigid_fit",
    "zinsser_icp",
]


@dataclass(frozen=True)
class RegistrationResult:
    """Outcome of one registration of ``source`` onto ``target``.

    Attributes
    ----------
    transform : (d + 1, d + 1) homogeneous matrix, ``target ≈ transform · source``.
    iterations : number of correspondence/fit iterations performed (all levels for Jost, all
        generations for Chow).
    mean_error : mean nearest-neighbour distance at the returned transform (over the pairs kept
        by the method's rejection rule; for Chow, the median fitness).
    converged : whether the stopping tolerance was met before the iteration limit.
    inlier_fraction : share of source points used in the last step (1.0 without rejection).
    observability : smallest over largest eigenvalue of the translational block of the
        information matrix (point-to-plane only): near 0 when a direction is unconstrained.
    """

    transform: np.ndarray
    iterations: int
    mean_error: float
    converged: bool
    inlier_fraction: float = 1.0
    observability: float = float("nan")

    def apply(self, points) -> np.ndarray:
        """Transform ``points`` (n, d) with :attr:`transform`."""
        p = np.asarray(points, dtype=np.float64)
        d = self.transform.shape[0] - 1
        return p @ self.transform[:d, :d].T + self.transform[:d, d]


def _check_clouds(source, target) -> tuple[np.ndarray, np.ndarray]:
    s = as_real_array("source", source, 2).astype(np.float64)
    t = as_real_array("target", target, 2).astype(np.float64)
    if s.shape[1] not in (2, 3) or t.shape[1] != s.shape[1]:
        raise InputError(
            f"source and target must be (n, 2) or (n, 3) point clouds of one dimension, got "
            f"{s.shape} and {t.shape}"
        )
    if len(s) < 3 or len(t) < 3:
        raise InputError(f"need at least 3 points each, got {len(s)} and {len(t)}")
    return s, t


def _check_iter(max_iterations, tolerance) -> tuple[int, float]:
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)):
        raise ConfigError(f"max_iterations: expected an integer >= 1, got {max_iterations!r}")
    if max_iterations < 1:
        raise ConfigError(f"max_iterations: expected an integer >= 1, got {max_iterations!r}")
    tol = float(tolerance)
    if not np.isfinite(tol) or tol < 0:
        raise ConfigError(f"tolerance: expected a finite number >= 0, got {tolerance!r}")
    return int(max_iterations), tol


def rigid_fit(source, target, *, planar: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form least-squares rigid motion between corresponding points (Arun et al. 1987).

    Parameters
    ----------
    source, target : (m, d) corresponding points, d = 2 or 3.
    planar : for d = 3, restrict to a rotation about +z and a translation in x–y (z is ignored:
        its residual does not depend on those parameters).

    Returns
    -------
    R : (d, d) rotation, t : (d,) such that ``target ≈ source @ R.T + t``.

    Examples
    --------
    >>> R, t = rigid_fit([[0, 0], [1, 0], [0, 1]], [[1, 1], [1, 2], [0, 1]])
    >>> (np.round(R, 6) + 0.0).tolist(), (np.round(t, 6) + 0.0).tolist()
    ([[0.0, -1.0], [1.0, 0.0]], [1.0, 1.0])
    """
    x = np.asarray(source, dtype=np.float64)
    y = np.asarray(target, dtype=np.float64)
    d = x.shape[1]
    k = 2 if (planar or d == 2) else 3
    mx, my = x[:, :k].mean(0), y[:, :k].mean(0)
    h = (x[:, :k] - mx).T @ (y[:, :k] - my)
    u, _, vt = np.linalg.svd(h)
    fix = np.eye(k)
    if np.linalg.det(vt.T @ u.T) < 0:
        fix[-1, -1] = -1.0
    rk = vt.T @ fix @ u.T
    R = np.eye(d)
    R[:k, :k] = rk
    t = np.zeros(d)
    t[:k] = my - rk @ mx
    return R, t


def _homogeneous(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    d = len(t)
    m = np.eye(d + 1)
    m[:d, :d] = R
    m[:d, d] = t
    return m


def _initial(initial, d: int) -> tuple[np.ndarray, np.ndarray]:
    if initial is None:
        return np.eye(d), np.zeros(d)
    m = as_real_array("initial", initial, 2).astype(np.float64)
    if m.shape != (d + 1, d + 1):
        raise InputError(f"initial: expected a ({d + 1}, {d + 1}) matrix, got {m.shape}")
    return m[:d, :d].copy(), m[:d, d].copy()


def _params(R: np.ndarray, t: np.ndarray, planar: bool) -> np.ndarray:
    """Registration parameters for extrapolation: (θ, tx, ty) or (rotation vector, t)."""
    if planar or len(t) == 2:
        return np.array([np.arctan2(R[1, 0], R[0, 0]), t[0], t[1]])
    return np.concatenate([Rotation.from_matrix(R).as_rotvec(), t])


def _from_params(q: np.ndarray, d: int, planar: bool) -> tuple[np.ndarray, np.ndarray]:
    R = np.eye(d)
    t = np.zeros(d)
    if planar or d == 2:
        c, s = np.cos(q[0]), np.sin(q[0])
        R[:2, :2] = [[c, -s], [s, c]]
        t[:2] = q[1:3]
    else:
        R = Rotation.from_rotvec(q[:3]).as_matrix()
        t = q[3:].copy()
    return R, t


def _icp(
    src: np.ndarray,
    tgt: np.ndarray,
    tree: cKDTree,
    *,
    planar: bool,
    max_iterations: int,
    tolerance: float,
    R: np.ndarray,
    t: np.ndarray,
    reject=None,
    extrapolate: bool = False,
    extrapolation_angle_deg: float = 10.0,
) -> RegistrationResult:
    """The shared ICP loop; ``reject(d, idx, k)`` returns the mask of pairs to keep."""
    d = src.shape[1]
    prev = np.inf
    converged = False
    history: list[np.ndarray] = []
    mask = np.ones(len(src), dtype=bool)
    err = np.inf
    k = 0

    def evaluate(R_, t_, k_):
        dist, idx = tree.query(src @ R_.T + t_)
        m = reject(dist, idx, k_) if reject is not None else np.ones(len(dist), dtype=bool)
        if m.sum() < 3:  # never let rejection starve the fit
            m = np.ones(len(dist), dtype=bool)
        return dist, idx, m, float(dist[m].mean())

    for k in range(1, max_iterations + 1):
        _, idx, mask, err = evaluate(R, t, k)
        if abs(prev - err) <= tolerance:
            converged = True
            break
        prev = err
        R, t = rigid_fit(src[mask], tgt[idx[mask]], planar=planar)
        if extrapolate:
            history.append(_params(R, t, planar))
            if len(history) >= 3:
                d1 = history[-1] - history[-2]
                d0 = history[-2] - history[-3]
                n1, n0 = np.linalg.norm(d1), np.linalg.norm(d0)
                if n1 > 0 and n0 > 0:
                    cos = float(d1 @ d0 / (n1 * n0))
                    ratio = n1 / n0
                    if cos > np.cos(np.deg2rad(extrapolation_angle_deg)) and ratio < 1.0:
                        # sum of the geometric series of shrinking steps, capped like Besl's v_max
                        gain = min(ratio / (1.0 - ratio), 25.0)
                        q = history[-1] + gain * d1
                        R2, t2 = _from_params(q, d, planar)
                        e_new = evaluate(R2, t2, k)[3]
                        e_old = evaluate(R, t, k)[3]
                        if e_new < e_old:
                            R, t = R2, t2
                            history[-1] = q
    else:
        _, _, mask, err = evaluate(R, t, k + 1)
    return RegistrationResult(
        transform=_homogeneous(R, t),
        iterations=k,
        mean_error=err,
        converged=converged,
        inlier_fraction=float(mask.mean()),
    )


def besl_mckay_icp(
    source,
    target,
    *,
    planar: bool = False,
    max_iterations: int = 50,
    tolerance: float = 1e-6,
    initial=None,
) -> RegistrationResult:
    """Besl–McKay point-to-point ICP.

    Parameters
    ----------
    source, target : (n, d) and (m, d) point clouds, d = 2 or 3.
    planar : restrict the motion to (Δx, Δy, Δθ) in the x–y plane.
    max_iterations : iteration limit.
    tolerance : stop when the mean nearest-neighbour distance changes by at most this much
        (in the points' units).
    initial : (d + 1, d + 1) starting transform; identity by default.

    Returns
    -------
    RegistrationResult

    Notes
    -----
    Besl & McKay (1992); the thesis's "Besl" row of tables 3.1 and 3.2.

    Examples
    --------
    >>> pts = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 1.0], [3.0, 3.0]])
    >>> res = besl_mckay_icp(pts + [0.1, -0.05], pts)
    >>> np.round(res.transform[:2, 2], 6).tolist(), res.converged
    ([-0.1, 0.05], True)
    """
    src, tgt = _check_clouds(source, target)
    max_iterations, tolerance = _check_iter(max_iterations, tolerance)
    R, t = _initial(initial, src.shape[1])
    return _icp(
        src, tgt, cKDTree(tgt), planar=planar, max_iterations=max_iterations,
        tolerance=tolerance, R=R, t=t,
    )  # fmt: skip


def _zinsser_rejector(initial_factor: float, final_factor: float, decay: float):
    def reject(dist: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray:
        factor = max(final_factor, initial_factor * decay ** (k - 1))
        med = float(np.median(dist))
        keep = dist <= factor * med if med > 0 else np.ones(len(dist), dtype=bool)
        # picky ICP: one source point per target point, the closest
        order = np.lexsort((dist, idx))
        first = np.ones(len(order), dtype=bool)
        first[1:] = idx[order][1:] != idx[order][:-1]
        unique = np.zeros(len(dist), dtype=bool)
        unique[order[first]] = True
        return keep & unique

    return reject


def zinsser_icp(
    source,
    target,
    *,
    planar: bool = False,
    max_iterations: int = 50,
    tolerance: float = 1e-6,
    initial=None,
    initial_factor: float = 3.0,
    final_factor: float = 1.5,
    decay: float = 0.8,
    extrapolate: bool = True,
    extrapolation_angle_deg: float = 10.0,
) -> RegistrationResult:
    """Zinsser's refined ICP: median-based shrinking outlier threshold, picky pairs, extrapolation.

    Parameters
    ----------
    source, target, planar, max_iterations, tolerance, initial : as :func:`besl_mckay_icp`.
    initial_factor, final_factor, decay : pairs farther than ``f_k · median(d)`` are rejected,
        ``f_k = max(final_factor, initial_factor · decay**(k-1))`` at iteration ``k``.
    extrapolate : extrapolate the parameters along consistent update directions.
    extrapolation_angle_deg : largest angle between two successive updates that counts as
        consistent.

    Notes
    -----
    Zinsser, Schnabel & Niemann (2003); the thesis's "Zinsser" row of tables 3.1 and 3.2, its best
    qualitative peer (figure 3.10). See the module docstring for the reading of the paper.
    """
    src, tgt = _check_clouds(source, target)
    max_iterations, tolerance = _check_iter(max_iterations, tolerance)
    if not (final_factor > 0 and initial_factor >= final_factor and 0 < decay <= 1):
        raise ConfigError(
            "zinsser_icp: need initial_factor >= final_factor > 0 and 0 < decay <= 1, got "
            f"{initial_factor!r}, {final_factor!r}, {decay!r}"
        )
    R, t = _initial(initial, src.shape[1])
    return _icp(
        src, tgt, cKDTree(tgt), planar=planar, max_iterations=max_iterations,
        tolerance=tolerance, R=R, t=t,
        reject=_zinsser_rejector(float(initial_factor), float(final_factor), float(decay)),
        extrapolate=extrapolate, extrapolation_angle_deg=float(extrapolation_angle_deg),
    )  # fmt: skip


def jost_icp(
    source,
    target,
    *,
    planar: bool = False,
    levels: int = 3,
    factor: int = 4,
    max_iterations: int = 50,
    tolerance: float = 1e-6,
    initial=None,
) -> RegistrationResult:
    """Jost & Hügli's multi-resolution ICP: coarse-to-fine, each level seeded by the previous.

    Parameters
    ----------
    source, target, planar, tolerance, initial : as :func:`besl_mckay_icp`.
    levels : number of resolution levels; level ``l`` keeps every ``factor**l``-th point of both
        clouds (at least 3), level 0 is the full resolution.
    factor : subsampling factor between successive levels.
    max_iterations : iteration limit per level.

    Notes
    -----
    Jost & Hügli (2003); the thesis's "Jost" row of tables 3.1 and 3.2. Subsampling is by a fixed
    stride, so the result is deterministic; scanned clouds are ordered, so a stride is a uniform
    subsample of the surface.
    """
    src, tgt = _check_clouds(source, target)
    max_iterations, tolerance = _check_iter(max_iterations, tolerance)
    for name, v in (("levels", levels), ("factor", factor)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ConfigError(f"{name}: expected an integer >= 1, got {v!r}")
    R, t = _initial(initial, src.shape[1])
    total = 0
    res = None
    for level in range(levels - 1, -1, -1):
        step = int(factor) ** level
        s = src[:: max(1, min(step, len(src) // 3))]
        g = tgt[:: max(1, min(step, len(tgt) // 3))]
        res = _icp(
            s, g, cKDTree(g), planar=planar, max_iterations=max_iterations,
            tolerance=tolerance, R=R, t=t,
        )  # fmt: skip
        total += res.iterations
        d = src.shape[1]
        R, t = res.transform[:d, :d], res.transform[:d, d]
    assert res is not None
    return RegistrationResult(
        transform=res.transform,
        iterations=total,
        mean_error=res.mean_error,
        converged=res.converged,
        inlier_fraction=res.inlier_fraction,
    )
