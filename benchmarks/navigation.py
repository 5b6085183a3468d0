"""Navigation: ATE of odometry, egomotion alone, EKF, PF and SLAM on the same nav walks; NEES.

Issue 18's figures on simulated nav walks (floor 3; routes loop, figure8, out-and-back), all
methods on the same walks in the same run: the fused path against the best of odometry and
egomotion alone, SLAM against odometry, the final error, the precision of the accepted loop
closures (true when the verified relative pose is within 0.3 m of the true one) and the
filters' NEES against the χ² band. ``--quick``: one seed, a frame every 0.35 m (< 1 min on
2 cores); the full run: seeds 0–2, the thesis's 0.1163 m.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from _common import print_table, standard_main
from cinav.egomotion.metrics import absolute_trajectory_error as ate
from cinav.navigation import NavigationConfig, consistency, nees, relative, run_navigation
from cinav.simulate.nav_walk import ROUTES, NavWalkConfig, simulate_nav_travel


def _truth(t):
    p = t.true_poses
    return np.column_stack([p[:, 0] / 1e3, p[:, 1] / 1e3, np.radians(p[:, 2])])


def run(quick: bool, seed: int) -> dict:
    seeds = [seed] if quick else [seed, seed + 1, seed + 2]
    spacing = 0.35 if quick else 0.1163
    gap = 25 if quick else 60
    rows, out, nees_runs = [], [], {"ekf": [], "pf": []}
    for route in ROUTES:
        for s in seeds:
            t0 = time.perf_counter()
            walk = simulate_nav_travel(3, route, s, config=NavWalkConfig(frame_spacing_m=spacing))
            truth = _truth(walk)
            ekf = run_navigation(walk, NavigationConfig(loop_min_gap=gap, seed=s))
            pf = run_navigation(walk, NavigationConfig(filter="pf", slam=False, seed=s))
            paths = {"odometry": ekf.odometry, "egomotion": ekf.egomotion, "ekf": ekf.fused,
                     "pf": pf.fused, "slam": ekf.slam}  # fmt: skip
            a = {k: ate(v[:, :2], truth[:, :2]) for k, v in paths.items() if v is not None}
            final = {k: float(np.linalg.norm(v[-1, :2] - truth[-1, :2])) for k, v in paths.items()}
            acc = [lc for lc in ekf.loops if lc.accepted]
            true_acc = sum(
                np.linalg.norm(
                    lc.relative[:2] - relative(truth[lc.place_frame], truth[lc.frame])[:2]
                )
                < 0.3
                for lc in acc
            )
            nees_runs["ekf"].append(nees(truth, ekf.fused, ekf.fused_covariance))
            nees_runs["pf"].append(nees(truth, pf.fused, pf.fused_covariance))
            per_frame = (ekf.seconds["filter"] + ekf.seconds["graph"]) / len(walk)
            out.append({"route": route, "seed": s, "frames": len(walk), "ate_m": a,
                        "final_m": final, "loops_accepted": len(acc), "loops_true": int(true_acc),
                        "loops_verified": len(ekf.loops), "seconds_per_frame": per_frame,
                        "seconds": time.perf_counter() - t0})  # fmt: skip
            rows.append([f"{route} s{s}", len(walk)] + [f"{a[k]:.3f}" for k in paths]
                        + [f"{final['slam']:.2f}", f"{true_acc}/{len(acc)}"])  # fmt: skip
    print_table(
        "ATE (m) on simulated nav walks, floor 3",
        ["walk", "frames", "odometry", "egomotion", "EKF", "PF", "SLAM", "SLAM final", "loops ok"],
        rows,
    )
    cons = {k: consistency(v).as_dict() for k, v in nees_runs.items()}
    for k, c in cons.items():
        lo, hi = c["band"]
        print(
            f"NEES {k}: mean {c['mean_nees']:.1f}, median {c['median_nees']:.1f}, "
            f"band [{lo:.2f}, {hi:.2f}], inside {c['inside_fraction']:.0%}"
        )
    return {"quick": quick, "spacing_m": spacing, "walks": out, "nees": cons}


if __name__ == "__main__":
    sys.exit(standard_main(__doc__, run))
