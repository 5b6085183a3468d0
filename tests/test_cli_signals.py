"""SIGTERM and SIGINT during a command leave only complete files (no hidden temporaries)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest


def _hidden_temporaries(root: Path) -> list[Path]:
    return [p for p in root.rglob(".*") if p.name.endswith((".tmp", ".old")) or ".tmp" in p.name]


def _interrupt_while_writing(args: list[str], root: Path, sig: int) -> subprocess.CompletedProcess:
    """Run ``python -m cinav ARGS``; send ``sig`` once a temporary appears under ``root``."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cinav", *args],
        cwd=root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if _hidden_temporaries(root):
                proc.send_signal(sig)
                break
            time.sleep(0.02)
        else:
            pytest.fail(f"no temporary appeared while {args} ran (rc {proc.returncode})")
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize(
    ("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["TERM", "INT"]
)
def test_simulate_optical_walk_interrupted_leaves_no_temporary(tmp_path, sig, code):
    args = ["simulate", "optical-walk", "--walk", "1", "--travels", "2", "--out", "walk"]
    done = _interrupt_while_writing(args, tmp_path, sig)
    assert "Traceback" not in done.stderr
    if done.returncode == 0:
        # Under load the signal can land after the last file was renamed into place, while
        # the interpreter shuts down: then the walk must be complete.
        assert (tmp_path / "walk" / "walk.json").is_file(), done.stdout
    else:
        assert done.returncode == code, done.stderr
    assert _hidden_temporaries(tmp_path) == []
    travels = sorted(p for p in (tmp_path / "walk").glob("*") if p.is_dir())
    for travel in travels:  # any travel that exists is complete
        assert (travel / "posiciones.txt").is_file()


def _rows(csv: Path) -> list[dict[str, str]]:
    import csv as csv_module

    with csv.open(newline="") as f:
        return list(csv_module.DictReader(f))


def test_sweep_interrupted_keeps_finished_cells_and_resumes(tmp_path):
    """SIGTERM after the first finished cell: exit 143, no temporaries, the finished cells
    kept in results.csv; running again skips them (never loses what it computed)."""
    spec = tmp_path / "s.yaml"
    spec.write_text(
        "experiment: eiha-count\nquick: true\n"
        "grid:\n  alpha: [1, 2, 3]\n  seed: [0, 1, 2, 3, 4, 5, 6, 7]\n"
    )
    args = ["sweep", "s.yaml", "--out", "S", "--workers", "1"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "cinav", *args],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    csv = tmp_path / "S" / "results.csv"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if csv.is_file() and _rows(csv):
                proc.send_signal(signal.SIGTERM)
                break
            time.sleep(0.05)
        else:
            pytest.fail(f"no finished cell before the sweep ended (rc {proc.returncode})")
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err[-2000:]
    assert "Traceback" not in err
    assert _hidden_temporaries(tmp_path) == []
    kept = _rows(csv)
    # 24 cells of well under a second each: enough that the signal lands before the last
    assert 1 <= len(kept) < 24
    assert all(row["status"] == "ok" for row in kept)
    again = subprocess.run(
        [sys.executable, "-m", "cinav", *args], cwd=tmp_path, capture_output=True, text=True
    )
    assert again.returncode == 0, again.stderr[-2000:]
    done = _rows(csv)
    assert len(done) == 24 and all(row["status"] == "ok" for row in done)
    # the cells finished before the signal are kept as they were, not run again
    first = {k: r for r in kept for k in [(r["alpha"], r["seed"])]}
    assert all(
        r["elapsed_s"] == first[(r["alpha"], r["seed"])]["elapsed_s"]
        for r in done
        if (r["alpha"], r["seed"]) in first
    )


@pytest.fixture(scope="module")
def tof_walk_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("tofwalk")
    subprocess.run(
        [sys.executable, "-m", "cinav", "simulate", "tof-walk", "--room", "125", "--path", "cw",
         "--max-frames", "150", "--out", str(root / "walk")],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    return root / "walk"


@pytest.mark.parametrize(
    ("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["TERM", "INT"]
)
def test_egomotion_run_interrupted_writes_no_half_result(tmp_path, tof_walk_dir, sig, code):
    """An egomotion run stopped mid-walk exits with the signal's code and one line, and
    leaves no estimate, config or temporary: the outputs are written once the walk is
    done, each atomically."""
    out = tmp_path / "est.tum"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cinav", "egomotion", "run", str(tof_walk_dir), "--out", str(out),
         "--method", "es"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        time.sleep(4.0)  # past the imports, into the walk (150 frames at ~30 frames/s)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in err
    if proc.returncode == 0:  # the walk finished before the signal: then it is complete
        rows = [r for r in out.read_text().splitlines() if r and not r.startswith("#")]
        assert len(rows) == 150
    else:
        assert proc.returncode == code, err
        assert len([r for r in err.splitlines() if r.strip()]) == 1, err
        assert not out.exists()
        assert not list(tmp_path.glob("est.tum*")), list(tmp_path.iterdir())
    assert _hidden_temporaries(tmp_path) == []


def test_reproduce_interrupted_leaves_a_complete_report_marked_incomplete(tmp_path):
    """SIGTERM during ``cinav reproduce``: exit 143 with one line; the report files that exist
    are whole (the JSON parses) and say the run is not complete; no temporary is left."""
    import json

    proc = subprocess.Popen(
        [sys.executable, "-m", "cinav", "reproduce", "--out", "r", "--quick", "--jobs", "1"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (tmp_path / "r" / "results.json").exists():
            time.sleep(0.1)
        time.sleep(1.0)  # into the first chapter
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in err
    assert proc.returncode == 143, err
    assert len([r for r in err.splitlines() if r.strip()]) == 1, err
    results = json.loads((tmp_path / "r" / "results.json").read_text())
    assert results["complete"] is False
    assert _hidden_temporaries(tmp_path) == []
