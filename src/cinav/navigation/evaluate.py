"""The figures of one navigation run against the walk's true poses (issue 18's measures, 3.4).

:func:`evaluate_walk` runs the EKF with the pose graph and, optionally, the particle filter on
one simulated nav walk and measures what the benchmark and the ``navigation`` chapter of
``cinav reproduce`` report: the ATE of odometry, egomotion, EKF, PF and SLAM, their final
errors, the accepted loop closures and how many of them are true (the verified relative pose
within ``true_within_m`` of the true one), and the filters' NEES per frame
(:mod:`cinav.navigation.consistency`). Pure: a walk in, a dict and the run's results out.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from cinav.navigation.config import NavigationConfig
from cinav.navigation.consistency import nees
from cinav.navigation.ekf import relative
from cinav.navigation.run import NavigationResult, run_navigation

__all__ = ["METHODS", "evaluate_walk", "true_poses"]

METHODS = ("odometry", "egomotion", "ekf", "pf", "slam")
"""The paths :func:`evaluate_walk` measures."""


def true_poses(walk) -> np.ndarray:
    """A walk's true poses (n, 3) mm, mm, deg → m, m, rad."""
    p = np.asarray(walk.true_poses, dtype=np.float64)
    return np.column_stack([p[:, 0] / 1e3, p[:, 1] / 1e3, np.radians(p[:, 2])])


def evaluate_walk(
    walk,
    config: NavigationConfig | None = None,
    *,
    particle_filter: bool = True,
    true_within_m: float = 0.3,
) -> tuple[dict, NavigationResult, NavigationResult | None]:
    """Run the EKF + SLAM (and the PF, without a graph) on ``walk``; measure against its truth.

    Returns the measures (JSON-ready; ``nees`` holds per-frame arrays, not JSON) and the two
    runs' results.
    """
    from cinav.egomotion.metrics import absolute_trajectory_error as ate

    cfg = config or NavigationConfig()
    truth = true_poses(walk)
    t0 = time.perf_counter()
    ekf = run_navigation(walk, replace(cfg, filter="ekf"))
    t1 = time.perf_counter()
    pf = None
    if particle_filter:
        # the PF on the EKF run's registrations (its first guesses were the EKF's odometry)
        pf = run_navigation(
            walk, replace(cfg, filter="pf", slam=False), registrations=ekf.registrations
        )
    paths = {"odometry": ekf.odometry, "egomotion": ekf.egomotion, "ekf": ekf.fused,
             "pf": None if pf is None else pf.fused, "slam": ekf.slam}  # fmt: skip
    have = {k: v for k, v in paths.items() if v is not None}
    a = {k: ate(v[:, :2], truth[:, :2]) for k, v in have.items()}
    final = {k: float(np.linalg.norm(v[-1, :2] - truth[-1, :2])) for k, v in have.items()}
    accepted = [lc for lc in ekf.loops if lc.accepted]
    true_acc = sum(
        bool(
            np.linalg.norm(lc.relative[:2] - relative(truth[lc.place_frame], truth[lc.frame])[:2])
            < true_within_m
        )
        for lc in accepted
    )
    n = len(walk)
    e = {"ekf": nees(truth, ekf.fused, ekf.fused_covariance)}
    if pf is not None:
        e["pf"] = nees(truth, pf.fused, pf.fused_covariance)
    if ekf.slam is not None and ekf.slam_covariance is not None:
        e["slam"] = nees(truth, ekf.slam, ekf.slam_covariance)
    best_single = min(a["odometry"], a["egomotion"])
    out = {
        "frames": n,
        "ate_m": a,
        "final_m": final,
        "fused_over_best_single": a["ekf"] / best_single if best_single > 0 else None,
        "slam_over_odometry": (a["slam"] / a["odometry"]) if "slam" in a else None,
        "loops_verified": len(ekf.loops),
        "loops_accepted": len(accepted),
        "loops_true": int(true_acc),
        "precision": (true_acc / len(accepted)) if accepted else None,
        "mean_nees": {k: float(np.nanmean(v)) for k, v in e.items()},
        "nees": e,
        "ms_per_frame": {k: 1e3 * v / n for k, v in ekf.seconds.items()},
        "seconds": {"ekf_slam": t1 - t0, "pf": time.perf_counter() - t1},
    }
    return out, ekf, pf
