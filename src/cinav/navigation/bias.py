"""The filters with the odometry's per-walk biases as states (3.4; the correlated errors).

:class:`BiasEKF` is :class:`~cinav.navigation.ekf.PlanarEKF` over ``(x, y, θ, k_s, k_θ, δ)``:
the pose and the biases of :class:`~cinav.navigation.odometry.OdometryModel`. The prediction
takes the odometry's own increment ``m = (Δs_o, Δθ_o)``, the step ``u(m, b)`` and the per-step
noise only; the previous pose is cloned (stochastic cloning, as the planar EKF) and the
registration ``z = ⊖x_{t−1} ⊕ x_t + v`` corrects pose and biases together, so that every turn
the ToF camera sees teaches the filter the wheelbase error of the turns it does not.
:class:`BiasParticleFilter` is the particle variant: each particle carries its own biases,
moves by the optimal proposal given its own odometry step and is weighed by
``N(z; u_p, Q + R)``; after a resampling the biases are jittered by the Liu–West kernel
(shrink towards the mean, add the rest of the spread back), which keeps their mean and
covariance while the copies spread out again.

A registration that fell into a wrong minimum is an outlier, not Gaussian noise: with
``gate`` given, a step whose innovation ``yᵀ S⁻¹ y`` (``S`` the step's predicted covariance
plus ``R``, which does not grow with the pose's uncertainty: the measurement is relative)
exceeds the χ²₃ quantile ``gate`` is not used (the frame keeps the prediction; counted in
``rejected``). A degenerate direction has a large ``R`` there and passes the gate.

Both expose ``step(m, z, R) -> FilterEstimate`` of the pose (3, 3 covariance), ``bias`` and
``bias_covariance``, and ``odometry_step(m)``: the step and covariance at the current biases
for the pose graph's edges.
"""

from __future__ import annotations

import numpy as np

from cinav._checks import check_int, check_random_state, check_real
from cinav.navigation.ekf import (
    FilterEstimate,
    _check_step,
    _relative_jacobians,
    compose,
    compose_jacobians,
    relative,
    wrap_angle,
)
from cinav.navigation.odometry import OdometryModel

__all__ = ["BiasEKF", "BiasParticleFilter"]


def _check_m(m) -> np.ndarray:
    return _check_step("m", m, (2,))


def _threshold(gate: float | None) -> float:
    """The χ²₃ quantile of the innovation gate (inf: no gate)."""
    if gate is None:
        return float("inf")
    from scipy.stats import chi2

    return float(chi2.ppf(check_real("gate", gate, low=0.0, high=1.0), 3))


