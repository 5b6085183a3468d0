"""cinav.io.atomic and cinav.report.reproduce: atomic writes, chapter runs, results on disk."""

from __future__ import annotations

import json
import os
import stat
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
