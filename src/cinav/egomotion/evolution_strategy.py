r"""Planar registration of two codebooks by the thesis's (μ/ρ + λ) Evolution Strategy.

Thesis section 3.2.3 (eqs. 3.2-3.6, figure 3.7, algorithm 3.1 steps 4-6) and appendix B.3.

Conventions
-----------
**Plane.** The robot moves on the floor, so only a planar motion is searched. Points are
``(n, 2)`` arrays ``(x, y)`` or ``(n, 3)`` arrays ``(x, y, z)``; the ground plane is always the
first two columns ``(x, y)`` and the third column is the height, which the transform leaves
unchanged. Nearest-neighbour distances are taken in all the columns given (a wall point at the
wrong height does not match), so for ``(n, 3)`` input the height still helps the matching.
Callers whose camera frame has another up axis reorder the columns first.

**Transform.** An individual ``h = (Δx, Δy, Δθ)`` stands for the matrix of eq. 3.2 and is
applied to the *source* to land on the *target*::

    p' = R(Δθ) · p + (Δx, Δy),   R(θ) = [[cos θ, −sin θ], [sin θ, cos θ]]

so ``es_register(S_t, S_{t+1})`` returns ``T_t`` of eq. 3.3 with ``Ŝ_{t+1} = T_t · S_t``.
Units are those of the points (the thesis works in millimetres) and radians.

Decisions where the text leaves a choice
----------------------------------------
* **Initial population** (step 4): ``n_initial = 30`` individuals, each ``h_0 + N(0, σ)``
  with ``h_0 = (0, 0, 0)`` (or ``initial``); ``h_0`` itself is not kept.
* **Couples** (ρ = 2): λ/2 couples, each two *distinct* parents drawn uniformly without
  replacement from the μ parents, independently per couple.
* **Crossover** (figure 3.7): deterministic, ``o1 = (Δx_p1, Δy_p2, Δθ_p1)`` and
  ``o2 = (Δx_p2, Δy_p1, Δθ_p2)``; see :func:`crossover`.
* **Mutation**: every trait of every offspring gets ``N(0, σ_c)`` with a fixed ``σ`` per
  component (no self-adaptation, as in the thesis). The thesis prints no values; defaults are
  ``σ = (10 mm, 10 mm, 0.5°)``, which cover inter-frame motions of a slow indoor robot within
  a few tens of generations and still allow millimetre refinement through selection.
  With a fixed σ much larger than ``delta`` the parents rarely all fall within 1 mm of each
  other, so the run usually ends at ``max_generations`` (300, about 0.5 s for 200 vs 200
  points); with ``σ ≈ delta`` the rule of eqs. 3.5-3.6 ends it, after more generations.
* **Selection**: plus-selection, the μ best of parents ∪ offspring; ties keep the earlier
  (older) individual, so the best fitness never worsens (elitism, B.3).
* **Stopping** (eqs. 3.5, 3.6): after each selection, stop when the largest Euclidean distance
  between two parents in ``(Δx, Δy)`` is below ``delta`` (1 mm) *and* all parents' ``Δθ`` lie
  within ``theta_tol`` of each other (eq. 3.6 asks for equality, which never holds with
  real-valued mutation; we use a tolerance, default 1e-3 rad ≈ 0.06°), or after
  ``max_generations``.
* **Fitness**: the median (default) or mean of the nearest-neighbour distances from each
  transformed source point to the target; one ``cKDTree`` of the target (or of a denser
  ``target_cloud``) is built per registration and all candidates of a generation are queried
  in one batch.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from cinav.errors import ConfigError, InputError
from cinav.lattice._validation import as_real_array, check_positive, check_random_state

__all__ = [
    "ESResult",
    "EvolutionStrategy",
    "apply_transform",
    "crossover",
    "es_register",
    "matching_fitness",
]

_FITNESS = ("median", "mean")
DEFAULT_SIGMA = (10.0, 10.0, float(np.deg2rad(0.5)))


@dataclass(frozen=True)
class ESResult:
    """Outcome of one ES registration.

    Attributes
    ----------
    transform : ndarray, shape (3,)
        The best individual ``(Δx, Δy, Δθ)``; apply with :func:`apply_transform`.
    fitness : float
        Its fitness (median or mean matching distance, in point units).
    generations : int
        Generations run after the initial population.
    evaluations : int
        Fitness evaluations, initial population included.
    converged : bool
        True when the stopping rule (eqs. 3.5-3.6) ended the run, False at ``max_generations``.
    history : ndarray, shape (generations + 1,)
        Best fitness after the initial population and after every generation.
    parents : ndarray, shape (mu, 3)
        The last parent population, best first.
    """

    transform: np.ndarray
    fitness: float
    generations: int
    evaluations: int
    converged: bool
    history: np.ndarray = field(repr=False)
    parents: np.ndarray = field(repr=False)


def _rotation_translation(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = np.cos(h[:, 2]), np.sin(h[:, 2])
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (P, 2, 2)
    return rot, h[:, :2]


def apply_transform(points: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Apply one or many planar transforms ``p' = R(Δθ) p + (Δx, Δy)`` to ``points``.

    Parameters
    ----------
    points : ndarray, shape (n, 2) or (n, 3)
        ``(x, y[, z])``; z is left unchanged.
    h : array_like, shape (3,) or (P, 3)
        ``(Δx, Δy, Δθ)`` in point units and radians.

    Returns
    -------
    ndarray, shape (n, d) for one transform or (P, n, d) for many.

    Examples
    --------
    >>> apply_transform(np.array([[1.0, 0.0]]), [0.0, 2.0, np.pi / 2]).round(12)
    array([[0., 3.]])
    """
    pts = np.asarray(points, dtype=float)
    hh = np.asarray(h, dtype=float)
    single = hh.ndim == 1
    hh = np.atleast_2d(hh)
    rot, t = _rotation_translation(hh)
    out = np.broadcast_to(pts, (hh.shape[0], *pts.shape)).copy()
    out[..., :2] = np.einsum("pij,nj->pni", rot, pts[:, :2]) + t[:, None, :]
    return out[0] if single else out


