r"""Point-to-plane ICP on dense clouds: the refinement stage of cinav's hybrid egomotion.

Not in the thesis. The thesis registers two Neural Gas codebooks with its Evolution Strategy
(3.2.3); measured on simulated walks and on real depth (issue 6 of the project), the codebooks'
quantisation limits that registration to about the accuracy of "no motion": the ES finds poses
that score *better* than the true one on the codebooks. The hybrid keeps the thesis's ES as the
global, derivative-free search for the starting guess and then minimises the point-to-plane
error (Chen & Medioni 1992) of the dense source cloud against the dense target cloud with
normals:

.. math::  E(T) = \sum_i \rho\big(n_{q_i} \cdot (T p_i - q_i)\big),

``q_i`` the target point nearest to ``T p_i`` (a :class:`scipy.spatial.cKDTree`, built once per
frame), ``ρ`` a robust kernel (Geman–McClure by default, iteratively reweighted), and ``T``
either planar (Δx, Δy, Δθ about +z: the thesis's robot motion) or a full rigid motion.
Correspondences farther than ``max_distance`` are dropped; the distance shrinks geometrically
from ``max_distance`` to ``min_distance`` over the first iterations (a coarse-to-fine schedule),
so a rough starting guess is pulled in and the final steps use only close pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from cinav._checks import as_real_array
from cinav.config import Config
from cinav.egomotion.icp import RegistrationResult
from cinav.errors import ConfigError, InputError

__all__ = [
    "PointToPlaneConfig",
    "estimate_normals",
    "grid_normals",
    "point_to_plane_icp",
    "voxel_downsample",
]

_KERNELS = ("geman-mcclure", "huber", "none")


def estimate_normals(
    points: np.ndarray, k: int = 10, *, tree: cKDTree | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and planarity of each point from its ``k`` nearest neighbours.

    Returns ``(normals (n, 3), planarity (n,))``; the normal is the covariance's eigenvector of
    the smallest eigenvalue, planarity ``1 − λ_min / λ_mid`` (1 on a perfect plane, 0 on an
    isotropic blob or a line). Normals are not oriented (the point-to-plane residual does not
    need it).
    """
    p = as_real_array("points", points, 2).astype(np.float64, copy=False)
    if p.shape[1] != 3:
        raise InputError(f"points: expected (n, 3), got {p.shape}")
    if len(p) < 3:
        return np.zeros_like(p), np.zeros(len(p))
    kk = min(k, len(p))
    t = tree if tree is not None else cKDTree(p)
    _, idx = t.query(p, k=kk)
    nb = p[idx]  # (n, k, 3)
    c = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", c, c) / kk
    w, v = np.linalg.eigh(cov)
    normals = v[:, :, 0]
    planarity = 1.0 - w[:, 0] / np.maximum(w[:, 1], 1e-12)
    return normals, planarity


