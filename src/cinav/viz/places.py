"""Figures of chapter 2: the landmarks of 2.4 (figures 2.11–2.13) and the on-robot
experiments (figures 2.4/2.7, 2.6/2.9 and C.12).

Plain :class:`matplotlib.figure.Figure` objects (no pyplot, no backend chosen): render them
with :func:`cinav.viz.staircase.png_bytes`.
"""

from __future__ import annotations

import math

import numpy as np

from cinav.errors import InputError

__all__ = [
    "lab_paths_figure",
    "landmark_plan_figure",
    "recognition_area_figure",
    "robot_staircase_figure",
    "travels_figure",
    "views_figure",
]

#: how each kind of plan segment is drawn: (colour, line width); kinds not listed are skipped
_PLAN_STYLE = {
    "wall": ("0.45", 0.9),
    "window": ("tab:cyan", 1.2),
    "glass": ("tab:cyan", 0.8),
    "door": ("tab:brown", 1.6),
    "lintel": ("0.45", 0.9),
    "box": ("0.7", 0.8),
    "stairs": ("0.6", 0.6),
}


def landmark_plan_figure(paths, landmarks, *, segments=(), title: str = ""):
    """Figure 2.11: the landmark positions, numbered, and every travel's path on the plan.

    Parameters
    ----------
    paths : sequence of array_like, each (n_t, 2)
        The travels' positions in the plan, metres; the first is the training travel.
    landmarks : array_like, shape (k, 2)
        Landmark positions, metres, labelled 1 … k as in the thesis.
    segments : iterable
        The floor plan: objects with ``a``, ``b`` (end points, metres) and ``kind`` (one of
        :data:`cinav.simulate.building.SEGMENT_KINDS`), e.g. ``Building.segments``.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        One axes; the landmarks are the line with gid ``"landmarks"``.
    """
    from matplotlib.figure import Figure

    L = np.asarray(landmarks, dtype=np.float64).reshape(-1, 2)
    P = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in paths]
    fig = Figure(figsize=(6.5, 6.0))
    ax = fig.add_subplot()
    _draw_plan(ax, segments)
    for k, p in enumerate(P):
        ax.plot(p[:, 0], p[:, 1], lw=1.2 if k == 0 else 0.6, alpha=1.0 if k == 0 else 0.6,
                label="travel 1 (training)" if k == 0 else ("other travels" if k == 1 else None),
                color="tab:blue" if k == 0 else "tab:orange")  # fmt: skip
    ax.plot(L[:, 0], L[:, 1], "o", ms=7, mfc="tab:red", mec="k", gid="landmarks",
            label=f"{len(L)} landmark positions")  # fmt: skip
    for i, (x, y) in enumerate(L):
        ax.annotate(str(i + 1), (x, y), fontsize=8, fontweight="bold", xytext=(5, 5),
                    textcoords="offset points")  # fmt: skip
    pts = np.vstack([L, *P])
    lo, hi = pts.min(axis=0) - 2.0, pts.max(axis=0) + 2.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def _draw_plan(ax, segments) -> None:
    """The floor plan's segments on ``ax``, one line collection per kind (gid: the kind)."""
    from matplotlib.collections import LineCollection

    by_kind: dict[str, list] = {}
    for s in segments:
        by_kind.setdefault(getattr(s, "kind", "wall"), []).append((s.a, s.b))
    for kind, lines in by_kind.items():
        if kind in _PLAN_STYLE:
            colour, lw = _PLAN_STYLE[kind]
            ax.add_collection(LineCollection(lines, colors=colour, linewidths=lw, gid=kind))


def travels_figure(true_paths, odometry_paths, *, segments=(), title: str = ""):
    """Figures D.4–D.8: each travel of a walk, its odometry over its true path, on the plan.

    Parameters
    ----------
    true_paths, odometry_paths : sequences of array_like, each (n_t, 2)
        Per travel, metres, in the plan's frame; one panel per travel.
    segments : iterable
        The floor plan (as :func:`landmark_plan_figure`).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        One axes per travel; the true path is the line with gid ``"true"``, odometry
        ``"odometry"``.
    """
    from matplotlib.figure import Figure

    T = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in true_paths]
    odo = [np.asarray(p, dtype=np.float64).reshape(-1, 2) for p in odometry_paths]
    if len(T) != len(odo) or not T:
        raise InputError(
            f"travels_figure: {len(T)} true and {len(odo)} odometry paths (expected one each)"
        )
    ncols = min(3, len(T))
    nrows = -(-len(T) // ncols)
    fig = Figure(figsize=(3.4 * ncols, 3.2 * nrows + 0.4))
    pts = np.vstack([*T, *odo])
    lo, hi = pts.min(axis=0) - 1.5, pts.max(axis=0) + 1.5
    for k, (t, o) in enumerate(zip(T, odo, strict=True)):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        _draw_plan(ax, segments)
        ax.plot(t[:, 0], t[:, 1], lw=1.2, color="tab:blue", gid="true", label="true path")
        ax.plot(o[:, 0], o[:, 1], lw=0.9, ls="--", color="tab:red", gid="odometry",
                label="odometry")  # fmt: skip
        ax.plot(t[:1, 0], t[:1, 1], "k^", ms=5)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"travel {k + 1}", fontsize=8)
        ax.tick_params(labelsize=6)
        if k == 0:
            ax.legend(fontsize=6, loc="best")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def views_figure(views, labels, *, ncols: int = 4, title: str = ""):
    """Figures 2.12 / 2.13: camera views in a grid, one titled panel each.

    Parameters
    ----------
    views : sequence of ndarray, each (h, w) grey levels 0–255
    labels : sequence of str, one per view
    ncols : int
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        ``ceil(n / ncols)`` rows of ``min(n, ncols)`` axes; the unused ones are hidden.
    """
    from matplotlib.figure import Figure

    views = [np.asarray(v) for v in views]
    if len(labels) != len(views):
        raise InputError(f"views_figure: {len(views)} views but {len(labels)} labels")
    n = max(1, len(views))
    ncols = max(1, min(int(ncols), n))
    nrows = -(-n // ncols)
    aspect = views[0].shape[1] / views[0].shape[0] if views else 2.6
    fig = Figure(figsize=(ncols * 1.0 * min(aspect, 3.0) + 0.2, nrows * 1.25 + 0.4))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax, v, label in zip(axes.ravel(), views, labels, strict=False):
        ax.imshow(v, cmap="gray", vmin=0, vmax=255, interpolation="antialiased")
        ax.set_title(label, fontsize=7)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in axes.ravel()[len(views) :]:
        ax.set_visible(False)
    # fixed margins: tight_layout would cost more than drawing the images
    top = 1.0 - (0.45 if title else 0.25) / fig.get_figheight()
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=top, wspace=0.04,
                        hspace=0.3 / 1.0)  # fmt: skip
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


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
