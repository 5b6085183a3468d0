"""Simple appearance baselines for place recognition, and the map/query protocol they run in.

The realism check of the simulated walks (and a yardstick for the thesis's methods of
chapter 2): raw downsampled pixels + 1-NN, PCA + 3-NN, and the 10×10 lowest-frequency DCT
coefficients (section 2.5) + 1-NN. One traversal is the map: its frames are labelled with
the place (landmark) they belong to; every query frame is classified by k-NN among the map
frames, and it is correct when the predicted place is its ground-truth place.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from PIL import Image
from scipy.fft import dctn
from sklearn.decomposition import PCA
from sklearn.neighbors import KNeighborsClassifier

from cinav.errors import ConfigError, InputError
from cinav.places.landmarks import nearest_landmark

__all__ = [
    "BASELINES",
    "BaselineResult",
    "dct_features",
    "landmarks_along",
    "nearest_landmark",
    "pixel_features",
    "prepare_frames",
    "run_baselines",
]

#: (name, feature, k) of the three baselines
BASELINES: tuple[tuple[str, str, int], ...] = (
    ("pixels + 1-NN", "pixels", 1),
    ("PCA + 3-NN", "pca", 3),
    ("DCT 10×10 + 1-NN", "dct", 1),
)


def prepare_frames(frames: Iterable[np.ndarray], size: tuple[int, int] = (157, 61)) -> np.ndarray:
    """Grayscale frames resized (area average) to a common ``size = (width, height)``.

    The default keeps the thesis's 628×242 aspect ratio at a quarter of the resolution, so
    that traversals of different sizes (GardensPoint night is 640×360, day 960×540) can be
    compared. Returns float64 of shape (n, height, width).
    """
    out = []
    for i, f in enumerate(frames):
        a = np.asarray(f)
        if a.ndim == 3:
            a = a.mean(axis=2)
        if a.ndim != 2:
            raise InputError(f"prepare_frames: frame {i} has shape {a.shape}, expected 2-D")
        img = Image.fromarray(np.clip(a, 0, 255).astype(np.uint8))
        out.append(np.asarray(img.resize(size, Image.Resampling.BOX), dtype=np.float64))
    if not out:
        raise InputError("prepare_frames: no frames")
    return np.stack(out)


def pixel_features(frames: np.ndarray, shape: tuple[int, int] = (16, 40)) -> np.ndarray:
    """Raw downsampled pixels (``shape = (rows, cols)``), one flattened row per frame."""
    h, w = shape
    return np.stack(
        [
            np.asarray(Image.fromarray(f).resize((w, h), Image.Resampling.BOX)).ravel()
            for f in np.asarray(frames, dtype=np.float32)
        ]
    ).astype(np.float64)


def dct_features(frames: np.ndarray, size: int = 10) -> np.ndarray:
    """The ``size × size`` lowest-frequency 2-D DCT coefficients of each frame (section 2.5).

    Orthonormal DCT-II (``scipy.fft.dctn(norm="ortho")``), upper-left corner of the
    transform, flattened row by row; needs no statistics of the image stream.
    """
    F = np.asarray(frames, dtype=np.float64)
    if F.ndim != 3 or F.shape[1] < size or F.shape[2] < size:
        raise InputError(f"dct_features: expected (n, h ≥ {size}, w ≥ {size}), got {F.shape}")
    return dctn(F, axes=(1, 2), norm="ortho")[:, :size, :size].reshape(F.shape[0], -1)


def landmarks_along(positions: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of frames spaced ``spacing`` apart along a path (the first frame included).

    ``positions`` (n, 2): the path's positions in any unit; ``spacing`` in the same unit.
    """
    P = np.asarray(positions, dtype=np.float64)
    if spacing <= 0:
        raise ConfigError(f"landmarks_along: spacing must be > 0, got {spacing!r}")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    marks = np.arange(0.0, s[-1] + 1e-9, spacing)
    return np.unique(np.searchsorted(s, marks).clip(0, len(P) - 1))


@dataclass
class BaselineResult:
    """Recognition rate of each baseline on each query traversal."""

    names: list[str]
    queries: list[str]
    rates: dict[str, dict[str, float]]  # baseline → query → fraction correct

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {b: dict(r) for b, r in self.rates.items()}


def run_baselines(
    map_frames: np.ndarray,
    map_labels: Sequence[int] | np.ndarray,
    queries: Mapping[str, tuple[np.ndarray, Sequence[int] | np.ndarray]],
    *,
    pca_components: int = 50,
    random_state: int = 0,
) -> BaselineResult:
    """Classify every query frame among the map frames with each baseline.

    Parameters
    ----------
    map_frames : ndarray, shape (n, h, w)
        Prepared frames (:func:`prepare_frames`) of the map traversal.
    map_labels : sequence of int
        The place of each map frame.
    queries : mapping name → (frames, labels)
        Prepared frames of each query traversal and their ground-truth places.
    pca_components : int
        Eigenvectors of the map's PCA (capped by the number of map frames − 1).

    Returns
    -------
    BaselineResult
    """
    y = np.asarray(map_labels)
    if len(y) != len(map_frames):
        raise InputError(f"run_baselines: {len(map_frames)} map frames but {len(y)} map labels")
    pca = PCA(min(pca_components, len(map_frames) - 1), random_state=random_state)
    pca.fit(map_frames.reshape(len(map_frames), -1))
    extract = {
        "pixels": pixel_features,
        "pca": lambda F: pca.transform(F.reshape(len(F), -1)),
        "dct": dct_features,
    }
    rates: dict[str, dict[str, float]] = {}
    for name, feature, k in BASELINES:
        fx = extract[feature]
        clf = KNeighborsClassifier(n_neighbors=k).fit(fx(map_frames), y)
        rates[name] = {}
        for qname, (frames, labels) in queries.items():
            pred = clf.predict(fx(frames))
            rates[name][qname] = float(np.mean(pred == np.asarray(labels)))
    return BaselineResult([b[0] for b in BASELINES], list(queries), rates)
