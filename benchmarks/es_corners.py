"""Does the thesis's ES turn at the corners? Its initial population, its objective (issue 14).

On the ``thesis`` profile (a frame after 0.12 m of travel or 17° of turn) the thesis's ES read
most corners short: 30–60° of a 90° corner lost ("Table 3.1 on six walks" in NOTES.md). Each
walk here is run six times with the thesis's ES (median fitness, NG-100 codebooks, the
null-motion hypothesis), changing one thing:

* ``σ0 = mutation σ`` — the initial population mutated from the null hypothesis with the
  generations' σ (10 mm, 0.5°): the setting before this benchmark;
* ``σ0 = half the capture step`` — with (60 mm, 8.5°), half the largest motion between two
  frames of these walks, cinav's default now (``EgomotionConfig.es_initial_sigma_mm``);
* ``blind frames skipped`` — the default, with frames of fewer than 1000 points (10 per
  codevector) degenerate: no codebook, the null step, the next frame registered onto the
  last codebook;
* ``floor returns dropped`` — the default, on clouds without their points below 30 mm: the
  thesis's 10 mm safe height (3.2.1) leaves the SR-3000's noisy floor returns in (the floor
  strip ~1 m ahead, the same wherever the robot is; in a blind frame they are nearly all
  that is left); 30 mm is where their excess over the walls' density ends (NOTES.md,
  "navigation"), not a value fitted here;
* ``started from the odometry's step`` — cinav's ``es+odometry`` row, not the thesis's: the
  initial population around the (calibrated, turn-erring) odometry's step;
* ``start at the true step`` — the initial population around the true step with the mutation
  σ: what is left is the objective's fault, not the search's.

Per row: the turn over each corner against the true one (``turn_error``), the per-step heading
error on the turn steps (true |Δθ| > 5°) split into steps between two well-seen frames and
steps into or out of a *blind* frame (fewer than 2000 filtered points: the far wall of the
11 m room beyond the camera's 7.5 m range), and table 3.1's mean and final errors beside
odometry's. Walks and codebooks are simulated once per walk and shared by the rows.

Run ``python benchmarks/es_corners.py [--quick] [--json PATH] [--seeds 0,1,2] [--workers N]``;
``--quick``: room 125 clockwise, seed 0, its first 120 frames (two corners).
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from _common import make_parser, print_table, write_json
from cinav.egomotion.evaluate import evaluate_planar_walk
from cinav.egomotion.overlap import corner_heading_errors
from cinav.egomotion.walks import CORNER_TOLERANCE_DEG, thesis_claims
from cinav.navigation.ekf import wrap_angle
from cinav.simulate.tof_walk import simulate_tof_travel

WALKS = (("125", "cw"), ("125", "ccw"), ("125", "zz"), ("126", "cw"), ("126", "ccw"), ("126", "zz"))
BLIND_POINTS = 2000
TURN_DEG = 5.0
#: label → (EgomotionConfig fields, start at the true step, floor height of the clouds in mm)
VARIANTS: dict[str, tuple[dict, bool, float | None]] = {
    "σ0 = mutation σ (before)": (
        {"es_initial_sigma_mm": 10.0, "es_initial_sigma_deg": 0.5},
        False,
        None,
    ),
    "σ0 = half the capture step (default)": ({}, False, None),
    "blind frames skipped (min_points 1000)": ({"min_points": 1000}, False, None),
    "floor returns to 30 mm dropped": ({}, False, 30.0),
    "cinav: started from the odometry's step (es+odometry)": ({"prior": "odometry"}, False, None),
    "start at the true step": (
        {"prior": "odometry", "es_initial_sigma_mm": 10.0, "es_initial_sigma_deg": 0.5},
        True,
        None,
    ),
}


def _walk(args: tuple[str, str, int, int | None]) -> dict:
    room, path, seed, frames = args
    w = simulate_tof_travel(room, path, seed, max_frames=frames, profile="thesis")
    true = np.asarray(w.true_poses)
    npts = np.array([len(c) for c in w.clouds_robot])
    blind = np.minimum(npts[:-1], npts[1:]) < BLIND_POINTS  # per step
    dr = np.diff(true[:, 2])
    turn = np.abs(dr) > TURN_DEG
    out: dict = {"walk": f"{room}{path}", "seed": seed, "frames": len(w), "rows": {}}
    t0 = time.perf_counter()
    # odometry's errors, once: every row's claims compare against the recorded odometry
    odo_row = evaluate_planar_walk(w.clouds_robot, true, w.odometry, ())["odometry"]
    out["odometry"] = {"mean_mm": odo_row["mean_error_m"] * 1000.0,
                       "final_mm": odo_row["final_error_m"] * 1000.0}  # fmt: skip
    for label, (fields, oracle, floor_mm) in VARIANTS.items():
        t1 = time.perf_counter()
        odo = true if oracle else w.odometry
        clouds = w.clouds_robot
        if floor_mm is not None:
            clouds = [c[c[:, 2] >= floor_mm] for c in clouds]
        es = evaluate_planar_walk(clouds, true, odo, ("es",), seed=seed, overrides=fields)["es"]
        poses = np.asarray(es["poses"])
        err = np.degrees(np.abs(wrap_angle(np.radians(np.diff(poses[:, 2]) - dr))))
        corners = corner_heading_errors(poses, true)
        claims = thesis_claims({"rows": {"odometry": odo_row, "es": es | {"corners": corners}}})
        out["rows"][label] = {
            "turn_errors_deg": [round(c["turn_error"], 1) for c in corners],
            "seen_turn_step_err_deg": err[turn & ~blind].tolist(),
            "blind_turn_step_err_deg": err[turn & blind].tolist(),
            "straight_step_err_deg": err[~turn].tolist(),
            "mean_mm": es["mean_error_m"] * 1000.0,
            "final_mm": es["final_error_m"] * 1000.0,
            **{k: bool(claims[k]) for k in ("mean_ok", "final_ok", "turns_ok")},
            "seconds": time.perf_counter() - t1,
        }
    print(f"  {out['walk']} seed {seed}: {time.perf_counter() - t0:.0f} s", file=sys.stderr,
          flush=True)  # fmt: skip
    return out


def _summary(walks: list[dict]) -> list[list]:
    table = []
    for label in VARIANTS:
        rows = [w["rows"][label] for w in walks]
        te = np.abs(np.concatenate([r["turn_errors_deg"] for r in rows]))
        seen = np.concatenate([r["seen_turn_step_err_deg"] for r in rows])
        blind = np.concatenate([r["blind_turn_step_err_deg"] for r in rows])
        straight = np.concatenate([r["straight_step_err_deg"] for r in rows])
        ok, mean_ok, final_ok = (sum(r[k] for r in rows) for k in ("turns_ok", "mean_ok",
                                                                    "final_ok"))  # fmt: skip
        table.append([
            label, f"{np.median(te):.1f}", f"{te.mean():.1f}",
            f"{(te <= CORNER_TOLERANCE_DEG).mean():.0%}", f"{ok}/{len(rows)}",
            f"{np.median(seen):.2f} ({len(seen)})", f"{np.median(blind):.1f} ({len(blind)})",
            f"{np.median(straight):.2f}", f"{np.mean([r['mean_mm'] for r in rows]):.0f}",
            f"{mean_ok}/{len(rows)}", f"{final_ok}/{len(rows)}",
        ])  # fmt: skip
    return table


def main(argv: list[str] | None = None) -> int:
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2", help="comma-separated walk seeds")
    parser.add_argument("--workers", type=int, default=2, help="processes")
    parser.add_argument("--rows", default=None, help="only the rows whose label has one of "
                        "these comma-separated words")  # fmt: skip
    args = parser.parse_args(argv)
    if args.rows:
        words = [w.strip() for w in args.rows.split(",") if w.strip()]
        for label in list(VARIANTS):
            if not any(w in label for w in words):
                del VARIANTS[label]
        if not VARIANTS:
            parser.error(f"--rows {args.rows!r} matches no row")
    t0 = time.perf_counter()
    if args.quick:
        jobs = [("125", "cw", args.seed, 120)]
    else:
        seeds = [int(s) for s in args.seeds.split(",")]
        jobs = [(r, p, s, None) for s in seeds for r, p in WALKS]
    if args.workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            walks = list(pool.map(_walk, jobs))
    else:
        walks = [_walk(j) for j in jobs]
    odo_mean = np.mean([w["odometry"]["mean_mm"] for w in walks])
    print_table(
        f"The thesis's ES at the corners: {len(walks)} walks (thesis profile)",
        ["row", "|turn err| med", "mean", "corners ≤10°", "walks all ≤10°", "seen turn step",
         "blind turn step", "straight step", "mean mm", "mean ≤1.5×odo", "final ≤odo"],
        _summary(walks),
        notes=[
            "turn err: the turn over a corner minus the true one (deg), over all corners",
            f"step columns: median per-step heading error (deg; count) on turn steps (true "
            f"|Δθ| > {TURN_DEG}°) between well-seen frames, into or out of a frame with < "
            f"{BLIND_POINTS} points, and on straight steps",
            f"mean mm: table 3.1's mean position error, averaged over the walks (odometry "
            f"{odo_mean:.0f})",
        ],
    )  # fmt: skip
    for w in walks:
        errs = "; ".join(f"{k.split(' (')[0]}: {w['rows'][k]['turn_errors_deg']}" for k in VARIANTS)
        print(f"{w['walk']} seed {w['seed']}: {errs}")
    result = {"quick": args.quick, "walks": walks, "seconds": time.perf_counter() - t0}
    if args.json:
        write_json(args.json, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
