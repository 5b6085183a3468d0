"""The particle-filter variant of :class:`~cinav.navigation.ekf.PlanarEKF` (section 3.4).

Same interface, :meth:`PlanarParticleFilter.step` ``(u, Q, z, R)``. Each particle is a pose;
for the relative step measurement the proposal is the step's posterior given both sensors,
``N(ŝ, S)`` of :func:`~cinav.navigation.ekf.fuse_steps` (the optimal proposal: every particle's
weight is then multiplied by the same ``N(z; u, Q + R)``, so the step leaves the weights
equal), and each particle draws its own step from it. The particle cloud keeps the
non-Gaussian shapes that the EKF's linearisation loses: a banana after a long turn with a
poor heading. :meth:`PlanarParticleFilter.update_pose` weighs the particles with an absolute
pose measurement whose likelihood is a Gaussian mixed with a uniform outlier term, the case
of a place recognised in two corridors that look alike (the multimodal case); systematic
resampling when the effective sample size falls below half.
"""

from __future__ import annotations

import numpy as np

from cinav._checks import check_int, check_random_state
from cinav.navigation.ekf import (
    FilterEstimate,
    _check_step,
    fuse_steps,
    wrap_angle,
)

__all__ = ["PlanarParticleFilter"]


class PlanarParticleFilter:
    """Particle filter over ``(x, y, θ)`` with :class:`~cinav.navigation.ekf.PlanarEKF`'s step.

    Parameters
    ----------
    n_particles : int
    pose, covariance : optional
        Initial Gaussian (default: all particles at the origin).
    random_state : None, int or numpy.random.Generator

    Examples
    --------
    >>> pf = PlanarParticleFilter(2000, random_state=0)
    >>> Q = np.diag([0.01, 0.01, 0.001])
    >>> est = pf.step([1.0, 0.0, 0.0], Q, [1.2, 0.0, 0.0], Q)
    >>> bool(abs(est.pose[0] - 1.1) < 0.01), bool(abs(est.covariance[0, 0] - 0.005) < 0.001)
    (True, True)
    """

    def __init__(self, n_particles: int = 400, pose=None, covariance=None, *, random_state=None):
        self.n = check_int("n_particles", n_particles, low=10)
        self.rng = check_random_state(random_state)
        x0 = np.zeros(3) if pose is None else _check_step("pose", pose, (3,))
        self.particles = np.tile(x0, (self.n, 1))
        if covariance is not None:
            P = _check_step("covariance", covariance, (3, 3))
            self.particles += self.rng.multivariate_normal(np.zeros(3), P, self.n)
        self.weights = np.full(self.n, 1.0 / self.n)

    @property
    def estimate(self) -> FilterEstimate:
        """Weighted mean (θ as the mean's angle plus the weighted mean of the wrapped offsets)
        and weighted covariance."""
        w, p = self.weights, self.particles
        ref = p[int(np.argmax(w)), 2]
        dth = wrap_angle(p[:, 2] - ref)
        mean = np.array([w @ p[:, 0], w @ p[:, 1], ref + w @ dth])
        d = np.column_stack([p[:, 0] - mean[0], p[:, 1] - mean[1], dth - (mean[2] - ref)])
        cov = (d * w[:, None]).T @ d / max(1.0 - float(w @ w), 1e-12)
        return FilterEstimate(mean, 0.5 * (cov + cov.T))

    def step(self, u, Q, z=None, R=None) -> FilterEstimate:
        """Move every particle by a step drawn from the fused step's Gaussian."""
        u = _check_step("u", u, (3,))
        Q = _check_step("Q", Q, (3, 3))
        zz = None if z is None else _check_step("z", z, (3,))
        RR = None if R is None else _check_step("R", R, (3, 3))
        s, S = fuse_steps(u, Q, zz, RR)
        L = np.linalg.cholesky(S + 1e-15 * np.eye(3))
        steps = s + self.rng.standard_normal((self.n, 3)) @ L.T
        p = self.particles
        c, sn = np.cos(p[:, 2]), np.sin(p[:, 2])
        self.particles = np.column_stack([
            p[:, 0] + c * steps[:, 0] - sn * steps[:, 1],
            p[:, 1] + sn * steps[:, 0] + c * steps[:, 1],
            p[:, 2] + steps[:, 2],
        ])  # fmt: skip
        return self.estimate

    def update_pose(self, z, R, *, outlier_probability: float = 0.1) -> FilterEstimate:
        """Weigh by an absolute pose ``z`` (covariance ``R``) with a uniform outlier term."""
        zz = _check_step("z", z, (3,))
        Ri = np.linalg.inv(_check_step("R", R, (3, 3)))
        d = np.column_stack(
            [self.particles[:, :2] - zz[:2], wrap_angle(self.particles[:, 2] - zz[2])]
        )
        lik = np.exp(-0.5 * np.einsum("ni,ij,nj->n", d, Ri, d))
        w = self.weights * (
            (1 - outlier_probability) * lik
            + outlier_probability * lik.max(initial=0.0) * 1e-3
            + 1e-300
        )
        self.weights = w / w.sum()
        if 1.0 / float(self.weights @ self.weights) < self.n / 2:
            self._resample()
        return self.estimate

    def _resample(self) -> None:
        """Systematic resampling."""
        pos = (self.rng.random() + np.arange(self.n)) / self.n
        idx = np.searchsorted(np.cumsum(self.weights), pos).clip(0, self.n - 1)
        self.particles = self.particles[idx]
        self.weights = np.full(self.n, 1.0 / self.n)
