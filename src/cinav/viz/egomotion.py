"""Egomotion figures: the sensor and its codebooks (thesis figures 3.2–3.6), paths on the floor
and the error along them (figures 3.8–3.11)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = [
    "cloud_figure",
    "codebook_figure",
    "error_figure",
    "overlap_figure",
    "path_figure",
    "plot_cloud",
    "plot_error_along_path",
    "plot_paths",
    "sensor_images_figure",
]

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


def sensor_images_figure(amplitude: np.ndarray, distance: np.ndarray, *, title: str = ""):
    """Intensity and distance images of one ToF frame, side by side (figure 3.2).

    ``amplitude`` and ``distance`` are the (144, 176) frames of appendix E.2 (counts, mm),
    shown as the camera sees them (raw frame, as stored).
    """
    fig, axes = _fig(2, size=(4.2, 3.6))
    a = np.asarray(amplitude, dtype=float)
    d = np.asarray(distance, dtype=float) / 1000.0
    im0 = axes[0].imshow(np.log1p(a), cmap="gray")
    axes[0].set_title("near-infrared intensity (log counts)", fontsize=9)
    fig.colorbar(im0, ax=axes[0], fraction=0.046)
    im1 = axes[1].imshow(d, cmap="jet", vmin=0.0, vmax=7.5)
    axes[1].set_title("distance (m; 7.5 m ambiguity range)", fontsize=9)
    fig.colorbar(im1, ax=axes[1], fraction=0.046)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_cloud(ax, points: np.ndarray, *, color=None, size: float = 0.5, title: str | None = None):
    """Scatter a (k, 3) cloud in mm (x right, y down, z forward: the upright camera frame)
    on a 3-D ``ax``, drawn in metres with the optical axis into the picture."""
    q = np.asarray(points, dtype=float) / 1000.0
    if color is None:  # coloured by depth, as the thesis's figures 3.3 and 3.4
        ax.scatter(q[:, 0], q[:, 2], -q[:, 1], c=q[:, 2], s=size, cmap="viridis",
                   depthshade=False)  # fmt: skip
    else:
        ax.scatter(q[:, 0], q[:, 2], -q[:, 1], color=color, s=size, depthshade=False)
    ax.set_xlabel("x, right (m)", fontsize=8)
    ax.set_ylabel("z, forward (m)", fontsize=8)
    ax.set_zlabel("up (m, from the camera)", fontsize=8)
    ax.view_init(elev=20, azim=-60)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def _fig3d(n: int, size=(4.6, 4.2)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size[0] * n, size[1]))
    axes = [fig.add_subplot(1, n, k + 1, projection="3d") for k in range(n)]
    return fig, axes


def cloud_figure(panels: list[tuple[str, np.ndarray]]):
    """One 3-D panel per ``(title, cloud)``: the cloud before and after the reliability
    filter (figures 3.3 and 3.4)."""
    fig, axes = _fig3d(len(panels))
    for ax, (title, cloud) in zip(axes, panels, strict=True):
        plot_cloud(ax, cloud, title=title)
    fig.tight_layout()
    return fig


def codebook_figure(
    cloud: np.ndarray,
    som_codebook: np.ndarray,
    som_shape: tuple[int, int],
    ng_codebook: np.ndarray,
):
    """The filtered cloud quantised by a SOM grid and by Neural Gas (figures 3.5 and 3.6).

    The SOM's nodes are joined along its grid (rows × cols, row-major); the Neural Gas
    codevectors have no topology and are drawn as points.
    """
    fig, axes = _fig3d(2)
    rows, cols = som_shape
    for ax in axes:
        plot_cloud(ax, cloud, color="0.75", size=0.2)
    g = np.asarray(som_codebook, dtype=float).reshape(rows, cols, 3) / 1000.0
    for line in (*g, *g.transpose(1, 0, 2)):
        axes[0].plot(line[:, 0], line[:, 2], -line[:, 1], color="tab:red", lw=0.6)
    axes[0].set_title(f"Fig. 3.5: SOM, a {rows}×{cols} grid", fontsize=9)
    ng = np.asarray(ng_codebook, dtype=float) / 1000.0
    axes[1].scatter(ng[:, 0], ng[:, 2], -ng[:, 1], color="tab:red", s=6, depthshade=False)
    axes[1].set_title(f"Fig. 3.6: Neural Gas, {len(ng)} codevectors", fontsize=9)
    fig.tight_layout()
    return fig


def overlap_figure(points: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]]):
    """Per-step translation and heading errors against the overlap of the two frames.

    ``points``: label → ``(overlap, translation error mm, |heading error| degrees)``, one
    entry per step. The thesis's 50 % overlap (3.3) is marked.
    """
    fig, axes = _fig(2, size=(4.8, 4.0))
    for label, (ov, trans, head) in points.items():
        axes[0].scatter(100 * np.asarray(ov), trans, s=6, label=label, alpha=0.7)
        axes[1].scatter(100 * np.asarray(ov), head, s=6, label=label, alpha=0.7)
    for ax, what in zip(axes, ("translation error (mm)", "|heading error| (°)"), strict=True):
        ax.axvline(50, color="0.4", ls="--", lw=1)
        ax.set_xlabel("overlap of consecutive frames (%)")
        ax.set_ylabel(what)
        ax.set_yscale("symlog", linthresh=10 if "mm" in what else 1)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=7, title="frames", title_fontsize=7)
    axes[0].set_title("ES per-step error vs overlap (3.3: < 50 % fails)", fontsize=9)
    fig.tight_layout()
    return fig
