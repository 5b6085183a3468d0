"""Markdown tables for the readable summaries of ``cinav reproduce``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["fmt", "table"]


def fmt(v: Any) -> str:
    """One table cell: ``—`` for None, yes/no for booleans, 3 significant digits for floats."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def _cell(text: str) -> str:
    """A table cell's text with its pipes escaped (``max |Σa − 1|`` would split the cell)."""
    return text.replace("|", "\\|")


def table(rows: Sequence[dict[str, Any]], cols: Sequence[tuple[str, str]]) -> str:
    """A Markdown table of ``rows`` with ``cols = [(key, title), ...]``."""
    head = "| " + " | ".join(_cell(title) for _, title in cols) + " |"
    sep = "|" + "|".join("---" for _ in cols) + "|"
    body = ["| " + " | ".join(_cell(fmt(r.get(key))) for key, _ in cols) + " |" for r in rows]
    return "\n".join([head, sep, *body])
