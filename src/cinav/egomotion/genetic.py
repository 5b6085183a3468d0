"""Chow's dynamic genetic algorithm for registration (thesis ch. 3, section 3.4, tables 3.1, 3.2).

The evolutionary peer of the thesis's Evolution Strategy; the thesis notes (section 3.3) that its
median fitness follows Chow et al. [15]. Reading of Chow, Tsui & Lee (2004, "Surface registration
using a dynamic genetic algorithm", Pattern Recognition 37), implemented from the ideas:

* a real-coded chromosome holds the motion parameters: ``(Δx, Δy, Δθ)`` with ``planar=True``,
  else ``(Δx, Δy, Δz, α, β, γ)`` (x–y–z Euler angles); angles in degrees;
* fitness is the **median** of the nearest-neighbour residuals of the transformed source points
  (a fixed random subsample of ``sample`` points) against the target — robust to up to half the
  points being outliers or unmatched;
* selection by binary tournament with elitism, BLX-α blend crossover, Gaussian mutation whose
  spread is a fraction of the current search range;
* **dynamic boundaries**: every ``shrink_every`` generations the search box is re-centred on the
  best chromosome so far and its half-widths are multiplied by ``shrink``; chromosomes that fall
  outside the new box are re-drawn inside it. This is what lets a GA reach registration precision
  in a few dozen generations.

Randomness comes only from a :class:`numpy.random.Generator` (``random_state``): the same seed gives
the same transform.
"""

from __future__ import annotations

import numbers

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from cinav._checks import check_random_state
from cinav.egomotion.icp import RegistrationResult, _check_clouds
from cinav.errors import ConfigError, InputError

__all__ = ["chow_dynamic_ga"]


def _transforms(pop: np.ndarray, d: int, planar: bool) -> tuple[np.ndarray, np.ndarray]:
    """Chromosomes (p, g) → rotations (p, d, d) and translations (p, d)."""
    p = len(pop)
    R = np.tile(np.eye(d), (p, 1, 1))
    t = np.zeros((p, d))
    if planar:
        th = np.deg2rad(pop[:, 2])
        c, s = np.cos(th), np.sin(th)
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1] = c, -s, s, c
        t[:, :2] = pop[:, :2]
    else:
        R = Rotation.from_euler("xyz", pop[:, 3:6], degrees=True).as_matrix()
        t = pop[:, :3].copy()
    return R, t


def _fitness(pop, pts, tree, d, planar) -> np.ndarray:
    R, t = _transforms(pop, d, planar)
    moved = np.einsum("pij,nj->pni", R, pts) + t[:, None, :]
    dist, _ = tree.query(moved.reshape(-1, d))
    return np.median(dist.reshape(len(pop), len(pts)), axis=1)


