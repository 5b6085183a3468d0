"""The ``reproduce`` main job: run the selected chapters and write their results as they finish.

Layout of the output folder::

    out_dir/
      results.json          the run (versions, seed, quick, timestamp) and every chapter
      summary.md            the run parameters, then each chapter's Markdown section
      index.html            the same as one self-contained page: tables, figures, configs
      <chapter>/results.json
      <chapter>/summary.md
      <chapter>/*.png       the chapter's figures, linked from both summaries

Every file is rewritten atomically after each chapter (:mod:`cinav.io.atomic`), so a run
that dies in chapter 3 keeps chapters 1–2 complete on disk, and the top-level files say
which chapter was running. A chapter that raises is recorded as failed and the run goes on.
"""

from __future__ import annotations

import importlib
import json
import platform
import re
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from cinav.errors import ConfigError
from cinav.io.atomic import atomic_write_bytes, atomic_write_json, atomic_write_text, to_jsonable
from cinav.report.chapter import ChapterResult
from cinav.report.html import render_index

__all__ = ["CHAPTERS", "ChapterFunction", "ChapterRun", "ReproduceResult", "run_reproduce"]

ChapterFunction = Callable[..., ChapterResult]
"""A chapter: called as ``fn(seed=seed, quick=quick)``, returns a :class:`ChapterResult`."""

CHAPTERS: dict[str, str] = {
    "lattice": "cinav.report.lattice_chapter:run_lattice_chapter",
    "optical-walks": "cinav.report.optical_walks_chapter:run_optical_walks_chapter",
    "places": "cinav.report.places_chapter:run_places_chapter",
    "egomotion": "cinav.report.egomotion_chapter:run_egomotion_chapter",
    "hose": "cinav.report.hose_chapter:run_hose_chapter",
}
"""Chapter name → ``"module:function"``, in the order a full run takes them.

Imported only when the chapter runs, so that a chapter's heavy dependencies cost nothing to
the others (and an import error fails that chapter alone).
"""

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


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
    """The outcome of :func:`run_reproduce`.

    Attributes
    ----------
    out_dir : pathlib.Path
    seed : int
    quick : bool
    timestamp : str
        Start of the run, UTC, ISO 8601.
    chapters : dict of str to ChapterRun
        In the order they ran.
    results_path, summary_path, index_path : pathlib.Path
        The top-level ``results.json``, ``summary.md`` and ``index.html``.
    """

    out_dir: Path
    seed: int
    quick: bool
    timestamp: str
    chapters: dict[str, ChapterRun] = field(default_factory=dict)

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


def run_reproduce(
    out_dir: str | Path,
    *,
    seed: int = 0,
    quick: bool = False,
    only: Iterable[str] | None = None,
    chapters: Mapping[str, str | ChapterFunction] | None = None,
    progress: Callable[[ChapterRun], None] | None = None,
) -> ReproduceResult:
    """Run the thesis's chapters and write their results under ``out_dir``.

    Parameters
    ----------
    out_dir : str or path-like
        Output folder, created if missing; files of an earlier run are overwritten.
    seed : int, default 0
        Passed to every chapter; the same seed gives the same numbers.
    quick : bool, default False
        Passed to every chapter: smaller sizes for a run of seconds (smoke tests, CI).
    only : iterable of str, optional
        Names of the chapters to run (in registry order); all of them if omitted.
    chapters : mapping of str to str or callable, optional
        The registry to use instead of :data:`CHAPTERS`: values are ``"module:function"``
        strings or the chapter functions themselves (tests inject fakes this way).
    progress : callable, optional
        Called with the chapter's :class:`ChapterRun` when it starts and when it ends.

    Returns
    -------
    ReproduceResult
        ``.failed`` lists the chapters that raised; the caller decides the exit code.

    Raises
    ------
    cinav.ConfigError
        If ``only`` names an unknown chapter, ``seed`` is not a non-negative integer, or
        ``out_dir`` cannot be created.

    Notes
    -----
    After each chapter, in this order: ``<name>/results.json`` (its results, config, title,
    elapsed seconds, or its error and traceback), ``<name>/summary.md``, then the top-level
    ``results.json``, ``summary.md`` and ``index.html`` — all atomically. A chapter that
    raises an :class:`Exception`, returns something other than a :class:`ChapterResult`, or
    returns results that cannot be written as JSON is recorded as failed; the others still
    run.
    """
    registry = CHAPTERS if chapters is None else chapters
    selected = _select(registry, only)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"reproduce: seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    quick = bool(quick)
    out = Path(out_dir)
    _make_folder(out)

    result = ReproduceResult(
        out_dir=out,
        seed=seed,
        quick=quick,
        timestamp=datetime.now(timezone.utc).isoformat(timespec="seconds"),
        chapters={name: ChapterRun(name) for name in selected},
    )
    _write_top(result, finished=None)
    for name in selected:
        run = result.chapters[name]
        run.status = "running"
        _write_top(result, finished=None)
        if progress is not None:
            progress(run)
        _run_chapter(run, registry[name], seed=seed, quick=quick)
        _write_chapter(out, run, seed=seed, quick=quick)
        _write_top(result, finished=None)
        if progress is not None:
            progress(run)
    _write_top(result, finished=datetime.now(timezone.utc).isoformat(timespec="seconds"))
    return result


