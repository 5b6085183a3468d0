"""Loop-closure candidates from place recognition, verified by registering the ToF frames.

Chapter 2 recognises places from the optical camera; chapter 3 registers ToF frames. A loop
closure joins them: the current view is matched against the places stored so far
(:class:`PlaceRecogniser`, a thin adapter over the appearance features of
:mod:`cinav.places.baselines`, so that the live localiser of :mod:`cinav.places` can replace
it behind the same two calls, ``add`` and ``query``), and each candidate is accepted only if
the two ToF frames register with a good fit and an observable geometry
(:func:`verify_loop`): appearance proposes, geometry decides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cinav.errors import ConfigError
from cinav.geometry import planar_to_matrix
from cinav.navigation.config import RECOGNISERS, NavigationConfig
from cinav.navigation.registration import PairRegistration, PreparedCloud, register_pair

__all__ = ["LoopVerdict", "PlaceRecogniser", "verify_loop"]


class PlaceRecogniser:
    """Appearance memory of the stored places: ``add(image)`` → place id, ``query(image)``.

    Parameters
    ----------
    method : str
        ``"pixels"`` (raw 16×40 pixels of the quarter-size view) or ``"dct"`` (10×10 lowest
        DCT coefficients, section 2.5); each zero-mean and unit-norm, matched by cosine.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> views = rng.integers(0, 255, (3, 242, 628)).astype(np.uint8)
    >>> rec = PlaceRecogniser()
    >>> [rec.add(v) for v in views]
    [0, 1, 2]
    >>> rec.query(views[1], 1)[0][0]
    1
    """

    def __init__(self, method: str = "pixels") -> None:
        if method not in RECOGNISERS:
            raise ConfigError(f"method must be one of {', '.join(RECOGNISERS)}, got {method!r}")
        self.method = method
        self._features: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self._features)

    def features(self, image: np.ndarray) -> np.ndarray:
        """The view's unit feature vector."""
        from cinav.places.baselines import dct_features, pixel_features, prepare_frames

        f = prepare_frames([image])
        v = (pixel_features(f) if self.method == "pixels" else dct_features(f))[0]
        if self.method == "dct":
            v = v[1:]  # the DC term is the mean brightness
        v = v - v.mean()
        return v / max(float(np.linalg.norm(v)), 1e-12)

    def add(self, image: np.ndarray) -> int:
        """Store a view; return its place id."""
        self._features.append(self.features(image))
        return len(self._features) - 1

    def query(self, image: np.ndarray, k: int = 1, *, before: int | None = None):
        """The ``k`` best places ``[(id, cosine), …]`` among ids ``< before`` (all if None)."""
        n = len(self._features) if before is None else min(before, len(self._features))
        if n <= 0:
            return []
        sims = np.stack(self._features[:n]) @ self.features(image)
        best = np.argsort(-sims)[:k]
        return [(int(i), float(sims[i])) for i in best]


@dataclass(frozen=True)
class LoopVerdict:
    """A verified (or refused) loop closure between a place and the current frame."""

    accepted: bool
    registration: PairRegistration
    reason: str


def _refusal(r: PairRegistration, config: NavigationConfig) -> str | None:
    """Why a fit fails the acceptance gates, or None when it passes them."""
    if r.inlier_fraction < config.loop_min_inliers:
        return f"inliers {r.inlier_fraction:.2f}"
    if r.rms_mm > config.loop_max_rms_mm:
        return f"rms {r.rms_mm:.1f} mm"
    if r.observability < config.loop_min_observability:
        return f"observability {r.observability:.3f}"
    return None


def _median_shift_mm(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Median distance (mm) between the frame's points placed by two steps (m, m, rad)."""
    m = planar_to_matrix(np.stack([a, b]) * [1e3, 1e3, 1.0])  # (2, 3, 3), mm
    d = points[:, :2] @ (m[0, :2, :2] - m[1, :2, :2]).T + (m[0, :2, 2] - m[1, :2, 2])
    return float(np.median(np.linalg.norm(d, axis=1)))


def verify_loop(
    current: PreparedCloud,
    place: PreparedCloud,
    guesses,
    config: NavigationConfig,
) -> LoopVerdict:
    """Register the current frame onto the place's frame from each guess; keep the best fit.

    Accepted when the inlier fraction, the residual and the observability reach
    ``loop_min_inliers``, ``loop_max_rms_mm`` and ``loop_min_observability``, and no other
    guess converges to a fit that also passes them but places the frame elsewhere: two such
    fits whose placements of the frame's points differ (median) by more than the
    registration's final correspondence gate (``min_distance_mm``) are two minima of a
    self-similar scene (a corridor with evenly spaced doors or columns, two identical
    rooms), and the fit alone cannot tell which one is the loop. (The false closures of the
    nav walks had another cause, the floor's returns: ``NavigationConfig.floor_mm``; once
    they were left out this rule refused none of the walks' closures.)
    """
    fits: list[PairRegistration] = []
    for g in guesses:
        r = register_pair(current, place, np.asarray(g, dtype=np.float64), config)
        if r.ok:
            fits.append(r)
    if not fits:
        return LoopVerdict(False, register_pair(current, place, np.zeros(3), config), "no fit")
    best = max(fits, key=lambda r: (r.inlier_fraction, -r.rms_mm))
    why = _refusal(best, config)
    if why is not None:
        return LoopVerdict(False, best, why)
    for r in fits:
        if r is best or _refusal(r, config) is not None:
            continue
        shift = _median_shift_mm(current.points, best.step, r.step)
        if shift > config.min_distance_mm:
            return LoopVerdict(False, best, f"ambiguous: two fits {shift:.0f} mm apart")
    return LoopVerdict(True, best, "ok")
