"""``cinav hose simulate``: the files it writes and its one-line errors."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from cinav.cli import main
from cinav.config import load_config, save_config
from cinav.hose.control import ControlParams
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
    assert load_config(out / "config.yaml", EpisodeConfig) == EpisodeConfig(
        time_limit_s=1.5, loss=0.1
    )
    assert "wrote" in capsys.readouterr().out
    assert not list(out.glob("*.tmp*"))


@pytest.mark.parametrize(
    "extra, word",
    [
        (["--episodes", "0"], "episodes"),
        (["--seed", "-3"], "seed"),
        (["--physics", "bullet"], "physics"),
        (["--renderer", "povray"], "renderer"),
        (["--loss", "1.5"], "loss"),
        (["--time-limit", "0"], "time_limit_s"),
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


def test_config_file_reproduces_the_run(tmp_path):
    """The config.yaml a run writes, fed back with --config, gives the same episodes."""
    cfg = EpisodeConfig(time_limit_s=1.0, loss=0.2, control=ControlParams(shrunk_min=0.35))
    first = tmp_path / "first"
    save_config(tmp_path / "in.json", cfg)
    args = ["hose", "simulate", "--episodes", "2", "--seed", "5"]
    assert main([*args, "--out", str(first), "--config", str(tmp_path / "in.json")]) == 0
    assert load_config(first / "config.yaml", EpisodeConfig) == cfg
    again = tmp_path / "again"
    assert main([*args, "--out", str(again), "--config", str(first / "config.yaml")]) == 0
    timing = {"wall_time_s", "realtime_factor", "timings_ms"}

    def episodes(folder):
        eps = json.loads((folder / "episodes.json").read_text())["episodes"]
        return [{k: v for k, v in e.items() if k not in timing} for e in eps]

    assert episodes(again) == episodes(first)
    # an option overrides the file's field
    third = tmp_path / "third"
    assert main([*args, "--out", str(third), "--config", str(first / "config.yaml"),
                 "--time-limit", "0.5"]) == 0  # fmt: skip
    assert load_config(third / "config.yaml", EpisodeConfig) == replace(cfg, time_limit_s=0.5)


def test_bad_config_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("control:\n  shrunk_min: 0.1\n  stretched_max: 0.2\nlos: 0.1\n")
    assert main(["hose", "simulate", "--out", str(tmp_path / "o"), "--config", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.yaml" in err and "los" in err
