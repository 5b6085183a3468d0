"""The hose chapter of ``cinav reproduce`` (thesis chapter 4) without a browser.

``run_hose_chapter(quick=True)`` runs 3 closed-loop episodes of up to 180 s of simulated time
(about a minute on a loaded two-core machine). To keep this file under the suite's budget the
chapter runs here with its episode driver cut to one episode (``run_episodes`` wrapped, every
other step of the chapter as it is): the tables, the figure and the results are the same
code paths, over one episode's records instead of three.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest
from PIL import Image

import cinav.hose.episode as episode
from cinav.io.atomic import to_jsonable
from cinav.report.hose_chapter import THESIS_FIGURE_4_5, run_hose_chapter

LEVELS = {"stop", "cruise", "fast"}


@pytest.fixture(scope="module")
def chapter():
    real = episode.run_episodes
    calls = []

    def one_episode(config, n, seed, **kw):
        calls.append(n)
        return real(config, 1, seed, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(episode, "run_episodes", one_episode)
        result = run_hose_chapter(seed=0, quick=True)
    assert calls == [3]  # quick asks for 3 episodes
    return result


def _table(md: str, first_header: str) -> list[list[str]]:
    """The rows (cells) of the Markdown table whose header row starts with ``first_header``."""
    lines = md.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(f"| {first_header} |"))
    rows = []
    for ln in lines[start:]:
        if not ln.startswith("|"):
            break
        rows.append([c.strip() for c in ln.strip("|").split("|")])
    return [rows[0], *rows[2:]]  # header, then the body (the --- row dropped)


def test_chapter_record(chapter):
    assert chapter.name == "hose" and "chapter 4" in chapter.title
    assert set(chapter.results) == {"summary", "episodes", "figure_4_5", "radio"}
    assert chapter.config["quick"] is True and chapter.config["episodes"] == 3
    assert chapter.data_note
    # the results are what results.json holds: plain JSON, no NaN
    json.dumps(to_jsonable({"results": chapter.results, "config": chapter.config}))


def test_figure_4_5_table_has_the_thesis_columns(chapter):
    header, *rows = _table(chapter.summary_md, "frame")
    assert header == [
        "frame", "thesis c1", "thesis c2", "thesis levels",
        "our t (s)", "our c1", "our c2", "our levels",
    ]  # fmt: skip
    assert [r[0] for r in rows] == ["4.5a", "4.5b", "4.5c", "4.5d", "4.5e", "4.5f"]
    # the thesis's own numbers (4.3.4), as printed
    assert rows[1][1:4] == ["0.27", "0.67", "cruise / stop"]
    assert rows[5][1:4] == ["0.27", "0.15", "cruise / fast"]
    assert chapter.results["figure_4_5"]["thesis"] == [list(r) for r in THESIS_FIGURE_4_5]


def test_our_frames_are_finite_and_ordered(chapter):
    ours = chapter.results["figure_4_5"]["ours"]
    assert len(ours) == 6
    t = [o["t_s"] for o in ours]
    assert t[0] == 0.0 and t == sorted(t) and len(set(t)) == 6
    for o in ours:
        for key in ("c1", "c2", "c1_true", "c2_true"):
            assert math.isfinite(o[key]) and 0.0 <= o[key] < 5.0, (key, o)
        assert o["robot2"] in LEVELS and o["robot3"] in LEVELS
        # perception sees the true curvature to within a few hundredths (figure 4.5's scale)
        assert abs(o["c1"] - o["c1_true"]) < 0.1 and abs(o["c2"] - o["c2_true"]) < 0.1
    _, *rows = _table(chapter.summary_md, "frame")
    for row, o in zip(rows, ours, strict=True):
        assert float(row[5]) == pytest.approx(o["c1"], abs=0.01)
        assert row[7] == f"{o['robot2']} / {o['robot3']}"


def test_episode_table(chapter):
    header, *rows = _table(chapter.summary_md, "#")
    assert header[:5] == ["#", "end", "time to goal (s)", "× real time", "detection"]
    assert "peak force (N)" in header and "loop" in header
    assert len(rows) == len(chapter.results["episodes"]) == 1
    r = chapter.results["episodes"][0]
    assert 0.0 <= r["detection_rate"] <= 1.0 and r["detection_rate"] > 0.5
    assert all(0.0 <= f <= 1.0 for f in r["fraction_in_band"])
    assert r["realtime_factor"] > 0 and math.isfinite(r["curvature_error_mean"])
    assert 0 <= r["curvature_error_mean"] <= r["curvature_error_max"]
    assert all(math.isfinite(f) and f >= 0 for f in r["metrics"]["peak_attachment_force_n"])
    assert r["metrics"]["min_robot_distance_m"] > 0
    if r["goal_reached"]:
        assert 0 < r["time_to_goal_s"] <= 180.0
    summary = chapter.results["summary"]
    assert 0.0 <= summary["goal_reached_rate"] <= 1.0


@pytest.mark.parametrize("name", ["figure_4_5.png", "figure_4_3.png", "figure_4_4.png"])
def test_figure_png_decodes(chapter, name):
    assert set(chapter.figures) == {"figure_4_5.png", "figure_4_3.png", "figure_4_4.png"}
    assert f"({name})" in chapter.summary_md
    data = chapter.figures[name]
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(io.BytesIO(data)) as im:
        im.load()
        w, h = im.size
        pixels = np.asarray(im.convert("RGB"), dtype=np.float64)
    assert w > 300 and h > 100
    assert pixels.std() > 10  # frames drawn, not a blank canvas


def test_radio_table(chapter):
    header, *rows = _table(chapter.summary_md, "scheme")
    assert header == [
        "scheme", "copies", "loss", "delivery", "duplicates", "wrong robot", "garbled",
        "latency (ms)", "episodes",
    ]  # fmt: skip
    shared = [r for r in rows if r[0].startswith("shared")]
    per_robot = [r for r in rows if r[0].startswith("per-robot")]
    assert [(r[1], r[2]) for r in shared] == [
        (c, p) for c in ("1", "2", "3", "5") for p in ("0%", "10%", "30%", "50%")
    ]
    assert len(per_robot) == 8
    # the shared protocol with its sequence ids and CRC: no copy run twice, none misdelivered
    assert all(r[4] == "0" and r[5] == "0" and r[6] == "0" for r in shared)
    # per-robot channels: cross-talk makes robots run other robots' commands
    assert sum(int(r[5]) for r in per_robot) > 0
    # repetition buys delivery back: at 30 % loss, 3 copies deliver more than 1
    at30 = {r[1]: float(r[3]) for r in shared if r[2] == "30%"}
    assert at30["1"] < at30["3"] <= at30["5"] and at30["5"] > 0.95
    assert all(r[8] == "—" for r in rows)  # quick: no closed-loop episodes
    radio = chapter.results["radio"]
    assert len(radio["rows"]) == 24 and radio["config"]["episodes"] == 0
