"""Perception of the hose-transport rig (cinav.hose.perception; Algorithm 4.1, eq. 4.2)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # read when mujoco is first imported

from cinav.errors import ConfigError, InputError
from cinav.hose.camera import OverheadCamera, RenderParams, render
from cinav.hose.mujoco_backend import MujocoLighting, mujoco_available, render_mujoco
from cinav.hose.perception import (  # the two private helpers: hand-computed cases
    Perception,
    PerceptionParams,
    _noise_sigma,
    _prune_forks,
    curvature,
    perceive,
    specular_free,
    true_curvature,
)
from cinav.hose.state import HoseGeometry, HoseState
from cinav.hose.task import random_start

CAM = OverheadCamera()


def shaped_state(x0, y0, coeffs, headings=(0.0, 0.0, 0.0)) -> HoseState:
    """A hose of 41 nodes, 5 cm apart, from node 0 at (x0, y0) backwards (towards -x).

    Segment k's direction at arc length s ∈ [0, 1] is ``π + p0 + a cos(π s) + b cos(2π s)``
    for ``coeffs[k] = (p0, a, b)``: ``a`` bends it into a C, ``b`` into an S.
    """
    nodes = [np.array([x0, y0], dtype=float)]
    s = (np.arange(20) + 0.5) / 20
    for p0, a, b in coeffs:
        for q in np.pi + p0 + a * np.cos(np.pi * s) + b * np.cos(2 * np.pi * s):
            nodes.append(nodes[-1] + 0.05 * np.array([np.cos(q), np.sin(q)]))
    hose = np.array(nodes)
    robots = np.column_stack([hose[[0, 20, 40]], headings])
    return HoseState(0.0, robots, hose)


STRAIGHT = shaped_state(0.9, 0.0, [(0, 0, 0), (0, 0, 0)])
ARC = shaped_state(1.1, 0.1, [(0.1, 1.2, 0.0), (-0.1, -1.0, 0.0)], (0.2, -0.1, 0.1))
S_SHAPE = shaped_state(1.0, -0.1, [(0.0, 0.3, 1.0), (0.2, 0.0, -1.1)], (-0.3, 0.2, 0.0))


def random_state(rng: np.random.Generator) -> HoseState:
    coeffs = [
        (rng.uniform(-0.3, 0.3), rng.uniform(-1.3, 1.3), rng.uniform(-0.7, 0.7)) for _ in "ab"
    ]
    return shaped_state(
        rng.uniform(0.3, 1.9), rng.uniform(-0.3, 0.3), coeffs, rng.uniform(-0.4, 0.4, 3)
    )


def test_curvature_hand_cases():
    p1, p2 = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    # Straight: every point on the line.
    line = np.column_stack([np.linspace(0, 4, 9), np.zeros(9)])
    assert curvature(line, p1, p2) == 0.0
    # A right-angle bend: the corner (2, 2) of the isosceles right triangle: d_h = 2, d_r = 4.
    bend = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 1.0], [4.0, 0.0]])
    assert curvature(bend, p1, p2) == pytest.approx(0.5)
    # An L: from (0, 0) up to (0, 3) and across to (4, 0)... d_h of (0, 3) from the line
    # through (0, 0) and (4, 0) is 3: c = 0.75; sign of the side does not matter.
    assert curvature(np.array([[0.0, -3.0]]), p1, p2) == pytest.approx(0.75)
    # A semicircle on the diameter between the robots: d_h = r, d_r = 2 r.
    t = np.linspace(0, np.pi, 181)
    semi = np.column_stack([2 + 2 * np.cos(t), 2 * np.sin(t)])
    assert curvature(semi, p1, p2) == pytest.approx(0.5)
    # Invariant under rotation, translation and scale (a ratio, eq. 4.2).
    rot = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])

    def move(p):
        return 3.0 * p @ rot.T + [5.0, -2.0]

    assert curvature(move(semi), move(p1), move(p2)) == pytest.approx(0.5)
    assert np.isnan(curvature(semi, p1, p1))
    with pytest.raises(InputError, match="segment_points"):
        curvature(semi[:, 0], p1, p2)


def test_specular_free_hand_pixels():
    px = np.array([[[240, 240, 240], [40, 70, 170], [230, 220, 180]]], np.uint8)
    sf = specular_free(px).astype(int)
    assert np.all(sf[0, 0] == 0)  # white → black
    # Blue keeps its hue; its value becomes max − min = 130: B = 130.
    assert sf[0, 1, 2] == pytest.approx(130, abs=1)
    assert sf[0, 1, 2] > sf[0, 1, 1] > sf[0, 1, 0]
    # The yellowish floor: value 50, B = 180 · 50 / 230 ≈ 39, far below the robot.
    assert sf[0, 2, 2] == pytest.approx(39, abs=2)


def test_fork_pruning_keeps_the_darker_branch():
    # A horizontal skeleton (row 5, columns 0-14) forking at (5, 14) into two 4-pixel arms, up
    # (dark, the hose) and down (lighter, its shadow); the main branch is 14 px long.
    skel = np.zeros((11, 20), bool)
    skel[5, :15] = True
    up = [(4, 15), (3, 16), (2, 17), (1, 18)]
    down = [(6, 15), (7, 16), (8, 17), (9, 18)]
    for v, u in up + down:
        skel[v, u] = True
    dark = np.full(skel.shape, 0.9)
    for v, u in down:
        dark[v, u] = 0.5
    pruned = skel.copy()
    assert _prune_forks(pruned, dark, 6.0)
    assert not any(pruned[v, u] for v, u in down)  # the shadow's arm is gone
    assert (skel | ~pruned).all() and pruned.sum() == skel.sum() - 4
    # Arms longer than max_len are not spurs; a lone spur (the hose's end) is kept.
    same = skel.copy()
    assert not _prune_forks(same, dark, 3.0) and (same == skel).all()
    lone = skel.copy()
    for v, u in down:
        lone[v, u] = False
    kept = lone.copy()
    assert not _prune_forks(kept, dark, 6.0) and (kept == lone).all()


def test_noise_estimate_is_robust_to_edges():
    rng = np.random.default_rng(3)
    for sigma in (2.5, 6.0):
        img = 120.0 + rng.normal(0.0, sigma, (120, 160))
        img[:, 80:] += 60.0  # an edge: one column of large differences in 159
        est = _noise_sigma(np.clip(img + 0.5, 0, 255).astype(np.uint8))
        assert est == pytest.approx(sigma, rel=0.08)


def _projected_centres(state):
    return CAM.project(np.column_stack([state.robots[:, :2], np.full(3, 0.05)]))


@pytest.mark.parametrize("state", [STRAIGHT, ARC, S_SHAPE], ids=["straight", "arc", "s"])
def test_perceive_finds_robots_in_order_and_both_segments(state):
    img = render(state, rng=1)
    p = perceive(img)
    assert p.found.all()
    # Leader first: robot i's centroid is within 1.5 px of the projection of robot i's centre.
    assert np.allclose(p.centroids, _projected_centres(state), atol=1.5)
    for i in range(3):
        u0, v0, u1, v1 = p.boxes[i]
        assert u0 <= p.centroids[i, 0] <= u1 and v0 <= p.centroids[i, 1] <= v1
    assert all(seg is not None and len(seg) > 40 for seg in p.segments)
    t_img, t_floor = true_curvature(state)
    assert np.all(np.abs(p.curvature - t_img) < 0.01)
    assert np.all(np.abs(p.curvature_floor - t_floor) < 0.015)
    # Each segment's pixels lie along the true hose between its two robots.
    for s, seg in enumerate(p.segments):
        nodes = state.hose[20 * s : 20 * s + 21]
        uv = CAM.project(np.column_stack([nodes, np.full(21, 0.005)]))
        d = np.linalg.norm(seg[:, None, :] - uv[None, :, :], axis=2).min(axis=1)
        assert np.percentile(d, 95) < 5.0


def test_true_curvature_straight_and_semicircle_like():
    img, floor = true_curvature(STRAIGHT)
    assert np.allclose(floor, 0.0, atol=1e-12)
    # In the image a straight hose is not quite straight: it lies on the floor, the robots'
    # centres are 5 cm up (the reason for the floor curvature).
    assert np.all((img > 0.0) & (img < 0.05))
    _, floor_arc = true_curvature(ARC)
    assert np.all(floor_arc > 0.15)


def test_curvature_error_small_on_random_rendered_states():
    rng = np.random.default_rng(0)
    err_img, err_floor = [], []
    for k in range(20):
        st = random_state(rng)
        p = perceive(render(st, rng=k))
        t_img, t_floor = true_curvature(st)
        assert np.all(np.isfinite(p.curvature)), k
        err_img.extend(np.abs(p.curvature - t_img))
        err_floor.extend(np.abs(p.curvature_floor - t_floor))
    assert np.mean(err_img) < 0.005 and np.max(err_img) < 0.02
    assert np.mean(err_floor) < 0.006 and np.max(err_floor) < 0.03


def test_missing_hose_segment_gives_nan():
    # Cut S_1 by pasting the floor of an empty scene over its middle.
    img = render(ARC, rng=2)
    empty = render(shaped_state(9.0, 0.0, [(0, 0, 0), (0, 0, 0)]), rng=2)
    u, v = np.round(CAM.project(np.array([[*ARC.hose[10], 0.005]]))[0]).astype(int)
    cut = img.copy()
    cut[v - 12 : v + 13, u - 12 : u + 13] = empty[v - 12 : v + 13, u - 12 : u + 13]
    p = perceive(cut)
    assert p.found.all()
    assert p.segments[0] is None and np.isnan(p.curvature[0]) and np.isnan(p.curvature_floor[0])
    assert p.segments[1] is not None and np.isfinite(p.curvature[1])
    # The hose hidden altogether (same colour as the floor, no shadows): both NaN.
    par = RenderParams(hose_rgb=RenderParams().floor_rgb, shadow_strength=0.0)
    p = perceive(render(ARC, rng=2, params=par))
    assert p.found.all()
    assert p.segments == [None, None] and np.all(np.isnan(p.curvature))


def test_no_robots_in_view_gives_nan_without_error():
    p = perceive(render(shaped_state(9.0, 0.0, [(0, 0, 0), (0, 0, 0)]), rng=0))
    assert not p.found.any()
    assert np.all(np.isnan(p.boxes)) and np.all(np.isnan(p.curvature))


def test_tracking_keeps_identities_through_previous_boxes():
    # Robot 1 overtakes the leader along x (a fold): without the previous boxes the ordering by
    # the transport direction would swap them; through the previous boxes it does not.
    def state(k):
        r0 = np.array([1.0, 0.35])
        r1 = np.array([0.92 + 0.03 * k, -0.25])
        r2 = np.array([-0.05, 0.0])
        a = np.linspace(0, 1, 21)[:, None]
        bow = np.sin(np.pi * a) * np.array([0.25, 0.0])
        seg1 = r0 + a * (r1 - r0) + bow
        seg2 = r1 + a * (r2 - r1) + np.sin(np.pi * a) * np.array([0.0, -0.2])
        hose = np.vstack([seg1, seg2[1:]])
        return HoseState(0.1 * k, np.column_stack([np.vstack([r0, r1, r2]), np.zeros(3)]), hose)

    prev = None
    for k in range(8):
        st = state(k)
        p = perceive(render(st, rng=k), prev)
        assert p.found.all()
        assert np.allclose(p.centroids, _projected_centres(st), atol=1.5), k
        prev = p
    assert st.robots[1, 0] > st.robots[0, 0]  # robot 1 is now ahead of the leader in x
    fresh = perceive(render(st, rng=0))
    assert np.allclose(fresh.centroids[0], _projected_centres(st)[1], atol=1.5)


def test_tracking_recovers_a_lost_robot():
    img = render(ARC, rng=0)
    p = perceive(img)
    lost = Perception(
        boxes=np.vstack([p.boxes[:2], np.full(4, np.nan)]),
        centroids=np.vstack([p.centroids[:2], np.full(2, np.nan)]),
        segments=[p.segments[0], None],
        curvature=np.array([p.curvature[0], np.nan]),
        curvature_floor=np.array([p.curvature_floor[0], np.nan]),
    )
    q = perceive(img, lost)
    assert q.found.all()
    # The ROI thresholds differ a little from the whole frame's: sub-pixel agreement.
    assert np.allclose(q.centroids, p.centroids, atol=0.5)


def test_perceive_input_errors():
    img = render(STRAIGHT, rng=0)
    with pytest.raises(InputError, match="image"):
        perceive(img[..., 0])
    with pytest.raises(InputError, match="image"):
        perceive(img[:240])
    with pytest.raises(InputError, match="previous"):
        perceive(img, previous=np.zeros((3, 4)))
    with pytest.raises(ConfigError, match="robot_level_fraction"):
        PerceptionParams(robot_level_fraction=1.5)


@pytest.mark.parametrize(
    "params",
    [
        RenderParams(
            robot_top_rgb=(20, 45, 130), robot_side_shade=(0.6, 0.45), hose_rgb=(70, 65, 60)
        ),
        RenderParams(floor_rgb=(190, 180, 150), noise_sigma=6.0, shadow_strength=0.5),
        RenderParams(floor_rgb=(246, 242, 230), highlight_strength=1.0, highlight_sigma_m=0.5),
    ],
    ids=["dark-robots-grey-hose", "dim-noisy", "white-floor-big-highlight"],
)
def test_no_threshold_tuned_to_the_default_look(params):
    # Other colours, shading, noise and highlight: the adaptive rules still find everything.
    rng = np.random.default_rng(5)
    err = []
    for k in range(8):
        st = random_state(rng)
        p = perceive(render(st, rng=k, params=params))
        assert p.found.all() and np.all(np.isfinite(p.curvature)), k
        err.extend(np.abs(p.curvature - true_curvature(st)[0]))
    assert np.mean(err) < 0.006


# -- the second renderer (MuJoCo): same rules, no renderer-specific thresholds ----------------
_GL_OK, _GL_WHY = mujoco_available(rendering=True)
needs_gl = pytest.mark.skipif(not _GL_OK, reason=_GL_WHY)


@pytest.fixture(scope="module")
def mujoco_frames():
    """10 random starts (4.2.1) rendered by MuJoCo under its default overhead lamp."""
    states = [random_start(k) for k in range(10)]
    return states, [render_mujoco(st, rng=k) for k, st in enumerate(states)]


@needs_gl
def test_mujoco_renders_robot_centroids_and_curvature(mujoco_frames):
    # Under MuJoCo's lamp a box's sides are far darker than its roof (specular-free B about 53
    # against 116): the region grown by hue is still the whole silhouette, so its centroid is the
    # projection of the box's centre (growth by a fraction of the roof's level was off by up to
    # 2.9 px, the curvature by up to 0.03).
    err, off = [], []
    for st, img in zip(*mujoco_frames, strict=True):
        p = perceive(img)
        assert p.found.all() and all(seg is not None for seg in p.segments)
        off.append(np.linalg.norm(p.centroids - _projected_centres(st), axis=1))
        err.extend(np.abs(p.curvature - true_curvature(st)[0]))
    assert np.max(off) < 1.0
    assert np.mean(err) <= 0.01 and np.max(err) < 0.03


@needs_gl
def test_mujoco_hose_shadow_fork_is_pruned():
    # A straight hose: where it climbs onto a caster the lamp casts its shadow a few pixels
    # beside it, as dark as the hose against the floor; the skeleton forks into it at every
    # robot. Keeping only the darker (the hose's) branch of each fork and thinning the hose
    # without the shadow, eq. 4.2 reads within 0.005 of the truth (0.0225 in the image, 0 on
    # the floor; the fork's tip read 0.037-0.047 in the image), under both lightings.
    g = HoseGeometry()
    hose = np.column_stack([np.linspace(1.0, -1.0, g.n_nodes), np.zeros(g.n_nodes)])
    st = HoseState(0.0, np.column_stack([hose[list(g.attach_nodes)], np.zeros(3)]), hose)
    t_img, t_floor = true_curvature(st)
    for light in (MujocoLighting(), MujocoLighting(ambient=0.5, fill=0.1, lamp=0.5)):
        p = perceive(render_mujoco(st, rng=0, lighting=light))
        assert p.found.all()
        assert np.all(np.abs(p.curvature - t_img) < 0.005)
        assert np.all(np.abs(p.curvature_floor - t_floor) < 0.005)
