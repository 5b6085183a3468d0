"""Episode metrics on hand-computed hoses (eq. 4.2, thesis 4.2.1)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import InputError
from cinav.hose.metrics import (
    EpisodeMetrics,
    floor_curvature,
    hose_self_crossings,
    max_hose_strain,
    min_robot_distance,
    self_crossing_pairs,
)
from cinav.hose.state import HoseGeometry, HoseState

GEOM = HoseGeometry()
SEG = GEOM.segment_length_m


def state_from_hose(hose: np.ndarray) -> HoseState:
    robots = np.column_stack([hose[list(GEOM.attach_nodes)], np.zeros(3)])
    return HoseState(t=0.0, robots=robots, hose=hose)


def arc_half(theta: float, n_seg: int = 20) -> np.ndarray:
    """Nodes of a circular arc of length ``n_seg * SEG`` turning by ``theta``, chord along -x."""
    radius = n_seg * SEG / theta
    phi = np.linspace(-theta / 2, theta / 2, n_seg + 1)
    # the arc's centre below the chord; the chord from (0, 0) to (-2 R sin(theta/2), 0)
    x = -radius * (np.sin(phi) + np.sin(theta / 2))
    y = radius * (np.cos(phi) - np.cos(theta / 2))
    return np.column_stack([x, y])


def test_straight_hose():
    hose = np.column_stack([-np.arange(GEOM.n_nodes) * SEG, np.zeros(GEOM.n_nodes)])
    st = state_from_hose(hose)
    np.testing.assert_allclose(floor_curvature(st), [0.0, 0.0], atol=1e-15)
    assert max_hose_strain(hose, GEOM) == pytest.approx(0.0, abs=1e-12)
    assert hose_self_crossings(hose) == 0
    assert min_robot_distance(st.robots) == pytest.approx(1.0)


@pytest.mark.parametrize("theta", [np.pi / 2, np.pi])
def test_circular_arcs(theta):
    """Arc of angle T: sagitta R (1 - cos T/2) over chord 2 R sin T/2; middle node at the apex."""
    first = arc_half(theta)
    second = first[-1] + arc_half(theta)  # the same arc again behind robot 1
    hose = np.vstack([first, second[1:]])
    st = state_from_hose(hose)
    expected = (1 - np.cos(theta / 2)) / (2 * np.sin(theta / 2))  # 0.2071 and 0.5
    np.testing.assert_allclose(floor_curvature(st), [expected, expected], rtol=1e-12)
    # the nodes lie on the arc with exact chords of length 2 R sin(dphi / 2) < SEG
    radius = 20 * SEG / theta
    chord = 2 * radius * np.sin(theta / 40)
    assert max_hose_strain(hose, GEOM) == pytest.approx(1 - chord / SEG, rel=1e-9)
    assert hose_self_crossings(hose) == 0


def test_curvature_uses_the_line_not_the_segment_and_the_robots_not_the_nodes():
    hose = np.column_stack([-np.arange(GEOM.n_nodes) * SEG, np.zeros(GEOM.n_nodes)])
    hose[25] = [-1.25, 0.3]  # one node 0.3 m off the line behind robot 1 (a spike)
    st = state_from_hose(hose)
    np.testing.assert_allclose(floor_curvature(st), [0.0, 0.3], atol=1e-12)
    # the robot's recorded centre, not its node, defines the line: move robot 2 up 0.1 m
    st.robots[2, 1] = 0.1
    # line from (-1, 0) to (-2, 0.1): distance of (-1.25, 0.3) is |0.1*(-0.25) - ... |
    d = np.array([-1.0, 0.1])
    rel = hose[20:41] - [-1.0, 0.0]
    dh = np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max() / np.hypot(*d)
    assert floor_curvature(st)[1] == pytest.approx(dh / np.hypot(*d), rel=1e-12)
    st.robots[1, :2] = st.robots[0, :2]
    assert floor_curvature(st)[0] == np.inf


def test_self_crossings_hand_cases():
    assert hose_self_crossings([[0, 0], [1, 0], [1, 1], [0.5, -1]]) == 1
    assert hose_self_crossings([[0, 0], [1, 0], [1, 1], [0.5, 0.5]]) == 0
    assert hose_self_crossings([[0, 0], [1, 0], [1, 1], [0.5, 0]]) == 1  # touching counts
    # two adjacent segments folding back on each other do not count (they share a node)
    assert hose_self_crossings([[0, 0], [1, 0], [0, 0]]) == 0
    # a loop in a chain of nodes: a circle of 1.4 turns crosses itself once
    t = np.linspace(0, 2.8 * np.pi, 60)
    loop = np.column_stack([t * 0.05 + np.cos(t), np.sin(t)])
    assert hose_self_crossings(loop) == 1
    # a figure eight, open at (1, 0), its crossing (t = pi and 2 pi) inside segments, crosses once
    t = np.linspace(np.pi / 2 + 0.1, 5 * np.pi / 2 - 0.1, 157)
    assert hose_self_crossings(np.column_stack([np.sin(t), np.sin(t) * np.cos(t)])) == 1


@pytest.mark.parametrize(
    "hose, pairs",
    [
        # the hose: four collinear segments, the last one crosses segment 3 only
        ([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [4, 1], [3.5, -1]], [(3, 5)]),
        # a proper X: segment 2 comes back down across segment 0
        ([[0, 0], [2, 0], [2, 1], [1, -1]], [(0, 2)]),
        # collinear overlap: segment 2 runs back along segment 0 over [0.5, 1.5]
        # (segment 2 ends on segment 0 as well)
        ([[0, 0], [2, 0], [2, 1], [1.5, 0], [0.5, 0]], [(0, 2), (0, 3)]),
        # collinear and disjoint: back on the line y = 0 but beyond segment 0's end
        ([[0, 0], [1, 0], [1, 1], [3, 1], [3, 0], [2, 0]], []),
        # collinear, touching end to end: segment 3 ends where segment 0 starts
        ([[0, 0], [1, 0], [1, 1], [-1, 0], [0, 0]], [(0, 3)]),
        # an end point touching the middle of a segment
        ([[0, 0], [2, 0], [2, 1], [1, 0]], [(0, 2)]),
        # adjacent segments share their joint and do not count, even folded back fully
        ([[0, 0], [1, 0], [0, 0]], []),
    ],
)
def test_self_crossing_pairs_hand_cases(hose, pairs):
    assert self_crossing_pairs(hose) == pairs
    assert hose_self_crossings(hose) == len(pairs)


def _exact_pairs(nodes: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Brute force in integers: closed segments (j, k), k >= j + 2, with a common point."""

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    def on(p, q, r):  # r collinear with p q: within the box
        return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(
            p[1], q[1]
        )

    def meet(p1, p2, q1, q2):
        d1, d2, d3, d4 = (
            orient(p1, p2, q1),
            orient(p1, p2, q2),
            orient(q1, q2, p1),
            orient(q1, q2, p2),
        )
        if d1 * d2 < 0 and d3 * d4 < 0:
            return True
        return (
            (d1 == 0 and on(p1, p2, q1))
            or (d2 == 0 and on(p1, p2, q2))
            or (d3 == 0 and on(q1, q2, p1))
            or (d4 == 0 and on(q1, q2, p2))
        )

    m = len(nodes) - 1
    return [
        (j, k)
        for j in range(m)
        for k in range(j + 2, m)
        if meet(nodes[j], nodes[j + 1], nodes[k], nodes[k + 1])
    ]