class BiasEKF:
    """EKF over the pose and the odometry's biases (``x, y, θ, k_s, k_θ, δ``).

    Parameters
    ----------
    model : OdometryModel
        The odometry's noise; its per-walk σ give the biases' prior.
    gate : float, optional
        Probability of the χ²₃ innovation gate (e.g. 0.999); None: every step is used.

    Examples
    --------
    >>> m = OdometryModel(0.01, 0.2, 0.004, 0.003, 0.15, 0.002)
    >>> f = BiasEKF(m)
    >>> R = np.diag([1e-6, 1e-6, 1e-6])
    >>> for _ in range(20):  # the odometry says 0.5 rad a turn, the camera 0.6: k_θ → 1.2
    ...     est = f.step([0.0, 0.5], [0.0, 0.0, 0.6], R)
    >>> round(float(f.bias[1]), 2), round(float(np.sqrt(f.bias_covariance[1, 1])), 2)
    (1.19, 0.04)
    """

    def __init__(self, model: OdometryModel, *, gate: float | None = None) -> None:
        self.model = model
        self.threshold = _threshold(gate)
        self.rejected = 0
        b0, Pb = model.prior()
        self.x = np.concatenate([np.zeros(3), b0])
        self.P = np.zeros((6, 6))
        self.P[3:, 3:] = Pb

    @property
    def estimate(self) -> FilterEstimate:
        return FilterEstimate(self.x[:3].copy(), self.P[:3, :3].copy())

    @property
    def bias(self) -> np.ndarray:
        return self.x[3:].copy()

    @property
    def bias_covariance(self) -> np.ndarray:
        return self.P[3:, 3:].copy()

    def odometry_step(self, m) -> tuple[np.ndarray, np.ndarray]:
        """The step at the current biases, its covariance with their uncertainty in it."""
        u, Jb, Q = self.model.step(_check_m(m), self.x[3:])
        return u, Q + Jb @ self.P[3:, 3:] @ Jb.T

    def step(self, m, z=None, R=None) -> FilterEstimate:
        """Predict with the odometry increment ``m``; update with the registration ``z`` (``R``)."""
        m = _check_m(m)
        x0, b = self.x[:3], self.x[3:]
        u, Jb, Q = self.model.step(m, b)
        F, G = compose_jacobians(x0, u)
        x1 = compose(x0, u)
        # (x0, b) → (x0, x1, b), plus the step's own noise on x1
        A = np.zeros((9, 6))
        A[:3, :3] = np.eye(3)
        A[3:6, :3] = F
        A[3:6, 3:] = G @ Jb
        A[6:, 3:] = np.eye(3)
        Pa = A @ self.P @ A.T
        Pa[3:6, 3:6] += G @ Q @ G.T
        Xa = np.concatenate([x0, x1, b])
        if z is not None:
            zz = _check_step("z", z, (3,))
            RR = _check_step("R", R, (3, 3))
            Ha, Hb = _relative_jacobians(x0, x1)
            H = np.hstack([Ha, Hb, np.zeros((3, 3))])
            y = zz - relative(x0, x1)
            y[2] = wrap_angle(y[2])
            S = H @ Pa @ H.T + RR
            if float(y @ np.linalg.solve(S, y)) > self.threshold:
                self.rejected += 1
            else:
                K = np.linalg.solve(S, H @ Pa).T
                Xa = Xa + K @ y
                IKH = np.eye(9) - K @ H
                Pa = IKH @ Pa @ IKH.T + K @ RR @ K.T  # Joseph form
        keep = np.r_[3:9]
        self.x = Xa[keep]
        P = Pa[np.ix_(keep, keep)]
        self.P = 0.5 * (P + P.T)
        return self.estimate


