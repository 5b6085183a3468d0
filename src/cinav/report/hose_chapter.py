"""``cinav reproduce`` chapter: linked multi-robot hose transport (thesis chapter 4).

Closed-loop episodes (:mod:`cinav.hose.episode`) from random starts within 4.2.1's
restrictions: the simulated rig, the rendered overhead camera, Algorithm 4.1's perception,
Algorithm 4.2's control and the radio of Algorithm C.1. The thesis reports one successful
realisation (figure 4.5) and no statistics; the only numbers it gives are the curvatures
``c_1, c_2`` of the six frames of figure 4.5 (4.3.4), set here beside six frames of our first
episode, chosen where the followers' speed levels change (the thesis's frames show "how the
system reacts to the different states that the hose takes").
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
    ]
    results = {
        "summary": {k: v for k, v in summary.items() if k not in ("records", "config")},
        "episodes": records,
        "figure_4_5": {"thesis": [list(r) for r in THESIS_FIGURE_4_5], "ours": ours},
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


def _f(value: float | None, digits: int) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return f"{value:.{digits}f}"
