"""Fit ``NavigationConfig.registration_scale`` on held-out nav walks (issue 18): the NEES's χ² mean.

The EKF's NEES on ``benchmarks/navigation.py``'s walks (seeds 0–2) was above the χ² band: the
registrations' covariances are too small. The registration's ``information_scale`` and model
error terms were set by the first version on those same walks, so they cannot tell whether the
filter is consistent. This script sets the one remaining number on *other* walks: every route
at seeds 10–12 (full spacing, 0.1163 m), registered once at scale 1, then filtered (EKF with
the odometry's bias states, no pose graph) with every registration covariance multiplied by
``c`` over a grid of scales. The fitted ``c`` makes the run-averaged NEES's mean over the
walks equal 3 (the χ² mean for x, y, θ), by interpolation in log c between the two grid
points around it. ``navigation.py`` then measures the result on seeds 0–2.

Run ``python benchmarks/nav_calibrate.py [--quick] [--json PATH]``; ``--quick``: seed 10, a
frame every 0.35 m.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np

from _common import print_table, standard_main
from cinav.navigation import NavigationConfig, consistency, nees, run_navigation
from cinav.navigation.evaluate import true_poses
from cinav.simulate.nav_walk import ROUTES, NavWalkConfig, simulate_nav_travel

HELD_OUT_SEEDS = (10, 11, 12)
SCALES = tuple(float(c) for c in 2.0 ** np.arange(-1.0, 6.01, 0.5))
TARGET = 3.0


def run(quick: bool, seed: int) -> dict:
    seeds = HELD_OUT_SEEDS[:1] if quick else HELD_OUT_SEEDS
    spacing = 0.35 if quick else 0.1163
    per_scale: dict[float, list[np.ndarray]] = {c: [] for c in SCALES}
    walks = []
    for route in ROUTES:
        for s in seeds:
            t0 = time.perf_counter()
            walk = simulate_nav_travel(3, route, s, config=NavWalkConfig(frame_spacing_m=spacing))
            cfg = NavigationConfig(slam=False, seed=s, registration_scale=1.0)
            base = run_navigation(walk, cfg)
            truth = true_poses(walk)
            means = []
            for c in SCALES:
                regs = [replace(r, covariance=r.covariance * c) for r in base.registrations]
                res = run_navigation(walk, cfg, registrations=regs)
                e = nees(truth, res.fused, res.fused_covariance)
                per_scale[c].append(e)
                means.append(float(np.nanmean(e)))
            walks.append({"route": route, "seed": s, "frames": len(walk), "mean_nees": means})
            print(f"  {route} s{s}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    mean = np.array([consistency(per_scale[c]).mean_nees for c in SCALES])
    lo, hi = consistency(per_scale[SCALES[0]]).band
    fitted = None
    for k in range(len(SCALES) - 1):
        a, b = mean[k], mean[k + 1]
        if (a - TARGET) * (b - TARGET) <= 0 and a != b:
            la, lb = np.log(SCALES[k]), np.log(SCALES[k + 1])
            t = (np.log(TARGET) - np.log(a)) / (np.log(b) - np.log(a))
            fitted = float(np.exp(la + t * (lb - la)))
            break
    rows = [[f"{c:.3g}", f"{m:.2f}"] + [f"{w['mean_nees'][i]:.1f}" for w in walks]
            for i, (c, m) in enumerate(zip(SCALES, mean, strict=True))]  # fmt: skip
    print_table(
        f"EKF NEES against the registration covariance's scale (held-out seeds {list(seeds)})",
        ["scale", "run-averaged", *[f"{w['route']} s{w['seed']}" for w in walks]],
        rows,
        notes=[f"band for the run-averaged NEES ({len(walks)} walks, 3 dof): [{lo:.2f}, {hi:.2f}]",
               f"fitted scale (run-averaged NEES = {TARGET}): "
               + ("none in the grid" if fitted is None else f"{fitted:.3g}")],
    )  # fmt: skip
    return {"quick": quick, "seeds": list(seeds), "spacing_m": spacing, "scales": list(SCALES),
            "mean_nees": mean.tolist(), "band": [lo, hi], "fitted_scale": fitted,
            "walks": walks}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    return standard_main(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())
