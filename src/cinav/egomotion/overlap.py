"""Overlap between consecutive ToF frames, and the per-step errors it explains (thesis 3.3).

The thesis names the ES's failure mode: "If the overlapping areas of the consecutive frames
cover less than 50% of the points in the set, the algorithm will be unable to achieve an
optimal solution" (3.3). :func:`frame_overlap` measures that share on simulated data, where
the true motion is known, and :func:`step_errors` the error of each estimated step, so that
the two can be set side by side (``cinav reproduce``, chapter 3).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from cinav._checks import as_real_array, check_real
from cinav.errors import InputError
from cinav.geometry import planar_to_matrix

__all__ = [
    "corner_heading_errors",
    "corner_spans",
    "frame_overlap",
    "step_errors",
    "true_steps",
]


def _relative(poses_mm_deg: np.ndarray) -> np.ndarray:
    """(n − 1, 3, 3) motions from frame k to k + 1, in frame k (x, y mm; homogeneous)."""
    T = planar_to_matrix(poses_mm_deg, degrees=True)
    return np.linalg.inv(T[:-1]) @ T[1:]


def true_steps(poses_mm_deg) -> np.ndarray:
    """(n − 1, 3) steps (Δx mm, Δy mm, Δθ degrees) of a planar path, each in the frame it
    starts from."""
    p = as_real_array("poses_mm_deg", poses_mm_deg, 2)
    if p.shape[1] != 3 or len(p) < 2:
        raise InputError(f"poses_mm_deg: expected (n ≥ 2, 3) poses, got shape {p.shape}")
    M = _relative(p)
    return np.column_stack([M[:, 0, 2], M[:, 1, 2], np.degrees(np.arctan2(M[:, 1, 0], M[:, 0, 0]))])


def step_errors(estimated, reference) -> tuple[np.ndarray, np.ndarray]:
    """Per-step errors of an estimated planar path against the reference (both (n, 3),
    x mm, y mm, θ degrees).

    Returns
    -------
    translation_mm : (n − 1,) the norm of the step's translation error
    heading_deg : (n − 1,) the step's heading error, in (−180, 180]
    """
    e = true_steps(estimated)
    r = true_steps(reference)
    if e.shape != r.shape:
        raise InputError(f"estimated and reference: {len(e) + 1} and {len(r) + 1} poses")
    dth = (e[:, 2] - r[:, 2] + 180.0) % 360.0 - 180.0
    return np.hypot(e[:, 0] - r[:, 0], e[:, 1] - r[:, 1]), dth


def frame_overlap(source, target, step_mm_deg, *, radius_mm: float = 50.0) -> float:
    """Share of ``target``'s points that ``source`` also saw, under the true motion.

    Parameters
    ----------
    source, target : (k, 3) robot-frame clouds in mm (consecutive frames, planar robot)
    step_mm_deg : (Δx mm, Δy mm, Δθ degrees) from the source frame to the target frame
        (:func:`true_steps`)
    radius_mm : a target point counts as seen when a source point lies within this distance
        once the target is moved into the source frame (the SR-3000's range noise is
        10–30 mm at these distances, table C.1; its pixels are ~8 mm apart at 2 m)

    Returns
    -------
    float in [0, 1]; 0 when either cloud is empty.
    """
    s = as_real_array("source", source, 2, allow_empty=True)
    t = as_real_array("target", target, 2, allow_empty=True)
    radius = check_real("radius_mm", radius_mm, high=1e4)
    if len(s) == 0 or len(t) == 0:
        return 0.0
    M = planar_to_matrix(np.asarray(step_mm_deg, dtype=float)[None], degrees=True)[0]
    moved = t.copy()
    moved[:, :2] = t[:, :2] @ M[:2, :2].T + M[:2, 2]
    d, _ = cKDTree(s).query(moved, k=1, distance_upper_bound=radius)
    return float(np.mean(np.isfinite(d)))


def corner_spans(reference, *, turn_deg: float = 5.0, min_turn_deg: float = 45.0) -> list:
    """The corners of a planar path: ``(first, last)`` step indices of each run of steps
    turning more than ``turn_deg`` (runs one step apart merged), whose total turn is at least
    ``min_turn_deg`` (the walks' 90° corners; not the wobble of a straight stretch)."""
    steps = true_steps(reference)
    turning = np.flatnonzero(np.abs(steps[:, 2]) > turn_deg)
    spans: list[tuple[int, int]] = []
    for k in turning:
        if spans and k - spans[-1][1] <= 2:
            spans[-1] = (spans[-1][0], int(k))
        else:
            spans.append((int(k), int(k)))
    return [(a, b) for a, b in spans if abs(steps[a : b + 1, 2].sum()) >= min_turn_deg]


def corner_heading_errors(
    estimated, reference, *, turn_deg: float = 5.0, settle: int = 2
) -> list[dict]:
    """Heading errors at the corners of the reference path (figure 3.8: does the ES turn?).

    Parameters
    ----------
    estimated, reference : (n, 3) planar paths, x mm, y mm, θ degrees
    turn_deg : a step turning more than this is part of a corner (:func:`corner_spans`)
    settle : the heading is read this many frames after a corner's last turning step

    Returns
    -------
    list of dict, one per corner: ``first``/``last`` (step indices), ``frame`` (where the
    heading is read), ``true_turn`` (degrees), ``turn_error`` (the estimated turn over the
    corner minus the true one) and ``heading_error`` (the estimate's heading minus the true
    one at ``frame``, in (−180, 180]: what figure 3.8 shows, the error of every earlier
    corner included).
    """
    est = as_real_array("estimated", estimated, 2)
    ref = as_real_array("reference", reference, 2)
    if est.shape != ref.shape or est.shape[1] != 3:
        raise InputError(f"estimated and reference: expected two (n, 3) paths, got "
                         f"{est.shape} and {ref.shape}")  # fmt: skip
    e_steps, r_steps = true_steps(est), true_steps(ref)
    out = []
    for a, b in corner_spans(ref, turn_deg=turn_deg):
        frame = min(b + 1 + settle, len(ref) - 1)
        wrap = (est[frame, 2] - ref[frame, 2] + 180.0) % 360.0 - 180.0
        out.append(
            {
                "first": a,
                "last": b,
                "frame": frame,
                "true_turn": float(r_steps[a : b + 1, 2].sum()),
                "turn_error": float(e_steps[a : b + 1, 2].sum() - r_steps[a : b + 1, 2].sum()),
                "heading_error": float(wrap),
            }
        )
    return out
