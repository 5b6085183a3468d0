"""Benchmark of the hose-transport system of chapter 4 (the figures of issue 7).

1. Closed loop (physics + rendering + perception + control + radio) from random starts with a
   10 Hz camera: real-time factor (goal ≥ 5×), time per stage, goal reached with no hose loop
   (goal ≥ 95 % of 100 starts; quick mode: 5 starts).
2. Perception: ms per 640×480 frame (goal ≤ 10 ms) and the image-curvature error against the
   true state, mean (goal ≤ 0.005 on the default renderer, ≤ 0.01 on MuJoCo's when installed),
   on frames rendered along the episodes' trajectories.
3. Radio (Algorithm C.1): 10 000 commands round robin to 3 robots under 30 % packet loss (and
   again with 5 % corruption and the CRC field): no command executed twice or by the wrong
   robot; commands lost.
4. Stage CPU time (issue 19): render, perceive and 20 physics steps per 10 Hz frame on the
   perception frames, in CPU time (less sensitive to other processes than wall time), the
   compiled physics step beside its numpy twin (same set-points, the largest difference of the
   hose nodes reported); the real-time factor those stages allow (goal ≥ 10×). The closed-loop
   tables keep their accuracy rows (goal rate, loops, curvature error).

    python benchmarks/hose.py [--quick] [--json PATH] [--seed N]
"""

from __future__ import annotations

import os
import statistics
import time
from typing import Any

import cv2
import numpy as np

from _common import (
    load_note,
    machine_info,
    make_parser,
    measure_peaks,
    print_machine,
    print_peaks,
    print_table,
    write_json,
)
from cinav.hose.camera import OverheadCamera, render
from cinav.hose.episode import EpisodeConfig, run_episodes
from cinav.hose.perception import perceive, true_curvature
from cinav.hose.physics import HoseSimulator, PhysicsParams
from cinav.hose.radio import HEADING_COMMAND, Channel, Receiver, Transmitter, heading_from_param
from cinav.hose.task import random_start


def _goal(name: str, measured: float, limit: float, *, at_least: bool, unit: str = "") -> dict:
    ok = measured >= limit if at_least else measured <= limit
    if not np.isfinite(measured):
        ok = False
    return {
        "goal": name,
        "measured": measured,
        "limit": limit,
        "unit": unit,
        "status": "PASS" if ok else "MISS",
    }


#: The first physics, as a peer of today's defaults: a soft cable (EI 5e-4 N m²) with the
#: quadratic bending energy alone, no contact
#: between the robots and the hose, starts not left to settle
FIRST_PHYSICS = EpisodeConfig(
    physics_params=PhysicsParams(
        hose_bending_stiffness=5e-4, robot_hose_contact=False, large_angle_bending=False
    ),
    settle_s=0.0,
)


def closed_loop(
    seed: int, quick: bool, config: EpisodeConfig | None = None, label: str = ""
) -> dict[str, Any]:
    n = 4 if quick else 100
    t0 = time.perf_counter()
    summary = run_episodes(config or EpisodeConfig(), n, seed)
    wall = time.perf_counter() - t0
    records = summary.pop("records")
    tm = summary["timings_ms"]
    print_table(
        f"Closed loop{label}, {n} random starts (seed {seed}), 10 Hz camera, 5 ms physics: "
        f"{wall:.0f} s wall",
        ["measure", "value"],
        [
            ["real-time factor (loop stages)", f"{summary['realtime_factor']:.2f}×"],
            ["render ms/frame", f"{tm['render']:.2f}"],
            ["perceive ms/frame", f"{tm['perceive']:.2f}"],
            ["control + radio + firmware ms/frame", f"{tm['control_radio']:.2f}"],
            ["physics ms/frame (20 steps)", f"{tm['physics']:.2f}"],
            ["evaluation ms/frame (not in the factor)", f"{tm['evaluation']:.2f}"],
            ["goal reached", f"{summary['goal_reached_rate']:.1%}"],
            ["goal reached, no loop", f"{summary['goal_without_loop_rate']:.1%}"],
            ["episodes with a loop", f"{summary['loops']}"],
            [
                "  of which with a crossing away from the bearings",
                f"{sum(r['loops_away_from_bearings'] for r in records)}",
            ],
            ["  of which with a loop on the open floor", f"{summary['loops_on_floor']}"],
            ["end reasons", ", ".join(f"{k} {v}" for k, v in summary["end_reasons"].items())],
            ["mean time to goal", f"{summary['time_to_goal_mean_s']:.1f} s"],
            ["hose detection rate", f"{summary['detection_rate']:.3f}"],
            ["curvature error mean (image)", f"{summary['curvature_error_mean']:.4f}"],
            [
                "curvature error mean, loop-free episodes",
                f"{_loop_free_error(records):.4f}",
            ],
            ["stops per episode", f"{summary['stops_mean']:.1f}"],
            ["peak attachment force", f"{summary['peak_attachment_force_max_n']:.2f} N"],
            ["min robot distance", f"{summary['min_robot_distance_m']:.3f} m"],
        ],
        notes=[
            "real-time factor: simulated time / wall time of render + perceive + control/radio"
            " + physics (one core, cv2.setNumThreads(1))",
            "loop: the hose crosses itself at some frame (two non-adjacent segments with a "
            "common point, cinav.hose.metrics.self_crossing_pairs)",
        ],
    )
    summary.pop("config")
    return {
        "episodes": n,
        "wall_s": wall,
        "summary": summary,
        "records": records,
        "loop_free_curvature_error_mean": _loop_free_error(records),
        "goals": [
            _goal(
                f"closed-loop real-time factor{label}",
                summary["realtime_factor"],
                5.0,
                at_least=True,
                unit="×",
            ),
            _goal(
                f"goal reached with no loop{label}",
                summary["goal_without_loop_rate"],
                0.95,
                at_least=True,
            ),
        ],
    }


