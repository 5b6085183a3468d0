"""Is the filters' covariance honest? The NEES and its χ² band (section 3.4's fusion, checked).

The normalised estimation error squared of a pose estimate ``x̂`` with covariance ``P``
against the true pose ``x``, ``ε = eᵀ P⁻¹ e`` with ``e = x − x̂`` (θ wrapped), is χ²(3) when
the filter is consistent. Averaged over ``M`` independent runs at one time step, ``M·ε̄`` is
χ²(3M): the two-sided band ``[χ²_{3M}(α/2), χ²_{3M}(1 − α/2)] / M`` (Bar-Shalom, Li &
Kirubarajan 2001, 5.4.2). Reported: the share of time steps inside the band and the mean
NEES (3 for a consistent filter).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from cinav.errors import InputError
from cinav.navigation.ekf import wrap_angle

__all__ = ["ConsistencyReport", "chi2_band", "consistency", "nees"]


def nees(true_poses, estimates, covariances) -> np.ndarray:
    """NEES per frame (n,) of poses (n, 3) m, m, rad against the truth; the first frames with a
    zero covariance (an exact start) are NaN."""
    x = np.asarray(true_poses, dtype=np.float64)
    e = np.asarray(estimates, dtype=np.float64)
    P = np.asarray(covariances, dtype=np.float64)
    if x.shape != e.shape or x.ndim != 2 or x.shape[1] != 3 or P.shape != (len(x), 3, 3):
        raise InputError(
            f"nees: expected (n, 3), (n, 3), (n, 3, 3), got {x.shape}, {e.shape}, {P.shape}"
        )
    d = x - e
    d[:, 2] = wrap_angle(d[:, 2])
    out = np.full(len(x), np.nan)
    ok = np.linalg.det(P) > 1e-18
    out[ok] = np.einsum("ni,nij,nj->n", d[ok], np.linalg.inv(P[ok]), d[ok])
    return out


def chi2_band(dof: int, runs: int, alpha: float = 0.05) -> tuple[float, float]:
    """The (1 − α) band of the run-averaged NEES of a ``dof``-dimensional state."""
    if runs < 1 or dof < 1 or not 0 < alpha < 1:
        raise InputError(
            f"chi2_band: expected dof, runs ≥ 1 and 0 < alpha < 1, got {dof}, {runs}, {alpha}"
        )
    k = dof * runs
    return float(chi2.ppf(alpha / 2, k) / runs), float(chi2.ppf(1 - alpha / 2, k) / runs)


@dataclass(frozen=True)
class ConsistencyReport:
    """The run-averaged NEES against its band."""

    mean_nees: float
    median_nees: float
    band: tuple[float, float]
    inside_fraction: float
    runs: int
    frames: int

    def as_dict(self) -> dict:
        return {
            "mean_nees": self.mean_nees, "median_nees": self.median_nees, "band": list(self.band),
            "inside_fraction": self.inside_fraction, "runs": self.runs, "frames": self.frames,
        }  # fmt: skip


def consistency(nees_runs, alpha: float = 0.05) -> ConsistencyReport:
    """The NEES of ``M`` runs (a list of (n_i,) arrays, truncated to the shortest) vs. the band."""
    runs = [np.asarray(r, dtype=np.float64) for r in nees_runs]
    if not runs:
        raise InputError("consistency: no runs")
    n = min(len(r) for r in runs)
    A = np.stack([r[:n] for r in runs])
    keep = np.isfinite(A).all(axis=0)
    avg = A[:, keep].mean(axis=0)
    lo, hi = chi2_band(3, len(runs), alpha)
    return ConsistencyReport(
        float(np.mean(avg)), float(np.median(avg)), (lo, hi),
        float(np.mean((avg >= lo) & (avg <= hi))), len(runs), int(keep.sum()),
    )  # fmt: skip