def grid_normals(vertices: np.ndarray, valid: np.ndarray, *, max_jump: float = 0.1) -> np.ndarray:
    """Normals of an organised cloud from its image neighbours (central differences).

    Parameters
    ----------
    vertices : ndarray, shape (h, w, 3)
        One point per pixel.
    valid : ndarray of bool, shape (h, w)
    max_jump : float
        A neighbour farther than ``max_jump`` times the point's range is a depth discontinuity:
        no normal there.

    Returns
    -------
    ndarray, shape (h, w, 3): unit normals, NaN where none can be computed. O(h·w), no search.
    """
    v = np.asarray(vertices, dtype=np.float64)
    ok = np.asarray(valid, dtype=bool)
    if v.ndim != 3 or v.shape[2] != 3 or ok.shape != v.shape[:2]:
        raise InputError(f"vertices (h, w, 3) and valid (h, w) expected, got {v.shape}, {ok.shape}")
    vv = np.where(ok[..., None], v, np.nan)
    du = np.full_like(vv, np.nan)
    dv = np.full_like(vv, np.nan)
    du[:, 1:-1] = vv[:, 2:] - vv[:, :-2]
    dv[1:-1] = vv[2:] - vv[:-2]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    rng = np.linalg.norm(vv, axis=-1, keepdims=True)
    jump = (np.linalg.norm(du, axis=-1, keepdims=True) > 2 * max_jump * rng) | (
        np.linalg.norm(dv, axis=-1, keepdims=True) > 2 * max_jump * rng
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        out = n / norm
    bad = ~np.isfinite(out).all(axis=-1, keepdims=True) | jump | (norm == 0)
    return np.where(bad, np.nan, out)


@dataclass(frozen=True)
class PointToPlaneConfig(Config):
    """Parameters of :func:`point_to_plane_icp` (distances in the clouds' unit).

    Attributes
    ----------
    max_distance : float
        Correspondence gate of the first iteration, shrinking geometrically …
    min_distance : float
        … to this one over the first ``schedule_iterations``.
    schedule_iterations : int
        Iterations over which the gate shrinks.
    max_iterations : int
        Iteration limit.
    kernel : str
        Robust kernel on the point-to-plane residual: one of ``"geman-mcclure"``,
        ``"huber"``, ``"none"``.
    kernel_scale : float
        The kernel's scale.
    adaptive_scale : bool
        Raise the kernel's scale to 1.4826 × the median absolute residual when that is larger.
    correlation : float
        With a prior (a MAP step): the residuals' information is divided by this, as
        neighbouring residuals are not independent.
    tolerance : float
        Stop when an update moves less than this (and rotates less than ``tolerance`` / 1000
        rad).
    """

    max_distance: float = 200.0
    min_distance: float = 25.0
    schedule_iterations: int = 8
    max_iterations: int = 30
    kernel: str = "geman-mcclure"
    kernel_scale: float = 10.0
    adaptive_scale: bool = True
    correlation: float = 10.0
    tolerance: float = 0.01

    def __post_init__(self) -> None:
        if self.kernel not in _KERNELS:
            raise ConfigError(f"kernel: expected one of {_KERNELS}, got {self.kernel!r}")
        if not (0 < self.min_distance <= self.max_distance):
            raise ConfigError(
                f"distances: expected 0 < min_distance <= max_distance, got "
                f"{self.min_distance}, {self.max_distance}"
            )
        if self.max_iterations < 1 or self.schedule_iterations < 0:
            raise ConfigError("max_iterations must be ≥ 1 and schedule_iterations ≥ 0")
        if self.kernel_scale <= 0 or self.tolerance <= 0:
            raise ConfigError("kernel_scale and tolerance must be positive")


def _skew_exp(w: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * (K @ K)


def _weights(r: np.ndarray, kernel: str, s: float) -> np.ndarray:
    if kernel == "geman-mcclure":
        return (s**2 / (s**2 + r**2)) ** 2
    if kernel == "huber":
        a = np.abs(r)
        return np.where(a <= s, 1.0, s / np.maximum(a, 1e-300))
    return np.ones_like(r)


def _prior_residual(T: np.ndarray, P: np.ndarray, planar: bool):
    """Parameter difference of ``T`` from the prior ``P`` and its Jacobian w.r.t. the
    left-multiplied increment ``x`` (``T ← D(x) · T``)."""
    t = T[:3, 3]
    if planar:
        e = np.array(
            [
                t[0] - P[0, 3],
                t[1] - P[1, 3],
                _wrap(np.arctan2(T[1, 0], T[0, 0]) - np.arctan2(P[1, 0], P[0, 0])),
            ]
        )
        Jp = np.array([[1.0, 0.0, -t[1]], [0.0, 1.0, t[0]], [0.0, 0.0, 1.0]])
        return e, Jp
    from scipy.spatial.transform import Rotation

    rv = Rotation.from_matrix(T[:3, :3] @ P[:3, :3].T).as_rotvec()
    e = np.concatenate([rv, t - P[:3, 3]])
    K = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    Jp = np.block([[np.eye(3), np.zeros((3, 3))], [-K, np.eye(3)]])
    return e, Jp


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def point_to_plane_icp(
    source: np.ndarray,
    target: np.ndarray,
    target_normals: np.ndarray,
    *,
    initial: np.ndarray | None = None,
    planar: bool = False,
    config: PointToPlaneConfig | None = None,
    tree: cKDTree | None = None,
    sigma=None,
    prior: np.ndarray | None = None,
    prior_information: np.ndarray | None = None,
) -> RegistrationResult:
    """Robust point-to-plane ICP of ``source`` onto ``target`` (both (n, 3)).

    Parameters
    ----------
    source, target : ndarray, shape (n, 3) and (m, 3)
    target_normals : ndarray, shape (m, 3)
        Unit normals of ``target`` (rows with NaN are never matched).
    initial : (4, 4) ndarray, optional
        Starting transform (e.g. the ES's result); identity by default.
    planar : bool
        Restrict to (Δx, Δy, Δθ about +z), the robot's motion on the floor (robot frame, z up).
    config : PointToPlaneConfig
    tree : cKDTree, optional
        A tree over the rows of ``target`` with finite normals (reused across calls).

    Returns
    -------
    RegistrationResult
        4×4 ``transform`` with ``target ≈ transform · source``; ``mean_error`` is the weighted
        mean absolute point-to-plane residual of the last iteration, ``inlier_fraction`` the
        share of source points matched within the final gate.
    """
    cfg = config or PointToPlaneConfig()
    src = as_real_array("source", source, 2).astype(np.float64, copy=False)
    tgt = as_real_array("target", target, 2).astype(np.float64, copy=False)
    nrm = np.asarray(target_normals, dtype=np.float64)
    if src.shape[1] != 3 or tgt.shape[1] != 3 or nrm.shape != tgt.shape:
        raise InputError(
            f"source (n, 3), target (m, 3) and target_normals (m, 3) expected, got "
            f"{src.shape}, {tgt.shape}, {nrm.shape}"
        )
    good = np.isfinite(nrm).all(axis=1)
    tgt, nrm = tgt[good], nrm[good]
    if tree is None or tree.n != len(tgt):
        tree = cKDTree(tgt)
    T = np.eye(4) if initial is None else np.array(initial, dtype=np.float64)
    if T.shape != (4, 4):
        raise InputError(f"initial: expected a 4×4 matrix, got {T.shape}")
    if len(src) < 6 or len(tgt) < 6:
        return RegistrationResult(T, 0, float("inf"), False, 0.0)
    ratio = (cfg.min_distance / cfg.max_distance) ** (1 / max(cfg.schedule_iterations, 1))
    gate = cfg.max_distance
    converged = False
    err, frac, it = float("inf"), 0.0, 0
    A = None
    for it in range(1, cfg.max_iterations + 1):
        moved = src @ T[:3, :3].T + T[:3, 3]
        d, j = tree.query(moved, k=1, distance_upper_bound=gate)
        m = np.isfinite(d)
        if m.sum() < 6:
            break
        p, q, n = moved[m], tgt[j[m]], nrm[j[m]]
        r = np.einsum("ij,ij->i", n, p - q)
        if sigma is not None:  # per-point noise: residuals in units of the sensor's σ
            sg = np.maximum(sigma(np.linalg.norm(q, axis=1)), 1e-9)
            r, J_scale = r / sg, 1.0 / sg
        else:
            J_scale = None
        scale = cfg.kernel_scale
        if cfg.adaptive_scale:
            scale = max(scale, 1.4826 * float(np.median(np.abs(r))))
        w = _weights(r, cfg.kernel, scale)
        if planar:
            J = np.column_stack([n[:, 0], n[:, 1], n[:, 1] * p[:, 0] - n[:, 0] * p[:, 1]])
        else:
            J = np.column_stack([np.cross(p, n), n])
        if J_scale is not None:
            J = J * J_scale[:, None]
        A = (J * w[:, None]).T @ J
        b = -(J * w[:, None]).T @ r
        if prior is not None:
            # MAP step: residuals in units of the kernel scale make A an information
            # matrix (÷ ``correlation``: neighbouring residuals are not independent), and
            # the prior adds Jpᵀ Λ Jp with the prior's parameters p(T) − p(prior).
            A = A / (scale**2 * cfg.correlation)
            b = b / (scale**2 * cfg.correlation)
            e, Jp = _prior_residual(T, prior, planar)
            A = A + Jp.T @ prior_information @ Jp
            b = b - Jp.T @ prior_information @ e
        try:
            x = np.linalg.solve(A + 1e-9 * np.trace(A) * np.eye(len(A)), b)
        except np.linalg.LinAlgError:
            break
        D = np.eye(4)
        if planar:
            c, s = np.cos(x[2]), np.sin(x[2])
            D[:2, :2] = [[c, -s], [s, c]]
            D[:2, 3] = x[:2]
            rot, trans = abs(x[2]), float(np.hypot(x[0], x[1]))
        else:
            D[:3, :3] = _skew_exp(x[:3])
            D[:3, 3] = x[3:]
            rot, trans = float(np.linalg.norm(x[:3])), float(np.linalg.norm(x[3:]))
        T = D @ T
        err = float(np.sum(w * np.abs(r)) / max(np.sum(w), 1e-300))
        frac = float(m.mean())
        if it > cfg.schedule_iterations and trans < cfg.tolerance and rot < cfg.tolerance * 1e-3:
            converged = True
            break
        gate = max(gate * ratio, cfg.min_distance)
    obs = float("nan")
    if A is not None:
        block = A[:2, :2] if planar else A[3:, 3:]
        ev = np.linalg.eigvalsh(block)
        obs = float(ev[0] / ev[-1]) if ev[-1] > 0 else 0.0
    return RegistrationResult(T, it, err, converged, frac, obs)


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """Centroids of the points falling in each cubic voxel of side ``voxel``.

    Averaging the points of a voxel divides the sensor noise by √(points per voxel) before the
    normals are estimated (at 3–7 m the SR-3000's σ is 20–60 mm, table C.1, larger than the
    pixel spacing, so normals from raw neighbours would be noise).
    """
    p = as_real_array("points", points, 2).astype(np.float64, copy=False)
    if voxel <= 0:
        raise ConfigError(f"voxel: expected a positive size, got {voxel}")
    if len(p) == 0:
        return p.copy()
    key = np.floor(p / voxel).astype(np.int64)
    key -= key.min(axis=0)
    dims = key.max(axis=0) + 1
    flat = np.ravel_multi_index(key.T, dims)
    _, inv, counts = np.unique(flat, return_inverse=True, return_counts=True)
    out = np.zeros((len(counts), p.shape[1]))
    for c in range(p.shape[1]):
        out[:, c] = np.bincount(inv, weights=p[:, c], minlength=len(counts))
    return out / counts[:, None]
