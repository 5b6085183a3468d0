"""cinav.io.atomic and cinav.report.reproduce: atomic writes, chapter runs, results on disk."""

from __future__ import annotations

import json
import os
import re
import stat
import time
from pathlib import Path

import numpy as np
import pytest

from cinav import ConfigError, DatasetError
from cinav.io import atomic as atomic_mod
from cinav.io import atomic_write_bytes, atomic_write_json, atomic_write_text, to_jsonable
from cinav.report import CHAPTERS, ChapterResult, run_reproduce


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# --- atomic writers -------------------------------------------------------------------------


def test_atomic_write_text_and_bytes_round_trip_and_replace(tmp_path):
    target = tmp_path / "a.md"
    assert atomic_write_text(target, "first ⊞\n") == target
    atomic_write_text(target, "second ⊟\n")
    assert target.read_text(encoding="utf-8") == "second ⊟\n"
    atomic_write_bytes(tmp_path / "b.bin", b"\x00\xff")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\xff"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.md", "b.bin"]


def test_atomic_write_json_converts_numpy(tmp_path):
    obj = {
        "f32": np.float32(0.25),
        "i64": np.int64(7),
        "b": np.bool_(True),
        "arr": np.arange(3),
        "mat": np.eye(2, dtype=np.float32),
        "nested": [(np.uint8(1), np.float64(2.5))],
        "path": Path("x") / "y",
    }
    path = atomic_write_json(tmp_path / "r.json", obj)
    back = json.loads(path.read_text())
    assert back == {
        "arr": [0, 1, 2],
        "b": True,
        "f32": 0.25,
        "i64": 7,
        "mat": [[1.0, 0.0], [0.0, 1.0]],
        "nested": [[1, 2.5]],
        "path": os.path.join("x", "y"),
    }
    assert type(back["i64"]) is int
    text = path.read_text()
    assert text.startswith('{\n  "arr"')  # indent 2, sorted keys
    assert text.endswith("}\n")


def test_to_jsonable_is_plain_python():
    out = to_jsonable({np.int32(1): {"v": np.array([[1.5]]), "s": {np.int8(2)}}})
    assert out == {1: {"v": [[1.5]], "s": [2]}}
    assert type(next(iter(out))) is int
    json.dumps(out)


def test_failed_json_serialisation_keeps_target_and_leaves_no_temp(tmp_path):
    target = tmp_path / "results.json"
    atomic_write_json(target, {"ok": 1})
    before = target.read_bytes()
    with pytest.raises(TypeError, match="object"):
        # The unserialisable value comes after plenty of good data: a streaming writer
        # would have truncated the target half-way.
        atomic_write_json(target, {"a": list(range(1000)), "z": object()})
    with pytest.raises(TypeError):
        atomic_write_json(target, {"c": np.complex128(1 + 2j)})
    assert target.read_bytes() == before
    assert _leftovers(tmp_path) == []


def test_failure_after_temp_file_created_keeps_target_and_removes_temp(tmp_path, monkeypatch):
    target = tmp_path / "summary.md"
    atomic_write_text(target, "old\n")

    def broken_fsync(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic_mod.os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="No space"):
        atomic_write_text(target, "new\n" * 10_000)
    monkeypatch.undo()
    assert target.read_text() == "old\n"
    assert _leftovers(tmp_path) == []


def test_atomic_writes_refuse_wrong_types(tmp_path):
    with pytest.raises(TypeError):
        atomic_write_text(tmp_path / "a", b"bytes")
    with pytest.raises(TypeError):
        atomic_write_bytes(tmp_path / "b", "text")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")