def test_self_crossing_pairs_match_exact_integer_reference():
    """Random walks on a 5 × 5 integer grid: many collinear, touching and overlapping pairs,
    where the orientations are exact and the tolerances play no part."""
    rng = np.random.default_rng(0)
    collinear = {True: 0, False: 0}  # collinear non-adjacent pairs that meet / do not
    for _ in range(300):
        nodes = [tuple(int(v) for v in row) for row in rng.integers(0, 5, size=(8, 2))]
        exact = _exact_pairs(nodes)
        assert self_crossing_pairs(np.array(nodes, dtype=float)) == exact
        p = np.array(nodes)
        for j in range(7):
            for k in range(j + 2, 7):
                (ax, ay), (bx, by), (cx, cy), (dx, dy) = p[j], p[j + 1], p[k], p[k + 1]
                on_c = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) == 0
                on_d = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax) == 0
                if on_c and on_d:
                    collinear[(j, k) in exact] += 1
    # the walks hold both kinds the old episode test got wrong
    assert collinear[True] > 20 and collinear[False] > 20


def test_strain_and_distance_hand_cases():
    hose = np.column_stack([-np.arange(GEOM.n_nodes) * SEG, np.zeros(GEOM.n_nodes)])
    hose[30:, 0] -= 0.01 * SEG  # segment 29 stretched by 1 %
    assert max_hose_strain(hose, GEOM) == pytest.approx(0.01, rel=1e-9)
    assert min_robot_distance([[0, 0], [3, 4], [10, 0]]) == pytest.approx(5.0)
    assert min_robot_distance(np.array([[0, 0, 1.0], [0, 2, -1.0], [10, 0, 0]])) == 2.0
    with pytest.raises(InputError, match="hose"):
        max_hose_strain(hose[:10], GEOM)
    with pytest.raises(InputError, match="robots"):
        min_robot_distance([[0, 0]])
    with pytest.raises(InputError, match="hose"):
        hose_self_crossings([[0, np.nan], [1, 0]])


def test_episode_metrics_accumulate():
    straight = np.column_stack([-np.arange(GEOM.n_nodes) * SEG, np.zeros(GEOM.n_nodes)])
    arcs = np.vstack([arc_half(np.pi / 2), (arc_half(np.pi / 2) + arc_half(np.pi / 2)[-1])[1:]])
    states = [state_from_hose(straight), state_from_hose(arcs), state_from_hose(arcs)]
    states[0].attachment_force = np.array([1.0, 0.0, 3.0])
    states[1].attachment_force = np.array([2.0, 0.5, 0.0])
    em = EpisodeMetrics()
    for st in states:
        em.update(st)
    np.testing.assert_allclose(em.fraction_in_band, [2 / 3, 2 / 3])  # c = 0.207 on the arcs
    np.testing.assert_allclose(em.peak_attachment_force, [2.0, 0.5, 3.0])
    np.testing.assert_allclose(em.mean_attachment_force, [1.0, 0.5 / 3, 1.0])
    assert em.max_strain == pytest.approx(max_hose_strain(arcs, GEOM))
    assert em.min_distance == pytest.approx(np.hypot(*(arcs[0] - arcs[20])))
    assert em.max_self_crossings == 0 and em.states_with_crossings == 0
    summary = em.summary()
    assert summary["n_states"] == 3 and summary["fraction_in_band"] == pytest.approx([2 / 3] * 2)
    em2 = EpisodeMetrics(band=(0.25, 0.3))
    em2.update(states[1])
    assert em2.fraction_in_band.tolist() == [0.0, 0.0]
