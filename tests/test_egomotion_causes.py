"""Issue 14: the thesis's ES on a known turn, the SOM codebook and cinav's ``es-dense``."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from cinav import ConfigError
from cinav.egomotion.config import CINAV_METHODS, THESIS_METHODS, EgomotionConfig
from cinav.egomotion.evaluate import METHOD_ROWS
from cinav.egomotion.neural_gas import NeuralGas
from cinav.egomotion.odometry import Egomotion, _grid_shape
from cinav.egomotion.pipeline import run_egomotion
from cinav.simulate.tof_walk import simulate_tof_travel

TURN_DEG, STEP_MM = 20.0, 100.0


@pytest.fixture(scope="module")
def walk():
    return simulate_tof_travel("125", "cw", 0, max_frames=21)


@pytest.fixture(scope="module")
def pair(walk):
    """Frame 20 of the walk (two walls and the far corner in view) and the same room seen
    after a 100 mm step forward and a 20° turn to the left, with 5 mm of fresh noise."""
    a = walk.clouds_robot[20]
    th = np.radians(TURN_DEG)
    # the robot moves (100 mm, 0) and turns by θ: a point p of frame t−1 is R(−θ)(p − t)
    c, s = np.cos(-th), np.sin(-th)
    rel = a[:, :2] - [STEP_MM, 0.0]
    b = a.copy()
    b[:, 0], b[:, 1] = c * rel[:, 0] - s * rel[:, 1], s * rel[:, 0] + c * rel[:, 1]
    b[:, :2] += np.random.default_rng(7).normal(0.0, 5.0, (len(b), 2))
    return a, b


def _step_error(ego: Egomotion) -> tuple[float, float, float]:
    """Errors of the last step: forward (mm), lateral (mm) and heading (deg)."""
    M = ego.steps_mm[-1]
    h_err = abs(np.degrees(np.arctan2(M[1, 0], M[0, 0])) - TURN_DEG)
    return abs(M[0, 3] - STEP_MM), abs(M[1, 3]), h_err


@pytest.mark.parametrize("warm", [False, True])
def test_es_recovers_a_20_degree_turn_and_100_mm_step(pair, warm):
    """The thesis gives no per-step tolerance (table 3.1 has path errors only). Ours, over
    six seeds: the heading within 1.5° on every seed and 0.7° on average (four such frames
    make a corner, and the issue asks for ≤ 10° after one; the ES's fixed 0.5° mutation
    leaves its parents about 0.5° apart after 100 generations, so one run's best lands up
    to ~1° off: measured 0.02–1.16° with the initial population mutated by the mutation σ,
    0.16–1.03° with σ_0 = half the capture step), and the forward step within the codebook's
    resolution (the median distance between neighbouring codevectors: two independent
    quantisations of one wall differ by up to that much). The lateral step, along the far
    wall, is the aperture problem the thesis names (3.3): with 100 codevectors it errs by
    30–110 mm here, so it is only checked for a gross failure (less than 1.5 steps)."""
    a, b = pair
    heads = []
    for seed in range(6):
        ego = Egomotion(EgomotionConfig(method="es", ng_warm_start=warm, seed=seed))
        ego.register_frame(a)
        ego.register_frame(b)
        code = NeuralGas(100, n_epochs=10, random_state=seed).fit(a[:, :2]).codebook_
        spacing = float(np.median(cKDTree(code).query(code, k=2)[0][:, 1]))
        fwd, lat, head = _step_error(ego)
        heads.append(head)
        assert fwd < spacing, (seed, fwd, spacing)
        assert lat < 1.5 * STEP_MM, seed
    assert max(heads) < 1.5 and np.mean(heads) < 0.7, heads


def test_es_dense_is_cinavs_and_runs(pair):
    assert "es-dense" in CINAV_METHODS and "es-dense" not in THESIS_METHODS
    assert METHOD_ROWS["es-dense"] == {"method": "es-dense"}
    a, b = pair
    ego = Egomotion(EgomotionConfig(method="es-dense"))
    assert ego.prior == "none"  # the thesis's null-motion start: only the fitness differs
    ego.register_frame(a)
    ego.register_frame(b)
    fwd, lat, head = _step_error(ego)
    # measured: the heading 1–4° short of the 20° turn (the dense target flattens the
    # fitness in Δθ under the thesis's 0.5° mutation); a gross failure would read ~0°
    assert head < 6.0 and fwd < 20.0 and lat < 2 * STEP_MM


def test_som_codebook_runs_end_to_end(walk):
    clouds = walk.clouds_robot[:8]
    res = run_egomotion(clouds, EgomotionConfig(method="es", codebook_kind="som"), planar=True)
    assert res.config.codebook_kind == "som" and np.all(np.isfinite(res.poses))
    assert not res.degenerate[1:].any()
    step = np.median(np.linalg.norm(np.diff(res.poses[:, :2], axis=0), axis=1))
    true = np.median(np.linalg.norm(np.diff(walk.true_poses[:8, :2], axis=0), axis=1))
    assert abs(step - true) < 0.5 * true  # the SOM's codebook sees the walk's motion


def test_som_grid_shape_and_config_checks():
    assert _grid_shape(100) == (10, 10) and _grid_shape(400) == (20, 20)
    assert _grid_shape(7) == (1, 7) and _grid_shape(50) == (5, 10)
    with pytest.raises(ConfigError, match="codebook_kind"):
        EgomotionConfig(codebook_kind="kmeans")
    with pytest.raises(ConfigError, match="es_sigma_deg"):
        EgomotionConfig(es_sigma_deg=0.0)
    cfg = EgomotionConfig(codebook_kind="som", method="es-dense")
    assert EgomotionConfig.from_dict(cfg.to_dict()) == cfg


@pytest.fixture(scope="module")
def thesis_walk():
    return simulate_tof_travel("125", "cw", 0, max_frames=245, profile="thesis")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_es_reads_17_degree_corner_steps_of_a_thesis_walk(thesis_walk, seed):
    """Five 17° steps of room 125 CW's corners (thesis profile, seed 0), both frames well
    seen. With the initial population mutated by the generations' σ (10 mm, 0.5°) the ES
    read 11 of these 15 registrations 12–32° short (measured, seeds 0–3); with σ_0 = half
    the capture step (60 mm, 8.5°, the default) within 1.1°."""
    w = thesis_walk
    for i in (78, 142, 161, 162, 243):
        true = np.diff(w.true_poses[i : i + 2, 2])[0]
        assert abs(true) > 16.0
        ego = Egomotion(EgomotionConfig(method="es", seed=seed))
        ego.register_frame(w.clouds_robot[i])
        ego.register_frame(w.clouds_robot[i + 1])
        M = ego.steps_mm[-1]
        assert abs(np.degrees(np.arctan2(M[1, 0], M[0, 0])) - true) < 2.0, i


def test_es_from_the_odometry_step_is_cinavs_row(thesis_walk):
    """``es+odometry`` (cinav's, not the thesis's): the ES's initial population around the
    odometry's step. Frame 160 → 161 of the same walk is a 17° step that the null-hypothesis
    start misses on some seeds (measured: seed 1 reads it 12° short); from the odometry's
    step (itself off by the calibrated turn error) the ES lands within 2°."""
    from cinav.geometry import planar_mm_deg_to_matrices

    assert METHOD_ROWS["es+odometry"] == {"method": "es", "prior": "odometry"}
    w = thesis_walk
    odo = planar_mm_deg_to_matrices(np.asarray(w.odometry, dtype=float))
    for i in (160, 78, 243):
        true = np.diff(w.true_poses[i : i + 2, 2])[0]
        for seed in (0, 1):
            ego = Egomotion(EgomotionConfig(method="es", prior="odometry", seed=seed),
                            has_odometry=True)  # fmt: skip
            ego.register_frame(w.clouds_robot[i])
            ego.register_frame(w.clouds_robot[i + 1], np.linalg.inv(odo[i]) @ odo[i + 1])
            M = ego.steps_mm[-1]
            assert abs(np.degrees(np.arctan2(M[1, 0], M[0, 0])) - true) < 2.0, (i, seed)