def _select(registry: Mapping[str, Any], only: Iterable[str] | None) -> list[str]:
    known = list(registry)
    for name in known:
        if not isinstance(name, str) or not _NAME.match(name):
            raise ConfigError(
                f"reproduce: chapter name {name!r} is not usable as a folder name "
                "(letters, digits, '_', '-', '.')"
            )
    if only is None:
        return known
    if isinstance(only, str):
        only = [only]
    wanted = list(dict.fromkeys(only))
    unknown = [name for name in wanted if name not in registry]
    if unknown:
        raise ConfigError(
            f"reproduce: unknown chapter{'s' if len(unknown) > 1 else ''} "
            f"{', '.join(map(repr, unknown))}; known chapters: {', '.join(known) or '(none)'}"
        )
    if not wanted:
        raise ConfigError(
            f"reproduce: no chapter selected; known chapters: {', '.join(known) or '(none)'}"
        )
    return [name for name in known if name in wanted]


def _make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError as exc:
        raise ConfigError(f"reproduce: output folder {folder} exists and is not a folder") from exc
    except OSError as exc:
        raise ConfigError(
            f"reproduce: cannot create output folder {folder}: {exc.strerror or exc}"
        ) from exc


def _resolve(spec: str | ChapterFunction) -> ChapterFunction:
    if callable(spec):
        return spec
    module_name, sep, attr = str(spec).partition(":")
    if not sep or not module_name or not attr:
        raise ConfigError(f"reproduce: chapter {spec!r} must be written 'module:function'")
    return getattr(importlib.import_module(module_name), attr)


def _run_chapter(run: ChapterRun, spec: str | ChapterFunction, *, seed: int, quick: bool) -> None:
    start = time.perf_counter()
    try:
        out = _resolve(spec)(seed=seed, quick=quick)
        if not isinstance(out, ChapterResult):
            raise TypeError(
                f"chapter {run.name!r} returned {type(out).__name__}, expected ChapterResult"
            )
        # Fail the chapter now, not the writer later, if its numbers cannot go into JSON.
        try:
            json.dumps(to_jsonable({"results": out.results, "config": out.config}))
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"chapter {run.name!r} returned results that cannot be written as JSON: {exc}"
            ) from exc
    except Exception as exc:
        run.status = "failed"
        run.error_type = type(exc).__name__
        run.error_message = str(exc)
        run.traceback = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    else:
        run.status = "ok"
        run.result = out
        run.title = out.title or run.name
    run.elapsed_s = time.perf_counter() - start


#: Distributions whose versions a run records (those installed), beside cinav, Python, numpy.
RECORDED_PACKAGES = (
    "scipy",
    "scikit-learn",
    "scikit-image",
    "opencv-python-headless",
    "numba",
    "matplotlib",
    "pillow",
    "mujoco",
    "markdown-it-py",
)


