"""``cinav reproduce`` chapter: linked multi-robot hose transport (thesis chapter 4).

Closed-loop episodes (:mod:`cinav.hose.episode`) from random starts within 4.2.1's
restrictions: the simulated rig, the rendered overhead camera, Algorithm 4.1's perception,
Algorithm 4.2's control and the radio of Algorithm C.1. The thesis reports one successful
realisation (figure 4.5) and no statistics; the only numbers it gives are the curvatures
``c_1, c_2`` of the six frames of figure 4.5 (4.3.4), set here beside six frames of our first
episode, chosen where the followers' speed levels change (the thesis's frames show "how the
system reacts to the different states that the hose takes").

Then the radio experiment of appendix C.4.3 (:mod:`cinav.hose.radio_experiment`): the shared
channel's protocol (3 copies, sequence ids) against packet loss and corruption, beside the
per-robot-channel scheme the thesis abandoned; and figures 4.3 (the specular-free image) and
4.4 (the robot boxes) on a rendered frame of the first episode's start.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from cinav.report.chapter import ChapterResult
from cinav.report.markdown import table

__all__ = ["THESIS_FIGURE_4_5", "run_hose_chapter"]

#: Figure 4.5's frames (4.3.4): (frame, c_1, c_2, robot 2's level, robot 3's level)
THESIS_FIGURE_4_5: tuple[tuple[str, float | None, float | None, str, str], ...] = (
    ("4.5a", None, None, "stop", "stop"),
    ("4.5b", 0.27, 0.67, "cruise", "stop"),
    ("4.5c", 0.11, 0.60, "fast", "stop"),
    ("4.5d", 0.24, 0.28, "cruise", "cruise"),
    ("4.5e", 0.20, 0.32, "cruise", "stop"),
    ("4.5f", 0.27, 0.15, "cruise", "fast"),
)


def _event_times(trace: dict[str, Any], n: int = 6) -> list[float]:
    """The start and up to ``n - 1`` frames where a follower's level changes, spread out."""
    t = trace["t"]
    changes = [k for k in range(1, len(t)) if trace["levels"][k][1:] != trace["levels"][k - 1][1:]]
    if len(changes) > n - 1:
        changes = [
            changes[i] for i in np.round(np.linspace(0, len(changes) - 1, n - 1)).astype(int)
        ]
    picks = [0, *changes]
    while len(picks) < n and len(t) > 1:  # few changes: fill with evenly spaced frames
        extra = [int(i) for i in np.linspace(0, len(t) - 1, n + 2)[1:-1] if int(i) not in picks]
        picks = sorted(set(picks) | set(extra[: n - len(picks)]))
    return [float(t[k]) for k in sorted(picks)[:n]]


