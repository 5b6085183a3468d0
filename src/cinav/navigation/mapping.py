"""The metric-topological map: places with view, pose and covariance, and the edges between.

Chapter 2's topological map stores a view every 60 cm (2.3) and knows only which view comes
after which; the pose graph of :mod:`cinav.navigation.slam` adds where each place is and how
sure the map is of it. :func:`navigation_map` writes both into the versioned place-map format
of :mod:`cinav.places.map_file` (``cinav-place-map`` v1, method ``pixels``): each place's
feature vector, view, SLAM pose and marginal covariance; edges between consecutive places
(``step``) and from verified loop closures (``loop``), each with the relative pose.
"""

from __future__ import annotations

import numpy as np

from cinav.errors import InputError
from cinav.navigation.ekf import relative
from cinav.navigation.loop_closure import PlaceRecogniser
from cinav.navigation.run import NavigationResult

__all__ = ["navigation_map"]


def navigation_map(result: NavigationResult, *, source: str = ""):
    """The run's places as a :class:`~cinav.places.map_file.PlaceMap` (poses from SLAM, else
    from the filter)."""
    from cinav.places.map_file import PlaceMap

    frames = result.place_frames
    if len(frames) == 0:
        raise InputError("navigation_map: the run stored no place")
    poses = result.slam if result.slam is not None else result.fused
    covs = result.slam_covariance if result.slam_covariance is not None else result.fused_covariance
    rec = PlaceRecogniser(result.config.recogniser)
    feats = np.stack([rec.features(v) for v in result.place_images])
    views = np.stack([np.asarray(v, dtype=np.uint8) for v in result.place_images])
    edges, epose, ecov = [], [], []
    for a in range(len(frames) - 1):
        edges.append((a, a + 1))
        epose.append(relative(poses[frames[a]], poses[frames[a + 1]]))
        ecov.append(_chain_covariance(result, int(frames[a]), int(frames[a + 1])))
    for lc in result.loops:
        if not lc.accepted:
            continue
        a = int(np.searchsorted(frames, lc.place_frame))
        b = int(np.argmin(np.abs(frames - lc.frame)))
        if a < len(frames) and frames[a] == lc.place_frame and a != b:
            edges.append((a, b))
            epose.append(relative(poses[frames[a]], poses[frames[b]]))
            ecov.append(np.diag([0.02**2, 0.02**2, np.radians(1.0) ** 2]))
    params = {
        "size": [157, 61],
        "features": result.config.recogniser,
        "normalised": "zero mean, unit norm (cinav.navigation.loop_closure.PlaceRecogniser)",
        "edge_kinds": ["step"] * (len(frames) - 1) + ["loop"] * (len(edges) - len(frames) + 1),
        "navigation_config": result.config.to_dict(),
    }
    return PlaceMap(
        method="pixels", params=params, frame_index=frames, arrays={"features": feats},
        pose=poses[frames].copy(), pose_covariance=covs[frames].copy(),
        edges=np.array(edges, dtype=np.int64).reshape(-1, 2),
        edge_pose=np.array(epose, dtype=np.float64).reshape(-1, 3),
        edge_covariance=np.array(ecov, dtype=np.float64).reshape(-1, 3, 3),
        views=views, source=source or "cinav navigate",
    )  # fmt: skip


def _chain_covariance(result: NavigationResult, a: int, b: int) -> np.ndarray:
    """Sum of the fused step covariances from frame ``a`` to ``b`` (small-angle chain)."""
    cov = np.zeros((3, 3))
    for _i, j, _z, S, kind in result.edges:
        if kind == "step" and a < j <= b:
            cov += S
    if not cov.any():
        cov = np.diag([1e-6, 1e-6, 1e-8])
    return cov
