r"""Neural Gas vector quantisation of a 3D point cloud, and a k-means baseline.

Thesis appendix B.2 (eqs. B.5-B.7) and section 3.2.2: the codebook that the Evolution Strategy
registers. The online rule is Martinetz's rank-based update

    w_i ← w_i + ε(t) · exp(−k_i / λ(t)) · (v − w_i),

with ``k_i`` the number of codevectors closer to the sample ``v`` than ``w_i`` and the standard
exponential schedules ``ε(t) = ε_i (ε_f/ε_i)^{t/t_max}``, ``λ(t) = λ_i (λ_f/λ_i)^{t/t_max}``.
The batch variant (Cottrell et al., 2006) replaces every codevector, once per epoch, by the
rank-weighted mean ``w_i = Σ_v h(k_i(v)) v / Σ_v h(k_i(v))`` with ``h(k) = exp(−k/λ)``; it is
the same energy minimised by a Newton-like step and is far faster in numpy.

Decisions (the thesis gives none of these):

* codevectors start at distinct random samples, or at a given codebook (``init=``, a warm
  start from the previous frame's codebook);
* online training visits the samples in a fresh random order every epoch; batch training
  anneals λ over the epochs (ε has no role);
* ``max_samples`` (default ``"auto"``: 20 per codevector, 2000 for the thesis's 100): a fit
  uses a seeded random subsample of at most that many points. 20 samples per codevector
  are enough to place the codevectors (on a simulated SR-3000 frame the quantisation error
  on the whole cloud grows by about 3 %, see ``benchmarks/es_speed.py``), and a ToF frame
  holds 10,000-25,000 points; ``None`` uses every sample;
* ranks whose weight ``exp(−k/λ)`` is below ``RANK_TOL`` (1e-9) of the winner's are dropped
  (``k ≥ λ·ln(1/RANK_TOL)``), so late epochs only sort the few nearest codevectors.

The numba kernels (:mod:`cinav.egomotion._es_kernels`) and the numpy twins here do the same
arithmetic; ``backend`` picks one and the tests check that they agree.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable
from typing import Any, cast

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.cluster import KMeans

from cinav._checks import as_real_array, check_random_state
from cinav.errors import ConfigError, InputError

__all__ = ["KMeansCodebook", "NeuralGas", "neural_gas", "quantization_error"]

_MODES = ("online", "batch")
_BACKENDS = ("auto", "numba", "numpy")
#: training samples per codevector kept by ``max_samples="auto"``
SAMPLES_PER_CODEVECTOR = 20
#: ranks whose weight exp(-k/λ) is below this are not updated
RANK_TOL = 1e-9


def quantization_error(X: object, codebook: object) -> float:
    """Mean Euclidean distance from each sample to its nearest codevector."""
    from scipy.spatial import cKDTree

    x = as_real_array("X", X, 2)
    d, _ = cKDTree(as_real_array("codebook", codebook, 2)).query(x)
    return float(d.mean())


def _schedule(start: float, end: float, frac: np.ndarray | float) -> np.ndarray | float:
    return start * (end / start) ** frac


def _check_pair(name: str, value: object) -> tuple[float, float]:
    try:
        # cast: whatever ``value`` is, the except turns a failure into the ConfigError
        a, b = (float(v) for v in cast("Iterable[Any]", value))
    except Exception:
        raise ConfigError(f"{name}: expected a pair (initial, final), got {value!r}") from None
    if not (np.isfinite(a) and np.isfinite(b) and a > 0 and b > 0):
        raise ConfigError(f"{name}: expected two positive finite values, got {value!r}")
    return a, b


def _init(x: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    if n > x.shape[0]:
        raise InputError(f"X: expected at least n_codevectors={n} samples, got {x.shape[0]}")
    return x[rng.choice(x.shape[0], n, replace=False)].astype(np.float64)


def _online_schedule(n, n_epochs, eps, lam, rng):
    t_max = n_epochs * n
    steps = np.arange(t_max) / max(t_max - 1, 1)
    e_t = _schedule(eps[0], eps[1], steps)
    l_t = _schedule(lam[0], lam[1], steps)
    order = np.concatenate([rng.permutation(n) for _ in range(n_epochs)])
    return order, e_t, l_t


def _online(x, w, n_epochs, eps, lam, rng, backend="numpy"):
    order, e_t, l_t = _online_schedule(x.shape[0], n_epochs, eps, lam, rng)
    if backend == "numba":
        from cinav.egomotion._es_kernels import ng_online

        return ng_online(np.ascontiguousarray(x), np.ascontiguousarray(w), order, e_t, l_t)
    for t, idx in enumerate(order):
        v = x[idx]
        diff = v - w
        d2 = np.einsum("ij,ij->i", diff, diff)
        ranks = np.empty(len(w))
        ranks[np.argsort(d2, kind="stable")] = np.arange(len(w))
        w += (e_t[t] * np.exp(-ranks / l_t[t]))[:, None] * diff
    return w


def _kmax(lams: np.ndarray, k: int) -> np.ndarray:
    """Ranks kept per epoch: those with exp(-rank/λ) ≥ RANK_TOL, at least the winner."""
    return np.clip(np.ceil(lams * np.log(1.0 / RANK_TOL)), 1, k).astype(np.int64)


def _batch(x, w, n_epochs, lam, chunk=4096, backend="numpy"):
    k = len(w)
    lams = _schedule(lam[0], lam[1], np.arange(n_epochs) / max(n_epochs - 1, 1))
    kmaxs = _kmax(np.atleast_1d(lams), k)
    if backend == "numba":
        from cinav.egomotion._es_kernels import ng_batch

        return ng_batch(np.ascontiguousarray(x), np.ascontiguousarray(w), lams, kmaxs)
    for l_e, kmax in zip(lams, kmaxs, strict=True):
        num = np.zeros_like(w)
        den = np.zeros(k)
        for s in range(0, x.shape[0], chunk):
            xc = x[s : s + chunk]
            diff = xc[:, None, :] - w[None, :, :]
            d2 = (diff * diff).sum(-1)
            ranks = np.empty(d2.shape)
            np.put_along_axis(
                ranks,
                np.argsort(d2, axis=1, kind="stable"),
                np.arange(k, dtype=float)[None, :],
                axis=1,
            )
            h = np.where(ranks < kmax, np.exp(-ranks / l_e), 0.0)  # (chunk, k)
            num += h.T @ xc
            den += h.sum(0)
        # a codevector ranked far from every sample gets zero weight once λ is small: it
        # keeps its place instead of becoming 0/0
        live = den > 1e-300
        w = np.where(live[:, None], num / np.where(live, den, 1.0)[:, None], w)
    return w


def neural_gas(
    X: object,
    n_codevectors: int = 100,
    *,
    n_epochs: int | None = None,
    eps: tuple[float, float] = (0.5, 0.005),
    lam: tuple[float, float] | None = None,
    mode: str = "online",
    max_samples: int | str | None = "auto",
    init: object = None,
    backend: str = "auto",
    random_state: object = None,
) -> np.ndarray:
    """Fit a Neural Gas codebook to ``X`` (n, d) and return it, shape (n_codevectors, d).

    ``n_epochs`` defaults to 5 (online) or 30 (batch); ``lam`` to ``(n_codevectors / 2, 0.01)``.
    See :class:`NeuralGas`.

    Examples
    --------
    >>> X = np.random.default_rng(0).normal(size=(300, 3))
    >>> neural_gas(X, 10, mode="batch", random_state=0).shape
    (10, 3)
    """
    ng = NeuralGas(
        n_codevectors, n_epochs=n_epochs, eps=eps, lam=lam, mode=mode,
        max_samples=max_samples, init=init, backend=backend, random_state=random_state,
    )  # fmt: skip
    return ng.fit(X).codebook_


class NeuralGas(BaseEstimator):
    """Neural Gas network (thesis appendix B.2, eqs. B.5-B.7).

    Parameters
    ----------
    n_codevectors : int
        Number of codevectors (the thesis uses 100-400).
    n_epochs : int, optional
        Passes over the data; default 5 (online) or 30 (batch).
    eps : (float, float)
        Initial and final step size ε (online mode).
    lam : (float, float), optional
        Initial and final neighbourhood range λ; default ``(n_codevectors / 2, 0.01)``.
    mode : {"online", "batch"}
        Per-sample rule of eq. B.5, or batch Neural Gas.
    max_samples : int, "auto" or None
        Train on a seeded random subsample of at most this many samples; ``"auto"``
        (default): 20 per codevector, 2000 for 100 codevectors (a decision, the thesis does
        not say). ``None``: all samples.
    init : array_like, shape (n_codevectors, d), optional
        Starting codebook (e.g. the previous frame's, a warm start); default: distinct
        random samples.
    backend : {"auto", "numba", "numpy"}
        ``"auto"`` takes the numba kernels when numba is installed; both give the same
        codebook up to rounding.
    random_state : None, int or Generator

    Attributes
    ----------
    codebook_ : ndarray, shape (n_codevectors, d)
    quantization_error_ : float
        Mean distance from the training samples (the subsample, when one is drawn) to their
        nearest codevector.
    n_samples_fit_ : int
        Number of samples the codebook was trained on.
    """

    def __init__(
        self,
        n_codevectors: int = 100,
        *,
        n_epochs: int | None = None,
        eps: tuple[float, float] = (0.5, 0.005),
        lam: tuple[float, float] | None = None,
        mode: str = "online",
        max_samples: int | str | None = "auto",
        init: object = None,
        backend: str = "auto",
        random_state: object = None,
    ) -> None:
        self.n_codevectors = n_codevectors
        self.n_epochs = n_epochs
        self.eps = eps
        self.lam = lam
        self.mode = mode
        self.max_samples = max_samples
        self.init = init
        self.backend = backend
        self.random_state = random_state

    def fit(self, X: object, y: object = None) -> NeuralGas:
        """Fit the codebook to the samples ``X`` (n, d); returns self."""
        x = as_real_array("X", X, 2).astype(np.float64, copy=False)
        n = self.n_codevectors
        n_value: object = n  # checked as object: mypy's int is no numbers.Integral
        if isinstance(n_value, bool) or not isinstance(n_value, numbers.Integral) or n_value < 1:
            raise ConfigError(f"n_codevectors: expected a positive integer, got {n!r}")
        if self.mode not in _MODES:
            raise ConfigError(f"mode: expected one of {_MODES}, got {self.mode!r}")
        epochs = (
            self.n_epochs if self.n_epochs is not None else (5 if self.mode == "online" else 30)
        )
        e_value: object = epochs  # likewise
        if isinstance(e_value, bool) or not isinstance(e_value, numbers.Integral) or e_value < 1:
            raise ConfigError(f"n_epochs: expected a positive integer, got {epochs!r}")
        eps = _check_pair("eps", self.eps)
        lam = _check_pair("lam", self.lam if self.lam is not None else (n / 2, 0.01))
        ms = self.max_samples
        if isinstance(ms, str) and ms == "auto":
            ms = SAMPLES_PER_CODEVECTOR * int(n)
        if ms is not None and (
            isinstance(ms, bool) or not isinstance(ms, numbers.Integral) or ms < n
        ):
            raise ConfigError(
                f"max_samples: expected 'auto', None or an integer >= n_codevectors={n}, got {ms!r}"
            )
        backend = self.backend
        if backend not in _BACKENDS:
            raise ConfigError(f"backend: expected one of {_BACKENDS}, got {backend!r}")
        from cinav.egomotion._es_kernels import HAVE_NUMBA

        if backend == "numba" and not HAVE_NUMBA:
            raise ConfigError(
                "backend='numba' needs numba: pip install 'cinav[fast]' (or use backend='numpy')"
            )
        backend = "numba" if backend == "auto" and HAVE_NUMBA else backend
        backend = "numpy" if backend == "auto" else backend
        rng = check_random_state(self.random_state)
        if ms is not None and x.shape[0] > ms:
            x = x[np.sort(rng.choice(x.shape[0], int(ms), replace=False))]
        if self.init is None:
            w = _init(x, int(n), rng)
        else:
            w = as_real_array("init", self.init, 2).astype(np.float64)
            if w.shape != (n, x.shape[1]):
                raise InputError(f"init: expected shape {(n, x.shape[1])}, got {w.shape}")
        if self.mode == "online":
            w = _online(x, w, int(epochs), eps, lam, rng, backend)
        else:
            w = _batch(x, w, int(epochs), lam, backend=backend)
        self.codebook_ = w
        self.n_samples_fit_ = int(x.shape[0])
        self.quantization_error_ = quantization_error(x, w)
        return self


class KMeansCodebook(BaseEstimator):
    """k-means codebook baseline (sklearn's :class:`~sklearn.cluster.KMeans`, seeded).

    Attributes
    ----------
    codebook_ : ndarray, shape (n_codevectors, d)
    quantization_error_ : float
    """

    def __init__(self, n_codevectors: int = 100, *, n_init: int = 1, random_state: object = None):
        self.n_codevectors = n_codevectors
        self.n_init = n_init
        self.random_state = random_state

    def fit(self, X: object, y: object = None) -> KMeansCodebook:
        """Fit k-means to ``X`` (n, d); returns self."""
        x = as_real_array("X", X, 2).astype(np.float64, copy=False)
        rng = check_random_state(self.random_state)
        seed = int(rng.integers(2**31 - 1))
        km = KMeans(self.n_codevectors, n_init=self.n_init, random_state=seed).fit(x)
        self.codebook_ = km.cluster_centers_
        self.quantization_error_ = quantization_error(x, self.codebook_)
        return self
