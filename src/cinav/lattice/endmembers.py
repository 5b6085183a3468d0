r"""Endmember induction: EIHA (offline and online) and endmembers from the LAAM matrix.

Thesis appendix A.4–A.6, algorithms A.1, A.2 and A.3.

Decisions taken where the printed algorithms are ambiguous or degenerate
------------------------------------------------------------------------
**Recall test ("is f a noisy copy of a stored endmember?").** Algorithm A.1 step 4 builds one
pair of LAAMs ``M_XX, W_XX`` on *all* stored binary signatures and calls a sample dependent
when ``y⁺ = M_XX ⊟ f⁺ ∈ X`` and ``y⁻ = W_XX ⊞ f⁻ ∈ X``. Read literally this almost never
happens once a few signatures are stored: a memory shared by several signatures recalls a
lattice (minimax) combination of them, which is almost never one of the stored signatures
itself, so most samples become endmembers. Measured on PCA features of the 200 frames of
GardensPoint ``day_left`` (see ``benchmarks/eiha_real_walk.py``): with 20 components the
literal reading keeps 190–200 endmembers for every α ≤ 2.5 (110–113 once the lattice
dependent ones are pruned), with 50 components 153–159 for every α ≤ 3, and it never
lands in the thesis's range of 5–30 endmembers: its count falls from ~100+ straight to 1
once α is so large that every sign interval is the whole cube.
We keep the recall test but give each stored signature ``x^k`` its own pair of one-pattern
memories (``recall="interval"``, the default): the sample is a noisy copy of endmember k
when ``M_k ⊟ f⁺ = x^k`` and ``W_k ⊞ f⁻ = x^k``. For binary vectors this is ``f⁻ ≤ x^k ≤ f⁺``
(the sign interval of the sample contains the stored signature) plus the memories' own
non-degeneracy (some component where ``f⁺`` equals ``x^k``, and one where ``f⁻`` equals it).
With one stored signature it is exactly the literal test. The literal reading is kept as
``recall="memory"`` for comparison. When several signatures pass, the sample belongs to the
one nearest to its own signature ``b(f)`` in Hamming distance (the earliest on ties).

**"More extreme".** Steps 4(e)–(g) replace endmember ``e^k`` by ``f`` when ``f > e^k``
(after ``y⁺`` matched) or ``f < e^k`` (after ``y⁻`` matched), componentwise; on real data
neither is ever true. The two conditions ask for ``f`` to lie farther out than ``e^k`` in
the directions where the signature is positive (4e) and negative (4f); we merge them into
one score, the extent along the signature, ``⟨f, 2x^k − 1⟩`` (the L1 norm of ``f`` within
the orthant of ``x^k``), and replace when the sample's score is strictly larger. The stored
signature is kept (the thesis rebuilds the memories, step 3, only when an endmember is
added), so a class of samples keeps its identity while its representative moves outwards.

**Lattice independence of the output.** The thesis calls the signature set "lattice
independent" but nothing in A.1 guarantees that the output endmembers are. Theorem A.3.2
says removing lattice dependent vectors keeps the fixed-point set, so ``EIHA`` (with
``prune_dependent=True``) keeps a lattice independent subset with the same LAAM: latest
first, an endmember is dropped when every entry of ``W`` it attains is also attained by
another kept one, and a final fixed-point test settles near-ties. With a few tens of
endmembers in high dimension it removes nothing (a 230-d mixture at α ≥ 1.5); with many
it removes a lot (411 → 114 at α = 0.5), and in low dimension, where only a handful of
vectors can be lattice independent, it caps the count.

**Online noise interval (A.2).** Printed as ``f⁺ = (f + αf > 0)``, ``f⁻ = (f − αf > 0)``:
degenerate, since ``b((1 ± α) f)`` is ``b(f)`` for α < 1 and flips every sign for α > 1.
The text asks for "a scaling factor of the input feature vector magnitude", so we use
``f ± α·s(f)`` with a scalar magnitude ``s``: the root mean square of ``f`` (default,
``noise="rms"``) or its largest absolute component (``noise="max"``), or a callable.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, overload

import numpy as np
from sklearn.base import BaseEstimator

from cinav._checks import as_real_array, check_positive, check_random_state
from cinav.errors import ConfigError, InputError
from cinav.lattice.algebra import lattice_memories
from cinav.lattice.independence import _default_atol, lattice_dependent_mask

__all__ = ["EIHA", "OnlineEIHA", "laam_endmembers"]

_RECALLS = ("interval", "memory")


def _check_recall(recall: object) -> str:
    if recall not in _RECALLS:
        raise ConfigError(f"recall: expected one of {_RECALLS}, got {recall!r}")
    return str(recall)


@dataclass
class _SignatureState:
    """The growing set of endmembers of one induction run (shared by EIHA and OnlineEIHA).

    ``vectors`` are the vectors used for the extremeness score (centred data for EIHA, raw
    features online); ``rows`` the indices (into the caller's sample numbering) of the
    current endmember of each signature.
    """

    d: int
    signatures: np.ndarray = field(init=False)  # (m, d) bool
    vectors: np.ndarray = field(init=False)  # (m, d) float, current endmember per signature
    scores: np.ndarray = field(init=False)  # (m,) extent of the current endmember
    rows: np.ndarray = field(init=False)  # (m,) int
    created: list[int] = field(default_factory=list)
    # literal recall only: the shared memories on all signatures, as small integers
    track_memories: bool = False
    W: np.ndarray | None = None
    M: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.signatures = np.zeros((0, self.d), dtype=bool)
        self.vectors = np.zeros((0, self.d))
        self.scores = np.zeros(0)
        self.rows = np.zeros(0, dtype=np.intp)

    @property
    def size(self) -> int:
        return self.signatures.shape[0]

    def add(self, f: np.ndarray, row: int) -> None:
        sig = f > 0
        self.signatures = np.vstack([self.signatures, sig[None]])
        self.vectors = np.vstack([self.vectors, f[None]])
        self.scores = np.append(self.scores, _extent(f[None], sig[None])[0])
        self.rows = np.append(self.rows, row)
        self.created.append(row)
        if self.track_memories:
            self._update_memories(sig)

    def _update_memories(self, sig: np.ndarray) -> None:
        s = sig.astype(np.int8)
        outer = s[:, None] - s[None, :]
        self.W = outer if self.W is None else np.minimum(self.W, outer)
        self.M = outer if self.M is None else np.maximum(self.M, outer)


def _extent(F: np.ndarray, signatures: np.ndarray) -> np.ndarray:
    """How far each row of ``F`` lies out along its signature: ``⟨f, 2x − 1⟩``.

    One expression for every caller, so that equal vectors get bit-equal scores and the
    "strictly more extreme" test never replaces an endmember by its own duplicate.
    """
    return (F * (2.0 * signatures - 1.0)).sum(axis=1)


def _hamming(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamming distances between the 0/1 float32 rows of ``a`` and ``b``, shape (len a, len b).

    As two small float32 matrix products (exact: the counts stay far below 2**24).
    """
    return a @ (1.0 - b).T + (1.0 - a) @ b.T


def _cover_matrix(sigs: np.ndarray, plus: np.ndarray, minus: np.ndarray) -> np.ndarray:
    """Do the one-signature memories of each signature recall it from each sample?

    Returns the (n_samples, n_signatures) boolean matrix of ``M_k ⊟ f⁺ = x^k`` and
    ``W_k ⊞ f⁻ = x^k``. For binary vectors ``M_k ⊟ f⁺ = x^k + min_j (f⁺_j − x_j)`` equals
    ``x^k`` iff ``x ≤ f⁺`` (no component with ``x = 1, f⁺ = 0``) and some component is
    equal (Hamming distance below d); likewise ``W_k ⊞ f⁻ = x^k`` iff ``f⁻ ≤ x`` with one
    equal component. Inputs are 0/1 arrays (bool or float32); counted with float32 matrix
    products, exact for d < 2**24.
    """
    d = sigs.shape[1]
    s = np.asarray(sigs, dtype=np.float32)
    p = np.asarray(plus, dtype=np.float32)
    q = np.asarray(minus, dtype=np.float32)
    up = ((1.0 - p) @ s.T == 0) & (_hamming(p, s) < d)
    down = (q @ (1.0 - s).T == 0) & (_hamming(q, s) < d)
    return up & down


def _induce_interval(
    state: _SignatureState,
    F: np.ndarray,
    plus: np.ndarray,
    minus: np.ndarray,
    rows: np.ndarray,
) -> None:
    """Run the per-signature recall test over a batch, in order (vectorised).

    Signatures change only when an endmember is added, so the batch is scanned in runs:
    the coverage of every later sample by each new signature is computed in one array
    operation, and the next uncovered sample is the next new endmember. Replacements by
    "more extreme" samples are resolved afterwards, as a running maximum per signature.
    """
    n = F.shape[0]
    # 0/1 float32 copies, made once: every coverage test is a pair of matrix products
    sig_of = (F > 0).astype(np.float32)
    plus = plus.astype(np.float32)
    minus = minus.astype(np.float32)
    covered = np.zeros(n, dtype=bool)
    best_k = np.full(n, -1, dtype=np.intp)
    best_ham = np.full(n, np.iinfo(np.intp).max, dtype=np.intp)

    def absorb(ks: slice, start: int) -> None:
        sigs = state.signatures[ks]
        if sigs.shape[0] == 0 or start >= n:
            return
        ok = _cover_matrix(sigs, plus[start:], minus[start:])  # (rows, signatures)
        ham = _hamming(sig_of[start:], sigs.astype(np.float32)).astype(np.intp)
        ham = np.where(ok, ham, np.iinfo(np.intp).max)
        j = np.argmin(ham, axis=1)  # lowest signature index on ties
        h = ham[np.arange(ham.shape[0]), j]
        better = ok.any(axis=1) & (h < best_ham[start:])
        best_k[start:][better] = ks.start + j[better]
        best_ham[start:][better] = h[better]
        covered[start:] |= ok.any(axis=1)

    absorb(slice(0, state.size), 0)
    created_here: list[int] = []
    pos = 0
    while pos < n:
        free = np.flatnonzero(~covered[pos:])
        if free.size == 0:
            break
        p = pos + int(free[0])
        state.add(F[p], int(rows[p]))
        created_here.append(p)
        absorb(slice(state.size - 1, state.size), p + 1)
        pos = p + 1

    # replacement: the strictly more extreme sample wins; earlier samples win ties
    created_mask = np.zeros(n, dtype=bool)
    created_mask[created_here] = True
    assigned = np.flatnonzero(~created_mask & (best_k >= 0))
    if assigned.size == 0:
        return
    ks = best_k[assigned]
    scores = _extent(F[assigned], state.signatures[ks])
    for k in np.unique(ks):
        sel = assigned[ks == k]
        sc = scores[ks == k]
        j = int(np.argmax(sc))
        if sc[j] > state.scores[k]:
            state.scores[k] = sc[j]
            state.vectors[k] = F[sel[j]]
            state.rows[k] = rows[sel[j]]


def _induce_memory(
    state: _SignatureState,
    F: np.ndarray,
    plus: np.ndarray,
    minus: np.ndarray,
    rows: np.ndarray,
) -> None:
    """The literal reading of A.1 step 4 / A.2 step 3: shared memories on all signatures."""
    if not state.track_memories:
        state.track_memories = True
        for s in state.signatures:
            state._update_memories(s)
    lookup: dict[bytes, int] = {}
    for k, s in enumerate(state.signatures.astype(np.int8)):
        lookup.setdefault(s.tobytes(), k)
    for p in range(F.shape[0]):
        f = F[p]
        if state.size == 0:
            state.add(f, int(rows[p]))
            lookup.setdefault(state.signatures[-1].astype(np.int8).tobytes(), 0)
            continue
        y_plus = (state.M + plus[p].astype(np.int8)[None, :]).min(axis=1)
        y_minus = (state.W + minus[p].astype(np.int8)[None, :]).max(axis=1)
        k_plus = lookup.get(y_plus.astype(np.int8).tobytes())
        k_minus = lookup.get(y_minus.astype(np.int8).tobytes())
        if k_plus is None or k_minus is None:
            state.add(f, int(rows[p]))
            key = state.signatures[-1].astype(np.int8).tobytes()
            lookup.setdefault(key, state.size - 1)
            continue
        for k in dict.fromkeys((k_plus, k_minus)):
            score = _extent(f[None], state.signatures[k][None])[0]
            if score > state.scores[k]:
                state.scores[k] = score
                state.vectors[k] = f
                state.rows[k] = rows[p]


def _run(recall: str, state, F, plus, minus, rows) -> None:
    (_induce_interval if recall == "interval" else _induce_memory)(state, F, plus, minus, rows)


class EIHA(BaseEstimator):
    r"""Endmember Induction Heuristic Algorithm (thesis algorithm A.1).

    Parameters
    ----------
    alpha : float, default 3.0
        Noise correction gain α: a sample whose sign interval ``[b(f − ασ), b(f + ασ)]``
        is recalled as a stored signature is a noisy copy of that endmember. Larger α,
        fewer endmembers; the count also grows with the dimension. The thesis used α = 5
        and 6 (10–14 and 7–9 endmembers from 230 PCA coefficients of ~1000 frames) with its
        own, unpublished, implementation of the recall test; the α scale of the reading
        chosen here differs. Measured on PCA features of the real GardensPoint
        ``day_left`` walk (200 frames, mean over 10 seeds): α = 1.5 / 2 / 2.5 / 3 / 4 / 5
        give 27 / 12 / 5.6 / 3.3 / 1.4 / 1 endmembers with 20 components, 94 / 38 / 15 /
        8.5 / 3.4 / 1 with 50, and 200 / 179 / 60 / 21 / 6.3 / 3.6 with 199. The default
        α = 3 lands in the thesis's range of about 5–30 at 50 and 199 components and
        finds the 8 of 8 endmembers of a 230-d synthetic mixture (``cinav reproduce``);
        the thesis's α = 5 would give 1 endmember on 20–50 components.
    recall : {"interval", "memory"}, default "interval"
        ``"interval"``: one small memory per stored signature (module docstring);
        ``"memory"``: the literal reading with shared LAAMs over all signatures.
    prune_dependent : bool, default True
        Remove endmembers that are lattice dependent on the others (theorem A.3.2).
    random_state : None, int or numpy.random.Generator
        Picks the first endmember (step 2).

    Attributes
    ----------
    endmembers_ : ndarray, shape (n_endmembers, n_features)
        The original (not centred) data vectors selected (step 5).
    indices_ : ndarray of int, shape (n_endmembers,)
        Their row indices in ``X``.
    signatures_ : ndarray of bool, shape (n_endmembers, n_features)
        The binary signatures ``b(e)`` that defined each endmember's class.
    n_endmembers_ : int
    mean_, scale_ : ndarray, shape (n_features,)
        The data mean μ and the componentwise standard deviation σ.
    n_features_in_ : int

    Notes
    -----
    Algorithm A.1: centre the data, start from a random sample, present each sample's
    noise-corrected signs ``f⁺ = b(f^c + ασ)`` and ``f⁻ = b(f^c − ασ)`` to the memories;
    a sample not recalled as a stored signature becomes a new endmember; a recalled one
    replaces its endmember when it is more extreme. Samples are presented in row order after
    the random first one. Cost: O(m·n·d) bit operations for m endmembers, vectorised.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> corners = 10 * rng.normal(size=(4, 50))
    >>> X = rng.dirichlet(np.full(4, 0.2), size=300) @ corners
    >>> EIHA(alpha=1.0, random_state=0).fit(X).n_endmembers_ >= 2
    True
    """

    def __init__(
        self,
        alpha: float = 3.0,
        *,
        recall: str = "interval",
        prune_dependent: bool = True,
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.alpha = alpha
        self.recall = recall
        self.prune_dependent = prune_dependent
        self.random_state = random_state

    def fit(self, X: object, y: object = None) -> EIHA:
        """Induce the endmembers of ``X`` (rows are samples). Returns ``self``."""
        alpha = check_positive("EIHA: alpha", self.alpha)
        recall = _check_recall(self.recall)
        Xa = as_real_array("EIHA.fit: X", X, 2).astype(np.float64, copy=False)
        n, d = Xa.shape
        rng = check_random_state(self.random_state)
        mean = Xa.mean(axis=0)
        sigma = Xa.std(axis=0)
        first = int(rng.integers(n))
        order = np.concatenate([[first], np.delete(np.arange(n), first)])
        F = Xa[order] - mean
        plus = F + alpha * sigma > 0
        minus = F - alpha * sigma > 0
        state = _SignatureState(d)
        _run(recall, state, F, plus, minus, order)

        keep = np.ones(state.size, dtype=bool)
        if self.prune_dependent and state.size > 1:
            keep = _lattice_independent_subset(Xa[state.rows])
        self.indices_ = state.rows[keep].copy()
        self.endmembers_ = Xa[self.indices_].copy()
        self.signatures_ = state.signatures[keep].copy()
        self.n_endmembers_ = int(keep.sum())
        self.mean_ = mean
        self.scale_ = sigma
        self.n_features_in_ = d
        return self


def _lattice_independent_subset(E: np.ndarray) -> np.ndarray:
    """Mask of a lattice independent subset of the rows of ``E`` with the same LAAM.

    Theorem A.3.2: a vector is dependent on the others exactly when the LAAM of the others
    already equals the LAAM of all, i.e. when it is nowhere the only minimiser of
    ``W[i, j] = min_ξ (e^ξ_i − e^ξ_j)``. Latest rows first (the random first endmember and the
    early ones are the thesis's seeds), a row is dropped when every entry it attains is also
    attained by another kept row; a final fixed-point check (with the predicate's own
    tolerance) settles near-ties.
    """
    k = E.shape[0]
    tol = _default_atol(E)
    W = E[0][:, None] - E[0][None, :]
    for e in E[1:]:
        W = np.minimum(W, e[:, None] - e[None, :])
    off_diagonal = ~np.eye(E.shape[1], dtype=bool)  # the zero diagonal is everyone's

    def attains(e: np.ndarray) -> np.ndarray:
        return ((e[:, None] - e[None, :]) <= W + tol) & off_diagonal

    # recomputed rather than stored: O(d²) memory whatever the number of vectors
    count = np.zeros(W.shape, dtype=np.intp)
    for e in E:
        count += attains(e)
    keep = np.ones(k, dtype=bool)
    for lam in range(k - 1, -1, -1):
        mine = attains(E[lam])
        if keep.sum() > 1 and np.all(count[mine] >= 2):
            keep[lam] = False
            count -= mine
    while keep.sum() > 1:
        idx = np.flatnonzero(keep)
        dep = lattice_dependent_mask(E[idx])
        if not dep.any():
            break
        keep[idx[np.flatnonzero(dep)[-1]]] = False
    return keep


def _noise_scale(noise: str | Callable[[np.ndarray], np.ndarray]) -> Callable:
    if callable(noise):
        return noise
    if noise == "rms":
        return lambda F: np.sqrt(np.mean(F * F, axis=1))
    if noise == "max":
        return lambda F: np.max(np.abs(F), axis=1)
    raise ConfigError(f"noise: expected 'rms', 'max' or a callable, got {noise!r}")


class OnlineEIHA(BaseEstimator):
    r"""On-line EIHA for SLAM (thesis algorithm A.2).

    No mean, no σ: each sample is judged on its own, and decisions are never revisited
    except the "more extreme" replacement of an endmember by a later sample of its class.

    Parameters
    ----------
    alpha : float, default 1.0
        Noise tolerance: the sign interval is ``[b(f − α·s(f)), b(f + α·s(f))]``. The thesis
        gives no value; on the 10×10 DCT features of GardensPoint ``day_left`` (200 frames)
        α = 1 selects 30 landmarks and α = 2 selects 7 (``noise="rms"``).
    noise : {"rms", "max"} or callable, default "rms"
        The scalar magnitude ``s(f)`` of each sample (module docstring: the printed
        ``f ± αf`` is degenerate). A callable takes an (n, d) array and returns n scales.
        With ``"max"`` use α < 1: from α = 1 on, ``f + α·max|f| ≥ 0`` and
        ``f − α·max|f| ≤ 0`` everywhere, every interval is the whole cube and the first
        sample is the only endmember.
    recall : {"interval", "memory"}, default "interval"
        As in :class:`EIHA`.

    Attributes
    ----------
    endmembers_ : ndarray, shape (n_endmembers, n_features)
    indices_ : ndarray of int
        Positions in the stream (counting across ``partial_fit`` calls from 0).
    signatures_ : ndarray of bool
    n_endmembers_, n_samples_seen_, n_features_in_ : int

    Notes
    -----
    Algorithm A.2: the first sample is the first endmember; every later sample either is
    recalled as a stored signature (and may replace its endmember if more extreme) or is a
    new endmember. ``fit`` restarts; ``partial_fit`` continues the stream.
    """

    def __init__(
        self, alpha: float = 1.0, *, noise: str | Callable = "rms", recall: str = "interval"
    ) -> None:
        self.alpha = alpha
        self.noise = noise
        self.recall = recall

    def fit(self, X: object, y: object = None) -> OnlineEIHA:
        """Process the stream ``X`` from scratch. Returns ``self``."""
        Xa = as_real_array("OnlineEIHA.fit: X", X, 2)
        for attr in ("_state", "n_samples_seen_", "n_features_in_"):
            self.__dict__.pop(attr, None)
        return self.partial_fit(Xa)

    def partial_fit(self, X: object, y: object = None) -> OnlineEIHA:
        """Process the next samples of the stream (rows of ``X``, or one vector)."""
        alpha = check_positive("OnlineEIHA: alpha", self.alpha)
        recall = _check_recall(self.recall)
        scale = _noise_scale(self.noise)
        Xa = as_real_array("OnlineEIHA.partial_fit: X", X, (1, 2)).astype(np.float64, copy=False)
        if Xa.ndim == 1:
            Xa = Xa[None, :]
        state: _SignatureState | None = getattr(self, "_state", None)
        if state is None:
            state = _SignatureState(Xa.shape[1])
            self._state = state
            self.n_samples_seen_ = 0
            self.n_features_in_ = Xa.shape[1]
        elif Xa.shape[1] != state.d:
            raise InputError(
                f"OnlineEIHA.partial_fit: X has {Xa.shape[1]} features, but OnlineEIHA is "
                f"expecting {state.d} features as input (X has shape {Xa.shape}; the stream "
                "so far had that many)"
            )
        s = np.asarray(scale(Xa), dtype=np.float64).reshape(-1)
        if s.shape != (Xa.shape[0],) or not np.isfinite(s).all():
            raise ConfigError("noise: the scale must give one finite value per sample")
        tol = alpha * s[:, None]
        rows = self.n_samples_seen_ + np.arange(Xa.shape[0])
        _run(recall, state, Xa, Xa + tol > 0, Xa - tol > 0, rows)
        self.n_samples_seen_ += Xa.shape[0]
        self.endmembers_ = state.vectors.copy()
        self.indices_ = state.rows.copy()
        self.signatures_ = state.signatures.copy()
        self.n_endmembers_ = state.size
        return self


@overload
def laam_endmembers(
    X: object, n_endmembers: int, *, return_indices: Literal[False] = False
) -> np.ndarray: ...


@overload
def laam_endmembers(
    X: object, n_endmembers: int, *, return_indices: Literal[True]
) -> tuple[np.ndarray, np.ndarray]: ...


@overload
def laam_endmembers(
    X: object, n_endmembers: int, *, return_indices: bool
) -> np.ndarray | tuple[np.ndarray, np.ndarray]: ...


def laam_endmembers(
    X: object, n_endmembers: int, *, return_indices: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    r"""Endmembers from the LAAM matrix of the data (thesis algorithm A.3); deterministic.

    Parameters
    ----------
    X : array_like, shape (n_samples, n_features)
    n_endmembers : int
        How many of the ``n_features`` candidate vectors to keep (1 ≤ n ≤ n_features).
    return_indices : bool
        Also return which candidate (column of ``M_XX``) each endmember is.

    Returns
    -------
    endmembers : ndarray, shape (n_endmembers, n_features)
    indices : ndarray of int, shape (n_endmembers,), if ``return_indices``

    Notes
    -----
    Steps 1–3: the rows of ``−W_XX`` are the columns of ``M_XX``
    (``−W[i, j] = max_ξ (x^ξ_j − x^ξ_i) = M[j, i]``), min dominant by construction. Step 3
    "considers" them strongly lattice independent, but theorem A.3.2 only promises an SLI
    subset, and on data of low intrinsic dimension many columns are lattice dependent; we
    first drop those (the same pruning as :class:`EIHA`'s), so that the candidates, and
    hence any subset of them, are SLI (a subset of a lattice independent, min dominant set
    is both: the thesis's open question "a subset of a SLI set is SLI" holds because the
    span of a subset lies in the span of the set, and the max/min over a subset is still
    attained by the vector itself). "The minimum of each dimension in the data set is added to the
    corresponding dimensions": we read it, after Ritter & Urcid, as shifting candidate j by
    the minimum of dimension j, ``v^j = m^j + min_ξ x^ξ_j``. A scalar shift per vector keeps
    lattice (in)dependence and dominance, and it places the candidates on the lower corner of
    the data: ``v^j_j = min x_j``.
    Step 4, "select the vectors with minimum mutual information", is underspecified. Under a
    Gaussian model the mutual information of two vectors is ``−½ log(1 − ρ²)``, monotone in
    the absolute correlation |ρ| of their components, so we select greedily: first the
    candidate with the smallest mean |ρ| to all others, then, each time, the candidate whose
    largest |ρ| to those already chosen is smallest (lowest index on ties). Constant
    candidates (no correlation defined) are taken last.

    Examples
    --------
    >>> import numpy as np
    >>> X = np.random.default_rng(0).normal(size=(100, 8))
    >>> laam_endmembers(X, 3).shape
    (3, 8)
    """
    Xa = as_real_array("laam_endmembers: X", X, 2).astype(np.float64, copy=False)
    d = Xa.shape[1]
    if (
        isinstance(n_endmembers, bool)
        or not isinstance(n_endmembers, (int, np.integer))
        or not 1 <= n_endmembers <= d
    ):
        raise ConfigError(
            f"laam_endmembers: n_endmembers must be an integer in [1, {d}] (the number of "
            f"features of X, shape {Xa.shape}), got {n_endmembers!r}"
        )
    _, M = lattice_memories(Xa)
    V = M.T + Xa.min(axis=0)[:, None]  # row j = column j of M, shifted by min x_j
    # theorem A.3.2 promises an SLI *subset* of the columns; on data of low intrinsic
    # dimension many columns are lattice dependent, so keep only the independent ones
    candidates = np.flatnonzero(_lattice_independent_subset(V))
    if candidates.size < n_endmembers:
        raise ConfigError(
            f"laam_endmembers: only {candidates.size} of the {d} LAAM columns of X (shape "
            f"{Xa.shape}) are lattice independent; ask for at most {candidates.size} endmembers"
        )
    V = V[candidates]
    d = V.shape[0]
    std = V.std(axis=1)
    ok = std > 1e-12 * max(1.0, float(np.abs(V).max()))
    rho = np.ones((d, d))
    if ok.sum() > 1:
        Z = V[ok] - V[ok].mean(axis=1, keepdims=True)
        Z /= np.linalg.norm(Z, axis=1, keepdims=True)
        rho[np.ix_(ok, ok)] = np.abs(Z @ Z.T)
    np.fill_diagonal(rho, 1.0)
    selected: list[int] = []
    mean_rho = np.where(ok, (rho.sum(axis=1) - 1.0) / max(1, d - 1), np.inf)
    selected.append(int(np.argmin(mean_rho)))
    worst = rho[selected[0]].copy()
    worst[~ok] = np.inf
    worst[selected[0]] = np.inf
    while len(selected) < n_endmembers:
        j = int(np.argmin(worst))
        if not np.isfinite(worst[j]):  # only constant candidates are left
            rest = [i for i in range(d) if i not in selected]
            selected.extend(rest[: n_endmembers - len(selected)])
            break
        selected.append(j)
        worst = np.maximum(worst, rho[j])
        worst[j] = np.inf
    idx = np.asarray(selected, dtype=np.intp)
    return (V[idx].copy(), candidates[idx]) if return_indices else V[idx].copy()
