"""The ``reproduce`` main job: run the selected chapters and write their results as they finish.

Layout of the output folder::

    out_dir/
      results.json          the run (versions, seed, quick, data root, jobs, timestamp) and
                            every chapter
      summary.md            the run parameters, then each chapter's Markdown section
      index.html            the same as one self-contained page: tables, figures, configs
      <chapter>/results.json
      <chapter>/summary.md
      <chapter>/*.png       the chapter's figures, linked from both summaries

Every file is rewritten atomically after each chapter (:mod:`cinav.io.atomic`), so a run
that dies in chapter 3 keeps chapters 1–2 complete on disk, and the top-level files say
which chapter was running. A chapter that raises is recorded as failed and the run goes on.

With ``jobs > 1`` the chapters run at the same time, each in a fresh worker process of its
own (``spawn``: nothing is inherited from the parent's threads, numba's included), longest
first (:data:`LONGEST_FIRST`); the worker writes its chapter's folder, the parent the
top-level files, each as soon as a chapter finishes. The records keep the registry's order.
"""

from __future__ import annotations

import importlib
import inspect
import json
import multiprocessing
import pickle
import platform
import re
import signal
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from datetime import datetime, timezone
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_for_any
from multiprocessing.process import BaseProcess
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from cinav.errors import ConfigError
from cinav.io.atomic import atomic_write_bytes, atomic_write_json, atomic_write_text, to_jsonable
from cinav.report.chapter import ChapterResult, ChapterRun, ReproduceResult
from cinav.report.html import render_index

__all__ = ["CHAPTERS", "LONGEST_FIRST", "ChapterFunction", "run_reproduce"]

ChapterFunction = Callable[..., ChapterResult]
"""A chapter: called as ``fn(seed=seed, quick=quick, data_dir=data_dir)``, returns a
:class:`ChapterResult` (``data_dir`` only if its signature takes it)."""

CHAPTERS: dict[str, str] = {
    "lattice": "cinav.report.lattice_chapter:run_lattice_chapter",
    "optical-walks": "cinav.report.optical_walks_chapter:run_optical_walks_chapter",
    "places": "cinav.report.places_chapter:run_places_chapter",
    "egomotion": "cinav.report.egomotion_chapter:run_egomotion_chapter",
    "navigation": "cinav.report.navigation_chapter:run_navigation_chapter",
    "hose": "cinav.report.hose_chapter:run_hose_chapter",
}
"""Chapter name → ``"module:function"``, in the order a full run takes them.

Imported only when the chapter runs, so that a chapter's heavy dependencies cost nothing to
the others (and an import error fails that chapter alone).
"""

LONGEST_FIRST: tuple[str, ...] = (
    "egomotion",
    "places",
    "navigation",
    "optical-walks",
    "hose",
    "lattice",
)
"""The order in which ``jobs > 1`` starts the chapters: the longest first, so that the run
does not end waiting on one long chapter started last. Chapters not named here start after
these, in registry order."""

#: Seconds a worker gets to clean up (its temporary folders) after SIGTERM before SIGKILL.
STOP_GRACE_S = 30.0

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class _RunParams:
    """What every chapter of a run is given, and where its folder goes."""

    out_dir: Path
    seed: int
    quick: bool
    data_dir: Path | None


