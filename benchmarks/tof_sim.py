"""Benchmark of the ToF walk simulator (thesis appendix E): simulated SR-3000 frames per second.

Each frame: camera pose, ray casting of 176 × 144 rays in room 125, the sensor model and the
reliability/floor filter. The numba caster and its numpy twin are measured in the same run.
Goal: ≥ 100 frames/s with numba. Run ``python benchmarks/tof_sim.py [--quick] [--json PATH]``.

It also prints the walk profiles (issue 14; poses and odometry only, no frames rendered):
for each room × path of appendix E, seed ``--seed``, the frames, mean step, largest turn per
frame and odometry errors of the ``thesis`` and ``dense`` profiles; and the calibration of
the thesis odometry on table 3.1's odometry row (room 125 CW, seeds 0–99): the common factor
of the turn terms found again by bisection, and the error statistics of the stored model.
``--no-timing`` skips the frame rate.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from _common import machine_info, make_parser, print_table, time_call, write_json
from cinav.simulate.rooms import HAVE_NUMBA
from cinav.simulate.tof_walk import (
    TOF_WALK_PROFILES,
    ToFOdometryModel,
    ToFWalkConfig,
    _odometry,
    _to_start_frame,
    _world_poses,
    simulate_tof_travel,
)

GOAL_FPS = 100.0
TABLE_3_1_ODOMETRY = {"mean_mm": 2585.0, "accumulated_mm": 695602.0, "final_mm": 5255.0}
CALIBRATION_SEEDS = range(100)


def walk_poses(
    room: str, path: str, seed: int, cfg: ToFWalkConfig, odometry: ToFOdometryModel | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World poses, true and odometry poses (start frame) as simulate_tof_travel makes them."""
    ss_path, ss_odo, _ = np.random.SeedSequence(seed).spawn(3)
    w = _world_poses(room, path, np.random.default_rng(ss_path), cfg)
    o = _odometry(w, np.random.default_rng(ss_odo), odometry or cfg.odometry)
    return w, _to_start_frame(w), _to_start_frame(o)


def walk_figures(w: np.ndarray, t: np.ndarray, o: np.ndarray) -> dict[str, float]:
    """Frames, mean step (mm), largest turn per frame (deg), odometry errors (mm)."""
    e = np.linalg.norm(o[:, :2] - t[:, :2], axis=1)
    return {
        "frames": len(w),
        "mean_step_mm": float(np.linalg.norm(np.diff(t[:, :2], axis=0), axis=1).mean()),
        "max_turn_deg": float(np.abs(np.diff(t[:, 2])).max()),
        "odometry_mean_mm": float(e.mean()),
        "odometry_accumulated_mm": float(e.sum()),
        "odometry_final_mm": float(e[-1]),
    }


def profiles(seed: int) -> dict[str, Any]:
    rows, out = [], {}
    for name, cfg in TOF_WALK_PROFILES.items():
        for room in ("125", "126"):
            for path in ("cw", "ccw", "zz"):
                f = walk_figures(*walk_poses(room, path, seed, cfg))
                out[f"{name}/{room}/{path}"] = f
                rows.append([
                    name, room, path, f["frames"], f"{f['mean_step_mm']:.1f}",
                    f"{f['max_turn_deg']:.1f}", f"{f['odometry_mean_mm']:.0f}",
                    f"{f['odometry_final_mm']:.0f}",
                ])  # fmt: skip
    print_table(
        f"ToF walk profiles, seed {seed} (true poses and odometry, no frames)",
        ["profile", "room", "path", "frames", "step mm", "max turn °", "odo mean mm",
         "odo final mm"],
        rows,
        notes=["odometry errors against the simulator's true path, table 3.1's against the "
               "measured nominal path"],
    )  # fmt: skip
    return out


def calibration() -> dict[str, Any]:
    """Table 3.1's odometry row against the thesis odometry, room 125 CW, seeds 0–99."""
    cfg = TOF_WALK_PROFILES["thesis"]
    base = ToFOdometryModel()

    def stats(m: ToFOdometryModel) -> np.ndarray:
        return np.array([
            [walk_figures(w, t, o)[k] for k in ("odometry_mean_mm", "odometry_final_mm",
                                                "odometry_accumulated_mm", "frames")]
            for w, t, o in (walk_poses("125", "cw", s, cfg, m) for s in CALIBRATION_SEEDS)
        ])  # fmt: skip

    def scaled(k: float) -> ToFOdometryModel:
        return replace(base, turn_sd=base.turn_sd * k, slip_sd=base.slip_sd * k)

    lo, hi = 1.0, 10.0  # the one fitted number: mean error = table 3.1's mean error
    for _ in range(30):
        k = (lo + hi) / 2
        lo, hi = (
            (k, hi) if stats(scaled(k))[:, 0].mean() < TABLE_3_1_ODOMETRY["mean_mm"] else (lo, k)
        )
    r = stats(cfg.odometry)
    d = stats(base)
    res = {
        "seeds": [CALIBRATION_SEEDS.start, CALIBRATION_SEEDS.stop - 1],
        "fitted_factor": k,
        "stored": cfg.odometry.to_dict(),
        "frames_mean": float(r[:, 3].mean()),
        "table_3_1": TABLE_3_1_ODOMETRY,
        "thesis": {
            "mean_mm": float(r[:, 0].mean()), "mean_sd_mm": float(r[:, 0].std(ddof=1)),
            "final_mm": float(r[:, 1].mean()), "final_sd_mm": float(r[:, 1].std(ddof=1)),
            "accumulated_mm": float(r[:, 2].mean()),
            "seeds_0_9": {"mean_mm": float(r[:10, 0].mean()), "final_mm": float(r[:10, 1].mean())},
            "median_mean_mm": float(np.median(r[:, 0])),
            "median_final_mm": float(np.median(r[:, 1])),
        },
        "dense": {"mean_mm": float(d[:, 0].mean()), "final_mm": float(d[:, 1].mean())},
    }  # fmt: skip
    th = res["thesis"]
    print_table(
        "Thesis odometry vs table 3.1, room 125 CW, seeds 0–99 (mean ± sd over seeds)",
        ["", "frames", "mean mm", "accumulated mm", "final mm"],
        [
            ["table 3.1", 269, 2585, 695602, 5255],
            ["thesis profile", f"{res['frames_mean']:.1f}",
             f"{th['mean_mm']:.0f} ± {th['mean_sd_mm']:.0f}", f"{th['accumulated_mm']:.0f}",
             f"{th['final_mm']:.0f} ± {th['final_sd_mm']:.0f}"],
            ["  seeds 0–9", "", f"{th['seeds_0_9']['mean_mm']:.0f}", "",
             f"{th['seeds_0_9']['final_mm']:.0f}"],
            ["dense profile", "", f"{res['dense']['mean_mm']:.0f}", "",
             f"{res['dense']['final_mm']:.0f}"],
        ],
        notes=[f"turn terms' factor found again by bisection: {k:.3f} (stored: turn_sd "
               f"{cfg.odometry.turn_sd}, slip_sd {cfg.odometry.slip_sd})"],
    )  # fmt: skip
    return res


def main() -> None:
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--no-timing", action="store_true", help="skip the frame rate")
    args = parser.parse_args()
    summary = {"profiles": profiles(args.seed), "calibration": calibration()}
    if args.no_timing:
        if args.json:
            write_json(args.json, {"machine": machine_info(), **summary})
        return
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
                **summary,
                "results": results,
                "goal": {"fps": GOAL_FPS, "measured": best, "status": status},
            },
        )


if __name__ == "__main__":
    main()
