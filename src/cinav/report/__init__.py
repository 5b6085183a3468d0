"""``cinav reproduce``: run the thesis's experiments chapter by chapter and save every number.

Each chapter is a function ``(*, seed, quick, data_dir) -> ChapterResult`` named in
:data:`CHAPTERS`; :func:`run_reproduce` runs them (one after another, or ``jobs`` at a time in
worker processes) and writes ``results.json`` and ``summary.md`` (per chapter and for the
whole run) and the run's ``index.html`` (:mod:`cinav.report.html`) as they finish. The
records (:class:`ChapterResult`, :class:`ChapterRun`, :class:`ReproduceResult`) live in
:mod:`cinav.report.chapter`.
"""

from cinav.report.chapter import ChapterResult, ChapterRun, ReproduceResult
from cinav.report.reproduce import CHAPTERS, run_reproduce

__all__ = ["CHAPTERS", "ChapterResult", "ChapterRun", "ReproduceResult", "run_reproduce"]
