r"""Self-Organising Map on a rectangular grid, for 3D point cloud fitting.

Thesis appendix B.1 (eqs. B.1-B.4): the comparison network of section 3.2.2. Online rule

    m_i ← m_i + α(t) · h_ci(t) · (x − m_i),   h_ci(t) = exp(−‖r_c − r_i‖² / 2σ²(t)),

with ``c`` the best-matching node, ``r`` grid coordinates of a rectangular lattice, and
exponential schedules ``α(t) = α_i (α_f/α_i)^{t/t_max}`` and likewise σ. Because the grid's
neighbourhoods are fixed, the SOM leaves nodes in the empty space between separated surfaces
(figure B.3), which is why the thesis prefers Neural Gas.

Decisions: the thesis's hexagonal lattice (figure B.1) is replaced by the rectangular one the
brief asks for; initialisation is linear, on the plane of the data's two first principal
components spanning ±2 standard deviations (the ordered start recommended in B.1).
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator

from cinav._checks import as_real_array, check_random_state
from cinav.errors import ConfigError

__all__ = ["SOM", "som"]


def _linear_init(x: np.ndarray, grid: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    mean = x.mean(0)
    _, s, vt = np.linalg.svd(x - mean, full_matrices=False)
    std = s / np.sqrt(max(x.shape[0] - 1, 1))
    u = grid / np.maximum(np.array(shape, dtype=float) - 1, 1) * 2 - 1  # in [-1, 1]
    w = mean + 2 * u[:, :1] * std[0] * vt[0]
    if vt.shape[0] > 1:
        w = w + 2 * u[:, 1:2] * std[1] * vt[1]
    return w


class SOM(BaseEstimator):
    """Self-Organising Map (thesis appendix B.1), rectangular grid, Gaussian neighbourhood.

    Parameters
    ----------
    shape : (int, int)
        Grid rows and columns; ``rows * cols`` codevectors.
    n_epochs : int
        Passes over the data (samples in a fresh random order every epoch).
    alpha : (float, float)
        Initial and final learning rate.
    sigma : (float, float), optional
        Initial and final neighbourhood width in grid units; default ``(max(shape) / 2, 0.5)``.
    random_state : None, int or Generator

    Attributes
    ----------
    codebook_ : ndarray, shape (rows * cols, d)
        Row-major over the grid.
    grid_ : ndarray, shape (rows * cols, 2)
        Grid coordinates of each node.
    """

    def __init__(
        self,
        shape: tuple[int, int] = (10, 10),
        *,
        n_epochs: int = 5,
        alpha: tuple[float, float] = (0.5, 0.01),
        sigma: tuple[float, float] | None = None,
        random_state: object = None,
    ) -> None:
        self.shape = shape
        self.n_epochs = n_epochs
        self.alpha = alpha
        self.sigma = sigma
        self.random_state = random_state

    def fit(self, X: object, y: object = None) -> SOM:
        """Fit the map to ``X`` (n, d); returns self."""
        x = as_real_array("X", X, 2).astype(np.float64, copy=False)
        try:
            rows, cols = (int(v) for v in self.shape)
        except Exception:
            raise ConfigError(f"shape: expected (rows, cols), got {self.shape!r}") from None
        if rows < 1 or cols < 1:
            raise ConfigError(f"shape: expected positive sizes, got {self.shape!r}")
        ep = self.n_epochs
        ep_value: object = ep  # checked as object: mypy's int is no numbers.Integral
        if isinstance(ep_value, bool) or not isinstance(ep_value, numbers.Integral) or ep_value < 1:
            raise ConfigError(f"n_epochs: expected a positive integer, got {ep!r}")
        a0, a1 = (float(v) for v in self.alpha)
        s0, s1 = (
            (float(v) for v in self.sigma) if self.sigma is not None else (max(rows, cols) / 2, 0.5)
        )
        if min(a0, a1, s0, s1) <= 0:
            raise ConfigError("alpha and sigma: expected positive (initial, final) pairs")
        rng = check_random_state(self.random_state)
        grid = np.indices((rows, cols)).reshape(2, -1).T.astype(float)
        w = _linear_init(x, grid, (rows, cols))
        n = x.shape[0]
        t_max = ep * n
        frac = np.arange(t_max) / max(t_max - 1, 1)
        alpha_t = a0 * (a1 / a0) ** frac
        sig2_t = (s0 * (s1 / s0) ** frac) ** 2
        g2 = ((grid[:, None, :] - grid[None, :, :]) ** 2).sum(-1)  # (k, k) grid distances²
        order = np.concatenate([rng.permutation(n) for _ in range(ep)])
        for t, idx in enumerate(order):
            diff = x[idx] - w
            c = np.argmin(np.einsum("ij,ij->i", diff, diff))
            h = alpha_t[t] * np.exp(-g2[c] / (2 * sig2_t[t]))
            w += h[:, None] * diff
        self.codebook_ = w
        self.grid_ = grid
        return self


def som(X: object, shape: tuple[int, int] = (10, 10), **kwargs: Any) -> np.ndarray:
    """Fit a :class:`SOM` to ``X`` and return its codebook, shape (rows * cols, d)."""
    return SOM(shape, **kwargs).fit(X).codebook_
