r"""Landmark positions, their ground-truth regions and the k-NN landmark classifier (thesis 2.4).

Section 2.4.2: landmark positions "of practical relevancy, like doors to other laboratories"
were selected by hand on the floor plane of the first travel; every image of every travel is
labelled with the landmark position closest to its odometry reading ("this image labelling
is the ground truth"), and a k-NN classifier (k = 1, then 3) recognises the landmark of a
new view from its feature vector.

Decisions
---------
**Placement.** We have no hand to pick places of practical relevance, so
:func:`landmark_positions` picks them automatically and deterministically: ``n`` positions
evenly spaced by arc length along the training path, at the centres of ``n`` equal
stretches (arc lengths ``(i + ½) L / n``), so that each region covers about ``L / n`` of
the path and none is cut in half by the ends of the path. The thesis used 12 positions on
walk 1 (figure 2.11), hence the default elsewhere. The thesis itself allows this:
"Selection of those positions can follow any arbitrary pattern, like taking positions at
fixed distances or selecting positions of practical relevance."

**The k-NN's training set.** The thesis says both "The convex coordinates of the views
assigned to them are the training set" and, in the experiment, "Each class is composed of
images from the training sequence taken in robot path positions before and after the
landmark map position for which it is the closest map position". We follow the
experiment's words: by default every frame of the training travel is a training sample,
labelled by its nearest landmark position (:func:`training_views` with
``views_per_landmark=None``). A side effect: with 1-NN the training travel's own frames are
recognised perfectly (each is its own nearest neighbour), whereas the thesis's Train column
is 0.73–0.78 with 1-NN; that column suggests the thesis used fewer "representative" views
per region (figure 2.10's "images shown in each ellipsoid region are the ones selected as
representatives"). ``views_per_landmark=m`` keeps, for each region, only the ``m`` training
frames nearest to its landmark position, which reproduces that reading.

**Ties of the k-NN vote.** With k = 3 and three different classes among the neighbours the
vote is tied; :class:`LandmarkClassifier` then takes the class of the nearest neighbour
among the tied classes (scikit-learn would take the smallest label, which biases the
result towards the start of the path).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from cinav.errors import ConfigError, InputError

__all__ = [
    "LandmarkClassifier",
    "arc_length",
    "eiha_views",
    "knn_predict",
    "landmark_positions",
    "nearest_landmark",
    "training_views",
]


def _positions(name: str, positions: object) -> np.ndarray:
    P = np.asarray(positions, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] < 2 or len(P) == 0 or not np.all(np.isfinite(P[:, :2])):
        raise InputError(f"{name}: expected finite positions of shape (n ≥ 1, 2), got {P.shape}")
    return P[:, :2]


def arc_length(positions: object) -> np.ndarray:
    """Cumulative path length at each position, shape (n,), starting at 0."""
    P = _positions("arc_length", positions)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])


def landmark_positions(
    positions: object, n_landmarks: int = 12, *, return_indices: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """``n_landmarks`` landmark positions evenly spaced by arc length along a path.

    Parameters
    ----------
    positions : array_like, shape (n, 2)
        The training travel's positions (any unit), in travel order.
    n_landmarks : int, default 12
        The thesis's 12 positions of figure 2.11.
    return_indices : bool
        Also return the frame index at (or just after) each landmark's arc length.

    Returns
    -------
    landmarks : ndarray, shape (n_landmarks, 2)
        Points on the path (linear interpolation between frames) at arc lengths
        ``(i + ½) L / n_landmarks``, i = 0 … n_landmarks − 1.
    indices : ndarray of int, shape (n_landmarks,), if ``return_indices``

    Examples
    --------
    >>> P = np.column_stack([np.arange(11.0), np.zeros(11)])
    >>> landmark_positions(P, 5)[:, 0]
    array([1., 3., 5., 7., 9.])
    """
    P = _positions("landmark_positions", positions)
    if isinstance(n_landmarks, bool) or not isinstance(n_landmarks, (int, np.integer)):
        raise ConfigError(f"landmark_positions: n_landmarks must be an int, got {n_landmarks!r}")
    if n_landmarks < 1:
        raise ConfigError(f"landmark_positions: n_landmarks must be ≥ 1, got {n_landmarks}")
    s = arc_length(P)
    if s[-1] <= 0:
        raise InputError("landmark_positions: the path has zero length")
    targets = (np.arange(n_landmarks) + 0.5) * s[-1] / n_landmarks
    L = np.column_stack([np.interp(targets, s, P[:, 0]), np.interp(targets, s, P[:, 1])])
    if return_indices:
        return L, np.searchsorted(s, targets).clip(0, len(P) - 1)
    return L


def eiha_views(
    frames: object, *, n_components: int = 230, alpha: float = 5.5, random_state: int = 0
) -> np.ndarray:
    """Frames whose PCA coefficients EIHA selects as endmembers (figure 2.13), in EIHA's order.

    The same computation as run 1 of :func:`cinav.places.protocol_convex.convex_protocol`'s
    EIHA tables: a PCA of ``frames`` (``n_components``, capped by frames − 1 and values),
    then :class:`cinav.lattice.EIHA` on the coefficients. The thesis shows one such
    instance beside its hand-picked landmark views (2.4.2): "despite their similarity …
    these are obtained from a completely unsupervised process", the question that leads
    to the on-line landmarks of 2.5.

    Parameters
    ----------
    frames : array_like, shape (n, h, w) or (n, d)
        The training travel at the working resolution, travel order.
    n_components : int, default 230
    alpha : float, default 5.5
        EIHA's noise gain (the protocol's ``alpha_low``, standing for the thesis's α = 5).
    random_state : int
        EIHA's first endmember (the protocol's run r uses ``seed + r``).

    Returns
    -------
    ndarray of intp, shape (n_endmembers,)
        Indices into ``frames``.
    """
    from sklearn.decomposition import PCA

    from cinav.lattice import EIHA

    X = np.asarray(frames, dtype=np.float64)
    if X.ndim < 2 or len(X) < 2:
        raise InputError(f"eiha_views: expected at least 2 frames, got shape {X.shape}")
    X = X.reshape(len(X), -1)
    if isinstance(n_components, bool) or not isinstance(n_components, (int, np.integer)):
        raise ConfigError(f"eiha_views: n_components must be an int, got {n_components!r}")
    if n_components < 1:
        raise ConfigError(f"eiha_views: n_components must be ≥ 1, got {n_components}")
    n = int(min(n_components, len(X) - 1, X.shape[1]))
    # the protocol's own PCA (same solver, same signs): EIHA's lattice tests are not sign
    # invariant, so any other SVD could pick other endmembers
    Z = PCA(n, svd_solver="full").fit(X).transform(X)
    eiha = EIHA(alpha=alpha, random_state=random_state).fit(Z)
    return np.asarray(eiha.indices_, dtype=np.intp)


def nearest_landmark(positions: object, landmarks: object) -> np.ndarray:
    """Label of each position: the index of its nearest landmark position (ground truth, 2.4).

    Ties go to the lower index. Returns ndarray of intp, shape (n,).
    """
    P = _positions("nearest_landmark: positions", positions)
    L = _positions("nearest_landmark: landmarks", landmarks)
    d2 = ((P[:, None, :] - L[None, :, :]) ** 2).sum(axis=2)
    return np.argmin(d2, axis=1)


def training_views(
    positions: object, landmarks: object, views_per_landmark: int | None = None
) -> np.ndarray:
    """Indices of the training frames that form the k-NN's training set.

    ``None`` (default): all frames (each region's frames before and after its landmark,
    the thesis's experiment). ``m``: for each landmark, the ``m`` frames of its own region
    nearest to its position (fewer if the region is smaller), sorted by frame index.
    """
    P = _positions("training_views: positions", positions)
    L = _positions("training_views: landmarks", landmarks)
    if views_per_landmark is None:
        return np.arange(len(P))
    if isinstance(views_per_landmark, bool) or int(views_per_landmark) < 1:
        raise ConfigError(
            f"training_views: views_per_landmark must be None or ≥ 1, got {views_per_landmark!r}"
        )
    labels = nearest_landmark(P, L)
    d = np.linalg.norm(P - L[labels], axis=1)
    keep = []
    for c in range(len(L)):
        idx = np.flatnonzero(labels == c)
        keep.append(idx[np.argsort(d[idx], kind="stable")[: int(views_per_landmark)]])
    return np.sort(np.concatenate(keep))


def _check_k(k: object) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise ConfigError(f"LandmarkClassifier: k must be an int ≥ 1, got {k!r}")
    return int(k)


def knn_predict(
    train_features: object, train_labels: object, features: object, k: int = 1
) -> np.ndarray:
    """k-NN landmark labels of ``features`` (plain function twin of :class:`LandmarkClassifier`).

    Euclidean distance; majority vote among the ``k`` nearest training samples, a tie going
    to the class of the nearest neighbour among the tied classes.
    """
    return LandmarkClassifier(k).fit(train_features, train_labels).predict(features)


class LandmarkClassifier(ClassifierMixin, BaseEstimator):
    """k-NN classifier of landmark views (thesis 2.4, k = 1 and 3).

    Parameters
    ----------
    k : int, default 1

    Attributes
    ----------
    features_ : ndarray, shape (n_train, n_features)
    labels_ : ndarray of int, shape (n_train,)
    classes_ : ndarray of int
    n_features_in_ : int

    Examples
    --------
    >>> clf = LandmarkClassifier(k=1).fit([[0.0], [10.0]], [0, 1])
    >>> clf.predict([[1.0], [9.0]])
    array([0, 1])
    """

    def __init__(self, k: int = 1) -> None:
        self.k = k

    def fit(self, X: object, y: object) -> LandmarkClassifier:
        k = _check_k(self.k)
        F = np.asarray(X, dtype=np.float64)
        labels = np.asarray(y)
        if F.ndim != 2 or len(F) == 0:
            raise InputError(f"LandmarkClassifier.fit: X must be (n ≥ 1, d), got {F.shape}")
        if labels.shape != (len(F),):
            raise InputError(
                f"LandmarkClassifier.fit: {len(F)} samples but labels of shape {labels.shape}"
            )
        if k > len(F):
            raise ConfigError(f"LandmarkClassifier: k = {k} > {len(F)} training samples")
        self.classes_, self.labels_ = np.unique(labels, return_inverse=True)
        self.features_ = F.copy()
        self.n_features_in_ = F.shape[1]
        return self

    def kneighbors(self, X: object) -> tuple[np.ndarray, np.ndarray]:
        """Distances and indices (into the training set) of the k nearest, nearest first."""
        if not hasattr(self, "features_"):
            from sklearn.exceptions import NotFittedError

            raise NotFittedError("LandmarkClassifier is not fitted yet; call fit(X, y) first")
        Q = np.asarray(X, dtype=np.float64)
        if Q.ndim != 2 or Q.shape[1] != self.n_features_in_:
            raise InputError(
                f"LandmarkClassifier: X must be (n, {self.n_features_in_}), got {Q.shape}"
            )
        k = _check_k(self.k)
        T = self.features_
        tn = (T**2).sum(axis=1)
        dist = np.empty((len(Q), k))
        ind = np.empty((len(Q), k), dtype=np.intp)
        for a in range(0, len(Q), 1024):
            q = Q[a : a + 1024]
            d2 = np.maximum((q**2).sum(axis=1)[:, None] + tn[None, :] - 2.0 * q @ T.T, 0.0)
            part = (
                np.argpartition(d2, k - 1, axis=1)[:, :k]
                if k < len(T)
                else np.tile(np.arange(len(T)), (len(q), 1))
            )
            pd = np.take_along_axis(d2, part, axis=1)
            order = np.lexsort((part, pd), axis=1)  # by distance, then training index
            ind[a : a + len(q)] = np.take_along_axis(part, order, axis=1)
            dist[a : a + len(q)] = np.sqrt(np.take_along_axis(pd, order, axis=1))
        return dist, ind

    def predict(self, X: object) -> np.ndarray:
        """The landmark label of each row of ``X``."""
        _, ind = self.kneighbors(X)
        votes = self.labels_[ind]  # (n, k), nearest first
        n_classes = len(self.classes_)
        counts = np.zeros((len(votes), n_classes), dtype=np.intp)
        np.add.at(counts, (np.arange(len(votes))[:, None], votes), 1)
        best = counts.max(axis=1)
        # the first (nearest) neighbour whose class has the top count
        tied = counts[np.arange(len(votes))[:, None], votes] == best[:, None]
        winner = votes[np.arange(len(votes)), np.argmax(tied, axis=1)]
        return self.classes_[winner]
