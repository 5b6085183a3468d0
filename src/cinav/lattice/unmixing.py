r"""Unmixing under the linear mixing model: abundances, the "convex coordinates".

Thesis appendix A.2, eq. A.4 (``x = S a + w``) and A.5 (unconstrained least squares).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from scipy.optimize import nnls
from sklearn.base import BaseEstimator, TransformerMixin

from cinav._checks import as_real_array
from cinav.errors import ConfigError, InputError

__all__ = ["METHODS", "ConvexCoordinates", "unmix"]

METHODS = ("ls", "sum-to-one", "nonneg", "fcls")


def _check_method(method: object) -> str:
    if method not in METHODS:
        raise ConfigError(f"unmix: method must be one of {METHODS}, got {method!r}")
    return str(method)


def _ls(S: np.ndarray, X: np.ndarray) -> np.ndarray:
    # eq. A.5 as printed, a = (SᵀS)⁻¹Sᵀx, by a Cholesky solve of the normal equations when
    # the endmembers are well conditioned (squaring the condition number costs nothing
    # then, and it is ~15× faster than an orthogonal factorisation); otherwise an
    # orthogonal factorisation, which also gives the minimum-norm answer for a rank
    # deficient S
    G = S.T @ S
    if np.linalg.cond(G) < 1e8:
        try:
            return np.linalg.solve(G, S.T @ X.T).T
        except np.linalg.LinAlgError:
            pass
    a, *_ = scipy.linalg.lstsq(S, X.T, check_finite=False, lapack_driver="gelsy")
    return a.T


def _sum_to_one(S: np.ndarray, X: np.ndarray) -> np.ndarray:
    # least squares with 1ᵀa = 1 by a Lagrange multiplier: the unconstrained estimate moved
    # onto the hyperplane, a = a_ls − G⁻¹1 (1ᵀa_ls − 1) / (1ᵀG⁻¹1) with G = SᵀS; for an
    # ill-conditioned G, the KKT system [[G, 1], [1ᵀ, 0]] [a; λ] = [Sᵀx; 1] in least squares
    m = S.shape[1]
    G = S.T @ S
    if np.linalg.cond(G) < 1e8:
        try:
            sol = np.linalg.solve(G, np.column_stack([S.T @ X.T, np.ones(m)]))
        except np.linalg.LinAlgError:
            pass
        else:
            a_ls, g1 = sol[:, :-1], sol[:, -1:]
            return (a_ls - g1 * ((a_ls.sum(axis=0) - 1.0) / g1.sum())).T
    K = np.zeros((m + 1, m + 1))
    K[:m, :m] = G
    K[:m, m] = 1.0
    K[m, :m] = 1.0
    rhs = np.vstack([S.T @ X.T, np.ones((1, X.shape[0]))])
    sol, *_ = scipy.linalg.lstsq(K, rhs, check_finite=False, lapack_driver="gelsy")
    return sol[:m].T


def _reduce(S: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # ‖S a − x‖² = ‖R a − Qᵀx‖² + const: the NNLS problems shrink from d rows to m
    d, m = S.shape
    if d <= m:
        return S, X
    Q, R = np.linalg.qr(S, mode="reduced")
    return R, X @ Q


def _nonneg(S: np.ndarray, X: np.ndarray) -> np.ndarray:
    R, Y = _reduce(S, X)
    return np.stack([nnls(R, y)[0] for y in Y])


def _fcls(S: np.ndarray, X: np.ndarray) -> np.ndarray:
    # fully constrained LS (Heinz & Chang 2001): NNLS on S augmented with a heavily weighted
    # row of ones (target 1), then an exact renormalisation of the tiny residual of 1ᵀa
    R, Y = _reduce(S, X)
    delta = 1e4 * max(1.0, float(np.abs(R).max()))
    A = np.vstack([np.full((1, R.shape[1]), delta), R])
    out = np.empty((Y.shape[0], R.shape[1]))
    for i, y in enumerate(Y):
        a = nnls(A, np.concatenate([[delta], y]))[0]
        total = a.sum()
        out[i] = a / total if total > 0 else np.full(a.size, 1.0 / a.size)
    return out


_SOLVERS = {"ls": _ls, "sum-to-one": _sum_to_one, "nonneg": _nonneg, "fcls": _fcls}


def unmix(X: object, endmembers: object, method: str = "ls") -> np.ndarray:
    r"""Abundances of each sample on the endmembers (linear mixing model, eq. A.4).

    Parameters
    ----------
    X : array_like, shape (n_samples, n_features) or (n_features,)
    endmembers : array_like, shape (n_endmembers, n_features)
        One endmember per row (the columns of the thesis's ``S``).
    method : {"ls", "sum-to-one", "nonneg", "fcls"}
        ``"ls"``: unconstrained least squares ``a = (SᵀS)⁻¹Sᵀx`` (eq. A.5, the thesis's
        choice); ``"sum-to-one"``: least squares with ``Σa = 1`` (Lagrange multipliers);
        ``"nonneg"``: ``a ≥ 0`` (scipy's NNLS); ``"fcls"``: both constraints.

    Returns
    -------
    ndarray, shape (n_samples, n_endmembers) or (n_endmembers,)

    Notes
    -----
    The thesis (A.2) uses the unconstrained estimate systematically because EIHA's polytope
    lies inside the data cloud, so the constraints cannot hold for every sample, and NNLS was
    too slow in its Matlab setting. Here NNLS runs on the m×m triangular factor of ``S``
    instead of the d×m matrix, which makes it cheap. ``"ls"`` returns the minimum-norm
    solution when the endmembers are linearly dependent.

    Examples
    --------
    >>> import numpy as np
    >>> S = np.array([[1., 0., 0.], [0., 1., 0.], [0., 0., 1.]])
    >>> unmix(np.array([0.2, 0.3, 0.5]), S)
    array([0.2, 0.3, 0.5])
    """
    method = _check_method(method)
    E = as_real_array("unmix: endmembers", endmembers, 2).astype(np.float64, copy=False)
    Xa = as_real_array("unmix: X", X, (1, 2)).astype(np.float64, copy=False)
    single = Xa.ndim == 1
    X2 = Xa[None, :] if single else Xa
    if X2.shape[1] != E.shape[1]:
        raise InputError(
            f"unmix: X has {X2.shape[1]} features (shape {Xa.shape}) but the endmembers have "
            f"{E.shape[1]} (shape {E.shape}); both must share the feature dimension"
        )
    A = _SOLVERS[method](E.T, X2)
    return A[0] if single else A


class ConvexCoordinates(TransformerMixin, BaseEstimator):
    r"""Endmember induction followed by unmixing: the thesis's convex-coordinate features.

    Parameters
    ----------
    endmembers : {"eiha", "laam"}, estimator or array, default "eiha"
        How to obtain the endmembers at ``fit``: :class:`~cinav.lattice.EIHA` with ``alpha``
        and ``random_state``; :func:`~cinav.lattice.laam_endmembers` with ``n_endmembers``;
        any object with ``fit(X)`` and an ``endmembers_`` attribute (cloned, then fitted);
        or a fixed (n_endmembers, n_features) array.
    alpha : float, default 3.0
        EIHA's noise gain (only with ``"eiha"``).
    n_endmembers : int, default 10
        Only with ``"laam"``.
    method : {"ls", "sum-to-one", "nonneg", "fcls"}, default "ls"
        Passed to :func:`unmix`.
    random_state : None, int or Generator

    Attributes
    ----------
    endmembers_ : ndarray, shape (n_endmembers, n_features)
    n_features_in_ : int

    Notes
    -----
    Thesis section 2.4: PCA coefficients → EIHA endmembers → unconstrained unmixing → the
    abundances are the image's feature vector, of dimension O(10) instead of 230.
    """

    def __init__(
        self,
        endmembers: object = "eiha",
        *,
        alpha: float = 3.0,
        n_endmembers: int = 10,
        method: str = "ls",
        random_state: int | np.random.Generator | None = None,
    ) -> None:
        self.endmembers = endmembers
        self.alpha = alpha
        self.n_endmembers = n_endmembers
        self.method = method
        self.random_state = random_state

    def fit(self, X: object, y: object = None) -> ConvexCoordinates:
        """Induce (or take) the endmembers of ``X``. Returns ``self``."""
        from sklearn.base import clone

        from cinav.lattice.endmembers import EIHA, laam_endmembers

        _check_method(self.method)
        Xa = as_real_array("ConvexCoordinates.fit: X", X, 2)
        spec = self.endmembers
        if isinstance(spec, str):
            if spec == "eiha":
                E = EIHA(alpha=self.alpha, random_state=self.random_state).fit(Xa).endmembers_
            elif spec == "laam":
                E = laam_endmembers(Xa, self.n_endmembers)
            else:
                raise ConfigError(
                    "ConvexCoordinates: endmembers must be 'eiha', 'laam', an estimator with "
                    f"fit() and endmembers_, or an array; got {spec!r}"
                )
        elif hasattr(spec, "fit"):
            E = clone(spec).fit(Xa).endmembers_
        else:
            E = as_real_array("ConvexCoordinates: endmembers", spec, 2)
            if E.shape[1] != Xa.shape[1]:
                raise InputError(
                    f"ConvexCoordinates: endmembers have shape {E.shape} but X has "
                    f"{Xa.shape[1]} features (shape {Xa.shape})"
                )
        self.endmembers_ = np.asarray(E, dtype=np.float64).copy()
        self.n_features_in_ = Xa.shape[1]
        return self

    def transform(self, X: object) -> np.ndarray:
        """The abundances of each row of ``X`` on ``endmembers_``."""
        if not hasattr(self, "endmembers_"):
            from sklearn.exceptions import NotFittedError

            raise NotFittedError("ConvexCoordinates is not fitted yet; call fit(X) first")
        Xa = as_real_array("ConvexCoordinates.transform: X", X, 2)
        if Xa.shape[1] != self.n_features_in_:
            raise InputError(
                f"ConvexCoordinates.transform: X has {Xa.shape[1]} features, but "
                f"ConvexCoordinates is expecting {self.n_features_in_} features as input "
                f"(X has shape {Xa.shape})"
            )
        return unmix(Xa, self.endmembers_, method=self.method)
