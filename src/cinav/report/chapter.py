"""The records of ``cinav reproduce``: what a chapter returns, what happened to it, the run.

:class:`ChapterResult` is a chapter function's return value; :class:`ChapterRun` what
happened to one chapter in a run (pending, running, ok or failed); :class:`ReproduceResult`
the whole run. They live apart from the code that writes them (:mod:`cinav.report.reproduce`)
and the code that renders them (:mod:`cinav.report.html`), so neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["ChapterResult", "ChapterRun", "ReproduceResult"]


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


@dataclass
class ChapterRun:
    """What happened to one chapter in a run.

    Attributes
    ----------
    name : str
        The registry name, also the chapter's folder under the output directory.
    status : {"pending", "running", "ok", "failed"}
    title : str
        The chapter's title (its name until the chapter has returned).
    elapsed_s : float or None
        Wall-clock seconds, once finished.
    result : ChapterResult or None
        The chapter's return value, if it succeeded.
    error_type, error_message : str or None
        The exception's class name and message, if it failed.
    traceback : str or None
        The formatted traceback, if it failed (saved in the chapter's ``results.json``).
    folder : pathlib.Path or None
        ``out_dir / name``, once the chapter's files are written.
    """

    name: str
    status: str = "pending"
    title: str = ""
    elapsed_s: float | None = None
    result: ChapterResult | None = None
    error_type: str | None = None
    error_message: str | None = None
    traceback: str | None = None
    folder: Path | None = None

    def __post_init__(self) -> None:
        if not self.title:
            self.title = self.name

    @property
    def error(self) -> str | None:
        """``"Type: message"``, or ``None`` if the chapter did not fail."""
        if self.error_type is None:
            return None
        return f"{self.error_type}: {self.error_message}" if self.error_message else self.error_type


@dataclass
class ReproduceResult:
    """The outcome of :func:`~cinav.report.run_reproduce`.

    Attributes
    ----------
    out_dir : pathlib.Path
    seed : int
    quick : bool
    timestamp : str
        Start of the run, UTC, ISO 8601.
    chapters : dict of str to ChapterRun
        In registry order, whatever order they ran in.
    data_dir : pathlib.Path or None
        The root of the optional real data that every chapter was given, or ``None``
        (the real-data rows are then left out).
    jobs : int
        How many chapters ran at once (1: one after another, in the calling process).
    results_path, summary_path, index_path : pathlib.Path
        The top-level ``results.json``, ``summary.md`` and ``index.html``.
    """

    out_dir: Path
    seed: int
    quick: bool
    timestamp: str
    chapters: dict[str, ChapterRun] = field(default_factory=dict)
    data_dir: Path | None = None
    jobs: int = 1

    @property
    def results_path(self) -> Path:
        return self.out_dir / "results.json"

    @property
    def summary_path(self) -> Path:
        return self.out_dir / "summary.md"

    @property
    def index_path(self) -> Path:
        return self.out_dir / "index.html"

    @property
    def failed(self) -> list[str]:
        """Names of the chapters that raised."""
        return [name for name, run in self.chapters.items() if run.status == "failed"]

    @property
    def ok(self) -> bool:
        """True when every chapter ran and none failed."""
        return all(run.status == "ok" for run in self.chapters.values())
