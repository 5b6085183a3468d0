"""Image features for topological localisation (thesis sections 2.5–2.6), pure.

Section 2.5 describes each view by its 10×10 lowest-frequency DCT coefficients, chosen because
they need no statistics of the image stream (PCA cannot be re-estimated online). Section 2.6
ends with "further work must be addressed to incorporate illumination robust features into
the system": :func:`patchnorm_features` (SeqSLAM's patch normalisation) and
:func:`hog_features` (histograms of gradient orientations) are those features, offered to
every method through the :data:`FEATURES` registry of callables ``frames (n, h, w) → (n, d)``.

Every feature takes prepared frames (:func:`cinav.places.baselines.prepare_frames`: grey,
float, one common size) and needs no statistics of other frames, so all of them can be used
online.

Decisions
---------
* Downsampling is an area (box) average in 32-bit float (Pillow mode ``"F"``): linear, so
  an affine brightness change ``a·img + b`` of the input is the same change of the small
  image, and the patch normalisation after it removes it exactly (up to float32 rounding, ~1e-6).
* Patch normalisation (Milford & Wyeth 2012, SeqSLAM): the small image is cut into
  non-overlapping ``patch × patch`` tiles, each shifted to zero mean and scaled to unit
  standard deviation; a flat tile (σ below ``eps``) becomes zeros instead of noise.
* HOG (Dalal & Triggs 2005), implemented in numpy (no scikit-image dependency): central
  differences, unsigned orientations in [0°, 180°) in ``bins`` bins with linear
  interpolation between the two nearest bin centres, magnitude-weighted histograms per
  ``cell × cell`` pixel cell, and L2-Hys normalisation (L2, clip at 0.2, L2 again) of every
  ``block × block`` group of cells, blocks overlapping by one cell. The normalisation makes the
  descriptor invariant to a brightness scaling ``a·img`` (a > 0) and, since gradients ignore
  offsets, to ``a·img + b``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import numpy as np
from numpy.typing import ArrayLike
from PIL import Image

from cinav.errors import ConfigError, InputError
from cinav.places.baselines import dct_features, pixel_features

__all__ = [
    "FEATURES",
    "dct_features",
    "downsample",
    "get_feature",
    "hog_features",
    "patchnorm_features",
    "pixel_features",
]


def _as_frames(name: str, frames: object) -> np.ndarray:
    F = np.asarray(frames, dtype=np.float64)
    if F.ndim == 2:
        F = F[None]
    if F.ndim != 3 or F.shape[0] == 0:
        raise InputError(
            f"{name}: expected frames of shape (n, h, w), got {np.shape(cast(ArrayLike, frames))}"
        )
    if not np.isfinite(F).all():
        raise InputError(f"{name}: frames hold NaN or infinite values")
    return F


def downsample(frames: object, shape: tuple[int, int]) -> np.ndarray:
    """Area-average each frame to ``shape = (rows, cols)`` (linear in the pixel values).

    Parameters
    ----------
    frames : array_like, shape (n, h, w)
    shape : (int, int)

    Returns
    -------
    ndarray, shape (n, rows, cols), float64
    """
    F = _as_frames("downsample", frames)
    h, w = int(shape[0]), int(shape[1])
    if h < 1 or w < 1:
        raise ConfigError(f"downsample: shape must be positive, got {shape!r}")
    if F.shape[1:] == (h, w):
        return F.copy()
    return np.stack(
        [
            np.asarray(
                Image.fromarray(f.astype(np.float32), mode="F").resize(
                    (w, h), Image.Resampling.BOX
                ),
                dtype=np.float64,
            )
            for f in F
        ]
    )


def patchnorm_features(
    frames: object,
    shape: tuple[int, int] = (32, 64),
    patch: int = 8,
    eps: float = 1e-6,
) -> np.ndarray:
    """Patch-normalised downsampled intensities (SeqSLAM's illumination normalisation).

    Parameters
    ----------
    frames : array_like, shape (n, h, w)
    shape : (int, int), default (32, 64)
        The small image ``(rows, cols)``; each must be a multiple of ``patch``.
    patch : int, default 8
        Side of the square tiles normalised to zero mean and unit variance.
    eps : float
        Tiles with a standard deviation below ``eps`` (relative to 1 grey level) become 0.

    Returns
    -------
    ndarray, shape (n, rows·cols)

    Examples
    --------
    >>> import numpy as np
    >>> img = np.random.default_rng(0).uniform(0, 100, size=(1, 64, 128))
    >>> np.allclose(patchnorm_features(img), patchnorm_features(3 * img + 20), atol=1e-5)
    True
    """
    h, w = int(shape[0]), int(shape[1])
    if patch < 1 or h % patch or w % patch:
        raise ConfigError(f"patchnorm_features: shape {shape} must be multiples of patch={patch}")
    S = downsample(frames, (h, w))
    n = S.shape[0]
    T = S.reshape(n, h // patch, patch, w // patch, patch)
    mu = T.mean(axis=(2, 4), keepdims=True)
    sd = T.std(axis=(2, 4), keepdims=True)
    Z = np.where(sd > eps, (T - mu) / np.where(sd > eps, sd, 1.0), 0.0)
    return Z.reshape(n, -1)


def hog_features(
    frames: object,
    shape: tuple[int, int] = (64, 128),
    cell: int = 16,
    block: int = 2,
    bins: int = 9,
    eps: float = 1e-6,
) -> np.ndarray:
    """Histograms of oriented gradients (HOG-like, numpy), L2-Hys block-normalised.

    Parameters
    ----------
    frames : array_like, shape (n, h, w)
    shape : (int, int), default (64, 128)
        Frames are first area-averaged to ``(rows, cols)``, multiples of ``cell``.
    cell : int, default 16
        Cell side in pixels of the small image.
    block : int, default 2
        Cells per block side; blocks step by one cell.
    bins : int, default 9
        Unsigned orientation bins over [0°, 180°).
    eps : float
        Regulariser of the block norms (in units of the descriptor, so negligible next to
        real gradients of grey levels 0–255).

    Returns
    -------
    ndarray, shape (n, n_blocks · block² · bins)

    Examples
    --------
    >>> import numpy as np
    >>> img = np.random.default_rng(0).uniform(0, 100, size=(1, 64, 128))
    >>> np.allclose(hog_features(img), hog_features(2.5 * img), atol=1e-6)
    True
    """
    h, w = int(shape[0]), int(shape[1])
    if cell < 1 or h % cell or w % cell:
        raise ConfigError(f"hog_features: shape {shape} must be multiples of cell={cell}")
    ch, cw = h // cell, w // cell
    if block < 1 or block > min(ch, cw) or bins < 2:
        raise ConfigError(
            f"hog_features: need 1 ≤ block ≤ {min(ch, cw)} cells and bins ≥ 2, "
            f"got block={block}, bins={bins}"
        )
    S = downsample(frames, (h, w))
    n = S.shape[0]
    gy = np.zeros_like(S)
    gx = np.zeros_like(S)
    gy[:, 1:-1, :] = S[:, 2:, :] - S[:, :-2, :]
    gx[:, :, 1:-1] = S[:, :, 2:] - S[:, :, :-2]
    mag = np.hypot(gx, gy)
    ang = np.mod(np.degrees(np.arctan2(gy, gx)), 180.0)
    # linear interpolation between the two nearest bin centres (centres at (k + ½)·width)
    pos = ang / (180.0 / bins) - 0.5
    lo = np.floor(pos).astype(np.intp)
    frac = pos - lo
    lo_bin = np.mod(lo, bins)
    hi_bin = np.mod(lo + 1, bins)
    cell_of = (np.arange(h)[:, None] // cell) * cw + (np.arange(w)[None, :] // cell)
    idx_lo = (cell_of[None] * bins + lo_bin).reshape(n, -1)
    idx_hi = (cell_of[None] * bins + hi_bin).reshape(n, -1)
    offs = (np.arange(n) * ch * cw * bins)[:, None]
    size = n * ch * cw * bins
    hist = np.bincount(
        (idx_lo + offs).ravel(), weights=(mag * (1 - frac)).ravel(), minlength=size
    ) + np.bincount((idx_hi + offs).ravel(), weights=(mag * frac).ravel(), minlength=size)
    hist = hist.reshape(n, ch, cw, bins)
    by, bx = ch - block + 1, cw - block + 1
    blocks = np.stack(
        [hist[:, i : i + by, j : j + bx, :] for i in range(block) for j in range(block)],
        axis=3,
    ).reshape(n, by, bx, -1)
    scale = np.abs(blocks).max(axis=(1, 2, 3), keepdims=True)  # make eps scale-free
    blocks = blocks / np.where(scale > 0, scale, 1.0)
    blocks = blocks / np.sqrt((blocks**2).sum(axis=3, keepdims=True) + eps**2)
    blocks = np.minimum(blocks, 0.2)
    blocks = blocks / np.sqrt((blocks**2).sum(axis=3, keepdims=True) + eps**2)
    return blocks.reshape(n, -1)


#: name → callable ``frames (n, h, w) → features (n, d)``, default parameters
FEATURES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "dct": dct_features,
    "pixels": pixel_features,
    "patchnorm": patchnorm_features,
    "hog": hog_features,
}


def get_feature(feature: str | Callable[[np.ndarray], np.ndarray]) -> Callable:
    """A feature callable from its :data:`FEATURES` name (or the callable itself)."""
    if callable(feature):
        return feature
    try:
        return FEATURES[feature]
    except (KeyError, TypeError):
        raise ConfigError(
            f"feature: expected one of {sorted(FEATURES)} or a callable, got {feature!r}"
        ) from None