class BiasParticleFilter:
    """Particle filter over the pose and the odometry's biases, :class:`BiasEKF`'s ``step``.

    Parameters
    ----------
    model : OdometryModel
    n_particles : int
    random_state : None, int or numpy.random.Generator
    gate : float, optional
        As :class:`BiasEKF`'s (the innovation at the biases' mean, their spread in ``S``).
    shrink : float
        Liu–West's ``a`` (0 < a < 1): after a resampling each particle's biases become
        ``a b + (1 − a) b̄ + √(1 − a²) N(0, V)``.

    Examples
    --------
    >>> m = OdometryModel(0.01, 0.2, 0.004, 0.003, 0.15, 0.002)
    >>> f = BiasParticleFilter(m, 2000, random_state=0)
    >>> R = np.diag([1e-4, 1e-4, 1e-4])
    >>> for _ in range(5):
    ...     est = f.step([0.0, 0.5], [0.0, 0.0, 0.6], R)
    >>> bool(abs(f.bias[1] - 1.2) < 0.05)
    True
    """

    def __init__(
        self, model: OdometryModel, n_particles: int = 400, *, random_state=None,
        gate: float | None = None, shrink: float = 0.98,
    ) -> None:  # fmt: skip
        self.model = model
        self.threshold = _threshold(gate)
        self.rejected = 0
        self.n = check_int("n_particles", n_particles, low=10)
        self.rng = check_random_state(random_state)
        b0, Pb = model.prior()
        self.shrink = float(shrink)
        self.poses = np.zeros((self.n, 3))
        self.biases = b0 + self.rng.standard_normal((self.n, 3)) * np.sqrt(np.diag(Pb))
        self.weights = np.full(self.n, 1.0 / self.n)

    def _mean_cov(self, a: np.ndarray, angle: int | None = None):
        w = self.weights
        d = a.copy()
        ref = 0.0
        if angle is not None:
            ref = a[int(np.argmax(w)), angle]
            d[:, angle] = wrap_angle(a[:, angle] - ref)
        mean = w @ d
        e = d - mean
        cov = (e * w[:, None]).T @ e / max(1.0 - float(w @ w), 1e-12)
        if angle is not None:
            mean[angle] += ref
        return mean, 0.5 * (cov + cov.T)

    @property
    def estimate(self) -> FilterEstimate:
        mean, cov = self._mean_cov(self.poses, angle=2)
        return FilterEstimate(mean, cov)

    @property
    def bias(self) -> np.ndarray:
        return self._mean_cov(self.biases)[0]

    @property
    def bias_covariance(self) -> np.ndarray:
        return self._mean_cov(self.biases)[1]

    def odometry_step(self, m) -> tuple[np.ndarray, np.ndarray]:
        """The step at the biases' mean, its covariance with their spread in it."""
        m = _check_m(m)
        u, Jb, Q = self.model.step(m, self.bias)
        return u, Q + Jb @ self.bias_covariance @ Jb.T

    def step(self, m, z=None, R=None) -> FilterEstimate:
        """Move each particle by its own fused step; weigh it by how well its odometry agrees."""
        m = _check_m(m)
        n = self.n
        # per-particle steps; the noise covariance at the mean biases (it varies little)
        u0, Jb, Q = self.model.step(m, self.bias)
        U = np.empty((n, 3))
        ds_o, dth_o = m
        a = abs(ds_o)
        ds = self.biases[:, 0] * ds_o
        dth = self.biases[:, 1] * (dth_o - self.biases[:, 2] * a)
        U[:, 0], U[:, 1], U[:, 2] = ds, ds * np.tan(dth / 2), dth
        if z is not None:
            y = np.asarray(z, dtype=np.float64) - u0
            y[2] = wrap_angle(y[2])
            C0 = Q + Jb @ self.bias_covariance @ Jb.T + _check_step("R", R, (3, 3))
            if float(y @ np.linalg.solve(C0, y)) > self.threshold:
                self.rejected += 1
                z = None
        if z is None:
            S, mean = Q, U
        else:
            zz = _check_step("z", z, (3,))
            RR = _check_step("R", R, (3, 3))
            Qi, Ri = np.linalg.inv(Q), np.linalg.inv(RR)
            S = np.linalg.inv(Qi + Ri)
            S = 0.5 * (S + S.T)
            zw = np.tile(zz, (n, 1))
            zw[:, 2] = U[:, 2] + wrap_angle(zz[2] - U[:, 2])
            mean = (U @ Qi.T + zw @ Ri.T) @ S.T
            d = zw - U
            C = Q + RR
            logw = -0.5 * np.einsum("ni,ij,nj->n", d, np.linalg.inv(C), d)
            w = self.weights * np.exp(logw - logw.max())
            self.weights = w / w.sum()
        L = np.linalg.cholesky(S + 1e-15 * np.eye(3))
        steps = mean + self.rng.standard_normal((n, 3)) @ L.T
        p = self.poses
        c, sn = np.cos(p[:, 2]), np.sin(p[:, 2])
        self.poses = np.column_stack([
            p[:, 0] + c * steps[:, 0] - sn * steps[:, 1],
            p[:, 1] + sn * steps[:, 0] + c * steps[:, 1],
            p[:, 2] + steps[:, 2],
        ])  # fmt: skip
        if 1.0 / float(self.weights @ self.weights) < n / 2:
            self._resample()
        return self.estimate

    def _resample(self) -> None:
        """Systematic resampling, then the Liu–West jitter of the biases."""
        bm, V = self._mean_cov(self.biases)
        pos = (self.rng.random() + np.arange(self.n)) / self.n
        idx = np.searchsorted(np.cumsum(self.weights), pos).clip(0, self.n - 1)
        self.poses = self.poses[idx]
        a = self.shrink
        L = np.linalg.cholesky(V + 1e-18 * np.eye(3))
        jitter = self.rng.standard_normal((self.n, 3)) @ L.T * np.sqrt(1 - a * a)
        self.biases = a * self.biases[idx] + (1 - a) * bm + jitter
        self.weights = np.full(self.n, 1.0 / self.n)
