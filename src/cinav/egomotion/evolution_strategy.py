r"""Registration of two codebooks by the thesis's (μ/ρ + λ) Evolution Strategy: planar, as
in the thesis, or 6-DoF for a hand-held camera.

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

**6-DoF** (``dof=6``, not in the thesis): ``h = (Δx, Δy, Δz, roll, pitch, yaw)`` on (n, 3)
points in the camera's frame, ``p' = R p + t`` with ``R = Rz(yaw) · Ry(pitch) · Rx(roll)``
(scipy's extrinsic ``"xyz"`` Euler angles); :func:`transform_matrix` gives the 4×4 matrix
of either kind.

Decisions where the text leaves a choice
----------------------------------------
* **Initial population** (step 4): ``n_initial = 30`` individuals, each ``h_0 + N(0, σ_0)``
  with ``h_0 = (0, 0, 0)`` (or ``initial``); ``h_0`` itself is not kept. ``σ_0`` is
  ``initial_sigma``, the mutation σ unless given; the egomotion pipeline widens it to half
  the largest inter-frame motion of the thesis's walks
  (:class:`cinav.egomotion.config.EgomotionConfig`).
* **Couples** (ρ = 2): λ/2 couples, each two *distinct* parents drawn uniformly without
  replacement from the μ parents, independently per couple.
* **Crossover** (figure 3.7): deterministic, ``o1 = (Δx_p1, Δy_p2, Δθ_p1)`` and
  ``o2 = (Δx_p2, Δy_p1, Δθ_p2)``; for 6-DoF our reading of the figure is that the traits
  alternate between the parents, ``o1 = (x1, y2, z1, roll2, pitch1, yaw2)`` and ``o2`` the
  complement; see :func:`crossover`.
* **Mutation**: every trait of every offspring gets ``N(0, σ_c)`` with a fixed ``σ`` per
  component (no self-adaptation, as in the thesis). The thesis prints no values; defaults are
  ``σ = (10 mm, 10 mm, 0.5°)``, which cover inter-frame motions of a slow indoor robot within
  a few tens of generations and still allow millimetre refinement through selection.
  For 6-DoF the default is ``(10, 10, 10 mm, 0.5°, 0.5°, 0.5°)``.
  With a fixed σ much larger than ``delta`` the parents rarely all fall within 1 mm of each
  other, so the run usually ends at ``max_generations`` (300, about 0.5 s for 200 vs 200
  points); with ``σ ≈ delta`` the rule of eqs. 3.5-3.6 ends it, after more generations.
* **Selection**: plus-selection, the μ best of parents ∪ offspring; ties keep the earlier
  (older) individual, so the best fitness never worsens (elitism, B.3).
* **Stopping** (eqs. 3.5, 3.6): after each selection, stop when the largest Euclidean distance
  between two parents in ``(Δx, Δy)`` is below ``delta`` (1 mm) *and* all parents' ``Δθ`` lie
  within ``theta_tol`` of each other (eq. 3.6 asks for equality, which never holds with
  real-valued mutation; we use a tolerance, default 1e-3 rad ≈ 0.06°), or after
  ``max_generations``. For 6-DoF: the translation span (in 3-D) below ``delta`` and every
  angle's span at most ``theta_tol``.
* **Fitness**: the median (default) or mean of the exact nearest-neighbour distances from
  each transformed source point to the target (or to a denser ``target_cloud``). The search
  structure is built once per registration: a scipy ``cKDTree`` queried in one batch per
  generation (``backend="numpy"``), none (``"bruteforce"``), or a uniform grid with
  per-cell candidate lists inside a compiled generation loop (``"numba"``, the default when
  numba is installed; :mod:`cinav.egomotion._es_kernels`).
* **Random numbers** are drawn in blocks before the generations that use them, so every
  backend gives the same result for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from cinav._checks import as_real_array, check_int, check_positive, check_random_state
from cinav.errors import ConfigError, InputError

__all__ = [
    "BACKENDS",
    "DEFAULT_SIGMA",
    "DEFAULT_SIGMA_6DOF",
    "ESResult",
    "EvolutionStrategy",
    "apply_transform",
    "crossover",
    "es_register",
    "matching_fitness",
    "rotation_matrix",
    "transform_matrix",
]

_FITNESS = ("median", "mean")
BACKENDS = ("auto", "numba", "numpy", "bruteforce")
DEFAULT_SIGMA = (10.0, 10.0, float(np.deg2rad(0.5)))
DEFAULT_SIGMA_6DOF = (10.0, 10.0, 10.0, *(3 * (float(np.deg2rad(0.5)),)))
#: generations whose random numbers are drawn in one go (bounds memory for long runs)
_CHUNK = 512
#: brute-force distance matrices are cut into blocks of about this many entries
_BLOCK = 1 << 20


@dataclass(frozen=True)
class ESResult:
    """Outcome of one ES registration.

    Attributes
    ----------
    transform : ndarray, shape (dof,)
        The best individual, ``(Δx, Δy, Δθ)`` or ``(Δx, Δy, Δz, roll, pitch, yaw)``; apply
        with :func:`apply_transform`, or build its matrix with :func:`transform_matrix`.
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
    parents : ndarray, shape (mu, dof)
        The last parent population, best first.
    """

    transform: np.ndarray
    fitness: float
    generations: int
    evaluations: int
    converged: bool
    history: np.ndarray = field(repr=False)
    parents: np.ndarray = field(repr=False)


def rotation_matrix(h: object) -> np.ndarray:
    """Rotation part of one or many individuals: shape (3, 3) or (P, 3, 3).

    ``h`` of length 3 is planar (a rotation by Δθ about z); of length 6 its last three
    traits are (roll, pitch, yaw) with ``R = Rz(yaw) · Ry(pitch) · Rx(roll)`` — scipy's
    ``Rotation.from_euler("xyz", [roll, pitch, yaw])`` (extrinsic x, then y, then z).
    """
    hh = np.asarray(h, dtype=float)
    single = hh.ndim == 1
    hh = np.atleast_2d(hh)
    rot = np.zeros((hh.shape[0], 3, 3))
    if hh.shape[1] == 3:
        c, s = np.cos(hh[:, 2]), np.sin(hh[:, 2])
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, -s, s, c
        rot[:, 2, 2] = 1.0
    elif hh.shape[1] == 6:
        ca, sa = np.cos(hh[:, 3]), np.sin(hh[:, 3])
        cb, sb = np.cos(hh[:, 4]), np.sin(hh[:, 4])
        cc, sc = np.cos(hh[:, 5]), np.sin(hh[:, 5])
        rot[:, 0] = np.stack([cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa], -1)
        rot[:, 1] = np.stack([sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa], -1)
        rot[:, 2] = np.stack([-sb, cb * sa, cb * ca], -1)
    else:
        raise InputError(f"h: expected 3 or 6 traits per individual, got shape {hh.shape}")
    return rot[0] if single else rot


def transform_matrix(h: object) -> np.ndarray:
    """The homogeneous (4, 4) matrix of one individual (eq. 3.2, or its 6-DoF version).

    Examples
    --------
    >>> transform_matrix([1.0, 2.0, np.pi / 2]).round(12)[:2].tolist()
    [[0.0, -1.0, 0.0, 1.0], [1.0, 0.0, 0.0, 2.0]]
    >>> transform_matrix([1.0, 2.0, 3.0, 0.0, 0.0, 0.0])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    hh = np.asarray(h, dtype=float)
    if hh.shape not in ((3,), (6,)):
        raise InputError(f"h: expected 3 or 6 traits, got shape {hh.shape}")
    m = np.eye(4)
    m[:3, :3] = rotation_matrix(hh)
    m[:2, 3] = hh[:2]
    if hh.shape == (6,):
        m[2, 3] = hh[2]
    return m


