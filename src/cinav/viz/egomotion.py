"""Egomotion figures (thesis figures 3.8–3.11): paths on the floor and the error along them."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = ["error_figure", "path_figure", "plot_error_along_path", "plot_paths"]

_STYLE: dict[str, dict[str, object]] = {
    "true": dict(color="0.3", lw=2.5, alpha=0.5),
    "odometry": dict(color="tab:gray", ls="--"),
}


def plot_paths(ax, paths: Mapping[str, np.ndarray], *, title: str | None = None):
    """Draw planar paths ``name → (n, 3)`` (x mm, y mm, θ) in metres on ``ax``."""
    for name, p in paths.items():
        q = np.asarray(p, dtype=float)
        ax.plot(q[:, 0] / 1000, q[:, 1] / 1000, label=name, **_STYLE.get(name, {"lw": 1.2}))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7)
    return ax


def plot_error_along_path(ax, errors: Mapping[str, np.ndarray], *, title: str | None = None):
    """Draw the position error (m) of each path against the frame number (figure 3.11)."""
    for name, e in errors.items():
        ax.plot(np.arange(len(e)), e, label=name, **_STYLE.get(name, {"lw": 1.2}))
    ax.set_xlabel("frame")
    ax.set_ylabel("position error (m)")
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7)
    return ax


def _fig(n: int, size=(5.0, 4.2)):
    # a Figure of its own, not pyplot's: a library must not pick the process's backend
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size[0] * n, size[1]))
    axes = fig.subplots(1, n, squeeze=False)
    return fig, axes.ravel()


def path_figure(panels: list[tuple[str, Mapping[str, np.ndarray]]]):
    """One panel of :func:`plot_paths` per ``(title, paths)``."""
    fig, axes = _fig(len(panels))
    for ax, (title, paths) in zip(axes, panels, strict=True):
        plot_paths(ax, paths, title=title)
    fig.tight_layout()
    return fig


def error_figure(title: str, errors: Mapping[str, np.ndarray]):
    """A single :func:`plot_error_along_path` figure."""
    fig, axes = _fig(1, size=(7.0, 4.0))
    plot_error_along_path(axes[0], errors, title=title)
    fig.tight_layout()
    return fig
