"""Frame-to-frame registration as a measurement: the step and its covariance (3.3, 3.4).

Section 3.4 asks for the egomotion to be fused with odometry in a Kalman or particle filter;
a filter needs each registration's uncertainty, and section 3.3 says where it fails: the
aperture problem along featureless walls, where forward motion is unobservable. The
point-to-plane Hessian says both. At the converged transform, with residuals
``r_i = n_i · (T p_i − q_i)`` and Jacobians ``J_i`` with respect to the planar increment
(Δx, Δy, Δθ), the information of the step is

.. math:: Λ = \\frac{1}{s · σ̂²} \\sum_i w_i J_i J_iᵀ,

``w_i`` the robust weights, ``σ̂²`` the weighted residual variance and ``s``
(``information_scale``) a factor for the residuals' correlation. A direction the walls do not
constrain has a near-zero eigenvalue: its variance is capped at ``max_sigma_m²`` instead of
the frame being rejected (a weak prior at the first guess, :func:`_measurement`), so the
filter keeps the observable directions of that frame.

Works in the clouds' unit (mm) inside; the returned step and covariance are in metres and
radians, the filters' units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from cinav.egomotion.point_to_plane import (
    PointToPlaneConfig,
    estimate_normals,
    point_to_plane_icp,
    voxel_downsample,
)
from cinav.geometry import matrix_to_planar, planar_to_matrix4
from cinav.navigation.config import NavigationConfig

__all__ = ["PairRegistration", "PreparedCloud", "prepare_cloud", "register_pair"]

_MM = np.diag([1e-3, 1e-3, 1.0])  # (mm, mm, rad) → (m, m, rad)


@dataclass(frozen=True)
class PreparedCloud:
    """A frame's voxels (mm, robot frame), their normals and a kd-tree over them."""

    points: np.ndarray
    normals: np.ndarray
    tree: cKDTree | None

    @property
    def usable(self) -> bool:
        return self.tree is not None


@dataclass(frozen=True)
class PairRegistration:
    """One registration of a frame onto another, as a measurement.

    Attributes
    ----------
    step : ndarray (3,)
        Pose of the source frame in the target frame: x m, y m, θ rad.
    covariance : ndarray (3, 3)
        Its covariance (m², m·rad, rad²); capped at ``max_sigma_m²`` per direction.
    inlier_fraction : float
        Source voxels matched within the final gate.
    rms_mm : float
        Weighted RMS point-to-plane residual (mm).
    observability : float
        λ_min / λ_max of the translation block of the Hessian (0: a bare wall).
    ok : bool
        Enough points on both sides and a converged, non-empty fit.
    """

    step: np.ndarray
    covariance: np.ndarray
    inlier_fraction: float
    rms_mm: float
    observability: float
    ok: bool


def prepare_cloud(cloud: np.ndarray, config: NavigationConfig) -> PreparedCloud:
    """Voxels, normals and a kd-tree of a robot-frame cloud (mm), its points below
    ``config.floor_mm`` left out (the floor's noisy returns, see :class:`NavigationConfig`)."""
    c = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
    c = c[c[:, 2] >= config.floor_mm]
    v = voxel_downsample(c, config.voxel_mm) if len(c) else c
    v = v[:: max(1, int(np.ceil(len(v) / config.target_points)))]
    if len(v) < max(config.normals_k, 20):
        return PreparedCloud(v, np.zeros_like(v), None)
    tree = cKDTree(v)
    n, _ = estimate_normals(v, config.normals_k, tree=tree)
    return PreparedCloud(v, n, tree)


def _failed(initial: np.ndarray, config: NavigationConfig) -> PairRegistration:
    """The guess (x m, y m, θ rad) with the cap's covariance in every direction."""
    big = config.max_sigma_m**2
    cov = np.diag([big, big, (np.pi / 2) ** 2])
    step = np.array(initial, dtype=np.float64)
    return PairRegistration(step, cov, 0.0, float("inf"), 0.0, False)


