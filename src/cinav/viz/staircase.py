"""The staircase plot of topological localisation (thesis figures 2.6, 2.9 and 2.20).

The recognised map position (or landmark) of every frame against the frame number: a clean
staircase means each place is recognised steadily once reached; −1 marks "none" and 0
"multiple" in the dual-LHAM plots (figures 2.6 and 2.9).
"""

from __future__ import annotations

import io
import sys
from collections.abc import Sequence

import numpy as np

__all__ = ["plot_staircase", "png_bytes", "staircase_figure"]


def plot_staircase(
    ax,
    recognised: Sequence[int],
    *,
    truth: Sequence[int] | None = None,
    title: str | None = None,
    ylabel: str = "recognised position",
):
    """Draw a recognition sequence as points (and the ground truth as a line) on ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    recognised : sequence of int
        Per frame: the recognised position/landmark (≥ 1 or ≥ 0), −1 for none, 0 for
        multiple in the LHAM convention.
    truth : sequence of int, optional
        The ground-truth position of every frame, drawn as a grey step line.
    """
    r = np.asarray(recognised)
    frames = np.arange(r.size)
    if truth is not None:
        ax.step(frames, np.asarray(truth), where="post", color="0.6", lw=1.5, label="truth")
    ax.plot(frames, r, ".", ms=3, color="tab:blue", label="recognised")
    ax.set_xlabel("frame")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    return ax


def staircase_figure(panels: Sequence[tuple[str, Sequence[int], Sequence[int] | None]], *,
                     ylabel: str = "recognised position", ncols: int = 3):  # fmt: skip
    """A figure with one staircase panel per ``(title, recognised, truth)``.

    A plain :class:`matplotlib.figure.Figure`, not a pyplot one: no backend is chosen and
    nothing is registered with pyplot, so drawing it changes no process-wide state.
    """
    from matplotlib.figure import Figure

    n = max(1, len(panels))
    ncols = min(ncols, n)
    nrows = int(np.ceil(n / ncols))
    fig = Figure(figsize=(4.2 * ncols, 2.8 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax, (title, rec, truth) in zip(axes.ravel(), panels, strict=False):
        plot_staircase(ax, rec, truth=truth, title=title, ylabel=ylabel)
    for ax in axes.ravel()[len(panels) :]:
        ax.set_visible(False)
    fig.tight_layout()
    return fig


def png_bytes(fig, *, dpi: int = 110) -> bytes:
    """Render ``fig`` to PNG bytes (deterministic metadata).

    A figure made with pyplot is closed afterwards (pyplot would keep it alive); a plain
    :class:`~matplotlib.figure.Figure` needs no closing, and pyplot is not imported for it.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close(fig)
    return buf.getvalue()