def _package_versions() -> dict[str, str]:
    from importlib import metadata

    out = {}
    for name in RECORDED_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


def _versions() -> dict[str, Any]:
    from cinav import __version__

    return {
        "cinav_version": __version__,
        "python_version": platform.python_version(),
        "numpy_version": np.__version__,
        "platform": platform.platform(),
        "packages": _package_versions(),
    }


def _chapter_entry(run: ChapterRun) -> dict[str, Any]:
    entry: dict[str, Any] = {
        "title": run.title,
        "status": run.status,
        "elapsed_s": None if run.elapsed_s is None else round(run.elapsed_s, 3),
        "results": None,
        "config": None,
        "error": None,
    }
    if run.result is not None:
        entry["results"] = run.result.results
        entry["config"] = run.result.config
        entry["data_note"] = run.result.data_note
    if run.error_type is not None:
        entry["error"] = {"type": run.error_type, "message": run.error_message}
    return entry


def _write_chapter(out: Path, run: ChapterRun, *, seed: int, quick: bool) -> None:
    folder = out / run.name
    _make_folder(folder)
    doc = {"name": run.name, "seed": seed, "quick": quick, **_chapter_entry(run), **_versions()}
    if run.traceback is not None:
        doc["error"]["traceback"] = run.traceback
    figures = run.result.figures if run.result is not None else {}
    for name, data in figures.items():
        if "/" in name or "\\" in name or not name.endswith(".png"):
            raise ConfigError(f"chapter {run.name}: figure names must be plain *.png, got {name!r}")
        atomic_write_bytes(folder / name, data)
    atomic_write_json(folder / "results.json", to_jsonable(doc))
    atomic_write_text(folder / "summary.md", _chapter_md(run, heading="#") + "\n")
    run.folder = folder


def _write_top(result: ReproduceResult, *, finished: str | None) -> None:
    doc = {
        **_versions(),
        "seed": result.seed,
        "quick": result.quick,
        "timestamp": result.timestamp,
        "finished": finished,
        "complete": finished is not None,
        "failed": result.failed,
        "chapters": {name: _chapter_entry(run) for name, run in result.chapters.items()},
    }
    atomic_write_json(result.results_path, to_jsonable(doc))
    atomic_write_text(result.summary_path, _top_md(result, finished))
    atomic_write_text(
        result.index_path, render_index(result, versions=_versions(), finished=finished)
    )


def _top_md(result: ReproduceResult, finished: str | None) -> str:
    v = _versions()
    state = "finished " + finished if finished else "in progress"
    if finished and result.failed:
        state += f"; failed: {', '.join(result.failed)}"
    lines = [
        "# cinav reproduce",
        "",
        f"- cinav {v['cinav_version']}, Python {v['python_version']}, numpy {v['numpy_version']}",
        f"- seed: {result.seed}",
        f"- quick: {'yes' if result.quick else 'no'}",
        f"- started: {result.timestamp} ({state})",
        f"- chapters: {', '.join(result.chapters) or '(none)'}",
        "",
    ]
    for run in result.chapters.values():
        lines += [_chapter_md(run, heading="##").rstrip("\n"), ""]
    return "\n".join(lines)


def _chapter_md(run: ChapterRun, *, heading: str) -> str:
    seconds = "" if run.elapsed_s is None else f" in {run.elapsed_s:.1f} s"
    status = f"*Chapter `{run.name}`: {run.status}{seconds}.*"
    if run.status == "failed":
        return f"{heading} {run.title}: FAILED\n\n{status}\n\n```\n{run.error}\n```\n"
    if run.result is None:
        return f"{heading} {run.title}\n\n{status}\n"
    body = run.result.summary_md.strip()
    if body.startswith("#"):
        # The chapter wrote its own heading; keep its section as it is.
        return f"{body}\n\n{status}\n"
    return f"{heading} {run.title}\n\n{status}\n\n{body}\n"