def _loop_free_error(records: list[dict]) -> float:
    vals = [r["curvature_error_mean"] for r in records if not r["loops"]]
    vals = [v for v in vals if np.isfinite(v)]
    return float(np.mean(vals)) if vals else float("nan")


def _frames_along(seed: int, n_starts: int, per_start: int) -> list:
    """States along short open-loop drives from random starts (leader ahead, others slower)."""
    states = []
    for k in range(n_starts):
        sim = HoseSimulator(random_start(np.random.default_rng((seed, 7, k))), random_state=k)
        sp = np.array([[0.06, 0.0], [0.04, 0.0], [0.02, 0.0]])
        for _ in range(per_start):
            states.append(sim.state)
            sim.step(sp, 100)
    return states


def perception(seed: int, quick: bool) -> dict[str, Any]:
    cam = OverheadCamera()
    per_start = 8 if quick else 15
    states = _frames_along(seed, 3 if quick else 10, per_start)
    out: dict[str, Any] = {"frames": len(states)}
    renderers = [("default", render)]
    try:
        from cinav.hose.mujoco_backend import render_mujoco
    except ImportError as exc:
        out["mujoco"] = f"skipped: {exc}"
    else:
        renderers.append(("mujoco", render_mujoco))
    rows = []
    goals = []
    for name, fn in renderers:
        rng = np.random.default_rng(seed)
        images = [fn(s, cam, rng=rng) for s in states]
        truth = [true_curvature(s, cam)[0] for s in states]
        for img in images[:2]:  # warm-up
            perceive(img, None, cam)
        times, errors, detected = [], [], 0
        previous = None
        for i, img in enumerate(images):
            if i % per_start == 0:  # a new start: no previous boxes
                previous = None
            t0 = time.perf_counter()
            p = perceive(img, previous, cam)
            times.append(time.perf_counter() - t0)
            previous = p
            ok = np.isfinite(p.curvature) & np.isfinite(truth[i])
            detected += bool(np.isfinite(p.curvature).all())
            errors += np.abs(p.curvature[ok] - truth[i][ok]).tolist()
        ms = 1000 * statistics.median(times)
        err = float(np.mean(errors)) if errors else float("nan")
        out[name] = {
            "ms_per_frame_median": ms,
            "ms_per_frame_p90": 1000 * float(np.quantile(times, 0.9)),
            "curvature_error_mean": err,
            "curvature_error_max": float(np.max(errors)) if errors else float("nan"),
            "detection_rate": detected / len(images),
        }
        rows.append([name, f"{ms:.2f}", f"{err:.4f}", f"{detected / len(images):.3f}"])
        goals.append(_goal(f"perception ms/frame ({name})", ms, 10.0, at_least=False, unit="ms"))
        limit = 0.005 if name == "default" else 0.01
        goals.append(_goal(f"curvature error mean ({name})", err, limit, at_least=False))
    print_table(
        f"Perception (Algorithm 4.1 + eq. 4.2) on {len(states)} frames, previous boxes given",
        ["renderer", "ms/frame", "c error mean", "detection"],
        rows,
        notes=[out["mujoco"]] if isinstance(out.get("mujoco"), str) else [],
    )
    out["goals"] = goals
    return out