def test_atomic_write_respects_umask(tmp_path):
    old = os.umask(0o022)
    try:
        path = atomic_write_text(tmp_path / "a.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


# --- run_reproduce --------------------------------------------------------------------------


def _ok_chapter(name, calls=None):
    def run(*, seed, quick):
        if calls is not None:
            calls.append((name, seed, quick))
        return ChapterResult(
            name=name,
            title=f"Title of {name}",
            results={"score": np.float64(0.5) + seed, "table": np.arange(2)},
            summary_md=f"| metric | ours |\n|---|---|\n| {name} | {seed} |",
            config={"seed": seed, "quick": quick, "n": 3},
        )

    return run


def _raising_chapter(*, seed, quick):
    raise DatasetError("frame 7 of walk.npz has 3 channels, expected 1")


def test_reproduce_records_success_and_failure(tmp_path):
    calls = []
    chapters = {
        "first": _ok_chapter("first", calls),
        "broken": _raising_chapter,
        "third": _ok_chapter("third", calls),
    }
    out = tmp_path / "deep" / "out"
    res = run_reproduce(out, seed=4, quick=True, chapters=chapters)

    assert calls == [("first", 4, True), ("third", 4, True)]  # the failure did not stop the run
    assert res.failed == ["broken"]
    assert not res.ok
    assert list(res.chapters) == ["first", "broken", "third"]
    assert res.chapters["broken"].error_type == "DatasetError"
    assert res.results_path == out / "results.json"

    top = json.loads((out / "results.json").read_text())
    assert top["seed"] == 4 and top["quick"] is True
    assert top["cinav_version"] and top["python_version"] and top["numpy_version"]
    assert top["packages"]["scipy"] and top["packages"]["scikit-learn"]
    assert top["timestamp"].endswith("+00:00")
    assert top["complete"] is True
    assert top["failed"] == ["broken"]
    assert list(top["chapters"]) == ["broken", "first", "third"]  # sorted keys
    assert top["chapters"]["first"]["status"] == "ok"
    assert top["chapters"]["first"]["results"] == {"score": 4.5, "table": [0, 1]}
    assert top["chapters"]["first"]["config"] == {"seed": 4, "quick": True, "n": 3}
    assert top["chapters"]["broken"]["status"] == "failed"
    assert top["chapters"]["broken"]["error"] == {
        "type": "DatasetError",
        "message": "frame 7 of walk.npz has 3 channels, expected 1",
    }

    first = json.loads((out / "first" / "results.json").read_text())
    assert first["title"] == "Title of first"
    assert first["results"]["score"] == 4.5
    assert first["config"]["n"] == 3
    assert first["elapsed_s"] >= 0
    broken = json.loads((out / "broken" / "results.json").read_text())
    assert broken["error"]["type"] == "DatasetError"
    assert "Traceback" in broken["error"]["traceback"]
    assert "_raising_chapter" in broken["error"]["traceback"]

    summary = (out / "summary.md").read_text()
    assert summary.startswith("# cinav reproduce")
    assert "seed: 4" in summary
    assert "| first | 4 |" in summary and "| third | 4 |" in summary
    assert "broken: FAILED" in summary
    assert "DatasetError: frame 7 of walk.npz" in summary
    sections = [summary.index(f"## {t}") for t in ("Title of first", "broken", "Title of third")]
    assert sections == sorted(sections)
    assert "\n\n\n" not in summary
    assert "| first | 4 |" in (out / "first" / "summary.md").read_text()
    assert "DatasetError" in (out / "broken" / "summary.md").read_text()

    for folder in (out, out / "first", out / "broken", out / "third"):
        assert _leftovers(folder) == []


def test_each_chapter_is_on_disk_before_the_next_starts(tmp_path):
    out = tmp_path / "out"
    seen = {}

    def second(*, seed, quick):
        # Chapter 1's files and the top-level record are already complete and readable.
        seen["first"] = json.loads((out / "first" / "results.json").read_text())
        seen["top"] = json.loads((out / "results.json").read_text())
        seen["summary"] = (out / "summary.md").read_text()
        return _ok_chapter("second")(seed=seed, quick=quick)

    def third(*, seed, quick):
        raise KeyboardInterrupt  # not an Exception: the run really dies here

    chapters = {"first": _ok_chapter("first"), "second": second, "third": third}
    with pytest.raises(KeyboardInterrupt):
        run_reproduce(out, chapters=chapters)

    assert seen["first"]["status"] == "ok"
    assert seen["top"]["chapters"]["first"]["status"] == "ok"
    assert seen["top"]["chapters"]["second"]["status"] == "running"
    assert seen["top"]["chapters"]["third"]["status"] == "pending"
    assert "| first | 0 |" in seen["summary"]
    # After the crash chapters 1-2 survive, and the record says which one was running.
    top = json.loads((out / "results.json").read_text())
    assert top["complete"] is False
    assert top["chapters"]["second"]["results"]["score"] == 0.5
    assert top["chapters"]["third"]["status"] == "running"
    assert (out / "second" / "results.json").exists()
    assert not (out / "third").exists()
    assert _leftovers(out) == []


def test_only_selects_in_registry_order_and_rejects_unknown_names(tmp_path):
    calls = []
    chapters = {n: _ok_chapter(n, calls) for n in ("a", "b", "c")}
    res = run_reproduce(tmp_path / "o", only=["c", "a", "c"], chapters=chapters)
    assert [c[0] for c in calls] == ["a", "c"]
    assert res.ok and res.failed == []
    assert not (tmp_path / "o" / "b").exists()

    with pytest.raises(ConfigError, match=r"unknown chapter 'zz'; known chapters: a, b, c"):
        run_reproduce(tmp_path / "p", only=["a", "zz"], chapters=chapters)
    with pytest.raises(ConfigError, match="no chapter selected"):
        run_reproduce(tmp_path / "p", only=[], chapters=chapters)
    assert not (tmp_path / "p").exists()  # checked before anything is written


def test_default_registry_is_strings_and_names_the_lattice_chapter(tmp_path):
    assert CHAPTERS["lattice"] == "cinav.report.lattice_chapter:run_lattice_chapter"
    assert all(isinstance(v, str) and ":" in v for v in CHAPTERS.values())
    with pytest.raises(ConfigError, match="known chapters: lattice"):
        run_reproduce(tmp_path / "never", only=["nope"])
    assert not (tmp_path / "never").exists()


def test_string_specs_are_imported_lazily(tmp_path, monkeypatch):
    (tmp_path / "cinav_fake_chapter.py").write_text(
        "from cinav.report import ChapterResult\n"
        "def run(*, seed, quick):\n"
        "    return ChapterResult('x', 'Fake', {'seed': seed}, '## Fake\\n\\nbody')\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    chapters = {
        "fake": "cinav_fake_chapter:run",
        "missing": "cinav_no_such_module_xyz:run",
        "badspec": "no-colon-here",
    }
    res = run_reproduce(tmp_path / "out", seed=9, chapters=chapters)
    assert res.failed == ["missing", "badspec"]
    assert res.chapters["fake"].result.results == {"seed": 9}
    assert res.chapters["missing"].error_type == "ModuleNotFoundError"
    assert res.chapters["badspec"].error_type == "ConfigError"
    summary = (tmp_path / "out" / "summary.md").read_text()
    # A chapter that brings its own heading is not given a second one.
    assert summary.count("Fake") == 1


def test_bad_chapter_returns_are_failures_not_crashes(tmp_path):
    def not_a_result(*, seed, quick):
        return {"score": 1}

    def unserialisable(*, seed, quick):
        return ChapterResult("u", "U", {"model": object()}, "text")

    res = run_reproduce(
        tmp_path, chapters={"dict": not_a_result, "obj": unserialisable, "fine": _ok_chapter("f")}
    )
    assert res.failed == ["dict", "obj"]
    assert "expected ChapterResult" in res.chapters["dict"].error
    assert "cannot be written as JSON" in res.chapters["obj"].error
    top = json.loads((tmp_path / "results.json").read_text())
    assert top["chapters"]["fine"]["status"] == "ok"
    assert top["chapters"]["obj"]["results"] is None


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_seed_must_be_a_non_negative_int(tmp_path, seed):
    with pytest.raises(ConfigError, match="seed"):
        run_reproduce(tmp_path / "o", seed=seed, chapters={"a": _ok_chapter("a")})


def test_out_dir_that_is_a_file_is_a_config_error(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        run_reproduce(f, chapters={"a": _ok_chapter("a")})


def test_progress_sees_start_and_end(tmp_path):
    events = []
    run_reproduce(
        tmp_path,
        chapters={"a": _ok_chapter("a"), "b": _raising_chapter},
        progress=lambda run: events.append((run.name, run.status)),
    )
    assert events == [("a", "running"), ("a", "ok"), ("b", "running"), ("b", "failed")]


def test_chapter_figures_are_written_beside_the_results(tmp_path):
    from cinav.report.chapter import ChapterResult
    from cinav.report.reproduce import run_reproduce

    png = b"\x89PNG\r\n\x1a\nfake"

    def chapter(*, seed, quick):
        return ChapterResult("fig", "Figures", {"x": 1}, "text", figures={"a.png": png})

    res = run_reproduce(tmp_path / "out", chapters={"fig": chapter})
    assert not res.failed
    assert (tmp_path / "out" / "fig" / "a.png").read_bytes() == png


# --- the data root, passed explicitly -------------------------------------------------------


def _data_chapter(*, seed, quick, data_dir):
    return ChapterResult(
        "data", "Sees data", {"data_dir": None if data_dir is None else str(data_dir)}, "text"
    )


def test_data_dir_is_passed_to_every_chapter_that_takes_it(tmp_path, monkeypatch):
    root = tmp_path / "data"
    root.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.setenv("CINAV_SHARED_DATA", str(elsewhere))  # read by nobody below
    monkeypatch.chdir(tmp_path)
    chapters = {"data": _data_chapter, "old": _ok_chapter("old")}  # "old" takes no data_dir

    res = run_reproduce(tmp_path / "out", data_dir="data", chapters=chapters)  # relative
    assert res.ok
    assert res.data_dir == root.resolve()
    assert res.chapters["data"].result.results == {"data_dir": str(root.resolve())}
    top = json.loads((tmp_path / "out" / "results.json").read_text())
    assert top["data_dir"] == str(root.resolve())
    assert json.loads((tmp_path / "out" / "data" / "results.json").read_text())["data_dir"] == (
        str(root.resolve())
    )
    assert f"- data: {root.resolve()}" in (tmp_path / "out" / "summary.md").read_text()

    # No data root: the chapters are told so, whatever the environment says.
    res = run_reproduce(tmp_path / "none", chapters=chapters)
    assert res.chapters["data"].result.results == {"data_dir": None}
    assert json.loads((tmp_path / "none" / "results.json").read_text())["data_dir"] is None

    with pytest.raises(ConfigError, match="no such folder"):
        run_reproduce(tmp_path / "never", data_dir=tmp_path / "missing", chapters=chapters)
    assert not (tmp_path / "never").exists()


def test_the_report_chapters_take_the_data_root_and_not_the_environment(tmp_path, monkeypatch):
    import inspect

    from cinav.report import lattice_chapter, places_chapter
    from cinav.report.reproduce import _resolve

    for name, spec in CHAPTERS.items():
        assert "data_dir" in inspect.signature(_resolve(spec)).parameters, name
    # A data root without GardensPoint: the sections say where they looked ...
    root = tmp_path / "root"
    (root / "places" / "gardens_point_walking" / "day_left").mkdir(parents=True)
    assert str(root) in lattice_chapter._real_walk_section(True, root)["skipped"]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert str(empty) in places_chapter._gardens_point(True, empty)["skipped"]
    # ... and without one they skip, even with the environment pointing at real data.
    from conftest import shared_data_dir

    monkeypatch.setenv("CINAV_SHARED_DATA", str(shared_data_dir()))
    monkeypatch.chdir(tmp_path)
    assert "no data folder given" in lattice_chapter._real_walk_section(True, None)["skipped"]
    assert "no data folder given" in places_chapter._gardens_point(True, None)["skipped"]


# --- jobs: chapters in worker processes -----------------------------------------------------
# Worker processes are started fresh (spawn): the chapters below are module-level functions,
# imported by name in the worker, and report back only through their results and files.


def _fast_chapter(name, *, seed, quick, data_dir):
    marker = data_dir / f"{name}.pid"
    marker.write_text(str(os.getpid()))
    if (data_dir / "rendezvous").exists():
        # Wait for the other chapter to start: passes only if both run at the same time.
        other = data_dir / ("beta.pid" if name == "alpha" else "alpha.pid")
        for _ in range(1200):
            if other.exists():
                break
            time.sleep(0.05)
        else:
            raise TimeoutError(f"{other.name} never appeared: the chapters did not overlap")
    return ChapterResult(
        name,
        f"Fast {name}",
        {"score": np.float64(0.25) * (seed + 1), "table": np.arange(3), "quick": quick},
        f"## Fast {name}\n\n| metric | ours |\n|---|---|\n| {name} | {seed} |",
        config={"seed": seed, "quick": quick},
        figures={f"{name}.png": b"\x89PNG\r\n\x1a\n" + name.encode()},
        data_note="two fake chapters",
    )


def _alpha(*, seed, quick, data_dir):
    return _fast_chapter("alpha", seed=seed, quick=quick, data_dir=data_dir)


def _beta(*, seed, quick, data_dir):
    return _fast_chapter("beta", seed=seed, quick=quick, data_dir=data_dir)


def _dying_chapter(*, seed, quick):
    os._exit(3)  # as a segfault or the OOM killer would: no exception, no record


def _sleeping_chapter(*, seed, quick, data_dir):
    import tempfile

    with tempfile.TemporaryDirectory(dir=data_dir / "scratch") as tmp:
        (data_dir / "sleeping.pid").write_text(f"{os.getpid()} {tmp}")
        time.sleep(120)
    return ChapterResult("sleeping", "Never", {}, "")


def _strip_times(doc):
    """A record without what differs from run to run: seconds, clocks, jobs."""
    if isinstance(doc, dict):
        skip = {"elapsed_s", "timestamp", "finished", "jobs"}
        return {k: _strip_times(v) for k, v in doc.items() if k not in skip}
    if isinstance(doc, list):
        return [_strip_times(v) for v in doc]
    return doc


def _strip_seconds(text):
    return re.sub(r" in \d+\.\d s|started: .*|jobs: \d+", "", text)


def test_jobs_2_writes_the_same_records_as_jobs_1(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    chapters = {"alpha": _alpha, "beta": _beta}
    one = run_reproduce(tmp_path / "j1", seed=2, quick=True, data_dir=data, chapters=chapters)
    pids_1 = {n: int((data / f"{n}.pid").read_text()) for n in chapters}
    (data / "rendezvous").write_text("")
    two = run_reproduce(
        tmp_path / "j2", seed=2, quick=True, data_dir=data, chapters=chapters, jobs=2
    )
    pids_2 = {n: int((data / f"{n}.pid").read_text()) for n in chapters}

    assert one.ok and two.ok and (one.jobs, two.jobs) == (1, 2)
    assert pids_1 == {"alpha": os.getpid(), "beta": os.getpid()}  # in this process
    assert os.getpid() not in pids_2.values() and pids_2["alpha"] != pids_2["beta"]
    top_1 = json.loads((tmp_path / "j1" / "results.json").read_text())
    top_2 = json.loads((tmp_path / "j2" / "results.json").read_text())
    assert top_2["jobs"] == 2 and top_2["complete"] is True
    assert top_1["chapters"]["alpha"]["results"] == {
        "score": 0.75,
        "table": [0, 1, 2],
        "quick": True,
    }
    assert _strip_times(top_2) == _strip_times(top_1)
    for name in chapters:
        for f in ("results.json", "summary.md", f"{name}.png"):
            a = (tmp_path / "j1" / name / f).read_bytes()
            b = (tmp_path / "j2" / name / f).read_bytes()
            if f == "results.json":
                assert _strip_times(json.loads(b)) == _strip_times(json.loads(a))
            else:
                assert _strip_seconds(b.decode("latin-1")) == _strip_seconds(a.decode("latin-1"))
    summary_1 = (tmp_path / "j1" / "summary.md").read_text()
    summary_2 = (tmp_path / "j2" / "summary.md").read_text()
    assert "- jobs: 2" in summary_2
    assert _strip_seconds(summary_2) == _strip_seconds(summary_1)
    # The in-memory records match too, in registry order.
    assert list(two.chapters) == ["alpha", "beta"]
    assert two.chapters["beta"].result.figures == one.chapters["beta"].result.figures
    assert two.chapters["alpha"].folder == tmp_path / "j2" / "alpha"
    for out in (tmp_path / "j1", tmp_path / "j2"):
        assert not list(out.rglob("*.tmp"))


def test_a_chapter_failing_in_a_worker_is_recorded_as_in_process(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    chapters = {"alpha": _alpha, "broken": _raising_chapter, "dies": _dying_chapter}
    events = []
    res = run_reproduce(
        tmp_path / "out",
        data_dir=data,
        chapters=chapters,
        jobs=3,
        progress=lambda run: events.append((run.name, run.status)),
    )
    assert res.failed == ["broken", "dies"]
    assert res.chapters["alpha"].status == "ok"
    broken = res.chapters["broken"]
    assert broken.error == "DatasetError: frame 7 of walk.npz has 3 channels, expected 1"
    assert "Traceback" in broken.traceback and "_raising_chapter" in broken.traceback
    on_disk = json.loads((tmp_path / "out" / "broken" / "results.json").read_text())
    assert on_disk["error"]["type"] == "DatasetError"
    assert "_raising_chapter" in on_disk["error"]["traceback"]
    # The same failure in this process gives the same record, traceback included.
    alone = run_reproduce(tmp_path / "alone", chapters={"broken": _raising_chapter})
    assert broken.traceback == alone.chapters["broken"].traceback
    top = json.loads((tmp_path / "out" / "results.json").read_text())
    top_alone = json.loads((tmp_path / "alone" / "results.json").read_text())
    assert top["chapters"]["broken"]["error"] == top_alone["chapters"]["broken"]["error"]
    # A worker that dies without a word is a failed chapter too, with its exit code.
    dies = res.chapters["dies"]
    assert dies.error_type == "WorkerDied" and "exited with code 3" in dies.error_message
    assert dies.elapsed_s is not None and dies.elapsed_s >= 0
    assert top["chapters"]["dies"]["status"] == "failed"
    assert json.loads((tmp_path / "out" / "dies" / "results.json").read_text())["status"] == (
        "failed"
    )
    assert sorted(events) == sorted(
        [(n, "running") for n in chapters] + [("alpha", "ok"), ("broken", "failed"),
                                              ("dies", "failed")]
    )  # fmt: skip


def test_jobs_start_the_longest_chapters_first_and_keep_registry_order(tmp_path):
    # Fake chapters under the real chapters' names (registry order as in CHAPTERS).
    names = ["lattice", "places", "egomotion", "hose"]
    chapters = {n: _ok_chapter_module for n in names}
    starts = []

    def progress(run):
        if run.status == "running":
            starts.append(run.name)

    res = run_reproduce(tmp_path / "out", chapters=chapters, jobs=2, progress=progress)
    assert res.ok
    assert starts[:2] == ["egomotion", "places"] and starts[-1] == "lattice"
    assert list(res.chapters) == names
    top = json.loads((tmp_path / "out" / "results.json").read_text())
    assert sorted(top["chapters"]) == sorted(names)
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert [summary.index(f"`{n}`") for n in names] == sorted(
        summary.index(f"`{n}`") for n in names
    )


def _ok_chapter_module(*, seed, quick):
    return ChapterResult("any", "", {"seed": seed}, "body")


def test_interrupting_a_parallel_run_stops_the_workers_and_keeps_no_temporary_files(tmp_path):
    data = tmp_path / "data"
    (data / "scratch").mkdir(parents=True)
    # Started in this order (none is in LONGEST_FIRST): sleeping and alpha, then third.
    chapters = {"sleeping": _sleeping_chapter, "alpha": _alpha, "third": _alpha}

    def progress(run):
        # Once the sleeper sits inside its temporary folder, Ctrl-C the parent.
        if run.name == "alpha" and run.status == "ok":
            marker = data / "sleeping.pid"
            for _ in range(1200):
                if marker.exists():
                    break
                time.sleep(0.05)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_reproduce(tmp_path / "out", data_dir=data, chapters=chapters, jobs=2, progress=progress)
    pid, tmp = (data / "sleeping.pid").read_text().split()
    assert not Path(tmp).exists()  # the worker unwound its `with` before exiting
    assert list((data / "scratch").iterdir()) == []
    with pytest.raises(ProcessLookupError):
        os.kill(int(pid), 0)
    top = json.loads((tmp_path / "out" / "results.json").read_text())
    assert top["complete"] is False
    assert top["chapters"]["alpha"]["status"] == "ok"  # finished chapters are kept
    assert top["chapters"]["sleeping"]["status"] == "running"
    assert top["chapters"]["third"]["status"] == "pending"
    assert (tmp_path / "out" / "alpha" / "results.json").exists()
    assert not (tmp_path / "out" / "sleeping").exists()
    assert not list((tmp_path / "out").rglob("*.tmp"))


def test_jobs_must_be_positive_and_chapters_sendable(tmp_path):
    for jobs in (0, -1, 1.5, True, "2"):
        with pytest.raises(ConfigError, match="jobs must be a positive integer"):
            run_reproduce(tmp_path / "o", chapters={"a": _ok_chapter("a")}, jobs=jobs)
    local = {"a": _ok_chapter("a"), "b": _ok_chapter("b")}  # closures: not importable
    with pytest.raises(ConfigError, match="'a' cannot be sent to a worker process"):
        run_reproduce(tmp_path / "o", chapters=local, jobs=2)
    assert not (tmp_path / "o").exists()
    # One chapter, or jobs=1: no worker is needed, so closures are fine.
    assert run_reproduce(tmp_path / "p", chapters={"a": _ok_chapter("a")}, jobs=4).jobs == 1
    assert run_reproduce(tmp_path / "q", chapters=local, jobs=1).ok
