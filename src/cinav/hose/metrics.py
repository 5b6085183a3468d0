"""Episode metrics of the hose-transport task, on the true floor state (thesis 4.2.1, eq. 4.2).

Pure functions on arrays and :class:`~cinav.hose.state.HoseState` records, and
:class:`EpisodeMetrics`, which takes the states of an episode one by one. The thesis's
"transportation conditions" (4.2.1) are what these measure: "Robots must be separated enough to
avoid that the hose forms loops" (self-crossings, the followers' curvatures) and "close enough to
avoid the hose tightening and causing dragging between robots" (attachment forces, strain).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cinav.errors import InputError
from cinav.hose.state import HoseGeometry, HoseState

__all__ = [
    "KINK_SEGMENTS",
    "EpisodeMetrics",
    "classify_crossings",
    "floor_curvature",
    "hose_self_crossings",
    "max_hose_strain",
    "min_robot_distance",
    "self_crossing_pairs",
]


def _points(name: str, value: object, min_rows: int = 2) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a numeric array of shape (n, 2)") from None
    if arr.ndim != 2 or arr.shape[1] < 2 or arr.shape[0] < min_rows:
        raise InputError(
            f"{name}: expected an array of shape (n >= {min_rows}, 2), got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        raise InputError(f"{name}: expected finite values, got NaN or infinity")
    return arr


def self_crossing_pairs(hose: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of non-adjacent hose segments that share a point: the hose crossing itself.

    Parameters
    ----------
    hose : array_like, shape (n, 2)
        The hose nodes in order; segment ``k`` joins nodes ``k`` and ``k + 1``.

    Returns
    -------
    list of (int, int)
        Pairs ``(j, k)``, ``k >= j + 2``, in increasing order, whose closed segments have a point
        in common: a proper crossing, an end point lying on the other segment (touching), or
        collinear segments that overlap or meet end to end. Collinear segments with a gap between
        them do not count, nor do adjacent segments, which always share their joint.

    Notes
    -----
    The thesis's transport condition "Robots must be separated enough to avoid that the hose
    forms loops" (4.2.1) is what this measures. Orientation tests on all pairs at once
    (broadcast, ``(n - 1)²`` pairs); orientations within ``1e-12 · scale²`` of zero count as
    collinear, and a collinear end point counts only when it lies within the other segment's
    bounding box.

    Examples
    --------
    >>> self_crossing_pairs([[0, 0], [1, 0], [1, 1], [0.5, -1]])
    [(0, 2)]
    >>> self_crossing_pairs([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [4, 1], [3.5, -1]])
    [(3, 5)]
    """
    p = _points("hose", hose)[:, :2]
    a, b = p[:-1], p[1:]
    m = a.shape[0]
    if m < 3:
        return []
    ai, bi = a[:, None], b[:, None]
    aj, bj = a[None, :], b[None, :]
    d1 = _orient(ai, bi, aj)
    d2 = _orient(ai, bi, bj)
    d3 = _orient(aj, bj, ai)
    d4 = _orient(aj, bj, bi)
    scale = np.abs(p).max() + 1.0
    eps = 1e-12 * scale * scale
    proper = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps))) & (
        ((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps))
    )
    touch = _on_segment(ai, bi, aj, d1, eps) | _on_segment(ai, bi, bj, d2, eps)
    touch |= _on_segment(aj, bj, ai, d3, eps) | _on_segment(aj, bj, bi, d4, eps)
    hit = np.triu(proper | touch, k=2)
    return [(int(j), int(k)) for j, k in zip(*np.nonzero(hit), strict=True)]


def _orient(p1: np.ndarray, p2: np.ndarray, p3: np.ndarray) -> np.ndarray:
    """Twice the signed area of the triangles ``p1 p2 p3`` (> 0: counter-clockwise)."""
    return (p2[..., 0] - p1[..., 0]) * (p3[..., 1] - p1[..., 1]) - (p2[..., 1] - p1[..., 1]) * (
        p3[..., 0] - p1[..., 0]
    )


def _on_segment(
    p1: np.ndarray, p2: np.ndarray, q: np.ndarray, d: np.ndarray, eps: float
) -> np.ndarray:
    """Whether ``q`` lies on the closed segment ``p1 p2``, given ``d = orient(p1, p2, q)``."""
    within = (np.minimum(p1[..., 0], p2[..., 0]) - 1e-12 <= q[..., 0]) & (
        q[..., 0] <= np.maximum(p1[..., 0], p2[..., 0]) + 1e-12
    )
    within &= (np.minimum(p1[..., 1], p2[..., 1]) - 1e-12 <= q[..., 1]) & (
        q[..., 1] <= np.maximum(p1[..., 1], p2[..., 1]) + 1e-12
    )
    return (np.abs(d) <= eps) & within