def apply_transform(points: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Apply one or many transforms ``p' = R p + t`` to ``points``.

    Parameters
    ----------
    points : ndarray, shape (n, 2) or (n, 3)
        ``(x, y[, z])``. Planar transforms leave z unchanged; 6-DoF ones need (n, 3).
    h : array_like, shape (dof,) or (P, dof)
        ``(Δx, Δy, Δθ)`` or ``(Δx, Δy, Δz, roll, pitch, yaw)``, point units and radians
        (see :func:`rotation_matrix` for the Euler convention).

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
    dof = hh.shape[1]
    if dof == 6 and pts.shape[1] != 3:
        raise InputError(f"points: a 6-DoF transform needs (n, 3) points, got {pts.shape}")
    rot = np.atleast_3d(rotation_matrix(hh)).reshape(-1, 3, 3)[:, None]  # (P, 1, 3, 3)
    x, y = pts[:, 0], pts[:, 1]
    out = np.broadcast_to(pts, (hh.shape[0], *pts.shape)).copy()
    # explicit sums, in the order of the numba kernel, so both give the same bits
    if dof == 3:
        out[..., 0] = rot[..., 0, 0] * x + rot[..., 0, 1] * y + hh[:, 0:1]
        out[..., 1] = rot[..., 1, 0] * x + rot[..., 1, 1] * y + hh[:, 1:2]
    else:
        z = pts[:, 2]
        for r in range(3):
            rx, ry, rz = rot[..., r, 0], rot[..., r, 1], rot[..., r, 2]
            out[..., r] = rx * x + ry * y + rz * z + hh[:, r : r + 1]
    return out[0] if single else out


def _nn_bruteforce(q: np.ndarray, cloud: np.ndarray) -> np.ndarray:
    """Exact nearest-neighbour distances without any search structure, in blocks."""
    out = np.empty(len(q))
    step = max(1, _BLOCK // max(len(cloud), 1))
    for s in range(0, len(q), step):
        qs = q[s : s + step]
        d2 = (qs[:, 0:1] - cloud[:, 0]) ** 2
        for k in range(1, q.shape[1]):
            d2 += (qs[:, k : k + 1] - cloud[:, k]) ** 2
        out[s : s + step] = np.sqrt(d2.min(1))
    return out


def matching_fitness(
    source: np.ndarray, tree: object, h: np.ndarray, *, fitness: str = "median"
) -> np.ndarray:
    """Fitness of each candidate in ``h`` (shape (P, dof)): one batched nearest-neighbour query.

    The matching distance of a transformed source point is its Euclidean distance to the
    nearest target point (section 3.2.3, "Fitness function"); the fitness is the median
    (robust to non-overlapping parts) or the mean of those distances. ``tree`` is a
    ``cKDTree`` of the target, or the target points themselves (m, d) for a brute-force
    search (the thesis's ES without kd-trees, table 3.2). Returns shape (P,).
    """
    moved = apply_transform(source, np.atleast_2d(h))
    p, n, d = moved.shape
    if isinstance(tree, cKDTree):
        dist, _ = tree.query(moved.reshape(p * n, d), k=1)
    else:
        dist = _nn_bruteforce(moved.reshape(p * n, d), np.asarray(tree, dtype=float))
    dist = dist.reshape(p, n)
    return np.median(dist, axis=1) if fitness == "median" else dist.mean(axis=1)


def crossover(p1: np.ndarray, p2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The deterministic crossover of figure 3.7, for 3 or 6 traits.

    The traits alternate between the parents: ``o1`` takes the even-indexed traits from
    ``p1`` and the odd-indexed ones from ``p2``, ``o2`` the complement. For the planar
    individual this is the figure, ``o1 = (Δx_p1, Δy_p2, Δθ_p1)`` and
    ``o2 = (Δx_p2, Δy_p1, Δθ_p2)``; for 6-DoF it reads
    ``o1 = (x1, y2, z1, roll2, pitch1, yaw2)``. Works row-wise on arrays of shape (dof,)
    or (m, dof) (m couples at once).

    Examples
    --------
    >>> crossover(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]))
    (array([1., 5., 3.]), array([4., 2., 6.]))
    """
    a = np.asarray(p1, dtype=float)
    b = np.asarray(p2, dtype=float)
    o1 = a.copy()
    o2 = b.copy()
    o1[..., 1::2] = b[..., 1::2]
    o2[..., 1::2] = a[..., 1::2]
    return o1, o2


def _check_dof(dof: object) -> int:
    if isinstance(dof, bool) or dof not in (3, 6):
        raise ConfigError(f"dof: expected 3 (planar) or 6, got {dof!r}")
    return int(dof)


def _check_sigma(sigma: object, dof: int = 3) -> np.ndarray:
    if sigma is None:
        sigma = DEFAULT_SIGMA if dof == 3 else DEFAULT_SIGMA_6DOF
    s = np.asarray(sigma, dtype=float)
    if s.shape != (dof,) or not np.all(np.isfinite(s)) or np.any(s < 0):
        names = "(σx, σy, σθ)" if dof == 3 else "(σx, σy, σz, σroll, σpitch, σyaw)"
        raise ConfigError(
            f"sigma: expected {dof} finite non-negative values {names}, got {sigma!r}"
        )
    return s


def _check_backend(backend: object) -> str:
    from cinav.egomotion._es_kernels import HAVE_NUMBA

    if backend not in BACKENDS:
        raise ConfigError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if backend == "numba" and not HAVE_NUMBA:
        raise ConfigError(
            "backend='numba' needs numba: pip install 'cinav[fast]' (or use backend='numpy')"
        )
    if backend == "auto":
        return "numba" if HAVE_NUMBA else "numpy"
    return str(backend)


def _converged(parents: np.ndarray, delta: float, theta_tol: float) -> bool:
    nt = 2 if parents.shape[1] == 3 else 3
    t = parents[:, :nt]
    diff = t[:, None, :] - t[None, :, :]
    span = np.sqrt((diff * diff).sum(-1)).max()
    return bool(span < delta and np.all(np.ptp(parents[:, nt:], axis=0) <= theta_tol))


def _numpy_generations(src, target, parents, pfit, first, offs, noise, sig, fitness, delta,
                       theta_tol, history):  # fmt: skip
    mu = parents.shape[0]
    for g in range(first.shape[0]):
        # ρ = 2: each couple is two distinct parents, drawn uniformly.
        second = (first[g] + offs[g]) % mu
        o1, o2 = crossover(parents[first[g]], parents[second])
        children = np.concatenate([o1, o2]) + noise[g] * sig
        cfit = matching_fitness(src, target, children, fitness=fitness)
        # Plus-selection; parents first so that ties keep the older individual.
        allpop = np.concatenate([parents, children])
        allfit = np.concatenate([pfit, cfit])
        order = np.argsort(allfit, kind="stable")[:mu]
        parents, pfit = allpop[order], allfit[order]
        history.append(pfit[0])
        if _converged(parents, delta, theta_tol):
            return parents, pfit, g + 1, True
    return parents, pfit, first.shape[0], False


def es_register(
    source: object,
    target: object,
    *,
    rng: object = None,
    fitness: str = "median",
    target_cloud: object = None,
    sigma: object = None,
    n_initial: int = 30,
    mu: int = 10,
    n_offspring: int = 20,
    delta: float = 1.0,
    theta_tol: float = 1e-3,
    max_generations: int = 300,
    initial: object = None,
    initial_sigma: object = None,
    dof: int = 3,
    backend: str = "auto",
) -> ESResult:
    """Register ``source`` onto ``target`` by the (μ/ρ + λ)-ES of section 3.2.3.

    Parameters
    ----------
    source, target : array_like, shape (n, 2) or (n, 3)
        Codebooks at times t and t + 1 (same number of columns; x, y is the ground plane).
        ``dof=6`` needs (n, 3) points.
    rng : None, int or numpy.random.Generator
        Source of randomness; the same seed gives the same result, whatever the backend.
    fitness : {"median", "mean"}
        Statistic of the nearest-neighbour distances (the median is the thesis's choice).
    target_cloud : array_like, optional
        Match against this denser cloud instead of the target codebook.
    sigma : sequence of dof floats, optional
        Gaussian mutation widths in point units (mm) and radians; fixed for the whole run.
        Default :data:`DEFAULT_SIGMA` ``(10 mm, 10 mm, 0.5°)`` or, for ``dof=6``,
        :data:`DEFAULT_SIGMA_6DOF` ``(10 mm, 10 mm, 10 mm, 0.5°, 0.5°, 0.5°)``.
    n_initial, mu, n_offspring : int
        Initial population (30), parents μ (10), offspring λ (20, even: two per couple).
    delta, theta_tol : float
        Stopping thresholds of eqs. 3.5 (in point units, on the translation) and 3.6
        (radians, on the span of every angle).
    max_generations : int
        Hard limit on generations.
    initial : sequence of dof floats, optional
        The hypothesis the initial population is mutated from (default: the null motion).
    initial_sigma : sequence of dof floats, optional
        σ of that initial mutation (default: ``sigma``). The thesis gives no width; a wider
        one lets the search start where larger inter-frame motions are (see
        :class:`cinav.egomotion.config.EgomotionConfig` ``es_initial_sigma_mm``).
    dof : {3, 6}
        3: planar ``(Δx, Δy, Δθ)``, the thesis's search. 6: ``(Δx, Δy, Δz, roll, pitch,
        yaw)`` for a hand-held camera, points in the camera's frame (see
        :func:`rotation_matrix` for the Euler convention).
    backend : {"auto", "numba", "numpy", "bruteforce"}
        How the nearest neighbours are found; all give exact distances and, for the same
        seed, the same result (up to rounding). ``"numpy"``: one scipy ``cKDTree`` of the
        target and one batched query per generation (the thesis's "ES kd-trees" of table
        3.2). ``"bruteforce"``: every source point against every target point in numpy,
        no search structure (the thesis's plain "ES" row). ``"numba"``: the whole
        generation loop compiled, nearest neighbours by a ring search on a uniform grid
        over the target (exact). ``"auto"``: numba when installed, else numpy.

    Returns
    -------
    ESResult

    Notes
    -----
    Thesis algorithm 3.1 steps 4-6, eqs. 3.2-3.6, figure 3.7. The random numbers of a run
    are drawn with the Generator before the generations that use them (the couples' first
    parents, the offsets to the second, the mutations; in blocks of up to 512
    generations), so every backend consumes the same stream. A run that stops early
    leaves the Generator after the whole block.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> s = rng.uniform(0, 1000, (100, 2))
    >>> t = apply_transform(s, [30.0, -20.0, 0.02])
    >>> r = es_register(s, t, rng=0)
    >>> bool(np.allclose(r.transform, [30.0, -20.0, 0.02], atol=[3, 3, 0.003]))
    True
    """
    dof = _check_dof(dof)
    src = as_real_array("source", source, 2)
    tgt = as_real_array("target", target, 2)
    if src.shape[1] not in (2, 3) or tgt.shape[1] != src.shape[1]:
        raise InputError(
            f"source and target: expected (n, 2) or (n, 3) points with the same number of "
            f"columns, got {src.shape} and {tgt.shape}"
        )
    if dof == 6 and src.shape[1] != 3:
        raise InputError(f"source: dof=6 needs (n, 3) points, got {src.shape}")
    if fitness not in _FITNESS:
        raise ConfigError(f"fitness: expected one of {_FITNESS}, got {fitness!r}")
    cloud = tgt
    if target_cloud is not None:
        cloud = as_real_array("target_cloud", target_cloud, 2)
        if cloud.shape[1] != src.shape[1]:
            raise InputError(
                f"target_cloud: expected {src.shape[1]} columns like source, got {cloud.shape}"
            )
    sig = _check_sigma(sigma, dof)
    sig0 = sig if initial_sigma is None else _check_sigma(initial_sigma, dof)
    n_initial = check_int("n_initial", n_initial, low=1)
    mu = check_int("mu", mu, low=2)
    n_offspring = check_int("n_offspring", n_offspring, low=2)
    if n_offspring % 2:
        raise ConfigError(
            f"n_offspring: expected an even number (two per couple), got {n_offspring}"
        )
    if mu > n_initial:
        raise ConfigError(f"mu: expected at most n_initial={n_initial}, got {mu}")
    delta = check_positive("delta", delta)
    theta_tol = check_positive("theta_tol", theta_tol)
    max_generations = check_int("max_generations", max_generations, low=0)
    h0 = np.zeros(dof) if initial is None else np.asarray(initial, dtype=float)
    if h0.shape != (dof,) or not np.all(np.isfinite(h0)):
        raise ConfigError(f"initial: expected {dof} finite values, got {initial!r}")
    backend = _check_backend(backend)
    gen = check_random_state(rng)

    src = np.ascontiguousarray(src, dtype=np.float64)
    cloud = np.ascontiguousarray(cloud, dtype=np.float64)
    pop = h0 + gen.normal(size=(n_initial, dof)) * sig0
    if backend == "numba":
        from cinav.egomotion import _es_kernels as K

        grid = K.build_grid(cloud)
        gargs = grid.args
        src3 = np.zeros((len(src), 3))
        src3[:, : src.shape[1]] = src
        use_median = fitness == "median"
        fit = K.fitness_batch(src3, src.shape[1], pop, dof, use_median, *gargs)
    else:
        target_nn = cKDTree(cloud) if backend == "numpy" else cloud
        fit = matching_fitness(src, target_nn, pop, fitness=fitness)
    evaluations = n_initial
    order = np.argsort(fit, kind="stable")[:mu]
    parents, pfit = pop[order], fit[order]
    history = [pfit[0]]
    n_couples = n_offspring // 2
    generations = 0
    converged = _converged(parents, delta, theta_tol)
    while not converged and generations < max_generations:
        g = min(_CHUNK, max_generations - generations)
        first = gen.integers(mu, size=(g, n_couples))
        offs = gen.integers(1, mu, size=(g, n_couples))
        noise = gen.normal(size=(g, n_offspring, dof))
        if backend == "numba":
            hist = np.empty(g)
            parents = np.ascontiguousarray(parents)
            pfit = np.ascontiguousarray(pfit)
            ran, converged = K.run_generations(
                src3, src.shape[1], parents, pfit, first, offs, noise, sig, dof, use_median,
                delta, theta_tol, *gargs, hist, 0,
            )  # fmt: skip
            history.extend(hist[:ran].tolist())
        else:
            parents, pfit, ran, converged = _numpy_generations(
                src, target_nn, parents, pfit, first, offs, noise, sig, fitness, delta,
                theta_tol, history,
            )  # fmt: skip
        generations += int(ran)
        evaluations += n_offspring * int(ran)
    return ESResult(
        transform=parents[0].copy(),
        fitness=float(pfit[0]),
        generations=generations,
        evaluations=evaluations,
        converged=bool(converged),
        history=np.asarray(history, dtype=float),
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
        sigma: object = None,
        n_initial: int = 30,
        mu: int = 10,
        n_offspring: int = 20,
        delta: float = 1.0,
        theta_tol: float = 1e-3,
        max_generations: int = 300,
        initial_sigma: object = None,
        dof: int = 3,
        backend: str = "auto",
        random_state: object = None,
    ) -> None:
        if fitness not in _FITNESS:
            raise ConfigError(f"fitness: expected one of {_FITNESS}, got {fitness!r}")
        self.dof = _check_dof(dof)
        _check_backend(backend)
        self.fitness = fitness
        self.sigma = tuple(float(v) for v in _check_sigma(sigma, self.dof))
        self.initial_sigma = (
            None
            if initial_sigma is None
            else tuple(float(v) for v in _check_sigma(initial_sigma, self.dof))
        )
        self.n_initial = n_initial
        self.mu = mu
        self.n_offspring = n_offspring
        self.delta = delta
        self.theta_tol = theta_tol
        self.max_generations = max_generations
        self.backend = backend
        self.random_state = random_state
        self._rng = check_random_state(random_state)

    def register(
        self,
        source: object,
        target: object,
        *,
        target_cloud: object = None,
        initial: object = None,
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
            initial_sigma=self.initial_sigma,
            dof=self.dof,
            backend=self.backend,
        )
