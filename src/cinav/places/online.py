"""Unsupervised landmark selection for topological SLAM (thesis section 2.5), pure.

The on-line EIHA (algorithm A.2, :class:`cinav.lattice.endmembers.OnlineEIHA`) runs on the
feature vectors (10×10 lowest DCT coefficients) of the map travel's views as they arrive; the
views that end as endmembers are the landmarks, the nodes of the topological map. Every view
is then localised at its nearest landmark, Euclidean in feature space ("the distance is
computed on the raw image feature space"); plotted against the frame number the landmark
index gives the staircase of figure 2.20.

Decision: landmarks are numbered in the order of their frames in the map travel (sorted
``indices_``), not in the order the endmember classes were created. An endmember can be
replaced by a later, more extreme view of its class, so creation order and route order can
differ; the voting filter's "index distance" (:func:`cinav.places.filters.vote_filter`) is
meant as a distance along the route, which needs route order.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np
from numpy.typing import ArrayLike
from sklearn.base import BaseEstimator

from cinav.errors import InputError
from cinav.lattice.endmembers import OnlineEIHA
from cinav.places.features import get_feature

__all__ = ["OnlineLandmarks", "assign_landmarks", "select_landmarks"]


def _features_2d(name: str, X: object) -> np.ndarray:
    F = np.asarray(X, dtype=np.float64)
    if F.ndim != 2 or F.shape[0] == 0:
        raise InputError(
            f"{name}: expected features of shape (n, d), got {np.shape(cast(ArrayLike, X))}"
        )
    return F


def select_landmarks(
    features: object, alpha: float = 1.0, *, noise: str | Callable = "rms"
) -> np.ndarray:
    """Frame indices of the landmarks the on-line EIHA picks from a feature stream, sorted.

    Parameters
    ----------
    features : array_like, shape (n, d)
        Feature vectors of the map travel in time order (e.g. :func:`dct_features`).
    alpha, noise
        As in :class:`~cinav.lattice.endmembers.OnlineEIHA`.

    Returns
    -------
    ndarray of int, shape (n_landmarks,)
    """
    F = _features_2d("select_landmarks", features)
    eiha = OnlineEIHA(alpha, noise=noise).fit(F)
    return np.sort(np.asarray(eiha.indices_, dtype=np.intp))


def assign_landmarks(features: object, landmarks: object) -> np.ndarray:
    """Index of the nearest landmark (Euclidean, feature space) of every view.

    Parameters
    ----------
    features : array_like, shape (n, d)
    landmarks : array_like, shape (m, d)

    Returns
    -------
    ndarray of int, shape (n,)
        Lowest landmark index on ties.

    Examples
    --------
    >>> assign_landmarks([[0.0, 0.0], [5.0, 5.0], [9.0, 9.0]], [[0.0, 1.0], [8.0, 8.0]]).tolist()
    [0, 1, 1]
    """
    F = _features_2d("assign_landmarks: features", features)
    L = _features_2d("assign_landmarks: landmarks", landmarks)
    if F.shape[1] != L.shape[1]:
        raise InputError(
            f"assign_landmarks: features have {F.shape[1]} components, landmarks {L.shape[1]}"
        )
    d2 = (F * F).sum(1)[:, None] - 2.0 * F @ L.T + (L * L).sum(1)[None, :]
    return np.argmin(d2, axis=1)


class OnlineLandmarks(BaseEstimator):
    """Landmarks picked on line from a map travel, and localisation of views among them.

    Parameters
    ----------
    alpha : float, default 1.0
        Noise tolerance of the on-line EIHA (larger: fewer landmarks).
    noise : {"rms", "max"} or callable, default "rms"
    feature : str or callable, default "dct"
        A :data:`cinav.places.features.FEATURES` name or ``frames → features``.

    Attributes
    ----------
    landmark_indices_ : ndarray of int
        Map-travel frames that are landmarks, in route order.
    landmarks_ : ndarray, shape (n_landmarks, d)
        Their feature vectors.
    n_landmarks_ : int
    eiha_ : OnlineEIHA

    Notes
    -----
    Section 2.5 with algorithm A.2. ``fit`` takes prepared frames (n, h, w);
    ``fit_features`` the feature vectors directly.
    """

    def __init__(
        self, alpha: float = 1.0, *, noise: str | Callable = "rms", feature: str | Callable = "dct"
    ) -> None:
        self.alpha = alpha
        self.noise = noise
        self.feature = feature

    def transform(self, frames: object) -> np.ndarray:
        """The feature vectors of prepared frames (n, h, w)."""
        return np.asarray(get_feature(self.feature)(frames), dtype=np.float64)

    def fit_features(self, features: object) -> OnlineLandmarks:
        F = _features_2d("OnlineLandmarks.fit_features", features)
        self.eiha_ = OnlineEIHA(self.alpha, noise=self.noise).fit(F)
        self.landmark_indices_ = np.sort(np.asarray(self.eiha_.indices_, dtype=np.intp))
        self.landmarks_ = F[self.landmark_indices_].copy()
        self.n_landmarks_ = int(self.landmark_indices_.size)
        return self

    def fit(self, frames: object, y: object = None) -> OnlineLandmarks:
        """Pick the landmarks of a map travel's prepared frames. Returns ``self``."""
        return self.fit_features(self.transform(frames))

    def predict_features(self, features: object) -> np.ndarray:
        return assign_landmarks(features, self.landmarks_)

    def predict(self, frames: object) -> np.ndarray:
        """Nearest landmark (route-order index) of every prepared frame."""
        return self.predict_features(self.transform(frames))
