"""Table 3.1 on the six simulated walks and several seeds, and the thesis's claims for its ES.

Each walk (rooms 125 and 126; clockwise, counter-clockwise and zig-zag) is recorded with the
``thesis`` profile (a frame after 0.12 m of travel or 17° of turn; odometry calibrated on table
3.1's odometry row) and every row runs on it: odometry, the thesis's ES (median and mean
fitness), its four peers planar (Δx, Δy, Δθ, as the ES) and in full 3-D (as the thesis ran
them), and cinav's ``es-dense``. Errors in mm against the true path, unaligned, from the first
frame (table 3.1's definitions).

Per walk it checks the thesis's claims (:func:`cinav.egomotion.walks.thesis_claims`): ES mean
≤ 1.5 × odometry's, ES final ≤ odometry's, ES mean below every peer's (3-D rows), heading
error ≤ 10° after each corner; and counts how many walks meet each.

Run ``python benchmarks/table_3_1.py [--quick] [--json PATH] [--seeds 0,1,2] [--workers N]``.
``--quick``: room 125 clockwise, one seed, its first 30 frames (the first corner).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from _common import make_parser, print_table, write_json
from cinav.egomotion.walks import PEERS, WalkRun, evaluate_walks, merge_runs, thesis_claims

WALKS = (("125", "cw"), ("125", "ccw"), ("125", "zz"), ("126", "cw"), ("126", "ccw"), ("126", "zz"))
ROWS = ("es", "es-mean", *PEERS, *(f"{p}-3d" for p in PEERS), "es-dense")


def _runs(seeds: list[int], quick: bool) -> list[WalkRun]:
    walks = WALKS[:1] if quick else WALKS
    frames = 30 if quick else None
    runs = []
    for seed in seeds:
        for room, path in walks:
            # two runs per walk (2-D rows, 3-D rows), so that two workers share the work
            runs.append(WalkRun(room, path, seed, ROWS[:6] + ROWS[-1:], max_frames=frames))
            runs.append(WalkRun(room, path, seed, ROWS[6:10], max_frames=frames))
    return runs


def _fmt(v: object) -> object:
    return f"{v:.0f}" if isinstance(v, float) else v


def main(argv: list[str] | None = None) -> int:
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2", help="comma-separated walk seeds")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: cores)")
    args = parser.parse_args(argv)
    seeds = [args.seed] if args.quick else [int(s) for s in args.seeds.split(",")]
    t0 = time.perf_counter()
    merged = merge_runs(
        evaluate_walks(_runs(seeds, args.quick), workers=args.workers, keep_poses=False)
    )
    table = []
    claims = {}
    for key, res in merged.items():
        c = thesis_claims(res)
        claims[key] = c
        rows = res["rows"]
        line = {"walk": key, "frames": res["frames"]}
        for name in ("odometry", *ROWS):
            line[name] = 1000 * rows[name]["mean_error_m"]
        line["es final"] = 1000 * rows["es"]["final_error_m"]
        line["odo final"] = 1000 * rows["odometry"]["final_error_m"]
        line["worst corner"] = c["worst_corner_deg"]
        line["worst turn"] = c["worst_turn_deg"]
        line["claims"] = "".join(
            "✓" if c[k] else "✗" for k in ("mean_ok", "final_ok", "below_peers", "corners_ok")
        )
        table.append(line)
    headers = list(table[0]) if table else []
    print_table(
        "Table 3.1 per walk: mean error (mm)",
        headers,
        [[_fmt(v) for v in line.values()] for line in table],
        notes=[
            "claims: ES mean ≤ 1.5×odometry, final ≤ odometry, below every 3-D peer, "
            "heading ≤ 10° after each corner; worst turn: the largest error of the turn "
            "over one corner (beside the claims, not one of them)"
        ],
    )
    summary = {
        k: int(sum(bool(c[k]) for c in claims.values()))
        for k in ("mean_ok", "final_ok", "below_peers", "corners_ok", "turns_ok")
    }
    means = {
        name: float(np.mean([r["rows"][name]["mean_error_m"] for r in merged.values()]) * 1000)
        for name in ("odometry", *ROWS)
    }
    print(f"walks meeting each claim (of {len(claims)}): {summary}")
    print("mean over walks (mm): " + ", ".join(f"{k} {v:.0f}" for k, v in means.items()))
    print(f"{time.perf_counter() - t0:.0f} s")
    payload = {
        "seeds": seeds,
        "quick": args.quick,
        "rows": list(ROWS),
        "walks": {
            key: {
                "frames": res["frames"],
                "rows": {
                    name: {k: v for k, v in r.items() if k != "poses"}
                    for name, r in res["rows"].items()
                },
                "claims": claims[key],
            }
            for key, res in merged.items()
        },
        "claims_met": summary,
        "mean_over_walks_mm": means,
        "seconds": time.perf_counter() - t0,
    }
    if args.json:
        write_json(args.json, payload)
    return 0


if __name__ == "__main__":
    sys.exit(main())
