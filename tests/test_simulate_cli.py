"""``cinav simulate optical-walk``: a thin command over simulate_walk, one-line errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from cinav.cli import main


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--walk", "9"], "cinav: error: walk must be 1..5 (thesis appendix D.3), got 9"),
        (["--walk", "2", "--travels", "7"], "cinav: error: travels must be 1..6, got 7"),
        (["--walk", "2", "--travels", "0"], "cinav: error: travels must be 1..6, got 0"),
        (["--walk", "2", "--seed", "-1"], "cinav: error: seed must be ≥ 0, got -1"),
        (["--walk", "2", "--max-frames", "0"], "cinav: error: max_frames must be ≥ 1, got 0"),
    ],
)
def test_bad_options_are_one_line_and_exit_1(tmp_path, capsys, args, message):
    out = tmp_path / "w"
    rc = main(["simulate", "optical-walk", *args, "--out", str(out)])
    stdout, stderr = capsys.readouterr()
    assert rc == 1
    assert stderr.splitlines() == [message]
    assert stdout == ""
    assert not out.exists()


def test_walk_9_in_a_real_process_has_no_traceback(tmp_path):
    env = {**os.environ, "COLUMNS": "200", "NO_COLOR": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "cinav", "simulate", "optical-walk", "--walk", "9", "--out",
         str(tmp_path / "w")],
        capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip
    assert proc.returncode == 1
    assert proc.stderr.splitlines() == [
        "cinav: error: walk must be 1..5 (thesis appendix D.3), got 9"
    ]


def test_writes_a_short_walk_and_prints_a_summary(tmp_path, capsys):
    pytest.importorskip("cinav.datasets.optical_walk")
    out = tmp_path / "walk05"
    args = ["simulate", "optical-walk", "--walk", "5", "--travels", "2", "--out", str(out)]
    assert main([*args, "--seed", "4", "--max-frames", "3"]) == 0
    stdout, stderr = capsys.readouterr()
    assert stderr == ""
    assert "01: 3 frames" in stdout and "02: 3 frames" in stdout
    assert "walk 05 (Hall 2), seed 4: 2 travels, 6 frames" in stdout
    assert str(out / "walk.json") in stdout
    meta = json.loads((out / "walk.json").read_text())
    assert meta["seed"] == 4 and meta["parameters"]["max_frames"] == 3
    assert sorted(p.name for p in (out / "02").iterdir()) == [
        "imagen_0001.bmp", "imagen_0002.bmp", "imagen_0003.bmp", "poses_true.txt",
        "posiciones.txt",
    ]  # fmt: skip
    # an existing travel is not replaced without --overwrite
    assert main([*args, "--max-frames", "3"]) == 1
    assert "already exists" in capsys.readouterr().err
    assert main([*args, "--max-frames", "2", "--overwrite"]) == 0
    assert len(list((out / "01").glob("*.bmp"))) == 2


def test_tof_walk_profile_option(tmp_path, capsys):
    pytest.importorskip("cinav.datasets.tof_walk")
    out = tmp_path / "w"
    args = ["simulate", "tof-walk", "--room", "125", "--path", "cw", "--max-frames", "2"]
    assert main([*args, "--out", str(out), "--profile", "thesis"]) == 0
    assert "profile thesis: written to" in capsys.readouterr().out
    assert json.loads((out / "walk.json").read_text())["profile"] == "thesis"
    assert main([*args, "--out", str(tmp_path / "d")]) == 0  # today's walks by default
    assert json.loads((tmp_path / "d" / "walk.json").read_text())["profile"] == "dense"
    capsys.readouterr()
    rc = main([*args, "--out", str(tmp_path / "x"), "--profile", "2009"])
    _, err = capsys.readouterr()
    assert rc == 1
    assert err.splitlines() == ["cinav: error: profile must be one of thesis, dense, got '2009'"]
    assert not (tmp_path / "x").exists()
