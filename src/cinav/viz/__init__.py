"""Figures (matplotlib, axes first, no files): the thesis's plots regenerated.

Functions draw on a given :class:`matplotlib.axes.Axes`; :func:`png_bytes` renders a figure
for the report, which writes it.
"""

from cinav.viz.staircase import plot_staircase, png_bytes, staircase_figure

__all__ = ["plot_staircase", "png_bytes", "staircase_figure"]