def hose_self_crossings(hose: np.ndarray) -> int:
    """Number of pairs of non-adjacent hose segments that intersect (:func:`self_crossing_pairs`).

    Examples
    --------
    >>> hose_self_crossings([[0, 0], [1, 0], [1, 1], [0.5, -1]])
    1
    """
    return len(self_crossing_pairs(hose))


#: A crossing whose two segments both lie within this many segments of one robot's node is a
#: fold at that robot's bearing (:func:`classify_crossings`).
KINK_SEGMENTS = 3


def classify_crossings(
    state: HoseState, pairs: list[tuple[int, int]] | None = None
) -> tuple[bool, bool]:
    """Whether the hose crosses itself only in folds at bearings, and whether on the open floor.

    Parameters
    ----------
    state : HoseState
    pairs : list of (int, int), optional
        :func:`self_crossing_pairs` of ``state.hose`` when already computed.

    Returns
    -------
    (bool, bool)
        ``(all crossings are bearing folds, some crossing lies on the open floor)``;
        ``(False, False)`` without a crossing.

    Notes
    -----
    A crossing ``(j, k)`` is a *bearing fold* when both segments lie within
    :data:`KINK_SEGMENTS` segments of the same robot's node (the hose folding under a robot,
    which the free-rotating bearing allows), *under a robot* when the crossing point lies inside
    a robot's footprint (the hose passing under the body), and *on the floor* otherwise: a loop
    of the kind 4.2.1's transport conditions rule out.
    """
    hose = np.asarray(state.hose, dtype=float)
    if pairs is None:
        pairs = self_crossing_pairs(hose)
    if not pairs:
        return False, False
    geom = state.geometry
    nodes = geom.attach_nodes

    def near(seg: int, node: int) -> bool:
        return node - KINK_SEGMENTS <= seg < node + KINK_SEGMENTS

    folds = [any(near(j, n) and near(k, n) for n in nodes) for j, k in pairs]
    robots = np.asarray(state.robots, dtype=float)
    c, s = np.cos(robots[:, 2]), np.sin(robots[:, 2])
    on_floor = False
    for (j, k), fold in zip(pairs, folds, strict=True):
        if fold:
            continue
        p = _intersection(hose[j], hose[j + 1], hose[k], hose[k + 1])
        rel = p - robots[:, :2]
        fwd = rel[:, 0] * c + rel[:, 1] * s
        lat = rel[:, 1] * c - rel[:, 0] * s
        under = (np.abs(fwd) <= geom.robot_length_m / 2) & (np.abs(lat) <= geom.robot_width_m / 2)
        if not under.any():
            on_floor = True
            break
    return all(folds), on_floor