def run_hose_chapter(
    *, seed: int = 0, quick: bool = False, data_dir: Path | None = None
) -> ChapterResult:
    """Run the chapter-4 episodes; see the module docstring.

    ``quick``: 3 episodes; full: 20. Every episode runs to the goal (leader x ≥ 1.8 m), out of
    view or the 180 s limit; the first one records its frames for the figure-4.5-like strip.
    ``data_dir`` (the optional real data) is not used: the chapter is all simulated.
    """
    from cinav.hose.episode import EpisodeConfig, run_episodes
    from cinav.viz.hose import figure_4_5

    n = 3 if quick else 20
    config = EpisodeConfig(record_every_s=0.5)
    t0 = time.perf_counter()
    summary = run_episodes(config, n, seed, record=(0,))
    seconds = time.perf_counter() - t0
    first = summary.pop("recorded")[0]
    records = summary["records"]

    times = _event_times(first.trace)
    tr = first.trace
    stamps = np.array(tr["t"])
    ours = []
    for t in times:
        k = int(np.argmin(np.abs(stamps - t)))
        ours.append(
            {
                "t_s": float(tr["t"][k]),
                "c1": tr["curvature"][k][0],
                "c2": tr["curvature"][k][1],
                "c1_true": tr["curvature_true"][k][0],
                "c2_true": tr["curvature_true"][k][1],
                "robot2": tr["levels"][k][1],
                "robot3": tr["levels"][k][2],
            }
        )
    rows45 = []
    for (frame, c1, c2, r2, r3), o in zip(THESIS_FIGURE_4_5, ours + [{}] * 6, strict=False):
        rows45.append(
            {
                "frame": frame,
                "thesis_c1": c1,
                "thesis_c2": c2,
                "thesis_levels": f"{r2} / {r3}",
                "ours_t": o.get("t_s"),
                "ours_c1": o.get("c1"),
                "ours_c2": o.get("c2"),
                "ours_levels": f"{o['robot2']} / {o['robot3']}" if o else None,
            }
        )
    figures = {"figure_4_5.png": figure_4_5(first, times=times)}
    figures.update(_perception_figures(seed))
    radio_md, radio = _radio_section(seed, quick)

    ep_rows = [
        {
            "episode": k,
            "end": r["end_reason"],
            "time_to_goal_s": r["time_to_goal_s"],
            "rtf": r["realtime_factor"],
            "detection": r["detection_rate"],
            "c_err": r["curvature_error_mean"],
            "c_err_max": r["curvature_error_max"],
            "band1": r["fraction_in_band"][0],
            "band2": r["fraction_in_band"][1],
            "stops": sum(r["stops"]),
            "force": max(r["metrics"]["peak_attachment_force_n"]),
            "dmin": r["metrics"]["min_robot_distance_m"],
            "loop": r["loops"],
        }
        for k, r in enumerate(records)
    ]
    agg = {
        "goal reached": f"{summary['goal_reached_rate']:.0%} of {n}",
        "goal reached with no loop": f"{summary['goal_without_loop_rate']:.0%}",
        "episodes with a hose loop": str(summary["loops"]),
        "mean time to goal (s)": _f(summary["time_to_goal_mean_s"], 1),
        "hose detection rate": _f(summary["detection_rate"], 3),
        "curvature error mean (image)": _f(summary["curvature_error_mean"], 4),
        "curvature error max (image)": _f(summary["curvature_error_max"], 3),
        "real-time factor (closed loop)": _f(summary["realtime_factor"], 1),
        "per frame ms: render / perceive / control+radio / physics": " / ".join(
            _f(summary["timings_ms"][k], 2)
            for k in ("render", "perceive", "control_radio", "physics")
        ),
    }
    md = [
        "## Linked multi-robot hose transport (thesis chapter 4)",
        "",
        f"{n} closed-loop episodes from random starts (4.2.1), seed {seed}: simulated rig, "
        "rendered overhead camera (640×480, 10 Hz), Algorithm 4.1 perception, Algorithm 4.2 "
        "control (thresholds 0.15 / 0.30 on the image curvature, eq. 4.2), radio of "
        f"Algorithm C.1 (3 copies per command). {seconds:.0f} s of wall time.",
        "",
        "The thesis reports one successful realisation (figure 4.5) and no statistics.",
        "",
        table(
            [
                {"measure": k, "ours": v, "thesis": "one success (fig. 4.5)" if i == 0 else "—"}
                for i, (k, v) in enumerate(agg.items())
            ],
            [("measure", "measure"), ("ours", "ours"), ("thesis", "thesis")],
        ),
        "",
        "### Figure 4.5: the thesis's curvatures beside six frames of our episode 0",
        "",
        "Our frames: the start and the frames where a follower's speed level changes "
        "(perceived image curvatures; levels robot 2 / robot 3).",
        "",
        table(
            rows45,
            [
                ("frame", "frame"),
                ("thesis_c1", "thesis c1"),
                ("thesis_c2", "thesis c2"),
                ("thesis_levels", "thesis levels"),
                ("ours_t", "our t (s)"),
                ("ours_c1", "our c1"),
                ("ours_c2", "our c2"),
                ("ours_levels", "our levels"),
            ],
        ),
        "",
        "![figure 4.5-like frames](figure_4_5.png)",
        "",
        "### Episodes",
        "",
        table(
            ep_rows,
            [
                ("episode", "#"),
                ("end", "end"),
                ("time_to_goal_s", "time to goal (s)"),
                ("rtf", "× real time"),
                ("detection", "detection"),
                ("c_err", "c error mean"),
                ("c_err_max", "c error max"),
                ("band1", "c1 in band"),
                ("band2", "c2 in band"),
                ("stops", "stops"),
                ("force", "peak force (N)"),
                ("dmin", "min distance (m)"),
                ("loop", "loop"),
            ],
        ),
        "",
        "'in band': fraction of frames with the true floor curvature in (0.15, 0.30); "
        "'stops': a follower going from moving to stopped; 'loop': the hose crossed itself "
        "at some frame.",
        "",
        "### Figures 4.3 and 4.4: the specular-free image and the robot boxes",
        "",
        "A rendered frame of episode 0's start: the frame and its specular-free image (eq. 4.1), "
        "then the B channel of that image and the boxes R_i that Algorithm 4.1 (step 2) finds "
        "in it.",
        "",
        "![figure 4.3-like: specular-free image](figure_4_3.png)",
        "",
        "![figure 4.4-like: robot boxes](figure_4_4.png)",
        "",
        *radio_md,
    ]
    results = {
        "summary": {k: v for k, v in summary.items() if k not in ("records", "config")},
        "episodes": records,
        "figure_4_5": {"thesis": [list(r) for r in THESIS_FIGURE_4_5], "ours": ours},
        "radio": radio,
    }
    return ChapterResult(
        name="hose",
        title="Linked multi-robot hose transport (chapter 4)",
        results=results,
        summary_md="\n".join(md),
        config={"seed": seed, "quick": quick, "episodes": n, "episode": summary["config"]},
        figures=figures,
        data_note=(
            "simulated rig and rendered overhead camera from random starts; the thesis's "
            "curvatures come from its one realisation (figure 4.5)"
        ),
    )


