"""Navigation: ATE of odometry, egomotion, EKF, PF and SLAM on the same nav walks; NEES.

Issue 18's figures on simulated nav walks (floor 3; routes loop, figure8, out-and-back), all
methods on the same walks in the same run (:func:`cinav.navigation.evaluate.evaluate_walk`):
the fused path against the best of odometry and egomotion alone, SLAM against odometry, the
final error, the precision of the accepted loop closures (true when the verified relative
pose is within 0.3 m of the true one) and the filters' NEES against the χ² band. The filters
keep the odometry's per-walk biases as states (``odo_bias``), their prior the simulator's
documented σ; ``--white`` adds the EKF that reads them as per-step noise, for comparison.
``--quick``: one seed, a frame every 0.35 m (~1 min on 2 cores); the full run: seeds 0–2,
the thesis's 0.1163 m (~4 min on 2 cores). The registration covariance's scale is
fitted apart, on seeds 10–12 (``nav_calibrate.py``).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from _common import print_table, standard_main
from cinav.navigation import NavigationConfig, consistency
from cinav.navigation.evaluate import METHODS, evaluate_walk, true_poses
from cinav.simulate.nav_walk import ROUTES, NavWalkConfig, simulate_nav_travel


def run(quick: bool, seed: int, white: bool = False) -> dict:
    seeds = [seed] if quick else [seed, seed + 1, seed + 2]
    spacing = 0.35 if quick else 0.1163
    gap = 25 if quick else 60
    rows, out = [], []
    nees_runs: dict[str, list[np.ndarray]] = {"ekf": [], "pf": [], "slam": []}
    if white:
        nees_runs["ekf-white"] = []
    for route in ROUTES:
        for s in seeds:
            t0 = time.perf_counter()
            walk = simulate_nav_travel(3, route, s, config=NavWalkConfig(frame_spacing_m=spacing))
            m, _, _ = evaluate_walk(walk, NavigationConfig(loop_min_gap=gap, seed=s))
            for k, v in m.pop("nees").items():
                nees_runs[k].append(v)
            if white:
                from cinav.navigation import nees, run_navigation

                w = run_navigation(walk, NavigationConfig(odo_bias=False, slam=False, seed=s))
                e = nees(true_poses(walk), w.fused, w.fused_covariance)
                nees_runs["ekf-white"].append(e)
                m["ekf_white"] = {"ate_m": None, "mean_nees": float(np.nanmean(e))}
            m |= {"route": route, "seed": s, "seconds_total": time.perf_counter() - t0}
            out.append(m)
            a = m["ate_m"]
            rows.append(
                [f"{route} s{s}", m["frames"]]
                + [f"{a[k]:.3f}" for k in METHODS]
                + [f"{m['fused_over_best_single']:.2f}", f"{m['final_m']['slam']:.2f}",
                   f"{m['loops_true']}/{m['loops_accepted']}",
                   f"{m['mean_nees']['ekf']:.1f}"]
            )  # fmt: skip
    print_table(
        "ATE (m) on simulated nav walks, floor 3",
        ["walk", "frames", *METHODS, "EKF/best", "SLAM final", "loops ok", "NEES EKF"],
        rows,
    )
    cons = {k: consistency(v).as_dict() for k, v in nees_runs.items() if v}
    for k, c in cons.items():
        lo, hi = c["band"]
        print(
            f"NEES {k}: mean {c['mean_nees']:.1f}, median {c['median_nees']:.1f}, "
            f"band [{lo:.2f}, {hi:.2f}] (3 dof, {c['runs']} walks), "
            f"inside {c['inside_fraction']:.0%}"
        )
    acc = sum(m["loops_accepted"] for m in out)
    ok = sum(m["loops_true"] for m in out)
    ratios = [m["fused_over_best_single"] for m in out]
    ms = {k: float(np.mean([m["ms_per_frame"][k] for m in out])) for k in out[0]["ms_per_frame"]}
    print(f"accepted closures {ok}/{acc} true; EKF/best-single median {np.median(ratios):.2f}")
    print("ms per frame: " + ", ".join(f"{k} {v:.1f}" for k, v in ms.items()))
    online = ms["filter"] + ms["graph"]
    print(f"online cost (filter + iSAM2 graph update; recognition and registration apart): "
          f"{online:.1f} ms per frame (goal ≤ 10)")  # fmt: skip
    return {"quick": quick, "spacing_m": spacing, "walks": out, "nees": cons,
            "ms_per_frame": ms, "online_ms_per_frame": online,
            "closures": {"accepted": acc, "true": ok}}  # fmt: skip


def _main() -> int:
    if "--white" in sys.argv:
        sys.argv.remove("--white")
        return standard_main(__doc__, lambda quick, seed: run(quick, seed, white=True))
    return standard_main(__doc__, run)


if __name__ == "__main__":
    sys.exit(_main())