def chow_dynamic_ga(
    source,
    target,
    *,
    planar: bool = False,
    bounds=None,
    center=None,
    population: int = 60,
    generations: int = 40,
    elite: int = 2,
    crossover_rate: float = 0.9,
    mutation_rate: float = 0.2,
    mutation_scale: float = 0.1,
    blend_alpha: float = 0.5,
    shrink: float = 0.7,
    shrink_every: int = 4,
    sample: int = 300,
    tolerance: float = 1e-6,
    random_state=None,
) -> RegistrationResult:
    """Register ``source`` onto ``target`` with Chow's dynamic genetic algorithm.

    Parameters
    ----------
    source, target : (n, d) and (m, d) point clouds, d = 2 or 3 (``planar`` is forced for d = 2).
    planar : chromosome ``(Δx, Δy, Δθ°)`` instead of ``(Δx, Δy, Δz, α°, β°, γ°)``.
    bounds : half-widths of the initial search box, one per gene (translations in the points'
        units, angles in degrees); default 10 % of the target's extent and 10°.
    center : centre of the initial box (default zeros, the identity motion).
    population, generations : GA size.
    elite : best chromosomes copied unchanged into the next generation.
    crossover_rate, blend_alpha : probability and α of BLX-α crossover.
    mutation_rate, mutation_scale : per-gene mutation probability and its Gaussian spread as a
        fraction of the current half-widths.
    shrink, shrink_every : dynamic boundaries — every ``shrink_every`` generations the box is
        centred on the best chromosome and its half-widths multiplied by ``shrink``.
    sample : number of source points (fixed random subsample) used by the fitness.
    tolerance : ``converged`` is reported when the best fitness improved by at most this much over
        the last ``shrink_every`` generations.
    random_state : None, int seed or :class:`numpy.random.Generator`.

    Returns
    -------
    RegistrationResult
        ``mean_error`` holds the best (median) fitness; ``iterations`` the generations run.

    Notes
    -----
    Chow, Tsui & Lee (2004); the thesis's "Chow" row of tables 3.1 and 3.2 (the slowest peer:
    5224 s for the 269-frame path). See the module docstring for the reading of the paper.
    """
    src, tgt = _check_clouds(source, target)
    d = src.shape[1]
    planar = bool(planar) or d == 2
    n_genes = 3 if planar else 6
    for name, v, lo in (
        ("population", population, 4),
        ("generations", generations, 1),
        ("shrink_every", shrink_every, 1),
        ("sample", sample, 3),
    ):
        if isinstance(v, bool) or not isinstance(v, (numbers.Integral, np.integer)) or v < lo:
            raise ConfigError(f"{name}: expected an integer >= {lo}, got {v!r}")
    if not 0 <= elite < population:
        raise ConfigError(f"elite: expected 0 <= elite < population, got {elite!r}")
    if not 0 < shrink <= 1:
        raise ConfigError(f"shrink: expected 0 < shrink <= 1, got {shrink!r}")
    if bounds is None:
        extent = float(np.max(np.ptp(tgt, axis=0)))
        half = np.array([0.1 * extent] * (n_genes // 2) + [10.0] * (n_genes - n_genes // 2))
        if planar:
            half = np.array([0.1 * extent, 0.1 * extent, 10.0])
    else:
        half = np.asarray(bounds, dtype=np.float64)
    if half.shape != (n_genes,) or not np.all(np.isfinite(half)) or np.any(half <= 0):
        raise InputError(f"bounds: expected {n_genes} positive half-widths, got {np.shape(bounds)}")
    mid = np.zeros(n_genes) if center is None else np.asarray(center, dtype=np.float64)
    if mid.shape != (n_genes,):
        raise InputError(f"center: expected shape ({n_genes},), got {mid.shape}")

    rng = check_random_state(random_state)
    tree = cKDTree(tgt)
    pts = src if len(src) <= sample else src[rng.choice(len(src), size=sample, replace=False)]

    pop = mid + rng.uniform(-1, 1, size=(population, n_genes)) * half
    pop[0] = mid  # the identity (or the given centre) is always a candidate
    fit = _fitness(pop, pts, tree, d, planar)
    best_i = int(np.argmin(fit))
    best, best_fit = pop[best_i].copy(), float(fit[best_i])
    history = [best_fit]
    converged = False
    g = 0
    for g in range(1, generations + 1):
        order = np.argsort(fit, kind="stable")
        children = [pop[order[:elite]]] if elite else []
        n_child = population - elite
        # binary tournaments
        a = rng.integers(0, population, size=(n_child, 2))
        b = rng.integers(0, population, size=(n_child, 2))
        pa = np.where(fit[a[:, 0]] <= fit[a[:, 1]], a[:, 0], a[:, 1])
        pb = np.where(fit[b[:, 0]] <= fit[b[:, 1]], b[:, 0], b[:, 1])
        x, y = pop[pa], pop[pb]
        lo, hi = np.minimum(x, y), np.maximum(x, y)
        span = hi - lo
        blend = rng.uniform(lo - blend_alpha * span, hi + blend_alpha * span)
        do_cross = rng.random(n_child) < crossover_rate
        kids = np.where(do_cross[:, None], blend, x)
        mutate = rng.random(kids.shape) < mutation_rate
        kids = kids + mutate * rng.normal(scale=mutation_scale * half, size=kids.shape)
        kids = np.clip(kids, mid - half, mid + half)
        children.append(kids)
        pop = np.vstack(children)
        fit = _fitness(pop, pts, tree, d, planar)
        i = int(np.argmin(fit))
        if fit[i] < best_fit:
            best, best_fit = pop[i].copy(), float(fit[i])
        history.append(best_fit)
        if g % shrink_every == 0:
            # dynamic boundaries: re-centre on the best, narrow, re-draw the members left outside
            mid = best.copy()
            half = half * shrink
            outside = np.any(np.abs(pop - mid) > half, axis=1)
            outside[int(np.argmin(fit))] = False
            n_out = int(outside.sum())
            if n_out:
                pop[outside] = mid + rng.uniform(-1, 1, size=(n_out, n_genes)) * half
                fit[outside] = _fitness(pop[outside], pts, tree, d, planar)
            if history[-1 - shrink_every] - best_fit <= tolerance:
                converged = True
                break
    R, t = _transforms(best[None, :], d, planar)
    m = np.eye(d + 1)
    m[:d, :d] = R[0]
    m[:d, d] = t[0]
    return RegistrationResult(
        transform=m, iterations=g, mean_error=best_fit, converged=converged, inlier_fraction=1.0
    )
