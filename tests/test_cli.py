"""The ``cinav`` command line: version, reproduce, error handling and exit codes."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import cinav
from cinav import DatasetError
from cinav.cli import main
from cinav.report import ChapterResult
from cinav.report import reproduce as reproduce_mod


def _run_module(*args: str, cwd=None) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "200", "NO_COLOR": "1"}
    return subprocess.run(
        [sys.executable, "-m", "cinav", *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        cwd=cwd,
    )


def _good(*, seed, quick):
    return ChapterResult(
        name="good",
        title="A good chapter",
        results={"seed_seen": seed, "quick_seen": quick},
        summary_md="all fine",
        config={"seed": seed},
    )


def _bad(*, seed, quick):
    raise RuntimeError("the solver diverged")


@pytest.fixture
def fake_chapters(monkeypatch):
    chapters = {"good": _good, "bad": _bad}
    monkeypatch.setattr(reproduce_mod, "CHAPTERS", chapters)
    return chapters


def test_version(capsys):
    assert main(["--version"]) == 0
    out, err = capsys.readouterr()
    assert out == f"cinav {cinav.__version__}\n"
    assert err == ""


def test_version_via_python_m():
    proc = _run_module("--version")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"cinav {cinav.__version__}\n"


def test_reproduce_runs_chapters_and_exits_1_when_one_fails(tmp_path, capsys, fake_chapters):
    out = tmp_path / "res"
    rc = main(["reproduce", "--out", str(out), "--seed", "3", "--quick"])
    stdout, stderr = capsys.readouterr()
    assert rc == 1
    top = json.loads((out / "results.json").read_text())
    assert top["seed"] == 3 and top["quick"] is True
    assert top["chapters"]["good"]["results"] == {"seed_seen": 3, "quick_seen": True}
    assert top["chapters"]["bad"]["error"] == {
        "type": "RuntimeError",
        "message": "the solver diverged",
    }
    assert top["failed"] == ["bad"]
    assert json.loads((out / "good" / "results.json").read_text())["status"] == "ok"
    assert "RuntimeError: the solver diverged" in (out / "summary.md").read_text()
    assert not [p for p in out.rglob("*.tmp")]
    # A table of what ran and where it went, and one error line naming the failure.
    assert "good" in stdout and "bad" in stdout and "failed" in stdout
    assert str(out / "results.json") in stdout.replace("\n", "")
    assert stderr.strip().splitlines() == [
        f"cinav: error: 1 chapter(s) failed: bad (details in {out / 'summary.md'})"
    ]


def test_reproduce_only_and_success_exits_0(tmp_path, capsys, fake_chapters):
    out = tmp_path / "res"
    assert main(["reproduce", "-o", str(out), "--only", "good"]) == 0
    _, stderr = capsys.readouterr()
    assert stderr == ""
    top = json.loads((out / "results.json").read_text())
    assert list(top["chapters"]) == ["good"]
    assert top["seed"] == 0 and top["quick"] is False
    assert not (out / "bad").exists()

    # Several names: repeated or comma-separated.
    assert main(["reproduce", "-o", str(out), "--only", "bad,good"]) == 1
    assert main(["reproduce", "-o", str(out), "--only", "good", "--only", "bad"]) == 1
    assert sorted(json.loads((out / "results.json").read_text())["chapters"]) == ["bad", "good"]


def test_unknown_only_is_one_line_and_exit_1(tmp_path, capsys, fake_chapters):
    rc = main(["reproduce", "--out", str(tmp_path / "o"), "--only", "nope"])
    out, err = capsys.readouterr()
    assert rc == 1
    assert err.splitlines() == [
        "cinav: error: reproduce: unknown chapter 'nope'; known chapters: good, bad"
    ]
    assert out == ""
    assert not (tmp_path / "o").exists()


def test_cinav_error_inside_a_command_is_one_line(tmp_path, capsys, monkeypatch):
    def boom(*args, **kwargs):
        raise DatasetError("walk.npz: expected 8 entries per row,\n  found 7")

    monkeypatch.setattr(reproduce_mod, "run_reproduce", boom)
    rc = main(["reproduce", "--out", str(tmp_path)])
    _, err = capsys.readouterr()
    assert rc == 1
    assert err == "cinav: error: walk.npz: expected 8 entries per row, found 7\n"


def test_cinav_error_in_a_real_process_has_no_traceback(tmp_path):
    proc = _run_module("reproduce", "--out", str(tmp_path / "o"), "--only", "no-such-chapter")
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("cinav: error: reproduce: unknown chapter 'no-such-chapter'")
    assert "known chapters: lattice" in lines[0]


def test_usage_errors_keep_clicks_message_and_exit_2(tmp_path, capsys):
    assert main(["reproduce"]) == 2
    _, err = capsys.readouterr()
    assert "Usage: cinav reproduce" in err
    assert "Missing option '--out'" in err

    assert main(["reproduce", "--out", str(tmp_path), "--seed", "-1"]) == 2
    _, err = capsys.readouterr()
    assert "Invalid value for '--seed'" in err

    assert main(["no-such-command"]) == 2
    _, err = capsys.readouterr()
    assert "No such command" in err
    assert "Traceback" not in err


def test_help_exits_0(capsys):
    assert main(["reproduce", "--help"]) == 0
    out, _ = capsys.readouterr()
    assert "--quick" in out and "--only" in out and "--seed" in out
    assert "--jobs" in out and "--data" in out


def test_reproduce_lattice_end_to_end(tmp_path):
    pytest.importorskip("cinav.report.lattice_chapter")
    out = tmp_path / "tmp"
    proc = _run_module("reproduce", "--quick", "--only", "lattice", "--out", str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    top = json.loads((out / "results.json").read_text())
    assert "lattice" in top["chapters"]
    assert top["chapters"]["lattice"]["status"] == "ok"
    assert top["chapters"]["lattice"]["results"]
    assert (out / "lattice" / "results.json").exists()
    assert (out / "summary.md").read_text().startswith("# cinav reproduce")


def test_reproduce_data_option(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CINAV_SHARED_DATA", "")
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--data", str(tmp_path / "no")]) == 1
    assert capsys.readouterr().err == f"cinav: error: --data {tmp_path / 'no'}: no such folder\n"
    assert not (tmp_path / "o").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    code = main(
        ["reproduce", "--quick", "--only", "lattice", "--out", str(tmp_path / "o"),
         "--data", str(empty)]
    )  # fmt: skip
    assert code == 0
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    assert "skipped" in doc["chapters"]["lattice"]["results"]["real_walk"]
    assert doc["data_dir"] == str(empty.resolve())
    assert os.environ["CINAV_SHARED_DATA"] == ""  # the command passes the root, never sets it


def _sees_data(*, seed, quick, data_dir):
    return ChapterResult(
        "data", "Data", {"data_dir": None if data_dir is None else str(data_dir)}, ""
    )


@pytest.mark.parametrize("jobs", [["-j", "1"], []])  # [] : one per core
def test_reproduce_passes_the_data_root_down(tmp_path, monkeypatch, capsys, jobs):
    monkeypatch.setattr(reproduce_mod, "CHAPTERS", {"data": _sees_data, "good": _good})
    root = tmp_path / "root"
    root.mkdir()
    # The default root comes from the environment, read once by the command ...
    monkeypatch.setenv("CINAV_SHARED_DATA", str(root))
    assert main(["reproduce", "-o", str(tmp_path / "a"), *jobs]) == 0
    top = json.loads((tmp_path / "a" / "results.json").read_text())
    assert top["data_dir"] == str(root.resolve())
    assert top["chapters"]["data"]["results"] == {"data_dir": str(root.resolve())}
    assert top["jobs"] == (1 if jobs[1:] == ["1"] else min(2, os.cpu_count() or 1))
    index = (tmp_path / "a" / "index.html").read_text()
    assert f"<dt>data</dt><dd>{root.resolve()}</dd>" in index
    # ... and --data wins over it.
    other = tmp_path / "other"
    other.mkdir()
    assert main(["reproduce", "-o", str(tmp_path / "b"), "--data", str(other), *jobs]) == 0
    top = json.loads((tmp_path / "b" / "results.json").read_text())
    assert top["chapters"]["data"]["results"] == {"data_dir": str(other.resolve())}
    # No root anywhere: recorded as null, shown as none.
    monkeypatch.setenv("CINAV_SHARED_DATA", str(tmp_path / "missing"))
    assert main(["reproduce", "-o", str(tmp_path / "c"), *jobs]) == 0
    top = json.loads((tmp_path / "c" / "results.json").read_text())
    assert top["data_dir"] is None and top["chapters"]["data"]["results"] == {"data_dir": None}
    assert "<dt>data</dt><dd>none</dd>" in (tmp_path / "c" / "index.html").read_text()


def test_reproduce_jobs_must_be_positive(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--jobs", "0"]) == 2
    assert "Invalid value for '--jobs'" in capsys.readouterr().err


_FAKE_CHAPTERS = """
import os, tempfile, time
from cinav.report import ChapterResult