def stage_cpu(seed: int, quick: bool) -> dict[str, Any]:
    """CPU ms per 10 Hz frame of render, perceive and physics; physics numba vs numpy twin."""
    cam = OverheadCamera()
    per_start = 8 if quick else 15
    states = _frames_along(seed, 3 if quick else 6, per_start)
    rng = np.random.default_rng(seed)
    render(states[0], cam, rng=rng)  # warm-up

    def cpu(fn, repeats: int = 3) -> float:
        """Best CPU time of ``repeats`` calls (other processes inflate the others)."""
        best = np.inf
        for _ in range(repeats):
            t0 = time.process_time()
            fn()
            best = min(best, time.process_time() - t0)
        return best

    images = [render(st, cam, rng=rng) for st in states]
    t_render = cpu(lambda: [render(st, cam, rng=rng) for st in states])
    perceive(images[0], None, cam)

    def perceive_all() -> None:
        previous = None
        for i, img in enumerate(images):
            previous = perceive(img, None if i % per_start == 0 else previous, cam)

    t_perceive = cpu(perceive_all)
    steps_per_frame = round(0.1 / PhysicsParams().dt)
    sp = np.array([[0.06, 0.0], [0.04, 0.0], [0.02, 0.0]])
    physics_ms: dict[str, float] = {}
    finals: dict[str, np.ndarray] = {}
    for backend in ("numba", "numpy"):
        start = random_start(np.random.default_rng((seed, 7, 0)))
        HoseSimulator(start, random_state=0, backend=backend).step(sp, 2)  # compile / load
        steps = len(states) * steps_per_frame
        sims: list[HoseSimulator] = []

        def drive(backend: str = backend, start=start, steps: int = steps, sims=sims) -> None:
            sims.append(HoseSimulator(start, random_state=0, backend=backend))
            sims[-1].step(sp, steps)

        physics_ms[backend] = 1e3 * cpu(drive) / len(states)
        finals[backend] = sims[-1].state.hose
    n = len(states)
    out = {
        "frames": n,
        "render_cpu_ms": 1e3 * t_render / n,
        "perceive_cpu_ms": 1e3 * t_perceive / n,
        "physics_cpu_ms": physics_ms,
        "physics_twin_max_diff_m": float(np.abs(finals["numba"] - finals["numpy"]).max()),
    }
    total = out["render_cpu_ms"] + out["perceive_cpu_ms"] + physics_ms["numba"]
    out["stages_cpu_ms"] = total
    out["realtime_factor_cpu"] = 100.0 / total
    print_table(
        f"Stage CPU time per 10 Hz frame ({n} frames, {steps_per_frame} physics steps a frame)",
        ["stage", "cpu ms/frame"],
        [
            ["render", f"{out['render_cpu_ms']:.2f}"],
            ["perceive", f"{out['perceive_cpu_ms']:.2f}"],
            ["physics (numba step)", f"{physics_ms['numba']:.2f}"],
            ["  peer: physics (numpy twin)", f"{physics_ms['numpy']:.2f}"],
            ["render + perceive + physics", f"{total:.2f}"],
            ["real-time factor these stages allow", f"{out['realtime_factor_cpu']:.1f}×"],
        ],
        notes=[
            f"numba vs numpy step: {physics_ms['numpy'] / physics_ms['numba']:.1f}× faster, "
            f"hose nodes {out['physics_twin_max_diff_m']:.1e} m apart after "
            f"{n * steps_per_frame} steps",
            "control + radio + firmware (about 0.7 ms a frame) come on top; see the closed loop",
        ],
    )
    out["goals"] = [
        _goal(
            "stage CPU real-time factor (issue 19)",
            out["realtime_factor_cpu"],
            10.0,
            at_least=True,
            unit="×",
        ),
    ]
    return out


