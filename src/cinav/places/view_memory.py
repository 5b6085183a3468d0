"""Dual lattice heteroassociative memories (LHAM) as a view memory: thesis section 2.3.

Every stored view k becomes one pair of memories ``(M_{X1^k}, W_{X2^k})`` with the scalar
output 1 (section 2.3.1, "LHAM size limitation"): ``M`` stores the dark-spot image ``X1``,
``W`` the bright-spot image ``X2`` (eq. 2.1–2.2). A view is recognised at position k when
both memories of pair k answer 1; a localisation is valid when exactly one pair answers
(the XOR of figure 2.2). Maps are built at a fixed odometry spacing (60 cm, section 2.3.2)
or unsupervised (a new pair whenever no pair recognises the view, section 2.3.1). Only
pairs of similar mean luminosity are tested (section 2.3.1, appendix C.4.1 step 4a).

Pure: arrays in, arrays out, no files.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from cinav.errors import ConfigError, InputError

__all__ = [
    "CORRECT",
    "MULTIPLE",
    "MULTIPLE_OUTCOME",
    "NONE",
    "NONE_OUTCOME",
    "OUTCOMES",
    "WRONG",
    "DualLHAMMemory",
    "EncodedView",
    "binarise",
    "fixed_spacing_indices",
    "map_fixed_spacing",
    "map_unsupervised",
    "outcome_fractions",
    "staircase",
    "xor_outcomes",
]

#: :meth:`DualLHAMMemory.localise` codes besides a position index k ≥ 0
NONE = -1
MULTIPLE = -2

#: outcome codes of :func:`xor_outcomes` (section 2.3.2, the four possible results)
CORRECT, WRONG, MULTIPLE_OUTCOME, NONE_OUTCOME = 0, 1, 2, 3
OUTCOMES: tuple[str, ...] = ("correct", "wrong", "multiple", "none")

if hasattr(np, "bitwise_count"):  # numpy ≥ 2

    def _popcount_rows(words: np.ndarray) -> np.ndarray:
        return np.bitwise_count(words).sum(axis=-1, dtype=np.int64)

else:  # pragma: no cover - numpy < 2
    _POP8 = np.array([bin(i).count("1") for i in range(256)], dtype=np.uint8)

    def _popcount_rows(words: np.ndarray) -> np.ndarray:
        b = words.view(np.uint8).reshape(*words.shape[:-1], -1)
        return _POP8[b].sum(axis=-1, dtype=np.int64)


# --- preprocessing: eq. 2.1–2.2 and the closing / opening --------------------------------


def _downsample(image: np.ndarray, factor: int) -> np.ndarray:
    """Block sums (not means: the thresholds scale with them) of ``factor × factor`` blocks."""
    if factor == 1:
        return image.astype(np.float32, copy=False)
    h, w = image.shape[0] // factor, image.shape[1] // factor
    if h == 0 or w == 0:
        raise InputError(f"binarise: image of shape {image.shape} is smaller than downsample")
    out = np.zeros((h, w), dtype=np.float32)
    for i in range(factor):  # strided adds: several times faster than reshape().mean()
        for j in range(factor):
            out += image[i : h * factor : factor, j : w * factor : factor]
    return out


def _window_op(b: np.ndarray, size: int, op) -> np.ndarray:
    """Separable ``size × size`` dilation (``op = np.logical_or``) or erosion (``and``).

    Edge pixels are repeated (``mode="nearest"``); the window of pixel i spans
    ``i − size // 2 … i + (size − 1) // 2``, as :func:`scipy.ndimage.maximum_filter`.
    """
    lo, hi = size // 2, (size - 1) // 2
    a = np.pad(b, ((0, 0), (lo, hi)), mode="edge")
    r = a[:, 0 : b.shape[1]].copy()
    for k in range(1, size):
        op(r, a[:, k : k + b.shape[1]], out=r)
    a = np.pad(r, ((lo, hi), (0, 0)), mode="edge")
    out = a[0 : b.shape[0]].copy()
    for k in range(1, size):
        op(out, a[k : k + b.shape[0]], out=out)
    return out


def _dilate(b: np.ndarray, size: int) -> np.ndarray:
    return _window_op(b, size, np.logical_or)


def _erode(b: np.ndarray, size: int) -> np.ndarray:
    return _window_op(b, size, np.logical_and)


def binarise(
    image: object, *, blob_size: int = 3, downsample: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """The dual binary images ``X1`` (dark spots) and ``X2`` (bright spots) of a view.

    Parameters
    ----------
    image : array_like, shape (h, w) or (h, w, 3)
        A grayscale view (colour is averaged to gray).
    blob_size : int, default 3
        Side of the square structuring element of the closing of ``X1`` and the opening of
        ``X2`` (in pixels after downsampling); 1 disables the morphology.
    downsample : int, default 2
        Block-average the image by this factor first (628×242 → 314×121 by default: the
        spots that anchor the recognition are much larger than 2 pixels, and a quarter of
        the pixels makes the memories four times faster).

    Returns
    -------
    x1, x2 : ndarray of bool, shape (h // downsample, w // downsample)
        ``x1 = X > x̄ − S`` (False = black = the dark spots) after a closing, which removes
        dark blobs smaller than the element; ``x2 = X > x̄ + S`` (True = white = the bright
        spots) after an opening, which removes small bright blobs. ``x̄`` and ``S`` are the
        mean and standard deviation of the (downsampled) image.

    Notes
    -----
    Thesis eq. 2.1–2.2 (thresholds ``θ1 = x̄ − S``, ``θ2 = x̄ + S``) and section 2.3.1 "to
    erase small regions, which are unlikely to be matched, we apply a morphological closing
    and opening". ``X1`` goes to the M memory, ``X2`` to the W memory. Stored and query
    views get the same preprocessing (the thesis's "processes dual to those performed for
    the memory building" is ambiguous; the same filters keep a view's recall of itself
    perfect). The closing and opening are separable boolean window operations with the edge
    pixels repeated at each step: the same as :func:`scipy.ndimage.binary_closing` /
    ``binary_opening`` with a square element away from the border (tested; within
    ``blob_size`` pixels of it the edge handling differs, and scipy's closing would erode the
    border), and several times faster. Downsampling block-averages.

    Examples
    --------
    >>> img = np.full((6, 6), 100.0); img[1:3, 1:3] = 0.0; img[4, 4] = 255.0
    >>> x1, x2 = binarise(img, blob_size=1, downsample=1)
    >>> int((~x1).sum()), int(x2.sum())
    (4, 1)
    """
    X = np.asarray(image)
    if X.ndim == 3:
        X = X.mean(axis=2)
    if X.ndim != 2 or X.size == 0:
        raise InputError(
            f"binarise: expected a 2-D image, got shape {np.shape(cast(ArrayLike, image))}"
        )
    if int(downsample) != downsample or int(downsample) < 1:
        raise ConfigError(f"binarise: downsample must be an integer ≥ 1, got {downsample!r}")
    if int(blob_size) != blob_size or int(blob_size) < 1:
        raise ConfigError(f"binarise: blob_size must be an integer ≥ 1, got {blob_size!r}")
    X = _downsample(X, int(downsample))
    mean, std = float(X.mean(dtype=np.float64)), float(X.std(dtype=np.float64))
    x1 = X > mean - std
    x2 = X > mean + std
    s = int(blob_size)
    if s > 1:  # closing = dilation then erosion; opening = erosion then dilation
        x1 = _erode(_dilate(x1, s), s)
        x2 = _dilate(_erode(x2, s), s)
    return x1, x2


def _pack(mask: np.ndarray) -> np.ndarray:
    """Pack a boolean image into uint64 words (zero padding at the end)."""
    bits = np.packbits(mask.ravel())
    pad = (-bits.size) % 8
    if pad:
        bits = np.concatenate([bits, np.zeros(pad, np.uint8)])
    return bits.view(np.uint64)


@dataclass(frozen=True)
class EncodedView:
    """A view ready for the memories: packed ``X1``/``X2`` and the mean luminosity.

    ``x1``, ``x2``: uint64 words of the packed images; ``n1``, ``n2``: their numbers of ones;
    ``n``: pixels; ``shape``: the binary images' shape; ``luminosity``: mean gray level of the
    original view (0–255 for 8-bit views); ``b1``, ``b2``: the unpacked boolean images.
    """

    x1: np.ndarray
    x2: np.ndarray
    n1: int
    n2: int
    n: int
    shape: tuple[int, int]
    luminosity: float
    b1: np.ndarray
    b2: np.ndarray


# --- the memory ---------------------------------------------------------------------------


class DualLHAMMemory:
    r"""A map of views, one pair of dual lattice heteroassociative memories per view.

    Parameters
    ----------
    tolerance : float, default 0.0
        Fraction of violating pixels each memory allows. 0 is the thesis's strict lattice
        recall; strict recall is brittle on real images (one dark query pixel outside the
        stored dark spots rejects the view), so e.g. 0.1–0.3 is a natural extension. The
        fraction is over the query's own spot pixels: violations of M / dark pixels of the
        query's ``X1``, violations of W / bright pixels of its ``X2``.
    luminosity_tolerance : float or None, default 30.0
        Only pairs whose stored mean luminosity is within this many gray levels of the
        view's are tested (section 2.3.1: for speed; appendix C.4.1, step 4a). ``None``
        tests every pair (needed across day/night changes).
    blob_size, downsample : int
        Preprocessing, see :func:`binarise`.
    spot_margin : int, default 0
        Grow the *stored* dark and bright spots by a ``(2r+1)²`` dilation (i.e. erode the
        stored ``X1``, dilate the stored ``X2``) before building the memories: the
        "structured erosions and dilations" of the stored patterns of [85, 87] (section
        2.3, second paragraph), which make the subset tests tolerate shifts of up to r
        pixels. 0 is the thesis's own method (thresholds only).

    Attributes
    ----------
    n_views_ : int
        Stored pairs.
    luminosity_ : ndarray, shape (n_views_,)
        Mean luminosity of every stored view.
    shape_ : tuple of int
        Shape of the binary images.

    Notes
    -----
    **Recall with binary patterns and scalar output** (thesis eq. A.1–A.3, section 2.3.1).
    Pair k stores one pair ``(x, y = 1)``, ``x ∈ {0, 1}ⁿ``. With one pattern
    ``W = M = y − xᵀ``, i.e. ``W_j = M_j = 1 − x_j``, and for a query ``z ∈ {0, 1}ⁿ``

    * ``M ⊟ z = min_j (1 − x_j + z_j) = 1 + min_j (z_j − x_j)``, which is 1 iff no pixel
      has ``x_j = 1, z_j = 0`` (``z ⊇ x``) and some pixel has ``z_j = x_j``; 0 when some
      pixel violates; 2 only when ``x = 0`` and ``z = 1`` everywhere;
    * ``W ⊞ z = max_j (1 − x_j + z_j) = 1 + max_j (z_j − x_j)``, which is 1 iff no pixel has
      ``z_j = 1, x_j = 0`` (``z ⊆ x``) and some pixel has ``z_j = x_j``; 2 when some pixel
      violates; 0 only when ``x = 1`` and ``z = 0`` everywhere.

    With ``M`` on ``X1`` (black = dark spots) and ``W`` on ``X2`` (white = bright spots) both
    say the same thing: **the query's dark spots lie inside the stored dark spots and its
    bright spots inside the stored bright spots**. Darkening a view adds dark pixels (erosive
    noise: M fails), brightening adds bright ones (dilative noise: W fails), as the thesis
    says. The test is a pair of bit counts, ``popcount(x1 & ~z1)`` and ``popcount(z2 & ~x2)``,
    on packed words: one query against 100 views of 314×121 is ~1 MB of bit operations.
    :meth:`lattice_outputs` returns the exact recall outputs (0, 1, 2), tested against
    :func:`cinav.lattice.lattice_memories` with :func:`~cinav.lattice.min_product` /
    :func:`~cinav.lattice.max_product`.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> views = rng.integers(0, 256, (3, 40, 60)).astype(np.uint8)
    >>> mem = DualLHAMMemory(blob_size=1, downsample=1).fit(views)
    >>> mem.recognise(views[1]).tolist()
    [False, True, False]
    >>> mem.localise(views[1])
    1
    """

    def __init__(
        self,
        *,
        tolerance: float = 0.0,
        luminosity_tolerance: float | None = 30.0,
        blob_size: int = 3,
        downsample: int = 2,
        spot_margin: int = 0,
    ) -> None:
        self.tolerance = tolerance
        self.spot_margin = spot_margin
        self.luminosity_tolerance = luminosity_tolerance
        self.blob_size = blob_size
        self.downsample = downsample
        self._check_params()
        self._reset()

    # -- parameters and state --

    def _check_params(self) -> None:
        if not 0.0 <= float(self.tolerance) < 1.0:
            raise ConfigError(f"DualLHAMMemory: tolerance must be in [0, 1), got {self.tolerance}")
        lt = self.luminosity_tolerance
        if lt is not None and not float(lt) >= 0.0:
            raise ConfigError(
                f"DualLHAMMemory: luminosity_tolerance must be ≥ 0 or None, got {lt!r}"
            )
        for name, low in (("blob_size", 1), ("downsample", 1), ("spot_margin", 0)):
            v = getattr(self, name)
            if int(v) != v or int(v) < low:
                raise ConfigError(f"DualLHAMMemory: {name} must be an integer ≥ {low}, got {v!r}")

    def _reset(self) -> None:
        self._x1: list[np.ndarray] = []
        self._x2: list[np.ndarray] = []
        self._n1: list[int] = []
        self._n2: list[int] = []
        self._lum: list[float] = []
        self._stack: tuple[np.ndarray, ...] | None = None
        self.shape_: tuple[int, int] | None = None
        self._npix = 0

    @property
    def n_views_(self) -> int:
        return len(self._x1)

    @property
    def luminosity_(self) -> np.ndarray:
        return np.asarray(self._lum, dtype=np.float64)

    def __len__(self) -> int:
        return self.n_views_

    def get_params(self) -> dict:
        return {
            "tolerance": self.tolerance,
            "luminosity_tolerance": self.luminosity_tolerance,
            "blob_size": self.blob_size,
            "downsample": self.downsample,
            "spot_margin": self.spot_margin,
        }

    def __repr__(self) -> str:
        p = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"DualLHAMMemory({p}) with {self.n_views_} views"

    # -- encoding and storing --

    def encode(self, view: object) -> EncodedView:
        """Binarise (:func:`binarise`) and pack a view; accepts an :class:`EncodedView`."""
        if isinstance(view, EncodedView):
            return view
        arr = np.asarray(view)
        x1, x2 = binarise(arr, blob_size=self.blob_size, downsample=self.downsample)
        lum = float(arr.mean(axis=2).mean() if arr.ndim == 3 else arr.mean())
        return EncodedView(
            _pack(x1),
            _pack(x2),
            int(x1.sum()),
            int(x2.sum()),
            x1.size,
            (int(x1.shape[0]), int(x1.shape[1])),
            lum,
            x1,
            x2,
        )

    def fit(self, views: Iterable[object]) -> DualLHAMMemory:
        """Forget the stored views and store one pair per view of ``views``."""
        self._check_params()
        self._reset()
        for v in views:
            self.add(v)
        return self

    def add(self, view: object) -> int:
        """Store one view as a new pair ``(M_{X1}, W_{X2})``; returns its index."""
        e = self.encode(view)
        if self.shape_ is None:
            self.shape_, self._npix = e.shape, e.n
        elif e.shape != self.shape_:
            raise InputError(
                f"DualLHAMMemory.add: binary view of shape {e.shape}, the map holds {self.shape_}"
            )
        x1, x2, n1, n2 = e.x1, e.x2, e.n1, e.n2
        r = int(self.spot_margin)
        if r > 0:
            g1, g2 = _erode(e.b1, 2 * r + 1), _dilate(e.b2, 2 * r + 1)
            x1, x2, n1, n2 = _pack(g1), _pack(g2), int(g1.sum()), int(g2.sum())
        self._x1.append(x1)
        self._x2.append(x2)
        self._n1.append(n1)
        self._n2.append(n2)
        self._lum.append(e.luminosity)
        self._stack = None
        return self.n_views_ - 1

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The stored pairs as plain arrays (what :mod:`cinav.places.map_file` saves).

        ``x1``, ``x2``: uint64 (n_views, words) packed images as stored (after the spot
        margin); ``n1``, ``n2``: int64 (n_views,) their numbers of ones; ``luminosity``:
        float64 (n_views,); ``shape``: int64 (2,) the binary images' shape ((0, 0) when
        empty). :meth:`from_arrays` gives back a memory with the same recalls, bit for bit.
        """
        if self.n_views_ == 0:
            return {
                "x1": np.zeros((0, 0), np.uint64),
                "x2": np.zeros((0, 0), np.uint64),
                "n1": np.zeros(0, np.int64),
                "n2": np.zeros(0, np.int64),
                "luminosity": np.zeros(0, np.float64),
                "shape": np.zeros(2, np.int64),
            }
        S1, S2, n1, n2, lum = self._stacked()
        return {
            "x1": S1.copy(),
            "x2": S2.copy(),
            "n1": n1.copy(),
            "n2": n2.copy(),
            "luminosity": lum.copy(),
            "shape": np.asarray(self.shape_, dtype=np.int64),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], **params: object) -> DualLHAMMemory:
        """A memory holding the pairs of :meth:`to_arrays` (``params``: :meth:`get_params`).

        Raises :class:`~cinav.errors.InputError` when the arrays do not fit together.
        """
        mem = cls(**params)  # type: ignore[arg-type]
        x1, x2 = np.asarray(arrays["x1"]), np.asarray(arrays["x2"])
        n1, n2 = np.asarray(arrays["n1"]), np.asarray(arrays["n2"])
        lum = np.asarray(arrays["luminosity"])
        shape = np.asarray(arrays["shape"])
        n = len(x1)
        if n == 0:
            return mem
        h, w = (int(v) for v in shape) if shape.shape == (2,) else (0, 0)
        words = ((h * w + 7) // 8 + 7) // 8  # ceil(ceil(h·w / 8) / 8) uint64 words
        if (
            x1.dtype != np.uint64
            or x2.dtype != np.uint64
            or x1.ndim != 2
            or x1.shape != x2.shape
            or x1.shape[1] != words
            or h < 1
            or w < 1
            or n1.shape != (n,)
            or n2.shape != (n,)
            or lum.shape != (n,)
        ):
            raise InputError(
                f"DualLHAMMemory.from_arrays: packed views {x1.shape}/{x2.shape} "
                f"({x1.dtype}), counts {n1.shape}/{n2.shape}, luminosity {lum.shape} and "
                f"shape {shape.tolist()} do not fit together"
            )
        if not (
            np.all((n1 >= 0) & (n1 <= h * w) & (n2 >= 0) & (n2 <= h * w))
            and np.all(np.isfinite(lum))
        ):
            raise InputError("DualLHAMMemory.from_arrays: counts or luminosities out of range")
        mem._x1 = list(x1.astype(np.uint64, copy=True))
        mem._x2 = list(x2.astype(np.uint64, copy=True))
        mem._n1 = [int(v) for v in n1]
        mem._n2 = [int(v) for v in n2]
        mem._lum = [float(v) for v in lum]
        mem.shape_, mem._npix = (h, w), h * w
        return mem

    def _stacked(self) -> tuple[np.ndarray, ...]:
        if self._stack is None:
            self._stack = (
                np.stack(self._x1),
                np.stack(self._x2),
                np.asarray(self._n1, dtype=np.int64),
                np.asarray(self._n2, dtype=np.int64),
                np.asarray(self._lum, dtype=np.float64),
            )
        return self._stack

    def _query(self, view: object) -> tuple[EncodedView, np.ndarray]:
        e = self.encode(view)
        if self.n_views_ == 0:
            return e, np.zeros(0, dtype=np.intp)
        if e.shape != self.shape_:
            raise InputError(
                f"DualLHAMMemory: binary view of shape {e.shape}, the map holds {self.shape_}"
            )
        lum = self._stacked()[4]
        if self.luminosity_tolerance is None:
            return e, np.arange(self.n_views_)
        return e, np.flatnonzero(np.abs(lum - e.luminosity) <= float(self.luminosity_tolerance))

    def _violations(self, e: EncodedView, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        S1, S2 = self._stacked()[:2]
        vm = _popcount_rows(S1[idx] & ~e.x1)  # stored white (not dark), query dark
        vw = _popcount_rows(e.x2 & ~S2[idx])  # query bright, stored not bright
        return vm, vw

    # -- recall --

    def gate(self, view: object) -> np.ndarray:
        """Boolean mask of the pairs that pass the luminosity gate for ``view``."""
        _, idx = self._query(view)
        out = np.zeros(self.n_views_, dtype=bool)
        out[idx] = True
        return out

    def lattice_outputs(self, view: object) -> tuple[np.ndarray, np.ndarray]:
        """The exact outputs ``M_k ⊟ z1`` and ``W_k ⊞ z2`` (0, 1 or 2) of every pair.

        No luminosity gate and no tolerance: the lattice recall itself (see the class Notes).
        Returns two int arrays of shape (n_views_,).
        """
        e = self.encode(view)
        idx = np.arange(self.n_views_)
        if self.n_views_ == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        _, _, n1, n2, _ = self._stacked()
        vm, vw = self._violations(e, idx)
        m = np.where(vm > 0, 0, np.where((n1 == 0) & (e.n1 == e.n), 2, 1))
        w = np.where(vw > 0, 2, np.where((n2 == e.n) & (e.n2 == 0), 0, 1))
        return m.astype(np.int64), w.astype(np.int64)

    def violations(self, view: object) -> np.ndarray:
        """Violation score of every pair: the larger of the two violating-pixel fractions.

        ``max(v_M / dark_q, v_W / bright_q)`` with ``v_M``, ``v_W`` the violating pixels of the
        M and W recalls and ``dark_q``, ``bright_q`` the query's dark and bright pixels (≥ 1);
        ``inf`` for pairs the luminosity gate skips. A pair is recognised when its score is ≤
        ``tolerance`` (and its recall is not degenerate). Shape (n_views_,).
        """
        e, idx = self._query(view)
        score = np.full(self.n_views_, np.inf)
        if idx.size:
            vm, vw = self._violations(e, idx)
            score[idx] = np.maximum(vm / max(e.n - e.n1, 1), vw / max(e.n2, 1))
        return score

    def recognise(self, view: object) -> np.ndarray:
        """Boolean response of every pair: both of its memories answer 1. Shape (n_views_,).

        Pairs outside the luminosity gate answer False. With ``tolerance = 0`` this is
        exactly ``(M_k ⊟ z1 == 1) & (W_k ⊞ z2 == 1)`` on the gated pairs.
        """
        e, idx = self._query(view)
        out = np.zeros(self.n_views_, dtype=bool)
        if idx.size == 0:
            return out
        _, _, n1, n2, _ = self._stacked()
        vm, vw = self._violations(e, idx)
        tol = float(self.tolerance)
        ok = (vm <= tol * max(e.n - e.n1, 1)) & (vw <= tol * max(e.n2, 1))
        # the degenerate recalls (outputs 2 of M, 0 of W) of the Notes
        ok &= ~((n1[idx] == 0) & (e.n1 == e.n)) & ~((n2[idx] == e.n) & (e.n2 == 0))
        out[idx] = ok
        return out

    def localise(self, view: object) -> int:
        """The XOR rule: the index k of the one recognising pair, else ``NONE`` (−1) or
        ``MULTIPLE`` (−2)."""
        return _localise_code(self.recognise(view))

    def rank(self, view: object) -> np.ndarray:
        """Pair indices from least to most violation (gated-out pairs last); a ranking that
        still answers when the strict rule says none or multiple."""
        return np.argsort(self.violations(view), kind="stable")

    def localise_many(self, views: Iterable[object]) -> np.ndarray:
        """:meth:`localise` of every view, as an int array."""
        return np.array([self.localise(v) for v in views], dtype=np.int64)

    def recognise_many(self, views: Iterable[object]) -> np.ndarray:
        """:meth:`recognise` of every view, shape (n, n_views_)."""
        rows = [self.recognise(v) for v in views]
        return np.array(rows, dtype=bool).reshape(len(rows), self.n_views_)


def _localise_code(responses: np.ndarray) -> int:
    hits = np.flatnonzero(responses)
    if hits.size == 0:
        return NONE
    if hits.size > 1:
        return MULTIPLE
    return int(hits[0])


# --- the XOR rule and the staircase --------------------------------------------------------


def xor_outcomes(responses: object, truth: object) -> np.ndarray:
    """Outcome of every view under the XOR rule (figure 2.2, section 2.3.2).

    Parameters
    ----------
    responses : array_like of bool, shape (n, k)
        Response of each of the k stored positions to each of the n views.
    truth : array_like of int, shape (n,)
        The ground-truth position (0-based) of each view.

    Returns
    -------
    ndarray of int8, shape (n,)
        ``CORRECT`` (0) one response at the true position, ``WRONG`` (1) one response
        elsewhere, ``MULTIPLE_OUTCOME`` (2) several, ``NONE_OUTCOME`` (3) none; names in
        :data:`OUTCOMES`.
    """
    R = np.asarray(responses, dtype=bool)
    t = np.asarray(truth, dtype=np.int64)
    if R.ndim != 2 or t.shape != (R.shape[0],):
        raise InputError(
            f"xor_outcomes: responses (n, k) and truth (n,) expected, got {R.shape}, {t.shape}"
        )
    count = R.sum(axis=1)
    hit = R[np.arange(len(t)), np.clip(t, 0, max(R.shape[1] - 1, 0))] if R.shape[1] else count > 0
    out = np.full(len(t), NONE_OUTCOME, dtype=np.int8)
    out[count > 1] = MULTIPLE_OUTCOME
    one = count == 1
    out[one & hit & (t >= 0)] = CORRECT
    out[one & ~(hit & (t >= 0))] = WRONG
    return out


def outcome_fractions(outcomes: object) -> dict[str, float]:
    """Fractions of ``correct``, ``wrong``, ``multiple`` and ``none`` in an outcome array."""
    o = np.asarray(outcomes)
    n = max(o.size, 1)
    return {name: float(np.sum(o == code)) / n for code, name in enumerate(OUTCOMES)}


def staircase(responses: object) -> np.ndarray:
    """The staircase sequence of figures 2.6 and 2.9 from per-view responses (n, k).

    −1: no position recognised; 0: several positions; k ≥ 1: the recognised position,
    numbered from 1 as in the thesis.
    """
    R = np.asarray(responses, dtype=bool)
    if R.ndim != 2:
        raise InputError(f"staircase: responses must be (n, k), got shape {R.shape}")
    count = R.sum(axis=1)
    out = np.where(count == 0, -1, 0).astype(np.int64)
    one = count == 1
    out[one] = np.argmax(R[one], axis=1) + 1
    return out


# --- map building (2.3.1) ------------------------------------------------------------------


def fixed_spacing_indices(odometry: object, spacing: float = 600.0) -> np.ndarray:
    """Frames where a view is stored at a fixed odometry spacing (thesis: 60 cm).

    The first frame, then the first frame at or past each multiple of ``spacing`` of the
    distance travelled by odometry. ``odometry``: (n, 2) or (n, 3) x, y (mm) [, heading];
    ``spacing`` in the same unit. Returns sorted unique indices.
    """
    P = np.asarray(odometry, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] < 2 or len(P) == 0:
        raise InputError(f"fixed_spacing_indices: odometry must be (n, ≥2), got {P.shape}")
    if not spacing > 0:
        raise ConfigError(f"fixed_spacing_indices: spacing must be > 0, got {spacing!r}")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P[:, :2], axis=0), axis=1))])
    marks = np.arange(0.0, s[-1] + 1e-9, spacing)
    return np.unique(np.searchsorted(s, marks - 1e-9).clip(0, len(P) - 1))


def map_fixed_spacing(
    memory: DualLHAMMemory,
    frames: Sequence[object],
    odometry: object,
    spacing: float = 600.0,
) -> np.ndarray:
    """Fit ``memory`` with the frames at a fixed odometry spacing; returns their indices."""
    idx = fixed_spacing_indices(odometry, spacing)
    if len(idx) and idx[-1] >= len(frames):
        raise InputError(f"map_fixed_spacing: {len(frames)} frames but odometry is longer")
    memory.fit(frames[int(i)] for i in idx)
    return idx


def map_unsupervised(memory: DualLHAMMemory, frames: Iterable[object]) -> np.ndarray:
    """Unsupervised map building (2.3.1): store a frame whenever no stored pair recognises it.

    ``memory`` is emptied first; returns the indices of the stored frames.
    """
    memory.fit(())
    stored = []
    for i, f in enumerate(frames):
        e = memory.encode(f)
        if memory.n_views_ == 0 or not memory.recognise(e).any():
            memory.add(e)
            stored.append(i)
    return np.asarray(stored, dtype=np.int64)
