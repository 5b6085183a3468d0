"""Figures of the on-robot chapter-2 experiments: figures 2.4/2.7, 2.6/2.9 and C.12.

Plain :class:`matplotlib.figure.Figure` objects (no pyplot, no backend chosen): render them
with :func:`cinav.viz.staircase.png_bytes`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["lab_paths_figure", "recognition_area_figure", "robot_staircase_figure"]


def robot_staircase_figure(result, *, title: str = ""):
    """Figures 2.6 / 2.9: every test run overlaid, one panel per map kind and recall.

    −1: no position recognised; 0: several; k ≥ 1: position k (the thesis's coding). The
    grey line is the first test run's true position.
    """
    from matplotlib.figure import Figure

    kinds = list(result.runs)
    recalls = list(result.runs[kinds[0]])
    fig = Figure(figsize=(5.0 * len(recalls), 3.0 * len(kinds)))
    axes = fig.subplots(len(kinds), len(recalls), squeeze=False)
    for i, kind in enumerate(kinds):
        for j, recall in enumerate(recalls):
            ax = axes[i, j]
            runs = result.runs[kind][recall]
            if runs:
                ax.step(np.arange(runs[0].n_frames), runs[0].truth, where="post",
                        color="0.6", lw=1.5, label="truth (run 1)")  # fmt: skip
            for r in runs:
                ax.plot(np.arange(r.n_frames), r.staircase, ".-", ms=3, lw=0.5, alpha=0.7,
                        label=f"run {r.run}")  # fmt: skip
            ax.set_title(f"{title} {kind} map ({result.map_sizes[kind][recall]} views), "
                         f"{recall} recall", fontsize=9)  # fmt: skip
            ax.set_xlabel("frame")
            ax.set_ylabel("position (−1 none, 0 multiple)")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=6, loc="upper left")
    fig.tight_layout()
    return fig


def lab_paths_figure(results: dict):
    """Figures 2.4 / 2.7: the runs' true paths and the map positions on the laboratory plan."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * len(results), 4.2))
    axes = fig.subplots(1, len(results), squeeze=False)[0]
    for ax, (name, res) in zip(axes, results.items(), strict=True):
        ax.add_patch(_rect(0, 0, 8, 7, fill=False, lw=1.5))
        for x0, y0, x1, y1 in ((0.5, 4.6, 3.7, 5.4), (4.3, 4.6, 7.5, 5.4), (0.4, 0.3, 3.4, 1.1),
                               (6.3, 0.3, 7.7, 1.5)):  # fmt: skip
            ax.add_patch(_rect(x0, y0, x1, y1, color="0.85"))
        for k, p in enumerate(res.paths):
            ax.plot(p[:, 0], p[:, 1], lw=0.8, label="map run" if k == 0 else None)
        m = res.map_poses["fixed"]["tolerant"]
        ax.plot(m[:, 0], m[:, 1], "k^", ms=5, label=f"{len(m)} map positions")
        for i, (x, y) in enumerate(m[:, :2]):
            ax.annotate(str(i + 1), (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
        ax.set_aspect("equal")
        ax.set_xlim(-0.2, 8.2)
        ax.set_ylim(-0.2, 7.2)
        ax.set_title(f"{name} path in the laboratory", fontsize=9)
        ax.legend(fontsize=6, loc="upper right")
    fig.tight_layout()
    return fig


def _rect(x0, y0, x1, y1, **kw):
    from matplotlib.patches import Rectangle

    return Rectangle((x0, y0), x1 - x0, y1 - y0, **kw)


def recognition_area_figure(area):
    """Figure C.12's measurement: recognised offsets around a stored view, with the ellipse.

    One panel per method: the full grid of the first pose that has one (recognised points
    and the moment-fitted ellipse), else the cross of every pose at heading offset 0 as
    ellipses of the farthest recognised radii.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    from cinav.places.recognition_area import AREA_METHODS, fit_ellipse

    fig = Figure(figsize=(4.0 * len(AREA_METHODS), 4.0))
    axes = fig.subplots(1, len(AREA_METHODS), squeeze=False)[0]
    gridded = next((a for a in area.areas if a.grid is not None), None)
    offs = area.offsets_m
    for ax, m in zip(axes, AREA_METHODS, strict=True):
        if gridded is not None and gridded.grid is not None:
            ii, jj = np.nonzero(gridded.grid[m])
            ax.plot(offs[jj], offs[ii], "s", ms=2, color="tab:blue", label="recognised")
            e = fit_ellipse(offs, gridded.grid[m])
            if e is not None:
                ax.add_patch(Ellipse((e["centre_across_m"], e["centre_along_m"]),
                                     2 * e["semi_minor_m"], 2 * e["semi_major_m"],
                                     angle=-math.degrees(e["angle_rad"]), fill=False,
                                     color="tab:red", lw=1.5, label="fitted ellipse"))  # fmt: skip
            sub = f"grid at ({gridded.pose[0]:.1f}, {gridded.pose[1]:.1f})"
        else:
            for a in area.areas:
                if a.heading_offset_deg == 0:
                    ax.add_patch(Ellipse((0, 0), 2 * a.across(m), 2 * a.along(m), fill=False,
                                         alpha=0.5))  # fmt: skip
            sub = "cross radii of every pose"
        ax.plot([0], [0], "k+", ms=10)
        ax.set_xlim(offs[0], offs[-1])
        ax.set_ylim(offs[0], offs[-1])
        ax.set_aspect("equal")
        ax.set_xlabel("across the optical axis (m, left +)")
        ax.set_ylabel("along the optical axis (m, forward +)")
        ax.set_title(f"{m}: {sub}", fontsize=9)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
