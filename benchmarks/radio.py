"""The radio experiment of appendix C.4.3 with several closed-loop episodes per cell (issue 16).

``cinav reproduce``'s hose chapter runs the table of copies (1, 2, 3, 5) × packet loss (0, 10,
30, 50 %) with corruption on, for the shared channel and the per-robot channels
(:func:`cinav.hose.radio_experiment.run_radio_experiment`), but only one closed-loop episode
per episode cell, so its success rates are 0 or 1. This script runs the same table with
``--episodes`` episodes (default 5) in the same cells as the chapter, and gives each success
rate with its Wilson 95 % interval. Episode ``k`` starts from the same seed in every cell, so
the cells differ by the radio only.

Run ``python benchmarks/radio.py [--quick] [--json PATH] [--seed N] [--episodes N]``;
``--quick``: 150 frames of traffic and 1 episode per cell.
"""

from __future__ import annotations

import math
import sys

from _common import make_parser, print_table, write_json
from cinav.hose.radio_experiment import RadioExperimentConfig, run_radio_experiment
from cinav.report.hose_chapter import RADIO_EPISODE_CELLS


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n``."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def main(argv: list[str] | None = None) -> int:
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5, help="episodes per episode cell")
    args = parser.parse_args(argv)
    n_ep = 1 if args.quick else args.episodes
    cfg = RadioExperimentConfig(frames=150 if args.quick else 600, episodes=n_ep)
    out = run_radio_experiment(
        cfg,
        seed=args.seed,
        episode_cells=RADIO_EPISODE_CELLS,
        progress=lambda line: print(f"  {line}", file=sys.stderr, flush=True),
    )
    table = []
    for r in out["rows"]:
        eps = r["episode_results"]
        k = sum(bool(e["success"]) for e in eps)
        lo, hi = wilson(k, len(eps))
        table.append([
            r["scheme"], r["copies"], f"{r['loss']:.0%}", f"{r['delivery_rate']:.3f}",
            r["duplicates"], r["wrong_robot"],
            f"{k}/{len(eps)} [{lo:.2f}, {hi:.2f}]" if eps else "—",
        ])  # fmt: skip
        r["episode_success_interval"] = [lo, hi]
    print_table(
        f"Radio (C.4.3): copies × packet loss, corruption {cfg.corruption:.0%}, "
        f"{cfg.frames} frames of traffic per cell, {n_ep} episode(s) per episode cell",
        ["scheme", "copies", "loss", "delivery", "duplicates executed", "wrong robot",
         "episodes reaching the goal [Wilson 95 %]"],
        table,
        notes=[f"{out['seconds']:.0f} s"],
    )  # fmt: skip
    if args.json:
        write_json(args.json, {"quick": args.quick, "episodes": n_ep, **out})
    return 0


if __name__ == "__main__":
    sys.exit(main())