def radio(seed: int, n_commands: int = 10_000) -> dict[str, Any]:
    ids = (1, 2, 3)
    rows, results, goals = [], {}, []
    for label, loss, corruption in (
        ("30 % loss", 0.3, 0.0),
        ("30 % loss + 5 % corrupt", 0.3, 0.05),
    ):
        check = corruption > 0
        tx = Transmitter(ids, check=check)
        channel = Channel(loss, corruption, 0.002, random_state=seed)
        rx = {r: Receiver(r, check=check) for r in ids}
        sent = {r: [] for r in ids}
        executed = {r: [] for r in ids}
        t, k = 0.0, 0
        while k < n_commands or tx.pending_packets:
            for r in ids:  # one command per robot per 0.1 s frame; disjoint degree ranges
                if k < n_commands:
                    deg = (r - 1) * 120 + (len(sent[r]) % 120)
                    tx.send(r, HEADING_COMMAND, f"{deg:03d}")
                    sent[r].append(deg)
                    k += 1
            for packet in tx.next_packets():
                channel.transmit(packet, t)
            t += 0.1
            data = channel.receive(t)
            for r in ids:
                for _cmd, params in rx[r].feed(data):
                    executed[r].append(round(np.degrees(heading_from_param(params))))
        data = channel.receive(t + 10.0)
        for r in ids:
            for _cmd, params in rx[r].feed(data):
                executed[r].append(round(np.degrees(heading_from_param(params))))
        wrong = sum(1 for r in ids for d in executed[r] if not (r - 1) * 120 <= d < r * 120)
        twice = sum(
            1 for r in ids for a, b in zip(executed[r], executed[r][1:], strict=False) if a == b
        )
        # executed commands must appear in the order sent (a subsequence of the sent list)
        order_ok = True
        for r in ids:
            it = iter(sent[r])
            order_ok &= all(any(d == s for s in it) for d in executed[r])
        n_exec = sum(len(v) for v in executed.values())
        lost = n_commands - n_exec
        results[label] = {
            "commands": n_commands,
            "executed": n_exec,
            "lost": lost,
            "lost_fraction": lost / n_commands,
            "executed_twice": twice,
            "wrong_robot": wrong,
            "in_order": bool(order_ok),
            "channel": dict(channel.stats),
            "sim_time_s": t,
        }
        rows.append([label, str(n_exec), f"{lost} ({lost / n_commands:.1%})", str(twice),
                     str(wrong), "yes" if order_ok else "NO"])  # fmt: skip
        goals.append(_goal(f"radio {label}: executed twice + wrong robot", twice + wrong, 0,
                           at_least=False))  # fmt: skip
    print_table(
        f"Radio (Algorithm C.1): {n_commands} commands, 3 copies each, round robin to 3 robots",
        ["channel", "executed", "lost", "twice", "wrong robot", "in order"],
        rows,
        notes=[
            "a command is lost when all 3 copies are (0.3^3 = 2.7 %) and then the next one is "
            "discarded by the alternating-id rule (Receiver docstring): 5-6 %"
        ],
    )
    results["goals"] = goals
    return results


def main() -> None:
    args = make_parser(__doc__.splitlines()[0]).parse_args()
    # the timings are per core: the benchmark (not the library) keeps OpenCV on one thread
    cv2.setNumThreads(1)
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    info = machine_info()
    print_machine(info)
    peaks = measure_peaks(("add_max64", "stream"), quick=args.quick)
    print_peaks(peaks)
    payload = {
        "benchmark": "hose",
        "seed": args.seed,
        "quick": args.quick,
        "machine": info,
        "machine_peaks": peaks,
        "stage_cpu": stage_cpu(args.seed, args.quick),
        "perception": perception(args.seed, args.quick),
        "radio": radio(args.seed),
        "closed_loop": closed_loop(args.seed, args.quick),
        "closed_loop_first_physics": closed_loop(
            args.seed,
            args.quick,
            FIRST_PHYSICS,
            " (first physics: EI 5e-4 N m², quadratic bending, no robot–hose contact, no settling)",
        ),
    }
    goals = (
        payload["stage_cpu"]["goals"]
        + payload["closed_loop"]["goals"]
        + payload["closed_loop_first_physics"]["goals"]
        + payload["perception"]["goals"]
        + payload["radio"]["goals"]
    )
    print_table(
        "Goals of issues 7 and 19",
        ["goal", "measured", "limit", "status"],
        [[g["goal"], f"{g['measured']:.4g}", f"{g['limit']:g}", g["status"]] for g in goals],
    )
    payload["goals"] = goals
    note = load_note(load)
    print(note)
    payload["load"] = note
    if args.json:
        write_json(args.json, payload)


if __name__ == "__main__":
    main()
