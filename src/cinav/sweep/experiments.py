"""The experiments a sweep can grid over: named, pure, seeded cell functions.

Each experiment is one cell of the thesis's parameter studies, turned into a function
``fn(**params) -> dict[str, float]``:

* ``eiha-count`` — endmember count of EIHA (algorithm A.1) against α on a linear mixture
  with known endmembers (the demonstration of A.4 in ``cinav reproduce``; the thesis's
  α = 5 → 10–14, α = 6 → 7–9 endmembers of tables 2.1–2.5);
* ``laam-endmembers`` — endmembers from the LAAM matrix (algorithm A.3) on the same kind of
  mixture, 5–30 of them as in table 2.6, and how well they span it;
* ``places-recognition`` — landmark recognition rate of section 2.4 (PCA features, their
  convex coordinates on EIHA or LAAM endmembers, k-NN) on simulated optical walks;
* ``egomotion-walk`` — path errors of table 3.1 for one method (the ES with median or mean
  fitness, its peers, cinav's point-to-plane) on a simulated ToF walk (appendix E).

A cell function touches no files, and its result depends only on its parameters: every
random draw comes from a generator built from the cell's seeds. The simulated walks are
cached per process (a sweep over α or k re-uses the same rendered frames), which changes
the time of a cell but not its numbers.

Every parameter has a type, a default and (where the full-size default would make a cell
take minutes) a smaller ``quick`` default; :func:`resolve_params` fills the defaults in so
that a cell's parameters are always complete, which is what makes its key stable.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cinav.egomotion.evaluate import METHOD_ROWS
from cinav.errors import ConfigError

__all__ = [
    "EXPERIMENTS",
    "MAX_INT",
    "Experiment",
    "Param",
    "coerce_value",
    "resolve_params",
    "run_cell",
]

ParamValue = int | float | str | bool


@dataclass(frozen=True)
class Param:
    """One parameter of an experiment.

    Parameters
    ----------
    name : str
    kind : {"int", "float", "str", "bool"}
        Values are coerced to this type (an ``int`` 5 for a float parameter becomes 5.0, a
        YAML ``125`` for a string parameter becomes ``"125"``), so that equal values give
        equal cell keys.
    default : int, float, str or bool
        The full-size value.
    quick : int, float, str or bool, optional
        The value in quick mode, where it differs.
    choices : tuple, optional
        The allowed values.
    minimum : float, optional
        The smallest allowed value (numbers only).
    maximum : float, optional
        The largest allowed value (numbers only). Sizes (samples, features, frames, …) are
        bounded so that a cell's memory and time are bounded by its spec; every integer
        parameter is bounded by :data:`MAX_INT` at least.
    help : str
    """

    name: str
    kind: str
    default: ParamValue
    quick: ParamValue | None = None
    choices: tuple[ParamValue, ...] | None = None
    minimum: float | None = None
    help: str = ""
    maximum: float | None = None


@dataclass(frozen=True)
class Experiment:
    """A named cell function and its parameters."""

    name: str
    fn: Callable[..., dict[str, float]]
    params: tuple[Param, ...]
    help: str = ""
    metrics: tuple[str, ...] = field(default_factory=tuple)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)


#: The largest integer parameter (a seed, a count): what a results table's int64 column holds.
MAX_INT = 2**63 - 1


def coerce_value(param: Param, value: object) -> ParamValue:
    """``value`` as ``param``'s type, checked against its choices and minimum.

    Raises
    ------
    ConfigError
        With a message naming what was expected (the caller adds where the value was).

    Examples
    --------
    >>> coerce_value(Param("alpha", "float", 3.0, minimum=0.0), 5)
    5.0
    >>> coerce_value(Param("room", "str", "125"), 126)
    '126'
    """
    kind = param.kind
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"expected true or false, got {value!r}")
        out: ParamValue = value
    elif kind == "int":
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise ConfigError(f"expected an integer, got {value!r}")
        out = int(value)
    elif kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise ConfigError(f"expected a number, got {value!r}")
        out = float(value)
        if not math.isfinite(out):
            raise ConfigError(f"expected a finite number, got {value!r}")
    elif kind == "str":
        if isinstance(value, bool) or not isinstance(value, (str, int)):
            raise ConfigError(f"expected a string, got {value!r}")
        out = str(value)
    else:  # pragma: no cover - a programming error in the registry
        raise TypeError(f"unknown parameter kind {kind!r}")
    if param.choices is not None and out not in param.choices:
        allowed = ", ".join(map(str, param.choices))
        raise ConfigError(f"expected one of {allowed}, got {value!r}")
    if param.minimum is not None and out < param.minimum:  # type: ignore[operator]
        raise ConfigError(f"expected a value ≥ {param.minimum:g}, got {value!r}")
    maximum = param.maximum
    if kind == "int":
        maximum = MAX_INT if maximum is None else min(maximum, MAX_INT)
    if maximum is not None and out > maximum:  # type: ignore[operator]
        raise ConfigError(f"expected a value ≤ {maximum:g}, got {value!r}")
    return out


def resolve_params(
    experiment: Experiment, values: Mapping[str, object], *, quick: bool
) -> dict[str, ParamValue]:
    """Every parameter of ``experiment``: ``values`` (coerced) over the (quick) defaults.

    The order is the experiment's parameter order, so that the table's columns are too.
    """
    out: dict[str, ParamValue] = {}
    for p in experiment.params:
        if p.name in values:
            out[p.name] = coerce_value(p, values[p.name])
        else:
            out[p.name] = p.quick if quick and p.quick is not None else p.default
    return out


# --- lattice computing (appendix A) ---------------------------------------------------------


def _linear_mixture(
    seed: int, n: int, d: int, m: int, noise: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``X = A E + noise``: ``m`` endmembers ``E`` (m, d) ~ 10 N(0, 1), Dirichlet(0.3)
    abundances ``A`` (n, m); the data of the A.4 demonstration of ``cinav reproduce``."""
    rng = np.random.default_rng(seed)
    E = 10.0 * rng.normal(size=(m, d))
    A = rng.dirichlet(np.full(m, 0.3), size=n)
    return A @ E + noise * rng.normal(size=(n, d)), A, E


