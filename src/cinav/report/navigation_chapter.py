"""``cinav reproduce`` chapter: odometry + egomotion fusion and SLAM (the thesis's 3.4, joined).

The thesis ends chapter 3 asking for "the fusion of the egomotion estimation with the odometry
information in a Kalman filter" (3.4), and its robot recorded odometry, ToF frames and optical
images together (C.4.2). It gives no figures for that system; this chapter reports ours on
simulated nav walks (:mod:`cinav.simulate.nav_walk`, floor 3): the ATE of odometry alone,
egomotion alone (frame-to-frame point-to-plane, odometry as the first guess and where a
direction is unobservable), the EKF and the particle filter (both with the odometry's per-walk
biases as states) and the SLAM pose graph with place-recognition loop closures; the filters'
NEES against the χ² band; the precision of the accepted closures; the map on the plan.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cinav.report.chapter import ChapterResult
from cinav.report.markdown import table

__all__ = ["run_navigation_chapter"]

_NAMES = {"odometry": "odometry", "egomotion": "egomotion", "ekf": "EKF", "pf": "PF",
          "slam": "SLAM"}  # fmt: skip


def run_navigation_chapter(
    *, seed: int = 0, quick: bool = False, data_dir: Path | None = None
) -> ChapterResult:
    """Run the navigation chapter; see the module docstring.

    ``quick``: one lap of the laboratory, a frame every 0.5 m (~30 frames); full: the three
    routes (loop, figure8, out-and-back), a frame every 0.35 m. ``data_dir`` is not used:
    the joint walks are simulated.
    """
    from cinav.navigation import NavigationConfig, consistency
    from cinav.navigation.evaluate import METHODS, evaluate_walk, true_poses
    from cinav.simulate.nav_walk import ROUTES, NavWalkConfig, simulate_nav_travel
    from cinav.viz.navigation import plan_png

    t0 = time.perf_counter()
    if quick:
        walks = [("loop", NavWalkConfig(frame_spacing_m=0.5, laps=1))]
        cfg = NavigationConfig(loop_min_gap=15, loop_every=1, loop_min_inliers=0.55, seed=seed)
    else:
        walks = [(r, NavWalkConfig(frame_spacing_m=0.35)) for r in ROUTES]
        cfg = NavigationConfig(loop_min_gap=25, seed=seed)
    rows: list[dict] = []
    per_walk: list[dict] = []
    figures: dict[str, bytes] = {}
    nees_runs: dict[str, list[np.ndarray]] = {}
    for route, wcfg in walks:
        walk = simulate_nav_travel(3, route, seed, config=wcfg)
        m, ekf, _ = evaluate_walk(walk, cfg, particle_filter=True)
        for k, v in m.pop("nees").items():
            nees_runs.setdefault(k, []).append(v)
        per_walk.append({"route": route, **m})
        a = m["ate_m"]
        rows.append(
            {"walk": f"{route} s{seed}", "frames": m["frames"]}
            | {k: a.get(k) for k in METHODS}
            | {"ratio": m["fused_over_best_single"], "final": m["final_m"].get("slam"),
               "loops": f"{m['loops_true']}/{m['loops_accepted']}",
               "nees": m["mean_nees"]["ekf"]}
        )  # fmt: skip
        if not figures:
            paths = {"odometry": ekf.odometry, "egomotion": ekf.egomotion, "fused": ekf.fused,
                     "reference": true_poses(walk)}  # fmt: skip
            if ekf.slam is not None:
                paths["slam"] = ekf.slam
            figures[f"map_{route}.png"] = plan_png(ekf, paths, walk.world_poses[0])
    cons = {k: consistency(v).as_dict() for k, v in nees_runs.items()}
    cons_rows = [
        {"filter": _NAMES.get(k, k), "mean": c["mean_nees"], "median": c["median_nees"],
         "band": f"[{c['band'][0]:.2f}, {c['band'][1]:.2f}]", "inside": c["inside_fraction"],
         "runs": c["runs"]}
        for k, c in cons.items()
    ]  # fmt: skip
    acc = sum(w["loops_accepted"] for w in per_walk)
    ok = sum(w["loops_true"] for w in per_walk)
    cols = [("walk", "walk"), ("frames", "frames")] + [(k, _NAMES[k]) for k in METHODS]
    cols += [("ratio", "EKF / best single"), ("final", "SLAM final (m)"),
             ("loops", "closures true/accepted"), ("nees", "EKF NEES")]  # fmt: skip
    fig = next(iter(figures))
    md = "\n\n".join(
        [
            "### ATE (m) on simulated nav walks (floor 3)",
            "The thesis gives no figures for the fused system (3.4 asks for it); issue 18's "
            "targets: fused ≤ 0.5 × the best of odometry and egomotion, SLAM ≤ 0.25 × odometry, "
            "no false closure accepted.",
            table(rows, cols),
            f"Accepted loop closures: {ok} of {acc} true"
            + (f" (precision {ok / acc:.0%})." if acc else "."),
            "### NEES of the filters (3 dof) against the 95 % χ² band of the run average",
            table(
                cons_rows,
                [
                    ("filter", "filter"),
                    ("mean", "mean NEES"),
                    ("median", "median"),
                    ("band", "χ² band"),
                    ("inside", "frames inside"),
                    ("runs", "walks"),
                ],
            ),
            f"![map]({fig})",
        ]
    )
    return ChapterResult(
        name="navigation",
        title="Navigation: odometry + egomotion fusion and SLAM (3.4's future work)",
        results={
            "walks": per_walk,
            "nees": cons,
            "closures": {"accepted": acc, "true": ok},
            "seconds": time.perf_counter() - t0,
        },
        summary_md=md,
        config={
            "seed": seed,
            "quick": quick,
            "walks": [r for r, _ in walks],
            "navigation": cfg.to_dict(),
            "nav_walk": [w.to_dict() for _, w in walks],
        },
        figures=figures,
        data_note="Simulated joint walks (ToF, optical, odometry) on the thesis's floor 3; "
        "the thesis recorded no such walk with ground truth.",
    )