def _intersection(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """A point common to the closed segments p1-p2 and q1-q2 (known to meet)."""
    r, d = p2 - p1, q2 - q1
    den = r[0] * d[1] - r[1] * d[0]
    if abs(den) < 1e-15:  # collinear overlap: an end point of one inside the other
        return _collinear_common_point(p1, p2, q1, q2)
    t = ((q1[0] - p1[0]) * d[1] - (q1[1] - p1[1]) * d[0]) / den
    return p1 + min(max(t, 0.0), 1.0) * r


def _collinear_common_point(
    p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray
) -> np.ndarray:
    """An end point of one of two collinear segments that lies within the other."""
    if np.allclose(p1, p2):
        return 0.5 * (p1 + p2)
    if np.allclose(q1, q2):
        return 0.5 * (q1 + q2)
    for point, (u, v) in ((q1, (p1, p2)), (q2, (p1, p2)), (p1, (q1, q2)), (p2, (q1, q2))):
        w = v - u
        s = float((point - u) @ w) / float(w @ w)
        if -1e-12 <= s <= 1.0 + 1e-12:
            return np.array(point, dtype=float)
    return np.array(q1, dtype=float)


def max_hose_strain(hose: np.ndarray, geometry: HoseGeometry | None = None) -> float:
    """Largest relative segment stretch ``|len_k / l - 1|`` of the hose (dimensionless).

    ``l`` is ``geometry.segment_length_m`` (default geometry: 2 m / 40 segments).
    """
    geom = HoseGeometry() if geometry is None else geometry
    p = _points("hose", hose)[:, :2]
    if p.shape[0] != geom.n_nodes:
        raise InputError(f"hose: expected {geom.n_nodes} nodes for this geometry, got {p.shape[0]}")
    seg = np.hypot(*np.diff(p, axis=0).T)
    return float(np.abs(seg / geom.segment_length_m - 1.0).max())


def min_robot_distance(robots: np.ndarray) -> float:
    """Smallest distance (m) between two robot centres; ``robots`` is (n, 2) or (n, 3)."""
    p = _points("robots", robots)[:, :2]
    d = np.hypot(*(p[:, None] - p[None, :]).transpose(2, 0, 1))
    iu = np.triu_indices(p.shape[0], k=1)
    return float(d[iu].min())


def floor_curvature(state: HoseState) -> np.ndarray:
    """Curvatures ``c_1, c_2`` (eq. 4.2) of the two hose segments, on the true floor positions.

    Returns
    -------
    ndarray, shape (2,)
        For segment ``S_i`` (i = 1, 2; robots ``i-1`` and ``i``): the largest distance of the hose
        nodes between the two attachment nodes from the line through the two robots' centres,
        over the robots' distance; ``inf`` where the two robots coincide.

    Notes
    -----
    Eq. 4.2: ``c = d_h / d_r`` with ``d_h = max_j ||s_j - L(p_1, p_2)||``, ``d_r = ||p_1 - p_2||``.
    The thesis evaluates it on skeleton pixels; here the hose nodes stand for them, so a hose with
    ``n_nodes = 41`` gives ``d_h`` within ``l^2 / (8 R)`` of the continuous value (``R`` the bend
    radius, ``l`` = 5 cm): under 1 mm for bends of radius >= 0.3 m.
    """
    geom = state.geometry
    hose = _points("state.hose", state.hose)[:, :2]
    robots = _points("state.robots", state.robots)
    nodes = geom.attach_nodes
    out = np.empty(2)
    for i in (1, 2):
        p1, p2 = robots[i - 1, :2], robots[i, :2]
        pts = hose[nodes[i - 1] : nodes[i] + 1]
        d = p2 - p1
        dr = float(np.hypot(*d))
        if dr == 0.0:
            out[i - 1] = np.inf
            continue
        rel = pts - p1
        dh = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max() / dr
        out[i - 1] = dh / dr
    return out


class EpisodeMetrics:
    """Accumulates an episode's true-state metrics from its states, taken one by one.

    Parameters
    ----------
    band : (float, float)
        The curvature band of Algorithm 4.2's *cruise* rule (0.15, 0.30).

    Notes
    -----
    Every state counts equally, so feed states at a fixed interval (e.g. every camera frame).
    The fraction in band counts ``band[0] < c < band[1]``, as in Algorithm 4.2 (iii). States
    with a self-crossing (:func:`self_crossing_pairs`) are counted, and split by
    :func:`classify_crossings` into those with bearing folds only
    (``states_with_only_bearing_folds``) and those with a crossing on the open floor
    (``states_with_floor_crossings``).
    """

    def __init__(self, band: tuple[float, float] = (0.15, 0.30)) -> None:
        lo, hi = float(band[0]), float(band[1])
        if not 0 <= lo < hi:
            raise InputError(f"band: expected 0 <= low < high, got {band!r}")
        self.band = (lo, hi)
        self.n_states = 0
        self._in_band = np.zeros(2)
        self._force_sum = np.zeros(3)
        self.peak_attachment_force = np.zeros(3)
        self.max_strain = 0.0
        self.min_distance = np.inf
        self.max_self_crossings = 0
        self.states_with_crossings = 0
        self.states_with_only_bearing_folds = 0
        self.states_with_floor_crossings = 0

    def update(self, state: HoseState) -> None:
        """Add one state."""
        c = floor_curvature(state)
        self._in_band += (c > self.band[0]) & (c < self.band[1])
        force = np.asarray(state.attachment_force, dtype=np.float64)
        self._force_sum += force
        self.peak_attachment_force = np.maximum(self.peak_attachment_force, force)
        self.max_strain = max(self.max_strain, max_hose_strain(state.hose, state.geometry))
        self.min_distance = min(self.min_distance, min_robot_distance(state.robots))
        pairs = self_crossing_pairs(state.hose)
        self.max_self_crossings = max(self.max_self_crossings, len(pairs))
        if pairs:
            folds_only, on_floor = classify_crossings(state, pairs)
            self.states_with_crossings += 1
            self.states_with_only_bearing_folds += int(folds_only)
            self.states_with_floor_crossings += int(on_floor)
        self.n_states += 1

    @property
    def fraction_in_band(self) -> np.ndarray:
        """Fraction of states with each follower's curvature in the band, shape (2,)."""
        return self._in_band / max(self.n_states, 1)

    @property
    def mean_attachment_force(self) -> np.ndarray:
        """Mean hose force (N) on each robot's bearing, shape (3,)."""
        return self._force_sum / max(self.n_states, 1)

    def summary(self) -> dict[str, Any]:
        """The metrics as plain Python numbers and lists (JSON-ready)."""
        return {
            "n_states": self.n_states,
            "fraction_in_band": self.fraction_in_band.tolist(),
            "peak_attachment_force_n": self.peak_attachment_force.tolist(),
            "mean_attachment_force_n": self.mean_attachment_force.tolist(),
            "max_hose_strain": self.max_strain,
            "min_robot_distance_m": float(self.min_distance),
            "max_self_crossings": self.max_self_crossings,
            "states_with_crossings": self.states_with_crossings,
        }
