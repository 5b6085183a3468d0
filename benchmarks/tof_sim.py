"""Benchmark of the ToF walk simulator (thesis appendix E): simulated SR-3000 frames per second.

Each frame: camera pose, ray casting of 176 × 144 rays in room 125, the sensor model and the
reliability/floor filter. The numba caster and its numpy twin are measured in the same run.
Goal: ≥ 100 frames/s with numba. Run ``python benchmarks/tof_sim.py [--quick] [--json PATH]``.
"""

from __future__ import annotations

from _common import machine_info, make_parser, print_table, time_call, write_json
from cinav.simulate.rooms import HAVE_NUMBA
from cinav.simulate.tof_walk import ToFWalkConfig, simulate_tof_travel

GOAL_FPS = 100.0


def main() -> None:
    args = make_parser(__doc__.splitlines()[0]).parse_args()
    frames = 40
    repeats = 2 if args.quick else 5
    rows, results = [], {}
    for backend in ("numba", "numpy") if HAVE_NUMBA else ("numpy",):
        cfg = ToFWalkConfig(backend=backend)
        timing, _ = time_call(
            lambda cfg=cfg: simulate_tof_travel("125", "cw", args.seed, frames, cfg),
            repeats=repeats,
        )
        fps = frames / timing.median_s
        results[backend] = {"frames": frames, "fps": fps, "timing": timing.as_dict()}
        rows.append([backend, frames, f"{timing.median_s:.3f} s", f"{fps:.0f}"])
    best = results.get("numba", results["numpy"])["fps"]
    status = "PASS" if best >= GOAL_FPS else "MISS"
    print_table(
        "ToF walk simulation, room 125 cw",
        ["backend", "frames", "median", "frames/s"],
        rows,
        notes=[f"goal ≥ {GOAL_FPS:.0f} frames/s: {status} ({best:.0f})"],
    )
    if args.json:
        write_json(
            args.json,
            {
                "machine": machine_info(),
                "results": results,
                "goal": {"fps": GOAL_FPS, "measured": best, "status": status},
            },
        )


if __name__ == "__main__":
    main()
