"""Figures 2.11–2.19 (landmarks on the plan, landmark views, EIHA views), D.4–D.8 (travels)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import ConfigError, InputError
from cinav.places.landmarks import eiha_views
from cinav.places.protocol_convex import ConvexProtocolConfig, convex_protocol
from cinav.viz.places import landmark_plan_figure, travels_figure, views_figure


class _Seg:
    def __init__(self, a, b, kind):
        self.a, self.b, self.kind = a, b, kind


def test_landmark_plan_figure_draws_numbered_landmarks_and_the_plan():
    t = np.linspace(0.0, 10.0, 50)
    paths = [np.c_[t, 0.1 * t], np.c_[t, 0.1 * t + 0.2]]
    L = np.array([[1.0, 0.1], [5.0, 0.5], [9.0, 0.9]])
    segs = [
        _Seg((0, -1), (10, -1), "wall"),
        _Seg((0, 2), (3, 2), "door"),
        _Seg((0, 0), (1, 1), "?"),
    ]
    fig = landmark_plan_figure(paths, L, segments=segs, title="t")
    (ax,) = fig.axes
    (lm,) = [line for line in ax.lines if line.get_gid() == "landmarks"]
    np.testing.assert_allclose(np.c_[lm.get_xdata(), lm.get_ydata()], L)
    assert [t.get_text() for t in ax.texts] == ["1", "2", "3"]
    # one collection per drawn kind; unknown kinds are skipped
    assert sorted(c.get_gid() for c in ax.collections) == ["door", "wall"]
    lo, hi = ax.get_xlim()
    assert lo <= 0.0 and hi >= 10.0  # every path point is in view


def test_travels_figure_one_panel_per_travel_odometry_over_truth():
    t = np.linspace(0.0, 10.0, 30)
    truth = [np.c_[t, 0 * t + k] for k in range(5)]
    odo = [p + [[0.0, 0.05 * i] for i in range(30)] for p in truth]
    fig = travels_figure(truth, odo, segments=[_Seg((0, -1), (10, -1), "wall")], title="D")
    assert len(fig.axes) == 5
    for ax, tr, od in zip(fig.axes, truth, odo, strict=True):
        (a,) = [line for line in ax.lines if line.get_gid() == "true"]
        (b,) = [line for line in ax.lines if line.get_gid() == "odometry"]
        np.testing.assert_allclose(np.c_[a.get_xdata(), a.get_ydata()], tr)
        np.testing.assert_allclose(np.c_[b.get_xdata(), b.get_ydata()], od)
        assert [c.get_gid() for c in ax.collections] == ["wall"]
    with pytest.raises(InputError, match="2 true and 1 odometry"):
        travels_figure(truth[:2], odo[:1])


def test_views_figure_grid_and_label_check():
    views = [np.full((20, 52), 40 * i, dtype=np.uint8) for i in range(5)]
    fig = views_figure(views, [f"v{i}" for i in range(5)], ncols=4, title="views")
    axes = fig.axes
    assert len(axes) == 8  # two rows of four
    assert [a.get_visible() for a in axes] == [True] * 5 + [False] * 3
    assert [a.get_title() for a in axes[:5]] == [f"v{i}" for i in range(5)]
    with pytest.raises(InputError, match="5 views but 4 labels"):
        views_figure(views, ["a"] * 4)


def _frames(n=40, shape=(12, 30), seed=0):
    # a smooth travel: each frame a slow blend of its neighbours, plus noise
    rng = np.random.default_rng(seed)
    base = rng.uniform(0, 255, size=(n // 4 + 1, *shape))
    s = np.linspace(0, len(base) - 1, n)
    lo = np.floor(s).astype(int).clip(max=len(base) - 2)
    f = (s - lo)[:, None, None]
    return (1 - f) * base[lo] + f * base[lo + 1] + rng.normal(0, 8.0, size=(n, *shape))


def test_eiha_views_are_the_protocols_run_one_endmembers():
    frames = _frames()
    t = np.linspace(0.0, 1.0, len(frames))
    pos = np.c_[10.0 * t, np.zeros_like(t)]
    cfg = ConvexProtocolConfig(
        n_components=20, n_landmarks=4, views_per_landmark=2, n_runs=2, alpha_low=2.0
    )
    res = convex_protocol([frames, frames], [pos, pos], cfg)
    idx = eiha_views(frames, n_components=20, alpha=cfg.alpha_low, random_state=cfg.seed)
    assert len(idx) == res.tables["2.1"].rows[0].n_features  # table 2.1's run 1 count
    assert len(idx) >= 3 and len(set(idx.tolist())) == len(idx)
    assert 0 <= idx.min() and idx.max() < len(frames)
    np.testing.assert_array_equal(
        idx, eiha_views(frames, n_components=20, alpha=cfg.alpha_low, random_state=cfg.seed)
    )


@pytest.mark.parametrize(
    ("frames", "kw", "err", "match"),
    [
        (np.zeros((1, 4, 4)), {}, InputError, "at least 2 frames"),
        (np.zeros(5), {}, InputError, "at least 2 frames"),
        (np.zeros((5, 4)), {"n_components": 0}, ConfigError, "n_components must be ≥ 1"),
        (np.zeros((5, 4)), {"n_components": 2.5}, ConfigError, "must be an int"),
        (np.zeros((5, 4)), {"n_components": True}, ConfigError, "must be an int"),
    ],
)
def test_eiha_views_rejects_bad_input(frames, kw, err, match):
    with pytest.raises(err, match=match):
        eiha_views(frames, **kw)
