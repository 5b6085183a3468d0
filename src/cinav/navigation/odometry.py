"""The odometry's error model as the filters see it: per-walk biases and per-step noise (3.4).

The Pioneer's odometry errs in two ways (:class:`~cinav.simulate.tof_walk.ToFOdometryModel`,
calibrated on the thesis's table 3.1): terms fixed for a walk (the wheels' common diameter
error, the wheelbase error that scales every turn, a drift of unequal wheels) and terms new at
every step (translation noise, slip while turning). A filter that reads the per-walk terms as
per-step noise is inconsistent: the errors of its steps are correlated, the covariance grows
like ``n`` where the error grows like ``n²``, and the NEES over a walk leaves the χ² band.
:class:`OdometryModel` keeps the biases as states instead: the true increment of a step is

.. math::

    Δs = k_s\\, Δs_o, \\qquad Δθ = k_θ\\, (Δθ_o − δ\\,|Δs_o|),

with ``b = (k_s, k_θ, δ)`` estimated by the filter from the prior ``N((1, 1, 0),
diag(σ_s², σ_θ², σ_δ²))``, the model's documented per-walk standard deviations (first order:
``1/(1 + ε) ≈ 1 − ε``), and the per-step noise ``σ²(Δs) = σ_step²|Δs|``,
``σ²(Δθ) = (σ_slip Δθ)²`` on top. The step in the previous pose's frame is the chord of an arc,
``(Δs, Δs tan(Δθ/2), Δθ)`` (``Δs`` the travel along the previous heading, as the simulator's
odometry integrates it), with a small σ floor on the translation (the routes' line-to-arc joints).

Odometry poses (x, y, θ) m, m, rad as the Navigator reads them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cinav.errors import InputError
from cinav.navigation.config import NavigationConfig
from cinav.navigation.ekf import relative

__all__ = ["OdometryModel"]


@dataclass(frozen=True)
class OdometryModel:
    """Per-walk biases and per-step noise of the odometry (1 σ).

    Attributes
    ----------
    scale_sd : float
        Per walk: the wheels' common scale error (fraction of the distance).
    turn_sd : float
        Per walk: the turn scale error (fraction of the angle).
    drift_sd_rad_per_m : float
        Per walk: heading drift (rad per metre).
    step_sd_m : float
        Per step: translation noise, times √(step / m).
    slip_sd : float
        Per step: heading noise while turning, times |turn|.
    lateral_sd_m : float
        Per step: a floor on either translation's σ (the chord model's joints; a turn on the
        spot whose centre is not the odometry's; a 1e-5 m σ made iSAM2's system singular).

    Examples
    --------
    >>> m = OdometryModel(0.01, 0.2, 0.004, 0.003, 0.15, 0.002)
    >>> u, Jb, Q = m.step(np.array([0.5, 0.0]), np.array([1.1, 1.0, 0.0]))
    >>> np.round(u, 3).tolist(), Jb[0].tolist()
    ([0.55, 0.0, 0.0], [0.5, 0.0, 0.0])
    """

    scale_sd: float
    turn_sd: float
    drift_sd_rad_per_m: float
    step_sd_m: float
    slip_sd: float
    lateral_sd_m: float

    @classmethod
    def from_config(cls, config: NavigationConfig) -> OdometryModel:
        return cls(config.odo_scale_sd, config.odo_turn_sd, config.odo_drift_sd_rad_per_m,
                   config.odo_step_sd_m, config.odo_slip_sd, config.odo_lateral_sd)  # fmt: skip

    def prior(self) -> tuple[np.ndarray, np.ndarray]:
        """The biases' prior ``(k_s, k_θ, δ)``: mean (1, 1, 0) and the per-walk variances."""
        sd = np.array([self.scale_sd, self.turn_sd, self.drift_sd_rad_per_m])
        return np.array([1.0, 1.0, 0.0]), np.diag(np.maximum(sd, 1e-9) ** 2)

    @staticmethod
    def increment(previous: np.ndarray, current: np.ndarray) -> np.ndarray:
        """The odometry's own increment ``(Δs_o, Δθ_o)`` between two of its poses.

        ``Δs_o`` along the mid heading (the odometry integrates its travel at
        ``θ + Δθ/2``), ``Δθ_o`` accumulated (whole turns kept).
        """
        a, b = np.asarray(previous, float), np.asarray(current, float)
        if a.shape != (3,) or b.shape != (3,):
            raise InputError(f"increment: expected two (3,) poses, got {a.shape}, {b.shape}")
        u = relative(a, b)
        dth = float(b[2] - a[2])
        h = dth / 2
        return np.array([u[0] * np.cos(h) + u[1] * np.sin(h), dth])

    def step(self, m: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The step ``u`` (Δx, Δy, Δθ) for the increment ``m`` and the biases ``b``.

        Returns ``u``, ``∂u/∂b`` (3, 3) and the per-step noise's covariance of ``u`` (3, 3).
        """
        ds_o, dth_o = float(m[0]), float(m[1])
        ks, kt, dd = (float(v) for v in b)
        a = abs(ds_o)
        ds, dth = ks * ds_o, kt * (dth_o - dd * a)
        t = np.tan(dth / 2)
        u = np.array([ds, ds * t, dth])
        # ∂u/∂(Δs, Δθ), then the chain through ∂(Δs, Δθ)/∂b
        Jn = np.array([[1.0, 0.0], [t, ds / (2 * np.cos(dth / 2) ** 2)], [0.0, 1.0]])
        Jm = np.array([[ds_o, 0.0, 0.0], [0.0, dth_o - dd * a, -kt * a]])
        N = np.diag([self.step_sd_m**2 * abs(ds) + 1e-10, (self.slip_sd * dth) ** 2 + 1e-10])
        Q = Jn @ N @ Jn.T
        Q[:2, :2] += np.eye(2) * self.lateral_sd_m**2  # a turn on the spot is not exact either
        return u, Jn @ Jm, Q

    def white(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The step at the prior's mean with the per-walk terms read as per-step noise.

        The covariance a filter without bias states uses (``odo_bias=False``): the biases'
        prior spread added to every step as if it were new at each.
        """
        b0, Pb = self.prior()
        u, Jb, Q = self.step(m, b0)
        return u, Q + Jb @ Pb @ Jb.T