def matching_fitness(
    source: np.ndarray, tree: cKDTree, h: np.ndarray, *, fitness: str = "median"
) -> np.ndarray:
    """Fitness of each candidate in ``h`` (shape (P, 3)): one batched kd-tree query.

    The matching distance of a transformed source point is its Euclidean distance to the
    nearest point of the tree (section 3.2.3, "Fitness function"); the fitness is the median
    (robust to non-overlapping parts) or the mean of those distances. Returns shape (P,).
    """
    moved = apply_transform(source, np.atleast_2d(h))
    p, n, d = moved.shape
    dist, _ = tree.query(moved.reshape(p * n, d), k=1)
    dist = dist.reshape(p, n)
    return np.median(dist, axis=1) if fitness == "median" else dist.mean(axis=1)


def crossover(p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The deterministic crossover of figure 3.7.

    ``o1 = (Δx_p1, Δy_p2, Δθ_p1)`` and ``o2 = (Δx_p2, Δy_p1, Δθ_p2)``. Works row-wise on
    arrays of shape (3,) or (m, 3) (m couples at once).

    Examples
    --------
    >>> crossover(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]))
    (array([1., 5., 3.]), array([4., 2., 6.]))
    """
    a = np.asarray(p1, dtype=float)
    b = np.asarray(p2, dtype=float)
    o1 = a.copy()
    o2 = b.copy()
    o1[..., 1] = b[..., 1]
    o2[..., 1] = a[..., 1]
    return o1, o2


def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ConfigError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_sigma(sigma: object) -> np.ndarray:
    s = np.asarray(sigma, dtype=float)
    if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise ConfigError(
            f"sigma: expected three finite non-negative values (σx, σy, σθ), got {sigma!r}"
        )
    return s


def _converged(parents: np.ndarray, delta: float, theta_tol: float) -> bool:
    xy = parents[:, :2]
    span = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)).max()
    return bool(span < delta and np.ptp(parents[:, 2]) <= theta_tol)


def es_register(
    source: object,
    target: object,
    *,
    rng: object = None,
    fitness: str = "median",
    target_cloud: object = None,
    sigma: object = DEFAULT_SIGMA,
    n_initial: int = 30,
    mu: int = 10,
    n_offspring: int = 20,
    delta: float = 1.0,
    theta_tol: float = 1e-3,
    max_generations: int = 300,
    initial: object = (0.0, 0.0, 0.0),
) -> ESResult:
    """Register ``source`` onto ``target`` by the (μ/ρ + λ)-ES of section 3.2.3.

    Parameters
    ----------
    source, target : array_like, shape (n, 2) or (n, 3)
        Codebooks at times t and t + 1 (same number of columns; x, y is the ground plane).
    rng : None, int or numpy.random.Generator
        Source of randomness; the same seed gives the same result.
    fitness : {"median", "mean"}
        Statistic of the nearest-neighbour distances (the median is the thesis's choice).
    target_cloud : array_like, optional
        Match against this denser cloud instead of the target codebook.
    sigma : (σx, σy, σθ)
        Gaussian mutation widths in point units (mm) and radians; fixed for the whole run.
    n_initial, mu, n_offspring : int
        Initial population (30), parents μ (10), offspring λ (20, even: two per couple).
    delta, theta_tol : float
        Stopping thresholds of eqs. 3.5 (in point units) and 3.6 (radians).
    max_generations : int
        Hard limit on generations.
    initial : (Δx, Δy, Δθ)
        The hypothesis the initial population is mutated from (the null motion).

    Returns
    -------
    ESResult

    Notes
    -----
    Thesis algorithm 3.1 steps 4-6, eqs. 3.2-3.6, figure 3.7. Each generation evaluates its
    λ offspring with one kd-tree query over all of them.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> s = rng.uniform(0, 1000, (100, 2))
    >>> t = apply_transform(s, [30.0, -20.0, 0.02])
    >>> r = es_register(s, t, rng=0)
    >>> bool(np.allclose(r.transform, [30.0, -20.0, 0.02], atol=[3, 3, 0.003]))
    True
    """
    src = as_real_array("source", source, 2)
    tgt = as_real_array("target", target, 2)
    if src.shape[1] not in (2, 3) or tgt.shape[1] != src.shape[1]:
        raise InputError(
            f"source and target: expected (n, 2) or (n, 3) points with the same number of "
            f"columns, got {src.shape} and {tgt.shape}"
        )
    if fitness not in _FITNESS:
        raise ConfigError(f"fitness: expected one of {_FITNESS}, got {fitness!r}")
    cloud = tgt
    if target_cloud is not None:
        cloud = as_real_array("target_cloud", target_cloud, 2)
        if cloud.shape[1] != src.shape[1]:
            raise InputError(
                f"target_cloud: expected {src.shape[1]} columns like source, got {cloud.shape}"
            )
    sig = _check_sigma(sigma)
    n_initial = _check_int("n_initial", n_initial, 1)
    mu = _check_int("mu", mu, 2)
    n_offspring = _check_int("n_offspring", n_offspring, 2)
    if n_offspring % 2:
        raise ConfigError(
            f"n_offspring: expected an even number (two per couple), got {n_offspring}"
        )
    if mu > n_initial:
        raise ConfigError(f"mu: expected at most n_initial={n_initial}, got {mu}")
    delta = check_positive("delta", delta)
    theta_tol = check_positive("theta_tol", theta_tol)
    max_generations = _check_int("max_generations", max_generations, 0)
    h0 = np.asarray(initial, dtype=float)
    if h0.shape != (3,) or not np.all(np.isfinite(h0)):
        raise ConfigError(f"initial: expected three finite values (Δx, Δy, Δθ), got {initial!r}")
    gen = check_random_state(rng)

    src = src.astype(np.float64, copy=False)
    tree = cKDTree(cloud.astype(np.float64, copy=False))

    pop = h0 + gen.normal(size=(n_initial, 3)) * sig
    fit = matching_fitness(src, tree, pop, fitness=fitness)
    evaluations = n_initial
    order = np.argsort(fit, kind="stable")[:mu]
    parents, pfit = pop[order], fit[order]
    history = [pfit[0]]
    n_couples = n_offspring // 2
    generations = 0
    converged = _converged(parents, delta, theta_tol)
    while not converged and generations < max_generations:
        # ρ = 2: each couple is two distinct parents, drawn uniformly.
        first = gen.integers(mu, size=n_couples)
        second = (first + gen.integers(1, mu, size=n_couples)) % mu
        o1, o2 = crossover(parents[first], parents[second])
        children = np.concatenate([o1, o2]) + gen.normal(size=(n_offspring, 3)) * sig
        cfit = matching_fitness(src, tree, children, fitness=fitness)
        evaluations += n_offspring
        # Plus-selection; parents first so that ties keep the older individual.
        allpop = np.concatenate([parents, children])
        allfit = np.concatenate([pfit, cfit])
        order = np.argsort(allfit, kind="stable")[:mu]
        parents, pfit = allpop[order], allfit[order]
        generations += 1
        history.append(pfit[0])
        converged = _converged(parents, delta, theta_tol)
    return ESResult(
        transform=parents[0].copy(),
        fitness=float(pfit[0]),
        generations=generations,
        evaluations=evaluations,
        converged=converged,
        history=np.asarray(history),
        parents=parents,
    )


class EvolutionStrategy:
    """Holds the ES parameters of section 3.2.3; :meth:`register` calls :func:`es_register`.

    Parameters are those of :func:`es_register`; ``random_state`` seeds a Generator that is
    built once, so successive :meth:`register` calls draw fresh numbers and a re-built
    instance with the same seed repeats them.
    """

    def __init__(
        self,
        *,
        fitness: str = "median",
        sigma: object = DEFAULT_SIGMA,
        n_initial: int = 30,
        mu: int = 10,
        n_offspring: int = 20,
        delta: float = 1.0,
        theta_tol: float = 1e-3,
        max_generations: int = 300,
        random_state: object = None,
    ) -> None:
        if fitness not in _FITNESS:
            raise ConfigError(f"fitness: expected one of {_FITNESS}, got {fitness!r}")
        self.fitness = fitness
        self.sigma = tuple(float(v) for v in _check_sigma(sigma))
        self.n_initial = n_initial
        self.mu = mu
        self.n_offspring = n_offspring
        self.delta = delta
        self.theta_tol = theta_tol
        self.max_generations = max_generations
        self.random_state = random_state
        self._rng = check_random_state(random_state)

    def register(
        self,
        source: object,
        target: object,
        *,
        target_cloud: object = None,
        initial: object = (0.0, 0.0, 0.0),
    ) -> ESResult:
        """Register ``source`` onto ``target``; see :func:`es_register`."""
        return es_register(
            source,
            target,
            rng=self._rng,
            fitness=self.fitness,
            target_cloud=target_cloud,
            sigma=self.sigma,
            n_initial=self.n_initial,
            mu=self.mu,
            n_offspring=self.n_offspring,
            delta=self.delta,
            theta_tol=self.theta_tol,
            max_generations=self.max_generations,
            initial=initial,
        )