def eiha_count(
    *,
    alpha: float,
    seed: int,
    data_seed: int,
    n_samples: int,
    n_features: int,
    n_true: int,
    noise: float,
    literal: bool,
) -> dict[str, float]:
    """Endmembers EIHA induces from a linear mixture, and how many true ones they hit.

    Notes
    -----
    Thesis algorithm A.1 (EIHA) with noise gain α; ``seed`` picks its first endmember
    (step 2), ``data_seed`` the mixture. ``literal`` runs the literal reading of A.1
    (shared memories, no pruning of dependent endmembers). A true endmember counts as found
    when some induced endmember is a sample whose largest abundance is that endmember's.
    """
    from cinav.lattice import EIHA, is_lattice_independent

    X, A, _ = _linear_mixture(data_seed, n_samples, n_features, n_true, noise)
    t0 = time.perf_counter()
    if literal:
        model = EIHA(alpha=alpha, recall="memory", prune_dependent=False, random_state=seed)
    else:
        model = EIHA(alpha=alpha, random_state=seed)
    model.fit(X)
    seconds = time.perf_counter() - t0
    found = len(set(A[model.indices_].argmax(axis=1).tolist()))
    return {
        "n_endmembers": int(model.n_endmembers_),
        "true_endmembers_found": int(found),
        "lattice_independent": bool(is_lattice_independent(model.endmembers_)),
        "fit_seconds": seconds,
    }


