"""Episode metrics of the hose-transport task, on the true floor state (thesis 4.2.1, eq. 4.2).

Pure functions on arrays and :class:`~cinav.hose.state.HoseState` records, and
:class:`EpisodeMetrics`, which takes the states of an episode one by one. The thesis's
"transportation conditions" (4.2.1) are what these measure: "Robots must be separated enough to
avoid that the hose forms loops" (self-crossings, the followers' curvatures) and "close enough to
avoid the hose tightening and causing dragging between robots" (attachment forces, strain).
"""

from __future__ import annotations

import numpy as np

from cinav.errors import InputError
from cinav.hose.state import HoseGeometry, HoseState

__all__ = [
    "EpisodeMetrics",
    "floor_curvature",
    "hose_self_crossings",
    "max_hose_strain",
    "min_robot_distance",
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


def hose_self_crossings(hose: np.ndarray) -> int:
    """Number of pairs of non-adjacent hose segments that intersect.

    Parameters
    ----------
    hose : array_like, shape (n, 2)
        The hose nodes in order; segment ``k`` joins nodes ``k`` and ``k + 1``.

    Returns
    -------
    int
        Pairs ``(j, k)`` with ``k >= j + 2`` whose closed segments intersect (a loop gives at least
        one).

    Examples
    --------
    >>> hose_self_crossings([[0, 0], [1, 0], [1, 1], [0.5, -1]])
    1
    """
    p = _points("hose", hose)[:, :2]
    a, b = p[:-1], p[1:]
    m = a.shape[0]
    if m < 3:
        return 0

    def orient(p1, p2, p3):
        return (p2[..., 0] - p1[..., 0]) * (p3[..., 1] - p1[..., 1]) - (p2[..., 1] - p1[..., 1]) * (
            p3[..., 0] - p1[..., 0]
        )

    ai, bi = a[:, None], b[:, None]
    aj, bj = a[None, :], b[None, :]
    d1 = orient(ai, bi, aj)
    d2 = orient(ai, bi, bj)
    d3 = orient(aj, bj, ai)
    d4 = orient(aj, bj, bi)
    scale = np.abs(p).max() + 1.0
    eps = 1e-12 * scale * scale
    proper = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps))) & (
        ((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps))
    )

    # touching or collinear overlap: an endpoint on the other segment
    def on_seg(p1, p2, q, d):
        within = (np.minimum(p1[..., 0], p2[..., 0]) - 1e-12 <= q[..., 0]) & (
            q[..., 0] <= np.maximum(p1[..., 0], p2[..., 0]) + 1e-12
        )
        within &= (np.minimum(p1[..., 1], p2[..., 1]) - 1e-12 <= q[..., 1]) & (
            q[..., 1] <= np.maximum(p1[..., 1], p2[..., 1]) + 1e-12
        )
        return (np.abs(d) <= eps) & within

    touch = on_seg(ai, bi, aj, d1) | on_seg(ai, bi, bj, d2) | on_seg(aj, bj, ai, d3)
    touch |= on_seg(aj, bj, bi, d4)
    hit = proper | touch
    j, k = np.triu_indices(m, k=2)
    return int(np.count_nonzero(hit[j, k]))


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
    The fraction in band counts ``band[0] < c < band[1]``, as in Algorithm 4.2 (iii).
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

    def update(self, state: HoseState) -> None:
        """Add one state."""
        c = floor_curvature(state)
        self._in_band += (c > self.band[0]) & (c < self.band[1])
        force = np.asarray(state.attachment_force, dtype=np.float64)
        self._force_sum += force
        self.peak_attachment_force = np.maximum(self.peak_attachment_force, force)
        self.max_strain = max(self.max_strain, max_hose_strain(state.hose, state.geometry))
        self.min_distance = min(self.min_distance, min_robot_distance(state.robots))
        crossings = hose_self_crossings(state.hose)
        self.max_self_crossings = max(self.max_self_crossings, crossings)
        self.states_with_crossings += int(crossings > 0)
        self.n_states += 1

    @property
    def fraction_in_band(self) -> np.ndarray:
        """Fraction of states with each follower's curvature in the band, shape (2,)."""
        return self._in_band / max(self.n_states, 1)

    @property
    def mean_attachment_force(self) -> np.ndarray:
        """Mean hose force (N) on each robot's bearing, shape (3,)."""
        return self._force_sum / max(self.n_states, 1)

    def summary(self) -> dict[str, object]:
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
