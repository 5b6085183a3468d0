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
    assert done.returncode == code, done.stderr
    assert "Traceback" not in done.stderr
    assert _hidden_temporaries(tmp_path) == []
    travels = sorted(p for p in (tmp_path / "walk").glob("*") if p.is_dir())
    for travel in travels:  # any travel that exists is complete
        assert (travel / "posiciones.txt").is_file()
