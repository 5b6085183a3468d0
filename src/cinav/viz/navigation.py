"""The navigation result on the floor plan: paths, places and accepted loop closures."""

from __future__ import annotations

import numpy as np

__all__ = ["plan_png"]


def plan_png(result, paths: dict, start) -> bytes:
    """PNG of the paths and the places on the floor plan (the walk's start pose placed on it)."""
    import io

    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 6))
    ax = fig.add_subplot()
    to_plan = _to_plan(start)
    if start is not None:
        from cinav.simulate.building import floor3

        for s in floor3().segments:
            if s.kind in ("wall", "window", "lintel", "door"):
                ax.plot([s.a[0], s.b[0]], [s.a[1], s.b[1]], color="0.6", lw=0.8)
    styles = {
        "reference": ("k", "-"),
        "odometry": ("tab:red", ":"),
        "egomotion": ("tab:orange", "--"),
        "fused": ("tab:blue", "-"),
        "slam": ("tab:green", "-"),
    }
    for name, p in paths.items():
        q = to_plan(p)
        c, ls = styles.get(name, ("0.3", "-"))
        ax.plot(q[:, 0], q[:, 1], color=c, ls=ls, lw=1.2, label=name)
    best = paths.get("slam", paths["fused"])
    pl = to_plan(best[result.place_frames])
    ax.plot(pl[:, 0], pl[:, 1], "o", ms=3, color="tab:green", label="places")
    for lc in result.loops:
        if lc.accepted:
            ab = to_plan(best[[lc.place_frame, lc.frame]])
            ax.plot(ab[:, 0], ab[:, 1], color="tab:purple", lw=0.6)
    allq = np.vstack([to_plan(p) for p in paths.values()])
    lo, hi = allq.min(axis=0) - 1.5, allq.max(axis=0) + 1.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="best")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return buf.getvalue()


def _to_plan(start):
    """Start-frame poses (n, 3) → plan coordinates (n, 2) with the walk's start pose."""
    if start is None:
        return lambda p: np.asarray(p)[:, :2]
    c, s = np.cos(start[2]), np.sin(start[2])

    def f(p):
        p = np.asarray(p)
        return np.column_stack(
            [start[0] + c * p[:, 0] - s * p[:, 1], start[1] + s * p[:, 0] + c * p[:, 1]]
        )

    return f