def quick(*, seed, quick, data_dir):
    return ChapterResult("quick", "Quick", {"pid": os.getpid()}, "text")

def sleepy(*, seed, quick, data_dir):
    with tempfile.TemporaryDirectory(dir=data_dir / "scratch") as tmp:
        (data_dir / "sleepy.pid").write_text(f"{os.getpid()} {tmp}")
        time.sleep(120)
"""

_WITH_FAKE_REGISTRY = (
    "import sys; import cinav.report.reproduce as r; "
    "r.CHAPTERS = {'sleepy': 'cinav_fake_chapters:sleepy', 'quick': 'cinav_fake_chapters:quick'}; "
    "from cinav.cli import main; sys.exit(main(sys.argv[1:]))"
)


def _status(out, name):
    try:  # written atomically: either absent or complete
        return json.loads((out / "results.json").read_text())["chapters"][name]["status"]
    except FileNotFoundError:
        return None


def test_sigterm_stops_a_parallel_reproduce_and_keeps_the_finished_chapters(tmp_path):
    import signal
    import time

    (tmp_path / "cinav_fake_chapters.py").write_text(_FAKE_CHAPTERS)
    data, out = tmp_path / "data", tmp_path / "out"
    (data / "scratch").mkdir(parents=True)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.Popen(
        [sys.executable, "-c", _WITH_FAKE_REGISTRY, "reproduce", "-o", str(out), "--data",
         str(data), "--jobs", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    try:
        for _ in range(1200):  # one chapter finished and recorded, one inside its chapter
            if (data / "sleepy.pid").exists() and _status(out, "quick") == "ok":
                break
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    pid, tmp = (data / "sleepy.pid").read_text().split()
    assert not os.path.exists(tmp) and list((data / "scratch").iterdir()) == []
    with pytest.raises(ProcessLookupError):
        os.kill(int(pid), 0)  # the worker is gone, not orphaned
    top = json.loads((out / "results.json").read_text())
    assert top["complete"] is False
    assert top["chapters"]["quick"]["status"] == "ok"
    assert top["chapters"]["sleepy"]["status"] == "running"
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]