def laam_count(
    *,
    n_endmembers: int,
    data_seed: int,
    n_samples: int,
    n_features: int,
    n_true: int,
    noise: float,
) -> dict[str, float]:
    """Endmembers from the LAAM matrix of a linear mixture and the residual of unmixing on them.

    Notes
    -----
    Thesis algorithm A.3 (the columns of ``M_XX``, table 2.6's 5–30 endmembers), unmixed by
    unconstrained least squares (eq. A.5). ``relative_residual`` is
    ``‖Z S − X‖ / ‖X − mean(X)‖``.
    """
    from cinav.lattice import is_strongly_lattice_independent, laam_endmembers, unmix

    X, _, _ = _linear_mixture(data_seed, n_samples, n_features, n_true, noise)
    if n_endmembers > n_features:
        raise ConfigError(f"n_endmembers {n_endmembers} > n_features {n_features}")
    t0 = time.perf_counter()
    S = laam_endmembers(X, n_endmembers)
    seconds = time.perf_counter() - t0
    Z = unmix(X, S, "ls")
    residual = np.linalg.norm(Z @ S - X) / np.linalg.norm(X - X.mean(axis=0))
    return {
        "endmembers_returned": int(S.shape[0]),
        "strongly_lattice_independent": bool(is_strongly_lattice_independent(S)),
        "relative_residual": float(residual),
        "fit_seconds": seconds,
    }


# --- topological localisation (chapter 2) ---------------------------------------------------


@functools.lru_cache(maxsize=2)
def _optical_travels(
    walk: int, travels: int, seed: int, max_frames: int
) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """Frames (downsampled to 157 × 61, flattened) and plan positions of travels 1..travels.

    Cached per process: the cells of a sweep over α, k or the features share their walk.
    """
    from cinav.places.baselines import prepare_frames
    from cinav.simulate.optical_walk import simulate_travel

    out = []
    for t in range(1, travels + 1):
        tr = simulate_travel(walk, travel=t, seed=seed, max_frames=max_frames or None)
        frames = prepare_frames(list(tr.frames), size=(157, 61))
        X = np.asarray(frames, dtype=np.float64).reshape(len(frames), -1)
        X.setflags(write=False)
        P = np.array(tr.world_poses[:, :2], dtype=np.float64)
        P.setflags(write=False)
        out.append((X, P))
    return tuple(out)


def places_recognition(
    *,
    walk: int,
    test_travels: int,
    features: str,
    alpha: float,
    n_endmembers: int,
    n_components: int,
    k: int,
    n_landmarks: int,
    seed: int,
    eiha_seed: int,
    max_frames: int,
) -> dict[str, float]:
    """Landmark recognition rate of section 2.4 on a simulated optical walk.

    Travel 1 trains: PCA on its frames, landmarks evenly spaced along its path, every frame
    labelled by its nearest landmark (ground truth). Features: ``pca`` (the first
    ``n_components`` coefficients), ``convex`` (convex coordinates on the EIHA(α)
    endmembers of the PCA coefficients, tables 2.1, 2.4, 2.5) or ``laam`` (on
    ``n_endmembers`` LAAM endmembers, table 2.6). A k-NN over travel 1's views classifies
    the frames of travels 2 … 1 + ``test_travels``.

    Notes
    -----
    Thesis section 2.4 (eq. 2.4–2.6, algorithms A.1 and A.3). ``max_frames`` keeps the first
    frames of each travel (0: whole travels); the landmarks then cover only that stretch.
    The default α = 3 is EIHA's (the thesis's α = 5–6 gives a single endmember on the PCA
    features of a short simulated travel; see :class:`cinav.lattice.EIHA` on the α scale).
    """
    from sklearn.decomposition import PCA

    from cinav.lattice import EIHA, laam_endmembers, unmix
    from cinav.places.landmarks import LandmarkClassifier, landmark_positions, nearest_landmark

    data = _optical_travels(walk, 1 + test_travels, seed, max_frames)
    X = [x for x, _ in data]
    P = [p for _, p in data]
    t0 = time.perf_counter()
    pca_dims = int(min(230, len(X[0]) - 1, X[0].shape[1]))
    pca = PCA(pca_dims, svd_solver="full").fit(X[0])
    Z = [pca.transform(x) for x in X]
    if features == "pca":
        m = min(n_components, pca_dims)
        F = [z[:, :m] for z in Z]
    elif features == "convex":
        E = EIHA(alpha=alpha, random_state=eiha_seed).fit(Z[0]).endmembers_
        F = [unmix(z, E, method="ls") for z in Z]
    else:  # laam
        E = laam_endmembers(Z[0], int(min(n_endmembers, pca_dims)))
        F = [unmix(z, E, method="ls") for z in Z]
    L = landmark_positions(P[0], n_landmarks)
    labels = [nearest_landmark(p, L) for p in P]
    clf = LandmarkClassifier(k).fit(F[0], labels[0])
    rates = [float(np.mean(clf.predict(f) == y)) for f, y in zip(F, labels, strict=True)]
    return {
        "recognition_rate": float(np.mean(rates[1:])),
        "recognition_rate_min": float(np.min(rates[1:])),
        "recognition_rate_train": rates[0],
        "n_features": int(F[0].shape[1]),
        "n_frames_train": len(X[0]),
        "fit_seconds": time.perf_counter() - t0,
    }