def run_reproduce(
    out_dir: str | Path,
    *,
    seed: int = 0,
    quick: bool = False,
    data_dir: str | PathLike[str] | None = None,
    jobs: int = 1,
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
    data_dir : str or path-like, optional
        Root of the optional real data (``places/gardens_point_walking``, ``tof/...``),
        passed to every chapter whose signature takes ``data_dir``; ``None`` leaves the
        real-data rows out. Nothing here or in the chapters reads the environment: the
        command line resolves the default (:func:`cinav.datasets.shared.default_data_dir`).
    jobs : int, default 1
        How many chapters run at once. 1 runs them one after another in this process;
        more runs each chapter in a worker process of its own (at most one per chapter).
    only : iterable of str, optional
        Names of the chapters to run (in registry order); all of them if omitted.
    chapters : mapping of str to str or callable, optional
        The registry to use instead of :data:`CHAPTERS`: values are ``"module:function"``
        strings or the chapter functions themselves (tests inject fakes this way). With
        ``jobs > 1`` a function must be importable by a fresh process (defined at the top
        of a module, not inside a function or ``__main__``).
    progress : callable, optional
        Called with the chapter's :class:`ChapterRun` when it starts and when it ends.

    Returns
    -------
    ReproduceResult
        ``.failed`` lists the chapters that raised; the caller decides the exit code.

    Raises
    ------
    cinav.ConfigError
        If ``only`` names an unknown chapter, ``seed`` is not a non-negative integer,
        ``jobs`` is not a positive integer, ``data_dir`` is not a folder, a chapter function
        cannot be sent to a worker process, or ``out_dir`` cannot be created.

    Notes
    -----
    After each chapter, in this order: ``<name>/results.json`` (its results, config, title,
    elapsed seconds, or its error and traceback), ``<name>/summary.md``, then the top-level
    ``results.json``, ``summary.md`` and ``index.html`` — all atomically. A chapter that
    raises an :class:`Exception`, returns something other than a :class:`ChapterResult`, or
    returns results that cannot be written as JSON is recorded as failed; the others still
    run. So is a chapter whose worker process dies (killed, out of memory).

    On an exception that is not an :class:`Exception` (``KeyboardInterrupt``, or the
    ``Terminated`` that :func:`cinav.cli.main` raises on SIGTERM) the run stops: running
    workers get SIGTERM, on which they unwind (removing their temporary files and folders)
    and exit; the finished chapters stay on disk, and the top-level files say which
    chapters were running.
    """
    registry = CHAPTERS if chapters is None else chapters
    selected = _select(registry, only)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"reproduce: seed must be a non-negative integer, got {seed!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ConfigError(f"reproduce: jobs must be a positive integer, got {jobs!r}")
    jobs = min(int(jobs), len(selected))
    if jobs > 1:
        _check_sendable(registry, selected)
    params = _RunParams(
        out_dir=Path(out_dir), seed=int(seed), quick=bool(quick), data_dir=_data_root(data_dir)
    )
    _make_folder(params.out_dir)

    result = ReproduceResult(
        out_dir=params.out_dir,
        seed=params.seed,
        quick=params.quick,
        timestamp=datetime.now(timezone.utc).isoformat(timespec="seconds"),
        chapters={name: ChapterRun(name) for name in selected},
        data_dir=params.data_dir,
        jobs=jobs,
    )
    _write_top(result, finished=None)
    if jobs == 1:
        _run_in_turn(result, registry, params, progress)
    else:
        _run_in_workers(result, registry, params, progress)
    _write_top(result, finished=datetime.now(timezone.utc).isoformat(timespec="seconds"))
    return result


def _run_in_turn(
    result: ReproduceResult,
    registry: Mapping[str, str | ChapterFunction],
    params: _RunParams,
    progress: Callable[[ChapterRun], None] | None,
) -> None:
    for name, run in result.chapters.items():
        _started(result, run, progress)
        _run_chapter(run, registry[name], params)
        _write_chapter(params, run)
        _finished(result, run, progress)


def _run_in_workers(
    result: ReproduceResult,
    registry: Mapping[str, str | ChapterFunction],
    params: _RunParams,
    progress: Callable[[ChapterRun], None] | None,
) -> None:
    context = multiprocessing.get_context("spawn")
    waiting = _schedule(list(result.chapters))
    running: dict[str, tuple[BaseProcess, Connection, float]] = {}
    try:
        while waiting or running:
            while waiting and len(running) < result.jobs:
                name = waiting.pop(0)
                _started(result, result.chapters[name], progress)
                receiver, sender = context.Pipe(duplex=False)
                worker: BaseProcess = context.Process(
                    target=_worker,
                    args=(sender, name, registry[name], params),
                    name=f"cinav-reproduce-{name}",
                )
                worker.start()
                sender.close()  # the worker holds the other end; EOF here means it is gone
                running[name] = (worker, receiver, time.perf_counter())
            ready = wait_for_any([conn for _, conn, _ in running.values()])
            for name in [n for n, (_, conn, _) in running.items() if conn in ready]:
                done, conn, start = running.pop(name)
                message = _receive(conn)
                conn.close()
                done.join()
                run = result.chapters[name]
                run.elapsed_s = time.perf_counter() - start  # the worker's own, if it sent one
                _take_message(run, message, done.exitcode, params)
                _finished(result, run, progress)
    except BaseException:
        _stop([process for process, _, _ in running.values()])
        raise


def _started(
    result: ReproduceResult, run: ChapterRun, progress: Callable[[ChapterRun], None] | None
) -> None:
    run.status = "running"
    _write_top(result, finished=None)
    if progress is not None:
        progress(run)


def _finished(
    result: ReproduceResult, run: ChapterRun, progress: Callable[[ChapterRun], None] | None
) -> None:
    _write_top(result, finished=None)
    if progress is not None:
        progress(run)


def _schedule(names: Sequence[str]) -> list[str]:
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    return sorted(names, key=lambda name: rank.get(name, len(rank)))  # stable: ties keep order


def _worker(conn: Connection, name: str, spec: str | ChapterFunction, params: _RunParams) -> None:
    """One chapter in a worker process: run it, write its folder, send its record back.

    Ctrl-C reaches the whole process group; the parent alone handles it and sends SIGTERM,
    which unwinds the chapter here (``with`` blocks and atomic writes clean up) and exits.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        run = ChapterRun(name, status="running")
        _run_chapter(run, spec, params)
        try:
            _write_chapter(params, run)
        except Exception as exc:
            # As in a run without workers, a failure to write the results stops the run.
            conn.send(("raised", exc))
        else:
            conn.send(("done", run))
    finally:
        conn.close()


def _exit_on_sigterm(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


def _receive(conn: Connection) -> tuple[Any, ...] | None:
    try:
        return conn.recv()
    except EOFError:
        return None  # the worker died before sending anything
    except Exception as exc:
        return ("unreadable", exc)


def _take_message(
    run: ChapterRun, message: tuple[Any, ...] | None, exitcode: int | None, params: _RunParams
) -> None:
    """Copy a worker's record into ``run`` (in place: callers may hold it)."""
    if message is not None and message[0] == "done":
        done: ChapterRun = message[1]
        for f in fields(ChapterRun):
            setattr(run, f.name, getattr(done, f.name))
        return
    if message is not None and message[0] == "raised":
        raise message[1]
    run.status = "failed"
    if message is None:
        if exitcode is not None and exitcode < 0:
            how = f"was killed by signal {-exitcode}"
        else:
            how = f"exited with code {exitcode}"
        run.error_type = "WorkerDied"
        run.error_message = (
            f"the worker process of chapter {run.name!r} {how} before it returned "
            "(its stderr may say why)"
        )
    else:
        exc = message[1]
        run.error_type = type(exc).__name__
        run.error_message = f"the record of chapter {run.name!r} could not be read back: {exc}"
    _write_chapter(params, run)


def _stop(processes: Sequence[BaseProcess]) -> None:
    """SIGTERM to every live worker, a grace period to unwind, then SIGKILL."""
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + STOP_GRACE_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


def _check_sendable(registry: Mapping[str, str | ChapterFunction], names: Sequence[str]) -> None:
    for name in names:
        spec = registry[name]
        if isinstance(spec, str):
            continue
        try:
            pickle.dumps(spec)
        except Exception as exc:
            raise ConfigError(
                f"reproduce: chapter {name!r} cannot be sent to a worker process ({exc}); "
                "give it as 'module:function' or a function defined at the top of a module, "
                "or run with jobs=1"
            ) from exc


def _data_root(data_dir: str | PathLike[str] | None) -> Path | None:
    if data_dir is None:
        return None
    root = Path(data_dir)
    if not root.is_dir():
        raise ConfigError(f"reproduce: data folder {root}: no such folder")
    # Absolute, so that the record says where the data were whatever the working directory.
    return root.resolve()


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


def _call_chapter(fn: ChapterFunction, params: _RunParams) -> Any:
    kwargs: dict[str, Any] = {"seed": params.seed, "quick": params.quick}
    if _takes_data_dir(fn):
        kwargs["data_dir"] = params.data_dir
    return fn(**kwargs)


def _takes_data_dir(fn: ChapterFunction) -> bool:
    """Whether ``fn`` accepts ``data_dir=`` (chapters written before it existed do not)."""
    try:
        parameters = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(
        p.kind is p.VAR_KEYWORD
        or (p.name == "data_dir" and p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD))
        for p in parameters
    )


def _run_chapter(run: ChapterRun, spec: str | ChapterFunction, params: _RunParams) -> None:
    start = time.perf_counter()
    try:
        out = _call_chapter(_resolve(spec), params)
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


def _write_chapter(params: _RunParams, run: ChapterRun) -> None:
    folder = params.out_dir / run.name
    _make_folder(folder)
    doc = {
        "name": run.name,
        "seed": params.seed,
        "quick": params.quick,
        "data_dir": _data_text(params.data_dir),
        **_chapter_entry(run),
        **_versions(),
    }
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
        "data_dir": _data_text(result.data_dir),
        "jobs": result.jobs,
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


def _data_text(data_dir: Path | None) -> str | None:
    return None if data_dir is None else str(data_dir)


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
        f"- data: {_data_text(result.data_dir) or 'none (real-data rows left out)'}",
        f"- jobs: {result.jobs}",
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
