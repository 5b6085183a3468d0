"""``cinav hose simulate``: the files it writes and its one-line errors."""

from __future__ import annotations

import json

import pytest

from cinav.cli import main
from cinav.hose.episode import EpisodeConfig, run_episode


def test_simulate_writes_summary_episodes_and_gif(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["hose", "simulate", "--episodes", "2", "--seed", "4", "--out", str(out)]
    rc = main([*args, "--time-limit", "1.5", "--video", "--loss", "0.1"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("episodes", "goal_reached_rate", "loops", "curvature_error_mean",
                "realtime_factor", "detection_rate", "timings_ms"):  # fmt: skip
        assert key in summary
    assert summary["episodes"] == 2 and summary["goal_reached_rate"] == 0.0
    assert summary["config"]["loss"] == 0.1 and summary["config"]["time_limit_s"] == 1.5
    episodes = json.loads((out / "episodes.json").read_text())["episodes"]
    assert [e["seed"] for e in episodes] == [[4, 0], [4, 1]]
    assert all(e["frames"] == 15 for e in episodes)
    # the CLI's episode 1 is run_episode with seed (4, 1)
    alone = run_episode(EpisodeConfig(time_limit_s=1.5, loss=0.1), (4, 1))
    assert alone.as_dict()["start"] == episodes[1]["start"]
    assert (out / "episode_000.gif").read_bytes()[:6] == b"GIF89a"
    assert "wrote" in capsys.readouterr().out
    assert not list(out.glob("*.tmp*"))


@pytest.mark.parametrize(
    "extra, word",
    [
        (["--episodes", "0"], "--episodes"),
        (["--seed", "-3"], "--seed"),
        (["--physics", "bullet"], "--physics"),
        (["--renderer", "povray"], "--renderer"),
        (["--loss", "1.5"], "--loss"),
    ],
)
def test_bad_arguments_one_line_nonzero(tmp_path, capsys, extra, word):
    rc = main(["hose", "simulate", "--out", str(tmp_path / "o"), *extra])
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert len(err.splitlines()) == 1 and err.startswith("cinav: error:") and word in err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["hose", "simulate", "--out", str(f), "--time-limit", "0.2"]) == 1
    assert "not a folder" in capsys.readouterr().err