# --- egomotion (chapter 3) -----------------------------------------------------------------


@functools.lru_cache(maxsize=2)
def _tof_travel(room: str, path: str, seed: int, max_frames: int):
    """A simulated ToF walk (cached per process: cells over methods share it)."""
    from cinav.simulate.tof_walk import simulate_tof_travel

    return simulate_tof_travel(room, path, seed, max_frames=max_frames or None)


def egomotion_walk(
    *,
    room: str,
    walk: str,
    method: str,
    fitness: str,
    codebook: int,
    seed: int,
    max_frames: int,
) -> dict[str, float]:
    """Path errors (table 3.1) of one egomotion method on a simulated ToF walk.

    ``method`` is a row of :data:`cinav.egomotion.evaluate.METHOD_ROWS`; ``fitness`` picks
    the ES's median or mean fitness (eq. 3.4, figure 3.8) and applies to ``method: es`` only
    (``es`` with ``fitness: mean`` runs the row ``es-mean``; other methods ignore it, and
    ``fitness_applied`` says so). ``seed`` seeds the walk and the method.

    Notes
    -----
    Thesis chapter 3: Neural Gas codebooks of ``codebook`` codevectors (100 and 400 in
    tables 3.1–3.2), errors unaligned from the first frame, in metres.
    """
    from cinav.egomotion.evaluate import evaluate_planar_walk

    row = "es-mean" if method == "es" and fitness == "mean" else method
    travel = _tof_travel(room, walk, seed, max_frames)
    res = evaluate_planar_walk(
        travel.clouds_robot,
        travel.true_poses,
        travel.odometry,
        (row,),
        codebook=codebook,
        seed=seed,
    )
    r, odo = res[row], res["odometry"]
    return {
        "mean_error_m": r["mean_error_m"],
        "accumulated_error_m": r["accumulated_error_m"],
        "final_error_m": r["final_error_m"],
        "ate_rmse_m": r["ate_rmse_m"],
        "odometry_mean_error_m": odo["mean_error_m"],
        "odometry_final_error_m": odo["final_error_m"],
        "method_seconds": r["seconds"],
        "frames": len(travel),
        "degenerate_frames": r["degenerate_frames"],
        "fitness_applied": method == "es",
    }


# --- registry -------------------------------------------------------------------------------

_MIXTURE = (
    Param("data_seed", "int", 0, minimum=0, help="seed of the linear mixture"),
    Param(
        "n_features", "int", 230, minimum=1, maximum=10_000, help="dimension (230 PCA coefficients)"
    ),
    Param("n_true", "int", 8, minimum=1, maximum=1000, help="true endmembers of the mixture"),
    Param("noise", "float", 0.1, minimum=0.0, maximum=1e6, help="σ of the additive noise"),
)