def _perception_figures(seed: int) -> dict[str, bytes]:
    """Figures 4.3 and 4.4 on the first frame of episode 0's start (rendered, perceived)."""
    from cinav.hose.episode import EpisodeConfig
    from cinav.hose.loop import HoseLoop
    from cinav.viz.hose import figure_4_3, figure_4_4

    step = HoseLoop(EpisodeConfig(), (seed, 0)).step()
    return {
        "figure_4_3.png": figure_4_3(step.image),
        "figure_4_4.png": figure_4_4(step.image, step.perception.boxes),
    }


#: Cells of the radio table that also run a closed-loop episode in the full run (an episode
#: costs a few seconds; the open-loop measures run in every cell).
RADIO_EPISODE_CELLS = (
    *(("shared", c, p) for c in (1, 3) for p in (0.0, 0.3, 0.5)),
    ("per_robot", 1, 0.0),
    ("per_robot", 1, 0.5),
)


def _radio_section(seed: int, quick: bool) -> tuple[list[str], dict[str, Any]]:
    """The C.4.3 radio table (:func:`cinav.hose.radio_experiment.run_radio_experiment`)."""
    from cinav.hose.radio_experiment import RadioExperimentConfig, run_radio_experiment

    cfg = RadioExperimentConfig(frames=150 if quick else 600, episodes=0 if quick else 1)
    out = run_radio_experiment(cfg, seed=seed, episode_cells=RADIO_EPISODE_CELLS)
    rows = [
        {
            "scheme": "shared (C.1)" if r["scheme"] == "shared" else "per-robot channels",
            "copies": r["copies"],
            "loss": f"{r['loss']:.0%}",
            "delivery": _f(r["delivery_rate"], 3),
            "duplicates": r["duplicates"],
            "wrong": r["wrong_robot"],
            "garbled": r["garbled"],
            "latency": _f(r["latency_median_ms"], 0),
            "success": "—"
            if not r["episodes"]
            else f"{r['episode_success_rate']:.0%} of {r['episodes']}",
        }
        for r in out["rows"]
    ]
    commands = out["rows"][0]["commands"]
    md = [
        "### The radio experiment (appendix C.4.3)",
        "",
        'The thesis: one RF channel per robot "was plagued with problems, as many command '
        "controls were lost and overlapping communication channels caused the robots to receive "
        'commands not sent to them", and the PC\'s transceiver had "to change constantly the '
        'channel"; on one shared channel "merely repeating several times the desired command '
        'will be enough", with sequence ids against executing a copy twice, and "a repetition '
        'of 3 was enough". It gives no numbers. Here: about '
        f"{commands} tagged commands per cell (each robot gets one in a 10 Hz frame with "
        f"probability {cfg.command_rate}), {cfg.corruption:.0%} of the packets corrupted (a byte "
        "flipped, dropped or inserted; the shared protocol then carries its CRC-8 field), "
        f"per-robot channels with a {1000 * cfg.switch_delay_s:.0f} ms channel switch and "
        f"{cfg.crosstalk:.0%} cross-talk to each neighbouring channel (the simple format: "
        "no start byte, robot id or sequence id). 'delivery': commands executed by their robot; "
        "'duplicates': a command executed again by its robot; 'wrong': a robot executing "
        "another robot's command; 'garbled': executing a command never sent; 'latency': median "
        "ms from the frame a command is sent to its execution (the robots read the radio every "
        "20 ms); 'episodes': closed-loop runs from the same start in each cell, with true-state "
        "perception, success = goal reached with no loop on the floor"
        + (" (not run in the quick mode)." if quick else "."),
        "",
        table(
            rows,
            [
                ("scheme", "scheme"),
                ("copies", "copies"),
                ("loss", "loss"),
                ("delivery", "delivery"),
                ("duplicates", "duplicates"),
                ("wrong", "wrong robot"),
                ("garbled", "garbled"),
                ("latency", "latency (ms)"),
                ("success", "episodes"),
            ],
        ),
        "",
        "On the shared channel a command whose copies are all lost also costs the next one to "
        "that robot (it carries the sequence id of the last command executed, Algorithm C.1 "
        "step 5), so the delivery of 1 copy is below 1 − loss.",
        "",
    ]
    return md, out


def _f(value: float | None, digits: int) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return f"{value:.{digits}f}"
