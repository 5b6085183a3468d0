"""What one chapter of ``cinav reproduce`` returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["ChapterResult"]


@dataclass
class ChapterResult:
    """The outcome of one chapter of the reproduction.

    Attributes
    ----------
    name : str
        Short machine name (``"lattice"``), used as the key in ``results.json`` and as the
        folder name under the output directory.
    title : str
        Human title ("Lattice computing (appendix A)").
    results : dict
        JSON-serialisable numbers: every table the chapter regenerates, each with the
        thesis's figures beside ours where the thesis has them.
    summary_md : str
        A readable Markdown section (tables with ours vs the thesis's numbers).
    config : dict
        The parameters the chapter ran with (seed, sizes), saved so a run can be repeated.
    figures : dict
        File name (``"staircase_walk01.png"``) → PNG bytes; written beside the chapter's
        results and linked from its summary.
    data_note : str, default ""
        One sentence saying how the data differ from the thesis's (simulated instead of
        recorded walks, another data set); shown as a banner in ``index.html``. Empty when
        the chapter runs on the thesis's own data or says nothing.
    """

    name: str
    title: str
    results: dict[str, Any]
    summary_md: str
    config: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, bytes] = field(default_factory=dict)
    data_note: str = ""
