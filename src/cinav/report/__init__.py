"""``cinav reproduce``: run the thesis's experiments chapter by chapter and save every number.

Each chapter is a function ``(*, seed, quick) -> ChapterResult`` named in :data:`CHAPTERS`;
:func:`run_reproduce` runs them and writes ``results.json`` and ``summary.md`` (per chapter
and for the whole run) and the run's ``index.html`` (:mod:`cinav.report.html`) as it goes.
"""

from cinav.report.chapter import ChapterResult
from cinav.report.reproduce import CHAPTERS, ChapterRun, ReproduceResult, run_reproduce

__all__ = ["CHAPTERS", "ChapterResult", "ChapterRun", "ReproduceResult", "run_reproduce"]
