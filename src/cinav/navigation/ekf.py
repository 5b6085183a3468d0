"""The planar EKF: odometry drives the prediction, each egomotion step is a measurement (3.4).

The thesis's conclusion (3.4): "the fusion of the egomotion estimation with the odometry
information in a Kalman filter". Both sensors measure the same thing, the step between two
frames; the registration is a *relative* measurement. The filter therefore clones the previous
pose (stochastic cloning, Roumeliotis & Burdick 2002): the augmented state
``X = (x_{t−1}, x_t)`` with ``x_t = x_{t−1} ⊕ u`` (the odometry step ``u``, noise ``Q``) is
updated with ``z = ⊖x_{t−1} ⊕ x_t + v``, ``v ~ N(0, R)`` (the registration's step and
covariance, :mod:`cinav.navigation.registration`); then ``x_{t−1}`` is marginalised out. A
degenerate direction of ``R`` (a bare wall, 3.3) has a large variance there: the update leaves
the prediction along it and corrects the others.

Poses ``(x, y, θ)`` in metres and radians; steps in the frame they start from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cinav._checks import as_real_array
from cinav.errors import InputError

__all__ = [
    "FilterEstimate",
    "PlanarEKF",
    "compose",
    "compose_jacobians",
    "fuse_steps",
    "relative",
    "wrap_angle",
]


def wrap_angle(a):
    """Angles wrapped into [−π, π)."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi


def compose(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``x ⊕ u``: the pose reached from ``x`` by the step ``u`` (expressed in ``x``'s frame)."""
    c, s = np.cos(x[2]), np.sin(x[2])
    return np.array([x[0] + c * u[0] - s * u[1], x[1] + s * u[0] + c * u[1], x[2] + u[2]])


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``⊖a ⊕ b``: the pose of ``b`` in the frame of ``a`` (θ wrapped)."""
    c, s = np.cos(a[2]), np.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[2] - a[2])])


def compose_jacobians(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """∂(x ⊕ u)/∂x and ∂(x ⊕ u)/∂u."""
    c, s = np.cos(x[2]), np.sin(x[2])
    F = np.array([[1.0, 0.0, -s * u[0] - c * u[1]], [0.0, 1.0, c * u[0] - s * u[1]], [0, 0, 1.0]])
    G = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return F, G


def _relative_jacobians(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """∂(⊖a ⊕ b)/∂a and ∂(⊖a ⊕ b)/∂b."""
    c, s = np.cos(a[2]), np.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    Ha = np.array([[-c, -s, -s * dx + c * dy], [s, -c, -c * dx - s * dy], [0.0, 0.0, -1.0]])
    Hb = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return Ha, Hb


def fuse_steps(
    u: np.ndarray, Q: np.ndarray, z: np.ndarray | None, R: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """The information-weighted step from odometry ``(u, Q)`` and registration ``(z, R)``.

    ``S = (Q⁻¹ + R⁻¹)⁻¹``, ``ŝ = S (Q⁻¹ u + R⁻¹ z)`` (angles of both near each other); the
    pose-graph edge between consecutive frames and the particle filter's proposal.
    """
    if z is None or R is None:
        return np.asarray(u, float).copy(), np.asarray(Q, float).copy()
    zz = np.array(z, dtype=np.float64)
    zz[2] = u[2] + wrap_angle(zz[2] - u[2])
    Qi, Ri = np.linalg.inv(Q), np.linalg.inv(R)
    S = np.linalg.inv(Qi + Ri)
    return S @ (Qi @ u + Ri @ zz), 0.5 * (S + S.T)


@dataclass(frozen=True)
class FilterEstimate:
    """A filter's pose ``(x, y, θ)`` (m, rad, θ accumulated) and its covariance (3, 3)."""

    pose: np.ndarray
    covariance: np.ndarray


def _check_step(name: str, v, shape: tuple[int, ...]) -> np.ndarray:
    a = as_real_array(name, v, len(shape))
    if a.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {a.shape}")
    return a.astype(np.float64)


class PlanarEKF:
    """Planar EKF over ``(x, y, θ)``; :meth:`step` = odometry prediction + egomotion update.

    Parameters
    ----------
    pose : (3,) array, optional
        Initial pose (default the origin: the walk's start frame).
    covariance : (3, 3) array, optional
        Initial covariance (default zero: the start frame is exact).

    Examples
    --------
    >>> ekf = PlanarEKF()
    >>> Q = np.diag([0.01, 0.01, 0.001])
    >>> est = ekf.step([1.0, 0.0, 0.0], Q, [1.2, 0.0, 0.0], Q)
    >>> np.round(est.pose, 6).tolist(), round(float(est.covariance[0, 0]), 6)
    ([1.1, 0.0, 0.0], 0.005)
    """

    def __init__(self, pose=None, covariance=None) -> None:
        self.x = np.zeros(3) if pose is None else _check_step("pose", pose, (3,))
        self.P = (
            np.zeros((3, 3))
            if covariance is None
            else _check_step("covariance", covariance, (3, 3))
        )

    @property
    def estimate(self) -> FilterEstimate:
        return FilterEstimate(self.x.copy(), self.P.copy())

    def step(self, u, Q, z=None, R=None) -> FilterEstimate:
        """Predict with the odometry step ``u`` (covariance ``Q``); update with ``z`` (``R``).

        Parameters
        ----------
        u, z : (3,) arrays
            Steps ``(Δx, Δy, Δθ)`` in the previous pose's frame; ``z`` None: predict only.
        Q, R : (3, 3) arrays
            Their covariances.
        """
        u = _check_step("u", u, (3,))
        Q = _check_step("Q", Q, (3, 3))
        x0, P0 = self.x, self.P
        F, G = compose_jacobians(x0, u)
        x1 = compose(x0, u)
        Pa = np.block([[P0, P0 @ F.T], [F @ P0, F @ P0 @ F.T + G @ Q @ G.T]])
        Xa = np.concatenate([x0, x1])
        if z is not None:
            zz = _check_step("z", z, (3,))
            RR = _check_step("R", R, (3, 3))
            Ha, Hb = _relative_jacobians(x0, x1)
            H = np.hstack([Ha, Hb])
            y = zz - relative(x0, x1)
            y[2] = wrap_angle(y[2])
            S = H @ Pa @ H.T + RR
            K = np.linalg.solve(S, H @ Pa).T
            Xa = Xa + K @ y
            IKH = np.eye(6) - K @ H
            Pa = IKH @ Pa @ IKH.T + K @ RR @ K.T  # Joseph form
        self.x = Xa[3:]
        self.P = 0.5 * (Pa[3:, 3:] + Pa[3:, 3:].T)
        return self.estimate