def register_pair(
    source: PreparedCloud,
    target: PreparedCloud,
    initial: np.ndarray,
    config: NavigationConfig,
) -> PairRegistration:
    """Register ``source`` onto ``target`` from ``initial`` (x m, y m, θ rad); Λ from the Hessian.

    Parameters
    ----------
    source, target : PreparedCloud
        :func:`prepare_cloud` of the two frames (robot frames, mm).
    initial : (3,) array
        First guess of the source's pose in the target's frame (e.g. the odometry step).
    config : NavigationConfig

    Returns
    -------
    PairRegistration
        A failed registration (too few points) returns ``initial`` with the capped covariance
        in every direction: the filter then keeps its prediction.
    """
    init = np.asarray(initial, dtype=np.float64)
    M0 = planar_to_matrix4([init[0] * 1e3, init[1] * 1e3, init[2]])
    if not (source.usable and target.usable):
        return _failed(init, config)
    p2pl = PointToPlaneConfig(
        max_distance=config.max_distance_mm,
        min_distance=config.min_distance_mm,
        schedule_iterations=max(config.icp_iterations // 2, 1),
        max_iterations=config.icp_iterations,
        kernel_scale=config.kernel_mm,
    )
    src = _subsample(source, config.source_points)
    res = point_to_plane_icp(
        src, target.points, target.normals,
        initial=M0, planar=True, config=p2pl, tree=target.tree,
    )  # fmt: skip
    T = np.asarray(res.transform)
    info, rms, frac = _information(src, target, T, config)
    if info is None:
        return _failed(init, config)
    return _measurement(T, info, rms, frac, config, init)


def _subsample(cloud: PreparedCloud, k: int) -> np.ndarray:
    """At most ``k`` of the cloud's voxels, an even stride through them (no randomness)."""
    stride = max(1, int(np.ceil(len(cloud.points) / k)))
    return cloud.points[::stride]


def _information(
    source: np.ndarray, target: PreparedCloud, T: np.ndarray, config: NavigationConfig
) -> tuple[np.ndarray | None, float, float]:
    """The Hessian Σ w J Jᵀ / (s σ̂²) at ``T`` (mm, rad), the weighted RMS, the inlier share."""
    moved = source @ T[:3, :3].T + T[:3, 3]
    d, j = target.tree.query(moved, k=1, distance_upper_bound=config.min_distance_mm)  # type: ignore[union-attr]
    m = np.isfinite(d)
    if m.sum() < 10:
        return None, float("inf"), float(m.mean())
    p, q, n = moved[m], target.points[j[m]], target.normals[j[m]]
    r = np.einsum("ij,ij->i", n, p - q)
    s = max(config.kernel_mm, 1.4826 * float(np.median(np.abs(r))))
    w = (s**2 / (s**2 + r**2)) ** 2  # Geman–McClure, as the ICP's kernel
    J = np.column_stack([n[:, 0], n[:, 1], n[:, 1] * p[:, 0] - n[:, 0] * p[:, 1]])
    var = float(np.sum(w * r**2) / max(np.sum(w) - 3.0, 1.0))
    A = (J * w[:, None]).T @ J / (max(var, 1.0) * config.information_scale)
    return A, float(np.sqrt(var)), float(m.mean())


def _measurement(
    T: np.ndarray,
    info: np.ndarray,
    rms: float,
    frac: float,
    config: NavigationConfig,
    initial: np.ndarray,
) -> PairRegistration:
    """The step and covariance from the fit's information and a weak prior at the guess.

    The cap is a prior ``N(initial, diag(max_sigma_m², max_sigma_m², (π/2)²))``: the step is
    ``(Λ + Λ₀)⁻¹ (Λ x̂ + Λ₀ x₀)`` and its covariance ``(Λ + Λ₀)⁻¹``. Where the walls constrain
    the step, ``Λ`` dominates and the fit is kept; along a direction they leave free (a bare
    corridor, a hall whose walls are out of range: only floor and ceiling) the ICP's value is
    arbitrary (it slid 120 m on hall 1) and the guess is kept, with the cap's variance.
    """
    ev_t = np.linalg.eigvalsh(info[:2, :2])
    obs = float(ev_t[0] / ev_t[-1]) if ev_t[-1] > 0 else 0.0
    x = matrix_to_planar(T)  # (mm, mm, rad)
    t = T[:2, 3]
    # the increment (about T) → the parameters: x = x(T) + Jp δ
    Jp = np.array([[1.0, 0.0, -t[1]], [0.0, 1.0, t[0]], [0.0, 0.0, 1.0]])
    Jinv = np.linalg.inv(Jp)
    info_p = Jinv.T @ info @ Jinv
    prior = np.diag([1.0 / (config.max_sigma_m * 1e3) ** 2] * 2 + [1.0 / (np.pi / 2) ** 2])
    x0 = np.array([initial[0] * 1e3, initial[1] * 1e3, initial[2]])
    d0 = x0 - x
    d0[2] = (d0[2] + np.pi) % (2 * np.pi) - np.pi
    cov_x = np.linalg.inv(info_p + prior)
    x = x + cov_x @ (prior @ d0)
    cov = _MM @ cov_x @ _MM
    step = np.array([x[0] * 1e-3, x[1] * 1e-3, x[2]])
    return PairRegistration(step, 0.5 * (cov + cov.T), frac, rms, obs, True)