EXPERIMENTS: dict[str, Experiment] = {
    "eiha-count": Experiment(
        "eiha-count",
        eiha_count,
        (
            Param("alpha", "float", 3.0, minimum=0.0, maximum=1e6, help="EIHA noise gain α"),
            Param("seed", "int", 0, minimum=0, help="EIHA's first endmember"),
            Param("n_samples", "int", 1000, quick=400, minimum=2, maximum=100_000),
            *_MIXTURE,
            Param("literal", "bool", False, help="literal reading of algorithm A.1"),
        ),
        help="EIHA endmember count against α on a linear mixture (A.1, A.4)",
    ),
    "laam-endmembers": Experiment(
        "laam-endmembers",
        laam_count,
        (
            Param(
                "n_endmembers",
                "int",
                10,
                minimum=1,
                maximum=1000,
                help="LAAM endmembers (table 2.6)",
            ),
            Param("n_samples", "int", 1000, quick=300, minimum=2, maximum=100_000),
            *_MIXTURE,
        ),
        help="LAAM endmembers (A.3) of a linear mixture and the residual of unmixing",
    ),
    "places-recognition": Experiment(
        "places-recognition",
        places_recognition,
        (
            Param("walk", "int", 1, choices=(1, 2, 3, 4, 5), help="optical walk (D.3)"),
            Param("test_travels", "int", 5, quick=1, choices=(1, 2, 3, 4, 5)),
            Param("features", "str", "convex", choices=("convex", "pca", "laam")),
            Param("alpha", "float", 3.0, minimum=0.0, maximum=1e6, help="EIHA α (convex features)"),
            Param(
                "n_endmembers", "int", 10, minimum=1, maximum=1000, help="LAAM endmembers (laam)"
            ),
            Param(
                "n_components", "int", 50, minimum=1, maximum=1000, help="PCA coefficients (pca)"
            ),
            Param("k", "int", 1, minimum=1, maximum=1000, help="k of the k-NN"),
            Param("n_landmarks", "int", 12, minimum=1, maximum=1000),
            Param("seed", "int", 0, minimum=0, help="seed of the simulated walk"),
            Param("eiha_seed", "int", 0, minimum=0, help="EIHA's first endmember"),
            Param(
                "max_frames",
                "int",
                0,
                quick=80,
                minimum=0,
                maximum=100_000,
                help="0: whole travels",
            ),
        ),
        help="landmark recognition rate of section 2.4 on a simulated optical walk",
    ),
    "egomotion-walk": Experiment(
        "egomotion-walk",
        egomotion_walk,
        (
            Param("room", "str", "125", choices=("125", "126", "empty")),
            Param("walk", "str", "cw", choices=("cw", "ccw", "zz")),
            Param(
                "method",
                "str",
                "es",
                choices=tuple(METHOD_ROWS),
            ),
            Param("fitness", "str", "median", choices=("median", "mean")),
            Param("codebook", "int", 100, minimum=3, maximum=10_000, help="Neural Gas codevectors"),
            Param("seed", "int", 0, minimum=0, help="seed of the walk and the method"),
            Param(
                "max_frames",
                "int",
                0,
                quick=12,
                minimum=0,
                maximum=100_000,
                help="0: the whole walk",
            ),
        ),
        help="table 3.1 path errors of one method on a simulated ToF walk",
    ),
}
"""Experiment name → :class:`Experiment`."""


def _worker_name() -> str:
    try:
        from distributed import get_worker

        w = get_worker()
    except (ImportError, ValueError):
        return "local"
    return str(w.address)


def run_cell(experiment: str, params: Mapping[str, ParamValue]) -> dict[str, Any]:
    """Run one cell; what a Dask worker executes. Never raises for a failing cell.

    Returns
    -------
    dict
        ``status`` (``"ok"`` or ``"error"``), ``metrics`` (dict of numbers), ``error``
        (``"Type: message"`` or ``""``), ``elapsed_s`` and ``worker`` (the Dask worker's
        address, ``"local"`` outside a worker).
    """
    t0 = time.perf_counter()
    status, error, metrics = "ok", "", {}
    try:
        exp = EXPERIMENTS[experiment]
        raw = exp.fn(**dict(params))
        metrics = {k: _plain(v) for k, v in raw.items()}
    except Exception as exc:  # a failing cell is a result, recorded in the table
        status, error = "error", f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    return {
        "status": status,
        "metrics": metrics,
        "error": error,
        "elapsed_s": time.perf_counter() - t0,
        "worker": _worker_name(),
    }


def _plain(value: object) -> float | int:
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    return float(value)  # type: ignore[arg-type]
